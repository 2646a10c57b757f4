"""`rubdyn reproduce`: the paper's Figs. 3-7 and its claims, for every formulation and both damping conventions.

From the built-in Table 1 defaults, for ``paper``, ``coupled`` and
``rotor-stator`` and for ``stator.damping_convention = "paper"`` and
``"modal"`` (docs/theory.md §3): an up and a down sweep over 0.2..2.0 with
full spectra, and warm-started orbits at 0.4, 0.5, ..., 2.0; and, for the
abstract's claim about rotor non-isotropy, up and down sweeps of
``rotor-stator`` and ``coupled`` with an anisotropic rotor support. Writes the
figures (PNG and PDF), the data behind each (NetCDF, in ``data/``) and
``report.md``: one verdict per statement of the paper and damping convention
(`VERDICTS`), with the measured numbers and the reason, each derived from the
data by the ``_s*`` functions below.

The points of each sweep that do not settle are rerun as a small ensemble of
perturbed starts (`rubdyn.analysis.ensemble`); the report quotes the ensemble's
statistics there and decides a comparison only when its difference exceeds the
combined spread (docs/theory.md §7.3).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from rubdyn.analysis.ensemble import ENSEMBLE_LEVEL, ENSEMBLE_MEMBERS, MEMBER_DIM, ensemble
from rubdyn.analysis.sweep import speed_grid, sweep
from rubdyn.config.schema import Config
from rubdyn.io import config_from_dataset, write_netcdf, write_text

FORMULATIONS = ("paper", "coupled", "rotor-stator")
CONVENTIONS = ("paper", "modal")
START, STOP = 0.2, 2.0
ORBIT_SPEEDS = tuple(np.round(np.arange(0.4, 2.0001, 0.1), 10))
QUICK_SOLVER = {
    "transient_periods": 60,
    "warm_transient_periods": 20,
    "max_transient_periods": 400,
    "record_periods": 32,
    "samples_per_period": 32,
}
QUICK_STEP = 0.05
#: the ensemble of a quick run: its own trajectory and two perturbed starts (a check of the pipeline)
QUICK_MEMBERS = 3
# the extra sweeps for the abstract's rotor non-isotropy: the rotor support 20 % softer in x, 20 % stiffer in y
ANISOTROPIC = "anisotropic"
ANISOTROPIC_ROTOR = {"stiffness_xy": (0.8, 1.2)}
ANISOTROPIC_FORMULATIONS = ("coupled", "rotor-stator")

# verdicts, one per statement and damping convention
REPRODUCED = "reproduced"
DIFFERS = "differs"
CONTRADICTED = "contradicted"
NOT_TESTABLE = "not testable in the paper's model"
INDISTINCT = "not distinguishable at this resolution"
VERDICTS = (REPRODUCED, DIFFERS, CONTRADICTED, NOT_TESTABLE, INDISTINCT)
PLURAL = {DIFFERS: "differ"}

# what the paper states
PAPER_WING_PEAK = 0.75  # Fig. 3: the wing/engine resonance
PAPER_WING_FREQUENCY = 1.370  # the printed wing natural frequency
PAPER_NO_WING_PEAK = 1.2  # the rotor/stator maximum without the wing
# how the statements are judged
PEAK_TOLERANCE = 0.05  # a peak is "near" the paper's speed within this (the paper reads it off a figure)
RUNAWAY_REACH = 2  # a runaway band within this many grid steps of a quoted peak makes the maximum unbounded
JUMP_RANGE = (0.4, 0.8)  # Fig. 4: where the orbits jump with the wing
JUMP_RATIO = 2.0  # a "big jump": one step of the orbit grid at least doubles the max amplitude
LINE_LEVEL = 0.01  # spectral bins counted as lines: amplitude above this (length units, -40 dB re 1)
DENSER_RATIO = 1.2  # a denser spectrum has at least this many times the lines of the other
SHARE_MARGIN = 0.1  # a larger stator share: median stator/rotor amplitude ratio at least 10 % larger
AMPLITUDE_MARGIN = 0.05  # a larger amplitude: at least 5 % larger
HYSTERESIS = 0.05  # up and down sweeps "differ" by more than this share of max |rotor|
ANISOTROPY_VAR = "rotor_rel_max"  # statement 8 compares the rotor amplitude relative to the wing
NON_PERIODIC = ("chaotic", "quasi-periodic", "self-excited-whirl", "undetermined", "runaway")
MORE_CHAOS = 1.5  # "more chaos": chaotic over more than this times the speed range without the wing, plus two steps
STRONGER_CHAOS = 2.0  # "stronger chaos": a largest exponent more than this times the one without the wing
NO_RESPONSE = ("failed", "not-run")  # labels of points without a response: never "new behaviour"


def _config(formulation: str, convention: str, quick: bool, rotor: dict | None = None) -> Config:
    data: dict = {"formulation": formulation, "stator": {"damping_convention": convention}}
    if rotor is not None:
        data["rotor"] = dict(rotor)
    if quick:
        data["solver"] = QUICK_SOLVER
    return Config.model_validate(data)


def run_all(
    step: float,
    quick: bool,
    progress: Callable[[str, int], None] | None = None,
    total: Callable[[str, int], None] | None = None,
    perturbation: float = 0.0,
    members: int = ENSEMBLE_MEMBERS,
):
    """All sweeps and orbit grids, and their ensembles of perturbed starts.

    ``{(formulation, convention): (sweep, orbits)}`` for the Table 1 defaults and
    ``{(formulation, convention, ANISOTROPIC): (sweep, None)}`` for the anisotropic rotor; and the
    same keys with the `rubdyn.analysis.ensemble.ensemble` of each (``members`` trajectories).
    ``perturbation``: every start of the sweeps moved by this relative level (a robustness check).
    """
    grid = speed_grid(START, STOP, step)
    jobs = []
    for convention in CONVENTIONS:
        jobs += [((formulation, convention), None) for formulation in FORMULATIONS]
        jobs += [
            ((formulation, convention, ANISOTROPIC), ANISOTROPIC_ROTOR) for formulation in ANISOTROPIC_FORMULATIONS
        ]
    runs, ensembles = {}, {}

    def members_of(ds):
        return None if ds is None or ds.attrs["interrupted"] else ensemble(ds, members)

    for key, rotor in jobs:
        formulation, convention = key[:2]
        label = f"{formulation}, {convention} damping" + (", anisotropic rotor" if rotor is not None else "")
        cfg = _config(formulation, convention, quick, rotor)
        with_orbits = rotor is None
        if total is not None:
            total(label, 2 * grid.size + (len(ORBIT_SPEEDS) if with_orbits else 0))
        report = (lambda _d, n, label=label: progress(label, n)) if progress is not None else None
        keep = ("spectra",) if with_orbits else ()
        sw = sweep(cfg, START, STOP, step, "both", keep=keep, progress=report, _perturbation=perturbation)
        if sw.attrs["interrupted"] or not with_orbits:
            runs[key] = (sw, None)
            if sw.attrs["interrupted"]:
                return runs, ensembles
            ensembles[key] = (members_of(sw), None)
            continue
        orbits = sweep(
            cfg, direction="up", speeds=ORBIT_SPEEDS, keep=("orbits",), progress=report, _perturbation=perturbation
        )
        runs[key] = (sw, orbits)
        if orbits.attrs["interrupted"]:
            return runs, ensembles
        ensembles[key] = (members_of(sw), members_of(orbits))
    return runs, ensembles


def _tag(key: tuple[str, ...]) -> str:
    return "_".join(key)


def _save(fig, path: Path) -> list[Path]:
    from rubdyn.plots.style import save_figure

    pdf = save_figure(fig, path.with_suffix(".pdf"), dpi=None, close=False)
    return [save_figure(fig, path.with_suffix(".png")), pdf]


def fig3_figure(runs: dict, convention: str):
    """Fig. 3: max wing amplitude vs speed with the wing DOF, and the rotor with and without it."""
    from rubdyn.plots.style import SPEED_LABEL, pyplot

    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10.5, 7), sharex=True, constrained_layout=True)
    colours = {"paper": "tab:orange", "coupled": "tab:purple", "rotor-stator": "tab:blue"}
    for formulation in FORMULATIONS:
        ds = runs[(formulation, convention)][0]
        for j, direction in enumerate(ds.direction.values):
            ls = "-" if direction == "up" else "--"
            label = f"{formulation} ({direction})"
            if formulation != "rotor-stator":
                axes[0].plot(ds.speed, ds.wing_max.values[j], color=colours[formulation], ls=ls, lw=1.2, label=label)
            axes[1].plot(ds.speed, ds.rotor_max.values[j], color=colours[formulation], ls=ls, lw=1.2, label=label)
    axes[0].set_ylabel("max |wing| [h-units]")
    axes[0].set_title(f"Fig. 3: wing and rotor amplitude, with and without the wing DOF ({convention} stator damping)")
    axes[1].set_ylabel("max |rotor|, absolute [h-units]")
    axes[1].set_xlabel(SPEED_LABEL)
    for ax in axes:
        # log scale: the undamped paper wing resonance is two orders above the rest
        ax.set_yscale("log")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)  # off the data
    return fig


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


# --- verdicts ----------------------------------------------------------------------------------------


def _by_parts(*parts: bool | None) -> str:
    """Every part of a statement holds: reproduced; none: contradicted; some hold and some fail: differs;
    otherwise a part is within the uncertainty and the rest agree: not distinguishable."""
    if all(p is True for p in parts):
        return REPRODUCED
    if all(p is False for p in parts):
        return CONTRADICTED
    if any(p is True for p in parts) and any(p is False for p in parts):
        return DIFFERS
    return INDISTINCT


def _word(holds: bool | None, yes: str, no: str) -> str:
    return yes if holds is True else (no if holds is False else f"not distinguishably {yes}")


def _near(peak: Peak, target: float, step: float) -> bool | None:
    """Whether the peak is within `PEAK_TOLERANCE` of ``target``: wherever in its location (its
    ``around`` speeds, half a grid step either side), nowhere, or None (not distinguishable)."""
    if not math.isfinite(peak.speed):
        return False
    lo, hi = peak.around[0] - step / 2.0, peak.around[1] + step / 2.0
    farthest = max(abs(target - lo), abs(target - hi))
    nearest = 0.0 if lo <= target <= hi else min(abs(target - lo), abs(target - hi))
    if farthest <= PEAK_TOLERANCE + 1e-9:
        return True
    if nearest > PEAK_TOLERANCE + 1e-9:
        return False
    return None


def contact_reading(with_wing: xr.Dataset, without: xr.Dataset) -> tuple[str, bool, str]:
    """Statement 4, "the contact range is wider with the wing": (verdict, wing has an effect, reason)."""
    a, b = _contact(with_wing), _contact(without)
    if a.intervals == b.intervals:
        return CONTRADICTED, False, f"the same speeds touch with and without the wing ({b.text()})"
    step = _step(without)
    wider = a.length > b.length + 0.5 * step
    lower = bool(a.intervals) and (not b.intervals or a.intervals[0][0] < b.intervals[0][0] - 0.5 * step)
    gaps = _gaps(list(a.intervals), _step(with_wing))
    gaps = f", no contact over {_format_intervals(gaps)}" if gaps else ""
    reason = (
        f"contact {'starts lower' if lower else 'does not start lower'}"
        f" ({a.intervals[0][0] if a.intervals else math.nan:.3g} against "
        f"{b.intervals[0][0] if b.intervals else math.nan:.3g}){gaps}; "
        f"{a.length:.3g} of speed in contact against {b.length:.3g} without the wing"
    )
    verdict = REPRODUCED if wider else (DIFFERS if lower else CONTRADICTED)
    return verdict, True, reason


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


def regime_reading(with_wing: xr.Dataset, without: xr.Dataset) -> tuple[str, bool, str]:
    """Statement 5, "the wing brings no new nonlinear behaviour", from the dynamics.

    Chaos is where the largest Lyapunov exponent is positive beyond its
    uncertainty (`rubdyn.post.regimes`). New behaviour: a regime label that
    the no-wing sweep lacks (``undetermined`` and missing responses aside),
    chaos over markedly more speed (`MORE_CHAOS`), or markedly stronger chaos
    (`STRONGER_CHAOS`). Each is decided only beyond the ensemble's spread: a label some
    point has in every start and no start without the wing has; an extent of chaos (between every
    start chaotic and some) and an exponent apart by more than their spreads.
    """
    ignore = set(NO_RESPONSE) | {"undetermined"}
    (w_every, w_any), (wo_every, wo_any) = _label_sets(with_wing), _label_sets(without)
    sure_new = sorted(w_every - wo_any - ignore)
    maybe_new = sorted((w_any - wo_every - ignore) - set(sure_new))
    new = True if sure_new else (None if maybe_new else False)
    cw, cwo = _chaos(with_wing), _chaos(without)
    step = _step(without)
    more = _exceeds(cw.extent, cwo.extent, MORE_CHAOS, 2 * step)
    if not cw.some:
        stronger = False
    elif not cwo.some:
        stronger = True if cw.intervals else None
    else:
        stronger = _exceeds(cw.exponent, cwo.exponent, STRONGER_CHAOS)
    reason = (
        f"chaos over {cw.text()} with the wing against {cwo.text()} without;"
        f" largest exponent {cw.strongest()} against {cwo.strongest()}"
    )
    if sure_new:
        reason += f"; new regimes: {', '.join(sure_new)}"
    if maybe_new:
        reason += f"; in some starts only: {', '.join(maybe_new)}"
    parts = (new, more, stronger)
    if any(p is True for p in parts):
        return CONTRADICTED, True, reason
    if all(p is False for p in parts):
        return REPRODUCED, False, reason
    return INDISTINCT, False, reason + " (within the spread of the starts)"


def spectrum_reading(with_wing: xr.Dataset, without: xr.Dataset) -> tuple[str, bool, str]:
    """Statement 7, "denser spectrum and larger stator share with the wing" (Figs. 6-7), each beyond the
    spread of the ensemble's members."""
    lines_w, lines_wo = _spectral_lines(with_wing), _spectral_lines(without)
    share_w, share_wo = _stator_share(with_wing), _stator_share(without)
    denser = _exceeds(lines_w, lines_wo, DENSER_RATIO) if lines_w.value > lines_wo.value else False
    larger = _exceeds(share_w, share_wo, 1.0 + SHARE_MARGIN, -_LOCATION_SLACK)
    reason = (
        f"{_word(denser, 'denser', 'not denser')} ({lines_w.text()} rotor lines against {lines_wo.text()}), "
        f"stator share {_word(larger, 'larger', 'not larger')} ({_share_text(with_wing, share_wo)})"
    )
    return _by_parts(denser, larger), bool(denser or larger), reason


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


