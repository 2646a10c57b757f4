"""Measurements on the validation's data: speed intervals, the ensemble's spreads, peaks, runaway bands,
contact, regimes, spectral lines, stator share, orbit jumps, chaos.

A point that does not settle is an ensemble of perturbed starts
(`rubdyn.analysis.ensemble`); each measure is the members' mean and half
their range (`Spread`), and a comparison is decided only beyond it
(`_exceeds`, docs/theory.md §7.3). The names with a leading underscore are
private to `rubdyn.validation`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from rubdyn.analysis.ensemble import MEMBER_DIM
from rubdyn.io import config_from_dataset
from rubdyn.validation.thresholds import HYSTERESIS, JUMP_RANGE, JUMP_RATIO, LINE_LEVEL, RUNAWAY_REACH

# --- measurements on the data ----------------------------------------------------------------------


def _step(ds: xr.Dataset) -> float:
    speeds = ds.speed.values
    return float(speeds[1] - speeds[0]) if speeds.size > 1 else 0.0


def _intervals(speeds, step: float) -> list[tuple[float, float]]:
    """Sorted speeds grouped into intervals of neighbouring grid points."""
    speeds = sorted(float(s) for s in speeds)
    if not speeds:
        return []
    parts, lo, prev = [], speeds[0], speeds[0]
    for s in speeds[1:]:
        if s - prev > 1.5 * step:
            parts.append((lo, prev))
            lo = s
        prev = s
    parts.append((lo, prev))
    return parts


def _format_intervals(parts: list[tuple[float, float]]) -> str:
    if not parts:
        return "none"
    return ", ".join(f"{a:.3g}" if a == b else f"{a:.3g}-{b:.3g}" for a, b in parts)


def _ranges(speeds: list[float], step: float) -> str:
    return _format_intervals(_intervals(speeds, step))


def _gaps(parts: list[tuple[float, float]], step: float) -> list[tuple[float, float]]:
    """The grid speeds between consecutive intervals."""
    return [(round(hi + step, 10), round(lo - step, 10)) for (_, hi), (lo, _) in zip(parts, parts[1:])]


# --- the ensemble of a point: its members' values, their mean and spread -----------------------------


def _cube(ds: xr.Dataset, var: str) -> np.ndarray:
    """``var`` as an array on (member, direction, speed, ...): one member and one direction if it has none."""
    da = ds[var]
    values = np.asarray(da.values)
    if MEMBER_DIM not in da.dims:
        values = values[None]
    if "direction" not in da.dims:
        values = values[:, None]
    return values


def _n_members(ds: xr.Dataset) -> int:
    return int(ds.sizes.get(MEMBER_DIM, 1))


@dataclass(frozen=True)
class Spread:
    """A quantity over the ensemble's members: their mean and half their range (the quoted uncertainty)."""

    value: float
    half: float = 0.0

    @classmethod
    def of(cls, values) -> Spread:
        values = np.asarray(values, dtype=float)
        values = values[np.isfinite(values)]
        if not values.size:
            return cls(math.nan)
        return cls(float(values.mean()), float(values.max() - values.min()) / 2.0)

    @property
    def lo(self) -> float:
        return self.value - self.half

    @property
    def hi(self) -> float:
        return self.value + self.half

    def text(self) -> str:
        return f"{self.value:.3g}" + (f" +- {self.half:.2g}" if self.half > 0.0 else "")


def _exceeds(a: Spread, b: Spread, ratio: float = 1.0, margin: float = 0.0) -> bool | None:
    """Whether ``a > ratio * b + margin`` beyond both spreads: True, False, or None (not distinguishable)."""
    if not (math.isfinite(a.value) and math.isfinite(b.value)):
        return None
    if a.lo > ratio * b.hi + margin:
        return True
    if a.hi <= ratio * b.lo + margin:
        return False
    return None


def _envelope_members(ds: xr.Dataset, var: str) -> np.ndarray:
    """Max over the directions of ``var`` per member and speed (NaN where no direction has a value)."""
    return np.fmax.reduce(_cube(ds, var).astype(float), axis=1)


