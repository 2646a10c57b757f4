"""Rainflow cycle counting and Miner damage of the support loads (docs/theory.md §17).

Each support load (`rubdyn.post.loads.mount_loads`) is counted by rainflow
(ASTM E1049-85, the maintained ``rainflow`` package) per component: ``x``,
``y`` and the magnitude. Damage is load based: the user gives the S-N curve
of the mount in load terms (`rubdyn.config.fatigue.Fatigue`, eq. 61) and it
is applied to each cycle's load amplitude ``S = range/2``; there is no
mean-load correction (the cycle means are kept in the histogram, unused by
the damage). Miner's rule sums ``n_i/N(S_i)`` over the cycles (eq. 62).

The analysed record is one window of the settled windmilling state, which is
periodic or statistically stationary, so its damage rate is that of the whole
diversion: damage per hour is the window's damage times ``3600 / T_w`` and
the diversion's is that rate times its duration (eq. 63). For a periodic
record this is exact when the window is counted as a closed loop (its start
joined to its end, as in one period of a periodic signal): the record is
rotated to start at its largest value, so rainflow leaves no half cycles and
``k`` windows give exactly ``k`` times the cycles of one.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import rainflow
import xarray as xr

from rubdyn.config import units
from rubdyn.config.checks import check_count, check_flag
from rubdyn.config.fatigue import DIVERSION_MINUTES_MAX, Fatigue
from rubdyn.config.schema import config_from_dict
from rubdyn.errors import ConfigError, RubdynError, shown
from rubdyn.io import config_from_dataset
from rubdyn.post.loads import _loads_of

SECONDS_PER_HOUR = 3600.0
MINUTES_PER_HOUR = 60.0
COMPONENTS = ("x", "y", "magnitude")
#: the load variable of each counted component
COMPONENT_VARIABLES = {"x": "load_x", "y": "load_y", "magnitude": "load_magnitude"}
#: the default numbers of range and mean bins of the cycle histogram
RANGE_BINS = 32
MEAN_BINS = 16
#: at most this many range (and mean) bins: the histogram holds range x mean bins per support and component
MAX_BINS = 1000
#: relative spread of the time steps below which a record counts as uniformly sampled
UNIFORM_RTOL = 1e-6
#: the analyses whose record is one steady window (counted as a closed loop by default)
STEADY_ANALYSES = ("time response",)


def fatigue_curve(value: Any) -> Fatigue:
    """``value`` as a `Fatigue` S-N curve (a model, or a dict of the ``[fatigue]`` keys); ConfigError otherwise.

    A dict is validated as a config's ``[fatigue]`` table, so its errors are
    those of a config file (``sn_curve: fatigue.slope = 0.0: ...``).
    """
    if isinstance(value, Fatigue):
        return value
    if not isinstance(value, dict):
        raise ConfigError(f"sn_curve = {shown(value)}: must be a [fatigue] table (slope, reference_load, ...)")
    return config_from_dict({"fatigue": value}, "sn_curve").fatigue


def count_cycles(series: np.ndarray, closed: bool = False) -> np.ndarray:
    """Rainflow cycles of one load history as rows ``(range, mean, count)`` (count 1 or 0.5), by ASTM E1049-85.

    ``closed=True`` counts the record as one period of a periodic signal:
    it is rotated to start (and end) at its largest value, so every cycle is
    whole and the counts of ``k`` repeated periods are ``k`` times those of one.
    """
    x = np.asarray(series, dtype=float)
    if x.ndim != 1:
        raise ValueError("a load history must be one-dimensional")
    if not np.all(np.isfinite(x)):
        raise RubdynError("the load history is not finite (a failed run?): it has no rainflow cycles")
    if x.size < 2:
        return np.zeros((0, 3))
    if closed:
        top = int(np.argmax(x))
        x = np.concatenate([x[top:], x[:top], x[top : top + 1]])
    rows = [(r, m, c) for r, m, c, _, _ in rainflow.extract_cycles(x)]
    return np.array(rows, dtype=float).reshape(-1, 3)


def miner_damage(cycles: np.ndarray, curve: Fatigue) -> float:
    """Miner's sum ``sum n_i / N(S_i)`` (eq. 62) of rainflow cycles ``(range, mean, count)``, ``S = range/2``."""
    if cycles.size == 0:
        return 0.0
    return float(np.sum(cycles[:, 2] * curve.damage_per_cycle(0.5 * cycles[:, 0])))


