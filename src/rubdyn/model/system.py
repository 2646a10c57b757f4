"""The physics: the three formulations as one real system (docs/theory.md §2).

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

from rubdyn.config.schema import Config

DOF_NAMES = ("rotor_x", "rotor_y", "stator_x", "stator_y", "wing_y")
WING = DOF_NAMES.index("wing_y")
UNBOUNDED_WING = (
    "the wing is at an undamped resonance: it has no bounded steady state and its amplitude grows without "
    "bound (the window shows it so far; the regime is that of the motion relative to the wing)"
)

# Layout of the compiled parameter vector `par`: contact data, contact-law options
# (`rubdyn.config.schema.Contact`), then the speed profile (`speed_at`; a table profile
# appends its nodes after P_NODES).
P_H, P_KC, P_CC, P_MU, P_ERX, P_ERY, P_ESX, P_ESY = range(8)
P_EXP, P_NOPULL, P_SLIDING, P_RADIUS, P_VREG = range(8, 13)
P_OPTIONS = 13  # 0: the paper's contact law (eq. 2-3 as printed), 1: an option of `rubdyn.config.schema.Contact` is on
P_PROFILE, P_W0, P_W1, P_RATE, P_T1, P_NODES = range(14, 20)
N_PAR = 20
PROFILE_CONSTANT, PROFILE_LINEAR, PROFILE_EXPONENTIAL, PROFILE_TABLE = 0.0, 1.0, 2.0, 3.0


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
    """``M, C, K`` of the formulation without contact (normalised).

    The support stiffness and damping of rotor and stator are the nominal
    ``k_r = 1``, ``c_r``, ``k_s``, ``c_s`` times the per-axis factors
    ``stiffness_xy``, ``damping_xy``; the support terms that couple with the
    (vertical) wing are y terms and take the y factors.
    """
    zr = 2.0 * cfg.rotor.zeta
    gm, gk, cs = cfg.stator.mass_ratio, cfg.stator.stiffness_ratio, cfg.stator.damping
    kxr, kyr = cfg.rotor.stiffness_xy
    cxr, cyr = zr * cfg.rotor.damping_xy[0], zr * cfg.rotor.damping_xy[1]
    kxs, kys = gk * cfg.stator.stiffness_xy[0], gk * cfg.stator.stiffness_xy[1]
    cxs, cys = cs * cfg.stator.damping_xy[0], cs * cfg.stator.damping_xy[1]
    if cfg.formulation == "rotor-stator":
        return (
            np.diag([1.0, 1.0, gm, gm]),
            np.diag([cxr, cyr, cxs, cys]),
            np.diag([kxr, kyr, kxs, kys]),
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
                [cxr, 0, 0, 0, 0],
                [0, cyr, 0, 0, -cyr],
                [0, 0, cxs, 0, 0],
                [0, 0, 0, cys, -cys],
                [0, 0, 0, 0, cw],
            ]
        )
        K = np.array(
            [
                [kxr, 0, 0, 0, 0],
                [0, kyr, 0, 0, -kyr],
                [0, 0, kxs, 0, 0],
                [0, 0, 0, kys, -kys],
                [0, 0, 0, 0, kw],
            ]
        )
        return M, C, K
    M = np.diag([1.0, 1.0, gm, gm, gw])
    C = np.array(
        [
            [cxr, 0, 0, 0, 0],
            [0, cyr, 0, 0, -cyr],
            [0, 0, cxs, 0, 0],
            [0, 0, 0, cys, -cys],
            [0, -cyr, 0, -cys, cw + cyr + cys],
        ]
    )
    K = np.array(
        [
            [kxr, 0, 0, 0, 0],
            [0, kyr, 0, 0, -kyr],
            [0, 0, kxs, 0, 0],
            [0, 0, 0, kys, -kys],
            [0, -kyr, 0, -kys, kw + kyr + kys],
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
    part never decays (docs/theory.md §2.1), so the check uses the motion relative to
    the wing, ``u = r - i w`` (eq. 8-9), and the wing is started on its
    forced solution instead (`initial_state`, `warm_state`).
    """
    if cfg.formulation != "paper":
        return np.eye(2 * n)
    P = np.zeros((8, 2 * n))
    for _k, (row, col) in enumerate(((0, 0), (1, 1), (2, 2), (3, 3))):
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
    X = linear_response(cfg, speed, sys, finite=True)
    Xw = X[4] if X is not None and _usable_start(cfg, X) else paper_wing_response(cfg, speed, sys)
    if Xw is None:  # at or next to an undamped wing resonance: leave the wing as it is
        return state
    w_new, vw_new = Xw.real, (1j * speed * Xw).real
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
    par[P_EXP] = cfg.contact.exponent
    par[P_NOPULL] = 1.0 if cfg.contact.damping_law == "no-pull" else 0.0
    par[P_SLIDING] = 1.0 if cfg.contact.friction_law == "sliding" else 0.0
    par[P_RADIUS] = cfg.contact.radius
    par[P_VREG] = cfg.contact.slip_regularisation
    par[P_PROFILE] = PROFILE_CONSTANT
    c = cfg.contact
    literal = c.exponent == 1.0 and (c.damping == 0.0 or c.damping_law == "paper")
    par[P_OPTIONS] = 0.0 if literal and c.friction_law == "paper" else 1.0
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
def shaft_motion(t, omega, par):
    """``(phi, Omega, Omega')`` at time ``t``: the shaft's phase, speed and acceleration.

    At constant speed (the default, ``par[P_PROFILE] = PROFILE_CONSTANT``)
    ``phi = omega t``. A ramp (`rubdyn.analysis.ramp`) stores its profile in ``par``:
    linear ``Omega = W0 + rate t`` until ``T1``, then ``W1``; exponential
    decay ``Omega = W1 + (W0 - W1) exp(-t/tau)`` (``tau`` in ``P_RATE``); or a
    table of nodes ``(t_k, Omega_k, phi_k)``, linear in between. The phase
    ``phi = int Omega dt`` is exact in every case.
    """
    kind = par[P_PROFILE]
    if kind == PROFILE_CONSTANT:
        return omega * t, omega, 0.0
    w0, w1 = par[P_W0], par[P_W1]
    if kind == PROFILE_LINEAR:
        rate, t1 = par[P_RATE], par[P_T1]
        if t < t1:
            phi = w0 * t + 0.5 * rate * t * t
            w, dw = w0 + rate * t, rate
        else:
            phi = w0 * t1 + 0.5 * rate * t1 * t1 + w1 * (t - t1)
            w, dw = w1, 0.0
    elif kind == PROFILE_EXPONENTIAL:
        tau = par[P_RATE]
        decay = math.exp(-t / tau)
        phi = w1 * t + (w0 - w1) * tau * (1.0 - decay)
        w, dw = w1 + (w0 - w1) * decay, -(w0 - w1) * decay / tau
    else:
        m = int(par[P_NODES])
        t_at = P_NODES + 1
        w_at = t_at + m
        p_at = w_at + m
        if t <= par[t_at]:
            phi = par[p_at] + par[w_at] * (t - par[t_at])
            w, dw = par[w_at], 0.0
        elif t >= par[t_at + m - 1]:
            phi = par[p_at + m - 1] + par[w_at + m - 1] * (t - par[t_at + m - 1])
            w, dw = par[w_at + m - 1], 0.0
        else:
            lo, hi = 0, m - 1
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if par[t_at + mid] <= t:
                    lo = mid
                else:
                    hi = mid
            tau = t - par[t_at + lo]
            dw = (par[w_at + lo + 1] - par[w_at + lo]) / (par[t_at + lo + 1] - par[t_at + lo])
            w = par[w_at + lo] + dw * tau
            phi = par[p_at + lo] + par[w_at + lo] * tau + 0.5 * dw * tau * tau
    return phi, w, dw