def _envelope(ds: xr.Dataset, var: str) -> np.ndarray:
    """The ensemble mean of `_envelope_members` at each speed (over the members with a bounded value)."""
    values = _envelope_members(ds, var)
    finite = np.isfinite(values)
    total = np.where(finite, values, 0.0).sum(axis=0)
    count = finite.sum(axis=0)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def _envelope_half(ds: xr.Dataset, var: str) -> np.ndarray:
    """Half the range over the bounded members of `_envelope_members` at each speed (0 for one member)."""
    values = _envelope_members(ds, var)
    finite = np.isfinite(values)
    hi = np.where(finite, values, -np.inf).max(axis=0)
    lo = np.where(finite, values, np.inf).min(axis=0)
    return np.where(finite.any(axis=0), (hi - lo) / 2.0, np.nan)


def _runaway_counts(ds: xr.Dataset) -> np.ndarray:
    """At each speed, the most members of one direction that ran away (dry whip)."""
    return (_cube(ds, "regime") == "runaway").sum(axis=0).max(axis=0)


def _runaway_speeds(ds: xr.Dataset) -> np.ndarray:
    """Speeds where some member of some direction ran away."""
    return ds.speed.values[_runaway_counts(ds) > 0]


def _sure_runaway_speeds(ds: xr.Dataset) -> np.ndarray:
    """Speeds where every member of some direction ran away."""
    return ds.speed.values[_runaway_counts(ds) == _n_members(ds)]


def _runaway_bands(ds: xr.Dataset) -> list[tuple[float, float]]:
    """Intervals of speed where some member of some direction ran away."""
    return _intervals(_runaway_speeds(ds), _step(ds))


def _bands_near(bands: list[tuple[float, float]], speed: float, step: float) -> list[tuple[float, float]]:
    reach = RUNAWAY_REACH * step + 1e-9
    return [(lo, hi) for lo, hi in bands if lo - reach <= speed <= hi + reach]


def _inside(speeds: np.ndarray, bands) -> np.ndarray:
    return np.array([any(lo - 1e-9 <= s <= hi + 1e-9 for lo, hi in bands) for s in speeds], dtype=bool)


def runaway_text(ds: xr.Dataset, bands=None) -> str:
    """Where ``ds`` runs away in every start and where only in some ("k of n starts"), within ``bands``."""
    speeds, counts, n = ds.speed.values, _runaway_counts(ds), _n_members(ds)
    keep = counts > 0 if bands is None else (counts > 0) & _inside(speeds, bands)
    sure, some = keep & (counts == n), keep & (counts < n)
    step = _step(ds)
    parts = []
    if sure.any():
        parts.append(f"runs away (dry whip) over {_ranges(speeds[sure], step)}")
    if some.any():
        pieces = []
        for lo, hi in _intervals(speeds[some], step):
            k = counts[some & (speeds >= lo - 1e-9) & (speeds <= hi + 1e-9)]
            ks = f"{k.min()}" if k.min() == k.max() else f"{k.min()}-{k.max()}"
            pieces.append(f"{_format_intervals([(lo, hi)])} ({ks} of {n} starts)")
        parts.append(f"{'and ' if parts else ''}may run away over {', '.join(pieces)}")
    return " ".join(parts) if parts else "none"


@dataclass(frozen=True)
class Peak:
    """The largest value of a response over speed, with the runaway bands that make it unbounded.

    ``value``: the ensemble's mean and spread at the peak; ``around``: the speeds whose value is as
    high within the spreads (with half a grid step either side, the resolution of a location);
    ``runaway``: bands within `RUNAWAY_REACH` grid steps of the peak, where some start runs away
    (the maximum is then unbounded there); ``elsewhere``: the other runaway bands of the same data;
    ``band_text``: their description in every start or some; ``undamped``: the response has no
    damping, so its peak value is set by the speed grid.
    """

    speed: float
    value: Spread
    around: tuple[float, float] = (math.nan, math.nan)
    runaway: tuple[tuple[float, float], ...] = ()
    elsewhere: tuple[tuple[float, float], ...] = ()
    undamped: bool = False
    near_text: str = ""
    far_text: str = ""

    @property
    def unbounded(self) -> bool:
        return bool(self.runaway)

    def text(self) -> str:
        if not math.isfinite(self.speed):
            return "no bounded response"
        if self.unbounded:
            out = f"max UNBOUNDED: {self.near_text}, next to the bounded peak at {self.speed:.3g}"
        else:
            out = f"peak at {self.speed:.3g} (max {self.value.text()})"
            lo, hi = self.around
            if hi - lo > _LOCATION_SLACK:
                out += f", as high within the spread over {lo:.3g}-{hi:.3g}"
            if self.undamped:
                out += ", undamped: the peak value is set by the speed grid"
        if self.elsewhere:
            out += f"; also {self.far_text}"
        return out


