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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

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
# the extra sweeps for the abstract's rotor non-isotropy: the rotor support 20 % softer in x, 20 % stiffer in y
ANISOTROPIC = "anisotropic"
ANISOTROPIC_ROTOR = {"stiffness_xy": (0.8, 1.2)}
ANISOTROPIC_FORMULATIONS = ("coupled", "rotor-stator")

# verdicts, one per statement and damping convention
REPRODUCED = "reproduced"
DIFFERS = "differs"
CONTRADICTED = "contradicted"
NOT_TESTABLE = "not testable in the paper's model"
VERDICTS = (REPRODUCED, DIFFERS, CONTRADICTED, NOT_TESTABLE)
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
):
    """All sweeps and orbit grids.

    ``{(formulation, convention): (sweep, orbits)}`` for the Table 1 defaults and
    ``{(formulation, convention, ANISOTROPIC): (sweep, None)}`` for the anisotropic rotor.
    """
    grid = speed_grid(START, STOP, step)
    jobs = []
    for convention in CONVENTIONS:
        jobs += [((formulation, convention), None) for formulation in FORMULATIONS]
        jobs += [
            ((formulation, convention, ANISOTROPIC), ANISOTROPIC_ROTOR) for formulation in ANISOTROPIC_FORMULATIONS
        ]
    runs = {}
    for key, rotor in jobs:
        formulation, convention = key[:2]
        label = f"{formulation}, {convention} damping" + (", anisotropic rotor" if rotor is not None else "")
        cfg = _config(formulation, convention, quick, rotor)
        with_orbits = rotor is None
        if total is not None:
            total(label, 2 * grid.size + (len(ORBIT_SPEEDS) if with_orbits else 0))
        report = (lambda _d, n, label=label: progress(label, n)) if progress is not None else None
        keep = ("spectra",) if with_orbits else ()
        sw = sweep(cfg, START, STOP, step, "both", keep=keep, progress=report)
        if sw.attrs["interrupted"] or not with_orbits:
            runs[key] = (sw, None)
            if sw.attrs["interrupted"]:
                return runs
            continue
        orbits = sweep(cfg, direction="up", speeds=ORBIT_SPEEDS, keep=("orbits",), progress=report)
        runs[key] = (sw, orbits)
        if orbits.attrs["interrupted"]:
            return runs
    return runs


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


def _envelope(ds: xr.Dataset, var: str) -> np.ndarray:
    """Max over the directions of ``var`` at each speed (NaN where no direction has a value)."""
    values = np.asarray(ds[var].values, dtype=float)
    if values.ndim == 1:
        return values
    return np.fmax.reduce(values, axis=0)


def _runaway_speeds(ds: xr.Dataset) -> np.ndarray:
    """Speeds where some direction ran away (dry whip)."""
    return ds.speed.values[(np.atleast_2d(ds.regime.values) == "runaway").any(axis=0)]


def _runaway_bands(ds: xr.Dataset) -> list[tuple[float, float]]:
    """Intervals of speed where some direction ran away."""
    return _intervals(_runaway_speeds(ds), _step(ds))


def _bands_near(bands: list[tuple[float, float]], speed: float, step: float) -> list[tuple[float, float]]:
    reach = RUNAWAY_REACH * step + 1e-9
    return [(lo, hi) for lo, hi in bands if lo - reach <= speed <= hi + reach]


@dataclass(frozen=True)
class Peak:
    """The largest value of a response over speed, with the runaway bands that make it unbounded.

    ``runaway``: bands within `RUNAWAY_REACH` grid steps of the peak (the maximum is then
    unbounded there); ``elsewhere``: the other runaway bands of the same data.
    ``undamped``: the response has no damping, so its peak value is set by the speed grid.
    """

    speed: float
    value: float
    runaway: tuple[tuple[float, float], ...] = ()
    elsewhere: tuple[tuple[float, float], ...] = ()
    undamped: bool = False

    @property
    def unbounded(self) -> bool:
        return bool(self.runaway)

    def text(self) -> str:
        if not math.isfinite(self.speed):
            return "no bounded response"
        if self.unbounded:
            out = (
                f"max UNBOUNDED: runs away (dry whip) over {_format_intervals(list(self.runaway))}, "
                f"next to the bounded peak at {self.speed:.3g}"
            )
        else:
            out = f"peak at {self.speed:.3g} (max {self.value:.3g})"
            if self.undamped:
                out += ", undamped: the peak value is set by the speed grid"
        if self.elsewhere:
            out += f"; also runs away over {_format_intervals(list(self.elsewhere))}"
        return out


