"""`rubdyn event`: a blade release and the run-down that the torques decide (a thin layer over `rubdyn.event`)."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Annotated

import typer

from rubdyn.cli.common import (
    EXIT_ENDED_EARLY,
    EXIT_INTERRUPTED,
    ConfigArg,
    FormulationOpt,
    RpmFlag,
    check_outputs,
    err,
    flag_errors,
    load,
    out,
    out_option,
    physical_numbers,
    plot_option,
    progress_bar,
)

#: what the first Ctrl-C (or SIGTERM) of an event says, and what any later one says
FIRST_INTERRUPT = "interrupted: the integration stops at the end of its current chunk; what is done will be written\n"
LATER_INTERRUPT = "still writing what is done (kill the process to drop it)\n"


def keeps_the_history(command):
    """Run the event command under `rubdyn.analysis.sweep.InterruptGuard`: Ctrl-C or SIGTERM stops the
    integration at the end of a chunk, and neither that nor a later one loses what is done."""

    @functools.wraps(command)
    def guarded(*args, **kwargs):
        from rubdyn.analysis.sweep import InterruptGuard

        guard = InterruptGuard()
        guard.FIRST, guard.AGAIN = FIRST_INTERRUPT, LATER_INTERRUPT
        with guard:
            return command(*args, **kwargs)

    return guarded


@keeps_the_history
@flag_errors
def event(
    config: ConfigArg = None,
    release_speed: Annotated[
        float | None,
        typer.Option(
            help="Shaft speed at the release: rpm for a physical config, else Omega/omega_r.", show_default=False
        ),
    ] = None,
    release_time: Annotated[
        float | None,
        typer.Option(
            help="When the blade leaves after the start: s for a physical config, else 1/omega_r.", show_default=False
        ),
    ] = None,
    release_duration: Annotated[
        float | None, typer.Option(help="How long the unbalance takes to change (0: at once).", show_default=False)
    ] = None,
    blade_off: Annotated[
        float | None,
        typer.Option(help="Blade-off unbalance, in the unit of the config's unbalance.", show_default=False),
    ] = None,
    blade_angle: Annotated[float | None, typer.Option(help="Its angle in degrees.", show_default=False)] = None,
    torque: Annotated[
        Path | None,
        typer.Option(
            help="CSV of 'speed, torque' rows: the windmilling torque of the air. A path given here is "
            "resolved from the working directory; one in the config's [event] table from the config's folder.",
            show_default=False,
        ),
    ] = None,
    torque_scale: Annotated[float | None, typer.Option(help="Factor on the torque table.", show_default=False)] = None,
    inertia: Annotated[float | None, typer.Option(help="Polar inertia of the shaft.", show_default=False)] = None,
    duration: Annotated[
        float | None,
        typer.Option(help="Length of the run: s for a physical config, else 1/omega_r.", show_default=False),
    ] = None,
    diversion: Annotated[
        float | None, typer.Option(help="Diversion flight for the fatigue estimate, minutes.", show_default=False)
    ] = None,
    rpm: RpmFlag = False,
    formulation: FormulationOpt = None,
    out_path: out_option("the time history, with groups 'envelope' and 'fatigue',") = None,
    plot: plot_option("the speed, torques and rub over time") = None,
    envelope_plot: Annotated[
        Path | None,
        typer.Option(
            "--envelope-plot",
            help="Save the envelope of every support's load over speed (an existing file is replaced).",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Integrate a blade release: the unbalance jumps, and the shaft speed follows the torques.

    The shaft turns under the windmilling torque of the air (the [event] table or --torque)
    against the drag, the rub of every station and the torque the unbalance exchanges with the
    lateral motion, and settles where they balance -- or is held near a critical speed (the
    Sommerfeld effect). The run starts from the steady state at the release speed. Reports the
    settled speed, the peak load per support and when, the time in each rub regime, the rub
    energy and, with a [fatigue] table, the damage of a diversion flight spent windmilling.
    Options replace the keys of the config's [event] table (docs/config.md). Ctrl-C or SIGTERM
    stops the integration and writes the history so far, labelled interrupted (its status);
    once the run is done, the whole event is written. Example:
    rubdyn event examples/windmilling_event.toml --out event.nc --plot event.png
    """
    from rich.table import Table

    from rubdyn.analysis.event import event as run
    from rubdyn.analysis.event import event_products, event_system, normalised_event, resolve
    from rubdyn.analysis.sweep import InterruptGuard
    from rubdyn.io import write_netcdf
    from rubdyn.plots.event import event_figure, load_envelope_figure
    from rubdyn.plots.style import save_figure

    check_outputs(out_path, plot=plot, envelope_plot=envelope_plot)
    cfg = load(config, formulation)
    fields = dict(
        release_speed=release_speed,
        release_time=release_time,
        release_duration=release_duration,
        blade_off=blade_off,
        blade_angle=blade_angle,
        torque=str(torque) if torque is not None else None,
        torque_scale=torque_scale,
        inertia=inertia,
        duration=duration,
    )
    spec = resolve(cfg, None, **event_units(cfg, fields, rpm))
    event_system(cfg, normalised_event(cfg, spec))  # every input checked (the torque table read) before the run
    from rubdyn.cli.clock import Timed, stamp

    with Timed() as timed, progress_bar() as progress:
        task = progress.add_task(f"{cfg.formulation} event", total=1000, rate="")
        cancel = InterruptGuard.active_event()
        ds = run(cfg, spec, progress=lambda f: progress.update(task, completed=round(1000 * f)), cancel=cancel)
    a = ds.attrs
    if a["interrupted"] and ds.sizes["time"] < 2:
        err.print("interrupted before the first step of the event: nothing written", highlight=False, soft_wrap=True)
        raise typer.Exit(EXIT_INTERRUPTED)
    groups, rows = event_products(cfg, ds, diversion_minutes=diversion)
    from rubdyn.analysis.summary import event_rows

    stamp(ds, timed)
    summary = Table(title=f"rubdyn event: {cfg.formulation}")
    summary.add_column("quantity")
    summary.add_column("value", justify="right")
    for row in event_rows(ds, rows):
        summary.add_row(*row)
    out.print(summary)
    from rubdyn.cli.common import print_reduction

    print_reduction(a)
    if a["status"] != "ok":
        out.print(a["message"])
    if out_path is not None:
        write_netcdf(ds, out_path, groups)
        out.print(f"wrote {out_path}")
    if plot is not None:
        save_figure(event_figure(ds), plot)
        out.print(f"wrote {plot}")
    if envelope_plot is not None and "envelope" in groups:
        speed = ds.speed.values
        figure = load_envelope_figure(
            groups["envelope"],
            critical_speeds=a.get("natural_speeds", ()),
            limit=cfg.fatigue.limit_load if cfg.fatigue is not None else None,
            run_down=bool(speed[-1] < speed[0]) if speed.size > 1 else None,
        )
        save_figure(figure, envelope_plot)
        out.print(f"wrote {envelope_plot}")
    if a["interrupted"]:
        kept = f"{out_path} holds" if out_path is not None else "nothing saved (no --out); the summary is of"
        err.print(
            f"{a['message']}; {kept} the history up to there, labelled interrupted", highlight=False, soft_wrap=True
        )
        raise typer.Exit(EXIT_INTERRUPTED)
    if cancel is not None and cancel.is_set():
        err.print(
            "interrupted after the run was done: the outputs hold the whole event", highlight=False, soft_wrap=True
        )
    if a["status"] != "ok":
        raise typer.Exit(EXIT_ENDED_EARLY)


def event_units(cfg, fields: dict, rpm: bool) -> dict:
    """Command-line event values: in the config's own units, those of its [event] table (docs/config.md).

    rpm and s for a config in physical units, normalised otherwise; ``--rpm``
    is not needed (`rubdyn.cli.common.physical_numbers`).
    """
    physical_numbers(cfg, rpm)
    return fields