_LOCATION_SLACK = 1e-9  # speeds equal to this are one grid point
ALSO_LABEL = "on the sweep's grid"  # the runaway bands a peak takes from another dataset (an orbit grid's sweep)


def _peak(ds: xr.Dataset, var: str, undamped: bool = False, also: tuple[xr.Dataset, ...] = ()) -> Peak:
    """The peak of ``var`` over speed and directions; runaway bands from ``ds`` and the datasets ``also``."""
    values, halves = _envelope(ds, var), _envelope_half(ds, var)
    sources = (ds, *also)
    if not np.isfinite(values).any():
        bands = tuple(sorted({b for src in sources for b in _runaway_bands(src)}))
        far = "; ".join(runaway_text(src) for src in sources if _runaway_bands(src))
        return Peak(math.nan, Spread(math.nan), elsewhere=bands, undamped=undamped, far_text=far)
    i = int(np.nanargmax(values))
    speed = float(ds.speed.values[i])
    top = Spread(float(values[i]), float(halves[i]))
    level = np.where(np.isfinite(values), values + halves, -np.inf)
    close_speeds = ds.speed.values[level >= top.lo]
    around = (float(close_speeds.min()), float(close_speeds.max()))
    near, far, near_text, far_text = set(), set(), [], []
    for k, src in enumerate(sources):
        bands = _runaway_bands(src)
        close = _bands_near(bands, speed, _step(src))
        other = [b for b in bands if b not in close]
        near.update(close)
        far.update(other)
        where = f"{ALSO_LABEL}: " if k else ""
        if close:
            near_text.append(where + runaway_text(src, close))
        if other:
            far_text.append(where + runaway_text(src, other))
    return Peak(
        speed,
        top,
        around,
        tuple(sorted(near)),
        tuple(sorted(far - near)),
        undamped,
        "; ".join(near_text),
        "; ".join(far_text),
    )


def _undamped_wing(ds: xr.Dataset) -> bool:
    """The ``paper`` formulation's wing has no damping term unless ``wing.zeta`` is set."""
    cfg = config_from_dataset(ds)
    return cfg.formulation == "paper" and cfg.wing.zeta == 0.0


@dataclass(frozen=True)
class Contact:
    """Where the rotor touches the stator (any start and direction, or the response ran away)."""

    intervals: tuple[tuple[float, float], ...]
    length: float

    def text(self) -> str:
        return f"{_format_intervals(list(self.intervals))} ({self.length:.3g} of speed)"


def _contact(ds: xr.Dataset) -> Contact:
    touching = (np.nan_to_num(_cube(ds, "contact_fraction").astype(float)) > 0).any(axis=(0, 1))
    touching |= _runaway_counts(ds) > 0
    step = _step(ds)
    return Contact(tuple(_intervals(ds.speed.values[touching], step)), float(touching.sum() * step))


MIXED = "mixed"  # the ensemble label of a point whose members' labels differ


def _labels(ds: xr.Dataset) -> np.ndarray:
    """The regime of each (direction, speed) in every member, or `MIXED` where the members differ."""
    regimes = _cube(ds, "regime").astype(str)
    same = (regimes == regimes[:1]).all(axis=0)
    return np.where(same, regimes[0], MIXED)


def _regimes(ds: xr.Dataset) -> dict[str, int]:
    names, counts = np.unique(_labels(ds), return_counts=True)
    return {str(n): int(c) for n, c in zip(names, counts)}


def _hysteresis(ds: xr.Dataset, rel: float = HYSTERESIS) -> list[float]:
    """Speeds where up and down sweeps differ by more than ``rel`` in max |rotor| (both periodic in every start)."""
    converged = (_cube(ds, "converged") == 1).all(axis=0)
    rotor = _cube(ds, "rotor_max")[0].astype(float)
    up, down = list(ds.direction.values).index("up"), list(ds.direction.values).index("down")
    periodic = converged[up] & converged[down]
    diff = np.abs(rotor[up] - rotor[down]) > rel * np.maximum(rotor[up], rotor[down])
    return [float(s) for s in ds.speed.values[periodic & diff]]