@nb.njit(cache=True)
def speed_at(t, omega, par):
    """``(cos phi, sin phi, Omega, Omega')`` at time ``t`` (`shaft_motion`)."""
    phi, w, dw = shaft_motion(t, omega, par)
    return math.cos(phi), math.sin(phi), w, dw


@nb.njit(cache=True)
def gap_cs(q, c, s, par):
    """``d = r_r + eps_r e^{i phi} - r_s - eps_s`` (eq. 1) as ``(dx, dy)``, given ``cos, sin(phi)``."""
    dx = q[0] + par[P_ERX] * c - par[P_ERY] * s - q[2] - par[P_ESX]
    dy = q[1] + par[P_ERX] * s + par[P_ERY] * c - q[3] - par[P_ESY]
    return dx, dy


@nb.njit(cache=True)
def gap(t, q, omega, par):
    """The gap vector ``d`` of eq. 1 at time ``t``."""
    c, s, _, _ = speed_at(t, omega, par)
    return gap_cs(q, c, s, par)


@nb.njit(cache=True)
def gap_velocity_cs(q, n, c, s, omega, par):
    """``d'``: rotor minus stator velocity plus the turning offset's ``i Omega eps_r e^{i phi}``."""
    erx, ery = par[P_ERX], par[P_ERY]
    vx = q[n] - omega * (erx * s + ery * c) - q[n + 2]
    vy = q[n + 1] + omega * (erx * c - ery * s) - q[n + 3]
    return vx, vy


@nb.njit(cache=True)
def _literal_law(par):
    """The paper's eq. 2 as printed: linear spring, and damping (if any) of ``d(delta)/dt``."""
    return par[P_EXP] == 1.0 and (par[P_CC] == 0.0 or par[P_NOPULL] == 0.0)


