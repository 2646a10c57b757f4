"""Stability of periodic solutions: Floquet multipliers and bifurcation types (docs/theory.md §9).

Two methods, both on the linearisation of the model's first-order system
``y' = A(t) y`` about a harmonic-balance orbit,

    A(t) = [[0, I], [-M^-1 [K | C] + M^-1 B J_c(t)]],

with ``J_c`` the exact contact Jacobian `rubdyn.model.contact.contact_jacobian_cs`
(zero while ``|d| <= h``):

- ``"floquet"`` (default): the monodromy matrix, the variational equations
  integrated over one period. The period is cut at the contact switches of
  the orbit (roots of ``|d|^2 - h^2`` of its Fourier series); free arcs,
  where ``A`` is constant, are a matrix exponential; contact arcs take fixed
  steps of the 8th-order DOP853 tableau of `rubdyn.timeint.tableaux` (compiled) with
  ``h rho <= STEP_H_RHO``, ``rho`` the spectral radius of ``A`` deep in
  contact (multipliers accurate to about 1e-7). With contact damping
  ``c_c > 0`` the vector field jumps at a switch and the saltation matrix
  ``I + (f+ - f-) grad g^T / (dg/dt)`` is applied there (with ``c_c = 0``
  the force is continuous and it is ``I``). About a millisecond per orbit.
  With several contact stations (docs/theory.md §14) the period is cut at
  the switches of all of them (each piece has a contact bitmask, as the
  integrator's), ``A`` sums the Jacobians of the stations in contact, and
  at each cut the saltation matrix of the station that switches is applied.
- ``"hill"``: Hill's method, the eigenvalues of the truncated Hill matrix
  ``[A_{p-q} - i p Omega delta_pq]`` (``p, q = -H..H``, ``A_m`` the Fourier
  coefficients of ``A`` at the uniform AFT samples), of which the ``2 n``
  whose eigenvectors are centred on the zeroth harmonic are kept (Lazarus &
  Thomas 2010); multipliers ``exp(lambda T)``. Every station's Jacobian is
  summed into ``A`` at each sample. Exact for permanent or no
  contact; with partial rub the jumps of ``A`` converge slowly in ``H``
  (Gibbs), and the dense eigenproblem of size ``2 n (2H + 1)`` costs some
  0.1 s. An alternative and a cross-check, not the default.

The HB solvers factor thousands of small dense systems, on which a
multithreaded BLAS only loses (its threads spin and wait for each other, and
for a core on a busy machine): `solver_threads` holds every loaded BLAS
library to one thread while a solver of `rubdyn.hb` runs (here, so that this
module, which the others build on, imports none of them).

A solution is unstable when a multiplier lies outside the unit circle by
more than ``UNIT_TOL``. A change of that count between neighbouring branch
points is a bifurcation, typed by the crossing multiplier: real ``+1`` fold
(or branch point if the speed does not turn), real ``-1`` period doubling,
complex pair Neimark-Sacker.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numba as nb
import numpy as np
import scipy.linalg
from threadpoolctl import ThreadpoolController

from rubdyn import model
from rubdyn.model.parameters import P_CC, P_H, P_RX  # noqa: F401  (imported from here by former users)
from rubdyn.timeint.tableaux import get_tableau

STABILITY_METHODS = ("floquet", "hill", "none")
UNIT_TOL = 1e-6
STEP_H_RHO = 0.6
STEP_METHOD = "dop853"
REAL_TOL = 1e-7  # |Im mu| below this times |mu|: a real multiplier
DEEP_CONTACT = 1e9  # |d| / h of the state where `contact_radius` evaluates the deep-contact Jacobian

FOLD = "fold"
BRANCH_POINT = "branch-point"
PERIOD_DOUBLING = "period-doubling"
NEIMARK_SACKER = "neimark-sacker"


# --------------------------------------------------------------------------
# one BLAS thread while a solver runs
# --------------------------------------------------------------------------

#: BLAS threads while an HB solver runs
SOLVER_BLAS_THREADS = 1

_threads_lock = threading.Lock()
_solver_depth = 0  # HB solver calls under way in this process

_F = TypeVar("_F", bound=Callable)


@contextlib.contextmanager
def solver_threads() -> Iterator[None]:
    """Hold every loaded BLAS library to `SOLVER_BLAS_THREADS` for the ``with`` block; restore the setting after.

    A BLAS library's thread count is process-wide, so nested calls keep the
    outermost limit (and do not rescan the loaded libraries).
    """
    global _solver_depth
    with _threads_lock:
        outermost = _solver_depth == 0
        _solver_depth += 1
    try:
        if outermost:
            with _blas_controller().limit(limits=SOLVER_BLAS_THREADS, user_api="blas"):
                yield
        else:
            yield
    finally:
        with _threads_lock:
            _solver_depth -= 1


@functools.lru_cache(maxsize=1)
def _blas_controller() -> ThreadpoolController:
    """The thread pools loaded in the process, found once (a scan reads the process's library list: about a ms).

    numpy's and scipy's BLAS, which the solvers use, are loaded by then
    (this module imports scipy.linalg).
    """
    return ThreadpoolController()


def with_solver_threads(func: _F) -> _F:
    """``func`` run under `solver_threads` (a decorator for the solvers' entry points)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with solver_threads():
            return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


class PeriodicOrbitProblem(Protocol):
    """What the stability analysis needs of a periodic problem (`rubdyn.hb.problem.HarmonicBalance` is one).

    ``Q`` is an orbit's Fourier coefficient array (or its flat vector),
    ``basis`` its Fourier basis (``theta``, ``D``, ``cos1``, ``sin1``,
    ``harmonics``, ``samples``).
    """

    system: model.System
    basis: object

    def shape(self, Q: np.ndarray) -> np.ndarray: ...

    def states(self, Q: np.ndarray, omega: float) -> np.ndarray: ...

    def arcs(self, Q, omega: float | None = None) -> tuple[tuple[tuple[float, float], ...], bool]: ...

    def state_at(self, Q, omega: float, theta: float = 0.0) -> np.ndarray: ...


# --------------------------------------------------------------------------
# linearisation
# --------------------------------------------------------------------------


def free_matrix(system: model.System) -> np.ndarray:
    """``A`` without contact: ``[[0, I], lin]``."""
    n = system.n_dof
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:] = system.lin
    return A


class FreeFlow:
    """``expm(A_free t)`` for many ``t`` from one eigendecomposition (scipy's expm as the fallback).

    ``A_free`` of every formulation is diagonalisable (the repeated x/y
    eigenvalues of an isotropic part have independent eigenvectors), so
    ``V diag(e^{lambda t}) V^-1`` is exact to rounding; an ill-conditioned
    ``V`` falls back to `scipy.linalg.expm`.
    """

    def __init__(self, A: np.ndarray):
        self.A = A
        lam, V = np.linalg.eig(A)
        self.ok = bool(np.linalg.cond(V) < 1e8)
        if self.ok:
            self.lam, self.V, self.Vinv = lam, V, np.linalg.inv(V)

    def __call__(self, t: float) -> np.ndarray:
        if not self.ok:
            return scipy.linalg.expm(self.A * t)
        return ((self.V * np.exp(self.lam * t)) @ self.Vinv).real


def contact_radius(system: model.System) -> float:
    """Spectral radius of ``A`` deep in contact (``|d| >> h``): the step-size scale of the contact arcs.

    With several stations: the largest of every station deep in contact
    alone and of all of them at once.
    """
    n = system.n_dof
    rows = system.stations
    if not all(model.bounded_contact_stiffness(par) for par in rows):
        # no finite deep-contact limit (Hertz stiffness, sliding friction ~ f_n): `orbit_radius`
        # gives the scale along each orbit instead
        return float(np.abs(np.linalg.eigvals(free_matrix(system))).max())
    deep = []
    for k, par in enumerate(rows):
        y = np.zeros(2 * n)
        y[model.station_dofs(par)[0]] = DEEP_CONTACT * model.clearance(par)
        J = np.zeros((2, 2 * n))
        model.contact_jacobian_cs(y, n, 1.0, 0.0, 1.0, par, J)
        deep.append(_station_cin(system, k) @ J)
    A = free_matrix(system)
    A[n:] += deep[0]
    rho = np.abs(np.linalg.eigvals(A)).max()
    if len(deep) > 1:
        for term in deep[1:]:
            A[n:] += term
        rho = max(rho, np.abs(np.linalg.eigvals(A)).max())
        for term in deep:
            alone = free_matrix(system)
            alone[n:] += term
            rho = max(rho, np.abs(np.linalg.eigvals(alone)).max())
    return float(max(rho, np.abs(np.linalg.eigvals(free_matrix(system))).max()))


def _station_cin(system: model.System, station: int) -> np.ndarray:
    """``M^-1 B`` of one station (its two columns of ``cin``)."""
    if system.n_stations == 1:
        return system.cin
    return system.cin[:, 2 * station : 2 * station + 2]


def orbit_radius(problem: PeriodicOrbitProblem, Q, omega: float) -> float:
    """Largest spectral radius of the contact-branch ``A(theta)`` along the orbit (every station in contact there).

    With a Hertz exponent the contact stiffness grows without bound with the
    penetration, and sliding friction is stiff near zero slip, so the
    deep-contact value of `contact_radius` does not bound the step scale.
    """
    sys = problem.system
    n = sys.n_dof
    Y = problem.states(Q, omega)
    theta = problem.basis.theta
    J = np.zeros((2, 2 * n))
    A0 = free_matrix(sys)
    rho = 0.0
    stations = [(par, _station_cin(sys, k)) for k, par in enumerate(sys.stations)]
    for j in range(Y.shape[0]):
        c, s = math.cos(theta[j]), math.sin(theta[j])
        A = None
        for par, cin in stations:
            if not model.in_contact_cs(Y[j], n, c, s, omega, par):
                continue
            model.contact_jacobian_cs(Y[j], n, c, s, omega, par, J)
            if A is None:
                A = A0.copy()
            A[n:] += cin @ J
        if A is not None:
            rho = max(rho, float(np.abs(np.linalg.eigvals(A)).max()))
    return rho


@nb.njit(cache=True)
def _orbit_state(Q, dQ, omega, theta, y):
    """State ``[q, q']`` of a Fourier orbit at phase ``theta`` (``dQ = Q D``)."""
    n, L = Q.shape
    H = (L - 1) // 2
    c1 = math.cos(theta)
    s1 = math.sin(theta)
    for i in range(n):
        y[i] = Q[i, 0]
        y[n + i] = omega * dQ[i, 0]
    ck, sk = 1.0, 0.0
    for k in range(1, H + 1):
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
        for i in range(n):
            y[i] += Q[i, 2 * k - 1] * ck + Q[i, 2 * k] * sk
            y[n + i] += omega * (dQ[i, 2 * k - 1] * ck + dQ[i, 2 * k] * sk)
    return c1, s1


@nb.njit(cache=True)
def _apply(lin, cin, J, X, out, JX):
    """``out = A X`` with ``A = [[0, I], [lin + cin J]]`` (one station), without forming ``A`` (``JX``: ``2 x 2n`` scratch)."""
    n = lin.shape[0]
    m = 2 * n
    for i in range(n):
        for k in range(m):
            out[i, k] = X[n + i, k]
    JX[:, :] = 0.0
    for a in range(2):
        for j in range(m):
            jaj = J[a, j]
            if jaj != 0.0:
                for k in range(m):
                    JX[a, k] += jaj * X[j, k]
    # (column-inner loops: every entry sums its terms in the same order as a row-times-column product)
    for i in range(n):
        c0, c1 = cin[i, 0], cin[i, 1]
        for k in range(m):
            out[n + i, k] = c0 * JX[0, k] + c1 * JX[1, k]
        for j in range(m):
            lij = lin[i, j]
            for k in range(m):
                out[n + i, k] += lij * X[j, k]


@nb.njit(cache=True)
def _apply_stations(lin, cin, J, mask, X, out, JX):
    """`_apply` with ``A = [[0, I], [lin + sum_s cin_s J_s]]`` over the stations ``s`` in the bitmask ``mask``.

    ``J[s]`` is station ``s``'s contact Jacobian (``2 x 2n``), ``cin_s`` its
    two columns of ``cin``; ``JX`` (``n_stations x 2 x 2n``) is scratch.
    """
    n = lin.shape[0]
    m = 2 * n
    n_st = J.shape[0]
    for i in range(n):
        for k in range(m):
            out[i, k] = X[n + i, k]
    for st in range(n_st):
        if not (mask >> st) & 1:
            continue
        for a in range(2):
            for k in range(m):
                JX[st, a, k] = 0.0
            for j in range(m):
                jaj = J[st, a, j]
                if jaj != 0.0:
                    for k in range(m):
                        JX[st, a, k] += jaj * X[j, k]
    for i in range(n):
        for k in range(m):
            out[n + i, k] = 0.0
        for st in range(n_st):
            if (mask >> st) & 1:
                c0, c1 = cin[i, 2 * st], cin[i, 2 * st + 1]
                for k in range(m):
                    out[n + i, k] += c0 * JX[st, 0, k] + c1 * JX[st, 1, k]
        for j in range(m):
            lij = lin[i, j]
            for k in range(m):
                out[n + i, k] += lij * X[j, k]


@nb.njit(cache=True)
def variational_rk(Q, dQ, omega, t0, t1, n_steps, lin, cin, stations, mask, a, b, c, Phi):
    """``Phi' = A(t) Phi`` from ``t0`` to ``t1`` in ``n_steps`` fixed steps of the explicit Runge-Kutta method
    ``(a, b, c)`` (a `rubdyn.timeint.tableaux` tableau), in place, with the stations of the bitmask ``mask``
    on their contact branch (`rubdyn.model.contact.contact_mask_cs`)."""
    n = lin.shape[0]
    m = 2 * n
    mm = m * m
    s = b.shape[0]
    n_st = stations.shape[0]
    single = n_st == 1  # one station: the plain `_apply`
    par = stations[0]
    y = np.empty(m)
    J = np.empty((2, m))
    JX = np.empty((2, m))
    Js = np.zeros((n_st, 2, m))
    JXs = np.empty((n_st, 2, m))
    K = np.empty((s, m, m))
    X = np.empty((m, m))
    P = Phi.reshape(mm)  # flat views: the stage sums run over all m*m entries at once
    Kf = K.reshape(s, mm)
    Xf = X.reshape(mm)
    hs = (t1 - t0) / n_steps
    for k in range(n_steps):
        t = t0 + k * hs
        for i in range(s):
            for e in range(mm):
                Xf[e] = P[e]
            for j in range(i):
                aij = hs * a[i, j]
                if aij != 0.0:
                    for e in range(mm):
                        Xf[e] += aij * Kf[j, e]
            c1, s1 = _orbit_state(Q, dQ, omega, omega * (t + c[i] * hs), y)
            if single:
                model.contact_jacobian_cs(y, n, c1, s1, omega, par, J)
                _apply(lin, cin, J, X, K[i], JX)
            else:
                for st in range(n_st):
                    if (mask >> st) & 1:
                        model.contact_jacobian_cs(y, n, c1, s1, omega, stations[st], Js[st])
                _apply_stations(lin, cin, Js, mask, X, K[i], JXs)
        for i in range(s):
            bi = hs * b[i]
            if bi != 0.0:
                for e in range(mm):
                    P[e] += bi * Kf[i, e]


# --------------------------------------------------------------------------
# contact switches of an orbit
# --------------------------------------------------------------------------


def contact_arcs(problem: PeriodicOrbitProblem, Q, omega: float | None = None) -> list[tuple[float, float, int]]:
    """The period cut at every station's contact switches: ``[(theta_a, theta_b, mask), ...]`` covering ``[0, 2 pi]``.

    ``mask`` has bit ``s`` set where station ``s`` is in contact (as
    `rubdyn.model.contact.contact_mask_cs`); with one station it is ``1`` or ``0``.
    """
    two_pi = 2.0 * np.pi
    stations = [problem.arcs(Q, omega, k) for k in range(problem.system.n_stations)]
    cuts = sorted({0.0, two_pi, *(a % two_pi for arcs, full in stations if not full for arc in arcs for a in arc)})
    out = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        if b - a <= 0.0:
            continue
        mid = 0.5 * (a + b)
        mask = 0
        for k, (arcs, full) in enumerate(stations):
            if full or any(lo <= mid <= hi or lo <= mid + two_pi <= hi for lo, hi in arcs):
                mask |= 1 << k
        out.append((a, b, mask))
    return out


# --------------------------------------------------------------------------
# Floquet multipliers
# --------------------------------------------------------------------------


@with_solver_threads
def monodromy(problem: PeriodicOrbitProblem, Q, omega: float) -> np.ndarray:
    """Monodromy matrix of the orbit ``Q`` at ``omega`` (state at phase 0 to one period later).

    The period is cut at the union of all stations' switches; at each, the
    saltation matrix of the station that switches there is applied
    (`_switch_jumps`).
    """
    sys = problem.system
    Q = np.ascontiguousarray(problem.shape(Q))
    dQ = np.ascontiguousarray(Q @ problem.basis.D)
    m = sys.n_state
    free, rho, bounded, jumps = _linear_parts(problem)
    Phi = np.eye(m)
    arcs = contact_arcs(problem, Q, omega)
    if not bounded:
        rho = max(rho, orbit_radius(problem, Q, omega))
    ta, tb, tc = _tableau()
    for idx, (a, b, mask) in enumerate(arcs):
        t0, t1 = a / omega, b / omega
        if mask:
            steps = max(2, int(math.ceil((t1 - t0) * rho / STEP_H_RHO)))
            seg = np.eye(m)
            variational_rk(Q, dQ, omega, t0, t1, steps, sys.lin, sys.cin, sys.stations, mask, ta, tb, tc, seg)
        else:
            seg = free(t1 - t0)
        Phi = seg @ Phi
        if jumps and idx < len(arcs) - 1:
            Phi = _switch_jumps(problem, Q, omega, b, mask, arcs[idx + 1][2], Phi, jumps)
    if jumps and len(arcs) > 1:
        # the switches at phase 0 (= 2 pi) close the period
        Phi = _switch_jumps(problem, Q, omega, 2.0 * np.pi, arcs[-1][2], arcs[0][2], Phi, jumps)
    return Phi


def _switch_jumps(
    problem: PeriodicOrbitProblem, Q, omega: float, theta: float, before: int, after: int, Phi, jumps: dict
):
    """``Phi`` after the saltation matrices of the stations that switch at ``theta`` (branches ``before -> after``).

    ``jumps`` maps each station whose force can jump (contact damping: by its
    damping part) to whether it jumps on entering contact only (``no-pull``,
    which falls to zero before it leaves); the force of any other station is
    continuous at its switches. Stations switching at the same phase are
    taken one after the other, in station order.
    """
    mask = before
    changed = before ^ after
    for k in range(problem.system.n_stations):
        bit = 1 << k
        if not changed & bit:
            continue
        nxt = mask ^ bit
        entering = bool(nxt & bit)
        if k in jumps and (entering or not jumps[k]):
            Phi = _saltation(problem, Q, omega, theta, entering, k, mask, nxt) @ Phi
        mask = nxt
    return Phi


@functools.lru_cache(maxsize=8)
def _linear_parts(problem: PeriodicOrbitProblem) -> tuple[FreeFlow, float, bool, dict[int, bool]]:
    """What the monodromy of a problem needs of its system (a `rubdyn.hb.problem.HarmonicBalance`, hashed by identity).

    The free flow, the contact step scale, whether every station's contact
    stiffness is bounded, and the stations whose force jumps at a switch
    (`_switch_jumps`).
    """
    sys = problem.system
    bounded = all(model.bounded_contact_stiffness(par) for par in sys.stations)
    jumps = {k: bool(model.no_pull_damped(par)) for k, par in enumerate(sys.stations) if model.contact_damped(par)}
    return FreeFlow(free_matrix(sys)), contact_radius(sys), bounded, jumps


@functools.lru_cache(maxsize=2)
def _tableau(name: str = STEP_METHOD) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    tab = get_tableau(name)
    s = tab.n_stages
    return np.ascontiguousarray(tab.a[:s, :s]), np.ascontiguousarray(tab.b[:s]), np.ascontiguousarray(tab.c[:s])


def _saltation(
    problem: PeriodicOrbitProblem,
    Q,
    omega: float,
    theta: float,
    entering: bool,
    station: int = 0,
    before: int | None = None,
    after: int | None = None,
) -> np.ndarray:
    """Saltation matrix where ``station`` enters or leaves contact along the orbit at phase ``theta``.

    ``before``/``after`` are the contact bitmasks on either side (default:
    that station alone, in and out of contact).
    """
    sys = problem.system
    bit = 1 << station
    if before is None or after is None:
        before, after = (0, bit) if entering else (bit, 0)
    y = problem.state_at(Q, omega, theta)
    t = theta / omega
    f_before = np.empty(sys.n_state)
    f_after = np.empty(sys.n_state)
    model.rhs(t, y, before, omega, *sys.arrays, f_before)
    model.rhs(t, y, after, omega, *sys.arrays, f_after)
    grad = np.zeros(sys.n_state)
    explicit = model.switch_gradient_cs(
        y, sys.n_dof, math.cos(theta), math.sin(theta), omega, sys.stations[station], grad
    )
    # dg/dt along the flow: grad g . f plus the explicit rate of the turning rotor offset
    rate = float(grad @ f_before) + explicit
    if rate == 0.0:
        return np.eye(sys.n_state)
    return np.eye(sys.n_state) + np.outer(f_after - f_before, grad) / rate


@with_solver_threads
def hill_exponents(problem: PeriodicOrbitProblem, Q, omega: float) -> np.ndarray:
    """The ``2 n`` Hill exponents of the orbit, sorted by real part (largest first)."""
    sys = problem.system
    b = problem.basis
    n, m, H, N = sys.n_dof, sys.n_state, b.harmonics, b.samples
    Y = problem.states(Q, omega)
    F = np.empty((N, 2))
    JF = np.empty((N, 2, m))
    dF = np.empty((N, 2))
    A = np.broadcast_to(free_matrix(sys), (N, m, m)).copy()
    for k, par in enumerate(sys.stations):
        model.aft_contact(Y, n, b.cos1, b.sin1, float(omega), par, F, JF, dF)
        A[:, n:, :] += np.einsum("ia,jab->jib", _station_cin(sys, k), JF)
    Ahat = np.fft.fft(A, axis=0) / N  # Ahat[k mod N] multiplies e^{i k theta}
    size = m * (2 * H + 1)
    hill = np.zeros((size, size), dtype=complex)
    for p in range(-H, H + 1):
        rows = slice((p + H) * m, (p + H + 1) * m)
        for q in range(-H, H + 1):
            hill[rows, (q + H) * m : (q + H + 1) * m] = Ahat[(p - q) % N]
        hill[rows, rows] -= 1j * p * omega * np.eye(m)
    lam, vec = scipy.linalg.eig(hill, check_finite=False)
    weights = np.abs(vec.reshape(2 * H + 1, m, size)) ** 2
    weights = weights.sum(axis=1)
    centroid = (np.arange(-H, H + 1)[:, None] * weights).sum(axis=0) / weights.sum(axis=0)
    keep = np.argsort(np.abs(centroid), kind="stable")[:m]
    lam = lam[keep]
    return lam[np.argsort(-lam.real, kind="stable")]


@with_solver_threads
def floquet_multipliers(problem: PeriodicOrbitProblem, Q, omega: float, method: str = "floquet") -> np.ndarray:
    """Floquet multipliers of the orbit, sorted by modulus (largest first).

    A linear part tabulated over speed (docs/theory.md §15) is frozen at ``omega`` first.
    """
    problem = _at_speed(problem, omega)
    if method == "floquet":
        mult = np.linalg.eigvals(monodromy(problem, Q, omega))
    elif method == "hill":
        mult = np.exp(hill_exponents(problem, Q, omega) * 2.0 * np.pi / omega)
    else:
        raise ValueError(f"unknown stability method {method!r}")
    return mult[np.argsort(-np.abs(mult), kind="stable")]


def _at_speed(problem: PeriodicOrbitProblem, omega: float) -> PeriodicOrbitProblem:
    """``problem`` with its system's linear part at ``omega`` (the same problem if it has one speed)."""
    if getattr(problem, "_tables", None) is None:
        return problem
    from rubdyn.model.tables import system_at_speed

    return dataclasses.replace(problem, system=system_at_speed(problem.system, omega), _tables=None, _arc_memo={})


def max_modulus(mult: np.ndarray) -> float:
    return float(np.abs(mult).max())


def n_unstable(mult: np.ndarray) -> int:
    """Number of multipliers outside the unit circle (by more than ``UNIT_TOL``)."""
    return int(np.count_nonzero(np.abs(mult) > 1.0 + UNIT_TOL))


def label(mult: np.ndarray | None) -> str:
    if mult is None or not np.all(np.isfinite(mult)):
        return "unknown"
    return "unstable" if n_unstable(mult) else "stable"


# --------------------------------------------------------------------------
# bifurcations between neighbouring points
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Crossing:
    """A multiplier crossing the unit circle between two branch points.

    ``fraction`` locates ``|mu| = 1`` between them (0: first point, 1: second,
    linear in ``|mu|``); ``multiplier`` is the crossing multiplier on the
    unstable side.
    """

    kind: str
    fraction: float
    multiplier: complex


def crossings(mult_a: np.ndarray, mult_b: np.ndarray) -> list[Crossing]:
    """Bifurcations between two points with multipliers ``mult_a``, ``mult_b`` (each sorted by modulus)."""
    na, nb_ = n_unstable(mult_a), n_unstable(mult_b)
    if na == nb_:
        return []
    lo, hi = min(na, nb_), max(na, nb_)
    outer = mult_b if nb_ > na else mult_a
    out: list[Crossing] = []
    r = lo
    while r < hi:
        mu = complex(outer[r])
        complex_pair = abs(mu.imag) > REAL_TOL * abs(mu)
        ra, rb = abs(mult_a[r]), abs(mult_b[r])
        frac = 0.5 if rb == ra else float(np.clip((1.0 - ra) / (rb - ra), 0.0, 1.0))
        if complex_pair:
            out.append(Crossing(NEIMARK_SACKER, frac, complex(mu.real, abs(mu.imag))))
            r += 2
        else:
            out.append(Crossing(FOLD if mu.real > 0 else PERIOD_DOUBLING, frac, complex(mu.real, 0.0)))
            r += 1
    return out
