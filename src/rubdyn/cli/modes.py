"""`rubdyn modes`: the linear natural frequencies, damping ratios and whirl without contact, as a table.

Registered in `rubdyn.cli.app`; the model and analysis layers are imported
inside the functions only.
"""

from __future__ import annotations

import math
from typing import Annotated

import typer

from rubdyn.cli.common import (
    ConfigArg,
    Field,
    FormulationOpt,
    OutputFormat,
    RpmFlag,
    check_outputs,
    err,
    flag_errors,
    format_option,
    out,
    out_option,
    plot_option,
    print_rows,
    speed_value,
)
from rubdyn.cli.common import load as _load
from rubdyn.errors import ConfigError

#: modes whose natural frequencies differ by less than this (relative, at least absolute) share a row
SAME_FREQUENCY = 1e-9
#: modes whose damping ratios differ by less than this share a row
SAME_DAMPING = 1e-9
#: a damping ratio smaller than this in magnitude is shown as 0
ZERO_DAMPING = 1e-12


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
    rows = _rows(ds, result, dim)
    print_rows(f"linear modes (no contact): {cfg.formulation}", _fields(dim), rows, output_format)
    _remarks(cfg, fe, set(ds.whirl.values), notes)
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


def _fields(dim: bool) -> list[Field]:
    """The table's columns (csv and json keys); the Hz and rpm columns with a physical config."""
    fields = [
        Field("natural_frequency", "w_n/w_r", lambda v: f"{v:.6g}"),
        Field("damped_frequency", "w_d/w_r", lambda v: f"{v:.6g}"),
        Field("damping_ratio", "zeta", lambda v: f"{0.0 if abs(v) < ZERO_DAMPING else v:.4g}"),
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
    return fields


def _rows(ds, result, dim: bool) -> list[dict]:
    """One row per group of modes equal in frequency, damping and whirl (normalised ``ds``; Hz from ``result``)."""
    from rubdyn.config import units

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
            and abs(wn[j] - wn[k]) < SAME_FREQUENCY * max(1, wn[k])
            and abs(zeta[j] - zeta[k]) < SAME_DAMPING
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
    return rows


def _remarks(cfg, fe: bool, whirls: set, notes) -> None:
    """What the table needs said: a ROSS rotor's reduction, planar modes of anisotropic supports, the paper's wing."""
    if fe:
        from rubdyn.cli.common import print_reduction
        from rubdyn.model.assembly import assemble_at
        from rubdyn.model.ross import reduction_of

        print_reduction(reduction_of(cfg, assemble_at).attrs(), notes)
    anisotropic = any(
        f[0] != f[1]
        for f in (cfg.rotor.stiffness_xy, cfg.rotor.damping_xy, cfg.stator.stiffness_xy, cfg.stator.damping_xy)
    )
    if anisotropic and "planar" in whirls:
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
