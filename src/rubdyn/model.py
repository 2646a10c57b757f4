"""The physics: the three formulations as one real system (DESIGN.md section 1).

Every formulation is written as

    M q'' + C q' + K q = Omega^2 (a cos(Omega t) + b sin(Omega t)) + B f_c(q, q', t)

with ``q = [rotor x, rotor y, stator x, stator y, (wing y)]`` in normalised
units (``m_r = k_r = omega_r = 1``), real linear matrices ``M, C, K``, the
unbalance load ``a, b`` and the contact force ``f_c = (1 + i mu) f_n`` of
eq. 1-3 entering through ``B`` (minus on the rotor, plus on the stator).
The first-order state is ``[q, q']``. Time integration (`rhs`), harmonic
balance and modal analysis (`linear_matrices`, `modes`) all use these
matrices and the one compiled contact law below; nothing else in the package
writes the equations again.

- ``rotor-stator``: eq. 6-7.
- ``paper``: eq. 8-13 as printed, made well-posed: rows 2 and 4 are eq. 6-7 for
  ``u = r - i w`` and the wing is a linear oscillator driven by the vertical
  unbalance force alone (so the relative motion is exactly ``rotor-stator``).
- ``coupled``: the supports move with the wing, which carries their reactions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import xarray as xr

from .params import Config

DOF_NAMES = ("rotor_x", "rotor_y", "stator_x", "stator_y", "wing_y")

# Layout of the compiled contact parameter vector `par`.
P_H, P_KC, P_CC, P_MU, P_ERX, P_ERY, P_ESX, P_ESY = range(8)
N_PAR = 8


@dataclass(frozen=True)
class System:
    """The linear matrices and contact data of one config, ready for the solvers.

    ``lin = -M^-1 [K | C]``, ``frc = M^-1 [a | b]``, ``cin = M^-1 B`` are what
    the compiled right-hand side multiplies; ``par`` holds the contact data.
    """

    formulation: str
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    B: np.ndarray
    a: np.ndarray
    b: np.ndarray
    lin: np.ndarray
    frc: np.ndarray
    cin: np.ndarray
    par: np.ndarray
    steady_projection: np.ndarray

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(lin, frc, cin, par)``: what the compiled solvers take as ``system``."""
        return (self.lin, self.frc, self.cin, self.par)

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def n_state(self) -> int:
        return 2 * self.M.shape[0]

    @property
    def dof_names(self) -> tuple[str, ...]:
        return DOF_NAMES[: self.n_dof]

    @property
    def state_names(self) -> tuple[str, ...]:
        vel = tuple(name.replace("_", "_v") for name in self.dof_names)
        return self.dof_names + vel