def _peak(ds: xr.Dataset, var: str, undamped: bool = False, also: tuple[xr.Dataset, ...] = ()) -> Peak:
    """The peak of ``var`` over speed and directions; runaway bands from ``ds`` and the datasets ``also``."""
    values = _envelope(ds, var)
    sources = (ds, *also)
    if not np.isfinite(values).any():
        bands = [b for src in sources for b in _runaway_bands(src)]
        return Peak(math.nan, math.nan, (), tuple(sorted(set(bands))), undamped)
    i = int(np.nanargmax(values))
    speed = float(ds.speed.values[i])
    near, far = set(), set()
    for src in sources:
        bands = _runaway_bands(src)
        close = _bands_near(bands, speed, _step(src))
        near.update(close)
        far.update(b for b in bands if b not in close)
    return Peak(speed, float(values[i]), tuple(sorted(near)), tuple(sorted(far - near)), undamped)


def _undamped_wing(ds: xr.Dataset) -> bool:
    """The ``paper`` formulation's wing has no damping term unless ``wing.zeta`` is set."""
    cfg = config_from_dataset(ds)
    return cfg.formulation == "paper" and cfg.wing.zeta == 0.0


@dataclass(frozen=True)
class Contact:
    """Where the rotor touches the stator (either direction, or the response ran away)."""

    intervals: tuple[tuple[float, float], ...]
    length: float

    def text(self) -> str:
        return f"{_format_intervals(list(self.intervals))} ({self.length:.3g} of speed)"


def _contact(ds: xr.Dataset) -> Contact:
    touching = (np.atleast_2d(ds.contact_fraction.fillna(0).values) > 0).any(axis=0)
    touching |= (np.atleast_2d(ds.regime.values) == "runaway").any(axis=0)
    step = _step(ds)
    return Contact(tuple(_intervals(ds.speed.values[touching], step)), float(touching.sum() * step))


def _regimes(ds: xr.Dataset) -> dict[str, int]:
    names, counts = np.unique(ds.regime.values, return_counts=True)
    return {str(n): int(c) for n, c in zip(names, counts)}


def _hysteresis(ds: xr.Dataset, rel: float = HYSTERESIS) -> list[float]:
    """Speeds where up and down sweeps differ by more than ``rel`` in max |rotor| (both periodic)."""
    up, down = ds.sel(direction="up"), ds.sel(direction="down")
    periodic = (up.converged.values == 1) & (down.converged.values == 1)
    diff = np.abs(up.rotor_max.values - down.rotor_max.values) > rel * np.maximum(
        up.rotor_max.values, down.rotor_max.values
    )
    return [float(s) for s in ds.speed.values[periodic & diff]]


def _spectral_lines(ds: xr.Dataset, part: str = "rotor") -> float:
    """Mean number of full-spectrum bins above `LINE_LEVEL`, away from the synchronous lines +-1 x Omega.

    The synchronous lines are left out because the ``paper`` wing, a linear
    oscillator driven at Omega, adds only them to the absolute motion.
    """
    spectrum = np.asarray(ds[f"{part}_spectrum"].values, dtype=float)
    spectrum = spectrum.reshape(-1, spectrum.shape[-1])
    away = ~np.isclose(np.abs(ds.order.values), 1.0)
    rows = np.isfinite(spectrum).all(axis=1)
    if not rows.any():
        return math.nan
    return float((spectrum[rows][:, away] > LINE_LEVEL).sum(axis=1).mean())