@nb.njit(cache=True)
def velocity_dependent(par):
    """Whether the contact force depends on the velocities (contact damping or sliding friction)."""
    return par[P_CC] != 0.0 or par[P_SLIDING] != 0.0


@nb.njit(cache=True)
def _elastic(pen, e):
    """``pen^e`` extended to ``pen < 0`` as ``pen |pen|^(e-1)`` (smooth across ``|d| = h``), and its derivative."""
    if e == 1.0:
        return pen, 1.0
    a = abs(pen)
    return pen * a ** (e - 1.0), e * a ** (e - 1.0)


@nb.njit(cache=True)
def normal_force(q, n, c, s, omega, par):
    """Radial normal force ``k_c pen^e + c_c pen'`` (``pen = |d| - h``; positive pushes the rotor back)."""
    dx, dy = gap_cs(q, c, s, par)
    rad = math.sqrt(dx * dx + dy * dy)
    pen = rad - par[P_H]
    fr = par[P_KC] * _elastic(pen, par[P_EXP])[0]
    if par[P_CC] != 0.0 and rad > 0.0:
        vx, vy = gap_velocity_cs(q, n, c, s, omega, par)
        fr += par[P_CC] * (dx * vx + dy * vy) / rad
    return fr


@nb.njit(cache=True)
def _slip(dx, dy, rad, vx, vy, omega, par):
    """Slip velocity ``R Omega + (d x d')/|d|`` of the contact point, the smooth sign ``s`` and ``ds/dslip``."""
    slip = par[P_RADIUS] * omega + (dx * vy - dy * vx) / rad
    reg = par[P_VREG]
    root = math.sqrt(slip * slip + reg * reg)
    return slip, slip / root, reg * reg / (root * root * root)


@nb.njit(cache=True)
def contact_force_cs(q, n, c, s, omega, par):
    """Contact force ``f_c`` (eq. 2-3 and the options of `rubdyn.config.schema.Contact`) as ``(fx, fy)``.

    Default: ``f_c = (1 + i mu)(k_c delta + c_c delta')`` of eq. 2-3. Otherwise
    (`_contact_force_options`) the normal force is radial,
    ``(k_c pen^e + c_c pen') d/|d|``, and the sliding friction law replaces
    ``mu`` by ``mu s(v_slip)``.
    Evaluated on the contact branch whatever ``|d|`` is (its smooth extension
    below ``h`` and, for ``no-pull``, below zero normal force): the integrator
    decides which branch holds (`switch_value`), so each step sees a smooth
    right-hand side. ``c, s`` are ``cos, sin(phi)``; ``omega`` the speed.
    """
    if par[P_OPTIONS] != 0.0:
        return _contact_force_options(q, n, c, s, omega, par)
    # the paper's law, kept apart from the options: it is the hot path of every default run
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
        vx, vy = gap_velocity_cs(q, n, c, s, omega, par)
        radial = h * (dx * vx + dy * vy) / (rad * rad * rad)
        fnx += cc * (scale * vx + radial * dx)
        fny += cc * (scale * vy + radial * dy)
    mu = par[P_MU]
    return fnx - mu * fny, fny + mu * fnx


@nb.njit(cache=True)
def _contact_force_options(q, n, c, s, omega, par):
    """`contact_force_cs` with an option of `rubdyn.config.schema.Contact` on."""
    dx, dy = gap_cs(q, c, s, par)
    rad = math.sqrt(dx * dx + dy * dy)
    if rad == 0.0:
        return 0.0, 0.0
    h = par[P_H]
    cc = par[P_CC]
    vx, vy = 0.0, 0.0
    if velocity_dependent(par):
        vx, vy = gap_velocity_cs(q, n, c, s, omega, par)
    if _literal_law(par):
        scale = 1.0 - h / rad
        fnx = par[P_KC] * scale * dx
        fny = par[P_KC] * scale * dy
        if cc != 0.0:
            radial = h * (dx * vx + dy * vy) / (rad * rad * rad)
            fnx += cc * (scale * vx + radial * dx)
            fny += cc * (scale * vy + radial * dy)
    else:
        fr = par[P_KC] * _elastic(rad - h, par[P_EXP])[0] + cc * (dx * vx + dy * vy) / rad
        fnx = fr * dx / rad
        fny = fr * dy / rad
    mu = par[P_MU]
    if par[P_SLIDING] != 0.0:
        mu *= _slip(dx, dy, rad, vx, vy, omega, par)[1]
    return fnx - mu * fny, fny + mu * fnx


@nb.njit(cache=True)
def in_contact_cs(y, n, c, s, omega, par):
    """Whether the contact branch holds in state ``y`` at phase ``(c, s)`` (the sign of `switch_value`)."""
    dx, dy = gap_cs(y, c, s, par)
    if not dx * dx + dy * dy > par[P_H] * par[P_H]:
        return False
    if par[P_NOPULL] != 0.0 and par[P_CC] != 0.0:
        return normal_force(y, n, c, s, omega, par) > 0.0
    return True