def _window_seconds(loads: xr.Dataset, closed: bool, seconds: float) -> float:
    """The analysed window's length in seconds; a closed window also spans its last step back to the start."""
    t = loads.time.values.astype(float)
    if t.size < 2:
        raise RubdynError("fatigue needs a load history of at least two samples")
    steps = np.diff(t)
    span = t[-1] - t[0]
    if closed:
        if np.ptp(steps) > UNIFORM_RTOL * np.mean(steps):
            raise RubdynError("a closed (periodic) window must be sampled uniformly in time; give closed=False")
        span += float(np.mean(steps))
    return span * seconds


def _seconds(loads: xr.Dataset, omega_r: float | None) -> float:
    """One unit of the loads' time in seconds: 1 for loads in physical units, else ``1/omega_r`` of the argument."""
    if units.is_physical(loads):
        if omega_r is not None:
            raise ConfigError(
                f"omega_r = {shown(omega_r)}: these loads are in physical units (time in s) already; leave it out",
                "omega_r",
            )
        return 1.0
    if omega_r is not None:
        if not (isinstance(omega_r, (int, float)) and np.isfinite(omega_r) and omega_r > 0):
            raise ConfigError(f"omega_r = {shown(omega_r)}: must be a finite number > 0 (rad/s)", "omega_r")
        return 1.0 / float(omega_r)
    raise ConfigError(
        "damage per hour needs the time scale: the config is normalised (time in 1/omega_r); use a "
        "[dimensional] config or a general config in SI units, or give omega_r (rad/s)",
        "omega_r",
    )


def _edges(values: np.ndarray, count: int, low: float | None = None) -> np.ndarray:
    """``count`` equal bins from ``low`` (else the smallest value) to the largest value (a zero span widened)."""
    lo = float(np.min(values)) if low is None else low
    hi = float(np.max(values)) if values.size else lo
    if values.size == 0 or hi <= lo:
        hi = lo + max(abs(lo), 1.0)
    return np.linspace(lo, hi, count + 1)


def _curve_of(loads: xr.Dataset, sn_curve: Any) -> Fatigue:
    if sn_curve is not None:
        return fatigue_curve(sn_curve)
    cfg = config_from_dataset(loads)
    if cfg.fatigue is None:
        raise ConfigError(
            "fatigue needs an S-N curve: give sn_curve or a [fatigue] table in the config "
            "(slope, reference_load, reference_cycles)",
            "sn_curve",
        )
    return cfg.fatigue


