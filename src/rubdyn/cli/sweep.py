"""`rubdyn sweep`: speed sweeps up and/or down, their summary table and per-station lines, the figures.

Registered in `rubdyn.cli.app`; `Bars` (one progress bar per label) also serves
`rubdyn reproduce`. The analysis layer is imported inside the functions only.
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from rubdyn.cli.common import (
    EXIT_ENDED_EARLY,
    EXIT_INTERRUPTED,
    ConfigArg,
    FormulationOpt,
    RpmFlag,
    WorkersOpt,
    check_outputs,
    err,
    flag_errors,
    keeps_finished_work,
    out,
    out_option,
    plot_option,
    speed_value,
    start_option,
    stop_option,
)
from rubdyn.cli.common import fmt as _fmt
from rubdyn.cli.common import load as _load
from rubdyn.cli.common import progress_bar as _progress_bar

if TYPE_CHECKING:
    from rich.table import Table

#: the speed range of a sweep when --start, --stop, --step are not given (normalised: the same in rpm)
SWEEP_START, SWEEP_STOP, SWEEP_STEP = 0.2, 2.0, 0.01


def hardest_rotor_node(ds) -> str:
    """The rotor node of the station of a general system's sweep that rubs hardest over it (else the first)."""
    import numpy as np

    force = np.nan_to_num(ds.station_normal_force_max.values, nan=0.0)
    peak = force.reshape(-1, force.shape[-1]).max(axis=0)
    return str(ds.rotor_node.values[int(np.argmax(peak))])


def sweep_station_lines(ds) -> list[str]:
    """Per direction of a general system's sweep: the station that rubs hardest over the sweep, then every station.

    Hardest: the largest max normal force at any speed (docs/theory.md §14);
    each station's line gives its own largest force, at which speed, and the
    speeds where it touches.
    """
    import numpy as np

    lines = []
    for j, d in enumerate(ds.direction.values):
        force = ds.station_normal_force_max.values[j]  # speed x station
        share = np.nan_to_num(ds.station_contact_fraction.values[j])
        parts = []
        peaks = np.full(force.shape[1], -np.inf)
        for k, station in enumerate(ds.station.values):
            col = force[:, k]
            if not np.isfinite(col).any() or not np.nanmax(col) > 0.0:
                parts.append(f"{station} does not touch")
                continue
            i = int(np.nanargmax(col))
            peaks[k] = col[i]
            touching = ds.speed.values[share[:, k] > 0]
            parts.append(
                f"{station} max normal force {_fmt(float(col[i]))} at {ds.speed.values[i]:.4g}, "
                f"touches {touching.min():.4g}-{touching.max():.4g}"
            )
        if np.isfinite(peaks).any():
            hardest = str(ds.station.values[int(np.argmax(peaks))])
        else:
            hardest = "none (no station touches)"
        lines.append(f"{d}: hardest-rubbing station {hardest}; " + "; ".join(parts))
    return lines


class DirectionChoice(str, Enum):
    up = "up"
    down = "down"
    both = "both"
    cold = "cold"


class Bars:
    """Thread-safe rich progress: one bar per label, with points per second."""

    def __init__(self, progress):
        import threading

        self.progress = progress
        self.tasks: dict[str, int] = {}
        self.lock = threading.Lock()

    def add(self, label: str, total: int) -> None:
        with self.lock:
            self.tasks[label] = self.progress.add_task(label, total=total, rate="")

    def advance(self, label: str, n: int) -> None:
        with self.lock:
            task = self.tasks[label]
            self.progress.advance(task, n)
            t = self.progress.tasks[task]
            if t.elapsed:
                self.progress.update(task, rate=f"{t.completed / t.elapsed:.1f} pt/s")