@nb.njit(cache=True)
def switch_value(t, y, n, omega, par):
    """Contact switching function: contact holds where it is positive (eq. 2 and ``no-pull``).

    ``|d|^2 - h^2``; with ``no-pull`` contact damping also the normal force,
    ``min(|d|^2 - h^2, f_n)``, since contact then ends where ``f_n = 0``,
    before ``|d| = h``. Continuous, so its roots can be bracketed.
    """
    c, s, w, _ = speed_at(t, omega, par)
    dx, dy = gap_cs(y, c, s, par)
    h = par[P_H]
    g = dx * dx + dy * dy - h * h
    if par[P_NOPULL] != 0.0 and par[P_CC] != 0.0:
        g = min(g, normal_force(y, n, c, s, w, par))
    return g


@nb.njit(cache=True)
def switch_slope(t, y, f, n, omega, par):
    """`switch_value` and its time derivative along ``y' = f``."""
    c, s, w, dw = speed_at(t, omega, par)
    dx, dy = gap_cs(y, c, s, par)
    vx, vy = gap_velocity_cs(y, n, c, s, w, par)
    h = par[P_H]
    g = dx * dx + dy * dy - h * h
    dg = 2.0 * (dx * vx + dy * vy)
    if par[P_NOPULL] != 0.0 and par[P_CC] != 0.0:
        fr = normal_force(y, n, c, s, w, par)
        if fr < g:
            # f_n' = k_c (pen^e)' pen' + c_c pen'', with d'' including the turning offset's acceleration
            erx, ery = par[P_ERX], par[P_ERY]
            ox, oy = erx * c - ery * s, erx * s + ery * c
            ax = f[n] - f[n + 2] - w * w * ox - dw * oy
            ay = f[n + 1] - f[n + 3] - w * w * oy + dw * ox
            rad = math.sqrt(dx * dx + dy * dy)
            rdot = (dx * vx + dy * vy) / rad
            rddot = (vx * vx + vy * vy + dx * ax + dy * ay) / rad - rdot * rdot / rad
            g = fr
            dg = par[P_KC] * _elastic(rad - h, par[P_EXP])[1] * rdot + par[P_CC] * rddot
    return g, dg