def anisotropy_reading(isotropic: xr.Dataset, anisotropic: xr.Dataset) -> tuple[str, str]:
    """Statement 8, "rotor non-isotropy brings larger amplitudes at lower speed": (verdict, reason).

    Judged on the rotor's motion relative to the wing, where its supports are mounted
    (`ANISOTROPY_VAR`; the absolute motion without a wing): the motion the anisotropic support acts on.
    A response that runs away somewhere has no bounded maximum: it counts as larger than a bounded
    one, two such compare by the length of speed that runs away, and its speed is where the runaway
    begins (what a run-up meets first). Each comparison is decided only beyond the ensemble's spread
    and the grid step (`_exceeds`).
    """
    iso, aniso = _peak(isotropic, ANISOTROPY_VAR), _peak(anisotropic, ANISOTROPY_VAR)
    r_iso, r_aniso = _runaway_speeds(isotropic), _runaway_speeds(anisotropic)
    step = _step(isotropic)
    if r_iso.size and r_aniso.size:
        l_iso, l_aniso = _runaway_length(isotropic), _runaway_length(anisotropic)
        larger = _exceeds(l_aniso, l_iso, margin=0.5 * step)
        size = f"runs away over {l_aniso.text()} of speed against {l_iso.text()}"
    elif r_aniso.size:
        larger = True if _sure_runaway_speeds(anisotropic).size else None  # it may be bounded in every start
        size = "runs away against bounded"
    elif r_iso.size:
        larger = False if _sure_runaway_speeds(isotropic).size else None
        size = "bounded against runs away"
    else:
        larger = _exceeds(aniso.value, iso.value, 1.0 + AMPLITUDE_MARGIN, -_LOCATION_SLACK)
        size = f"max {aniso.value.text()} against {iso.value.text()}"
    s_iso = _runaway_start(isotropic) if r_iso.size else _location(iso)
    s_aniso = _runaway_start(anisotropic) if r_aniso.size else _location(aniso)
    lower = _exceeds(s_iso, s_aniso, margin=0.5 * step)

    def where(runaway: np.ndarray, peak: Peak, at: Spread) -> str:
        if runaway.size:
            return f"runaway from {at.lo:.3g}" + (f"-{at.hi:.3g}" if at.half > 0 else "")
        lo, hi = peak.around
        return f"peak at {peak.speed:.3g}" + (f" (as high over {lo:.3g}-{hi:.3g})" if hi - lo > _LOCATION_SLACK else "")

    reason = (
        f"{_word(larger, 'larger', 'not larger')} ({size}), "
        f"{_word(lower, 'at lower speed', 'not at lower speed')} "
        f"({where(r_aniso, aniso, s_aniso)} against {where(r_iso, iso, s_iso)})"
    )
    return _by_parts(larger, lower), reason