def _stator_share(ds: xr.Dataset, relative: bool = False) -> float:
    """Median over the points in contact of max |stator| / max |rotor|: absolute or relative to the wing."""
    suffix = "_rel_max" if relative else "_max"
    rotor = np.asarray(ds[f"rotor{suffix}"].values, dtype=float).ravel()
    stator = np.asarray(ds[f"stator{suffix}"].values, dtype=float).ravel()
    touching = np.asarray(ds.contact_fraction.values, dtype=float).ravel() > 0
    ok = touching & np.isfinite(rotor) & np.isfinite(stator) & (rotor > 0)
    return float(np.median(stator[ok] / rotor[ok])) if ok.any() else math.nan


def _has_wing(ds: xr.Dataset) -> bool:
    return "wing_max" in ds and bool(np.isfinite(ds.wing_max.values).any())


def _share_text(ds: xr.Dataset, against: float | None = None) -> str:
    """The stator share, against the no-wing one if given, and relative to the wing where there is one."""
    out = f"{_stator_share(ds):.3g}" + (f" against {against:.3g}" if against is not None else "")
    if _has_wing(ds) and "stator_rel_max" in ds:
        out += f"; relative to the wing {_stator_share(ds, relative=True):.3g}"
    return out


@dataclass(frozen=True)
class Jump:
    """Fig. 4: max rotor amplitude of the orbit grid over `JUMP_RANGE` and its peak over the whole grid."""

    speeds: tuple[float, ...]
    amplitudes: tuple[float, ...]
    largest_step: float  # largest ratio of neighbouring amplitudes over JUMP_RANGE
    peak: Peak
    interior: bool  # the peak lies inside the grid (or the response runs away there): a maximum

    @property
    def jumps(self) -> bool:
        return self.largest_step >= JUMP_RATIO

    def text(self) -> str:
        values = ", ".join(f"{a:.3g}" for a in self.amplitudes)
        lo, hi = JUMP_RANGE
        return f"{lo:g}..{hi:g}: {values} (largest step x{self.largest_step:.3g}); over the grid: {self.peak.text()}"


def _jump(orbits: xr.Dataset, sweep_ds: xr.Dataset | None = None) -> Jump:
    amplitude = _envelope(orbits, "rotor_max")
    speeds = orbits.speed.values
    lo, hi = JUMP_RANGE
    inside = (speeds >= lo - 1e-9) & (speeds <= hi + 1e-9)
    a = amplitude[inside]
    ratios = a[1:] / a[:-1] if a.size > 1 else np.array([])
    ratios = ratios[np.isfinite(ratios)]
    largest = float(max(np.max(ratios), 1.0 / np.min(ratios))) if ratios.size else math.nan
    peak = _peak(orbits, "rotor_max", also=(sweep_ds,) if sweep_ds is not None else ())
    interior = peak.unbounded or (math.isfinite(peak.speed) and speeds[0] < peak.speed < speeds[-1])
    return Jump(tuple(float(s) for s in speeds[inside]), tuple(float(x) for x in a), largest, peak, interior)


# --- verdicts ----------------------------------------------------------------------------------------


def _by_holds(holds: int, parts: int) -> str:
    """All parts of a statement hold: reproduced; some: differs; none: contradicted."""
    return REPRODUCED if holds == parts else (CONTRADICTED if holds == 0 else DIFFERS)


def _near(peak: Peak, target: float) -> bool:
    return math.isfinite(peak.speed) and abs(peak.speed - target) <= PEAK_TOLERANCE + 1e-9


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
    """Where a sweep is chaotic (the largest Lyapunov exponent positive beyond its uncertainty) and how strongly."""

    intervals: tuple[tuple[float, float], ...]
    length: float  # speed range, grid points times the step
    exponent: float  # the largest exponent of the chaotic points (NaN: none)
    at: float  # ... and its speed

    def text(self) -> str:
        if not self.intervals:
            return "none"
        return f"{_format_intervals(list(self.intervals))} ({self.length:.3g} of speed)"

    def strongest(self) -> str:
        return "none" if not self.intervals else f"{self.exponent:.3g} at {self.at:.3g}"