@nb.njit(cache=True)
def contact_jacobian_cs(q, n, c, s, omega, par, out):
    """Exact Jacobian of `contact_force_cs` with respect to the state, written into ``out[2, 2n]``.

    Row ``a`` is ``d f_a / d q`` (``a = 0, 1`` for ``fx, fy``). With
    ``r = |d|``, ``u = d/r``, ``scale = 1 - h/r``, ``v = d'`` and
    ``R_mu = I + mu J`` (``J`` the rotation by 90 degrees), the literal law of eq. 2 gives

        df/dd = R_mu [k_c (scale I + h d d^T / r^3)
                      + c_c (h / r^3)(v d^T + d v^T + (d.v) I - 3 (d.v) d d^T / r^2)]
        df/dv = R_mu c_c (scale I + h d d^T / r^3)

    and the radial law ``f_n = f_r u`` with ``f_r = k_c pen^e + c_c u.v``

        df_n/dd = u (k_c e pen^(e-1) u + c_c (v - (u.v) u)/r)^T + f_r (I - u u^T)/r,   df_n/dv = c_c u u^T.

    The sliding law adds ``J f_n (d mu s/d slip)(d slip/d(d, v))``. ``d`` (``v``)
    is rotor minus stator position (velocity), so the rotor columns get ``+``
    and the stator columns ``-``. Same branch convention as
    `contact_force_cs`; zero at ``d = 0``.

    Returns ``df/dOmega`` at fixed phase when every velocity scales with
    ``Omega`` (the harmonic-balance derivative, `rubdyn.hb.problem`): ``(df/dv) v/Omega``
    plus the slip's ``R`` term.
    """
    m = 2 * n
    for a in range(2):
        for j in range(m):
            out[a, j] = 0.0
    dx, dy = gap_cs(q, c, s, par)
    r2 = dx * dx + dy * dy
    if r2 == 0.0:
        return 0.0, 0.0
    rad = math.sqrt(r2)
    h = par[P_H]
    kc = par[P_KC]
    cc = par[P_CC]
    mu = par[P_MU]
    moving = velocity_dependent(par)
    vx, vy = 0.0, 0.0
    if moving:
        vx, vy = gap_velocity_cs(q, n, c, s, omega, par)
    vxx = 0.0
    vxy = 0.0
    vyx = 0.0
    vyy = 0.0
    if _literal_law(par):
        scale = 1.0 - h / rad
        hr3 = h / (rad * r2)
        # d fn / d d (2 x 2), elastic part
        gxx = kc * (scale + hr3 * dx * dx)
        gxy = kc * hr3 * dx * dy
        gyx = gxy
        gyy = kc * (scale + hr3 * dy * dy)
        fnx = kc * scale * dx
        fny = kc * scale * dy
        if cc != 0.0:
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
            radial = h * dv / (rad * r2)
            fnx += cc * (scale * vx + radial * dx)
            fny += cc * (scale * vy + radial * dy)
    else:
        ux, uy = dx / rad, dy / rad
        el, del_ = _elastic(rad - h, par[P_EXP])
        rdot = ux * vx + uy * vy
        fr = kc * el + cc * rdot
        frx = kc * del_ * ux + cc * (vx - rdot * ux) / rad
        fry = kc * del_ * uy + cc * (vy - rdot * uy) / rad
        fr_r = fr / rad
        gxx = ux * frx + fr_r * (1.0 - ux * ux)
        gxy = ux * fry - fr_r * ux * uy
        gyx = uy * frx - fr_r * uy * ux
        gyy = uy * fry + fr_r * (1.0 - uy * uy)
        vxx = cc * ux * ux
        vxy = cc * ux * uy
        vyx = vxy
        vyy = cc * uy * uy
        fnx = fr * ux
        fny = fr * uy
    sliding = par[P_SLIDING] != 0.0
    dmu = 0.0
    slip = 0.0
    if sliding:
        slip, sign, dsign = _slip(dx, dy, rad, vx, vy, omega, par)
        dmu = mu * dsign
        mu *= sign
    # f = R_mu fn
    jxx = gxx - mu * gyx
    jxy = gxy - mu * gyy
    jyx = gyx + mu * gxx
    jyy = gyy + mu * gxy
    wxx = vxx - mu * vyx
    wxy = vxy - mu * vyy
    wyx = vyx + mu * vxx
    wyy = vyy + mu * vxy
    if sliding:
        # J fn times the gradient of mu s(slip), slip = R Omega + (dx vy - dy vx)/r
        cross = (dx * vy - dy * vx) / r2
        sdx = (vy - cross * dx) / rad
        sdy = (-vx - cross * dy) / rad
        svx = -dy / rad
        svy = dx / rad
        tx, ty = -fny * dmu, fnx * dmu
        jxx += tx * sdx
        jxy += tx * sdy
        jyx += ty * sdx
        jyy += ty * sdy
        wxx += tx * svx
        wxy += tx * svy
        wyx += ty * svx
        wyy += ty * svy
    out[0, 0] = jxx
    out[0, 1] = jxy
    out[0, 2] = -jxx
    out[0, 3] = -jxy
    out[1, 0] = jyx
    out[1, 1] = jyy
    out[1, 2] = -jyx
    out[1, 3] = -jyy
    if not moving:
        return 0.0, 0.0
    out[0, n] = wxx
    out[0, n + 1] = wxy
    out[0, n + 2] = -wxx
    out[0, n + 3] = -wxy
    out[1, n] = wyx
    out[1, n + 1] = wyy
    out[1, n + 2] = -wyx
    out[1, n + 3] = -wyy
    dfx = (wxx * vx + wxy * vy) / omega
    dfy = (wyx * vx + wyy * vy) / omega
    if sliding:
        dfx += -fny * dmu * par[P_RADIUS]
        dfy += fnx * dmu * par[P_RADIUS]
    return dfx, dfy


@nb.njit(cache=True)
def contact_force(t, q, n, omega, par):
    """The contact force at time ``t`` (contact branch)."""
    c, s, w, _ = speed_at(t, omega, par)
    return contact_force_cs(q, n, c, s, w, par)


@nb.njit(cache=True)
def rhs(t, q, contact, omega, lin, frc, cin, par, out):
    """First-order right-hand side ``out = f(t, q)``; ``contact`` selects the branch of eq. 2.

    The unbalance load is ``m eps_m (Omega^2 - i Omega') e^{i phi}``, the
    second derivative of the unbalance position; at constant speed the
    ``i Omega'`` (tangential) term is zero.
    """
    n = lin.shape[0]
    if par[P_PROFILE] == PROFILE_CONSTANT:
        wt = omega * t
        c, s, w, dw = math.cos(wt), math.sin(wt), omega, 0.0
    else:
        c, s, w, dw = speed_at(t, omega, par)
    w2c = w * w * c
    w2s = w * w * s
    if dw != 0.0:
        # -i Omega' e^{i phi} = Omega' (sin phi - i cos phi)
        w2c += dw * s
        w2s -= dw * c
    for i in range(n):
        out[i] = q[n + i]
    for i in range(n):
        acc = frc[i, 0] * w2c + frc[i, 1] * w2s
        for j in range(2 * n):
            acc += lin[i, j] * q[j]
        out[n + i] = acc
    if contact:
        # kept out of the linear loop above, which the compiler then unrolls
        fx, fy = contact_force_cs(q, n, c, s, w, par)
        for i in range(n):
            out[n + i] += cin[i, 0] * fx + cin[i, 1] * fy


