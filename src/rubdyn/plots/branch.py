"""Figure of a harmonic-balance branch (`rubdyn.continuation`), optionally with a time-integration sweep on top.

Max ``|rotor|``, ``|stator|`` and ``|wing|`` against speed, one panel each:
stable stretches solid, unstable dashed (dotted grey where stability was
not computed), bifurcations marked by type, and the points of a sweep
Dataset (variables ``rotor_max`` ... on ``speed`` and, optionally,
``direction``) drawn as markers. Colours follow `rubdyn.plots.style`.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from rubdyn.config import units
from rubdyn.io import check_sweep_dataset
from rubdyn.plots.style import ROTOR, STATOR, WING, length_unit, pyplot, speed_label

BODIES = (("rotor_max", "max |rotor|", ROTOR), ("stator_max", "max |stator|", STATOR), ("wing_max", "max |wing|", WING))
BIFURCATION_STYLE = {
    "fold": dict(marker="o", color="black", label="fold"),
    "branch-point": dict(marker="^", color="tab:purple", label="branch point"),
    "period-doubling": dict(marker="s", color="tab:red", label="period doubling"),
    "neimark-sacker": dict(marker="D", color="tab:cyan", label="Neimark-Sacker"),
}
SWEEP_MARKERS = {"up": ">", "down": "<", "cold": "."}
#: bifurcations of one kind closer in speed than this share one marker (labelled with their number)
CLUSTER_SPEED_TOL = 0.01
#: drawing order: the time-integration overlay beneath the branch, the markers on top
Z_OVERLAY, Z_BRANCH, Z_MARKERS = 1, 3, 4


def clusters(speeds: np.ndarray, tol: float = CLUSTER_SPEED_TOL) -> list[np.ndarray]:
    """Indices of ``speeds`` grouped into clusters: sorted, a gap of more than ``tol`` starts a new one."""
    if speeds.size == 0:
        return []
    order = np.argsort(speeds, kind="stable")
    breaks = np.flatnonzero(np.diff(speeds[order]) > tol) + 1
    return np.split(order, breaks)


def _runs(labels: np.ndarray) -> list[tuple[int, int, str]]:
    """Maximal runs ``(first, last, label)`` of equal labels, each sharing its end point with the next."""
    runs = []
    start = 0
    for i in range(1, labels.size + 1):
        if i == labels.size or labels[i] != labels[start]:
            runs.append((start, min(i, labels.size - 1), str(labels[start])))
            start = i
    return runs


def branch_figure(ds: xr.Dataset, overlay: xr.Dataset | None = None):
    """The branch figure of a continuation Dataset (and a sweep ``overlay``).

    A general system's branch (docs/theory.md §14) gets a last panel with
    every station's largest normal force along the branch.
    """
    plt = pyplot()
    bodies = [b for b in BODIES if b[0] in ds and np.any(np.isfinite(ds[b[0]].values))]
    per_station = "station_normal_force_max" in ds and "station" in ds.dims
    rows = len(bodies) + int(per_station)
    fig, axes = plt.subplots(
        rows, 1, figsize=(11, 2.6 * rows + 1.0), sharex=True, constrained_layout=True, squeeze=False
    )
    axes = axes[:, 0]
    a = ds.attrs
    title = (
        f"{a.get('formulation', '?')}: harmonic balance, {a.get('harmonics', '?')} harmonics, "
        f"stability {a.get('stability_method', '?')}"
    )
    if a.get("stopped_early"):
        title += f"\nstopped early at {a.get('stop_speed', float('nan')):.4g}: {a.get('stop_reason', '')}"
    fig.suptitle(title, fontsize=9)
    speed = ds.speed.values
    labels = ds.stability.values.astype(str) if "stability" in ds else np.full(speed.size, "unknown")
    unit = length_unit(ds)
    if overlay is not None:
        check_sweep_dataset(overlay)
    for ax, (name, label, color) in zip(axes, bodies):
        values = ds[name].values
        drawn = set()
        for first, last, lab in _runs(labels):
            seg = slice(first, last + 1)
            style = {"stable": "-", "unstable": "--"}.get(lab, ":")
            key = lab if lab in ("stable", "unstable") else "stability unknown"
            ax.plot(
                speed[seg],
                values[seg],
                style,
                color=color if lab != "unknown" else "0.5",
                lw=1.5,
                zorder=Z_BRANCH,
                label=f"HB {key}" if key not in drawn else None,
            )
            drawn.add(key)
        if "bifurcation" in ds.dims and ds.sizes["bifurcation"]:
            _bifurcation_markers(ax, ds, name)
        if overlay is not None and name in overlay:
            var = overlay[name]
            directions = var["direction"].values if "direction" in var.dims else [None]
            for direction in directions:
                series = var.sel(direction=direction) if direction is not None else var
                marker = SWEEP_MARKERS.get(str(direction), "x")
                ax.plot(
                    series["speed"].values,
                    series.values,
                    ls="none",
                    marker=marker,
                    ms=3.5,
                    color="0.55",
                    alpha=0.6,
                    zorder=Z_OVERLAY,
                    label=f"time integration ({direction})" if direction is not None else "time integration",
                )
        ax.set_ylabel(f"{label} [{unit}]")
        ax.grid(True, lw=0.3)
        # right of the axes: inside, the legend would cover the branch
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    if per_station:
        _station_panel(axes[-1], ds, labels)
    axes[-1].set_xlabel(speed_label(ds))
    return fig


def _station_panel(ax, ds: xr.Dataset, labels: np.ndarray) -> None:
    """Every station's largest normal force along the branch, in its own colour (dashed where unstable)."""
    speed = ds.speed.values
    force = ds.station_normal_force_max.transpose(..., "station").values
    for k, station in enumerate(ds.station.values):
        named = False
        for first, last, lab in _runs(labels):
            seg = slice(first, last + 1)
            style = {"stable": "-", "unstable": "--"}.get(lab, ":")
            ax.plot(speed[seg], force[seg, k], style, color=f"C{k % 10}", lw=1.2, label=None if named else str(station))
            named = True
    ax.set_ylabel(f"max normal force [{ds.station_normal_force_max.attrs.get('units', 'k_r * h-units')}]")
    ax.grid(True, lw=0.3)
    ax.legend(
        loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False, title="station (dashed: unstable)"
    )


def _bifurcation_markers(ax, ds: xr.Dataset, name: str) -> None:
    """One marker per cluster of bifurcations of a kind (`clusters`), numbered with how many it stands for.

    A branch through a rub range can hold hundreds of detected bifurcations
    within a few hundredths of speed; one marker each would bury the branch.
    """
    kinds = ds.bifurcation_type.values.astype(str)
    speeds = ds.bifurcation_speed.values
    near = units.normalised(ds).bifurcation_speed.values  # the clusters' tolerance is a normalised speed
    values = ds[f"bifurcation_{name}"].values
    for kind, style in BIFURCATION_STYLE.items():
        sel = np.flatnonzero(kinds == kind)
        if not sel.size:
            continue
        groups = clusters(near[sel])
        xs = np.array([np.median(speeds[sel[g]]) for g in groups])
        ys = np.array([np.nanmedian(values[sel[g]]) if np.isfinite(values[sel[g]]).any() else np.nan for g in groups])
        label = style["label"] + (
            f": {sel.size} in {len(groups)} cluster{'s' if len(groups) > 1 else ''} (number: how many)"
            if len(groups) < sel.size
            else f": {sel.size}"
        )
        ax.plot(
            xs,
            ys,
            ls="none",
            marker=style["marker"],
            color=style["color"],
            mfc="none",
            ms=6,
            mew=1.2,
            zorder=Z_MARKERS,
            label=label,
        )
        for g, x, y in zip(groups, xs, ys):
            if g.size > 1 and np.isfinite(y):
                ax.annotate(
                    str(g.size),
                    (x, y),
                    xytext=(4, 4),
                    textcoords="offset points",
                    fontsize=6,
                    color=style["color"],
                    zorder=Z_MARKERS,
                )
