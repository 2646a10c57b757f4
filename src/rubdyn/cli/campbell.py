"""`rubdyn campbell`: whirl frequencies over speed, critical speeds and damping (a thin layer over `rubdyn.analysis.campbell`)."""

from __future__ import annotations

from typing import Annotated

import typer

from rubdyn.cli.common import (
    ConfigArg,
    RpmFlag,
    StartOpt,
    StopOpt,
    check_outputs,
    flag_errors,
    fmt,
    load,
    out,
    out_option,
    plot_option,
    print_reduction,
    speed_value,
)
from rubdyn.errors import ConfigError

#: speeds of the diagram when --step is not given
DEFAULT_POINTS = 101
#: the most speeds a diagram takes
MAX_POINTS = 20001


@flag_errors
def campbell(
    config: ConfigArg = None,
    start: StartOpt = 0.05,
    stop: StopOpt = 2.0,
    step: Annotated[
        float | None,
        typer.Option(help=f"Speed step, > 0 (rpm with --rpm; default: {DEFAULT_POINTS} speeds).", show_default=False),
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
) -> None:
    """Campbell diagram: the damped natural frequencies over the shaft speed, with the 1x line.

    At each speed the linear system without contact (the rotor's gyroscopic terms and speed-dependent
    bearings at that speed, docs/theory.md §15) gives its modes: damped frequency, damping ratio,
    log decrement and whirl (forward with the shaft, backward, planar). The critical speeds, where a
    mode's frequency crosses the 1x line, are listed with their whirl and damping.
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
    lo = speed_value(cfg, start, "--start", rpm)
    hi = speed_value(cfg, stop, "--stop", rpm)
    if not hi > lo:
        raise ConfigError(f"--stop must be > --start, got {stop:g} <= {start:g}", "--stop")
    if not 1 <= modes <= 200:
        raise ConfigError(f"--modes must be within [1, 200], got {modes}", "--modes")
    if step is None:
        speeds = np.linspace(lo, hi, DEFAULT_POINTS)
    else:
        dw = speed_value(cfg, step, "--step", rpm)
        count = int(np.floor((hi - lo) / dw + 1e-9)) + 1
        if count > MAX_POINTS:
            raise ConfigError(f"--step {step:g} gives {count} speeds; at most {MAX_POINTS}", "--step")
        speeds = lo + dw * np.arange(count)
    ds = campbell_diagram(cfg, speeds, modes)
    si = "speed_rpm" in ds.coords
    if "rotor_reduction_summary" in ds.attrs:
        print_reduction(ds.attrs)
    if ds.attrs.get("rotor_reduction", "none") != "none":
        from rubdyn.analysis.campbell import reduction_error

        errors = reduction_error(cfg, speeds)
        for name, e in errors.items():
            ds.attrs[f"reduction_error_{name}"] = e
        out.print(
            "unbalance response error at the stations over these speeds: "
            + ", ".join(f"{name} {e:.2g}" for name, e in errors.items()),
            highlight=False,
        )
    from rich.table import Table

    table = Table(title="critical speeds (damped frequency = 1x)")
    ross = "critical_whirl_ross" in ds
    for col in ("speed", *(("rpm", "Hz") if si else ()), "mode", "whirl", *(("ROSS",) if ross else ()), "zeta"):
        table.add_column(col, justify="right")
    table.add_column("log dec.", justify="right")
    for k in range(ds.sizes["critical"]):
        zeta = float(ds.critical_damping_ratio.values[k])
        cells = [fmt(float(ds.critical_speed.values[k]))]
        if si:
            r = float(ds.critical_speed_rpm.values[k])
            cells += [fmt(r), fmt(r / 60.0)]
        from rubdyn.analysis.campbell import log_decrement

        cells += [str(int(ds.critical_mode.values[k])), str(ds.critical_whirl.values[k])]
        cells += [str(ds.critical_whirl_ross.values[k])] if ross else []
        cells.append(fmt(zeta, 4))
        cells.append(fmt(float(log_decrement(zeta)), 4))
        table.add_row(*cells)
    out.print(table)
    if ds.sizes["critical"] == 0:
        out.print("no mode crosses the 1x line in this speed range", highlight=False)
    if out_path is not None:
        from rubdyn.io import provenance, write_netcdf

        ds.attrs.update(provenance(cfg))
        write_netcdf(ds, out_path)
        out.print(f"wrote {out_path}", highlight=False)
    if plot is not None:
        from rubdyn.plots.campbell import campbell_figure
        from rubdyn.plots.style import save_figure

        save_figure(campbell_figure(ds), plot)
        out.print(f"wrote {plot}", highlight=False)
