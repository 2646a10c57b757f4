"""A radial-clearance deadband spring with viscous damping (docs/theory.md §4.6), law id 1.

A rolling bearing with radial clearance, or a squeeze-film damper bottoming
on its lands: no force while ``|d| <= h``, beyond it the radial force
``f_r = k (|d| - h) + c (|d|)'`` along ``u = d/|d|``, with no friction and so no
rub torque (the force at a turning rotor offset still has its lever on the
shaft, `torque`). Contact ends where ``f_r`` falls to zero as well as at
``|d| = h`` (the rub's ``no-pull`` convention, docs/theory.md §4.3): the force
never pulls. Its block of a station's row (from ``LAW_AT``): ``k``, ``c``.
"""

import math

import numba as nb

from rubdyn.model.jit import KERNEL, KERNEL_INLINE
from rubdyn.model.laws.station import LAW_AT, P_ERX, P_ERY, P_H, P_RX, P_RY, P_SX, P_SY, gap_cs, gap_velocity_cs
from rubdyn.model.laws.station import offset_torque as _offset_torque

NAME = "deadband"
LAW_ID = 1.0
P_K, P_C = LAW_AT, LAW_AT + 1  # spring stiffness k and viscous damping c beyond the clearance
N_PARAMS = 2


def fill(station, par) -> None:
    """Write a `rubdyn.model.assembly.Station`'s stiffness and damping into its row ``par``."""
    par[P_K] = station.stiffness
    par[P_C] = station.damping


def static_normal_force(par, gap: float) -> float:
    """The spring force ``k (|d| - h)`` at a gap ``|d|`` (zero where ``|d| <= h``)."""
    return par[P_K] * max(gap - par[P_H], 0.0)


def friction(par) -> float:
    """No friction."""
    return 0.0


def radius(par) -> float:
    """No friction, so no radius at which it acts."""
    return 0.0


def damped(par) -> bool:
    """Whether the deadband has viscous damping (``c != 0``)."""
    return par[P_C] != 0.0


@nb.njit(**KERNEL)
def bounded_contact_stiffness(par):
    """A linear spring: its stiffness is ``k`` deep in contact."""
    return True


@nb.njit(**KERNEL)
def velocity_dependent(par):
    """The force depends on the velocities through the damping."""
    return par[P_C] != 0.0


@nb.njit(**KERNEL)
def no_pull_damped(par):
    """With damping, contact also ends where ``f_r`` falls to zero."""
    return par[P_C] != 0.0


@nb.njit(**KERNEL)
def normal_force(q, n, c, s, omega, par):
    """Radial force ``f_r = k (|d| - h) + c (d . d')/|d|`` (positive pushes the rotor back)."""
    dx, dy = gap_cs(q, c, s, par)
    rad = math.sqrt(dx * dx + dy * dy)
    fr = par[P_K] * (rad - par[P_H])
    if par[P_C] != 0.0 and rad > 0.0:
        vx, vy = gap_velocity_cs(q, n, c, s, omega, par)
        fr += par[P_C] * (dx * vx + dy * vy) / rad
    return fr


@nb.njit(**KERNEL_INLINE)
def force(q, n, c, s, omega, par):
    """``f_c = f_r d/|d|`` (eq. 64, docs/theory.md §4.6) on the contact branch; zero at ``d = 0``."""
    dx, dy = gap_cs(q, c, s, par)
    rad = math.sqrt(dx * dx + dy * dy)
    if rad == 0.0:
        return 0.0, 0.0
    fr = par[P_K] * (rad - par[P_H])
    if par[P_C] != 0.0:
        vx, vy = gap_velocity_cs(q, n, c, s, omega, par)
        fr += par[P_C] * (dx * vx + dy * vy) / rad
    return fr * dx / rad, fr * dy / rad


@nb.njit(**KERNEL_INLINE)
def torque(q, c, s, fx, fy, par):
    """No friction: only the lever of ``-f_c`` at the turning rotor offset (eq. 55's second term)."""
    return _offset_torque(c, s, fx, fy, par)


@nb.njit(**KERNEL_INLINE)
def heat(q, n, c, s, omega, fx, fy, par):
    """No friction, no heat."""
    return 0.0


@nb.njit(**KERNEL_INLINE)
def in_contact(y, n, c, s, omega, par):
    """``|d| > h``, and with damping a pushing radial force."""
    dx, dy = gap_cs(y, c, s, par)
    if not dx * dx + dy * dy > par[P_H] * par[P_H]:
        return False
    if par[P_C] != 0.0:
        return normal_force(y, n, c, s, omega, par) > 0.0
    return True


@nb.njit(**KERNEL_INLINE)
def switch(y, n, c, s, omega, par):
    """``|d|^2 - h^2``, with damping ``min(|d|^2 - h^2, f_r)`` (docs/theory.md §4.5)."""
    dx, dy = gap_cs(y, c, s, par)
    h = par[P_H]
    g = dx * dx + dy * dy - h * h
    if par[P_C] != 0.0:
        g = min(g, normal_force(y, n, c, s, omega, par))
    return g


