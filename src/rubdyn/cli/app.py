"""The `rubdyn` command: a thin typed layer over the Python API.

Every command reads a config (TOML, optional: none means the paper's Table 1
case), calls one API function, prints a summary and writes the Dataset.
Library errors (`RubdynError`) become one line on stderr and exit code 2; a
run the physics ended early, or numerical failures, exit 1 (`EXIT_CODES_HELP`).
"""

from __future__ import annotations

import math
import os
import sys
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from rubdyn.cli.common import EXIT_CODES_HELP
from rubdyn.errors import ConfigError, RubdynError, shown

if TYPE_CHECKING:
    from rich.table import Table

INTERNAL_MESSAGE_LENGTH = 400  # an internal error's text is cut there (it may hold user input)

app = typer.Typer(
    name="rubdyn",
    help=(
        "Nonlinear rotor/stator rub of a windmilling aero-engine on a flexible wing.\n\n"
        "A config in physical units ([dimensional], or a general config in SI) takes and gives numbers in its "
        "units: mm, s, rpm, N; a normalised one in units of the clearance h, 1/omega_r and Omega/omega_r. A CONFIG is a TOML file; every key is optional and an empty file "
        "(or no file) is the reference paper's Table 1 case. See README.md for every key.\n\n"
        "Numbers on the command line are in the config's units (--rpm is not needed); "
        "a speed range is --start < --stop and --direction sets the order."
    ),
    epilog=EXIT_CODES_HELP,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)
from rubdyn.cli.common import (  # noqa: E402
    EXIT_BAD_INPUT,
    EXIT_DONE,
    EXIT_ENDED_EARLY,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    ConfigArg,
    Field,
    FormulationOpt,
    OutputFormat,
    RpmFlag,
    WorkersOpt,
    check_outputs,
    click_exceptions,
    err,
    flag_errors,
    format_option,
    keeps_finished_work,
    out,
    out_option,
    plot_option,
    print_rows,
    say_notes,
    speed_value,
    start_option,
    stop_option,
    usage_line,
    use_file_backend,
)
from rubdyn.cli.common import fmt as _fmt  # noqa: E402
from rubdyn.cli.common import load as _load  # noqa: E402
from rubdyn.cli.common import progress_bar as _progress_bar  # noqa: E402

#: the speed range of a sweep when --start, --stop, --step are not given (normalised: the same in rpm)
SWEEP_START, SWEEP_STOP, SWEEP_STEP = 0.2, 2.0, 0.01


def _summary_table(ds, cfg) -> Table:
    """The one-screen summary of a time response (`rubdyn.analysis.summary`), as a table."""
    from rich.table import Table

    from rubdyn.analysis.summary import time_response_rows, time_response_title
    from rubdyn.config.units import is_physical

    table = Table(title=time_response_title(ds), show_header=True)
    table.add_column("quantity")
    table.add_column("value" if is_physical(ds) else "normalised", justify="right")
    for row in time_response_rows(ds, cfg):
        table.add_row(*row)
    return table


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


def _normalised_line(cfg) -> str:
    return (
        f"zeta_r={cfg.rotor.zeta:.4g} gamma_m={cfg.stator.mass_ratio:.4g} gamma_k={cfg.stator.stiffness_ratio:.4g} "
        f"zeta_s={cfg.stator.zeta:.4g} ({cfg.stator.damping_convention}) gamma_c={cfg.contact.stiffness_ratio:.4g} "
        f"c_c={cfg.contact.damping:.4g} mu={cfg.contact.friction:.4g} h={cfg.contact.clearance:.4g} "
        f"gamma_w={cfg.wing.mass_ratio:.4g} kappa_w={cfg.wing.stiffness_ratio:.4g} zeta_w={cfg.wing.zeta:.4g}"
    )


