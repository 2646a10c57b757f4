"""Harmonic balance by alternating frequency/time (AFT) on the real model (docs/theory.md §8).

A periodic response of period ``T = 2 pi/Omega`` is written per DOF in a real
Fourier basis with the constant term,

    q_i(theta) = Q[i, 0] + sum_k Q[i, 2k-1] cos(k theta) + Q[i, 2k] sin(k theta),   theta = Omega t,

``k = 1..H``. The wing breaks rotational symmetry and the stator offset makes
the orbit off-centre, so no complex (whirl) shortcut is taken. Galerkin
projection of

    M q'' + C q' + K q = Omega^2 (a cos + b sin) + B f_c(q, q', t)

(the matrices of `rubdyn.model.system.build`, the equations time integration uses)
gives the residual, with ``D`` the derivative in coefficient space,

    R(Q, Omega) = Omega^2 M Q D^2 + Omega C Q D + K Q - Omega^2 [a | b]_1 - B P f_c(E Q^T, Omega dE Q^T).

AFT: the coefficients are synthesised at phases in the time domain, the true
piecewise contact law is evaluated there with the compiled
`rubdyn.model.contact.contact_force_cs` (zero where ``|d| <= h``), and the force is
projected back onto the basis. Two placements of the phases
(``quadrature``):

- ``"events"`` (default): the contact switches of the orbit (roots of
  ``|d|^2 - h^2`` of its Fourier series, grazing arcs between grid points
  included) are located first, and the projection integral is taken over the
  contact arcs only, by Gauss-Legendre rules on sub-arcs (uniform
  trapezoidal samples, which are spectrally accurate, when the contact is
  permanent). The force is smooth on each arc, so the projection is accurate
  to rounding and the residual is as smooth as the continuous Galerkin
  residual (continuously differentiable; only a grazing onset of a new arc
  bends the branch sharply).
- ``"uniform"``: the classical ``N`` equally spaced samples. The kink of the
  force at ``|d| = h`` then aliases at ``O(N^-2)`` and the discrete residual
  has a corner each time a sample crosses ``|d| = h``; kept for comparison.

The Jacobian is analytic, not finite differences: the compiled
`rubdyn.model.contact.contact_jacobian_cs` at every phase, pushed through the same
synthesis and projection,

    dR/dQ = lin(Omega) - B P [J_q(t_j) E + Omega J_v(t_j) dE].

The contact arcs move with ``Q``; since the force vanishes at their ends
(``c_c = 0``) that adds nothing (Leibniz), and with contact damping, where the
force jumps there, the boundary terms are added. ``dR/dOmega`` is analytic as
well (the damping force is linear in the velocities, which scale with
``Omega`` at fixed ``Q``). So the Jacobian is exact to the accuracy of the
quadrature, and Newton's method converges quadratically down to rounding.

With several contact stations (docs/theory.md §14) every station has its own
contact arcs and quadrature; its force enters through its two columns of
``B`` and its gap map ``S_s`` (``d_s = S_s q + offsets``), and the contact
terms of ``R`` and of the Jacobians are sums over the stations.

Unknowns are ordered DOF-major: ``x[i * L + k] = Q[i, k]``, ``L = 2H + 1``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numba as nb
import numpy as np
import xarray as xr

from rubdyn import model
from rubdyn.config import units
from rubdyn.config.checks import check_speed
from rubdyn.config.schema import Config
from rubdyn.errors import ConfigError, shown
from rubdyn.hb import stability as _stability
from rubdyn.io import provenance
from rubdyn.model.contact import aft_contact
from rubdyn.model.handle import Model, config_and_system
from rubdyn.model.parameters import (  # noqa: F401  (imported from here by former users)
    P_CC,
    P_ERX,
    P_ERY,
    P_ESX,
    P_ESY,
    P_EXP,
    P_H,
    P_KC,
    P_RX,
    P_RY,
    P_SX,
    P_SY,
)
from rubdyn.model.tables import SpeedTables
from rubdyn.post import stations as _stations

MAX_HARMONICS = 200
LADDER_HARMONICS = 8  # one-point solves without a guess start with this many harmonics
# which root `_bracketed_root` finds, as int64 values: a Python literal would compile it once per value
ROOT_OF_GAP = np.int64(0)  # of g = |d|^2 - h^2
ROOT_OF_SLOPE = np.int64(1)  # of g'


# --------------------------------------------------------------------------
# Fourier basis
# --------------------------------------------------------------------------


# Stability (Floquet) needs about 20 harmonics: with 10 the labels are wrong over much of the
# default rub range (e.g. coupled at 1.0: |mu| 1.17 with 10, 0.991 with 20 and 40).
DEFAULT_HARMONICS = 20


def default_samples(harmonics: int) -> int:
    """The phase grid: a power of two >= 16 (H + 1), at least 256.

    With ``quadrature="uniform"`` these are the AFT samples: the contact force
    has kinks (jumps with ``c_c > 0``), so its harmonics decay slowly and
    alias back onto the retained ones, and many samples per harmonic keep
    that below the truncation error. With ``"events"`` the grid brackets the
    contact switches and sets the density of the Gauss rules (about that many
    nodes per period in contact).
    """
    return max(256, 1 << math.ceil(math.log2(16 * (harmonics + 1))))


@dataclass(frozen=True, eq=False)
class FourierBasis:
    """Real Fourier basis ``[1, cos theta, sin theta, ..., cos H theta, sin H theta]`` and its AFT matrices.

    ``E[j, l]`` is basis function ``l`` at ``theta_j = 2 pi j / N`` and ``dE``
    its ``theta``-derivative; ``D`` maps coefficients to those of the
    ``theta``-derivative (``Q -> Q D``). The projection back onto the basis
    is ``2 w_j E[j, l]`` (half that for ``l = 0``) with quadrature weights
    ``w_j`` (``1/N`` here): see `HarmonicBalance.evaluate`.
    """

    harmonics: int
    samples: int
    theta: np.ndarray
    E: np.ndarray
    dE: np.ndarray
    D: np.ndarray
    cos1: np.ndarray  # cos(theta_j), sin(theta_j): the excitation phase at the samples
    sin1: np.ndarray

    @property
    def size(self) -> int:
        return 2 * self.harmonics + 1

    @functools.cached_property
    def ET(self) -> np.ndarray:
        """``E`` transposed, contiguous (for sums over the basis at every phase at once)."""
        return np.ascontiguousarray(self.E.T)

    @functools.cached_property
    def dET(self) -> np.ndarray:
        return np.ascontiguousarray(self.dE.T)


def fourier_basis(harmonics: int, samples: int | None = None) -> FourierBasis:
    """The basis of ``harmonics`` harmonics with ``samples`` AFT phases (default `default_samples`)."""
    H = int(harmonics)
    try:
        N = default_samples(H) if samples is None else int(samples)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"samples (AFT phases) must be an integer, got {shown(samples)}", "samples") from None
    if N < 2 * H + 2:
        raise ConfigError(
            f"samples (AFT phases) must be at least 2 * harmonics + 2 = {2 * H + 2}, got {shown(N)}", "samples"
        )
    theta = 2.0 * np.pi * np.arange(N) / N
    E = synthesis_matrix(H, theta)
    L = 2 * H + 1
    D = np.zeros((L, L))
    for k in range(1, H + 1):
        D[2 * k - 1, 2 * k] = -k  # d/dtheta cos k theta = -k sin k theta
        D[2 * k, 2 * k - 1] = k
    return FourierBasis(H, N, theta, E, E @ D.T, D, np.cos(theta), np.sin(theta))


def synthesis_matrix(harmonics: int, theta: np.ndarray) -> np.ndarray:
    """``E[j, l]``: the basis functions at the phases ``theta``."""
    theta = np.asarray(theta, dtype=float)
    k = np.arange(1, harmonics + 1)
    E = np.empty((theta.size, 2 * harmonics + 1))
    E[:, 0] = 1.0
    E[:, 1::2] = np.cos(np.outer(theta, k))
    E[:, 2::2] = np.sin(np.outer(theta, k))
    return E


# --------------------------------------------------------------------------
# compiled AFT kernel
# --------------------------------------------------------------------------


@nb.njit(cache=True)
def series_modulus2(cx, cy, theta):
    """``x^2 + y^2`` of two real Fourier series ``cx, cy`` at ``theta``, and its first two ``theta``-derivatives."""
    H = (cx.shape[0] - 1) // 2
    c1 = math.cos(theta)
    s1 = math.sin(theta)
    x, y = cx[0], cy[0]
    x1 = y1 = x2 = y2 = 0.0
    ck, sk = 1.0, 0.0
    for k in range(1, H + 1):
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
        a, b = cx[2 * k - 1], cx[2 * k]
        x += a * ck + b * sk
        x1 += k * (b * ck - a * sk)
        x2 -= k * k * (a * ck + b * sk)
        a, b = cy[2 * k - 1], cy[2 * k]
        y += a * ck + b * sk
        y1 += k * (b * ck - a * sk)
        y2 -= k * k * (a * ck + b * sk)
    return x * x + y * y, 2.0 * (x * x1 + y * y1), 2.0 * (x1 * x1 + x * x2 + y1 * y1 + y * y2)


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


@nb.njit(cache=True)
def basis_at(harmonics, theta):
    """``E`` and its ``theta``-derivative ``dE`` at the phases ``theta`` (cos/sin recurrences)."""
    N = theta.shape[0]
    L = 2 * harmonics + 1
    E = np.empty((N, L))
    dE = np.empty((N, L))
    for j in range(N):
        c1 = math.cos(theta[j])
        s1 = math.sin(theta[j])
        E[j, 0] = 1.0
        dE[j, 0] = 0.0
        ck, sk = 1.0, 0.0
        for k in range(1, harmonics + 1):
            ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
            E[j, 2 * k - 1] = ck
            E[j, 2 * k] = sk
            dE[j, 2 * k - 1] = -k * sk
            dE[j, 2 * k] = k * ck
    return E, dE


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


# --------------------------------------------------------------------------
# the discretised problem
# --------------------------------------------------------------------------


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


@nb.njit(cache=True)
def assemble_jacobian(
    w, lin_ptr, lin_cols, lin_m, lin_c, lin_k, G, Gb, S, B, active, boundary, contact_scale, scale, out
):
    """``out[:nL, :nL] = scale (w^2 K_M + w K_C + K_K - contact_scale sum_s B_s (G_s S_s + Gb_s))``: ``dR/dQ`` (DOF-major).

    The linear part is given by its nonzero entries, row by row (row ``r``
    has ``lin_*[lin_ptr[r]:lin_ptr[r + 1]]`` in columns ``lin_cols``). Per
    contact station ``s`` (those with bit ``s`` of the integer ``active`` set): ``G[s L + k, (a, b, l)]``
    is the projected ``df_a/dd_b`` against basis function ``l`` (``P W``),
    ``S[s]`` its gap map, ``B[:, 2s:2s+2]`` its force input, and where
    bit ``s`` of ``boundary`` ``Gb[s L + k]`` (``2 x n x L``) the Leibniz terms of its
    moving arc ends (the stations' blocks stacked). Each row is written in one pass.
    """
    n = B.shape[0]
    n_st = S.shape[0]
    nL = out.shape[0]
    L = nL // n
    w2 = w * w
    coupled = np.zeros((n, n), dtype=np.bool_)
    for s in range(n_st):
        if not (active >> s) & 1:
            continue
        moving_ends = (boundary >> s) & 1 == 1
        for i in range(n):
            for m in range(n):
                for a in range(2):
                    for b in range(2):
                        coupled[i, m] |= B[i, 2 * s + a] != 0.0 and (S[s, b, m] != 0.0 or moving_ends)
    acc = np.empty(L)
    gm = np.empty(L)
    for i in range(n):
        for k in range(L):
            r = i * L + k
            for c in range(nL):
                out[r, c] = 0.0
            for e in range(lin_ptr[r], lin_ptr[r + 1]):
                out[r, lin_cols[e]] = w2 * lin_m[e] + w * lin_c[e] + lin_k[e]
            for m in range(n):
                if not coupled[i, m]:
                    continue
                acc[:] = 0.0
                for s in range(n_st):
                    if not (active >> s) & 1:
                        continue
                    for a in range(2):
                        bia = B[i, 2 * s + a]
                        if bia == 0.0:
                            continue
                        gm[:] = 0.0
                        for b in range(2):
                            smb = S[s, b, m]
                            if smb != 0.0:
                                col = (2 * a + b) * L
                                for l in range(L):
                                    gm[l] += G[s * L + k, col + l] * smb
                        if (boundary >> s) & 1:
                            for l in range(L):
                                gm[l] += Gb[s * L + k, a, m, l]
                        for l in range(L):
                            acc[l] += bia * gm[l]
                for l in range(L):
                    out[r, m * L + l] -= contact_scale * acc[l]
            if scale != 1.0:
                for c in range(nL):
                    out[r, c] *= scale


# `assemble_jacobian`'s ``G`` when no station is in contact, ``Gb`` when none has Leibniz terms
_NO_PROJECTION = np.zeros((0, 1))
_NO_BOUNDARY = np.zeros((0, 2, 1, 1))


def _stacked(parts: dict[int, np.ndarray], n_st: int, shape: tuple[int, ...], empty: np.ndarray) -> np.ndarray:
    """The per-station arrays ``parts[s]`` (``shape``) stacked along their first axis, station by station.

    Zeros for the stations not in ``parts``; ``empty`` if none is.
    """
    if not parts:
        return empty
    if n_st == 1:
        return np.ascontiguousarray(parts[0])
    out = np.zeros((n_st, *shape))
    for s, value in parts.items():
        out[s] = value
    return out.reshape(n_st * shape[0], *shape[1:])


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


@dataclass(eq=False)
class Evaluation:
    """The residual ``R`` of `HarmonicBalance.evaluation` at one point and the pieces of its Jacobians.

    ``count`` is the number of phases in contact (over all stations);
    ``stations`` holds the part of each station that has phases in contact.
    """

    problem: HarmonicBalance
    Q: np.ndarray
    omega: float
    contact_scale: float
    _QD: np.ndarray = field(repr=False)
    _QDD: np.ndarray = field(repr=False)
    R: np.ndarray | None = None
    count: int = 0
    scale: float = 1.0  # `HarmonicBalance.residual_scale` at this point
    stations: list[StationAFT] = field(default_factory=list, repr=False)

    def jacobians(self, scale: float = 1.0, out: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(scale dR/dQ, dR/dOmega)`` (flat); with ``out`` (``size x (size + 1)``) written into it, side by side.

        The contact part is the exact Jacobian of the AFT force (module doc),
        summed over the stations: ``- B_s P_s [J_q(t_j) E + Omega J_v(t_j) dE] S_s``.
        """
        pb = self.problem
        sys = pb.system
        n, L = pb.n_dof, pb.basis.size
        nL = n * L
        n_st = sys.n_stations
        w = self.omega
        cs = self.contact_scale
        if out is None:
            out = np.empty((nL, nL + 1))
        J = out[:, :nL]
        dRdw = 2.0 * w * (sys.M @ self._QDD) + pb.linear_at(w)[1] @ self._QD - 2.0 * w * pb._load
        if pb._tables is not None:
            dK, dC = pb._tables.slopes(w)
            dRdw += w * (dC @ self._QD) + dK @ self.Q
        lin_c, lin_k = pb._lin_values(w)
        active = boundary = 0  # bitmasks of the stations in contact, and of those with Leibniz terms
        parts = [part for part in self.stations if part.count > 0]
        G_of, Gb_of = {}, {}
        for part in parts:
            k = part.station
            # the force depends on the state through the gap d = S q (and d' = S q'): project
            # df/dd and df/dd' (the rotor-node columns of the state Jacobian), then spread with S
            W = np.empty((part.E.shape[0], 4 * L))
            rx, ry = pb._rotor_cols[k]
            contact_weights(part.JF, part.E, part.dE, w, n, pb._moving[k], rx, ry, W)
            G_of[k] = part.P @ W
            active |= 1 << k
            quad = part.quad
            if pb._damped[k] and quad.arcs.shape[0] and not quad.full:
                Gb_of[k] = pb._boundary_terms(self.Q, w, quad, k)
                boundary |= 1 << k
        G = _stacked(G_of, n_st, (L, 4 * L), _NO_PROJECTION)
        Gb = _stacked(Gb_of, n_st, (L, 2, n, L), _NO_BOUNDARY)
        assemble_jacobian(
            w,
            pb._lin_ptr,
            pb._lin_cols,
            pb._lin_m,
            lin_c,
            lin_k,
            G,
            Gb,
            pb._gap_map,
            sys.B,
            active,
            boundary,
            cs,
            float(scale),
            J,
        )
        for part in parts:
            if pb._moving[part.station]:
                dRdw -= cs * (pb._B_blocks[part.station] @ (part.P @ part.dF).T)
        out[:, nL] = dRdw.ravel()
        return J, out[:, nL]


@dataclass(frozen=True, eq=False)
class HarmonicBalance:
    """The HB residual of one config and basis: ``R(Q, Omega)`` and its exact derivatives.

    ``Q`` is an ``(n_dof, L)`` array or its DOF-major flattening.
    ``contact_scale`` multiplies the contact force (1: the model; 0: linear),
    used by the contact homotopy of `solve`. Every contact station of the
    system contributes its force on its own contact arcs (docs/theory.md §14).
    """

    cfg: Config
    system: model.System
    basis: FourierBasis
    kind: str
    _gap_map: np.ndarray = field(repr=False)  # S[s] with d_s = S[s] q + offsets (from model.gap_cs), per station
    # nonzero entries of the linear part of dR/dQ, w^2 kron(M, D^2^T) + w kron(C, D^T) + kron(K, I)
    _lin_ptr: np.ndarray = field(repr=False)
    _lin_cols: np.ndarray = field(repr=False)
    _lin_m: np.ndarray = field(repr=False)
    _lin_c: np.ndarray = field(repr=False)
    _lin_k: np.ndarray = field(repr=False)
    _load: np.ndarray = field(repr=False)
    _B_blocks: tuple[np.ndarray, ...] = field(repr=False)  # B[:, 2s:2s+2]: station s's force input
    _rotor_cols: tuple[tuple[int, int], ...] = field(repr=False)  # the indices of station s's rotor node in q
    _moving: tuple[bool, ...] = field(repr=False)  # station s's force depends on the velocities
    _damped: tuple[bool, ...] = field(repr=False)  # station s has contact damping (its force jumps at a switch)
    _arc_memo: dict = field(default_factory=dict, repr=False)
    #: a linear part tabulated over speed (`rubdyn.model.tables.SpeedTables`, docs/theory.md §15), else None
    _tables: Any = field(default=None, repr=False)
    _lin_index: tuple | None = field(default=None, repr=False)  # (i, m, k, l) of each nonzero of the linear part

    def linear_at(self, w: float) -> tuple[np.ndarray, np.ndarray]:
        """``K(w)``, ``C(w)``: the system's, or their interpolation in its speed table."""
        if self._tables is None:
            return self.system.K, self.system.C
        return self._tables.at(w)

    def _lin_values(self, w: float) -> tuple[np.ndarray, np.ndarray]:
        """The nonzero entries of ``kron(C(w), D^T)`` and ``kron(K(w), I)`` (those of the problem at one speed)."""
        if self._tables is None:
            return self._lin_c, self._lin_k
        i, m, k, l = self._lin_index
        K, C = self._tables.at(w)
        D = self.basis.D
        return np.ascontiguousarray(C[i, m] * D.T[k, l]), np.ascontiguousarray(K[i, m] * (k == l))

    @property
    def n_dof(self) -> int:
        return self.system.n_dof

    @property
    def n_stations(self) -> int:
        return self.system.n_stations

    @property
    def length_scale(self) -> float:
        """The clearance ``h`` (the smallest of the stations'): the length unit of tolerances and continuation."""
        return float(model.clearance(self.system.stations).min())

    @property
    def size(self) -> int:
        """Number of unknowns ``n_dof (2H + 1)``."""
        return self.system.n_dof * self.basis.size

    def shape(self, Q: np.ndarray) -> np.ndarray:
        return np.asarray(Q, dtype=float).reshape(self._dims)

    @functools.cached_property
    def _dims(self) -> tuple[int, int]:
        return self.system.n_dof, self.basis.size

    def states(self, Q: np.ndarray, omega: float) -> np.ndarray:
        """First-order states ``[q, q']`` at the AFT phases, shape ``(N, 2 n_dof)``."""
        Q = self.shape(Q)
        return np.ascontiguousarray(np.hstack([self.basis.E @ Q.T, omega * (self.basis.dE @ Q.T)]))

    def state_at(self, Q, omega: float, theta: float = 0.0) -> np.ndarray:
        """The first-order state ``[q, q']`` of the orbit at phase ``theta`` (default: excitation phase 0)."""
        Q = self.shape(Q)
        e = synthesis_matrix(self.basis.harmonics, np.array([theta]))[0]
        return np.concatenate([Q @ e, omega * (Q @ self.basis.D) @ e])

    def arcs(self, Q, omega: float | None = None, station: int = 0) -> tuple[tuple[tuple[float, float], ...], bool]:
        """Contact arcs ``((start, end), ...)`` of one station along the orbit and whether its contact is permanent.

        With ``no-pull`` contact damping the arcs end where the normal force
        falls to zero (which needs ``omega``); otherwise where ``|d| = h``.
        """
        Q = np.ascontiguousarray(self.shape(Q))
        key = (Q.tobytes(), None if omega is None else float(omega))
        # the last orbit asked for, per station: post-processing asks for it several times
        memo = self._arc_memo.setdefault(station, {})
        if memo.get("key") != key:
            arcs, full = self._arcs(Q, omega, station)
            memo["key"], memo["value"] = key, (tuple((float(a), float(b)) for a, b in arcs), bool(full))
        return memo["value"]

    def _arcs(self, Q, omega: float | None = None, station: int = 0) -> tuple[np.ndarray, bool]:
        par = self.system.stations[station]
        gx, gy = gap_coefficients(self, Q, station)
        arcs, full = contact_arcs_of(gx, gy, model.clearance(par) ** 2, self.basis.ET, self.basis.dET)
        if omega is not None and model.no_pull_damped(par) and arcs.shape[0]:
            arcs, full = self._pushing(Q, float(omega), arcs, full, station)
        return arcs, full

    def _pushing(self, Q, omega: float, arcs: np.ndarray, full: bool, station: int = 0) -> tuple[np.ndarray, bool]:
        """The parts of the geometric arcs where a no-pull normal force pushes (`rubdyn.model.contact.normal_force` > 0).

        There the force is continuous (it falls to zero), so these ends add no
        Leibniz terms; the force only jumps where contact starts.
        """
        from scipy.optimize import brentq

        Q = self.shape(Q)
        n, par = self.n_dof, self.system.stations[station]
        H = self.basis.harmonics

        def force(theta: float) -> float:
            E, dE = basis_at(H, np.array([theta]))
            y = np.concatenate([Q @ E[0], omega * (Q @ dE[0])])
            return model.normal_force(y, n, math.cos(theta), math.sin(theta), omega, par)

        pieces = []
        for a, b in arcs:
            theta = np.linspace(
                a, b, 2 * GAUSS_ORDER * max(2, int(math.ceil((b - a) * self.basis.samples / (2.0 * np.pi)))) + 1
            )
            E, dE = basis_at(H, theta)
            Y = np.ascontiguousarray(np.hstack([E @ Q.T, omega * (dE @ Q.T)]))
            values = np.empty(theta.size)
            normal_forces(Y, n, E, omega, par, values)
            push = values > 0.0
            start = a if push[0] else None
            for j in np.flatnonzero(push[1:] != push[:-1]) + 1:
                root = brentq(force, theta[j - 1], theta[j], xtol=1e-14)
                if push[j]:
                    start = root
                else:
                    pieces.append((start, root))
                    start = None
            if start is not None:
                pieces.append((start, b))
        if full:
            if len(pieces) == 1 and pieces[0] == (arcs[0, 0], arcs[0, 1]):
                return arcs, True
            if len(pieces) > 1 and pieces[0][0] == 0.0 and pieces[-1][1] == 2.0 * np.pi:
                pieces = [(pieces[-1][0], pieces[0][1] + 2.0 * np.pi)] + pieces[1:-1]
        return np.array(pieces, dtype=float).reshape(-1, 2), False

    def quadrature(self, Q, omega: float | None = None, station: int = 0) -> Quadrature:
        """Where one station's contact force is sampled (see the module doc, ``quadrature``)."""
        b = self.basis
        uniform = np.full(b.samples, 1.0 / b.samples)
        if self.kind == "uniform":
            return Quadrature(b.theta, uniform, np.zeros((0, 2)), False)
        arcs, full = self._arcs(Q, omega, station)
        if full:
            return Quadrature(b.theta, uniform, arcs, True)
        if arcs.shape[0] == 0:
            return Quadrature(np.zeros(0), np.zeros(0), arcs, False)
        theta, weights = arc_nodes(arcs, 2.0 * np.pi * GAUSS_ORDER / b.samples, _GAUSS_X, _GAUSS_W)
        return Quadrature(theta, weights, arcs, False)

    def evaluate(self, Q, omega: float, *, jacobian: bool = True, contact_scale: float = 1.0):
        """``(R, dR/dQ, dR/dOmega, n_contact)``: flat residual, its exact Jacobians, phases in contact.

        Without ``jacobian`` the two derivatives are ``None``.
        """
        ev = self.evaluation(Q, omega, contact_scale=contact_scale)
        if not jacobian:
            return ev.R, None, None, ev.count
        J, dRdw = ev.jacobians()
        return ev.R, J, dRdw, ev.count

    def evaluation(self, Q, omega: float, *, contact_scale: float = 1.0) -> Evaluation:
        """The residual at ``(Q, omega)``, with what its Jacobians are assembled from (`Evaluation.jacobians`).

        A solver that may not need the Jacobian of a trial point (a rejected
        Newton step) computes the residual only and the Jacobian on demand,
        without evaluating the contact force again. Each station's force is
        sampled on its own quadrature and enters through its columns of ``B``.
        """
        b = self.basis
        sys = self.system
        Q = self.shape(Q)
        w = float(omega)
        D = b.D
        QD = Q @ D
        QDD = QD @ D
        K, C = self.linear_at(w)
        KQ = K @ Q
        MQDD = sys.M @ QDD
        R = w * w * MQDD + w * (C @ QD) + KQ - w * w * self._load
        ev = Evaluation(self, Q, w, contact_scale, QD, QDD)
        ev.scale = self._scale_of(KQ, MQDD, w)
        on_grid = None  # the uniform phases' basis, projection and states, shared by the stations that use them
        for k in range(sys.n_stations):
            quad = self.quadrature(Q, w, k)
            N = quad.theta.size
            if N == 0:
                continue
            if quad.theta is b.theta:
                if on_grid is None:
                    on_grid = self._sampled(Q, w, quad, b.E, b.dE, b.cos1, b.sin1)
                E, dE, cs, sn, P, Y = on_grid
            else:
                E, dE = basis_at(b.harmonics, quad.theta)
                cs, sn = np.ascontiguousarray(E[:, 1]), np.ascontiguousarray(E[:, 2])
                E, dE, cs, sn, P, Y = self._sampled(Q, w, quad, E, dE, cs, sn)
            F = np.empty((N, 2))
            JF = np.empty((N, 2, 2 * self.n_dof))
            dF = np.empty((N, 2))
            count = aft_contact(Y, self.n_dof, cs, sn, w, sys.stations[k], F, JF, dF)
            R -= contact_scale * (self._B_blocks[k] @ (P @ F).T)
            ev.count += count
            ev.stations.append(StationAFT(k, quad, E, dE, P, JF, dF, count))
        ev.R = R.ravel()
        return ev

    @staticmethod
    def _sampled(Q, w, quad, E, dE, cs, sn):
        """``(E, dE, cos, sin, P, Y)`` at the phases of ``quad``: basis, projection onto it and the states there."""
        # projection: coefficient k of f is (1/pi) int f e_k (k >= 1), (1/2 pi) int f (k = 0)
        P = (E * (2.0 * quad.weights)[:, None]).T
        P[0] *= 0.5
        Y = np.ascontiguousarray(np.hstack([E @ Q.T, w * (dE @ Q.T)]))
        return E, dE, cs, sn, P, Y

    def _boundary_terms(self, Q, omega: float, quad: Quadrature, station: int = 0) -> np.ndarray:
        """Leibniz terms of one station's moving arc ends, ``+- f(theta_r) e_k(theta_r) d theta_r / dQ`` (``c_c > 0``).

        The force jumps there by its damping part; ``d theta_r/dQ = -(dg/dQ)/(dg/dtheta)``
        with ``g = |d|^2 - h^2``.
        """
        par = self.system.stations[station]
        b = self.basis
        n, L = self.n_dof, b.size
        h2 = model.clearance(par) ** 2
        gx, gy = gap_coefficients(self, Q, station)
        G = np.zeros((L, 2, n, L))
        sel = self._gap_map[station]  # d = sel q + offsets
        norm = np.full(L, 1.0 / np.pi)
        norm[0] = 0.5 / np.pi
        for a, e in quad.arcs:
            for th, sign in ((a, -1.0), (e, 1.0)):
                g1 = gap_function(gx, gy, h2, th)[1]
                if g1 == 0.0:
                    continue
                basis = synthesis_matrix(b.harmonics, np.array([th]))[0]
                y = np.concatenate([Q @ basis, omega * (Q @ b.D) @ basis])
                cth, sth = math.cos(th), math.sin(th)
                if model.no_pull_damped(par) and model.normal_force(y, n, cth, sth, omega, par) <= 0.0:
                    continue  # a no-pull force has already fallen to zero (continuously) at this end
                fx, fy = model.contact_force_cs(y, n, cth, sth, omega, par)
                dx, dy = basis @ gx, basis @ gy
                dgdq = 2.0 * (dx * sel[0] + dy * sel[1])  # (n,), times basis over l
                dtheta = -np.outer(dgdq, basis) / g1  # (n, L)
                force = np.array([fx, fy])
                G += sign * (norm * basis)[:, None, None, None] * force[None, :, None, None] * dtheta[None, None, :, :]
        return G

    def residual_scale(self, Q, omega: float) -> float:
        """Size of the terms of the residual (for relative tolerances; `Evaluation.scale` at an evaluated point)."""
        Q = self.shape(Q)
        w = float(omega)
        D = self.basis.D
        return self._scale_of(self.linear_at(w)[0] @ Q, self.system.M @ (Q @ D @ D), w)

    def _scale_of(self, KQ: np.ndarray, MQDD: np.ndarray, w: float) -> float:
        terms = (np.abs(KQ).max(), w * w * np.abs(MQDD).max(), w * w * np.abs(self._load).max())
        return max(max(terms), 1e-300)

    def linear_guess(self, omega: float) -> np.ndarray:
        """Coefficients of the no-contact steady response (`rubdyn.model.system.linear_response`).

        At an undamped natural frequency there is none (the dynamic stiffness is
        singular): the guess is then zero, the HB counterpart of a start from rest.
        """
        Q = np.zeros((self.n_dof, self.basis.size))
        if self._tables is not None:
            from rubdyn.model.tables import system_at_speed

            X = model.linear_response(self.cfg, omega, system_at_speed(self.system, omega), finite=True)
        else:
            X = model.linear_response(self.cfg, omega, self.system, finite=True)
        if X is not None:
            Q[:, 1] = X.real  # Re(X e^{i theta}) = Re X cos - Im X sin
            Q[:, 2] = -X.imag
        return Q

    def with_harmonics(self, harmonics: int, samples: int | None = None) -> HarmonicBalance:
        return make_problem(self.cfg, harmonics, samples, quadrature=self.kind, system=self.system)

    def resize(self, Q: np.ndarray, harmonics: int) -> np.ndarray:
        """Coefficients padded with zeros (or truncated) to ``harmonics``."""
        Q = np.asarray(Q, dtype=float).reshape(self.n_dof, -1)
        L = 2 * harmonics + 1
        out = np.zeros((self.n_dof, L))
        m = min(L, Q.shape[1])
        out[:, :m] = Q[:, :m]
        return out


def make_problem(
    cfg: Config,
    harmonics: int = DEFAULT_HARMONICS,
    samples: int | None = None,
    *,
    quadrature: str = "events",
    system: model.System | None = None,
) -> HarmonicBalance:
    """The `HarmonicBalance` problem of a config with ``harmonics`` harmonics.

    ``samples`` is the number of uniform AFT phases (``"uniform"``) or of the
    grid that brackets the contact switches and sets the density of the Gauss
    rules (``"events"``); default `default_samples`. ``system``: the model to
    balance (default ``rubdyn.model.build(cfg)``), e.g. a system of several
    contact stations from `rubdyn.model.system.from_assembly`; ``cfg`` then
    gives the solver settings and provenance only.
    """
    H = check_harmonics(harmonics)
    if quadrature not in QUADRATURES:
        raise ConfigError(f"quadrature must be one of {', '.join(QUADRATURES)}, got {shown(quadrature)}", "quadrature")
    basis = fourier_basis(H, samples)
    sys = system if system is not None else model.build(cfg)
    L = basis.size
    D = basis.D
    eye = np.eye(L)
    load = np.zeros((sys.n_dof, L))
    load[:, 1] = sys.a
    load[:, 2] = sys.b
    tables = SpeedTables.of_system(sys)
    K, C = (sys.K, sys.C) if tables is None else tables.pattern()
    k_m, k_c, k_k = np.kron(sys.M, (D @ D).T), np.kron(C, D.T), np.kron(K, eye)
    rows, cols = np.nonzero((k_m != 0.0) | (k_c != 0.0) | (k_k != 0.0))
    return HarmonicBalance(
        cfg=cfg,
        system=sys,
        basis=basis,
        kind=quadrature,
        _gap_map=gap_map(sys),
        _lin_ptr=np.searchsorted(rows, np.arange(k_m.shape[0] + 1)),
        _lin_cols=cols,
        _lin_m=np.ascontiguousarray(k_m[rows, cols]),
        _lin_c=np.ascontiguousarray(k_c[rows, cols]),
        _lin_k=np.ascontiguousarray(k_k[rows, cols]),
        _load=load,
        _B_blocks=tuple(np.ascontiguousarray(sys.B[:, 2 * k : 2 * k + 2]) for k in range(sys.n_stations)),
        _rotor_cols=tuple(model.station_dofs(par)[:2] for par in sys.stations),
        _moving=tuple(bool(model.velocity_dependent(par)) for par in sys.stations),
        _damped=tuple(model.contact_damped(par) for par in sys.stations),
        _tables=tables,
        _lin_index=None if tables is None else (rows // L, cols // L, rows % L, cols % L),
    )


def gap_map(system: model.System) -> np.ndarray:
    """``S`` (``n_stations x 2 x n_dof``) with ``d_s = S[s] q + offsets``, read off `rubdyn.model.contact.gap_cs`.

    ``gap_cs`` is affine in ``q``; a station's gap is its rotor node's
    position minus its static node's, so the contact Jacobian's columns for
    the rotor node are ``df/dd``.
    """
    n = system.n_dof
    S = np.zeros((system.n_stations, 2, n))
    for k, row in enumerate(system.stations):
        par = model.without_offsets(row)  # the linear part alone: no rounding of offset + 1 - offset
        y = np.zeros(2 * n)
        for m in range(n):
            y[:] = 0.0
            y[m] = 1.0
            S[k, :, m] = model.gap_cs(y, 1.0, 0.0, par)
        rx, ry = model.station_dofs(par)[:2]
        if not (S[k, 0, rx] == 1.0 and S[k, 1, ry] == 1.0 and S[k, 0, ry] == 0.0 and S[k, 1, rx] == 0.0):
            raise AssertionError("gap d must be rotor position minus stator position")
    return S


def check_harmonics(harmonics) -> int:
    try:
        H = int(harmonics)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"harmonics must be an integer >= 1, got {shown(harmonics)}", "harmonics") from None
    if H != harmonics or not 1 <= H <= MAX_HARMONICS:
        raise ConfigError(
            f"harmonics must be an integer from 1 to {MAX_HARMONICS}, got {shown(harmonics)}", "harmonics"
        )
    return H


# --------------------------------------------------------------------------
# Newton's method at fixed speed
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of a Newton solve: solution, convergence flag, history (residuals relative to the term size)."""

    Q: np.ndarray
    converged: bool
    iterations: int
    residuals: tuple[float, ...]
    steps: tuple[float, ...]
    message: str


def newton(
    problem: HarmonicBalance,
    Q0,
    omega: float,
    *,
    tol: float = 1e-10,
    max_iter: int = 30,
    line_search: bool = True,
    contact_scale: float = 1.0,
) -> NewtonResult:
    """Solve ``R(Q, Omega) = 0`` at fixed ``Omega`` by Newton's method with the exact Jacobian.

    Converged when the step is below ``tol`` relative to ``h + max |Q|`` or
    the residual below ``tol`` relative to the size of its terms. With
    ``line_search`` a full step that does not reduce ``|R|`` is halved (up to
    six times), which helps from a far guess; near the solution full steps
    are taken and convergence is quadratic.
    """
    Q = problem.shape(Q0).copy()
    h = problem.length_scale
    residuals: list[float] = []
    steps: list[float] = []
    R, J, _, _ = problem.evaluate(Q, omega, contact_scale=contact_scale)
    for it in range(max_iter + 1):
        scale = problem.residual_scale(Q, omega)
        rel = float(np.abs(R).max() / scale)
        residuals.append(rel)
        if not np.isfinite(rel):
            return NewtonResult(Q, False, it, tuple(residuals), tuple(steps), "non-finite residual")
        if rel < tol * 1e-2 or (steps and steps[-1] < tol):
            return NewtonResult(Q, True, it, tuple(residuals), tuple(steps), "converged")
        if it == max_iter:
            break
        try:
            dQ = np.linalg.solve(J, -R).reshape(Q.shape)
        except (np.linalg.LinAlgError, ValueError):
            return NewtonResult(Q, False, it, tuple(residuals), tuple(steps), "singular Jacobian")
        alpha = 1.0
        norm0 = float(np.linalg.norm(R))
        for _ in range(7 if line_search else 1):
            trial = Q + alpha * dQ
            R_t, J_t, _, _ = problem.evaluate(trial, omega, contact_scale=contact_scale)
            if not line_search or np.linalg.norm(R_t) < norm0 or alpha < 0.02:
                break
            alpha *= 0.5
        Q, R, J = trial, R_t, J_t
        steps.append(float(alpha * np.abs(dQ).max() / (h + np.abs(Q).max())))
    return NewtonResult(Q, False, max_iter, tuple(residuals), tuple(steps), f"no convergence in {max_iter} iterations")


def solve(
    problem: HarmonicBalance,
    omega: float,
    guess=None,
    *,
    tol: float = 1e-10,
    max_iter: int = 30,
    homotopy: bool = True,
) -> tuple[NewtonResult, str]:
    """Periodic solution at ``omega`` from ``guess`` (default: the linear response).

    If Newton's method fails from the guess and ``homotopy`` is set, the
    contact force is switched on gradually (``contact_scale`` 0 -> 1, the
    linear solution at 0) with adaptive steps. Without a guess and with more
    than `LADDER_HARMONICS` harmonics the solution is found with that many
    first and then polished with all of them (far cheaper, same branch).
    Returns the result and how it was reached (``"guess"``, ``"linear"``,
    ``"homotopy"``, with ``" via N harmonics"`` after a ladder).
    """
    H = problem.basis.harmonics
    if guess is None and H > LADDER_HARMONICS:
        coarse = problem.with_harmonics(LADDER_HARMONICS)
        res_c, how_c = solve(coarse, omega, None, tol=tol, max_iter=max_iter, homotopy=homotopy)
        if res_c.converged:
            res = newton(problem, problem.resize(res_c.Q, H), omega, tol=tol, max_iter=max_iter)
            if res.converged:
                return res, f"{how_c} via {LADDER_HARMONICS} harmonics"
    start = problem.linear_guess(omega) if guess is None else problem.shape(guess)
    res = newton(problem, start, omega, tol=tol, max_iter=max_iter)
    how = "linear" if guess is None else "guess"
    if res.converged or not homotopy:
        return res, how
    Q = problem.linear_guess(omega)
    lam, step = 0.0, 0.1
    total = 0
    while lam < 1.0 and step > 1e-4:
        target = min(1.0, lam + step)
        trial = newton(problem, Q, omega, tol=tol, max_iter=12, line_search=False, contact_scale=target)
        total += trial.iterations
        if trial.converged:
            lam, Q = target, trial.Q
            step = min(0.5, step * (2.0 if trial.iterations <= 4 else 1.0))
        else:
            step *= 0.5
    if lam < 1.0:
        return NewtonResult(
            res.Q,
            False,
            res.iterations + total,
            res.residuals,
            res.steps,
            f"{res.message}; contact homotopy stalled at {lam:.3g} of the contact force",
        ), "homotopy"
    final = newton(problem, Q, omega, tol=tol, max_iter=max_iter)
    return final, "homotopy"


# --------------------------------------------------------------------------
# orbit measures from the coefficients
# --------------------------------------------------------------------------


_gap_series = model.gap_fourier  # the former name here of `rubdyn.model.laws.station.gap_fourier`


def gap_coefficients(problem: HarmonicBalance, Q, station: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Fourier coefficients of one station's gap ``d`` of eq. 1 (x and y), offsets included."""
    return model.gap_fourier(np.ascontiguousarray(problem.shape(Q)), problem.system.stations[station])


@nb.njit(cache=True)
def max_modulus(cx, cy, n_grid):
    """``(max_theta |x + i y|, theta)`` of two real Fourier series: a grid, then Newton's method on ``d|r|^2/dtheta``."""
    best = -1.0
    th = 0.0
    for j in range(n_grid):
        t = 2.0 * math.pi * j / n_grid
        v = series_modulus2(cx, cy, t)[0]
        if v > best:
            best, th = v, t
    step = 2.0 * math.pi / n_grid
    lo, hi = th - step, th + step
    x = th
    for _ in range(30):
        v, d1, d2 = series_modulus2(cx, cy, x)
        if d2 >= 0.0:
            break
        xn = x - d1 / d2
        if not (lo < xn < hi):
            break
        if abs(xn - x) < 1e-15:
            x = xn
            break
        x = xn
    v = series_modulus2(cx, cy, x)[0]
    if v > best:
        best, th = v, x
    return math.sqrt(best), th % (2.0 * math.pi)


@nb.njit(cache=True)
def max_normal_force(Y, n, cs, sn, omega, par):
    """Largest `rubdyn.model.contact.normal_force` over the states ``Y[j]`` in contact (0 if none is)."""
    best = 0.0
    found = False
    for j in range(Y.shape[0]):
        if model.in_contact_cs(Y[j], n, cs[j], sn[j], omega, par):
            f = model.normal_force(Y[j], n, cs[j], sn[j], omega, par)
            if not found or f > best:
                best = f
                found = True
    return best


@nb.njit(cache=True)
def normal_forces(Y, n, E, omega, par, out):
    """`rubdyn.model.contact.normal_force` at the states ``Y[j]``, phase ``cos, sin = E[j, 1], E[j, 2]``, into ``out``."""
    for j in range(Y.shape[0]):
        out[j] = model.normal_force(Y[j], n, E[j, 1], E[j, 2], omega, par)


def _max_modulus(cx: np.ndarray, cy: np.ndarray | None, harmonics: int) -> tuple[float, float]:
    cx = np.ascontiguousarray(cx, dtype=float)
    cy = np.zeros_like(cx) if cy is None else np.ascontiguousarray(cy, dtype=float)
    return max_modulus(cx, cy, max(256, 16 * harmonics))


MEASURES = ("rotor_max", "stator_max", "wing_max", "gap_max", "normal_force_max", "contact_fraction")
#: what `station_measures` gives per contact station (and a general system's datasets carry on ``station``)
STATION_MEASURES = ("rotor_max", "stator_max", "gap_max", "normal_force_max", "contact_fraction", "contact_arcs")
STATION_MEASURE_NAMES = {
    "rotor_max": "max |rotor node| of the station",
    "stator_max": "max |static node| of the station",
    "gap_max": "max |d| (eq. 1) at the station",
    "normal_force_max": "largest radial normal force at the station",
    "contact_fraction": "share of the period in contact at the station",
    "contact_arcs": "contact arcs per period at the station (0 with permanent contact)",
}
GENERAL = _stations.GENERAL  # the formulation of an assembled system of any number of stations (docs/theory.md §14)


def measures(problem: HarmonicBalance, Q, omega: float | None = None) -> dict[str, float]:
    """Max amplitudes of rotor, stator, wing, max ``|d|``, normal force and the contact fraction of one orbit.

    Same definitions as the time response (`rubdyn.post.metrics.window_metrics`):
    absolute positions, ``|rotor_x + i rotor_y|`` etc.; the contact fraction is
    the share of the period in contact (from the located switches). The normal
    force is `rubdyn.model.contact.normal_force` on the AFT grid given ``omega``, else
    its elastic part ``k_c pen^e`` at the largest ``|d|``. A general system
    (several stations, docs/theory.md §14) gives, as its time response does
    (`rubdyn.post.stations`), ``rotor_max`` and ``stator_max`` of the rotor
    and static node of the station that rubs hardest (`hardest_station`), the
    largest ``|d|`` and normal force over the stations, no wing, and the
    share of the period in which any station is in contact;
    `station_measures` gives each station's.
    """
    if problem.system.formulation == GENERAL:
        return overall_measures(problem, Q, omega, station_measures(problem, Q, omega))
    Q = problem.shape(Q)
    H = problem.basis.harmonics
    c = problem.cfg.contact
    rotor = _max_modulus(Q[0], Q[1], H)[0]
    stator = _max_modulus(Q[2], Q[3], H)[0]
    wing = _max_modulus(Q[4], None, H)[0] if problem.n_dof > 4 else math.nan
    gx, gy = gap_coefficients(problem, Q)
    gap_max = _max_modulus(gx, gy, H)[0]
    arcs, _ = problem.arcs(Q, omega)
    contact = float(sum(e - a for a, e in arcs) / (2.0 * np.pi))
    force = c.stiffness_ratio * max(gap_max - c.clearance, 0.0) ** c.exponent
    if omega is not None:
        b = problem.basis
        force = max_normal_force(
            problem.states(Q, omega), problem.n_dof, b.cos1, b.sin1, float(omega), problem.system.par
        )
    return {
        "rotor_max": rotor,
        "stator_max": stator,
        "wing_max": wing,
        "gap_max": gap_max,
        "normal_force_max": float(force),
        "contact_fraction": contact,
    }


def station_measures(problem: HarmonicBalance, Q, omega: float | None = None) -> dict[str, np.ndarray]:
    """`STATION_MEASURES` of every contact station (arrays over the stations), as `measures` defines them.

    ``rotor_max``/``stator_max`` are the largest ``|x + i y|`` of the
    station's rotor and static node; ``contact_arcs`` the number of its
    contact arcs per period (0 with permanent contact).
    """
    Q = problem.shape(Q)
    H = problem.basis.harmonics
    b = problem.basis
    Y = problem.states(Q, omega) if omega is not None else None
    out = {
        key: np.zeros(problem.n_stations, dtype=np.int32 if key == "contact_arcs" else float)
        for key in STATION_MEASURES
    }
    for k, par in enumerate(problem.system.stations):
        rx, ry, sx, sy = model.station_dofs(par)
        out["rotor_max"][k] = _max_modulus(Q[rx], Q[ry], H)[0]
        out["stator_max"][k] = _max_modulus(Q[sx], Q[sy], H)[0]
        gx, gy = gap_coefficients(problem, Q, k)
        gap_max = _max_modulus(gx, gy, H)[0]
        out["gap_max"][k] = gap_max
        arcs, full = problem.arcs(Q, omega, k)
        out["contact_fraction"][k] = float(sum(e - a for a, e in arcs) / (2.0 * np.pi))
        out["contact_arcs"][k] = 0 if full else len(arcs)
        if Y is None:
            out["normal_force_max"][k] = model.static_normal_force(par, gap_max)
        else:
            out["normal_force_max"][k] = max_normal_force(Y, problem.n_dof, b.cos1, b.sin1, float(omega), par)
    return out


def hardest_station(per: dict[str, np.ndarray]) -> int:
    """The station that rubs hardest, from its `station_measures` (`rubdyn.post.stations.hardest_station`)."""
    return _stations.hardest_station(per["normal_force_max"], per["contact_fraction"])


def overall_measures(problem: HarmonicBalance, Q, omega: float | None, per: dict[str, np.ndarray]) -> dict[str, float]:
    """`measures` of a general system from its `station_measures`."""
    arcs = [problem.arcs(Q, omega, k)[0] for k in range(problem.n_stations)]
    hardest = hardest_station(per)
    return {
        "rotor_max": float(per["rotor_max"][hardest]),
        "stator_max": float(per["stator_max"][hardest]),
        "wing_max": math.nan,
        "gap_max": float(per["gap_max"].max()),
        "normal_force_max": float(per["normal_force_max"].max()),
        "contact_fraction": union_share(arcs),
    }


def union_share(arc_lists) -> float:
    """Share of the period ``[0, 2 pi)`` covered by the union of arcs ``(start, end)`` (``end`` may pass ``2 pi``)."""
    two_pi = 2.0 * np.pi
    pieces = []
    for arcs in arc_lists:
        for a, e in arcs:
            if e - a >= two_pi:
                return 1.0
            a0 = a % two_pi
            e0 = a0 + (e - a)
            if e0 > two_pi:
                pieces.extend([(a0, two_pi), (0.0, e0 - two_pi)])
            else:
                pieces.append((a0, e0))
    total, reach = 0.0, -math.inf
    for a, e in sorted(pieces):
        if e <= reach:
            continue
        total += e - max(a, reach)
        reach = e
    return min(total / two_pi, 1.0)


def state_at(problem: HarmonicBalance, Q, omega: float, theta: float = 0.0) -> np.ndarray:
    """The first-order state ``[q, q']`` of the orbit at phase ``theta`` (`HarmonicBalance.state_at`)."""
    return problem.state_at(Q, omega, theta)


def time_series(ds: xr.Dataset, samples_per_period: int = 64, periods: int = 1) -> xr.Dataset:
    """The orbit of a one-point HB result sampled in time, like a time response (rotor_x ... on ``time``).

    In the result's units (s for a physical config).
    """
    source = ds
    ds = units.normalised(ds)
    omega = float(ds.attrs["speed"])
    H = ds.sizes["harmonic"] - 1
    n_t = samples_per_period * periods
    theta = 2.0 * np.pi * np.arange(n_t) / samples_per_period
    E = synthesis_matrix(H, theta)
    Q = coefficients(ds)
    data = {name: ("time", E @ Q[i], {"quantity": "length"}) for i, name in enumerate(ds.dof.values)}
    out = xr.Dataset(data, coords={"time": ("time", theta / omega, {"quantity": "time"})}, attrs={"speed": omega})
    return units.finish_like(out, source, {"speed": "speed"})


def coefficients(ds: xr.Dataset) -> np.ndarray:
    """The ``(n_dof, 2H + 1)`` coefficient array of a one-point HB Dataset (or one branch point)."""
    cos = ds.fourier_cos.values
    sin = ds.fourier_sin.values
    n, m = cos.shape
    Q = np.zeros((n, 2 * m - 1))
    Q[:, 0] = cos[:, 0]
    Q[:, 1::2] = cos[:, 1:]
    Q[:, 2::2] = sin[:, 1:]
    return Q


def split_coefficients(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(cos, sin)`` arrays ``(n_dof, H + 1)`` of a coefficient array (``sin[:, 0] = 0``)."""
    n, L = Q.shape
    cos = np.zeros((n, (L + 1) // 2))
    sin = np.zeros_like(cos)
    cos[:, 0] = Q[:, 0]
    cos[:, 1:] = Q[:, 1::2]
    sin[:, 1:] = Q[:, 2::2]
    return cos, sin


# --------------------------------------------------------------------------
# public one-point solve
# --------------------------------------------------------------------------


@_stability.with_solver_threads
def harmonic_balance(
    cfg: Model | Config,
    speed: float,
    *,
    harmonics: int = DEFAULT_HARMONICS,
    samples: int | None = None,
    quadrature: str = "events",
    guess=None,
    stability: str = "floquet",
    tol: float = 1e-10,
    max_iter: int = 30,
    system: model.System | None = None,
) -> xr.Dataset:
    """Periodic (period ``2 pi/Omega``) response at ``speed = Omega/omega_r`` by AFT harmonic balance.

    ``guess``: an ``(n_dof, 2H+1)`` coefficient array, or a Dataset from this
    function (any harmonic count); default the linear response, with a contact
    homotopy if Newton's method fails from it. ``stability``: ``"floquet"``
    (monodromy matrix along the orbit), ``"hill"`` or ``"none"``.

    Returns a Dataset with ``fourier_cos``/``fourier_sin`` (``dof``,
    ``harmonic``), the Newton history (``newton_residual`` on ``iteration``),
    Floquet multipliers, and attributes: ``converged``, max amplitudes,
    contact fraction, ``stability`` label, settings and provenance.
    ``system``: the model to balance instead of the config's (`make_problem`);
    a general system (docs/theory.md §14) adds each station's measures on a
    ``station`` dimension (`station_measures`). ``cfg``: a `rubdyn.Model` (its system is not rebuilt) or a Config.
    """
    cfg, system = config_and_system(cfg, system=system)
    omega = check_speed(speed)
    if stability not in _stability.STABILITY_METHODS:
        raise ConfigError(
            f"stability must be one of {', '.join(_stability.STABILITY_METHODS)}, got {shown(stability)}", "stability"
        )
    problem = make_problem(cfg, harmonics, samples, quadrature=quadrature, system=system)
    res, how = solve(problem, omega, as_guess(problem, guess), tol=tol, max_iter=max_iter)
    mult = (
        _stability.floquet_multipliers(problem, res.Q, omega, method=stability)
        if stability != "none" and res.converged
        else None
    )
    return point_dataset(problem, omega, res, how, mult, stability)


def as_guess(problem: HarmonicBalance, guess) -> np.ndarray | None:
    """A starting point for ``problem``: ``None``, an ``(n_dof, 2H'+1)`` array or an HB Dataset (point or branch point),
    padded with zeros or truncated to the problem's harmonics."""
    if guess is None:
        return None
    if isinstance(guess, xr.Dataset):
        if "arc_length" in guess.dims:
            raise ConfigError("guess: pass one branch point (ds.isel(arc_length=k)), not a whole branch")
        guess = coefficients(units.normalised(guess))
    guess = np.asarray(guess, dtype=float)
    if guess.ndim != 2 or guess.shape[0] != problem.n_dof or guess.shape[1] % 2 != 1:
        raise ConfigError(f"guess must be an array of shape ({problem.n_dof}, 2H+1), got {guess.shape}")
    if not np.all(np.isfinite(guess)):
        raise ConfigError("guess has non-finite coefficients")
    return problem.resize(guess, problem.basis.harmonics)


def point_dataset(problem: HarmonicBalance, omega: float, res: NewtonResult, how: str, mult, method: str) -> xr.Dataset:
    cfg = problem.cfg
    cos, sin = split_coefficients(res.Q)
    dofs = list(problem.system.dof_names)
    H = problem.basis.harmonics
    data = {
        "fourier_cos": (
            ("dof", "harmonic"),
            cos,
            {"quantity": "length", "long_name": "cos(k Omega t) coefficient (k = 0: mean)"},
        ),
        "fourier_sin": (("dof", "harmonic"), sin, {"quantity": "length", "long_name": "sin(k Omega t) coefficient"}),
        "newton_residual": (
            "iteration",
            np.array(res.residuals),
            {"quantity": "dimensionless", "long_name": "max |R| / size of its terms"},
        ),
    }
    attrs = provenance(cfg)
    attrs.update(
        {
            "analysis": "harmonic balance",
            "speed": omega,
            "harmonics": H,
            "aft_samples": problem.basis.samples,
            "converged": bool(res.converged),
            "newton_iterations": int(res.iterations),
            "start": how,
            "message": res.message,
            "stability_method": method,
        }
    )
    if res.converged:
        attrs.update(measures(problem, res.Q, omega))
    else:
        attrs.update({k: math.nan for k in MEASURES})
    general = problem.system.formulation == GENERAL
    if general:
        per = (
            station_measures(problem, res.Q, omega)
            if res.converged
            else {k: np.full(problem.n_stations, math.nan) for k in STATION_MEASURES}
        )
        for k in STATION_MEASURES:
            data[f"station_{k}"] = ("station", per[k], {"long_name": STATION_MEASURE_NAMES[k]})
        attrs["hardest_station"] = problem.system.station_names[hardest_station(per)] if res.converged else ""
    if mult is not None:
        data["multiplier_x"] = ("multiplier", mult.real, {"long_name": "Floquet multiplier, real part"})
        data["multiplier_y"] = ("multiplier", mult.imag, {"long_name": "Floquet multiplier, imaginary part"})
        attrs["max_multiplier_modulus"] = _stability.max_modulus(mult)
        attrs["stability"] = _stability.label(mult)
    else:
        attrs["stability"] = "unknown"
    coords = {"dof": dofs, "harmonic": np.arange(H + 1), "iteration": np.arange(len(res.residuals))}
    if general:
        coords.update(_stations.station_coords(problem.system))
    if mult is not None:
        coords["multiplier"] = np.arange(mult.size)
    return units.finish(xr.Dataset(data, coords=coords, attrs=attrs), units.scales_of(cfg), {"speed": "speed"})
