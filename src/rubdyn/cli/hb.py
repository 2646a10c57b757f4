"""The `rubdyn hb` command: harmonic-balance branch with stability, as a typer command function.

Registered in `rubdyn.cli.app` (``app.command(name="hb")(hb)``); it only parses,
calls `rubdyn.continuation`, prints a summary and writes the
Dataset and the figure. Bad input raises `rubdyn.errors.ConfigError`, which
the CLI's ``main`` turns into one line on stderr and exit code 2. This module
does not import `rubdyn.cli.app` (which imports it).
"""

from __future__ import annotations

import math
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from rubdyn.cli.common import (
    EXIT_ENDED_EARLY,
    ConfigArg,
    ErasedOnError,
    FormulationOpt,
    RpmFlag,
    check_outputs,
    err,
    flag_errors,
    load,
    out,
    out_option,
    plot_option,
    speed_value,
    start_option,
    stop_option,
)
from rubdyn.cli.common import fmt as _fmt
from rubdyn.errors import ConfigError


class StabilityMethod(str, Enum):
    floquet = "floquet"
    hill = "hill"
    none = "none"


class BranchDirection(str, Enum):
    up = "up"
    down = "down"


class Quadrature(str, Enum):
    events = "events"
    uniform = "uniform"


EARLY_ENDS = ("no-start", "step-collapse", "runaway")  # the branch ended early: exit 1
MAX_ROWS = 30  # bifurcations listed in the summary (all are in the Dataset)
#: the finest AFT phase grid: 16 times the default at the most harmonics (200), ~100 MB per basis matrix
MAX_SAMPLES = 65536


#: the speed range of a branch when --start, --stop are not given (normalised: the same in rpm)
HB_START, HB_STOP = 0.2, 2.0