@keeps_finished_work
@flag_errors
def sweep(
    config: ConfigArg = None,
    start: start_option(SWEEP_START) = None,
    stop: stop_option(SWEEP_STOP) = None,
    step: Annotated[
        float | None,
        typer.Option(
            help=f"Speed step, > 0: rpm for a physical config, else Omega/omega_r (default {SWEEP_STEP:g} omega_r; "
            "the paper's is 0.001).",
            show_default=False,
        ),
    ] = None,
    rpm: RpmFlag = False,
    direction: Annotated[
        DirectionChoice,
        typer.Option(help="up, down, both (warm-started chains), or cold (every point from rest, in parallel)."),
    ] = DirectionChoice.both,
    formulation: FormulationOpt = None,
    workers: WorkersOpt = None,
    keep: Annotated[
        list[str] | None,
        typer.Option(
            help="Also store per point: 'spectra' (full spectra) and/or 'orbits' (recorded samples). Repeat the option for both.",
            show_default=False,
        ),
    ] = None,
    out_path: out_option("the sweep") = None,
    plot: plot_option("the amplitude-speed figure") = None,
    spectrum_plot: Annotated[
        Path | None,
        typer.Option(
            "--spectrum-plot",
            help="Save full-spectrum maps over speed (implies --keep spectra; an existing file is replaced).",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Sweep the speed up and/or down and record, per speed, how and how hard the rotor rubs.

    Each warm-started point begins from the steady end state of the previous one, so jumps and
    hysteresis show. Per speed and direction: max and RMS of |rotor|, |stator|, |wing| (absolute
    and relative to the wing), contact fraction, max normal force, whirl speed and direction, the
    strongest spectral lines, the regime (no-contact, full-annular-rub, periodic-partial-rub with
    its period multiple, quasi-periodic, chaotic, runaway, failed) and the phase-0 points.
    --start < --stop always; --direction sets the order. Points that ran away or failed are
    labelled in the file and make the exit code 1. Ctrl-C stops at the next finished point and
    writes what is done; pressing it again does not lose it.
    """
    from rubdyn.analysis.sweep import check_sweep, speed_grid

    check_outputs(out_path, plot=plot, spectrum_plot=spectrum_plot)
    cfg = _load(config, formulation)
    kept = set(keep or [])
    if spectrum_plot is not None:
        kept.add("spectra")
    start, stop, step = (
        speed_value(cfg, v, name, rpm, step=name == "step", default=default)
        for v, name, default in ((start, "start", SWEEP_START), (stop, "stop", SWEEP_STOP), (step, "step", SWEEP_STEP))
    )
    grid = speed_grid(start, stop, step)
    check_sweep(cfg, grid, direction.value, kept, workers)
    directions = ("up", "down") if direction.value == "both" else (direction.value,)
    ds = _run(cfg, (start, stop, step), grid.size, direction.value, directions, workers, kept)
    table, strongest = _summary(ds, cfg, grid.size, directions)
    out.print(table)
    from rubdyn.cli.common import print_reduction

    print_reduction(ds.attrs)
    if "station" in ds.dims:
        for line in sweep_station_lines(ds):
            out.print(line, highlight=False, soft_wrap=True)
    if strongest:
        out.print("largest Lyapunov exponent: " + "; ".join(strongest), highlight=False, soft_wrap=True)
    _finish(ds, cfg, out_path, plot, spectrum_plot)


def _run(cfg, speeds: tuple[float, float, float], n_speeds: int, direction: str, directions, workers, kept):
    """The sweep (`rubdyn.analysis.sweep.sweep`) over ``speeds`` = (start, stop, step), one progress bar per direction."""
    from rubdyn.analysis.sweep import sweep as run

    start, stop, step = speeds
    with _progress_bar() as progress:
        bars = Bars(progress)
        for d in directions:
            bars.add(f"{cfg.formulation} {d}", n_speeds)
        return run(
            cfg,
            start,
            stop,
            step,
            direction,
            workers=workers,
            keep=sorted(kept),
            progress=lambda d, n: bars.advance(f"{cfg.formulation} {d}", n),
        )


def _summary(ds, cfg, n_speeds: int, directions) -> tuple[Table, list[str]]:
    """The summary table, one row per direction, and the largest Lyapunov exponent of each direction that has one."""
    import numpy as np
    from rich.table import Table

    from rubdyn.config.units import is_physical

    table = Table(
        title=f"rubdyn sweep: {cfg.formulation}, {n_speeds} speeds x {len(directions)}, {ds.attrs['wall_time_s']:.1f} s"
    )
    table.add_column("direction")
    table.add_column("max |rotor| at speed", justify="right")
    table.add_column("contact range", justify="right")
    table.add_column("regimes")
    strongest = []
    physical = is_physical(ds)
    rate = ds.lyapunov.attrs["units"] if physical else "omega_r"
    at = f" {ds.speed.attrs['units']}" if physical else ""
    for d in ds.direction.values:
        sel = ds.sel(direction=d)
        lam = sel.lyapunov.values
        if np.isfinite(lam).any():
            k = int(np.nanargmax(lam))
            strongest.append(
                f"{d} {lam[k]:+.3g} +- {sel.lyapunov_spread.values[k]:.2g} {rate} at {sel.speed.values[k]:.4g}{at}"
            )
        values = sel.rotor_max.values
        peak = (
            f"{np.nanmax(values):.4g} at {sel.speed.values[int(np.nanargmax(values))]:.4g}"
            if np.isfinite(values).any()
            else "n/a"
        )
        touching = sel.speed.values[np.nan_to_num(sel.contact_fraction.values) > 0]
        rng = f"{touching.min():.4g}-{touching.max():.4g}" if touching.size else "none"
        names, counts = np.unique(sel.regime.values, return_counts=True)
        table.add_row(str(d), peak, rng, ", ".join(f"{n} {c}" for n, c in zip(names, counts)))
    return table, strongest


def _finish(ds, cfg, out_path: Path | None, plot: Path | None, spectrum_plot: Path | None) -> None:
    """Say which points failed or ran away, write the file and figures asked for, and exit as the sweep ended."""
    import numpy as np

    from rubdyn.io import write_netcdf
    from rubdyn.plots.spectrum import spectrum_map_figure
    from rubdyn.plots.style import save_figure
    from rubdyn.plots.sweep import sweep_figure

    failed = int(np.isin(ds.regime.values, ("failed",)).sum())
    runaway = int(np.isin(ds.regime.values, ("runaway",)).sum())
    if failed:
        err.print(f"{failed} point(s) failed numerically; see the 'message' variable")
    if runaway:
        err.print(f"{runaway} point(s) ran away (dry whip); see the 'message' variable")
    if out_path is not None:
        write_netcdf(ds, out_path)
        out.print(f"wrote {out_path}")
    if plot is not None:
        save_figure(sweep_figure(ds), plot)
        out.print(f"wrote {plot}")
    if spectrum_plot is not None:
        part = hardest_rotor_node(ds) if "station" in ds.dims else "rotor"
        save_figure(spectrum_map_figure({cfg.formulation: ds}, part, str(ds.direction.values[0])), spectrum_plot)
        out.print(f"wrote {spectrum_plot}")
    if out_path is None and plot is None and spectrum_plot is None:
        err.print("nothing saved: give --out FILE.nc and/or --plot FILE.png to keep the results", highlight=False)
    if ds.attrs["interrupted"]:
        err.print("interrupted: the file holds the points finished so far")
        raise typer.Exit(EXIT_INTERRUPTED)
    if failed or runaway:
        raise typer.Exit(EXIT_ENDED_EARLY)