@dataclass(frozen=True)
class Row:
    """One statement's verdict, the measured numbers per formulation and the one-line reason."""

    number: int
    statement: str
    verdict: str
    cells: dict[str, str]
    reason: str

    def line(self) -> str:
        cells = " | ".join(self.cells.get(f, "") for f in FORMULATIONS)
        return f"| {self.number} | {self.statement} | **{self.verdict}** | {cells} | {self.reason} |"


@dataclass(frozen=True)
class Runs:
    """The datasets of one damping convention: sweeps and orbit grids by formulation, anisotropic sweeps."""

    sweeps: dict[str, xr.Dataset]
    orbits: dict[str, xr.Dataset]
    anisotropic: dict[str, xr.Dataset]

    @classmethod
    def of(cls, runs: dict, convention: str) -> Runs:
        """The runs of ``convention``: the ensembles of `run_all` (or the plain sweeps, as one member each)."""
        return cls(
            {f: runs[(f, convention)][0] for f in FORMULATIONS},
            {f: runs[(f, convention)][1] for f in FORMULATIONS},
            {f: runs[(f, convention, ANISOTROPIC)][0] for f in ANISOTROPIC_FORMULATIONS},
        )


def _wing_peaks(r: Runs) -> dict[str, Peak]:
    paper = r.sweeps["paper"]
    return {
        "paper": _peak(paper, "wing_max", undamped=_undamped_wing(paper)),
        "coupled": _peak(r.sweeps["coupled"], "wing_max"),
    }