@flag_errors
def hb(
    config: ConfigArg = None,
    start: start_option(HB_START) = None,
    stop: stop_option(HB_STOP) = None,
    direction: Annotated[
        BranchDirection,
        typer.Option("--direction", help="up: follow the branch from --start to --stop; down: from --stop to --start."),
    ] = BranchDirection.up,
    rpm: RpmFlag = False,
    harmonics: Annotated[
        int,
        typer.Option(
            "--harmonics",
            "-H",
            help="Number of harmonics (the constant term comes on top). Stability labels need about 20: with 10 they are wrong over much of the rub range.",
        ),
    ] = 20,  # = hb.DEFAULT_HARMONICS; a literal keeps --help from importing numba
    formulation: FormulationOpt = None,
    out_path: out_option("the branch") = None,
    plot: plot_option("the branch figure") = None,
    overlay: Annotated[
        Path | None,
        typer.Option(
            "--overlay",
            help="A time-integration sweep (NetCDF from `rubdyn sweep`) to draw on the figure.",
            show_default=False,
        ),
    ] = None,
    stability: Annotated[
        StabilityMethod, typer.Option("--stability", help="Floquet multipliers (monodromy), Hill's method, or none.")
    ] = StabilityMethod.floquet,
    check_harmonics: Annotated[
        bool,
        typer.Option(
            "--check-harmonics",
            help="Re-solve every point with twice the harmonics and report the change of the max amplitudes.",
        ),
    ] = False,
    samples: Annotated[
        int | None,
        typer.Option(
            "--samples",
            help="Phase grid of the AFT (default: a power of two >= 16 (H + 1), at least 256).",
            show_default=False,
        ),
    ] = None,
    quadrature: Annotated[
        Quadrature,
        typer.Option("--quadrature", help="events: integrate over the located contact arcs; uniform: classical AFT."),
    ] = Quadrature.events,
    ds_max: Annotated[
        float, typer.Option("--ds-max", help="Largest arc-length step (scaled unknowns: Q/h, speed).")
    ] = 0.25,
    max_points: Annotated[int, typer.Option("--max-points", help="Stop after this many branch points.")] = 5000,
) -> None:
    """Periodic response branch by harmonic balance with pseudo-arclength continuation in the speed.

    Follows the periodic (period 2 pi/Omega) response over --start < --stop (upwards, or downwards
    with --direction down) through folds, with
    AFT harmonic balance on the model's own equations (exact Jacobian, Newton corrector), and
    labels every point stable or unstable from its Floquet multipliers. Folds (sign change of the
    speed tangent), branch points, period doublings and Neimark-Sacker points are located and
    listed. The summary says why the branch ended and where. A branch that ends before the end of
    the range is reported on stderr; when it ended because there was no solution at the first
    speed, the step collapsed or the amplitude ran away, the exit code is 1, after the outputs are
    written.
    The solver runs BLAS on one thread (faster for its many small dense systems, and unaffected by
    other load on the machine).
    """
    from rubdyn.hb.continuation import DEFAULT_DS, DEFAULT_DS_MIN, check_arguments, continuation
    from rubdyn.io import read_sweep

    check_outputs(out_path, plot=plot)
    cfg = load(config, formulation)
    low = speed_value(cfg, start, "start", rpm, default=HB_START)
    high = speed_value(cfg, stop, "stop", rpm, default=HB_STOP)
    if high < low:
        given = {
            name: f"{value:g}" if value is not None else "its default"
            for name, value in (("start", start), ("stop", stop))
        }
        raise ConfigError(
            f"--stop ({given['stop']}) must be > --start ({given['start']}); --direction down runs downwards"
        )
    first, last = (low, high) if direction is BranchDirection.up else (high, low)
    sweep = read_sweep(overlay) if overlay is not None else None

    first_step = min(DEFAULT_DS, ds_max)  # the first arc-length step
    if isinstance(ds_max, float) and math.isfinite(ds_max) and 0.0 < ds_max < DEFAULT_DS_MIN:
        raise ConfigError(
            f"--ds-max must be >= {DEFAULT_DS_MIN:g} (the smallest step, where the branch stops), got {ds_max:g}"
        )
    if samples is not None and samples > MAX_SAMPLES:
        raise ConfigError(f"--samples must be at most {MAX_SAMPLES} (AFT phases), got {samples}")
    check_arguments(
        first,
        last,
        harmonics=harmonics,
        samples=samples,
        stability=stability.value,
        ds_max=ds_max,
        max_points=max_points,
        ds=first_step,
    )
    err.print("following the branch (the first run compiles the solver, ~20 s)")
    with _BranchProgress(first, last) as progress:
        ds = continuation(
            cfg,
            first,
            last,
            harmonics=harmonics,
            samples=samples,
            quadrature=quadrature.value,
            stability=stability.value,
            ds=first_step,
            ds_max=ds_max,
            max_points=max_points,
            check_harmonics=check_harmonics,
            progress=progress.report,
        )
    out.print(_summary(ds))
    from rubdyn.cli.common import print_reduction

    print_reduction(ds.attrs)
    if out_path is not None:
        from rubdyn.io import write_netcdf

        write_netcdf(ds, out_path)
        out.print(f"wrote {out_path}")
    if plot is not None:
        from rubdyn.plots.branch import branch_figure
        from rubdyn.plots.style import save_figure

        save_figure(branch_figure(ds, overlay=sweep), plot)
        out.print(f"wrote {plot}")
    if ds.attrs["stopped_early"]:
        err.print(
            f"the branch stopped early at speed {_fmt(ds.attrs['stop_speed'])}: {ds.attrs['stop_reason']}",
            soft_wrap=True,
        )
        if ds.attrs["stop_kind"] in EARLY_ENDS:
            raise typer.Exit(EXIT_ENDED_EARLY)


