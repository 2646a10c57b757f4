"""Regime labels of a steady window, from the stroboscopic map and the largest Lyapunov exponent.

The classifier (docs/theory.md §7), in order:

1. ``runaway`` -- the run reached ``solver.runaway_amplitude`` (dry whip, an undamped resonance, ...);
   ``failed`` -- any other numerical failure (step collapse, step limit).
2. ``no-contact`` -- no sample of the window has ``|d| > h``.
3. ``full-annular-rub`` -- every sample is in contact and the stroboscopic
   map converged (a periodic orbit that never leaves the stator).
4. ``periodic-partial-rub`` -- the stroboscopic map converged to a fixed
   point of its ``m``-th iterate (``period_multiple = m``), contact part of
   the time.
5. Otherwise the response has not settled, and the largest Lyapunov
   exponent ``lambda`` (`rubdyn.timeint.lyapunov`, docs/theory.md §7.1) with
   its uncertainty ``sigma`` decides:

   - ``chaotic`` -- ``lambda > CHAOS_SIGMAS * sigma``: nearby states separate
     exponentially, whatever the spectrum looks like (narrowband chaos has a
     spectrum of a few broadened lines);
   - ``full-annular-rub`` / ``periodic-partial-rub`` -- ``lambda < -CHAOS_SIGMAS * sigma``:
     the response contracts onto a periodic orbit that the transient had not
     reached yet (``converged`` stays 0);
   - the same periodic label when the exponent is zero within its uncertainty but the
     stroboscopic section is still closing in on a point (`settling`): a contraction
     too slow for the exponent's window, plain in the section's steps;
   - ``lambda`` zero within ``CHAOS_SIGMAS * sigma`` otherwise: without an unbalance
     (no forcing) the response is ``self-excited-whirl``, a whirl that the
     system sustains by itself at a frequency of its own; with one it is
     ``quasi-periodic`` if the 0-1 test for chaos (`zero_one`) on the
     stroboscopic section agrees that the motion is regular
     (``K < ZERO_ONE_REGULAR``), else ``undetermined``;
   - ``undetermined`` also when no exponent was computed (``solver.lyapunov = "off"``)
     or the companion run failed.

``section_spread`` and ``spectral_spread`` are kept beside the label as
diagnostics of the window's geometry and spectrum.

How the thresholds were set. ``CHAOS_SIGMAS = 3``: the exponent's block
means are close to normal, so a torus or a slowly contracting orbit is called
chaotic by chance in about one window in a thousand; along the default sweeps
of ``rotor-stator`` and ``coupled`` (200 periods) the exponents of the
points that do not settle are either many ``sigma`` from zero or within one
or two. ``ZERO_ONE_REGULAR = 0.5`` is the midpoint between the test's two
limits (0 regular, 1 chaotic). On the default sweeps (series of 200
stroboscopic points) the responses with a zero exponent give ``K`` from
-0.3 to 0.4, or 0.6 to 0.9 (``undetermined``); most chaotic ones give more
than 0.8, but narrowband chaos can give as little as 0.2, which is why the
test only confirms a zero exponent and never overrides a positive one.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

REGIMES = (
    "no-contact",
    "full-annular-rub",
    "periodic-partial-rub",
    "quasi-periodic",
    "chaotic",
    "runaway",
    "failed",
    "not-run",
    "self-excited-whirl",
    "undetermined",
)
CHAOS_SIGMAS = 3.0
ZERO_ONE_REGULAR = 0.5
ZERO_ONE_FREQUENCIES = 100  # frequencies c of the 0-1 test, evenly spread over ZERO_ONE_BAND
ZERO_ONE_BAND = (math.pi / 5.0, 4.0 * math.pi / 5.0)  # away from the resonances c = 0 and c = pi
ZERO_ONE_CUT = 10  # the mean-square displacement is taken up to a lag of N / ZERO_ONE_CUT
ZERO_ONE_MIN_POINTS = 40
SETTLING_RATIO = 0.5  # late section steps under this share of the early ones: settling onto a periodic orbit
SETTLING_LAGS = 6  # step lags tried (a period-m orbit repeats at lag m)
SETTLING_MIN_POINTS = 16
NEIGHBOURS = 6
SPARE_NEIGHBOURS = 4  # extra KD-tree candidates per point, so ties at the edge are seen
TREE_ROUNDING = 1e-9  # relative bound on the difference of the KD-tree's distances from numpy's


def _nearest(x: np.ndarray) -> np.ndarray:
    """Indices of the ``NEIGHBOURS + 1`` nearest points of every point (itself first), nearest first.

    The same indices, in the same order, as ``np.argsort`` of the row of the
    full Euclidean distance matrix, in O(N) memory: a KD-tree proposes
    ``NEIGHBOURS + 1 + SPARE_NEIGHBOURS`` candidates, their distances are
    recomputed exactly as the matrix would hold them, and a row is taken from
    them only if its ``NEIGHBOURS + 1`` smallest distances are distinct and
    clear of every other point by more than the tree's rounding; the rare
    other rows (duplicate points, ties) sort their full distance row.
    """
    from scipy.spatial import cKDTree

    n = x.shape[0]
    k = NEIGHBOURS + 1
    if not np.isfinite(x).all():  # no tree on non-finite coordinates: every row the plain way
        return np.array([np.argsort(np.linalg.norm(x[i][None, :] - x, axis=-1))[:k] for i in range(n)])
    n_cand = min(n, k + SPARE_NEIGHBOURS)
    tree_dist, cand = cKDTree(x).query(x, k=n_cand)
    exact = np.linalg.norm(x[:, None, :] - x[cand], axis=-1)
    order = np.argsort(exact, axis=1, kind="stable")
    cand = np.take_along_axis(cand, order, axis=1)
    exact = np.take_along_axis(exact, order, axis=1)
    head = exact[:, :k]
    distinct = np.all(np.diff(head, axis=1) > 0.0, axis=1)
    clear_rest = exact[:, k] > head[:, -1] if n_cand > k else np.ones(n, bool)
    clear_tree = head[:, -1] < tree_dist[:, -1] * (1.0 - TREE_ROUNDING) if n_cand < n else np.ones(n, bool)
    near = cand[:, :k].copy()
    for i in np.flatnonzero(~(distinct & clear_rest & clear_tree)):
        near[i] = np.argsort(np.linalg.norm(x[i][None, :] - x, axis=-1))[:k]
    return near


def section_spread(points: np.ndarray) -> float:
    """Median thickness (second/first singular value) of nearest-neighbour patches of a point set.

    Memory is linear in the number of points (`_nearest`), so long records
    (``solver.record_periods`` in the tens of thousands) are measured too.
    """
    pts = np.asarray(points, dtype=float)
    if pts.shape[0] < NEIGHBOURS + 2:
        return float("nan")
    extent = pts.max(axis=0) - pts.min(axis=0)
    keep = extent > 1e-6 * max(extent.max(), 1e-300)
    if not keep.any():
        return 0.0
    x = (pts[:, keep] - pts[:, keep].mean(axis=0)) / extent[keep]
    ratios = []
    for near in _nearest(x):
        patch = x[near] - x[near].mean(axis=0)
        sv = np.linalg.svd(patch, compute_uv=False)
        if sv[0] > 0:
            ratios.append(sv[1] / sv[0])
    return float(np.median(ratios)) if ratios else 0.0


def spectral_spread(z: np.ndarray) -> float:
    """Share of frequency bins (Hann-windowed) holding 99.9 % of the energy of ``z``."""
    zc = np.asarray(z) - np.mean(z)
    if not np.any(zc):
        return 0.0
    power = np.abs(np.fft.fft(zc * np.hanning(zc.size))) ** 2
    ordered = np.sort(power)[::-1]
    share = np.cumsum(ordered) / ordered.sum()
    return float((np.searchsorted(share, 0.999) + 1) / power.size)


def zero_one(phi: np.ndarray) -> float:
    """The 0-1 test for chaos on a series ``phi`` (Gottwald and Melbourne's correlation method): ``K`` near 0
    for regular motion, near 1 for chaos; NaN for fewer than `ZERO_ONE_MIN_POINTS` points.

    For each frequency ``c`` the series drives a planar walk
    ``p(n) = sum_j phi_j cos(j c)``, ``q(n) = sum_j phi_j sin(j c)``; its mean
    square displacement stays bounded for regular motion and grows linearly
    for chaos. ``K_c`` is the correlation of the displacement (less its
    oscillating part) with the lag; ``K`` is the median over ``c``. Written
    here because it is a few array operations with no maintained package.
    """
    phi = np.asarray(phi, dtype=float)
    n_points = phi.size
    if n_points < ZERO_ONE_MIN_POINTS or not np.isfinite(phi).all():
        return math.nan
    if np.ptp(phi) == 0.0:
        return 0.0
    phi = (phi - phi.mean()) / phi.std()
    c = np.linspace(*ZERO_ONE_BAND, ZERO_ONE_FREQUENCIES)
    j = np.arange(1, n_points + 1)
    p = np.cumsum(phi[None, :] * np.cos(np.outer(c, j)), axis=1)
    q = np.cumsum(phi[None, :] * np.sin(np.outer(c, j)), axis=1)
    lags = np.arange(1, n_points // ZERO_ONE_CUT + 1)
    msd = np.array([np.mean((p[:, n:] - p[:, :-n]) ** 2 + (q[:, n:] - q[:, :-n]) ** 2, axis=1) for n in lags]).T
    # phi has zero mean, so the oscillating term (E phi)^2 (1 - cos nc)/(1 - cos c) of the displacement is zero
    lag_c = lags - lags.mean()
    dev = msd - msd.mean(axis=1, keepdims=True)
    denom = np.sqrt((dev**2).sum(axis=1) * (lag_c**2).sum())
    k = np.where(denom > 0.0, (dev @ lag_c) / np.where(denom > 0.0, denom, 1.0), 0.0)
    return float(np.median(k))


def settling(section: np.ndarray) -> bool:
    """Whether the stroboscopic section is still closing in on a periodic orbit (not a closed curve).

    On an invariant circle (a torus) the steps between section points at a
    lag ``m`` stay of the same size over the window; on a response that
    settles onto an ``m``-periodic orbit they shrink geometrically. Settling:
    for some lag ``m <= SETTLING_LAGS`` the median step of the last quarter of
    the window is below `SETTLING_RATIO` times that of the first quarter.
    """
    pts = np.asarray(section, dtype=float)
    quarter = pts.shape[0] // 4
    if pts.shape[0] < SETTLING_MIN_POINTS or not np.isfinite(pts).all():
        return False
    for lag in range(1, SETTLING_LAGS + 1):
        steps = np.linalg.norm(pts[lag:] - pts[:-lag], axis=1)
        if steps.size < 2 * quarter:
            break
        early, late = np.median(steps[:quarter]), np.median(steps[-quarter:])
        if early > 0.0 and late < SETTLING_RATIO * early:
            return True
    return False


class Verdict(NamedTuple):
    """A window's regime label and the diagnostics it was judged on (NaN where unused)."""

    regime: str
    section_spread: float
    spectral_spread: float
    zero_one: float


def classify(
    status: str,
    converged: bool,
    contact_fraction: float,
    strobe: np.ndarray | None = None,
    z: np.ndarray | None = None,
    lyapunov: float = math.nan,
    lyapunov_spread: float = math.nan,
    section: np.ndarray | None = None,
    forced: bool = True,
) -> Verdict:
    """Regime label of one window (see the module doc).

    ``strobe``: the window's stroboscopic points; ``z``: the rotor's complex
    position relative to the wing; ``lyapunov``/``lyapunov_spread``: the
    largest exponent and its uncertainty; ``section``: the stroboscopic
    points of the exponent's window, rotor ``x, y`` relative to the wing in
    the columns (for the 0-1 test); ``forced``: whether the model has an
    unbalance.
    """
    nan = math.nan
    if status == "runaway":
        return Verdict("runaway", nan, nan, nan)
    if status != "ok":
        return Verdict("failed", nan, nan, nan)
    if contact_fraction == 0.0:
        return Verdict("no-contact", nan, nan, nan)
    periodic = "full-annular-rub" if contact_fraction == 1.0 else "periodic-partial-rub"
    if converged:
        return Verdict(periodic, nan, nan, nan)
    sec = section_spread(strobe) if strobe is not None else nan
    spec = spectral_spread(z) if z is not None else nan
    k = max((zero_one(section[:, col]) for col in range(section.shape[1])), default=nan) if section is not None else nan
    if not (math.isfinite(lyapunov) and math.isfinite(lyapunov_spread)):
        return Verdict("undetermined", sec, spec, k)
    resolved = CHAOS_SIGMAS * lyapunov_spread
    if lyapunov > resolved:
        regime = "chaotic"
    elif lyapunov < -resolved:
        regime = periodic
    elif section is not None and settling(section):
        regime = periodic  # a contraction too slow for the exponent's window to resolve, plain in the section
    elif not forced:
        regime = "self-excited-whirl"
    else:
        regime = "quasi-periodic" if k < ZERO_ONE_REGULAR else "undetermined"
    return Verdict(regime, sec, spec, k)