@nb.njit(cache=True)
def contact_series(time, states, omega, par, out):
    """Contact force along a recorded trajectory: ``out[k] = (fx, fy, f_n, in contact)``.

    The same law and branch test the integrator uses (`contact_force_cs`,
    `switch_value`), so reported forces and contact fractions are the model's.
    """
    n = states.shape[1] // 2
    for k in range(time.shape[0]):
        y = states[k]
        if switch_value(time[k], y, n, omega, par) > 0.0:
            c, s, w, _ = speed_at(time[k], omega, par)
            fx, fy = contact_force_cs(y, n, c, s, w, par)
            out[k, 0] = fx
            out[k, 1] = fy
            out[k, 2] = normal_force(y, n, c, s, w, par)
            out[k, 3] = 1.0
        else:
            for j in range(4):
                out[k, j] = 0.0


def contact_record(system: System, omega: float, time: np.ndarray, states: np.ndarray) -> dict[str, np.ndarray]:
    """Gap ``d`` (eq. 1), contact force, radial normal force and contact flag along a trajectory.

    ``states[k]`` is the state at ``time[k]``; for a ramp, ``system.par``
    carries the speed profile and ``omega`` is ignored.
    """
    time = np.ascontiguousarray(time, dtype=float)
    states = np.ascontiguousarray(states, dtype=float)
    out = np.zeros((time.shape[0], 4))
    gaps = np.zeros((time.shape[0], 2))
    if time.shape[0]:
        contact_series(time, states, float(omega), system.par, out)
        _gap_series(time, states, float(omega), system.par, gaps)
    return {
        "gap_x": gaps[:, 0],
        "gap_y": gaps[:, 1],
        "force_x": out[:, 0],
        "force_y": out[:, 1],
        "normal_force": out[:, 2],
        "contact": out[:, 3] > 0.5,
    }


@nb.njit(cache=True)
def _gap_series(time, states, omega, par, out):
    for k in range(time.shape[0]):
        out[k, 0], out[k, 1] = gap(time[k], states[k], omega, par)


def linear_response(cfg: Config, speed: float, system: System | None = None, *, finite: bool = False):
    """Complex amplitudes ``X`` of the no-contact steady state ``q = Re(X e^{i Omega t})``.

    At an undamped natural frequency (``rotor.zeta = 0`` at ``Omega = 1``, an
    undamped wing at its own) there is no steady state: the dynamic stiffness
    is singular. Then ``finite=True`` returns ``None`` (as for a solution that
    is not finite) instead of raising ``numpy.linalg.LinAlgError``.
    """
    sys = system if system is not None else build(cfg)
    w = float(speed)
    dyn = sys.K - w * w * sys.M + 1j * w * sys.C
    if not finite:
        return np.linalg.solve(dyn, w * w * (sys.a - 1j * sys.b))
    try:
        X = np.linalg.solve(dyn, w * w * (sys.a - 1j * sys.b))
    except np.linalg.LinAlgError:
        return None
    return X if np.all(np.isfinite(X)) else None


def initial_state(cfg: Config, speed: float, system: System | None = None) -> np.ndarray:
    """State at ``t = 0`` chosen by ``solver.initial``.

    ``"linear"``: the linear (no contact) steady response. ``"rest"``: zero.
    ``"auto"``: the linear response if its orbit never touches (``|d| <= h``
    over a period), since it is then the steady state; otherwise rest -- a
    linear orbit deep inside the stator would start the rotor in the
    friction-driven dry-whip basin (docs/theory.md §6). In the ``paper`` formulation
    the wing is linear and independent of the rub, so ``"auto"`` and
    ``"rest"`` put it on its exact forced solution with rotor and stator at
    rest relative to it (an undamped wing never settles from rest).
    At an undamped resonance there is no linear steady state (`linear_response`),
    and next to one it is beyond ``solver.runaway_amplitude``: every choice then
    starts from rest (the ``paper`` wing on its forced solution if that one
    exists, `paper_wing_response`).
    """
    sys = system if system is not None else build(cfg)
    kind = cfg.solver.initial
    linear, touches = linear_steady_state(cfg, speed, sys)
    q0 = np.zeros(sys.n_state)
    usable = _usable_start(cfg, linear)
    if usable and (kind == "linear" or (kind == "auto" and not touches)):
        return linear
    if cfg.formulation == "paper":
        n = sys.n_dof
        if usable:
            w, vw = linear[4], linear[n + 4]
        else:
            Xw = paper_wing_response(cfg, speed, sys)
            if Xw is None:
                return q0
            w, vw = Xw.real, (1j * speed * Xw).real
        q0[[1, 3, 4]] = w
        q0[[n + 1, n + 3, n + 4]] = vw
    return q0