@nb.njit(**KERNEL_INLINE)
def switch_slope(y, f, n, c, s, w, dw, par):
    """`switch` and its time derivative along ``y' = f``: ``2 d . d'``, or ``f_r' = k |d|' + c |d|''``."""
    dx, dy = gap_cs(y, c, s, par)
    vx, vy = gap_velocity_cs(y, n, c, s, w, par)
    h = par[P_H]
    g = dx * dx + dy * dy - h * h
    dg = 2.0 * (dx * vx + dy * vy)
    if par[P_C] != 0.0:
        fr = normal_force(y, n, c, s, w, par)
        if fr < g:
            g = fr
            rad = math.sqrt(dx * dx + dy * dy)
            if rad == 0.0:
                return g, 0.0
            erx, ery = par[P_ERX], par[P_ERY]
            ox, oy = erx * c - ery * s, erx * s + ery * c
            ax = f[n + int(par[P_RX])] - f[n + int(par[P_SX])] - w * w * ox - dw * oy
            ay = f[n + int(par[P_RY])] - f[n + int(par[P_SY])] - w * w * oy + dw * ox
            rdot = (dx * vx + dy * vy) / rad
            rddot = (vx * vx + vy * vy + dx * ax + dy * ay) / rad - rdot * rdot / rad
            dg = par[P_K] * rdot + par[P_C] * rddot
    return g, dg


@nb.njit(**KERNEL)
def jacobian(q, n, c, s, omega, par, out):
    """Exact Jacobian of `force` with respect to the state into ``out[2, 2n]``; returns ``df/dOmega``.

    With ``u = d/|d|``, ``r = |d|`` and ``v = d'``:
    ``df/dd = u (k u + c (v - (u.v) u)/r)^T + f_r (I - u u^T)/r``, ``df/dv = c u u^T``;
    rotor columns ``+``, static columns ``-``. ``df/dOmega`` at fixed phase is
    ``(df/dv) v/Omega`` (every velocity scales with ``Omega``).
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
    k = par[P_K]
    cc = par[P_C]
    vx, vy = 0.0, 0.0
    if cc != 0.0:
        vx, vy = gap_velocity_cs(q, n, c, s, omega, par)
    ux, uy = dx / rad, dy / rad
    rdot = ux * vx + uy * vy
    fr = k * (rad - par[P_H]) + cc * rdot
    frx = k * ux + cc * (vx - rdot * ux) / rad
    fry = k * uy + cc * (vy - rdot * uy) / rad
    fr_r = fr / rad
    jxx = ux * frx + fr_r * (1.0 - ux * ux)
    jxy = ux * fry - fr_r * ux * uy
    jyx = uy * frx - fr_r * uy * ux
    jyy = uy * fry + fr_r * (1.0 - uy * uy)
    rx, ry, sx, sy = int(par[P_RX]), int(par[P_RY]), int(par[P_SX]), int(par[P_SY])
    out[0, rx] = jxx
    out[0, ry] = jxy
    out[0, sx] = -jxx
    out[0, sy] = -jxy
    out[1, rx] = jyx
    out[1, ry] = jyy
    out[1, sx] = -jyx
    out[1, sy] = -jyy
    if cc == 0.0:
        return 0.0, 0.0
    wxx = cc * ux * ux
    wxy = cc * ux * uy
    wyy = cc * uy * uy
    out[0, n + rx] = wxx
    out[0, n + ry] = wxy
    out[0, n + sx] = -wxx
    out[0, n + sy] = -wxy
    out[1, n + rx] = wxy
    out[1, n + ry] = wyy
    out[1, n + sx] = -wxy
    out[1, n + sy] = -wyy
    return (wxx * vx + wxy * vy) / omega, (wxy * vx + wyy * vy) / omega


@nb.njit(**KERNEL)
def aft(Y, n, cs, sn, omega, par, F, JF, dF):
    """The piecewise force at the samples ``Y[j]``: `force`, `jacobian` and ``df/dOmega`` where `in_contact`, else 0."""
    count = 0
    for j in range(Y.shape[0]):
        y = Y[j]
        if in_contact(y, n, cs[j], sn[j], omega, par):
            count += 1
            F[j, 0], F[j, 1] = force(y, n, cs[j], sn[j], omega, par)
            dF[j, 0], dF[j, 1] = jacobian(y, n, cs[j], sn[j], omega, par, JF[j])
        else:
            F[j, 0] = 0.0
            F[j, 1] = 0.0
            dF[j, 0] = 0.0
            dF[j, 1] = 0.0
            for a in range(2):
                for m in range(y.shape[0]):
                    JF[j, a, m] = 0.0
    return count