def _s1_wing_resonance(r: Runs) -> Row:
    wing = _wing_peaks(r)
    near = _near(wing["paper"], PAPER_WING_PEAK, _step(r.sweeps["paper"]))
    verdict = {True: REPRODUCED, False: DIFFERS, None: INDISTINCT}[near]
    return Row(
        1,
        f"the wing/engine resonance is near Omega/omega_r = {PAPER_WING_PEAK} (Fig. 3)",
        verdict,
        {
            "paper": f"wing {wing['paper'].text()}",
            "coupled": f"wing {wing['coupled'].text()}",
            "rotor-stator": "no wing",
        },
        f"the printed model's wing peaks at {wing['paper'].speed:.3g}"
        f" ({_word(near, 'within', 'not within')} {PEAK_TOLERANCE:g} of {PAPER_WING_PEAK} at a speed step of"
        f" {_step(r.sweeps['paper']):g});"
        f" coupled to the engine (`coupled`) the engine mass loads the wing and its peak moves to"
        f" {wing['coupled'].speed:.3g}",
    )


def _s2_wing_frequency(r: Runs) -> Row:
    wing = _wing_peaks(r)
    cfg = config_from_dataset(r.sweeps["paper"])
    own = math.sqrt(cfg.wing.stiffness_ratio / cfg.wing.mass_ratio)
    step = _step(r.sweeps["paper"])
    printed, inverse = (
        _near(wing["paper"], PAPER_WING_FREQUENCY, step),
        _near(wing["paper"], 1.0 / PAPER_WING_FREQUENCY, step),
    )
    if printed:
        verdict, why = REPRODUCED, "the wing peaks at the printed frequency"
    elif printed is False and inverse:
        verdict = CONTRADICTED
        why = (
            f"the printed value is inverted: the wing's own frequency is sqrt(kappa_w/gamma_w) = {own:.3f}"
            f" = 1/{PAPER_WING_FREQUENCY:.3f}, and the wing peaks there ({wing['paper'].speed:.3g}), not at"
            f" {PAPER_WING_FREQUENCY:.3f}"
        )
    elif printed is False and inverse is False:
        verdict = DIFFERS
        why = f"the wing peaks at {wing['paper'].speed:.3g}, neither at {PAPER_WING_FREQUENCY:.3f} nor at its inverse"
    else:
        verdict = INDISTINCT
        why = (
            f"the wing peaks at {wing['paper'].speed:.3g}: at a speed step of {step:g} not distinguishable from"
            f" {PAPER_WING_FREQUENCY:.3f} or its inverse {1.0 / PAPER_WING_FREQUENCY:.3f} within {PEAK_TOLERANCE:g}"
        )
    return Row(
        2,
        f"the wing natural frequency is {PAPER_WING_FREQUENCY:.3f} (printed)",
        verdict,
        {
            "paper": f"wing peak at {wing['paper'].speed:.3g}; sqrt(kappa_w/gamma_w) = {own:.3f}",
            "coupled": f"wing peak at {wing['coupled'].speed:.3g} (wing loaded by the engine)",
            "rotor-stator": "no wing",
        },
        why,
    )