def _chaos(ds: xr.Dataset) -> Chaos:
    chaotic = np.atleast_2d(ds.regime.values) == "chaotic"
    at_speed = chaotic.any(axis=0)
    step = _step(ds)
    exponents = np.where(chaotic, np.atleast_2d(ds.lyapunov.values), -np.inf)
    if not chaotic.any():
        return Chaos((), 0.0, math.nan, math.nan)
    j, i = np.unravel_index(int(np.argmax(exponents)), exponents.shape)
    return Chaos(
        tuple(_intervals(ds.speed.values[at_speed], step)),
        float(at_speed.sum() * step),
        float(exponents[j, i]),
        float(ds.speed.values[i]),
    )


def regime_reading(with_wing: xr.Dataset, without: xr.Dataset) -> tuple[str, bool, str]:
    """Statement 5, "the wing brings no new nonlinear behaviour", from the dynamics.

    Chaos is where the largest Lyapunov exponent is positive beyond its
    uncertainty (`rubdyn.post.regimes`). New behaviour: a regime label that
    the no-wing sweep lacks (``undetermined`` and missing responses aside),
    chaos over markedly more speed (`MORE_CHAOS`), or markedly stronger chaos
    (`STRONGER_CHAOS`).
    """
    w, wo = _regimes(with_wing), _regimes(without)
    new = sorted(set(w) - set(wo) - set(NO_RESPONSE) - {"undetermined"})
    cw, cwo = _chaos(with_wing), _chaos(without)
    step = _step(without)
    more = cw.length > MORE_CHAOS * cwo.length + 2 * step
    stronger = bool(cw.intervals) and (not cwo.intervals or cw.exponent > STRONGER_CHAOS * cwo.exponent)
    reason = (
        f"chaos over {cw.text()} with the wing against {cwo.text()} without;"
        f" largest exponent {cw.strongest()} against {cwo.strongest()}"
    )
    if new:
        reason += f"; new regimes: {', '.join(new)}"
    if not (new or more or stronger):
        return REPRODUCED, False, reason
    return CONTRADICTED, True, reason


def spectrum_reading(with_wing: xr.Dataset, without: xr.Dataset) -> tuple[str, bool, str]:
    """Statement 7, "denser spectrum and larger stator share with the wing" (Figs. 6-7)."""
    lines_w, lines_wo = _spectral_lines(with_wing), _spectral_lines(without)
    share_w, share_wo = _stator_share(with_wing), _stator_share(without)
    denser = lines_w >= DENSER_RATIO * lines_wo and lines_w > lines_wo
    larger = share_w >= (1.0 + SHARE_MARGIN) * share_wo
    reason = (
        f"{'denser' if denser else 'not denser'} ({lines_w:.3g} rotor lines against {lines_wo:.3g}), "
        f"stator share {'larger' if larger else 'not larger'} ({_share_text(with_wing, share_wo)})"
    )
    return _by_holds(int(denser) + int(larger), 2), bool(denser or larger), reason