def linear_matrices(cfg: Config) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``M, C, K`` of the formulation without contact (normalised)."""
    zr = 2.0 * cfg.rotor.zeta
    gm, gk, cs = cfg.stator.mass_ratio, cfg.stator.stiffness_ratio, cfg.stator.damping
    if cfg.formulation == "rotor-stator":
        return (
            np.diag([1.0, 1.0, gm, gm]),
            np.diag([zr, zr, cs, cs]),
            np.diag([1.0, 1.0, gk, gk]),
        )
    gw, kw, cw = cfg.wing.mass_ratio, cfg.wing.stiffness_ratio, cfg.wing.damping
    if cfg.formulation == "paper":
        # rows 1 and 3 act on u_y = y - w (eq. 8-9 for u = r - i w)
        M = np.array(
            [
                [1.0, 0, 0, 0, 0],
                [0, 1.0, 0, 0, -1.0],
                [0, 0, gm, 0, 0],
                [0, 0, 0, gm, -gm],
                [0, 0, 0, 0, gw],
            ]
        )
        C = np.array(
            [
                [zr, 0, 0, 0, 0],
                [0, zr, 0, 0, -zr],
                [0, 0, cs, 0, 0],
                [0, 0, 0, cs, -cs],
                [0, 0, 0, 0, cw],
            ]
        )
        K = np.array(
            [
                [1.0, 0, 0, 0, 0],
                [0, 1.0, 0, 0, -1.0],
                [0, 0, gk, 0, 0],
                [0, 0, 0, gk, -gk],
                [0, 0, 0, 0, kw],
            ]
        )
        return M, C, K
    M = np.diag([1.0, 1.0, gm, gm, gw])
    C = np.array(
        [
            [zr, 0, 0, 0, 0],
            [0, zr, 0, 0, -zr],
            [0, 0, cs, 0, 0],
            [0, 0, 0, cs, -cs],
            [0, -zr, 0, -cs, cw + zr + cs],
        ]
    )
    K = np.array(
        [
            [1.0, 0, 0, 0, 0],
            [0, 1.0, 0, 0, -1.0],
            [0, 0, gk, 0, 0],
            [0, 0, 0, gk, -gk],
            [0, -1.0, 0, -gk, kw + 1.0 + gk],
        ]
    )
    return M, C, K


def _unbalance_load(cfg: Config, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``a, b`` with ``Omega^2 (a cos + b sin)`` the unbalance load ``Omega^2 eps_m e^{i Omega t}``."""
    ex, ey = cfg.rotor.unbalance
    a = np.zeros(n)
    b = np.zeros(n)
    a[0], b[0] = ex, -ey
    a[1], b[1] = ey, ex
    if cfg.formulation == "paper":
        # eq. 10/13 made well-posed: the wing feels Im(Omega^2 eps_m e^{i Omega t})
        a[4], b[4] = ey, ex
    return a, b


def _steady_projection(cfg: Config, n: int) -> np.ndarray:
    """What must settle for a steady state: the whole state, except in ``paper``.

    There the undamped wing is an independent linear oscillator whose free
    part never decays (DESIGN.md), so the check uses the motion relative to
    the wing, ``u = r - i w`` (eq. 8-9), and the wing is started on its
    forced solution instead (`initial_state`, `warm_state`).
    """
    if cfg.formulation != "paper":
        return np.eye(2 * n)
    P = np.zeros((8, 2 * n))
    for k, (row, col) in enumerate(((0, 0), (1, 1), (2, 2), (3, 3))):
        P[row, col] = 1.0
        P[4 + row, n + col] = 1.0
    for row in (1, 3):
        P[row, 4] = -1.0
        P[4 + row, n + 4] = -1.0
    return P


def warm_state(cfg: Config, speed: float, previous: np.ndarray, system: System | None = None) -> np.ndarray:
    """Initial state at ``speed`` from the steady end state at a neighbouring speed (a sweep's warm start).

    The state is reused as it is, except that the ``paper`` wing, which is
    independent of the rub, is put on its exact forced solution at the new
    speed while rotor and stator keep their motion relative to it.
    """
    state = np.array(previous, dtype=float)
    if cfg.formulation != "paper":
        return state
    sys = system if system is not None else build(cfg)
    n = sys.n_dof
    X = linear_response(cfg, speed, sys)
    w_new, vw_new = X[4].real, (1j * speed * X[4]).real
    dw, dvw = w_new - state[4], vw_new - state[n + 4]
    state[[1, 3, 4]] += dw
    state[[n + 1, n + 3, n + 4]] += dvw
    return state


def build(cfg: Config) -> System:
    """Assemble the `System` of a config (speed-independent)."""
    M, C, K = linear_matrices(cfg)
    n = M.shape[0]
    B = np.zeros((n, 2))
    B[0, 0] = B[1, 1] = -1.0
    B[2, 0] = B[3, 1] = 1.0
    a, b = _unbalance_load(cfg, n)
    Minv = np.linalg.inv(M)
    lin = -Minv @ np.hstack([K, C])
    par = np.zeros(N_PAR)
    par[P_H] = cfg.contact.clearance
    par[P_KC] = cfg.contact.stiffness_ratio
    par[P_CC] = cfg.contact.damping
    par[P_MU] = cfg.contact.friction
    par[P_ERX], par[P_ERY] = cfg.rotor.offset
    par[P_ESX], par[P_ESY] = cfg.stator.offset
    return System(
        steady_projection=_steady_projection(cfg, n),
        formulation=cfg.formulation,
        M=M,
        C=C,
        K=K,
        B=B,
        a=a,
        b=b,
        lin=np.ascontiguousarray(lin),
        frc=np.ascontiguousarray(Minv @ np.column_stack([a, b])),
        cin=np.ascontiguousarray(Minv @ B),
        par=par,
    )