@app.command()
@flag_errors
def simulate(
    config: ConfigArg = None,
    speed: Annotated[
        float | None,
        typer.Option(
            "--speed", "-s", help="Shaft speed, > 0: rpm for a physical config, else Omega/omega_r.", show_default=False
        ),
    ] = None,
    rpm: RpmFlag = False,
    formulation: FormulationOpt = None,
    out_path: out_option("the steady time history") = None,
    plot: plot_option("the orbit plot") = None,
    spectrum_plot: Annotated[
        Path | None,
        typer.Option(
            "--spectrum-plot",
            help="Save the full spectrum (rotor blue, stator green, dB; an existing file is replaced).",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Time response at one speed: transient until steady, then a recorded steady window.

    The window is record_periods forcing periods sampled at samples_per_period points each
    (so spectra have no leakage); the summary says whether the stroboscopic (phase-0) map
    converged. A runaway (amplitude past solver.runaway_amplitude) is reported as such, never as an
    amplitude, with its cause when it is recognisable (friction-driven backward whirl: dry whip), and
    exits 1 (as a numerical failure does) after the outputs are written.
    --rpm is a flag: 'simulate CONFIG --rpm --speed 3000' is 3000 rpm.
    """
    from rubdyn.analysis.simulate import simulate as run

    check_outputs(out_path, plot=plot, spectrum_plot=spectrum_plot)
    cfg = _load(config, formulation)
    if speed is None:
        raise ConfigError("give --speed (rpm for a physical config, else Omega/omega_r)", "speed")
    omega = speed_value(cfg, speed, "speed", rpm)
    from rubdyn.cli.clock import Timed, stamp

    with Timed() as timed, err.status("integrating (the first run compiles the solver, ~10 s)"):
        ds = run(cfg, omega)
    if cfg.dimensional is not None:
        out.print(f"normalised parameters: {_normalised_line(cfg)}")
    stamp(ds, timed)
    say_notes()
    out.print(_summary_table(ds, cfg))
    from rubdyn.cli.common import print_reduction

    print_reduction(ds.attrs)
    if ds.attrs["message"] != "ok":
        (out if ds.attrs["status"] == "runaway" else err).print(ds.attrs["message"], highlight=False)
    if out_path is not None:
        from rubdyn.io import write_netcdf

        write_netcdf(ds, out_path)
        out.print(f"wrote {out_path}", highlight=False)
    if plot is not None:
        from rubdyn.plots.orbit import orbit_figure
        from rubdyn.plots.style import save_figure

        save_figure(orbit_figure(ds), plot)
        out.print(f"wrote {plot}", highlight=False)
    if spectrum_plot is not None and ds.sizes["time"]:
        from rubdyn.plots.spectrum import spectrum_figure
        from rubdyn.plots.style import save_figure
        from rubdyn.post.spectrum import spectrum

        save_figure(spectrum_figure(spectrum(ds)), spectrum_plot)
        out.print(f"wrote {spectrum_plot}")
    elif spectrum_plot is not None:
        err.print(f"--spectrum-plot: not written, there is no steady window ({ds.attrs['status']})", highlight=False)
    if ds.attrs["status"] != "ok":
        raise typer.Exit(EXIT_ENDED_EARLY)


@app.command()
@flag_errors
def modes(
    config: ConfigArg = None,
    formulation: FormulationOpt = None,
    out_path: out_option("the modes") = None,
    plot: plot_option("the lowest modes' whirl along the shaft (a config with a ROSS [rotor_model])") = None,
    speed: Annotated[
        float | None,
        typer.Option(
            "--speed",
            "-s",
            help="A ROSS rotor's speed for its gyroscopic and bearing terms (default: at rest); rpm with --rpm.",
            show_default=False,
        ),
    ] = None,
    rpm: RpmFlag = False,
    output_format: format_option("the modes") = OutputFormat.table,
) -> None:
    """Linear natural frequencies and damping ratios without contact.

    One row per mode (a conjugate eigenvalue pair lambda of the linear system; modes that are equal
    in frequency, damping and whirl share a row). The columns:

    \b
      w_n/w_r   natural frequency |lambda| / omega_r
      w_d/w_r   damped frequency Im(lambda) / omega_r
      zeta      damping ratio -Re(lambda) / |lambda|
      whirl     forward (with the shaft), backward, or planar (every plane moves along a line)
      fwd       forward share of the rotor/stator motion: 1 forward, 0 backward, 0.5 planar
      mult.     multiplicity: how many modes of equal w_n, zeta and whirl the row stands for
      dominant  the DOF(s) with the largest share of the mode's kinetic energy
      f_n Hz    natural frequency in Hz (with a [dimensional] config)
      rpm       the shaft speed in rpm equal to that frequency (with a [dimensional] config)

    --format csv or json gives the same rows with every number in full, under the keys
    natural_frequency, damped_frequency, damping_ratio, whirl, forward_fraction,
    multiplicity, dominant_dofs (a list; space-separated in csv), natural_frequency_hz and
    speed_rpm (with a [dimensional] config).

    Planar modes are wing modes, or the x and y modes of anisotropic supports (rotor/stator
    stiffness_xy). An isotropic part has one forward and one backward mode at the same frequency;
    without gyroscopic terms x and y modes only combine into whirl when they share a frequency, so
    anisotropic supports, or the coupled wing (vertical only), give planar modes.
    """
    from rubdyn.config import units
    from rubdyn.model.modal import modes as linear_modes

    check_outputs(out_path, plot=plot)
    cfg = _load(config, formulation)
    fe = cfg.formulation == "general" and cfg.rotor_model is not None
    if (plot is not None or speed is not None) and not fe:
        flag = "--plot" if plot is not None else "--speed"
        raise ConfigError(f"{flag} applies to a ROSS rotor (a config with [rotor_model])", flag)
    w = 0.0 if speed is None else speed_value(cfg, speed, "--speed", rpm)
    result = linear_modes(cfg, speed=w) if fe else linear_modes(cfg)
    ds = units.normalised(result)  # the table's first columns; a physical config's Hz are the result's own
    dim = units.is_physical(result)
    notes = out if output_format is OutputFormat.table else err  # csv and json: stdout holds the rows only
    fields = [
        Field("natural_frequency", "w_n/w_r", lambda v: f"{v:.6g}"),
        Field("damped_frequency", "w_d/w_r", lambda v: f"{v:.6g}"),
        Field("damping_ratio", "zeta", lambda v: f"{0.0 if abs(v) < 1e-12 else v:.4g}"),
        Field("whirl", "whirl"),
        Field("forward_fraction", "fwd", lambda v: f"{v:.3f}"),
        Field("multiplicity", "mult."),
        Field("dominant_dofs", "dominant", ", ".join),
    ]
    if dim:
        fields += [
            Field("natural_frequency_hz", "f_n Hz", lambda v: f"{v:.5g}"),
            Field("speed_rpm", "rpm", lambda v: f"{v:.5g}"),
        ]
    wn = ds.natural_frequency.values
    zeta = ds.damping_ratio.values
    whirl = ds.whirl.values
    fwd = ds.forward_fraction.values
    used = [False] * wn.size
    rows = []
    for k in range(wn.size):
        if used[k]:
            continue
        same = [
            j
            for j in range(k, wn.size)
            if not used[j]
            and abs(wn[j] - wn[k]) < 1e-9 * max(1, wn[k])
            and abs(zeta[j] - zeta[k]) < 1e-9
            and whirl[j] == whirl[k]
        ]
        for j in same:
            used[j] = True
        row = {
            "natural_frequency": wn[k],
            "damped_frequency": ds.damped_frequency.values[k],
            "damping_ratio": zeta[k],
            "whirl": str(whirl[k]),
            "forward_fraction": fwd[k],
            "multiplicity": len(same),
            "dominant_dofs": sorted({str(ds.dominant_dof.values[j]) for j in same}),
        }
        if dim:
            hz = float(result.natural_frequency.values[k])
            row.update(natural_frequency_hz=hz, speed_rpm=units.hz_to_rpm(hz))
        rows.append(row)
    print_rows(f"linear modes (no contact): {cfg.formulation}", fields, rows, output_format)
    if fe:
        from rubdyn.cli.common import print_reduction
        from rubdyn.model.assembly import assemble_at
        from rubdyn.model.ross import reduction_of

        print_reduction(reduction_of(cfg, assemble_at).attrs(), notes)
    anisotropic = any(
        f[0] != f[1]
        for f in (cfg.rotor.stiffness_xy, cfg.rotor.damping_xy, cfg.stator.stiffness_xy, cfg.stator.damping_xy)
    )
    if anisotropic and "planar" in set(whirl):
        notes.print(
            "planar modes: the x and y supports differ, so x and y vibrate separately; between the two "
            "planar critical speeds of a part its unbalance response whirls backward",
            highlight=False,
        )
    if cfg.formulation == "paper":
        notes.print(
            "paper formulation: rotor/stator motion relative to the wing is the rotor-stator motion; "
            f"the wing is an independent oscillator at sqrt(kappa_w/gamma_w) = "
            f"{math.sqrt(cfg.wing.stiffness_ratio / cfg.wing.mass_ratio):.4f}",
            highlight=False,
        )
    if plot is not None:
        from rubdyn.analysis.campbell import shaft_mode_shapes
        from rubdyn.plots.campbell import mode_shape_figure
        from rubdyn.plots.style import save_figure

        title = "lowest modes at rest" if speed is None else f"lowest modes at {speed:g}{' rpm' if rpm else ''}"
        save_figure(mode_shape_figure(*shaft_mode_shapes(cfg, w), title=title), plot)
        notes.print(f"wrote {plot}", highlight=False)
    if out_path is not None:
        from rubdyn.io import provenance, write_netcdf

        ds.attrs.update(provenance(cfg))
        ds.attrs["analysis"] = "linear modes"
        write_netcdf(ds, out_path)
        notes.print(f"wrote {out_path}", highlight=False)


class DirectionChoice(str, Enum):
    up = "up"
    down = "down"
    both = "both"
    cold = "cold"


class _Bars:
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


@app.command()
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
    import numpy as np
    from rich.table import Table

    from rubdyn.analysis.sweep import check_sweep, speed_grid
    from rubdyn.analysis.sweep import sweep as run
    from rubdyn.io import write_netcdf
    from rubdyn.plots.spectrum import spectrum_map_figure
    from rubdyn.plots.style import save_figure
    from rubdyn.plots.sweep import sweep_figure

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
    with _progress_bar() as progress:
        bars = _Bars(progress)
        for d in directions:
            bars.add(f"{cfg.formulation} {d}", grid.size)
        ds = run(
            cfg,
            start,
            stop,
            step,
            direction.value,
            workers=workers,
            keep=sorted(kept),
            progress=lambda d, n: bars.advance(f"{cfg.formulation} {d}", n),
        )
    table = Table(
        title=f"rubdyn sweep: {cfg.formulation}, {grid.size} speeds x {len(directions)}, {ds.attrs['wall_time_s']:.1f} s"
    )
    table.add_column("direction")
    table.add_column("max |rotor| at speed", justify="right")
    table.add_column("contact range", justify="right")
    table.add_column("regimes")
    strongest = []
    from rubdyn.config.units import is_physical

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
    out.print(table)
    from rubdyn.cli.common import print_reduction

    print_reduction(ds.attrs)
    if "station" in ds.dims:
        for line in sweep_station_lines(ds):
            out.print(line, highlight=False, soft_wrap=True)
    if strongest:
        out.print("largest Lyapunov exponent: " + "; ".join(strongest), highlight=False, soft_wrap=True)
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


@app.command()
@keeps_finished_work
@flag_errors
def reproduce(
    out_dir: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="Folder for figures, data and report.md (existing files of the same names are replaced).",
        ),
    ] = Path("reproduction"),
    step: Annotated[
        float | None, typer.Option(help="Speed step (default 0.01; the paper's is 0.001).", show_default=False)
    ] = None,
    quick: Annotated[
        bool, typer.Option("--quick", help="Coarse grid and short windows: a smoke run, not for conclusions.")
    ] = False,
) -> None:
    """Regenerate the paper's figures 3-7 and check its claims, from the built-in Table 1 defaults.

    For the paper, coupled and rotor-stator formulations and both stator damping conventions:
    up/down sweeps over 0.2..2.0 with full spectra and orbit grids at 0.4, 0.5, ..., 2.0. Writes
    PNG and PDF figures, the NetCDF data behind each (data/), and report.md: one verdict per
    statement of the paper (reproduced, differs, contradicted, not testable in the paper's model)
    with the measured numbers and the reason; a maximum next to a runaway band says UNBOUNDED.
    """
    from rubdyn.analysis.reproduce import reproduce as run
    from rubdyn.io import check_output_path

    check_output_path(out_dir, kind="folder")
    check_output_path(out_dir / "data", kind="folder")
    with _progress_bar() as progress:
        bars = _Bars(progress)
        files = run(out_dir, step=step, quick=quick, progress=bars.advance, total=bars.add)
    if files and files[-1].name != "report.md":
        err.print(f"interrupted: wrote the {len(files)} data files finished so far to {out_dir / 'data'}")
        raise typer.Exit(EXIT_INTERRUPTED)
    out.print(f"wrote {len(files)} files to {out_dir}; summary in {out_dir / 'report.md'}")


@app.command()
@flag_errors
def study(
    study_file: Annotated[
        Path, typer.Argument(help="Study TOML: base config, [speed] axis, [[axis]] grid or [sampling] plan.")
    ],
    out_path: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="Zarr store for the results (resumed if it exists; only a store rubdyn wrote is reused or replaced).",
        ),
    ] = Path("study.zarr"),
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="Dask scheduler address (tcp://HOST:8786); 'serial' runs in this process; default: a local cluster of processes.",
            show_default=False,
        ),
    ] = None,
    workers: WorkersOpt = None,
    overwrite: Annotated[
        bool,
        typer.Option(
            "--overwrite",
            help="Start afresh: delete an existing store (only one written by rubdyn study, at its own path, "
            "holding nothing else).",
        ),
    ] = False,
) -> None:
    """Run a parameter study: one speed sweep per parameter set, on Dask, streamed into a Zarr store.

    Kill it (Ctrl-C, SIGTERM, a lost worker) and run the same command again: finished tasks are
    skipped and the final store equals an uninterrupted run. A task that fails is recorded with
    its message (task_status = 2), the study completes and the exit code is 1.
    """
    from rubdyn.analysis.study import check_run_options, check_scheduler, check_store, load_study, run_study
    from rubdyn.io import check_output_path

    check_output_path(out_path, kind="store")
    spec = load_study(study_file)
    check_run_options(scheduler, workers)
    if not overwrite:
        check_store(spec, out_path)  # a store of another study is refused before the progress display
    check_scheduler(scheduler)
    with _progress_bar() as progress:
        task = progress.add_task("tasks", total=spec.n_tasks, rate="")
        first_done: list[int] = []  # tasks done before this run (known at the first report)

        def report(done: int, total: int) -> None:
            if not first_done:
                first_done.append(done - 1)
            progress.update(task, completed=done)
            elapsed = progress.tasks[task].elapsed
            if elapsed:
                progress.update(task, rate=f"{(done - first_done[0]) / elapsed:.2f} tasks/s (this run)")

        summary = run_study(spec, out_path, scheduler=scheduler, workers=workers, overwrite=overwrite, progress=report)
        done = summary["skipped"] + summary["run"]
        progress.update(task, completed=done)
        if not summary["run"] and not summary["interrupted"]:
            progress.update(task, rate="all done before this run")
    out.print(
        f"study: {summary['tasks']} tasks, {summary['skipped']} already done, {summary['repaired']} repaired "
        f"(marked done, data damaged), {summary['run']} run "
        f"({summary['failed']} failed) in {summary['wall_s']:.1f} s; {summary['compute_s']:.1f} s of compute; store {out_path}",
        soft_wrap=True,
    )
    _study_results(out_path)
    if summary["interrupted"]:
        err.print("interrupted: run the same command again to resume")
        raise typer.Exit(EXIT_INTERRUPTED)
    if summary["failed"]:
        err.print(f"{summary['failed']} task(s) failed; their messages are in the store's task_message")
        raise typer.Exit(EXIT_ENDED_EARLY)


def _study_results(store: Path) -> None:
    """A short account of what a study store holds: regimes, the largest amplitude, runaway and failed tasks."""
    import numpy as np

    from rubdyn.analysis.study import FAILED, NOT_DONE, open_store
    from rubdyn.post.regimes import REGIMES

    ds = open_store(store)
    if ds.attrs.get("task") == "event":
        _event_study_results(ds, store)
        return
    regime = ds.regime.values
    codes, counts = np.unique(regime, return_counts=True)
    points = ", ".join(f"{REGIMES[int(c)]} {n}" for c, n in zip(codes, counts))
    out.print(f"regimes over {regime.size} points: {points}", highlight=False, soft_wrap=True)
    rotor = ds.rotor_max.values
    if np.isfinite(rotor).any():
        flat = int(np.nanargmax(rotor))
        where = np.unravel_index(flat, rotor.shape)
        at = ", ".join(
            f"{dim} = {_fmt(ds[dim].values[i]) if ds[dim].dtype.kind == 'f' else ds[dim].values[i]}"
            for dim, i in zip(ds.rotor_max.dims, where)
            if dim in ds.coords
        )
        out.print(
            f"largest bounded max |rotor|: {_fmt(float(rotor.flat[flat]))} ({at})", highlight=False, soft_wrap=True
        )
    status = ds.task_status.values
    runaway_tasks = (regime == REGIMES.index("runaway")).reshape(status.size, -1).any(axis=1)
    out.print(
        f"runaway (unbounded, dry whip): {int(runaway_tasks.sum())} of {status.size} tasks; "
        f"failed tasks: {int((status == FAILED).sum())}; not run: {int((status == NOT_DONE).sum())}",
        highlight=False,
        soft_wrap=True,
    )
    out.print(f"results in {store} (draw them with: rubdyn plot-study {store})", highlight=False, soft_wrap=True)


def _event_study_results(ds, store: Path) -> None:
    """A short account of an event study: the range of settled speeds, the captured tasks, the largest damage."""
    import numpy as np

    from rubdyn.analysis.study import FAILED, NOT_DONE
    from rubdyn.config.units import is_physical

    status = ds.task_status.values
    settled = ds.settled_speed.values
    captured = np.isfinite(ds.captured_near.values)
    if np.isfinite(settled).any():
        out.print(
            f"settled speed: {_fmt(float(np.nanmin(settled)))} to {_fmt(float(np.nanmax(settled)))} "
            f"({ds.settled_speed.attrs['units'] if is_physical(ds) else 'Omega/omega_r'}) "
            f"in {int(np.isfinite(settled).sum())} of {status.size} tasks; captured at a resonance: {int(captured.sum())}",
            highlight=False,
            soft_wrap=True,
        )
    else:
        out.print(f"settled speed: no task settled ({status.size} tasks)", highlight=False, soft_wrap=True)
    for name in ("peak_load", "diversion_damage"):
        values = ds[name].values
        if np.isfinite(values).any():
            flat = int(np.nanargmax(values))
            where = np.unravel_index(flat, values.shape)
            at = ", ".join(
                f"{dim} = {_fmt(ds[dim].values[i]) if ds[dim].dtype.kind == 'f' else ds[dim].values[i]}"
                for dim, i in zip(ds[name].dims, where)
                if dim in ds.coords
            )
            out.print(
                f"largest {name.replace('_', ' ')}: {_fmt(float(values.flat[flat]))} ({at})",
                highlight=False,
                soft_wrap=True,
            )
    out.print(
        f"failed tasks: {int((status == FAILED).sum())}; not run: {int((status == NOT_DONE).sum())}; results in {store}",
        highlight=False,
        soft_wrap=True,
    )


@app.command("plot-study")
@flag_errors
def plot_study(
    store: Annotated[Path, typer.Argument(help="Zarr store written by 'rubdyn study'.")],
    out_dir: Annotated[
        Path,
        typer.Option("--out", "-o", help="Folder for the figures (existing figures of the same names are replaced)."),
    ] = Path("study-plots"),
    threshold: Annotated[
        float | None,
        typer.Option(help="Amplitude threshold for the exceedance probability (sampled studies).", show_default=False),
    ] = None,
) -> None:
    """Regime and amplitude maps (grid studies) or distributions and probabilities over speed (sampled studies)."""
    import numpy as np

    from rubdyn.analysis.study import open_store
    from rubdyn.io import check_output_path, is_study_store
    from rubdyn.plots.study import study_distribution_figure, study_maps_figure
    from rubdyn.plots.style import save_figure
    from rubdyn.post.regimes import REGIMES

    check_output_path(out_dir, kind="folder")
    if not store.exists():
        raise ConfigError(f"{store}: study store not found")
    if not store.is_dir():
        raise ConfigError(f"{store}: is a file, not a study store (the Zarr folder written by 'rubdyn study')")
    if not is_study_store(store):
        raise ConfigError(f"{store}: not a study store (the Zarr folder written by 'rubdyn study')")
    repair = "run the same 'rubdyn study' command again to repair it"
    try:
        ds = open_store(store).load()
    except Exception as exc:  # noqa: BLE001 - zarr and its codecs raise many kinds for a damaged chunk
        raise ConfigError(f"{store}: the store is damaged ({type(exc).__name__}: {exc}); {repair}") from None
    if ds.attrs.get("task") == "event":
        from rubdyn.plots.study import event_study_figure

        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / "study_events.png"
        save_figure(event_study_figure(ds), path)
        out.print(f"wrote {path}")
        return
    if not np.isin(ds.regime.values, np.arange(len(REGIMES))).all():
        raise ConfigError(f"{store}: the store is damaged (regime codes out of range); {repair}")
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for direction in ds.direction.values:
        if "sample" in ds.dims:
            path = out_dir / f"study_distribution_{direction}.png"
            save_figure(study_distribution_figure(ds, threshold, str(direction)), path)
        else:
            path = out_dir / f"study_maps_{direction}.png"
            save_figure(study_maps_figure(ds, str(direction)), path)
        written.append(path)
    out.print("wrote " + ", ".join(str(p) for p in written))


def _register() -> None:
    from rubdyn.cli.campbell import campbell
    from rubdyn.cli.event import event
    from rubdyn.cli.hb import hb
    from rubdyn.cli.ramp import ramp

    app.command(name="hb")(hb)
    app.command(name="ramp")(ramp)
    app.command(name="event")(event)
    app.command(name="campbell")(campbell)


_register()


class _Interrupted(BaseException):
    """A KeyboardInterrupt (Ctrl-C, SIGTERM) out of a command, carried past typer, which would make it a silent 130."""


def _command():
    """The click command of `app`, out of whose parsing and commands a KeyboardInterrupt comes as `_Interrupted`."""
    group = typer.main.get_command(app)

    def keeping_interrupts(method):
        def run(*args, **kwargs):
            try:
                return method(*args, **kwargs)
            except KeyboardInterrupt:
                raise _Interrupted from None

        return run

    group.make_context = keeping_interrupts(group.make_context)
    group.invoke = keeping_interrupts(group.invoke)
    return group


def main() -> None:
    """Entry point: run the app, turning library errors into one line and exit 2, an interrupt into exit 130."""
    use_file_backend()
    clicks = click_exceptions()
    try:
        code = _command().main(standalone_mode=False)
    except getattr(clicks, "NoArgsIsHelpError", ()) as exc:  # click >= 8.2: bare `rubdyn` shows the help
        exc.show()
        sys.exit(EXIT_DONE)
    except clicks.ClickException as exc:  # usage errors: an unknown option, a value that does not parse
        err.print(f"error: {usage_line(exc)}", highlight=False, soft_wrap=True)
        sys.exit(EXIT_BAD_INPUT)
    except (typer.Abort, KeyboardInterrupt, _Interrupted):
        err.print("interrupted: nothing more is written (a file reported as written is complete)", highlight=False)
        sys.exit(EXIT_INTERRUPTED)
    except RubdynError as exc:
        err.print(f"error: {exc}", highlight=False, soft_wrap=True)
        sys.exit(EXIT_BAD_INPUT)
    except Exception as exc:
        if os.environ.get("RUBDYN_DEBUG"):
            raise
        err.print(
            f"internal error: {type(exc).__name__}: {shown(str(exc), INTERNAL_MESSAGE_LENGTH)} "
            "(set RUBDYN_DEBUG=1 for the traceback; please report)",
            highlight=False,
            soft_wrap=True,
        )
        sys.exit(EXIT_INTERNAL)
    sys.exit(code if isinstance(code, int) else EXIT_DONE)


if __name__ == "__main__":
    main()