def anisotropy_reading(isotropic: xr.Dataset, anisotropic: xr.Dataset) -> tuple[str, str]:
    """Statement 8, "rotor non-isotropy brings larger amplitudes at lower speed": (verdict, reason).

    Judged on the rotor's motion relative to the wing, where its supports are mounted
    (`ANISOTROPY_VAR`; the absolute motion without a wing): the motion the anisotropic support acts on.
    A response that runs away somewhere has no bounded maximum: it counts as larger than a bounded
    one, two such compare by the length of speed that runs away, and its speed is where the runaway
    begins (the lowest runaway speed, what a run-up meets first).
    """
    iso, aniso = _peak(isotropic, ANISOTROPY_VAR), _peak(anisotropic, ANISOTROPY_VAR)
    r_iso, r_aniso = _runaway_speeds(isotropic), _runaway_speeds(anisotropic)
    step = _step(isotropic)
    if r_iso.size and r_aniso.size:
        l_iso, l_aniso = r_iso.size * step, r_aniso.size * _step(anisotropic)
        larger = l_aniso > l_iso + 0.5 * step
        size = f"runs away over {l_aniso:.3g} of speed against {l_iso:.3g}"
    elif r_iso.size or r_aniso.size:
        larger = bool(r_aniso.size)
        size = "runs away against bounded" if larger else "bounded against runs away"
    else:
        larger = aniso.value >= (1.0 + AMPLITUDE_MARGIN) * iso.value
        size = f"max {aniso.value:.3g} against {iso.value:.3g}"
    s_iso = float(r_iso.min()) if r_iso.size else iso.speed
    s_aniso = float(r_aniso.min()) if r_aniso.size else aniso.speed
    lower = s_aniso < s_iso - 0.5 * step

    def where(runaway: np.ndarray, speed: float) -> str:
        return f"{'runaway from' if runaway.size else 'peak at'} {speed:.3g}"

    reason = (
        f"{'larger' if larger else 'not larger'} ({size}), "
        f"{'at lower speed' if lower else 'not at lower speed'} ({where(r_aniso, s_aniso)} against {where(r_iso, s_iso)})"
    )
    return _by_holds(int(larger) + int(lower), 2), reason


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
    verdict = REPRODUCED if _near(wing["paper"], PAPER_WING_PEAK) else DIFFERS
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
        f" ({'within' if verdict == REPRODUCED else 'not within'} {PEAK_TOLERANCE:g} of {PAPER_WING_PEAK});"
        f" coupled to the engine (`coupled`) the engine mass loads the wing and its peak moves to"
        f" {wing['coupled'].speed:.3g}",
    )


def _s2_wing_frequency(r: Runs) -> Row:
    wing = _wing_peaks(r)
    cfg = config_from_dataset(r.sweeps["paper"])
    own = math.sqrt(cfg.wing.stiffness_ratio / cfg.wing.mass_ratio)
    if _near(wing["paper"], PAPER_WING_FREQUENCY):
        verdict, why = REPRODUCED, "the wing peaks at the printed frequency"
    elif _near(wing["paper"], 1.0 / PAPER_WING_FREQUENCY):
        verdict = CONTRADICTED
        why = (
            f"the printed value is inverted: the wing's own frequency is sqrt(kappa_w/gamma_w) = {own:.3f}"
            f" = 1/{PAPER_WING_FREQUENCY:.3f}, and the wing peaks there ({wing['paper'].speed:.3g}), not at"
            f" {PAPER_WING_FREQUENCY:.3f}"
        )
    else:
        verdict = DIFFERS
        why = f"the wing peaks at {wing['paper'].speed:.3g}, neither at {PAPER_WING_FREQUENCY:.3f} nor at its inverse"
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
    if rotor.unbounded:
        verdict = DIFFERS
        why = (
            f"no bounded maximum: the no-wing response runs away (dry whip) over "
            f"{_format_intervals(list(rotor.runaway))}, next to {rotor.speed:.3g} (the paper: near {PAPER_NO_WING_PEAK})"
        )
    elif _near(rotor, PAPER_NO_WING_PEAK):
        verdict, why = REPRODUCED, f"the no-wing rotor peaks at {rotor.speed:.3g}"
    else:
        verdict = DIFFERS
        why = f"the no-wing rotor peaks at {rotor.speed:.3g}, {rotor.speed - PAPER_NO_WING_PEAK:+.2g} from {PAPER_NO_WING_PEAK}"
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
    return Row(
        6,
        "with the wing the orbits jump between 0.4 and 0.8 and have no maximum over 0.4-2 (Fig. 4)",
        _by_holds(int(jp.jumps) + int(not jp.interior), 2),
        {f: j.text() for f, j in jumps.items()},
        f"the printed model's orbits {'jump' if jp.jumps else 'do not jump'} (x{jp.largest_step:.3g} in one step; "
        f"without the wing x{jr.largest_step:.3g}) and "
        + (f"have an interior maximum: {jp.peak.text()}" if jp.interior else "have no interior maximum")
        + f"; `coupled`: x{jc.largest_step:.3g}, {jc.peak.text()}",
    )