def _s3_no_wing_maximum(r: Runs) -> Row:
    rs = r.sweeps["rotor-stator"]
    rotor, stator = _peak(rs, "rotor_max"), _peak(rs, "stator_max")
    near = _near(rotor, PAPER_NO_WING_PEAK, _step(rs))
    if rotor.unbounded:
        verdict = DIFFERS
        why = (
            f"no bounded maximum: the no-wing response {rotor.near_text}, next to {rotor.speed:.3g}"
            f" (the paper: near {PAPER_NO_WING_PEAK})"
        )
    elif near:
        verdict, why = REPRODUCED, f"the no-wing rotor peaks at {rotor.speed:.3g}"
    elif near is False:
        verdict = DIFFERS
        why = f"the no-wing rotor peaks at {rotor.speed:.3g}, {rotor.speed - PAPER_NO_WING_PEAK:+.2g} from {PAPER_NO_WING_PEAK}"
    else:
        verdict = INDISTINCT
        lo, hi = rotor.around
        why = (
            f"the no-wing rotor peaks at {rotor.speed:.3g}, as high within the spread over {lo:.3g}-{hi:.3g}: not"
            f" distinguishable from {PAPER_NO_WING_PEAK} within {PEAK_TOLERANCE:g}"
        )
    return Row(
        3,
        f"without the wing the rotor/stator maximum is near {PAPER_NO_WING_PEAK}",
        verdict,
        {
            "paper": f"rotor relative to the wing: {_peak(r.sweeps['paper'], 'rotor_rel_max').text()}",
            "coupled": f"rotor relative to the wing: {_peak(r.sweeps['coupled'], 'rotor_rel_max').text()}",
            "rotor-stator": f"rotor {rotor.text()}; stator {stator.text()}",
        },
        why,
    )


BY_CONSTRUCTION = (
    "the printed equations give the no-wing rub with the wing (docs/theory.md §2.1, §2.4), so the paper's model"
    " cannot show it"
)


def _wing_effect(r: Runs, number: int, statement: str, reading, cells: dict[str, str]) -> Row:
    """A statement about the wing's effect on the rub: ``reading(with wing, without)`` on the paper's model.

    Where the paper's model shows no effect, as its printed equations imply, the verdict is
    `NOT_TESTABLE`; the reason always gives the reading of the ``coupled`` model.
    """
    word, effect, why = reading(r.sweeps["paper"], r.sweeps["rotor-stator"])
    c_word, _, c_why = reading(r.sweeps["coupled"], r.sweeps["rotor-stator"])
    if effect:
        return Row(number, statement, word, cells, f"paper's model: {why}; `coupled`: {c_word}, {c_why}")
    return Row(number, statement, NOT_TESTABLE, cells, f"{BY_CONSTRUCTION}; `coupled`: {c_word}, {c_why}")


def _s4_contact_range(r: Runs) -> Row:
    cells = {f: _contact(ds).text() for f, ds in r.sweeps.items()}
    return _wing_effect(r, 4, "the contact range is wider with the wing", contact_reading, cells)


def _s5_no_new_behaviour(r: Runs) -> Row:
    cells = {f: ", ".join(f"{k}: {v}" for k, v in sorted(_regimes(ds).items())) for f, ds in r.sweeps.items()}
    return _wing_effect(r, 5, "the wing brings no new nonlinear behaviour", regime_reading, cells)


