"""Regime labels of a steady window, from the stroboscopic map and the spectrum.

The classifier (docs/theory.md §7), in order:

1. ``runaway`` -- the run reached ``solver.runaway_amplitude`` (dry whip, an undamped resonance, ...);
   ``failed`` -- any other numerical failure (step collapse, step limit).
2. ``no-contact`` -- no sample of the window has ``|d| > h``.
3. ``full-annular-rub`` -- every sample is in contact and the stroboscopic
   map converged (a periodic orbit that never leaves the stator).
4. ``periodic-partial-rub`` -- the stroboscopic map converged to a fixed
   point of its ``m``-th iterate (``period_multiple = m``), contact part of
   the time.
5. Otherwise the window is not periodic; its spectrum decides.
   ``spectral_spread`` is the share of frequency bins (Hann window) needed
   for 99.9 % of the energy of the rotor orbit: a quasi-periodic response has
   a discrete spectrum (lines at combinations of two or more incommensurate
   frequencies) and a small share, a chaotic one a broadband spectrum.
   ``chaotic`` if ``spectral_spread >= CHAOTIC_SPECTRAL_SPREAD``, else
   ``quasi-periodic``. The geometry of the stroboscopic set is reported
   beside it as ``section_spread`` (median thickness of nearest-neighbour
   patches: ~0 on an invariant curve), a diagnostic only: with 100 points it
   did not separate the known cases reliably.

The threshold was set on cases whose regime is known independently, by the
largest Lyapunov exponent (tests/test_regimes.py): the coupled default at
``Omega = 1.2, 1.4, 1.6`` (exponents +0.09, +0.07, +0.15 per time unit;
spectral spread 0.06, 0.02, 0.07) is chaotic; the rotor-stator default at 1.2
and 1.4 and the paper one at 1.2 and 1.4 (exponents ~0; spectral spread
0.0005 to 0.003) are quasi-periodic. It assumes the default window (100
periods of 64 samples); much shorter windows blur the lines and bias the
share upwards.
"""

from __future__ import annotations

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
)
CHAOTIC_SPECTRAL_SPREAD = 0.01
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


def classify(
    status: str,
    converged: bool,
    contact_fraction: float,
    strobe: np.ndarray | None = None,
    z: np.ndarray | None = None,
) -> tuple[str, float, float]:
    """Regime label of one window, with its ``section_spread`` and ``spectral_spread`` (NaN if unused)."""
    nan = float("nan")
    if status == "runaway":
        return "runaway", nan, nan
    if status != "ok":
        return "failed", nan, nan
    if contact_fraction == 0.0:
        return "no-contact", nan, nan
    if converged:
        return ("full-annular-rub" if contact_fraction == 1.0 else "periodic-partial-rub"), nan, nan
    sec = section_spread(strobe) if strobe is not None else nan
    spec = spectral_spread(z) if z is not None else nan
    return ("chaotic" if spec >= CHAOTIC_SPECTRAL_SPREAD else "quasi-periodic"), sec, spec
