"""The alternating frequency-time (AFT) evaluation of the contact force (docs/theory.md §8).

The coefficients are synthesised at phases in the time domain, where the
piecewise contact law is evaluated, and the force is projected back onto the
basis. With ``quadrature="events"`` the phases are Gauss-Legendre nodes on
the contact arcs, located first as the roots of ``|d|^2 - h^2`` of the
orbit's gap series (`contact_arcs_of`); with ``"uniform"`` they are the
equally spaced samples of the basis. This module holds the compiled kernels
of that evaluation (switch location, Gauss nodes, the weights of the
contact Jacobian) and the records of one evaluation (`Quadrature`,
`StationAFT`); `rubdyn.hb.problem.HarmonicBalance` assembles them into the
residual and its Jacobians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np

from rubdyn import model
from rubdyn.hb.basis import series_modulus2
from rubdyn.hb.stability import PeriodicOrbitProblem

# which root `_bracketed_root` finds, as int64 values: a Python literal would compile it once per value
ROOT_OF_GAP = np.int64(0)  # of g = |d|^2 - h^2
ROOT_OF_SLOPE = np.int64(1)  # of g'


@nb.njit(cache=True)
def gap_function(gx, gy, h2, theta):
    """``g = |d|^2 - h^2`` of the gap series ``gx, gy`` at ``theta`` and its first two derivatives."""
    g, g1, g2 = series_modulus2(gx, gy, theta)
    return g - h2, g1, g2


@nb.njit(cache=True)
def _bracketed_root(gx, gy, h2, a, b, which):
    """Root of ``g`` (``which = ROOT_OF_GAP``) or ``g'`` (``which = ROOT_OF_SLOPE``) in ``[a, b]`` with a sign change: safeguarded Newton."""
    fa = gap_function(gx, gy, h2, a)[which]
    x = 0.5 * (a + b)
    for _ in range(100):
        vals = gap_function(gx, gy, h2, x)
        f, df = vals[which], vals[which + 1]
        if f == 0.0:
            return x
        if (f > 0.0) == (fa > 0.0):
            a, fa = x, f
        else:
            b = x
        step = f / df if df != 0.0 else 0.0
        xn = x - step
        if not (a < xn < b) or df == 0.0:
            xn = 0.5 * (a + b)
        if abs(xn - x) < 1e-15 * (1.0 + abs(x)) or b - a < 1e-15:
            return xn
        x = xn
    return x


@nb.njit(cache=True)
def contact_switches(gx, gy, h2, ET, dET, roots):
    """Phases in ``[0, 2 pi)`` where ``|d| = h``, in increasing order, written to ``roots``; returns their count.

    ``ET``, ``dET`` are the basis and its derivative on a uniform grid of
    phases, transposed (``ET[l, j]``: function ``l`` at phase ``j``), which
    brackets the sign changes of ``g = |d|^2 - h^2``; a local maximum of
    ``g`` between two free grid points that rises above zero (a short
    grazing contact), or a local minimum between two contact points that
    dips below it (a short free flight), gives its two roots too.
    """
    L, n_grid = ET.shape
    x = np.zeros(n_grid)
    y = np.zeros(n_grid)
    x1 = np.zeros(n_grid)
    y1 = np.zeros(n_grid)
    for l in range(L):  # (phase-inner: the sums over l, in order, run side by side)
        a, b = gx[l], gy[l]
        for j in range(n_grid):
            e, de = ET[l, j], dET[l, j]
            x[j] += e * a
            y[j] += e * b
            x1[j] += de * a
            y1[j] += de * b
    g = np.empty(n_grid + 1)
    dg = np.empty(n_grid + 1)
    for j in range(n_grid):
        g[j] = x[j] * x[j] + y[j] * y[j] - h2
        dg[j] = 2.0 * (x[j] * x1[j] + y[j] * y1[j])
    g[n_grid] = g[0]
    dg[n_grid] = dg[0]
    count = 0
    dth = 2.0 * math.pi / n_grid
    for j in range(n_grid):
        a = j * dth
        b = (j + 1) * dth
        ga, gb, da, db = g[j], g[j + 1], dg[j], dg[j + 1]
        if (ga > 0.0) != (gb > 0.0):
            roots[count] = _bracketed_root(gx, gy, h2, a, b, ROOT_OF_GAP)
            count += 1
        elif ga <= 0.0 and da > 0.0 and db < 0.0:
            tm = _bracketed_root(gx, gy, h2, a, b, ROOT_OF_SLOPE)
            if gap_function(gx, gy, h2, tm)[0] > 0.0:
                roots[count] = _bracketed_root(gx, gy, h2, a, tm, ROOT_OF_GAP)
                roots[count + 1] = _bracketed_root(gx, gy, h2, tm, b, ROOT_OF_GAP)
                count += 2
        elif ga > 0.0 and da < 0.0 and db > 0.0:
            tm = _bracketed_root(gx, gy, h2, a, b, ROOT_OF_SLOPE)
            if gap_function(gx, gy, h2, tm)[0] <= 0.0:
                roots[count] = _bracketed_root(gx, gy, h2, a, tm, ROOT_OF_GAP)
                roots[count + 1] = _bracketed_root(gx, gy, h2, tm, b, ROOT_OF_GAP)
                count += 2
    return count