def _s6_orbit_jump(r: Runs) -> Row:
    jumps = {f: _jump(r.orbits[f], r.sweeps[f]) for f in FORMULATIONS}
    jp, jr, jc = jumps["paper"], jumps["rotor-stator"], jumps["coupled"]
    no_maximum = None if jp.interior is None else not jp.interior
    interior = {True: "have an interior maximum", False: "have no interior maximum"}.get(
        jp.interior, "have a maximum not distinguishable from the grid's ends"
    )
    return Row(
        6,
        "with the wing the orbits jump between 0.4 and 0.8 and have no maximum over 0.4-2 (Fig. 4)",
        _by_parts(jp.jumps, no_maximum),
        {f: j.text() for f, j in jumps.items()},
        f"the printed model's orbits {_word(jp.jumps, 'jump', 'do not jump')} (x{jp.largest_step.text()} in one"
        f" step; without the wing x{jr.largest_step.text()}) and {interior}"
        + (f": {jp.peak.text()}" if jp.interior is not False else "")
        + f"; `coupled`: x{jc.largest_step.text()}, {jc.peak.text()}",
    )


def _s7_spectrum(r: Runs) -> Row:
    cells = {
        f: f"{_spectral_lines(ds).text()} rotor lines; stator/rotor {_share_text(ds)}" for f, ds in r.sweeps.items()
    }
    statement = "with the wing the spectrum is denser and the stator's share larger (Figs. 6-7)"
    return _wing_effect(r, 7, statement, spectrum_reading, cells)


def _s8_anisotropy(r: Runs) -> Row:
    kx, ky = ANISOTROPIC_ROTOR["stiffness_xy"]
    cells = {"paper": "not run (its rub is the rotor-stator one)"}
    readings = {}
    for f, aniso in r.anisotropic.items():
        iso = r.sweeps[f]
        readings[f] = anisotropy_reading(iso, aniso)
        what = "rotor" if f == "rotor-stator" else "rotor relative to the wing"
        cells[f] = (
            f"{what}, isotropic: {_peak(iso, ANISOTROPY_VAR).text()}; "
            f"k_x, k_y = {kx:g}, {ky:g}: {_peak(aniso, ANISOTROPY_VAR).text()}"
        )
    (word, why), (c_word, c_why) = readings["rotor-stator"], readings["coupled"]
    return Row(
        8,
        "rotor non-isotropy brings larger amplitudes at lower speed (abstract)",
        word,
        cells,
        f"no-wing rotor with k_x, k_y = {kx:g}, {ky:g} k_r: {why}; `coupled`: {c_word}, {c_why}",
    )


STATEMENTS = (
    _s1_wing_resonance,
    _s2_wing_frequency,
    _s3_no_wing_maximum,
    _s4_contact_range,
    _s5_no_new_behaviour,
    _s6_orbit_jump,
    _s7_spectrum,
    _s8_anisotropy,
)


def statement_rows(runs: dict, convention: str) -> list[Row]:
    """The paper's statements, each judged on the runs of one damping convention."""
    r = Runs.of(runs, convention)
    return [statement(r) for statement in STATEMENTS]


def _unbounded_notes(runs: dict, convention: str) -> list[str]:
    """Every runaway band of the convention's sweeps, by formulation: in every start or in some."""
    notes = []
    for key, (sw, _) in runs.items():
        if key[1] != convention:
            continue
        if _runaway_bands(sw):
            what = f"`{key[0]}`" + (" with the anisotropic rotor" if len(key) > 2 else "")
            notes.append(f"{what} {runaway_text(sw)}")
    return notes


def _chaos_section(runs: dict) -> list[str]:
    """Where each default sweep is chaotic and how strongly: the facts behind statement 5, both conventions."""
    lines = [
        "## Chaos: where the largest Lyapunov exponent is positive",
        "",
        "A response that does not settle is `chaotic` when its largest Lyapunov exponent is positive beyond three"
        " times its uncertainty, `quasi-periodic` when it is zero and the 0-1 test finds it regular, `undetermined`"
        " otherwise (docs/theory.md §7). Exponents in units of omega_r, the mean over the starts that are chaotic"
        " +- half their range. Chaotic over: speeds where every start of a sweep direction is chaotic, then those"
        " where only some are; the point counts are of points whose starts all agree (`mixed`: they differ).",
        "",
        "| convention | formulation | chaotic over | largest exponent | quasi-periodic points | undetermined points"
        " | mixed points |",
        "|---|---|---|---|---|---|---|",
    ]
    for convention in CONVENTIONS:
        for formulation in FORMULATIONS:
            sw = runs[(formulation, convention)][0]
            chaos = _chaos(sw)
            counts = _regimes(sw)
            lines.append(
                f"| `{convention}` | `{formulation}` | {chaos.text()} | {chaos.strongest()} |"
                f" {counts.get('quasi-periodic', 0)} | {counts.get('undetermined', 0)} | {counts.get(MIXED, 0)} |"
            )
    return [*lines, ""]