def _s7_spectrum(r: Runs) -> Row:
    cells = {f: f"{_spectral_lines(ds):.3g} rotor lines; stator/rotor {_share_text(ds)}" for f, ds in r.sweeps.items()}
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
    """Every runaway band of the convention's sweeps, by formulation."""
    notes = []
    for key, (sw, _) in runs.items():
        if key[1] != convention:
            continue
        bands = _runaway_bands(sw)
        if bands:
            what = f"`{key[0]}`" + (" with the anisotropic rotor" if len(key) > 2 else "")
            notes.append(f"{what} {_format_intervals(bands)}")
    return notes


def _chaos_section(runs: dict) -> list[str]:
    """Where each default sweep is chaotic and how strongly: the facts behind statement 5, both conventions."""
    lines = [
        "## Chaos: where the largest Lyapunov exponent is positive",
        "",
        "A response that does not settle is `chaotic` when its largest Lyapunov exponent is positive beyond three"
        " times its uncertainty, `quasi-periodic` when it is zero and the 0-1 test finds it regular, `undetermined`"
        " otherwise (docs/theory.md §7). Exponents in units of omega_r; speeds where either sweep direction is chaotic.",
        "",
        "| convention | formulation | chaotic over | largest exponent | quasi-periodic points | undetermined points |",
        "|---|---|---|---|---|---|",
    ]
    for convention in CONVENTIONS:
        for formulation in FORMULATIONS:
            sw = runs[(formulation, convention)][0]
            chaos = _chaos(sw)
            counts = _regimes(sw)
            lines.append(
                f"| `{convention}` | `{formulation}` | {chaos.text()} | {chaos.strongest()} |"
                f" {counts.get('quasi-periodic', 0)} | {counts.get('undetermined', 0)} |"
            )
    return [*lines, ""]


def report_text(runs: dict, step: float, quick: bool) -> str:
    """The generated comparison of the paper's statements with rubdyn's numbers: one verdict per statement."""
    rows = {c: statement_rows(runs, c) for c in CONVENTIONS}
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
            lines.append(f"  The response runs away (dry whip, unbounded) over: {'; '.join(notes)}.")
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
        " three formulations are in the columns.",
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


def write_outputs(runs: dict, out_dir: str | Path, step: float, quick: bool) -> list[Path]:
    """Figures, data and report for the runs of `run_all`."""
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
    written.append(write_text(report_text(runs, step, quick), report))
    return written


def _expected_runs() -> int:
    return len(CONVENTIONS) * (len(FORMULATIONS) + len(ANISOTROPIC_FORMULATIONS))


def reproduce(
    out_dir: str | Path, step: float | None = None, quick: bool = False, progress=None, total=None
) -> list[Path]:
    """Run everything and write it to ``out_dir``; returns the files written (``report.md`` last).

    If interrupted (Ctrl-C; see `rubdyn.analysis.sweep.InterruptGuard`), only the data of the sweeps
    finished so far is written.
    """
    step = (QUICK_STEP if quick else 0.01) if step is None else step
    runs = run_all(step, quick, progress, total)
    complete = len(runs) == _expected_runs() and all(
        not s.attrs["interrupted"] and (len(key) > 2 or (o is not None and not o.attrs["interrupted"]))
        for key, (s, o) in runs.items()
    )
    if complete:
        return write_outputs(runs, out_dir, step, quick)
    data = Path(out_dir) / "data"
    data.mkdir(parents=True, exist_ok=True)
    written = []
    for key, (sw, orbits) in runs.items():
        written.append(write_netcdf(sw, data / f"sweep_{_tag(key)}.nc"))
        if orbits is not None:
            written.append(write_netcdf(orbits, data / f"orbits_{_tag(key)}.nc"))
    return written