class _BranchProgress:
    """Rich progress of `rubdyn.hb.continuation.continuation` on stderr: the branch, then its stability.

    The branch bar is the share of the speed range --start..--stop reached so
    far (a branch that folds back stays where its farthest point was), with
    the speed, the points and the folds found; the stability bar counts the
    points whose Floquet multipliers are done.
    """

    def __init__(self, start: float, stop: float):
        from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn

        self.start, self.span = start, stop - start
        self.progress = Progress(
            TextColumn("{task.description}", markup=False),
            BarColumn(),
            TaskProgressColumn(),
            TextColumn("{task.fields[info]}", markup=False),
            TimeElapsedColumn(),
            console=err.get(),
            transient=False,
        )
        self.display = ErasedOnError(self.progress)
        self.tasks: dict[str, int] = {}
        self.reached = 0.0

    def __enter__(self):
        self.display.__enter__()
        return self

    def __exit__(self, *exc):
        return self.display.__exit__(*exc)

    def report(self, stage: str, done: int, total: int, speed: float, found: int) -> None:
        """The ``progress`` callback of `continuation`."""
        if stage == "branch":
            self.reached = max(self.reached, min(1.0, (speed - self.start) / self.span))
            completed, of = self.reached, 1.0
            info = f"speed {speed:.4f}, {done} points, {found} folds"
        else:
            completed, of = done, total
            info = f"{done}/{total} points, {found} stability changes"
        if stage not in self.tasks:
            self.tasks[stage] = self.progress.add_task(STAGE_NAMES.get(stage, stage), total=of, info="")
        self.progress.update(self.tasks[stage], completed=completed, total=of, info=info)


#: the bar label of each stage of the continuation's progress
STAGE_NAMES = {"branch": "branch", "stability": "stability"}


def _summary(ds):
    from rich.console import Group
    from rich.table import Table

    a = ds.attrs
    table = Table(
        title=(
            f"rubdyn hb: {a['formulation']}, {a['harmonics']} harmonics, {a['n_points']} points "
            f"({a['n_rejected_steps']} rejected steps), {a['wall_time_s']:.2f} s"
        )
    )
    table.add_column("bifurcation")
    table.add_column("speed", justify="right")
    table.add_column("max |rotor|", justify="right")
    table.add_column("multiplier", justify="right")
    table.add_column("grazing", justify="right")
    n_bif = ds.sizes["bifurcation"]
    for k in range(min(n_bif, MAX_ROWS)):
        mu = complex(float(ds.bifurcation_multiplier_x[k]), float(ds.bifurcation_multiplier_y[k]))
        table.add_row(
            str(ds.bifurcation_type.values[k]),
            f"{float(ds.bifurcation_speed[k]):.5f}",
            _fmt(float(ds.bifurcation_rotor_max[k])),
            f"{mu.real:+.4f}{mu.imag:+.4f}i",
            "yes" if int(ds.bifurcation_grazing[k]) else "",
        )
    if n_bif > MAX_ROWS:
        table.add_row(f"... {n_bif - MAX_ROWS} more", "", "", "", "")
    lines = [table]
    if ds.sizes["arc_length"]:
        stable = ds.stable.values.astype(bool)
        share = float(stable.mean()) if a["stability_method"] != "none" else math.nan
        extra = Table(show_header=False)
        extra.add_column("quantity")
        extra.add_column("value")
        extra.add_row("speed range covered", f"{float(ds.speed.min()):.5g} .. {float(ds.speed.max()):.5g}")
        extra.add_row("largest max |rotor|", _fmt(float(ds.rotor_max.max())))
        extra.add_row("stable share of points", "n/a" if math.isnan(share) else f"{100 * share:.1f} %")
        extra.add_row(
            "bifurcations",
            f"{a['n_fold']} folds, {a['n_branch_point']} branch points, {a['n_period_doubling']} period doublings, "
            f"{a['n_neimark_sacker']} Neimark-Sacker",
        )
        extra.add_row("ended", a["stop_reason"])
        if "harmonic_check_max_change" in a:
            extra.add_row(
                f"harmonics {a['harmonics']} -> {a['harmonic_check_harmonics']}",
                f"max amplitudes change by at most {_fmt(a['harmonic_check_max_change'], 3)} (at speed "
                f"{_fmt(a['harmonic_check_speed'])}), median {_fmt(a['harmonic_check_median_change'], 3)}; "
                f"{a['harmonic_check_failed_points']} points not re-solved",
            )
        lines.append(extra)
    else:
        lines.append(a["stop_reason"])
    return Group(*lines)