def report_text(runs: dict, step: float, quick: bool) -> str:
    """The generated comparison of the paper's statements with rubdyn's numbers: one verdict per statement.

    ``runs``: the ensembles of `run_all` (plain sweeps are read as ensembles of one member).
    """
    rows = {c: statement_rows(runs, c) for c in CONVENTIONS}
    first = next(iter(runs.values()))[0]
    members, level = _n_members(first), first.attrs.get("ensemble_level", ENSEMBLE_LEVEL)
    kx, ky = ANISOTROPIC_ROTOR["stiffness_xy"]
    lines = [
        "# rubdyn reproduction of the paper's results",
        "",
        "## Summary",
        "",
        f"- Run: up and down speed sweeps over {START}..{STOP} in steps of {step:g} (Omega/omega_r) with full spectra,"
        f" and orbits at 0.4, 0.5, ..., 2.0, from the Table 1 defaults, for the `paper`, `coupled` and `rotor-stator`"
        f" formulations under both stator damping conventions; plus `coupled` and `rotor-stator` with an anisotropic"
        f" rotor support (k_x, k_y = {kx:g}, {ky:g} k_r)"
        + (". Quick grid: short windows, not for conclusions." if quick else "."),
    ]
    for convention in CONVENTIONS:
        counts = {v: sum(r.verdict == v for r in rows[convention]) for v in VERDICTS}
        lines.append(
            f"- Stator damping `{convention}`: {len(rows[convention])} statements: "
            + ", ".join(f"{counts[v]} {PLURAL.get(v, v)}" for v in VERDICTS)
            + "."
        )
        unbounded = [str(r.number) for r in rows[convention] if any("UNBOUNDED" in c for c in r.cells.values())]
        if unbounded:
            lines.append(
                f"  Maxima quoted as UNBOUNDED (runaway next to the peak) in statements {', '.join(unbounded)}."
            )
        notes = _unbounded_notes(runs, convention)
        if notes:
            lines.append(f"  Where the response runs away (unbounded): {'; '.join(notes)}.")
    lines += [
        "",
        "Generated by `rubdyn reproduce`; the data behind every number is in `data/`.",
        "",
        "## How to read it",
        "",
        "Formulations (docs/theory.md §2): `paper` = eq. 8-13 as printed (made well-posed); `coupled` = supports move with the wing",
        "(physically consistent); `rotor-stator` = no wing. Stator damping: `paper` convention c_s = 2 zeta_s k_s/omega_s",
        "with omega_s^2 = k_s/m_r, `modal` convention c_s = 2 zeta_s sqrt(k_s m_s) (docs/theory.md §3).",
        "",
        "Each verdict judges a statement on the paper's own model: its printed equations, `paper` with the wing and"
        " `rotor-stator` without. `reproduced`: the statement holds; `differs`: the effect is there but not where or"
        " not all of it; `contradicted`: the data show the opposite; `not testable in the paper's model`: its printed"
        " equations give the no-wing rub with the wing, so a statement about the wing's effect on the rub cannot show in"
        " it. The reason then gives what the physically consistent `coupled` model shows. The measured numbers of all"
        f" three formulations are in the columns. `{INDISTINCT}`: a difference the statement rests on is within the"
        " uncertainty of the numbers.",
        "",
        f"Statistics of an attractor, not of one trajectory (docs/theory.md §7.3): every point of a sweep that does"
        f" not settle is run from {members} starts, the sweep's own and {members - 1} perturbed by a relative"
        f" {level:.0e}. Where they differ, an amplitude is quoted as the mean of their window maxima +- half their"
        " range, a count or share likewise over the starts, and a peak's location as the speeds whose value is as"
        " high within these spreads, with half a grid step either side (the step is the resolution of a location)."
        " A comparison (larger, denser, lower, nearer) is decided only when the difference exceeds the combined"
        ' spreads; whether a point runs away is given as in how many of the starts it does ("may run away ... (k of'
        f' {members} starts)"). The starts are in `data/members_*.nc`.',
        "",
        f"A maximum next to speeds where the response runs away (within {RUNAWAY_REACH} grid steps) is written"
        " UNBOUNDED with the band: it has no finite value there (docs/theory.md §7). The `paper` formulation's wing"
        " has no damping term in the printed equations: its peak is undamped and its value is set by the speed grid.",
        "",
        "Amplitudes are maxima of |r| over the steady window, in rubdyn's normalised length unit: the unit the"
        " clearance is given in, so Table 1's clearance is h = 2, as in the paper (its figures are in mm with"
        " h = 2 mm). Numbers compare directly with the paper's mm axes; divide by 2 for multiples of the clearance."
        " `paper` and `coupled` amplitudes are absolute (they include the wing's motion) unless marked relative to the"
        f" wing. Statement 7 counts full-spectrum bins above {LINE_LEVEL:g} away from +-1 x Omega, per point"
        ' ("rotor lines"), and the median over the points in contact of max |stator| / max |rotor|.',
        "",
    ]
    for convention in CONVENTIONS:
        lines += [
            f"## Stator damping convention: `{convention}`",
            "",
            "| # | paper's statement | verdict | paper | coupled | rotor-stator | reason |",
            "|---|---|---|---|---|---|---|",
        ]
        lines += [row.line() for row in rows[convention]]
        hyst = {f: _ranges(_hysteresis(runs[(f, convention)][0]), step) for f in FORMULATIONS}
        lines += [
            "",
            f"Note (not a statement of the paper): the up and down sweeps differ by more than {HYSTERESIS:.0%} in"
            " max |rotor|, both periodic, at: " + "; ".join(f"`{f}` {hyst[f]}" for f in FORMULATIONS) + ".",
            "",
        ]
    lines += _chaos_section(runs)
    lines += [
        "## Files",
        "",
        "- `fig3_wing_amplitude_<convention>`: max |wing| and max |rotor| against speed, every formulation, up (solid) and down (dashed).",
        "- `fig4_orbits_<formulation>_paper`: rotor (blue) and stator (green) orbits overlaid at 0.4, 0.5, ..., 2.0, "
        "with the phase-0 points and the clearance circle, like the paper's Figs. 4-5 "
        "(paper damping convention; the modal-convention orbits are in `data/orbits_*_modal.nc`).",
        "- `fig6_rotor_spectrum_map_<convention>`, `fig7_stator_spectrum_map_<convention>`: full-spectrum maps over speed.",
        "- `sweep_<formulation>_<convention>`: up/down amplitudes, contact fraction and regime strip;"
        " `sweep_<formulation>_<convention>_anisotropic`: the same with the anisotropic rotor.",
        "- `data/*.nc`: the sweeps and orbit grids behind the figures (open with xarray; the config is in `config_toml`).",
        "",
    ]
    return "\n".join(lines)