def _spectral_lines(ds: xr.Dataset, part: str = "rotor") -> Spread:
    """Mean number of full-spectrum bins above `LINE_LEVEL`, away from the synchronous lines +-1 x Omega,
    per member: their mean and spread.

    The synchronous lines are left out because the ``paper`` wing, a linear
    oscillator driven at Omega, adds only them to the absolute motion.
    """
    away = ~np.isclose(np.abs(ds.order.values), 1.0)
    means = []
    for spectrum in _cube(ds, f"{part}_spectrum").astype(float):
        spectrum = spectrum.reshape(-1, spectrum.shape[-1])
        rows = np.isfinite(spectrum).all(axis=1)
        if rows.any():
            means.append(float((spectrum[rows][:, away] > LINE_LEVEL).sum(axis=1).mean()))
    return Spread.of(means)


def _stator_share(ds: xr.Dataset, relative: bool = False) -> Spread:
    """Median over the points in contact of max |stator| / max |rotor|, absolute or relative to the wing,
    per member: their mean and spread."""
    suffix = "_rel_max" if relative else "_max"
    shares = []
    for rotor, stator, contact in zip(
        _cube(ds, f"rotor{suffix}").astype(float),
        _cube(ds, f"stator{suffix}").astype(float),
        _cube(ds, "contact_fraction").astype(float),
    ):
        rotor, stator = rotor.ravel(), stator.ravel()
        ok = (contact.ravel() > 0) & np.isfinite(rotor) & np.isfinite(stator) & (rotor > 0)
        if ok.any():
            shares.append(float(np.median(stator[ok] / rotor[ok])))
    return Spread.of(shares)


def _has_wing(ds: xr.Dataset) -> bool:
    return "wing_max" in ds and bool(np.isfinite(ds.wing_max.values).any())


def _share_text(ds: xr.Dataset, against: Spread | None = None) -> str:
    """The stator share, against the no-wing one if given, and relative to the wing where there is one."""
    out = _stator_share(ds).text() + (f" against {against.text()}" if against is not None else "")
    if _has_wing(ds) and "stator_rel_max" in ds:
        out += f"; relative to the wing {_stator_share(ds, relative=True).text()}"
    return out


@dataclass(frozen=True)
class Jump:
    """Fig. 4: max rotor amplitude of the orbit grid over `JUMP_RANGE` and its peak over the whole grid."""

    speeds: tuple[float, ...]
    amplitudes: tuple[Spread, ...]
    largest_step: Spread  # largest ratio of neighbouring amplitudes over JUMP_RANGE, within the spreads
    peak: Peak
    interior: bool | None  # the peak lies inside the grid (or the response runs away there): a maximum

    @property
    def jumps(self) -> bool | None:
        return _exceeds(self.largest_step, Spread(JUMP_RATIO), margin=-_LOCATION_SLACK)

    def text(self) -> str:
        values = ", ".join(a.text() for a in self.amplitudes)
        lo, hi = JUMP_RANGE
        return f"{lo:g}..{hi:g}: {values} (largest step x{self.largest_step.text()}); over the grid: {self.peak.text()}"


def _ratio(a: Spread, b: Spread) -> Spread:
    """``a / b`` and the spread of its bounds (the larger over the smaller, so at least 1)."""
    big, small = (a, b) if a.value >= b.value else (b, a)
    value = big.value / small.value
    lo = big.lo / small.hi if small.hi > 0 else math.nan
    hi = big.hi / small.lo if small.lo > 0 else math.inf
    return Spread(value, max(value - lo, hi - value))


def _jump(orbits: xr.Dataset, sweep_ds: xr.Dataset | None = None) -> Jump:
    amplitude, half = _envelope(orbits, "rotor_max"), _envelope_half(orbits, "rotor_max")
    speeds = orbits.speed.values
    lo, hi = JUMP_RANGE
    inside = (speeds >= lo - 1e-9) & (speeds <= hi + 1e-9)
    a = [Spread(float(v), float(h)) for v, h in zip(amplitude[inside], half[inside])]
    ratios = [_ratio(x, y) for x, y in zip(a[1:], a[:-1]) if x.value > 0 and y.value > 0]
    ratios = [r for r in ratios if math.isfinite(r.value)]
    largest = max(ratios, key=lambda r: r.value) if ratios else Spread(math.nan)
    peak = _peak(orbits, "rotor_max", also=(sweep_ds,) if sweep_ds is not None else ())
    if peak.unbounded:
        interior = True
    elif not math.isfinite(peak.speed):
        interior = False
    else:
        first, last = peak.around
        inner = speeds[0] < first and last < speeds[-1]
        interior = True if inner else (False if not speeds[0] < peak.speed < speeds[-1] else None)
    return Jump(tuple(float(s) for s in speeds[inside]), tuple(a), largest, peak, interior)


