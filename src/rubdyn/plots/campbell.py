"""The Campbell diagram figure and the mode shape along a finite-element shaft (docs/theory.md §15)."""

from __future__ import annotations

import numpy as np

from rubdyn.analysis.campbell import ROTOR_PART
from rubdyn.config import units
from rubdyn.plots.style import pyplot

WHIRL_STYLE = {
    "forward": dict(color="tab:blue", marker="^", label="forward whirl"),
    "backward": dict(color="tab:red", marker="v", label="backward whirl"),
    "planar": dict(color="0.4", marker="o", label="planar"),
}
SYNCHRONOUS_STYLE = dict(color="black", ls="--", lw=1.0, label="1x (synchronous)")
#: the critical speeds (1x crossings) by the whirl of the mode crossed: an unbalance drives forward whirl
#: hard, backward whirl only through anisotropy, so a reader must tell them apart
CROSSING_STYLE = {
    "forward": dict(marker="o", color="tab:blue", label="critical speed, forward whirl"),
    "backward": dict(marker="s", color="tab:red", label="critical speed, backward whirl"),
    "planar": dict(marker="D", color="0.3", label="critical speed, planar mode"),
}


#: the colour of the names of the structure modes at the right edge, and their least spacing (share of the axis)
STRUCTURE_LABEL_COLOUR = "0.25"
LABEL_GAP = 0.035


def campbell_figure(ds, title: str | None = None):
    """Damped frequencies over speed, coloured by whirl, with the 1x line and the critical speeds marked.

    In rpm and Hz for a config in physical units, else in ``omega_ref`` units.
    Marker size grows with the damping ratio's smallness: a lightly damped
    mode is drawn larger.
    """
    plt = pyplot()
    si = units.is_physical(ds)
    x = ds.speed.values
    y = ds.damped_frequency.values
    to_y = (1.0 / units.SECONDS_PER_MINUTE) if si else 1.0  # the 1x line: a speed in rpm is rpm/60 Hz
    fig, ax = plt.subplots(figsize=(9.0, 4.8), layout="constrained")
    whirl = ds.whirl.values
    for kind, style in WHIRL_STYLE.items():
        mask = whirl == kind
        if mask.any():
            xs = np.broadcast_to(x[:, None], y.shape)[mask]
            ax.scatter(xs, y[mask], s=10, marker=style["marker"], color=style["color"], label=style["label"])
    ax.plot(x, x * to_y, **SYNCHRONOUS_STYLE)
    crit = ds.critical_speed.values
    kinds = ds.critical_whirl.values if "critical_whirl" in ds else np.full(crit.shape, "forward")
    for kind, style in CROSSING_STYLE.items():
        mask = kinds == kind
        if mask.any():
            ax.plot(crit[mask], crit[mask] * to_y, ls="", mfc="none", mew=1.4, ms=9, **style)
    top = np.nanmax(y) if np.isfinite(y).any() else 1.0
    ax.set_ylim(0.0, 1.05 * top)
    ax.set_xlim(x.min(), x.max())
    _name_structure_modes(ax, ds, y)
    ax.set_xlabel("shaft speed [rpm]" if si else "shaft speed Omega/omega_ref [-]")
    ax.set_ylabel("damped natural frequency [Hz]" if si else "damped frequency omega/omega_ref [-]")
    ax.set_title(title or "Campbell diagram")
    ax.grid(alpha=0.3)
    # below the axes: the right edge names the structure modes
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, fontsize=8, frameon=False)
    return fig


def _name_structure_modes(ax, ds, y: np.ndarray) -> None:
    """Name, at the right edge, every mode that is not the rotor's (a wing or airframe mode, the casing, ...)."""
    if "mode_part" not in ds:
        return
    parts = ds.mode_part.values[-1]
    named = sorted(
        (y[-1, k], str(p)) for k, p in enumerate(parts) if p not in ("", ROTOR_PART) and np.isfinite(y[-1, k])
    )
    low, high = ax.get_ylim()
    gap = LABEL_GAP * (high - low)
    placed = -np.inf
    for value, part in named:
        placed = max(value, placed + gap)  # stacked upwards where two names would overlap
        ax.annotate(
            part,
            (1.0, placed),
            xycoords=("axes fraction", "data"),
            xytext=(3, 0),
            textcoords="offset points",
            va="center",
            fontsize=7,
            color=STRUCTURE_LABEL_COLOUR,
        )


def mode_shape_figure(positions: np.ndarray, shapes: np.ndarray, labels: list[str], title: str | None = None):
    """The forward/backward whirl radius of each mode along the shaft (``shapes``: nodes x modes, complex x + i y)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.0), layout="constrained")
    for k, label in enumerate(labels):
        ax.plot(positions, np.abs(shapes[:, k]), marker=".", label=label)
    ax.set_xlabel("axial position along the shaft [m]")
    ax.set_ylabel("whirl radius |x + i y| (normalised) [-]")
    ax.set_title(title or "mode shapes along the shaft")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig
