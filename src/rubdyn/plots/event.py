"""The figures of a blade-release event (docs/theory.md §16-§17): speed, torques, rub and support loads
over time, zoomed on the release and on each passage through a natural frequency; and the load envelope.

They draw the Dataset of `rubdyn.analysis.event.event` with the conventions of
`rubdyn.plots.style` and return the Figure (`rubdyn.plots.style.save_figure`
writes it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from rubdyn.config import units
from rubdyn.plots.style import DIMENSIONLESS, ROTOR, STATOR, WING, pyplot

#: the zoom of the release: from this many revolutions (at the release speed) before it ...
RELEASE_BEFORE_REVS = 5
#: ... to this many after it, or to the end of the rub the release starts, whichever is later
RELEASE_AFTER_REVS = 40
#: a passage through a natural frequency is zoomed over the time the speed takes to move by this share of it
PASSAGE_BAND = 0.05
#: at most this many passages get a zoom panel (the first ones after the release)
MAX_PASSAGES = 2
#: force units of the trade, largest first: a panel uses the first whose size its largest value reaches
FORCE_UNITS = (("MN", 1e6), ("kN", 1e3), ("N", 1.0))
#: the zoom windows on the full-run panels
ZOOM_SHADE = dict(color="0.85", lw=0, zorder=0)


@dataclass(frozen=True)
class _Scales:
    """What the figure multiplies stored numbers by, and the labels it then writes."""

    time: float
    speed: float
    torque: float
    force: float
    physical: bool

    @classmethod
    def of(cls, ds: xr.Dataset) -> _Scales:
        f = units.factors(ds)
        return cls(f["time"], f["speed"], f["torque"], f["force"], units.scales_in(ds).physical)

    @property
    def time_label(self) -> str:
        return "time [s]" if self.physical else "time [1/omega_r]"

    @property
    def speed_label(self) -> str:
        return "shaft speed [rpm]" if self.physical else f"Omega/omega_r {DIMENSIONLESS}"

    @property
    def torque_label(self) -> str:
        return "torque on the shaft [N m]" if self.physical else "torque on the shaft [k_r h-units^2]"


def force_unit(values: np.ndarray, physical: bool) -> tuple[str, float]:
    """The unit a force panel is drawn in: MN, kN or N by the largest value (normalised: k_r h-units)."""
    if not physical:
        return "k_r h-units", 1.0
    peak = float(np.nanmax(np.abs(values))) if np.size(values) and np.isfinite(values).any() else 0.0
    return next(((name, size) for name, size in FORCE_UNITS if peak >= size), FORCE_UNITS[-1])


def _normal_forces(ds: xr.Dataset) -> tuple[np.ndarray, list[str]]:
    """The normal force of every station (time x station) and the stations' names."""
    force = ds.normal_force.values
    if force.ndim == 1:
        return force[:, None], ["contact"]
    return force, [str(s) for s in ds.station.values]


def release_window(ds: xr.Dataset) -> tuple[float, float]:
    """The stretch of time (stored units) of the release and of the rub it starts."""
    t = ds.time.values
    release = float(ds.attrs.get("release_time", 0.0))
    speed = float(ds.attrs.get("release_speed", ds.speed.values[0] if ds.speed.size else 1.0))
    revolution = 2.0 * np.pi / max(speed, np.finfo(float).tiny)
    end = release + RELEASE_AFTER_REVS * revolution
    force, _ = _normal_forces(ds)
    touching = (np.nan_to_num(force) > 0).any(axis=1) & (t >= release)
    if touching.any():
        first = int(np.argmax(touching))
        # the end of the first burst of contact after the release
        gaps = np.flatnonzero(~touching[first:])
        last = first + (int(gaps[0]) if gaps.size else touching.size - first) - 1
        end = max(end, float(t[min(last, t.size - 1)]) + 2 * revolution)
    return max(float(t[0]), release - RELEASE_BEFORE_REVS * revolution), min(float(t[-1]), end)


def passages(ds: xr.Dataset) -> list[tuple[float, float, float, float]]:
    """``(natural speed, time, start, end)`` of each passage of the shaft speed through a natural frequency.

    The natural frequencies are the event's ``natural_speeds`` (the linear structure's,
    the speeds a 1x unbalance excites); a passage is a sign change of speed minus that
    frequency after the release, zoomed while the speed is within `PASSAGE_BAND` of it.
    """
    natural = np.atleast_1d(ds.attrs.get("natural_speeds", np.array([])))
    t, w = ds.time.values, ds.speed.values
    release = float(ds.attrs.get("release_time", 0.0))
    found = []
    for wn in natural:
        side = np.sign(w - wn)
        cross = np.flatnonzero((side[1:] * side[:-1] < 0) & (t[1:] > release))
        for k in cross:
            near = np.abs(w - wn) <= PASSAGE_BAND * wn
            lo, hi = k, k + 1
            while lo > 0 and near[lo - 1]:
                lo -= 1
            while hi < t.size - 1 and near[hi + 1]:
                hi += 1
            found.append((float(wn), float(t[k]), float(t[lo]), float(t[hi])))
    return sorted(found, key=lambda p: p[1])[:MAX_PASSAGES]


def _zoom(ax, ds: xr.Dataset, window: tuple[float, float], draw: _Scales, title: str, key: bool) -> None:
    """Normal forces and support loads over one window of time, in one force unit."""
    t = ds.time.values
    inside = (t >= window[0]) & (t <= window[1])
    force, names = _normal_forces(ds)
    force = force[inside] * draw.force
    loads = ds.load_magnitude.values[inside] * draw.force if "load_magnitude" in ds else np.zeros((inside.sum(), 0))
    unit, size = force_unit(np.concatenate([force.ravel(), loads.ravel()]), draw.physical)
    for k, name in enumerate(names):
        ax.plot(t[inside] * draw.time, force[:, k] / size, lw=0.8, label=f"normal force {name}")
    if "load_magnitude" in ds:
        for k, support in enumerate(ds.support.values):
            ax.plot(t[inside] * draw.time, loads[:, k] / size, lw=0.8, ls="--", label=f"load {support}")
    ax.set_title(title, fontsize=8)
    ax.set_xlabel(draw.time_label)
    ax.set_ylabel(f"force [{unit}]")
    ax.grid(True, lw=0.3)
    if key:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)


def event_figure(ds: xr.Dataset):
    """The whole run (speed, torques, normal forces, support loads) above zooms of the release and the passages.

    The full-run panels shade the zoomed windows. Forces are in MN, kN or N by
    their size; the title says the verdict once, in the config's own units.
    """
    plt = pyplot()
    ds = units.normalised(ds)  # drawn from the normalised numbers, labelled in the config's units
    draw = _Scales.of(ds)
    windows = [(release_window(ds), "zoom: the release\nand the rub it starts")]
    crossed = passages(ds)
    for wn, _, start, end in crossed:
        said = f"{wn * draw.speed:.5g} rpm" if draw.physical else f"{wn:.4g}"
        windows.append(((start, end), f"zoom: passage through\nthe natural frequency {said}"))
    has_loads = "load_magnitude" in ds
    rows = 4 if has_loads else 3
    fig = plt.figure(figsize=(10.0, 2.0 * rows + 3.0), constrained_layout=True)
    grid = fig.add_gridspec(rows + 1, len(windows), height_ratios=[1.0] * rows + [1.4])
    full = [fig.add_subplot(grid[0, :])]
    full += [fig.add_subplot(grid[r, :], sharex=full[0]) for r in range(1, rows)]
    t = ds.time.values * draw.time

    ax = full[0]
    ax.plot(t, ds.speed.values * draw.speed, color=ROTOR, lw=1.2, label="shaft speed")
    release = float(ds.attrs.get("release_time", 0.0)) * draw.time
    ax.axvline(release, color="0.4", ls="--", lw=0.8, label="blade release")
    settled = ds.attrs.get("settled_speed", float("nan"))
    if np.isfinite(settled):
        ax.axhline(settled * draw.speed, color=STATOR, ls=":", lw=1.0, label="settled speed")
    for wn, *_ in crossed:
        ax.axhline(wn * draw.speed, color="0.5", ls="-.", lw=0.6)
    ax.set_ylabel(draw.speed_label)
    ax.set_title(f"{ds.attrs.get('formulation', '?')} event: {ds.attrs.get('verdict', '')}", fontsize=9)

    ax = full[1]
    for name, colour in (("air_torque", STATOR), ("rub_torque", WING), ("unbalance_torque", ROTOR)):
        ax.plot(t, ds[name].values * draw.torque, color=colour, lw=0.8, label=name.replace("_", " "))
    ax.set_ylabel(draw.torque_label)

    ax = full[2]
    force, names = _normal_forces(ds)
    unit, size = force_unit(force * draw.force, draw.physical)
    for k, name in enumerate(names):
        ax.plot(t, force[:, k] * draw.force / size, lw=0.7, label=name)
    ax.set_ylabel(f"normal force [{unit}]")

    if has_loads:
        ax = full[3]
        loads = ds.load_magnitude.values * draw.force
        unit, size = force_unit(loads, draw.physical)
        for k, support in enumerate(ds.support.values):
            ax.plot(t, loads[:, k] / size, lw=0.7, label=str(support))
        ax.set_ylabel(f"support load [{unit}]")
    full[-1].set_xlabel(draw.time_label)
    for ax in full[:-1]:
        ax.tick_params(labelbottom=False)
    for ax in full:
        for (start, end), _ in windows:
            ax.axvspan(start * draw.time, end * draw.time, **ZOOM_SHADE)
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    for k, (window, title) in enumerate(windows):
        _zoom(fig.add_subplot(grid[rows, k]), ds, window, draw, title, key=k == len(windows) - 1)
    return fig


def load_envelope_figure(
    env: xr.Dataset,
    *,
    critical_speeds=(),
    limit: float | None = None,
    run_down: bool | None = None,
):
    """The largest load of every support per bin of shaft speed (`rubdyn.post.loads.load_envelope`).

    In the envelope's units (rpm for a physical config). ``critical_speeds`` (the
    same speed units: the natural frequencies a 1x unbalance excites) are drawn as
    vertical lines, ``limit`` (the loads' unit) as a horizontal limit-load line,
    and ``run_down`` marks the sense in which time runs along the speed axis
    (a run-down reads right to left).
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 4.5), constrained_layout=True)
    speed = env.speed_bin.values
    for support in env.support.values:
        ax.plot(speed, env.load_max.sel(support=support).values, lw=1.2, label=str(support))
    low, high = float(np.nanmin(env.speed_low.values)), float(np.nanmax(env.speed_high.values))
    shown = [w for w in np.atleast_1d(critical_speeds) if low <= w <= high]
    for k, w in enumerate(shown):
        ax.axvline(w, color="0.4", ls="-.", lw=0.8, label="natural frequency (1x critical)" if k == 0 else None)
    unit = env.load_max.attrs.get("units", "") if units.is_physical(env) else ""
    if limit is not None:
        ax.axhline(limit, color="tab:red", lw=1.2, label=f"limit load {limit:.4g} {unit}".rstrip())
    if run_down is not None:
        ends = (0.95, 0.6) if run_down else (0.6, 0.95)
        ax.annotate(
            "",
            xy=(ends[1], 0.04),
            xytext=(ends[0], 0.04),
            xycoords="axes fraction",
            arrowprops=dict(arrowstyle="->", color="0.3"),
        )
        ax.text(0.775, 0.07, "time", transform=ax.transAxes, ha="center", fontsize=8, color="0.3")
    physical = units.is_physical(env)
    ax.set_xlabel(f"shaft speed [{env.speed_bin.attrs['units']}]" if physical else f"Omega/omega_r {DIMENSIONLESS}")
    ax.set_ylabel(f"largest support load [{unit}]" if physical else f"largest support load {DIMENSIONLESS}")
    ax.set_yscale("log")
    sense = {True: " (a run-down: time runs right to left)", False: " (a run-up)", None: ""}[run_down]
    ax.set_title(f"support loads: envelope per speed bin{sense}", fontsize=9)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    return fig