def _members_data(ds: xr.Dataset) -> xr.Dataset:
    """An ensemble as written to ``data/``: its per-point results, without the end states and sections."""
    return ds.drop_vars([v for v in ds.data_vars if v == "state_final" or v.startswith("strobe_")])


def write_outputs(
    runs: dict, out_dir: str | Path, step: float, quick: bool, ensembles: dict | None = None
) -> list[Path]:
    """Figures, data and report for the runs of `run_all` (the report on their ``ensembles``, if given)."""
    from rubdyn.plots.orbit import orbit_grid_figure
    from rubdyn.plots.spectrum import spectrum_map_figure
    from rubdyn.plots.sweep import sweep_figure

    out = Path(out_dir)
    data = out / "data"
    data.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for key, (sw, orbits) in runs.items():
        tag = _tag(key)
        written.append(write_netcdf(sw, data / f"sweep_{tag}.nc"))
        written += _save(sweep_figure(sw), out / f"sweep_{tag}")
        for kind, members in zip(("sweep", "orbits"), (ensembles or {}).get(key, ())):
            if members is not None:
                written.append(write_netcdf(_members_data(members), data / f"members_{kind}_{tag}.nc"))
        if orbits is None:
            continue
        written.append(write_netcdf(orbits, data / f"orbits_{tag}.nc"))
        if key[1] == CONVENTIONS[0]:
            written += _save(orbit_grid_figure(orbits, "up", "both"), out / f"fig4_orbits_{tag}")
    for convention in CONVENTIONS:
        written += _save(fig3_figure(runs, convention), out / f"fig3_wing_amplitude_{convention}")
        maps = {f: runs[(f, convention)][0] for f in FORMULATIONS}
        written += _save(spectrum_map_figure(maps, "rotor"), out / f"fig6_rotor_spectrum_map_{convention}")
        written += _save(spectrum_map_figure(maps, "stator"), out / f"fig7_stator_spectrum_map_{convention}")
    report = out / "report.md"
    written.append(write_text(report_text(ensembles or runs, step, quick), report))
    return written


def _expected_runs() -> int:
    return len(CONVENTIONS) * (len(FORMULATIONS) + len(ANISOTROPIC_FORMULATIONS))


def reproduce(
    out_dir: str | Path,
    step: float | None = None,
    quick: bool = False,
    progress=None,
    total=None,
    _perturbation: float = 0.0,
    _members: int | None = None,
) -> list[Path]:
    """Run everything and write it to ``out_dir``; returns the files written (``report.md`` last).

    If interrupted (Ctrl-C; see `rubdyn.analysis.sweep.InterruptGuard`), only the data of the sweeps
    finished so far is written. ``_perturbation`` (private, for robustness checks): every start of
    the sweeps moved by this relative level; ``_members``: the ensembles' size (default
    `ENSEMBLE_MEMBERS`, `QUICK_MEMBERS` for a quick run).
    """
    step = (QUICK_STEP if quick else 0.01) if step is None else step
    members = _members if _members is not None else QUICK_MEMBERS if quick else ENSEMBLE_MEMBERS
    runs, ensembles = run_all(step, quick, progress, total, perturbation=_perturbation, members=members)
    complete = len(runs) == _expected_runs() and all(
        not s.attrs["interrupted"] and (len(key) > 2 or (o is not None and not o.attrs["interrupted"]))
        for key, (s, o) in runs.items()
    )
    if complete:
        return write_outputs(runs, out_dir, step, quick, ensembles)
    data = Path(out_dir) / "data"
    data.mkdir(parents=True, exist_ok=True)
    written = []
    for key, (sw, orbits) in runs.items():
        written.append(write_netcdf(sw, data / f"sweep_{_tag(key)}.nc"))
        if orbits is not None:
            written.append(write_netcdf(orbits, data / f"orbits_{_tag(key)}.nc"))
    return written
