"""Figures of a speed ramp (docs/theory.md §11): waterfall map and speed envelope.

They draw the Datasets of `rubdyn.post.waterfall.waterfall` and
`rubdyn.post.waterfall.envelope` with the conventions of `rubdyn.plots.style`
(rotor blue, stator green, wing orange, a returned Figure that
`rubdyn.plots.style.save_figure` writes).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr

from rubdyn.config import units
from rubdyn.io import check_sweep_dataset
from rubdyn.plots.style import DIMENSIONLESS, ROTOR, STATOR, WING, cell_edges, length_unit, pyplot

PART_COLOURS = {"rotor": ROTOR, "stator": STATOR, "wing": WING}
SWEEP_STYLE = {
    "up": dict(color="0.15", ls="--", marker="", label="sweep up"),
    "down": dict(color="0.45", ls=":", marker="", label="sweep down"),
    "cold": dict(color="0.2", ls="", marker=".", label="sweep cold starts"),
}
FREQUENCY_LABEL = f"whirl frequency omega/omega_r (backward < 0 < forward) {DIMENSIONLESS}"


def _title(ds: xr.Dataset, what: str) -> str:
    return f"{ds.attrs.get('formulation', '?')}, {ds.attrs.get('profile', 'ramp')}: {what}"


def _order_label(k: float) -> str:
    return f"{k:g}x"


def waterfall_figure(
    wf: xr.Dataset,
    orders: Sequence[float] = (1, -1, 2, -2, 3),
    y: str = "speed",
    dynamic_range: float = 80.0,
    max_frequency: float | None = None,
):
    """Waterfall map of a ramp: signed whirl frequency across, speed (or time) up, colour = dB.

    ``y = "speed"`` puts the window-centre speed ``Omega/omega_r`` on the
    vertical axis and needs it monotonic over the windows (a run-down or a
    run-up); ``y = "time"`` uses the window-centre time and suits any
    profile. Dashed white lines are the orders ``omega = k Omega`` for
    ``k`` in ``orders``, labelled ``kx``; the halves left and right of zero
    are marked backward and forward whirl. Colours span ``dynamic_range`` dB
    below the highest level; ``max_frequency`` limits the frequency axis
    (default: the band of the Dataset).
    """
    if y not in ("speed", "time"):
        raise ValueError(f"y must be 'speed' or 'time', got {y!r}")
    if wf.attrs.get("analysis") != "waterfall" or "level_db" not in wf:
        raise ValueError("waterfall_figure needs the Dataset of rubdyn.post.waterfall.waterfall (variable 'level_db')")
    speed = wf.speed.values.astype(float)
    vertical = wf[y].values.astype(float)
    if vertical.size > 1 and not ((np.diff(vertical) > 0).all() or (np.diff(vertical) < 0).all()):
        raise ValueError(
            "the window-centre speed is not strictly monotonic (a profile that goes up and down, or holds a speed): draw it with y='time'"
        )
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 6), constrained_layout=True)
    frequency = wf.frequency.values
    F, V = np.meshgrid(cell_edges(frequency), cell_edges(vertical))
    db = wf.level_db.values
    top = float(np.nanmax(db)) if np.isfinite(db).any() else 0.0
    mesh = ax.pcolormesh(F, V, db, shading="flat", vmin=top - dynamic_range, vmax=top, cmap="viridis", rasterized=True)
    fmax = float(max_frequency) if max_frequency is not None else float(np.abs(frequency).max())
    ax.set_xlim(-fmax, fmax)
    low, high = float(np.min(V)), float(np.max(V))
    physical = units.is_physical(wf)
    per_speed = 1.0 / units.SECONDS_PER_MINUTE if physical else 1.0  # the order k Omega: rpm/60 Hz per rpm
    for k in orders:
        line = k * speed * per_speed
        inside = np.abs(line) <= fmax
        if not inside.any():
            continue
        ax.plot(line, vertical, color="w", ls="--", lw=0.8, alpha=0.8)
        end = np.flatnonzero(inside)[np.argmax(vertical[inside])]
        ax.annotate(
            _order_label(k),
            (line[end], vertical[end]),
            xytext=(3, -2),
            textcoords="offset points",
            va="top",
            color="w",
            fontsize=8,
            fontweight="bold",
        )
    ax.axvline(0.0, color="w", lw=0.5, alpha=0.6)
    ax.set_ylim(low, high)
    band = ax.get_xaxis_transform()
    box = dict(boxstyle="round", fc="white", alpha=0.7, lw=0)
    ax.text(-0.5 * fmax, 0.02, "backward whirl", transform=band, ha="center", va="bottom", fontsize=9, bbox=box)
    ax.text(0.5 * fmax, 0.02, "forward whirl", transform=band, ha="center", va="bottom", fontsize=9, bbox=box)
    ax.set_xlabel(
        f"whirl frequency (backward < 0 < forward) [{wf.frequency.attrs['units']}]" if physical else FREQUENCY_LABEL
    )
    if y == "speed":
        ax.set_ylabel(
            f"shaft speed at the window centre [{wf.speed.attrs['units']}]"
            if physical
            else f"Omega/omega_r at the window centre {DIMENSIONLESS}"
        )
    else:
        ax.set_ylabel(f"time at the window centre [{wf.time.attrs['units'] if physical else '1/omega_r'}]")
    window = wf.attrs.get("window_length", float("nan"))
    ax.set_title(
        _title(
            wf,
            f"{wf.attrs.get('part', '')} waterfall (window {window:.4g}{' s' if physical else ''}, overlap {100 * wf.attrs.get('overlap', 0):.0f} %; dashed: k Omega)",
        )
    )
    fig.colorbar(mesh, ax=ax, label=f"level [dB re 1 {length_unit(wf)}]")
    return fig


def _speed_axis(env: xr.Dataset) -> str:
    if units.is_physical(env):
        return f"instantaneous shaft speed [{env.speed.attrs['units']}]"
    return f"instantaneous speed Omega/omega_r {DIMENSIONLESS}"


def envelope_figure(env: xr.Dataset, sweep: xr.Dataset | None = None):
    """Ramp envelope against instantaneous speed: one panel each for rotor, stator and (if present) wing.

    The envelope is drawn in the part's colour; with a wing, the rotor and
    stator motions relative to the wing are added as thin dashed lines. With
    ``sweep`` (a `rubdyn.sweep` Dataset on ``direction``, ``speed``) the
    steady-state ``rotor_max`` / ``stator_max`` / ``wing_max`` of each
    direction are overlaid in grey, so the lag and overshoot of the ramp
    against the quasi-static branches show.
    """
    if env.attrs.get("analysis") != "ramp envelope" or not ("rotor_max" in env or "node_max" in env):
        raise ValueError("envelope_figure needs the Dataset of rubdyn.post.waterfall.envelope (variable 'rotor_max')")
    if sweep is not None:
        check_sweep_dataset(sweep)
    if "node_max" in env:
        return _general_envelope_figure(env, sweep)
    parts = [p for p in ("rotor", "stator", "wing") if f"{p}_max" in env]
    plt = pyplot()
    fig, axes = plt.subplots(
        len(parts), 1, figsize=(11, 2.6 * len(parts) + 0.8), sharex=True, squeeze=False, constrained_layout=True
    )
    unit = length_unit(env)
    direction = env.attrs.get("ramp_direction", "")
    speed = env.speed.values
    for ax, part in zip(axes[:, 0], parts):
        colour = PART_COLOURS[part]
        ax.plot(
            speed,
            env[f"{part}_max"].values,
            color=colour,
            lw=1.5,
            label=f"ramp envelope ({direction})" if direction else "ramp envelope",
        )
        if f"{part}_rel_max" in env:
            ax.plot(
                speed,
                env[f"{part}_rel_max"].values,
                color=colour,
                lw=0.8,
                ls="--",
                alpha=0.8,
                label="relative to the wing",
            )
        if sweep is not None and f"{part}_max" in sweep and np.isfinite(sweep[f"{part}_max"].values).any():
            for d in sweep.direction.values:
                style = dict(SWEEP_STYLE.get(str(d), dict(color="0.5", ls="-.", marker="", label=f"sweep {d}")))
                ax.plot(sweep.speed.values, sweep[f"{part}_max"].sel(direction=d).values, lw=1.0, ms=3, **style)
        ax.set_ylabel(f"max |{part}| [{unit}]")
        ax.grid(True, lw=0.3)
        # right of the axes: inside, the legend would cover the peak or the run-up
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    axes[-1, 0].set_xlabel(_speed_axis(env))
    axes[0, 0].set_title(_title(env, f"envelope over the ramp ({env.sizes['speed']} speed bins)"))
    return fig


def _general_envelope_figure(env: xr.Dataset, sweep: xr.Dataset | None):
    """`envelope_figure` of a general system: every node's amplitude, then every station's normal force.

    With ``sweep`` (a general system's sweep, ``node_max`` on ``direction x
    speed x node``) each node's steady amplitude is overlaid as thin dashed
    lines in the node's colour.
    """
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(11, 6.0), sharex=True, constrained_layout=True)
    unit = length_unit(env)
    speed = env.speed.values
    for k, node in enumerate(env.node.values):
        colour = f"C{k % 10}"
        axes[0].plot(speed, env.node_max.sel(node=node).values, color=colour, lw=1.5, label=str(node))
        if sweep is not None and "node_max" in sweep and node in sweep.node.values:
            for d in sweep.direction.values:
                axes[0].plot(
                    sweep.speed.values, sweep.node_max.sel(direction=d, node=node).values, color=colour, lw=0.7, ls="--"
                )
    for k, station in enumerate(env.station.values):
        axes[1].plot(
            speed,
            env.station_normal_force_max.sel(station=station).values,
            color=f"C{k % 10}",
            lw=1.5,
            label=str(station),
        )
    axes[0].set_ylabel(f"max |node| [{unit}]")
    axes[1].set_ylabel(f"max normal force [{env.station_normal_force_max.attrs.get('units', '')}]")
    for ax in axes:
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    if sweep is not None:
        axes[0].text(1.01, 0.0, "dashed: steady sweep", transform=axes[0].transAxes, fontsize=8, va="bottom")
    axes[1].set_xlabel(_speed_axis(env))
    axes[0].set_title(_title(env, f"envelope over the ramp ({env.sizes['speed']} speed bins), per node and station"))
    return fig
