"""The figure of a speed sweep: amplitude-speed curves per direction, contact fraction, the largest
Lyapunov exponent where it was computed, regime strip."""

from __future__ import annotations

import numpy as np
import xarray as xr

from rubdyn.config import units
from rubdyn.plots.style import (
    CATEGORY,
    DIMENSIONLESS,
    DIRECTION_STYLE,
    REGIME_COLOURS,
    add_regime_key,
    length_unit,
    pyplot,
    speed_label,
)

#: how a speed whose response has no amplitude is drawn on the amplitude panels: regime -> label
NO_AMPLITUDE = {"runaway": "unbounded (runaway)", "failed": "failed (no result)"}
#: the hatch of each sweep direction's bands (two directions that both run away cross-hatch)
DIRECTION_HATCH = {"up": "////", "down": "\\\\", "cold": "...."}


def _speed_edges(speeds: np.ndarray) -> np.ndarray:
    """Edges of the speed cells centred on ``speeds`` (the regime strip's and the unbounded bands')."""
    if speeds.size > 1:
        return np.concatenate([[speeds[0]], 0.5 * (speeds[1:] + speeds[:-1]), [speeds[-1]]])
    return np.array([speeds[0] - 0.005, speeds[0] + 0.005])


def _unbounded_bands(ax, ds: xr.Dataset) -> None:
    """Hatched speed intervals where a direction ran away or failed, across the panel's full height.

    Such a point has no amplitude: a marker at 0 would read as no response exactly
    where the response is unbounded, so the speed interval is shaded and labelled instead.
    """
    edges = _speed_edges(ds.speed.values)
    for j, direction in enumerate(ds.direction.values):
        for regime, label in NO_AMPLITUDE.items():
            for n, i in enumerate(np.flatnonzero(ds.regime.values[j] == regime)):
                ax.axvspan(
                    edges[i],
                    edges[i + 1],
                    facecolor="none",
                    edgecolor=REGIME_COLOURS[regime],
                    hatch=DIRECTION_HATCH[str(direction)],
                    lw=0,
                    label=f"{label}, {direction}" if n == 0 else None,
                )


def _regime_strip(ax, ds: xr.Dataset) -> None:
    """Colour bands of the regime label along speed, one row per direction."""
    edges = _speed_edges(ds.speed.values)
    for j, _direction in enumerate(ds.direction.values):
        for i, regime in enumerate(ds.regime.values[j]):
            ax.axvspan(
                edges[i],
                edges[i + 1],
                ymin=j / ds.sizes["direction"],
                ymax=(j + 1) / ds.sizes["direction"],
                color=REGIME_COLOURS.get(str(regime), "white"),
                lw=0,
            )
    ax.set_yticks((np.arange(ds.sizes["direction"]) + 0.5) / ds.sizes["direction"])
    ax.set_yticklabels([str(d) for d in ds.direction.values])
    ax.set_ylim(0, 1)
    ax.set_ylabel(f"regime {CATEGORY}", fontsize=8)


def _exponent_panel(ax, ds: xr.Dataset) -> None:
    """The largest Lyapunov exponent with its uncertainty (3 sigma bars: the chaos threshold) per direction."""
    from rubdyn.post.regimes import CHAOS_SIGMAS

    ax.axhline(0.0, color="0.5", lw=0.6)
    for j, direction in enumerate(ds.direction.values):
        style = dict(DIRECTION_STYLE[str(direction)])
        style["ls"] = ""
        style["marker"] = "o" if str(direction) != "down" else "s"
        ax.errorbar(
            ds.speed.values,
            ds.lyapunov.values[j],
            yerr=CHAOS_SIGMAS * ds.lyapunov_spread.values[j],
            **style,
            ms=3,
            lw=0.8,
            capsize=1.5,
        )
    ax.set_ylabel(f"largest Lyapunov\nexponent [{ds.lyapunov.attrs['units'] if units.is_physical(ds) else 'omega_r'}]")
    ax.grid(True, lw=0.3)


#: the rows of a general system's sweep figure: one line per station (docs/theory.md §14)
STATION_ROWS = (
    ("station_gap_max", "max |d|"),
    ("station_normal_force_max", "max normal force"),
    ("station_contact_fraction", "contact fraction"),
)
STATION_MARKERS = ("o", "s", "^", "v", "D", "P", "X", "*")


def _curves(ds: xr.Dataset, name: str, j: int) -> list[tuple[np.ndarray, str, dict]]:
    """``(values, label suffix, extra style)`` of the lines of row ``name`` for direction ``j``: one per station."""
    if "station" not in ds[name].dims:
        return [(ds[name].values[j], "", {})]
    return [
        (ds[name].values[j, :, k], f", {station}", {"marker": STATION_MARKERS[k % len(STATION_MARKERS)]})
        for k, station in enumerate(ds.station.values)
    ]


def sweep_figure(ds: xr.Dataset):
    """Amplitude-speed curves of a sweep (up, down, cold), contact fraction and regime strip.

    For a general system (a ``station`` dimension) the rows are the gap,
    normal force and contact fraction of every station, one line each.
    """
    plt = pyplot()
    if "station" in ds.dims:
        rows = list(STATION_ROWS)
    else:
        has_wing = bool(np.isfinite(ds.wing_max.values).any())
        rows = [("rotor_max", "max |rotor|"), ("stator_max", "max |stator|")]
        if has_wing:
            rows.append(("wing_max", "max |wing|"))
        rows.append(("contact_fraction", "contact fraction"))
    if "lyapunov" in ds and np.isfinite(ds.lyapunov.values).any():
        rows.append(("lyapunov", "largest Lyapunov exponent"))
    heights = [3] * len(rows) + [0.6]
    fig, axes = plt.subplots(
        len(rows) + 1,
        1,
        figsize=(10.5, 2.1 * len(rows) + 2.0),
        sharex=True,
        gridspec_kw={"height_ratios": heights},
        constrained_layout=True,
    )
    unit = length_unit(ds)
    for ax, (name, label) in zip(axes, rows):
        if name == "lyapunov":
            _exponent_panel(ax, ds)
            continue
        for j, direction in enumerate(ds.direction.values):
            for values, suffix, extra in _curves(ds, name, j):
                style = {**DIRECTION_STYLE[str(direction)], **extra}
                style["label"] += suffix
                ax.plot(ds.speed.values, values, **style, lw=1.2, ms=3)
        _unbounded_bands(ax, ds)
        if name.endswith("contact_fraction"):
            ax.set_ylabel(f"{label} {DIMENSIONLESS}")
        elif "force" in name:
            ax.set_ylabel(f"{label} [{ds[name].attrs.get('units', '')}]")
        else:
            ax.set_ylabel(f"{label} [{unit}]")
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    axes[0].set_title(f"{ds.attrs['formulation']}: speed sweep ({ds.attrs.get('directions', '')})")
    _regime_strip(axes[-1], ds)
    axes[-1].set_xlabel(speed_label(ds))
    # below the x label, outside every axes: the key never covers data or labels
    add_regime_key(fig, "no data at this speed")
    return fig