def fatigue(
    ds_or_loads: xr.Dataset,
    sn_curve: Fatigue | dict | None = None,
    duration: float | None = None,
    *,
    closed: bool | None = None,
    range_bins: int = RANGE_BINS,
    mean_bins: int = MEAN_BINS,
    omega_r: float | None = None,
) -> xr.Dataset:
    """Rainflow histograms and Miner damage of every support load, per hour and over a diversion (docs/theory.md §17).

    ``ds_or_loads`` is a time-history dataset of rubdyn or its
    `rubdyn.mount_loads`, or the path of a result file holding one. ``sn_curve`` is a `rubdyn.config.fatigue.Fatigue`
    or a dict of the ``[fatigue]`` keys (default: the config's ``[fatigue]``
    table), in the unit of the loads (N for dimensional and SI configs).
    ``duration`` is the diversion in minutes (default: the curve's
    ``diversion_minutes``, 180). ``closed`` counts the record as one period
    of a periodic signal (default: for a steady time response, not for a
    ramp or an event). ``omega_r`` (rad/s) gives the time scale of a
    normalised config, which has none. ``range_bins`` and ``mean_bins``
    are whole numbers from 1 to `MAX_BINS`.

    Returns a Dataset on ``support`` x ``component`` (``x``, ``y``,
    ``magnitude``) with ``damage_window``, ``damage_per_hour`` and
    ``diversion_damage`` (Miner sums, eq. 62-63), ``cycles_per_hour`` and
    ``largest_amplitude``, and the rainflow histogram ``cycles`` on
    ``range_bin`` x ``mean_bin`` (cycle counts of the window; per support,
    the bin edges ``range_low``/``range_high`` from 0 to the largest range
    and ``mean_low``/``mean_high`` over the means of its cycles).
    """
    for name, count in (("range_bins", range_bins), ("mean_bins", mean_bins)):
        check_count(count, name, 1, MAX_BINS, "bins")
    if closed is not None:
        closed = check_flag(closed, "closed")
    loads = _loads_of(ds_or_loads, "ds_or_loads")
    curve = _curve_of(loads, sn_curve)
    minutes = curve.diversion_minutes if duration is None else duration
    if not (isinstance(minutes, (int, float)) and np.isfinite(minutes) and 0 < minutes <= DIVERSION_MINUTES_MAX):
        raise ConfigError(
            f"duration = {shown(minutes)}: a diversion must last a time within (0, {DIVERSION_MINUTES_MAX:g}] minutes",
            "duration",
        )
    if closed is None:
        closed = loads.attrs.get("source_analysis", loads.attrs.get("analysis")) in STEADY_ANALYSES
    window = _window_seconds(loads, closed, _seconds(loads, omega_r))
    per_hour = SECONDS_PER_HOUR / window
    supports = [str(s) for s in loads.support.values]
    n_s, n_c = len(supports), len(COMPONENTS)
    damage = np.zeros((n_s, n_c))
    cycles_total = np.zeros((n_s, n_c))
    largest = np.zeros((n_s, n_c))
    histogram = np.zeros((n_s, n_c, range_bins, mean_bins))
    range_edges = np.zeros((n_s, range_bins + 1))
    mean_edges = np.zeros((n_s, mean_bins + 1))
    for i, support in enumerate(supports):
        histories = [loads[COMPONENT_VARIABLES[c]].sel(support=support).values for c in COMPONENTS]
        if not all(np.all(np.isfinite(h)) for h in histories):
            damage[i] = cycles_total[i] = largest[i] = np.nan
            continue
        counted = [count_cycles(h, closed) for h in histories]
        everything = np.concatenate(counted)
        range_edges[i] = _edges(everything[:, 0], range_bins, low=0.0)
        mean_edges[i] = _edges(everything[:, 1], mean_bins)
        for j, cycles in enumerate(counted):
            damage[i, j] = miner_damage(cycles, curve)
            cycles_total[i, j] = cycles[:, 2].sum()
            largest[i, j] = 0.5 * cycles[:, 0].max() if cycles.size else 0.0
            histogram[i, j], _, _ = np.histogram2d(
                cycles[:, 0], cycles[:, 1], bins=(range_edges[i], mean_edges[i]), weights=cycles[:, 2]
            )
    unit = loads["load_magnitude"].attrs.get("units", "")
    per_support = ("support", "component")
    data = {
        "damage_window": (
            per_support,
            damage,
            {"quantity": "dimensionless", "long_name": "Miner damage of the analysed window"},
        ),
        "damage_per_hour": (per_support, damage * per_hour, {"units": "1/h", "long_name": "Miner damage per hour"}),
        "diversion_damage": (
            per_support,
            damage * per_hour * minutes / MINUTES_PER_HOUR,
            {"quantity": "dimensionless", "long_name": f"Miner damage of a {minutes:g} min diversion"},
        ),
        "cycles_per_hour": (per_support, cycles_total * per_hour, {"units": "1/h", "long_name": "rainflow cycles"}),
        "largest_amplitude": (per_support, largest, {"units": unit, "long_name": "largest cycle amplitude"}),
        "cycles": (
            ("support", "component", "range_bin", "mean_bin"),
            histogram,
            {"quantity": "dimensionless", "long_name": "rainflow cycles of the window per load range and mean bin"},
        ),
    }
    coords = {
        "support": supports,
        "component": ("component", list(COMPONENTS), {"long_name": "counted load: x, y or the magnitude"}),
        "range_low": (("support", "range_bin"), range_edges[:, :-1], {"units": unit, "long_name": "load range"}),
        "range_high": (("support", "range_bin"), range_edges[:, 1:], {"units": unit}),
        "mean_low": (("support", "mean_bin"), mean_edges[:, :-1], {"units": unit, "long_name": "cycle mean load"}),
        "mean_high": (("support", "mean_bin"), mean_edges[:, 1:], {"units": unit}),
    }
    out = xr.Dataset(data, coords=coords)
    out.attrs = {k: v for k, v in loads.attrs.items() if k != "analysis"}
    out.attrs.update(
        {
            "analysis": "fatigue",
            "sn_curve": curve.describe(),
            "sn_slope": curve.slope,
            "sn_reference_load": curve.reference_load,
            "sn_reference_cycles": curve.reference_cycles,
            "sn_endurance_limit": np.nan if curve.endurance_limit is None else curve.endurance_limit,
            "diversion_minutes": float(minutes),
            "window_seconds": window,
            "closed_window": int(closed),
            "damage_convention": "load-based Basquin S-N on the cycle amplitude range/2, no mean-load correction",
        }
    )
    return out