def paper_wing_response(cfg: Config, speed: float, system: System | None = None) -> complex | None:
    """Complex amplitude of the ``paper`` wing's forced response, or ``None`` if it has none within bounds.

    In the ``paper`` formulation the wing's equation does not involve rotor or
    stator (its row of M, C, K has the wing entry only), so its forced
    response exists whatever the rest does. ``None`` at (or next to) an
    undamped wing resonance, where the wing's amplitude grows without bound
    (beyond ``solver.runaway_amplitude``).
    """
    if cfg.formulation != "paper":
        raise ValueError("paper_wing_response applies to the paper formulation only")
    sys = system if system is not None else build(cfg)
    w = float(speed)
    k = WING
    dyn = sys.K[k, k] - w * w * sys.M[k, k] + 1j * w * sys.C[k, k]
    load = w * w * (sys.a[k] - 1j * sys.b[k])
    if dyn == 0.0:
        return None
    Xw = complex(load / dyn)
    return Xw if _usable_start(cfg, np.array([Xw, 1j * w * Xw])) else None


def _usable_start(cfg: Config, values: np.ndarray) -> bool:
    """Whether a linear steady state can start a run: finite and within ``solver.runaway_amplitude``."""
    values = np.asarray(values)
    return bool(np.all(np.isfinite(values)) and np.abs(values).max(initial=0.0) <= cfg.solver.runaway_amplitude)


def linear_steady_state(cfg: Config, speed: float, system: System | None = None) -> tuple[np.ndarray, bool]:
    """State at ``t = 0`` of the linear (no contact) steady response, and whether its orbit touches.

    At an undamped resonance (no linear steady state) the state is NaN and the orbit counts as touching.
    """
    sys = system if system is not None else build(cfg)
    X = linear_response(cfg, speed, sys, finite=True)
    if X is None:
        return np.full(sys.n_state, np.nan), True
    return np.concatenate([X.real, (1j * speed * X).real]), _linear_orbit_touches(cfg, speed, X)


FRICTION_WHIRL_CAUSE = "friction-driven backward whirl, dry whip"


def runaway_cause(cfg: Config, system: System, omega: float, t: float, state: np.ndarray) -> str | None:
    """The cause of a runaway when it is recognisable from the state where it ran away, else ``None``.

    Friction-driven whirl (dry whip): the rotor in contact (``|d| > h``),
    friction ``mu > 0``, and the gap ``d`` turning backward, ``Im(conj(d) d') < 0``
    (see docs/theory.md §4.4). Any other runaway (no friction, an unbounded
    undamped resonance, forward whirl) has no cause named here.
    """
    y = np.asarray(state, dtype=float)
    if cfg.contact.friction <= 0.0 or not np.all(np.isfinite(y)):
        return None
    c, s, w, _ = speed_at(float(t), float(omega), system.par)
    dx, dy = gap_cs(y, c, s, system.par)
    vx, vy = gap_velocity_cs(y, system.n_dof, c, s, w, system.par)
    in_contact = math.hypot(dx, dy) > cfg.contact.clearance
    backward = dx * vy - dy * vx < 0.0
    return FRICTION_WHIRL_CAUSE if in_contact and backward else None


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

    ``whirl`` is the direction of the mode's rotor and stator motion:
    ``"forward"`` (with the shaft, counter-clockwise), ``"backward"``, or
    ``"planar"`` where every rotor/stator plane moves along a line (a wing
    mode, or an x or y mode of anisotropic supports). ``forward_fraction`` is
    the forward share of that motion (`whirl_fractions`). A degenerate pair
    (an isotropic part: the x and y modes at the same eigenvalue, which
    numpy returns in an arbitrary basis) is rotated to its purely forward and
    purely backward circular combinations (`circular_modes`), forward first.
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
    vec = circular_modes(lam, vec[:n], masses)
    fraction, planar = whirl_fractions(vec, masses, lam)
    whirl = np.where(planar, "planar", np.where(fraction > 0.5, "forward", "backward")).astype(object)
    share = np.abs(vec[:n]) ** 2 * masses[:, None]
    share /= share.sum(axis=0, keepdims=True)
    # rounded: the equal x and y shares of a circular mode go to x, not to the rounding error
    dominant = [DOF_NAMES[int(np.argmax(np.round(share[:, k], 12)))] for k in range(lam.size)]
    return xr.Dataset(
        {
            "natural_frequency": ("mode", wn, {"units": "omega_r", "long_name": "undamped natural frequency |lambda|"}),
            "damped_frequency": ("mode", lam.imag, {"units": "omega_r", "long_name": "damped frequency Im(lambda)"}),
            "damping_ratio": ("mode", zeta, {"units": "1", "long_name": "-Re(lambda)/|lambda|"}),
            "growth_rate": ("mode", lam.real, {"units": "omega_r", "long_name": "Re(lambda)"}),
            "dominant_dof": ("mode", np.array(dominant, dtype=object)),
            "energy_share": ("mode", share.max(axis=0), {"units": "1"}),
            "whirl": (
                "mode",
                whirl,
                {"long_name": "whirl direction of the rotor/stator motion (forward, backward, planar)"},
            ),
            "forward_fraction": (
                "mode",
                fraction,
                {
                    "units": "1",
                    "long_name": "forward share sum m|phi_x + i phi_y|^2 / sum m(|phi_x + i phi_y|^2 + |phi_x - i phi_y|^2)",
                },
            ),
        },
        coords={"mode": np.arange(lam.size)},
        attrs={"formulation": cfg.formulation},
    )


