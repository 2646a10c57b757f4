"""`rubdyn reproduce`: the paper's Figs. 3-7 and its claims, for every formulation and both damping conventions.

From the built-in Table 1 defaults, for ``paper``, ``coupled`` and
``rotor-stator`` and for ``stator.damping_convention = "paper"`` and
``"modal"`` (DESIGN.md, "An ambiguity that moves the results"): an up and a
down sweep over 0.2..2.0 with full spectra, and warm-started orbits at
0.4, 0.5, ..., 2.0. Writes the figures (PNG and PDF), the data behind each
(NetCDF, in ``data/``) and ``report.md``, which sets the paper's statements
beside what rubdyn finds, with numbers.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import xarray as xr

from rubdyn.analysis.sweep import speed_grid, sweep
from rubdyn.config.schema import Config
from rubdyn.io import write_netcdf, write_text

FORMULATIONS = ("paper", "coupled", "rotor-stator")
CONVENTIONS = ("paper", "modal")
START, STOP = 0.2, 2.0
ORBIT_SPEEDS = tuple(np.round(np.arange(0.4, 2.0001, 0.1), 10))
QUICK_SOLVER = {
    "transient_periods": 60,
    "warm_transient_periods": 20,
    "max_transient_periods": 400,
    "record_periods": 32,
    "samples_per_period": 32,
}
QUICK_STEP = 0.05


def _config(formulation: str, convention: str, quick: bool) -> Config:
    data = {"formulation": formulation, "stator": {"damping_convention": convention}}
    if quick:
        data["solver"] = QUICK_SOLVER
    return Config.model_validate(data)


def run_all(
    step: float,
    quick: bool,
    progress: Callable[[str, int], None] | None = None,
    total: Callable[[str, int], None] | None = None,
):
    """All sweeps and orbit grids: ``{(formulation, convention): (sweep, orbits)}``."""
    grid = speed_grid(START, STOP, step)
    runs = {}
    for convention in CONVENTIONS:
        for formulation in FORMULATIONS:
            label = f"{formulation}, {convention} damping"
            cfg = _config(formulation, convention, quick)
            if total is not None:
                total(label, 2 * grid.size + len(ORBIT_SPEEDS))
            report = (lambda _d, n, label=label: progress(label, n)) if progress is not None else None
            sw = sweep(cfg, START, STOP, step, "both", keep=("spectra",), progress=report)
            if sw.attrs["interrupted"]:
                runs[(formulation, convention)] = (sw, None)
                return runs
            orbits = sweep(cfg, direction="up", speeds=ORBIT_SPEEDS, keep=("orbits",), progress=report)
            runs[(formulation, convention)] = (sw, orbits)
            if orbits.attrs["interrupted"]:
                return runs
    return runs


def _save(fig, path: Path) -> list[Path]:
    from rubdyn.plots.figures import save_figure

    pdf = save_figure(fig, path.with_suffix(".pdf"), dpi=None, close=False)
    return [save_figure(fig, path.with_suffix(".png")), pdf]


def fig3_figure(runs: dict, convention: str):
    """Fig. 3: max wing amplitude vs speed with the wing DOF, and the rotor with and without it."""
    from rubdyn.plots.figures import _pyplot

    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=True, constrained_layout=True)
    colours = {"paper": "tab:orange", "coupled": "tab:purple", "rotor-stator": "tab:blue"}
    for formulation in FORMULATIONS:
        ds = runs[(formulation, convention)][0]
        for j, direction in enumerate(ds.direction.values):
            ls = "-" if direction == "up" else "--"
            label = f"{formulation} ({direction})"
            if formulation != "rotor-stator":
                axes[0].plot(ds.speed, ds.wing_max.values[j], color=colours[formulation], ls=ls, lw=1.2, label=label)
            axes[1].plot(ds.speed, ds.rotor_max.values[j], color=colours[formulation], ls=ls, lw=1.2, label=label)
    axes[0].set_ylabel("max |wing| [h-units]")
    axes[0].set_title(f"Fig. 3: wing and rotor amplitude, with and without the wing DOF ({convention} stator damping)")
    axes[1].set_ylabel("max |rotor| [h-units] (absolute)")
    axes[1].set_xlabel("Omega / omega_r")
    for ax in axes:
        # log scale: the undamped paper wing resonance is two orders above the rest
        ax.set_yscale("log")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
    return fig


def _peak(ds: xr.Dataset, var: str, direction: str = "up") -> tuple[float, float]:
    values = ds.sel(direction=direction)[var].values
    if not np.isfinite(values).any():
        return math.nan, math.nan
    i = int(np.nanargmax(values))
    return float(ds.speed.values[i]), float(values[i])


def _contact_range(ds: xr.Dataset) -> tuple[float, float, float]:
    """(first, last speed with contact in any direction, total length of speed with contact)."""
    touching = (ds.contact_fraction.fillna(0).values > 0).any(axis=0) | np.isin(ds.regime.values, ("runaway",)).any(
        axis=0
    )
    speeds = ds.speed.values
    if not touching.any():
        return math.nan, math.nan, 0.0
    step = float(speeds[1] - speeds[0]) if speeds.size > 1 else 0.0
    return float(speeds[touching].min()), float(speeds[touching].max()), float(touching.sum() * step)


def _regimes(ds: xr.Dataset) -> dict[str, int]:
    names, counts = np.unique(ds.regime.values, return_counts=True)
    return {str(n): int(c) for n, c in zip(names, counts)}


def _hysteresis(ds: xr.Dataset, rel: float = 0.05) -> list[float]:
    """Speeds where up and down sweeps differ by more than ``rel`` in max |rotor| (both periodic)."""
    up, down = ds.sel(direction="up"), ds.sel(direction="down")
    periodic = (up.converged.values == 1) & (down.converged.values == 1)
    diff = np.abs(up.rotor_max.values - down.rotor_max.values) > rel * np.maximum(
        up.rotor_max.values, down.rotor_max.values
    )
    return [float(s) for s in ds.speed.values[periodic & diff]]


def _ranges(speeds: list[float], step: float) -> str:
    if not speeds:
        return "none"
    parts, lo, prev = [], speeds[0], speeds[0]
    for s in speeds[1:]:
        if s - prev > 1.5 * step:
            parts.append((lo, prev))
            lo = s
        prev = s
    parts.append((lo, prev))
    return ", ".join(f"{a:.3g}" if a == b else f"{a:.3g}-{b:.3g}" for a, b in parts)


def report_text(runs: dict, step: float, quick: bool) -> str:
    """The generated comparison of the paper's statements with rubdyn's numbers."""
    lines = [
        "# rubdyn reproduction of the paper's results",
        "",
        f"Speed sweeps up and down over {START}..{STOP} in steps of {step:g} (Omega/omega_r), Table 1 defaults"
        + (" (quick grid: short windows, not for conclusions)" if quick else "")
        + ". Generated by `rubdyn reproduce`; the data behind every number is in `data/`.",
        "",
        "Formulations (DESIGN.md): `paper` = eq. 8-13 as printed (made well-posed); `coupled` = supports move with the wing",
        "(physically consistent); `rotor-stator` = no wing. Stator damping: `paper` convention c_s = 2 zeta_s k_s/omega_s",
        "with omega_s^2 = k_s/m_r, `modal` convention c_s = 2 zeta_s sqrt(k_s m_s).",
        "",
    ]
    for convention in CONVENTIONS:
        get = {f: runs[(f, convention)][0] for f in FORMULATIONS}
        lines += [f"## Stator damping convention: `{convention}`", ""]
        lines += ["| paper's statement | paper | coupled | rotor-stator |", "|---|---|---|---|"]
        wing = {f: _peak(get[f], "wing_max") for f in ("paper", "coupled")}
        lines.append(
            "| wing amplitude peaks near Omega/omega_r = 0.75 (with wing) | "
            + " | ".join(f"peak at {wing[f][0]:.3g} (max {wing[f][1]:.3g})" for f in ("paper", "coupled"))
            + " | no wing |"
        )
        rotor = {f: _peak(get[f], "rotor_rel_max") for f in FORMULATIONS}
        stator = {f: _peak(get[f], "stator_rel_max") for f in FORMULATIONS}
        lines.append(
            "| without the wing the rotor/stator maximum is near 1.2 | "
            + " | ".join(
                f"rotor (rel. to wing) peak at {rotor[f][0]:.3g} ({rotor[f][1]:.3g}), stator at {stator[f][0]:.3g}"
                for f in FORMULATIONS
            )
            + " |"
        )
        contact = {f: _contact_range(get[f]) for f in FORMULATIONS}
        lines.append(
            "| the contact range is wider with the wing | "
            + " | ".join(
                f"{c[0]:.3g}-{c[1]:.3g} (contact over {c[2]:.3g} of speed)" for c in (contact[f] for f in FORMULATIONS)
            )
            + " |"
        )
        regimes = {f: _regimes(get[f]) for f in FORMULATIONS}
        lines.append(
            "| the wing brings no new nonlinear behaviour | "
            + " | ".join(", ".join(f"{k}: {v}" for k, v in sorted(regimes[f].items())) for f in FORMULATIONS)
            + " |"
        )
        hyst = {f: _ranges(_hysteresis(get[f]), step) for f in FORMULATIONS}
        lines.append("| (up/down differ by > 5 %, both periodic) | " + " | ".join(hyst[f] for f in FORMULATIONS) + " |")
        lines.append("")
        rs, pa, co = contact["rotor-stator"], contact["paper"], contact["coupled"]
        new_in_coupled = sorted(set(regimes["coupled"]) - set(regimes["rotor-stator"]))
        more = [
            f"{r} at {regimes['coupled'][r]} points against {regimes['rotor-stator'].get(r, 0)}"
            for r in ("chaotic", "quasi-periodic", "runaway")
            if regimes["coupled"].get(r, 0) > 1.5 * regimes["rotor-stator"].get(r, 0) + 2
        ]
        verdicts = [
            f"- Wing peak: the `paper` formulation puts it at {wing['paper'][0]:.3g}, the wing's own frequency "
            f"sqrt(kappa_w/gamma_w) = {math.sqrt(1.6 / 3.0):.3f} (the paper's 0.75); with the supports coupled to the wing "
            f"(`coupled`) the engine mass loads the wing and the peak moves to {wing['coupled'][0]:.3g}.",
            f"- No-wing maximum: rubdyn finds the rotor peak of `rotor-stator` at {rotor['rotor-stator'][0]:.3g} "
            f"(the paper says about 1.2).",
            f"- Contact range: `paper` {pa[0]:.3g}-{pa[1]:.3g} equals `rotor-stator` {rs[0]:.3g}-{rs[1]:.3g}"
            + (" exactly" if pa[:2] == rs[:2] else "")
            + " because the printed equations decouple the relative motion from the wing; "
            f"`coupled` touches over {co[0]:.3g}-{co[1]:.3g} ({co[2]:.3g} of speed against {rs[2]:.3g} without the wing).",
            "- New nonlinear behaviour: "
            + (
                f"`coupled` shows regimes that `rotor-stator` does not: {', '.join(new_in_coupled)}."
                if new_in_coupled
                else "`coupled` shows no regime that `rotor-stator` lacks on this grid."
            )
            + (
                f" With the wing coupled, more non-periodic response: {'; '.join(more)} (of {2 * get['coupled'].sizes['speed']} up/down points)."
                if more
                else ""
            )
            + " `paper` cannot show any by construction (its relative motion is the no-wing motion).",
            "",
        ]
        lines += verdicts
    lines += [
        "## Files",
        "",
        "- `fig3_wing_amplitude_<convention>`: max |wing| and max |rotor| against speed, every formulation, up (solid) and down (dashed).",
        "- `fig4_rotor_orbits_<formulation>_paper`, `fig5_stator_orbits_...`: orbits at 0.4, 0.5, ..., 2.0 with phase-0 points "
        "(paper damping convention; the modal-convention orbits are in `data/orbits_*_modal.nc`).",
        "- `fig6_rotor_spectrum_map_<convention>`, `fig7_stator_spectrum_map_<convention>`: full-spectrum maps over speed.",
        "- `sweep_<formulation>_<convention>`: up/down amplitudes, contact fraction and regime strip.",
        "- `data/*.nc`: the sweeps and orbit grids behind the figures (open with xarray; the config is in `config_toml`).",
        "",
    ]
    return "\n".join(lines)


def write_outputs(runs: dict, out_dir: str | Path, step: float, quick: bool) -> list[Path]:
    """Figures, data and report for the runs of `run_all`."""
    from rubdyn.plots.figures import orbit_grid_figure, spectrum_map_figure, sweep_figure

    out = Path(out_dir)
    data = out / "data"
    data.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for (formulation, convention), (sw, orbits) in runs.items():
        tag = f"{formulation}_{convention}"
        written.append(write_netcdf(sw, data / f"sweep_{tag}.nc"))
        written.append(write_netcdf(orbits, data / f"orbits_{tag}.nc"))
        written += _save(sweep_figure(sw), out / f"sweep_{tag}")
        if convention == CONVENTIONS[0]:
            written += _save(orbit_grid_figure(orbits, "up", "rotor"), out / f"fig4_rotor_orbits_{tag}")
            written += _save(orbit_grid_figure(orbits, "up", "stator"), out / f"fig5_stator_orbits_{tag}")
    for convention in CONVENTIONS:
        written += _save(fig3_figure(runs, convention), out / f"fig3_wing_amplitude_{convention}")
        maps = {f: runs[(f, convention)][0] for f in FORMULATIONS}
        written += _save(spectrum_map_figure(maps, "rotor"), out / f"fig6_rotor_spectrum_map_{convention}")
        written += _save(spectrum_map_figure(maps, "stator"), out / f"fig7_stator_spectrum_map_{convention}")
    report = out / "report.md"
    written.append(write_text(report_text(runs, step, quick), report))
    return written


def reproduce(
    out_dir: str | Path, step: float | None = None, quick: bool = False, progress=None, total=None
) -> list[Path]:
    """Run everything and write it to ``out_dir``; returns the files written (``report.md`` last).

    If interrupted (Ctrl-C; see `rubdyn.analysis.sweep.InterruptGuard`), only the data of the sweeps
    finished so far is written.
    """
    step = (QUICK_STEP if quick else 0.01) if step is None else step
    runs = run_all(step, quick, progress, total)
    complete = len(runs) == len(FORMULATIONS) * len(CONVENTIONS) and all(
        o is not None and not o.attrs["interrupted"] and not s.attrs["interrupted"] for s, o in runs.values()
    )
    if complete:
        return write_outputs(runs, out_dir, step, quick)
    data = Path(out_dir) / "data"
    data.mkdir(parents=True, exist_ok=True)
    written = []
    for (formulation, convention), (sw, orbits) in runs.items():
        written.append(write_netcdf(sw, data / f"sweep_{formulation}_{convention}.nc"))
        if orbits is not None:
            written.append(write_netcdf(orbits, data / f"orbits_{formulation}_{convention}.nc"))
    return written