@nb.njit(cache=True)
def contact_arcs_of(gx, gy, h2, ET, dET):
    """Contact arcs ``(start, end)`` (rows of the returned array, ``end`` may pass ``2 pi``) and a permanent-contact flag.

    ``ET``, ``dET``: the transposed basis on the uniform grid of `contact_switches`.
    """
    roots = np.empty(2 * ET.shape[1] + 2)
    count = contact_switches(gx, gy, h2, ET, dET, roots)
    if count == 0:
        full = gap_function(gx, gy, h2, 0.0)[0] > 0.0
        arcs = np.empty((1 if full else 0, 2))
        if full:
            arcs[0, 0] = 0.0
            arcs[0, 1] = 2.0 * math.pi
        return arcs, full
    tmp = np.empty((count, 2))
    n_arcs = 0
    for i in range(count):
        a = roots[i]
        b = roots[i + 1] if i + 1 < count else roots[0] + 2.0 * math.pi
        if gap_function(gx, gy, h2, 0.5 * (a + b))[0] > 0.0:
            tmp[n_arcs, 0] = a
            tmp[n_arcs, 1] = b
            n_arcs += 1
    return tmp[:n_arcs].copy(), False


@nb.njit(cache=True)
def arc_nodes(arcs, per, gauss_x, gauss_w):
    """Gauss-Legendre phases and weights (of ``(1/2 pi) int dtheta``) on sub-arcs of at most ``per`` rad."""
    total = 0
    for r in range(arcs.shape[0]):
        total += max(1, int(math.ceil((arcs[r, 1] - arcs[r, 0]) / per))) * gauss_x.shape[0]
    theta = np.empty(total)
    weights = np.empty(total)
    j = 0
    for r in range(arcs.shape[0]):
        a, e = arcs[r, 0], arcs[r, 1]
        n_sub = max(1, int(math.ceil((e - a) / per)))
        width = (e - a) / n_sub
        for k in range(n_sub):
            left = a + k * width
            for g in range(gauss_x.shape[0]):
                theta[j] = left + 0.5 * width * (gauss_x[g] + 1.0)
                weights[j] = 0.25 * width * gauss_w[g] / math.pi
                j += 1
    return theta, weights


GAUSS_ORDER = 16
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(GAUSS_ORDER)
QUADRATURES = ("events", "uniform")


@dataclass(frozen=True, eq=False)
class Quadrature:
    """Phases and weights of the projection integral ``(1/2 pi) int_0^2pi f dtheta = sum w_j f(theta_j)``.

    ``arcs`` are the contact arcs ``(start, end)`` (``end`` may pass ``2 pi``);
    ``full`` is set for permanent contact (uniform phases then).
    """

    theta: np.ndarray
    weights: np.ndarray
    arcs: np.ndarray  # (n_arcs, 2)
    full: bool


@nb.njit(cache=True)
def contact_weights(JF, E, dE, omega, n, damped, rx, ry, W):
    """``W[j, (a, b, l)] = (df_a/dd_b) E_l + Omega (df_a/dd'_b) dE_l`` at the phases ``j`` (second term if ``damped``).

    ``JF[j]`` is the state Jacobian of one station's contact force; its
    columns ``rx, ry`` (the station's rotor node) are ``df/dd`` and
    ``n + rx, n + ry`` are ``df/dd'``. ``W`` (``N x 4L``) is what the
    projection ``P`` turns into the station's part of ``dR/dQ``
    (`HarmonicBalance.evaluate`).
    """
    N, L = E.shape
    for j in range(N):
        for a in range(2):
            for b in range(2):
                base = (2 * a + b) * L
                col = rx if b == 0 else ry
                jq = JF[j, a, col]
                if damped:
                    jv = omega * JF[j, a, n + col]
                    for k in range(L):
                        W[j, base + k] = jq * E[j, k] + jv * dE[j, k]
                else:
                    for k in range(L):
                        W[j, base + k] = jq * E[j, k]


class StationAFT(NamedTuple):
    """One station's part of an `Evaluation`: its quadrature and the contact force and Jacobians there.

    ``P`` is the projection onto the basis, ``JF``/``dF`` the state and
    speed derivatives of the force at the phases, ``count`` the phases in
    contact.
    """

    station: int
    quad: Quadrature
    E: np.ndarray
    dE: np.ndarray
    P: np.ndarray
    JF: np.ndarray
    dF: np.ndarray
    count: int


def gap_coefficients(problem: PeriodicOrbitProblem, Q, station: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Fourier coefficients of one station's gap ``d`` of eq. 1 (x and y), offsets included."""
    return model.gap_fourier(np.ascontiguousarray(problem.shape(Q)), problem.system.stations[station])


_gap_series = model.gap_fourier  # the former name here of `rubdyn.model.laws.station.gap_fourier`


@nb.njit(cache=True)
def normal_forces(Y, n, E, omega, par, out):
    """`rubdyn.model.contact.normal_force` at the states ``Y[j]``, phase ``cos, sin = E[j, 1], E[j, 2]``, into ``out``."""
    for j in range(Y.shape[0]):
        out[j] = model.normal_force(Y[j], n, E[j, 1], E[j, 2], omega, par)
