"""`rubdyn campbell`: whirl frequencies over speed, critical speeds and damping (a thin layer over `rubdyn.analysis.campbell`)."""

from __future__ import annotations

import math
from typing import Annotated

import typer

from rubdyn.cli.common import (
    ConfigArg,
    Field,
    OutputFormat,
    RpmFlag,
    check_outputs,
    err,
    flag_errors,
    fmt,
    format_option,
    load,
    out,
    out_option,
    plot_option,
    print_reduction,
    print_rows,
    speed_value,
    start_option,
    stop_option,
)
from rubdyn.errors import ConfigError, shown

#: speeds of the diagram when --step is not given
DEFAULT_POINTS = 101
#: the most speeds a diagram takes
MAX_POINTS = 20001


#: the speed range of a diagram when --start, --stop are not given (normalised: the same in rpm)
CAMPBELL_START, CAMPBELL_STOP = 0.05, 2.0


@flag_errors
def campbell(
    config: ConfigArg = None,
    start: start_option(CAMPBELL_START) = None,
    stop: stop_option(CAMPBELL_STOP) = None,
    step: Annotated[
        float | None,
        typer.Option(
            help=f"Speed step, > 0, in the config's units (default: {DEFAULT_POINTS} speeds).", show_default=False
        ),
    ] = None,
    rpm: RpmFlag = False,
    modes: Annotated[int, typer.Option("--modes", help="Modes per speed, the lowest by frequency (1 ... 200).")] = 12,
    full_model: Annotated[
        bool,
        typer.Option(
            "--full-model", help='A ROSS rotor unreduced (as [rotor_model] reduction = "none"): every lateral DOF.'
        ),
    ] = False,
    out_path: out_option("the diagram") = None,
    plot: plot_option("the Campbell diagram") = None,
    output_format: format_option("the critical speeds") = OutputFormat.table,
) -> None:
    """Campbell diagram: the damped natural frequencies over the shaft speed, with the 1x line.

    At each speed the linear system without contact (the rotor's gyroscopic terms and speed-dependent
    bearings at that speed, docs/theory.md §15) gives its modes: damped frequency, damping ratio,
    log decrement and whirl (forward with the shaft, backward, planar). The critical speeds, where a
    mode's frequency crosses the 1x line, are listed with their whirl and damping.
    --format csv or json gives them with every number in full, under the keys speed
    (Omega/omega_r), speed_rpm and frequency_hz (with a dimensional or SI config), mode, whirl,
    damping_ratio and log_decrement.
    """
    import numpy as np

    from rubdyn.analysis.campbell import campbell as campbell_diagram

    check_outputs(out_path, plot=plot)
    cfg = load(config, None)
    if full_model:
        if cfg.formulation != "general" or cfg.rotor_model is None:
            raise ConfigError("--full-model applies to a ROSS rotor (a config with [rotor_model])", "--full-model")
        from rubdyn.model.ross import unreduced

        cfg = unreduced(cfg)
    lo = speed_value(cfg, start, "--start", rpm, default=CAMPBELL_START)
    hi = speed_value(cfg, stop, "--stop", rpm, default=CAMPBELL_STOP)
    if not hi > lo:
        given = {
            name: f"{value:g}" if value is not None else "its default"
            for name, value in (("start", start), ("stop", stop))
        }
        raise ConfigError(f"--stop must be > --start, got {given['stop']} <= {given['start']}", "--stop")
    if not 1 <= modes <= 200:
        raise ConfigError(f"--modes must be within [1, 200], got {shown(modes)}", "--modes")
    if step is None:
        speeds = np.linspace(lo, hi, DEFAULT_POINTS)
    else:
        dw = speed_value(cfg, step, "--step", rpm, step=True)
        intervals = (hi - lo) / dw + 1e-9  # a float: a tiny step gives more speeds than an int prints sensibly
        if not intervals < MAX_POINTS:
            count = f"{intervals + 1:.3g}" if math.isfinite(intervals) else "more than 1e308"
            raise ConfigError(f"--step {step:g} gives {count} speeds; at most {MAX_POINTS}", "--step")
        speeds = lo + dw * np.arange(int(np.floor(intervals)) + 1)
    from rubdyn.config.units import SECONDS_PER_MINUTE, is_physical

    ds = campbell_diagram(cfg, speeds, modes)
    si = is_physical(ds)
    notes = out if output_format is OutputFormat.table else err  # csv and json: stdout holds the rows only
    if "rotor_reduction_summary" in ds.attrs:
        print_reduction(ds.attrs, notes)
    if ds.attrs.get("rotor_reduction", "none") != "none":
        from rubdyn.analysis.campbell import reduction_error

        errors = reduction_error(cfg, speeds)
        for name, e in errors.items():
            ds.attrs[f"reduction_error_{name}"] = e
        notes.print(
            "unbalance response error at the stations over these speeds: "
            + ", ".join(f"{name} {e:.2g}" for name, e in errors.items()),
            highlight=False,
        )
    from rubdyn.analysis.campbell import log_decrement

    ross = "critical_whirl_ross" in ds
    fields = (
        [Field("speed_rpm", "rpm", fmt), Field("frequency_hz", "Hz", fmt)] if si else [Field("speed", "speed", fmt)]
    )
    fields += [Field("mode", "mode"), Field("whirl", "whirl")]
    if ross:
        fields.append(Field("whirl_ross", "ROSS"))
    fields += [
        Field("damping_ratio", "zeta", lambda v: fmt(v, 4)),
        Field("log_decrement", "log dec.", lambda v: fmt(v, 4)),
    ]
    rows = []
    for k in range(ds.sizes["critical"]):
        zeta = float(ds.critical_damping_ratio.values[k])
        speed = float(ds.critical_speed.values[k])
        row = {"speed_rpm": speed, "frequency_hz": speed / SECONDS_PER_MINUTE} if si else {"speed": speed}
        row.update(mode=int(ds.critical_mode.values[k]), whirl=str(ds.critical_whirl.values[k]))
        if ross:
            row.update(whirl_ross=str(ds.critical_whirl_ross.values[k]))
        row.update(damping_ratio=zeta, log_decrement=float(log_decrement(zeta)))
        rows.append(row)
    print_rows("critical speeds (damped frequency = 1x)", fields, rows, output_format)
    if ds.sizes["critical"] == 0:
        notes.print("no mode crosses the 1x line in this speed range", highlight=False)
    if out_path is not None:
        from rubdyn.io import provenance, write_netcdf

        ds.attrs.update(provenance(cfg))
        write_netcdf(ds, out_path)
        notes.print(f"wrote {out_path}", highlight=False)
    if plot is not None:
        from rubdyn.plots.campbell import campbell_figure
        from rubdyn.plots.style import save_figure

        save_figure(campbell_figure(ds), plot)
        notes.print(f"wrote {plot}", highlight=False)
