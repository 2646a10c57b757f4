"""`rubdyn ramp`: a windmilling run-down or a run-up with the speed a function of time (a thin layer over `rubdyn.ramp`)."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from rubdyn.cli.common import (
    EXIT_ENDED_EARLY,
    ConfigArg,
    FormulationOpt,
    RpmFlag,
    check_outputs,
    flag_errors,
    load,
    out,
    out_option,
    physical_numbers,
    plot_option,
    progress_bar,
)
from rubdyn.errors import ConfigError

MAX_ORDER = 4  # the waterfall keeps |omega| <= 4 Omega_max (the lines of interest; the file stays small)


class ProfileChoice(str, Enum):
    linear = "linear"
    exponential = "exponential"
    table = "table"


@flag_errors
def ramp(
    config: ConfigArg = None,
    profile: Annotated[
        ProfileChoice,
        typer.Option(
            help="linear (constant rate), exponential (spool-down to a windmilling speed) or table (CSV of time, speed)."
        ),
    ] = ProfileChoice.linear,
    start: Annotated[
        float | None,
        typer.Option(
            help="Initial speed (linear, exponential): rpm for a physical config, else Omega/omega_r.",
            show_default=False,
        ),
    ] = None,
    stop: Annotated[
        float | None,
        typer.Option(
            help="Final speed (linear) or the windmilling speed approached (exponential).", show_default=False
        ),
    ] = None,
    rate: Annotated[
        float | None,
        typer.Option(
            help="|dOmega/dt| of a linear ramp: rpm/s for a physical config, else in omega_r^2 (e.g. 0.001).",
            show_default=False,
        ),
    ] = None,
    tau: Annotated[
        float | None,
        typer.Option(
            help="Time constant of an exponential ramp: s for a physical config, else 1/omega_r.", show_default=False
        ),
    ] = None,
    duration: Annotated[
        float | None, typer.Option(help="Length of an exponential ramp (default 5 tau).", show_default=False)
    ] = None,
    table: Annotated[
        Path | None,
        typer.Option(
            help="CSV file of 'time, speed' rows for --profile table (header row allowed).", show_default=False
        ),
    ] = None,
    rpm: RpmFlag = False,
    formulation: FormulationOpt = None,
    dt: Annotated[
        float | None,
        typer.Option(
            help="Sample step of the record, in the config's time units (default: 32 samples per period at the "
            "highest speed).",
            show_default=False,
        ),
    ] = None,
    decimate: Annotated[
        int,
        typer.Option(help="Write every k-th sample of the time history (the waterfall and envelope use all).", min=1),
    ] = 1,
    settle: Annotated[
        bool, typer.Option(help="Start from the steady state at the initial speed (else from solver.initial).")
    ] = True,
    window: Annotated[
        float | None,
        typer.Option(
            help="Waterfall window length: s for a physical config, else 1/omega_r (default: 20 periods of the "
            "mean speed).",
            show_default=False,
        ),
    ] = None,
    bins: Annotated[int, typer.Option(help="Speed bins of the envelope.", min=2)] = 200,
    out_path: out_option("the record, with groups 'waterfall' and 'envelope',") = None,
    plot: plot_option("the rotor's waterfall (short-time full spectrum over speed)") = None,
    envelope_plot: Annotated[
        Path | None,
        typer.Option(
            "--envelope-plot",
            help="Save the envelope of |rotor|, |stator|, |wing| over speed (an existing file is replaced).",
            show_default=False,
        ),
    ] = None,
    overlay: Annotated[
        Path | None,
        typer.Option(help="A sweep NetCDF (rubdyn sweep) to draw on the envelope figure.", show_default=False),
    ] = None,
) -> None:
    """Integrate a speed ramp: a windmilling run-down (or a run-up) with Omega a function of time.

    The shaft phase is the integral of the speed, and the unbalance load has the tangential term
    i Omega' eps_m e^{i phi} of the angular acceleration. Reports the time history, the
    instantaneous speed, a waterfall (short-time full spectrum: forward whirl > 0, backward < 0)
    over speed, and the envelope of |rotor|, |stator|, |wing| against the instantaneous speed
    (compare it with a quasi-static 'rubdyn sweep' via --overlay). Unlike a sweep's range, --start
    and --stop are the initial and final speed of the time history (a run-down has --stop < --start).
    A run that ran away or failed keeps its record up to that time and exits 1. Example:
    rubdyn ramp CONFIG --profile linear --start 2.0 --stop 0.2 --rate 0.001 --out ramp.nc --plot waterfall.png
    """
    import numpy as np
    from rich.table import Table

    from rubdyn.analysis.ramp import describe_profile, normalised_fields, read_table_csv, record_grid
    from rubdyn.analysis.ramp import ramp as run
    from rubdyn.config import units
    from rubdyn.config.schema import ramp_profile
    from rubdyn.io import read_sweep, write_netcdf
    from rubdyn.plots.ramp import envelope_figure, waterfall_figure
    from rubdyn.plots.style import save_figure
    from rubdyn.post.waterfall import envelope, waterfall, window_samples

    check_outputs(out_path, plot=plot, envelope_plot=envelope_plot)
    cfg = load(config, formulation)
    fields = dict(kind=profile.value, start=start, stop=stop, rate=rate, tau=tau, duration=duration)
    if profile is ProfileChoice.table:
        if table is None:
            raise ConfigError("--profile table needs --table FILE.csv")
        for name in ("start", "stop", "rate", "tau", "duration"):
            if fields[name] is not None:
                raise ConfigError(f"--{name} does not apply to --profile table (the CSV gives the speeds)")
        fields = dict(kind="table", table=read_table_csv(table))
    elif table is not None:
        raise ConfigError(f"--table applies to --profile table only, not {profile.value}")
    if physical_numbers(cfg, rpm):  # rpm, rpm/s and s, as the config's own units
        fields = normalised_fields(cfg, **fields)
        dt = units.to_normalised(cfg, "time", dt) if dt is not None else None
        window = units.to_normalised(cfg, "time", window) if window is not None else None
    prof = ramp_profile(str(table) if table is not None else "ramp", **fields)
    # the record's grid and the waterfall window are checked before the run (the run checks them again)
    record_dt, samples = record_grid(prof, dt)
    if window is not None:
        try:
            window_samples(window, record_dt, samples)
        except ConfigError as exc:  # its message starts with "window": say the option
            raise ConfigError(f"waterfall: --{exc}") from None
    sweep_ds = None
    if overlay is not None:
        sweep_ds = read_sweep(overlay)
    from rubdyn.analysis.summary import timing_rows, variable_units
    from rubdyn.cli.clock import Timed, stamp

    with Timed() as timed, progress_bar() as progress:
        task = progress.add_task(
            f"{cfg.formulation} ramp {describe_profile(prof, units.scales_of(cfg))}", total=1000, rate=""
        )
        ds = run(cfg, prof, dt=dt, settle=settle, progress=lambda f: progress.update(task, completed=round(1000 * f)))
    wf = env = None
    no_waterfall = None
    general = "station" in ds.dims
    if ds.sizes["time"] > 1 and np.ptp(ds.speed.values) > 0:
        # from the normalised record (the window is normalised by now), written in the record's units
        norm = units.normalised(ds)
        env = units.physical(envelope(norm, bins=bins))
        part = hardest_rotor_node(ds) if general else "rotor"
        try:
            wf = units.physical(waterfall(norm, part, window=window, max_frequency=MAX_ORDER * float(norm.speed.max())))
        except ValueError as exc:
            if window is not None:
                raise ConfigError(f"waterfall: {exc}") from None
            # the default window does not fit a short record: keep the run, say why there is no map
            no_waterfall = f"no waterfall: {exc}; give --window or a longer ramp"
    a = ds.attrs
    summary = Table(title=f"rubdyn ramp: {cfg.formulation}, {a['profile_description']}")
    summary.add_column("quantity")
    summary.add_column("value", justify="right")
    summary.add_row("status", a["status"])
    summary.add_row("started from", a["start_from"])
    for option in cfg.options():
        summary.add_row("model option", option)
    physical = units.is_physical(ds)
    seconds = " s" if physical else ""
    summary.add_row("duration", f"{ds.time.values[-1]:.6g} of {a['ramp_duration']:.6g}{seconds}")
    summary.add_row("samples", f"{ds.sizes['time']} (dt {a['sample_step']:.4g}{seconds})")
    if general:
        for line in ramp_station_rows(ds):
            summary.add_row(*line)
    else:
        summary.add_row(
            "max |rotor|", f"{float(abs(ds.rotor_x + 1j * ds.rotor_y).max()):.5g}{variable_units(ds, 'rotor_x')}"
        )
    if env is not None and not general:
        k = int(np.nanargmax(env.rotor_max.values))
        summary.add_row("at speed", f"{float(env.speed[k]):.5g}{variable_units(env, 'speed')}")
    if not general:
        summary.add_row("contact fraction", f"{float(ds.contact.mean()):.3g}")
        summary.add_row("max normal force", f"{float(ds.normal_force.max()):.5g}{variable_units(ds, 'normal_force')}")
    summary.add_row("steps", f"{a['n_steps']} (+{a['n_rejected']} rejected), {a['n_events']} contact switches")
    stamp(ds, timed)
    for row in timing_rows(ds):
        summary.add_row(*row)
    out.print(summary)
    from rubdyn.cli.common import print_reduction

    print_reduction(a)
    if a["status"] != "ok":
        out.print(a["message"])
    if no_waterfall is not None:
        out.print(no_waterfall)
    if out_path is not None:
        groups = {name: part for name, part in (("waterfall", wf), ("envelope", env)) if part is not None}
        write_netcdf(ds.isel(time=slice(None, None, decimate)).assign_attrs(decimate=decimate), out_path, groups)
        out.print(f"wrote {out_path}")
    if plot is not None and wf is not None:
        save_figure(waterfall_figure(wf), plot)
        out.print(f"wrote {plot}")
    if envelope_plot is not None and env is not None:
        save_figure(envelope_figure(env, sweep_ds), envelope_plot)
        out.print(f"wrote {envelope_plot}")
    if a["status"] != "ok":
        raise typer.Exit(EXIT_ENDED_EARLY)


def ramp_station_rows(ds) -> list[tuple[str, str]]:
    """Summary rows of a general system's ramp: every node's max amplitude, the hardest-rubbing station, each station.

    Hardest: the largest normal force over the ramp (docs/theory.md §14).
    """
    import numpy as np

    from rubdyn.analysis.summary import variable_units

    rows = []
    amplitude = np.hypot(ds.displacement_x.values, ds.displacement_y.values)  # time x node
    for k, node in enumerate(ds.node.values):
        rows.append(
            (
                f"max |{node}|",
                f"{float(np.nanmax(amplitude[:, k], initial=0.0)):.5g}{variable_units(ds, 'displacement_x')}",
            )
        )
    force = ds.normal_force.values  # time x station
    peak = np.nanmax(force, axis=0, initial=0.0)
    share = ds.contact.values.mean(axis=0) if ds.sizes["time"] else np.zeros(ds.sizes["station"])
    if (peak > 0.0).any():
        k = int(np.argmax(peak))
        at = float(ds.speed.values[int(np.nanargmax(force[:, k]))])
        rows.append(
            (
                "hardest-rubbing station",
                f"{ds.station.values[k]} (max normal force {peak[k]:.5g}{variable_units(ds, 'normal_force')} at speed "
                f"{at:.4g}{variable_units(ds, 'speed')})",
            )
        )
    else:
        rows.append(("hardest-rubbing station", "none (no station touches)"))
    for k, station in enumerate(ds.station.values):
        rows.append(
            (
                f"station {station}",
                f"contact fraction {share[k]:.3g}, max normal force {peak[k]:.5g}{variable_units(ds, 'normal_force')}",
            )
        )
    return rows


def hardest_rotor_node(ds) -> str:
    """The rotor node of the station of a general system's ramp with the largest normal force (else the first)."""
    import numpy as np

    peak = np.nanmax(ds.normal_force.values, axis=0, initial=0.0)
    return str(ds.rotor_node.values[int(np.argmax(peak))])
