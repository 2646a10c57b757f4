"""The validation's runs and outputs: every sweep, orbit grid and ensemble, then the figures, data and report.

`reproduce` is what ``rubdyn reproduce`` calls: it runs `run_all` and writes
everything with `write_outputs` (or, interrupted, the data finished so far).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import xarray as xr

from rubdyn.analysis.ensemble import ENSEMBLE_MEMBERS, ensemble
from rubdyn.analysis.sweep import speed_grid, sweep
from rubdyn.config.schema import Config
from rubdyn.io import write_netcdf, write_text
from rubdyn.validation.cases import (
    ANISOTROPIC,
    ANISOTROPIC_FORMULATIONS,
    ANISOTROPIC_ROTOR,
    CONVENTIONS,
    FORMULATIONS,
    ORBIT_SPEEDS,
    QUICK_MEMBERS,
    QUICK_SOLVER,
    QUICK_STEP,
    START,
    STOP,
)
from rubdyn.validation.figures import _save, fig3_figure
from rubdyn.validation.report import report_text


def _config(formulation: str, convention: str, quick: bool, rotor: dict | None = None) -> Config:
    data: dict = {"formulation": formulation, "stator": {"damping_convention": convention}}
    if rotor is not None:
        data["rotor"] = dict(rotor)
    if quick:
        data["solver"] = QUICK_SOLVER
    return Config.model_validate(data)


def run_all(
    step: float,
    quick: bool,
    progress: Callable[[str, int], None] | None = None,
    total: Callable[[str, int], None] | None = None,
    perturbation: float = 0.0,
    members: int = ENSEMBLE_MEMBERS,
):
    """All sweeps and orbit grids, and their ensembles of perturbed starts.

    ``{(formulation, convention): (sweep, orbits)}`` for the Table 1 defaults and
    ``{(formulation, convention, ANISOTROPIC): (sweep, None)}`` for the anisotropic rotor; and the
    same keys with the `rubdyn.analysis.ensemble.ensemble` of each (``members`` trajectories).
    ``perturbation``: every start of the sweeps moved by this relative level (a robustness check).
    """
    grid = speed_grid(START, STOP, step)
    jobs = []
    for convention in CONVENTIONS:
        jobs += [((formulation, convention), None) for formulation in FORMULATIONS]
        jobs += [
            ((formulation, convention, ANISOTROPIC), ANISOTROPIC_ROTOR) for formulation in ANISOTROPIC_FORMULATIONS
        ]
    runs, ensembles = {}, {}

    def members_of(ds):
        return None if ds is None or ds.attrs["interrupted"] else ensemble(ds, members)

    for key, rotor in jobs:
        formulation, convention = key[:2]
        label = f"{formulation}, {convention} damping" + (", anisotropic rotor" if rotor is not None else "")
        cfg = _config(formulation, convention, quick, rotor)
        with_orbits = rotor is None
        if total is not None:
            total(label, 2 * grid.size + (len(ORBIT_SPEEDS) if with_orbits else 0))
        report = (lambda _d, n, label=label: progress(label, n)) if progress is not None else None
        keep = ("spectra",) if with_orbits else ()
        sw = sweep(cfg, START, STOP, step, "both", keep=keep, progress=report, _perturbation=perturbation)
        if sw.attrs["interrupted"] or not with_orbits:
            runs[key] = (sw, None)
            if sw.attrs["interrupted"]:
                return runs, ensembles
            ensembles[key] = (members_of(sw), None)
            continue
        orbits = sweep(
            cfg, direction="up", speeds=ORBIT_SPEEDS, keep=("orbits",), progress=report, _perturbation=perturbation
        )
        runs[key] = (sw, orbits)
        if orbits.attrs["interrupted"]:
            return runs, ensembles
        ensembles[key] = (members_of(sw), members_of(orbits))
    return runs, ensembles


def _tag(key: tuple[str, ...]) -> str:
    return "_".join(key)


def _members_data(ds: xr.Dataset) -> xr.Dataset:
    """An ensemble as written to ``data/``: its per-point results, without the end states and sections."""
    return ds.drop_vars([v for v in ds.data_vars if v == "state_final" or v.startswith("strobe_")])


def write_outputs(
    runs: dict, out_dir: str | Path, step: float, quick: bool, ensembles: dict | None = None
) -> list[Path]:
    """Figures, data and report for the runs of `run_all` (the report on their ``ensembles``, if given)."""
    from rubdyn.plots.orbit import orbit_grid_figure
    from rubdyn.plots.spectrum import spectrum_map_figure
    from rubdyn.plots.sweep import sweep_figure

    out = Path(out_dir)
    data = out / "data"
    data.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for key, (sw, orbits) in runs.items():
        tag = _tag(key)
        written.append(write_netcdf(sw, data / f"sweep_{tag}.nc"))
        written += _save(sweep_figure(sw), out / f"sweep_{tag}")
        for kind, members in zip(("sweep", "orbits"), (ensembles or {}).get(key, ())):
            if members is not None:
                written.append(write_netcdf(_members_data(members), data / f"members_{kind}_{tag}.nc"))
        if orbits is None:
            continue
        written.append(write_netcdf(orbits, data / f"orbits_{tag}.nc"))
        if key[1] == CONVENTIONS[0]:
            written += _save(orbit_grid_figure(orbits, "up", "both"), out / f"fig4_orbits_{tag}")
    for convention in CONVENTIONS:
        written += _save(fig3_figure(runs, convention), out / f"fig3_wing_amplitude_{convention}")
        maps = {f: runs[(f, convention)][0] for f in FORMULATIONS}
        written += _save(spectrum_map_figure(maps, "rotor"), out / f"fig6_rotor_spectrum_map_{convention}")
        written += _save(spectrum_map_figure(maps, "stator"), out / f"fig7_stator_spectrum_map_{convention}")
    report = out / "report.md"
    written.append(write_text(report_text(ensembles or runs, step, quick), report))
    return written


def _expected_runs() -> int:
    return len(CONVENTIONS) * (len(FORMULATIONS) + len(ANISOTROPIC_FORMULATIONS))


def reproduce(
    out_dir: str | Path,
    step: float | None = None,
    quick: bool = False,
    progress=None,
    total=None,
    _perturbation: float = 0.0,
    _members: int | None = None,
) -> list[Path]:
    """Run everything and write it to ``out_dir``; returns the files written (``report.md`` last).

    If interrupted (Ctrl-C; see `rubdyn.analysis.sweep.InterruptGuard`), only the data of the sweeps
    finished so far is written. ``_perturbation`` (private, for robustness checks): every start of
    the sweeps moved by this relative level; ``_members``: the ensembles' size (default
    `ENSEMBLE_MEMBERS`, `QUICK_MEMBERS` for a quick run).
    """
    step = (QUICK_STEP if quick else 0.01) if step is None else step
    members = _members if _members is not None else QUICK_MEMBERS if quick else ENSEMBLE_MEMBERS
    runs, ensembles = run_all(step, quick, progress, total, perturbation=_perturbation, members=members)
    complete = len(runs) == _expected_runs() and all(
        not s.attrs["interrupted"] and (len(key) > 2 or (o is not None and not o.attrs["interrupted"]))
        for key, (s, o) in runs.items()
    )
    if complete:
        return write_outputs(runs, out_dir, step, quick, ensembles)
    data = Path(out_dir) / "data"
    data.mkdir(parents=True, exist_ok=True)
    written = []
    for key, (sw, orbits) in runs.items():
        written.append(write_netcdf(sw, data / f"sweep_{_tag(key)}.nc"))
        if orbits is not None:
            written.append(write_netcdf(orbits, data / f"orbits_{_tag(key)}.nc"))
    return written