# planes whose whirl is classified: (x DOF, y DOF) of rotor and stator; the x DOF's mass weighs the plane
WHIRL_PLANES = ((0, 1), (2, 3))
DEGENERATE_RTOL = 1e-8  # eigenvalues this close (relative) are one degenerate eigenspace
PLANAR_RTOL = 1e-6  # a mode whose every plane has |F|^2 - |B|^2 below this (relative) moves along lines


def _circular_amplitudes(phi: np.ndarray, masses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mass-weighted forward and backward amplitudes ``sqrt(m) (phi_x +- i phi_y)``, one row per plane.

    A mode ``q = Re(phi e^{lambda t})`` (``Im lambda > 0``) moves each plane as
    ``x + i y = (F/2) e^{lambda t} + (conj(B)/2) e^{conj(lambda) t}`` with
    ``F = phi_x + i phi_y`` (forward) and ``B = phi_x - i phi_y`` (backward).
    """
    F = np.array([math.sqrt(masses[ix]) * (phi[ix] + 1j * phi[iy]) for ix, iy in WHIRL_PLANES])
    B = np.array([math.sqrt(masses[ix]) * (phi[ix] - 1j * phi[iy]) for ix, iy in WHIRL_PLANES])
    return F, B


def whirl_fractions(phi: np.ndarray, masses: np.ndarray, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forward fraction ``sum m|F|^2 / sum m(|F|^2 + |B|^2)`` over rotor and stator, and whether the mode is planar.

    ``phi`` holds the displacement parts of the eigenvectors (one column per
    mode of eigenvalue ``lam``, ``Im lam >= 0``). A real eigenvalue
    (overdamped) moves every plane along a fixed line: planar, fraction 1/2.
    """
    F, B = _circular_amplitudes(phi, masses)
    f2, b2 = np.abs(F) ** 2, np.abs(B) ** 2
    total = (f2 + b2).sum(axis=0)
    safe = np.where(total > 0, total, 1.0)
    fraction = np.where(total > 0, f2.sum(axis=0) / safe, 0.5)
    planar = np.abs(f2 - b2).max(axis=0) <= PLANAR_RTOL * safe
    real = np.abs(lam.imag) <= DEGENERATE_RTOL * np.abs(lam)
    return np.where(real, 0.5, fraction), planar | real


def circular_modes(lam: np.ndarray, phi: np.ndarray, masses: np.ndarray) -> np.ndarray:
    """``phi`` with each degenerate eigenspace turned to its purely forward and backward combinations.

    Eigenvalues within `DEGENERATE_RTOL` of each other (and oscillating) form a
    cluster; its columns ``V`` span the eigenspace and any ``V c`` is a mode.
    The combinations that extremise the forward fraction solve the Hermitian
    generalised eigenproblem ``Gf c = rho (Gf + Gb) c`` with ``Gf = F^H F``,
    ``Gb = B^H B`` (`_circular_amplitudes` of ``V``); for an isotropic part
    ``rho`` is 1 (pure forward) and 0 (pure backward). Columns come out
    forward first. A cluster without rotor/stator motion is left as it is.
    """
    out = np.array(phi, dtype=complex)
    done = np.zeros(lam.size, dtype=bool)
    for k in range(lam.size):
        if done[k] or abs(lam[k].imag) <= DEGENERATE_RTOL * abs(lam[k]):
            continue
        group = [j for j in range(k, lam.size) if not done[j] and abs(lam[j] - lam[k]) <= DEGENERATE_RTOL * abs(lam[k])]
        done[group] = True
        if len(group) < 2:
            continue
        V = out[:, group]
        F, B = _circular_amplitudes(V, masses)
        Gf, Gb = F.conj().T @ F, B.conj().T @ B
        G = Gf + Gb
        if np.linalg.cond(G) > 1e12:
            continue
        L = np.linalg.cholesky(G)
        Linv = np.linalg.inv(L)
        rho, U = np.linalg.eigh(Linv @ Gf @ Linv.conj().T)
        c = Linv.conj().T @ U[:, ::-1]  # descending rho: forward first
        W = V @ c
        out[:, group] = W / np.abs(W).max(axis=0, keepdims=True)
    return out