@nb.njit(cache=True)
def gap_cs(q, c, s, par):
    """``d = r_r + eps_r e^{i Omega t} - r_s - eps_s`` (eq. 1) as ``(dx, dy)``, given ``cos, sin(Omega t)``."""
    dx = q[0] + par[P_ERX] * c - par[P_ERY] * s - q[2] - par[P_ESX]
    dy = q[1] + par[P_ERX] * s + par[P_ERY] * c - q[3] - par[P_ESY]
    return dx, dy


@nb.njit(cache=True)
def gap(t, q, omega, par):
    """The gap vector ``d`` of eq. 1 at time ``t``."""
    return gap_cs(q, math.cos(omega * t), math.sin(omega * t), par)


@nb.njit(cache=True)
def contact_force_cs(q, n, c, s, omega, par):
    """Contact force ``f_c = (1 + i mu)(k_c delta + c_c delta')`` (eq. 2-3) as ``(fx, fy)``.

    Evaluated on the contact branch whatever ``|d|`` is (its smooth extension
    below ``h``): the integrator decides which branch holds, so each step sees
    a smooth right-hand side. ``c, s`` are ``cos, sin(Omega t)``.
    """
    dx, dy = gap_cs(q, c, s, par)
    rad = math.sqrt(dx * dx + dy * dy)
    if rad == 0.0:
        return 0.0, 0.0
    h = par[P_H]
    scale = 1.0 - h / rad
    fnx = par[P_KC] * scale * dx
    fny = par[P_KC] * scale * dy
    cc = par[P_CC]
    if cc != 0.0:
        erx, ery = par[P_ERX], par[P_ERY]
        vx = q[n] - omega * (erx * s + ery * c) - q[n + 2]
        vy = q[n + 1] + omega * (erx * c - ery * s) - q[n + 3]
        radial = h * (dx * vx + dy * vy) / (rad * rad * rad)
        fnx += cc * (scale * vx + radial * dx)
        fny += cc * (scale * vy + radial * dy)
    mu = par[P_MU]
    return fnx - mu * fny, fny + mu * fnx