@dataclass(frozen=True)
class Chaos:
    """Where a sweep is chaotic (the largest Lyapunov exponent positive beyond its uncertainty) and how strongly.

    ``intervals``/``length``: where every start of some direction is chaotic; ``some``/``some_length``:
    where at least one is; ``exponent``: the ensemble's exponent where it is largest (NaN: no chaos).
    """

    intervals: tuple[tuple[float, float], ...]
    length: float  # speed range, grid points times the step
    some: tuple[tuple[float, float], ...]
    some_length: float
    exponent: Spread
    at: float  # ... and its speed

    @property
    def extent(self) -> Spread:
        """The chaotic speed range, between every start chaotic and some."""
        return Spread((self.length + self.some_length) / 2.0, (self.some_length - self.length) / 2.0)

    def text(self) -> str:
        if not self.some:
            return "none"
        out = f"{_format_intervals(list(self.intervals))} ({self.length:.3g} of speed)" if self.intervals else "none"
        if self.some != self.intervals:
            out += f"; in some starts {_format_intervals(list(self.some))} ({self.some_length:.3g} of speed)"
        return out

    def strongest(self) -> str:
        return "none" if not self.some else f"{self.exponent.text()} at {self.at:.3g}"


def _chaos(ds: xr.Dataset) -> Chaos:
    chaotic = _cube(ds, "regime") == "chaotic"
    n = _n_members(ds)
    sure = (chaotic.sum(axis=0) == n).any(axis=0)
    some = chaotic.any(axis=(0, 1))
    step = _step(ds)
    if not some.any():
        return Chaos((), 0.0, (), 0.0, Spread(math.nan), math.nan)
    lyapunov = np.where(chaotic, _cube(ds, "lyapunov").astype(float), np.nan)
    count = chaotic.sum(axis=0)
    mean = np.where(count > 0, np.nansum(lyapunov, axis=0) / np.maximum(count, 1), -np.inf)
    j, i = np.unravel_index(int(np.argmax(mean)), mean.shape)
    speeds = ds.speed.values
    return Chaos(
        tuple(_intervals(speeds[sure], step)),
        float(sure.sum() * step),
        tuple(_intervals(speeds[some], step)),
        float(some.sum() * step),
        Spread.of(lyapunov[:, j, i]),
        float(speeds[i]),
    )


def _label_sets(ds: xr.Dataset) -> tuple[set[str], set[str]]:
    """Regime labels that some point has in every start, and those that some start has anywhere."""
    labels = _labels(ds)
    every = {str(x) for x in np.unique(labels)} - {MIXED}
    anywhere = {str(x) for x in np.unique(_cube(ds, "regime").astype(str))}
    return every, anywhere


def _runaway_start(ds: xr.Dataset) -> Spread:
    """Where the response starts to run away: between the lowest speed some start runs away and the
    lowest every start does (the lowest some does, if none does in every start)."""
    some, sure = _runaway_speeds(ds), _sure_runaway_speeds(ds)
    first = float(some.min())
    last = float(sure.min()) if sure.size else first
    return Spread((first + last) / 2.0, (last - first) / 2.0)


def _runaway_length(ds: xr.Dataset) -> Spread:
    """The speed range that runs away: between every start and some."""
    step = _step(ds)
    lo, hi = _sure_runaway_speeds(ds).size * step, _runaway_speeds(ds).size * step
    return Spread((lo + hi) / 2.0, (hi - lo) / 2.0)


def _location(peak: Peak) -> Spread:
    """A peak's location: the span of its ``around`` speeds (compared with a margin of half a grid step)."""
    lo, hi = peak.around
    return Spread((lo + hi) / 2.0, (hi - lo) / 2.0)