@nb.njit(cache=True)
def contact_jacobian_cs(q, n, c, s, omega, par, out):
    """Exact Jacobian of `contact_force_cs` with respect to the state, written into ``out[2, 2n]``.

    Row ``a`` is ``d f_a / d q`` (``a = 0, 1`` for ``fx, fy``). With
    ``r = |d|``, ``scale = 1 - h/r``, ``v = d'`` the relative velocity and
    ``R_mu = [[1, -mu], [mu, 1]]``:

        df/dd = R_mu [k_c (scale I + h d d^T / r^3)
                      + c_c (h / r^3)(v d^T + d v^T + (d.v) I - 3 (d.v) d d^T / r^2)]
        df/dv = R_mu c_c (scale I + h d d^T / r^3)

    and ``d`` (``v``) is rotor minus stator position (velocity), so the rotor
    columns get ``+`` and the stator columns ``-``. Same branch convention as
    `contact_force_cs` (the smooth contact branch whatever ``|d|``); zero at
    ``d = 0``, where that function returns zero.
    """
    m = 2 * n
    for a in range(2):
        for j in range(m):
            out[a, j] = 0.0
    dx, dy = gap_cs(q, c, s, par)
    r2 = dx * dx + dy * dy
    if r2 == 0.0:
        return
    rad = math.sqrt(r2)
    h = par[P_H]
    kc = par[P_KC]
    cc = par[P_CC]
    mu = par[P_MU]
    scale = 1.0 - h / rad
    hr3 = h / (rad * r2)
    # d fn / d d (2 x 2), elastic part
    gxx = kc * (scale + hr3 * dx * dx)
    gxy = kc * hr3 * dx * dy
    gyx = gxy
    gyy = kc * (scale + hr3 * dy * dy)
    vxx = 0.0
    vxy = 0.0
    vyx = 0.0
    vyy = 0.0
    if cc != 0.0:
        erx, ery = par[P_ERX], par[P_ERY]
        vx = q[n] - omega * (erx * s + ery * c) - q[n + 2]
        vy = q[n + 1] + omega * (erx * c - ery * s) - q[n + 3]
        dv = dx * vx + dy * vy
        k3 = 3.0 * dv / r2
        gxx += cc * hr3 * (2.0 * vx * dx + dv - k3 * dx * dx)
        gxy += cc * hr3 * (vx * dy + dx * vy - k3 * dx * dy)
        gyx += cc * hr3 * (vy * dx + dy * vx - k3 * dy * dx)
        gyy += cc * hr3 * (2.0 * vy * dy + dv - k3 * dy * dy)
        vxx = cc * (scale + hr3 * dx * dx)
        vxy = cc * hr3 * dx * dy
        vyx = vxy
        vyy = cc * (scale + hr3 * dy * dy)
    # f = R_mu fn
    jxx = gxx - mu * gyx
    jxy = gxy - mu * gyy
    jyx = gyx + mu * gxx
    jyy = gyy + mu * gxy
    out[0, 0] = jxx
    out[0, 1] = jxy
    out[0, 2] = -jxx
    out[0, 3] = -jxy
    out[1, 0] = jyx
    out[1, 1] = jyy
    out[1, 2] = -jyx
    out[1, 3] = -jyy
    if cc != 0.0:
        wxx = vxx - mu * vyx
        wxy = vxy - mu * vyy
        wyx = vyx + mu * vxx
        wyy = vyy + mu * vxy
        out[0, n] = wxx
        out[0, n + 1] = wxy
        out[0, n + 2] = -wxx
        out[0, n + 3] = -wxy
        out[1, n] = wyx
        out[1, n + 1] = wyy
        out[1, n + 2] = -wyx
        out[1, n + 3] = -wyy


@nb.njit(cache=True)
def contact_force(t, q, n, omega, par):
    """The contact force of eq. 3 at time ``t`` (contact branch)."""
    return contact_force_cs(q, n, math.cos(omega * t), math.sin(omega * t), omega, par)


@nb.njit(cache=True)
def rhs(t, q, contact, omega, lin, frc, cin, par, out):
    """First-order right-hand side ``out = f(t, q)``; ``contact`` selects the branch of eq. 2."""
    n = lin.shape[0]
    c = math.cos(omega * t)
    s = math.sin(omega * t)
    w2c = omega * omega * c
    w2s = omega * omega * s
    for i in range(n):
        out[i] = q[n + i]
    for i in range(n):
        acc = frc[i, 0] * w2c + frc[i, 1] * w2s
        for j in range(2 * n):
            acc += lin[i, j] * q[j]
        out[n + i] = acc
    if contact:
        # kept out of the linear loop above, which the compiler then unrolls
        fx, fy = contact_force_cs(q, n, c, s, omega, par)
        for i in range(n):
            out[n + i] += cin[i, 0] * fx + cin[i, 1] * fy


def linear_response(cfg: Config, speed: float, system: System | None = None) -> np.ndarray:
    """Complex amplitudes ``X`` of the no-contact steady state ``q = Re(X e^{i Omega t})``."""
    sys = system if system is not None else build(cfg)
    w = float(speed)
    dyn = sys.K - w * w * sys.M + 1j * w * sys.C
    return np.linalg.solve(dyn, w * w * (sys.a - 1j * sys.b))


def initial_state(cfg: Config, speed: float, system: System | None = None) -> np.ndarray:
    """State at ``t = 0`` chosen by ``solver.initial``.

    ``"linear"``: the linear (no contact) steady response. ``"rest"``: zero.
    ``"auto"``: the linear response if its orbit never touches (``|d| <= h``
    over a period), since it is then the steady state; otherwise rest -- a
    linear orbit deep inside the stator would start the rotor in the
    friction-driven dry-whip basin (DESIGN.md). In the ``paper`` formulation
    the wing is linear and independent of the rub, so ``"auto"`` and
    ``"rest"`` put it on its exact forced solution with rotor and stator at
    rest relative to it (an undamped wing never settles from rest).
    """
    sys = system if system is not None else build(cfg)
    kind = cfg.solver.initial
    linear, touches = linear_steady_state(cfg, speed, sys)
    if kind == "linear" or (kind == "auto" and not touches):
        return linear
    q0 = np.zeros(sys.n_state)
    if cfg.formulation == "paper":
        n = sys.n_dof
        w, vw = linear[4], linear[n + 4]
        q0[[1, 3, 4]] = w
        q0[[n + 1, n + 3, n + 4]] = vw
    return q0


def linear_steady_state(cfg: Config, speed: float, system: System | None = None) -> tuple[np.ndarray, bool]:
    """State at ``t = 0`` of the linear (no contact) steady response, and whether its orbit touches."""
    sys = system if system is not None else build(cfg)
    X = linear_response(cfg, speed, sys)
    return np.concatenate([X.real, (1j * speed * X).real]), _linear_orbit_touches(cfg, speed, X)


def _linear_orbit_touches(cfg: Config, speed: float, X: np.ndarray) -> bool:
    phase = np.exp(1j * np.linspace(0.0, 2.0 * np.pi, 256, endpoint=False))
    q = (X[:, None] * phase[None, :]).real
    d = q[0] + 1j * q[1] + cfg.rotor.eps_r * phase - q[2] - 1j * q[3] - cfg.stator.eps_s
    return bool(np.abs(d).max() > cfg.contact.clearance)


def state_matrix(cfg: Config) -> np.ndarray:
    """First-order matrix ``A`` of the linear (no contact) system, ``x' = A x``."""
    M, C, K = linear_matrices(cfg)
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -Minv @ K
    A[n:, n:] = -Minv @ C
    return A


def modes(cfg: Config) -> xr.Dataset:
    """Linear modes without contact: natural frequency, damped frequency, damping ratio.

    Frequencies are in ``omega/omega_r``; one row per conjugate pair (the x and
    y modes of an isotropic part appear twice). ``dominant`` names the DOF
    with the largest share of kinetic energy (``m_i |phi_i|^2``) in the mode;
    ``energy_share`` is that share.
    """
    A = state_matrix(cfg)
    n = A.shape[0] // 2
    lam, vec = np.linalg.eig(A)
    keep = lam.imag >= 0
    lam, vec = lam[keep], vec[:, keep]
    order = np.lexsort((np.arange(lam.size), np.round(np.abs(lam), 12)))
    lam, vec = lam[order], vec[:, order]
    wn = np.abs(lam)
    zeta = np.where(wn > 0, -lam.real / np.where(wn > 0, wn, 1.0), 1.0)
    masses = np.diag(linear_matrices(cfg)[0]).copy()
    share = np.abs(vec[:n]) ** 2 * masses[:, None]
    share /= share.sum(axis=0, keepdims=True)
    dominant = [DOF_NAMES[int(np.argmax(share[:, k]))] for k in range(lam.size)]
    return xr.Dataset(
        {
            "natural_frequency": ("mode", wn, {"units": "omega_r", "long_name": "undamped natural frequency |lambda|"}),
            "damped_frequency": ("mode", lam.imag, {"units": "omega_r", "long_name": "damped frequency Im(lambda)"}),
            "damping_ratio": ("mode", zeta, {"units": "1", "long_name": "-Re(lambda)/|lambda|"}),
            "growth_rate": ("mode", lam.real, {"units": "omega_r", "long_name": "Re(lambda)"}),
            "dominant_dof": ("mode", np.array(dominant, dtype=object)),
            "energy_share": ("mode", share.max(axis=0), {"units": "1"}),
        },
        coords={"mode": np.arange(lam.size)},
        attrs={"formulation": cfg.formulation},
    )
