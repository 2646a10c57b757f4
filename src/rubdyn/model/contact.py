"""The contact of a station, compiled: gap, force, exact Jacobian, switching function (docs/theory.md §4).

Every solver evaluates the contact through these functions: time integration
(`rubdyn.model.system.rhs`), harmonic balance (`aft_contact`), stability
(`contact_jacobian_cs`, `switch_gradient_cs`) and the records
(`contact_series`). ``par`` is a station's row of `rubdyn.model.parameters`;
``c, s`` are ``cos, sin`` of the shaft phase (`rubdyn.model.shaft.shaft_state`)
and ``omega`` its speed.

The laws themselves live in `rubdyn.model.laws`, one module each; this module
is the one place that selects a station's law by its id (``par[P_LAW]``).
numba compiles no dynamic dispatch (no function values in a row), so each
kernel here is an ``if`` chain on the id, one branch per law; the built-in rub
(`rubdyn.model.laws.rub`, id 0) is the last branch, so that its hot path pays
one comparison. The rub's predicates (`paper_law`, `paper_normal_law`) and the
gap (`gap_cs`, `gap_velocity_cs`, `rubdyn.model.laws.station`) are re-exported
here from their modules, the old import path.
"""

import math

import numba as nb
import numpy as np

from rubdyn.model.jit import KERNEL, KERNEL_INLINE
from rubdyn.model.laws import deadband, law_of, rub
from rubdyn.model.laws.rub import (  # noqa: F401  (the rub's names and helpers, imported from here by former users)
    P_CC,
    P_EXP,
    P_KC,
    P_MU,
    P_NOPULL,
    P_OPTIONS,
    P_RADIUS,
    P_SLIDING,
    P_VREG,
    _elastic,
    _paper_normal_force,
    _radial_normal_magnitude,
    _slip,
    _with_friction,
    paper_law,
    paper_normal_law,
)
from rubdyn.model.laws.station import (
    P_ERX,
    P_ERY,
    P_ESX,  # noqa: F401  (imported from here by former users)
    P_ESY,  # noqa: F401
    P_H,
    P_LAW,
    P_RX,
    P_RY,
    P_SX,
    P_SY,
    clearance,
    gap_cs,
    gap_fourier,
    gap_velocity_cs,
    offsets,
    rotor_offsets,
    station_dofs,
    without_offsets,
)
from rubdyn.model.parameters import P_PROFILE, PROFILE_FREE
from rubdyn.model.shaft import free_dofs, shaft_state

__all__ = [
    "aft_contact",
    "bounded_contact_stiffness",
    "clearance",
    "contact_damped",
    "contact_force",
    "contact_force_cs",
    "contact_heat_cs",
    "contact_jacobian_cs",
    "contact_mask_cs",
    "contact_series",
    "contact_torque_cs",
    "friction_coefficient",
    "friction_radius",
    "gap",
    "gap_cs",
    "gap_fourier",
    "gap_radius",
    "gap_series",
    "gap_velocity_cs",
    "in_contact_cs",
    "no_pull_damped",
    "normal_force",
    "offsets",
    "paper_law",
    "paper_normal_law",
    "rotor_offsets",
    "static_normal_force",
    "station_dofs",
    "switch_components",
    "switch_gradient_cs",
    "switch_slope",
    "switch_value",
    "switch_width",
    "velocity_dependent",
    "without_offsets",
]


@nb.njit(**KERNEL)
def gap(t, q, omega, par):
    """The gap vector ``d`` of eq. 1 at time ``t``."""
    c, s, _, _ = shaft_state(t, q, omega, par)
    return gap_cs(q, c, s, par)


# --------------------------------------------------------------------------
# the dispatch on the law id: one line per law in each chain
# --------------------------------------------------------------------------


@nb.njit(**KERNEL)
def bounded_contact_stiffness(par):
    """Whether the contact stiffness has a finite limit deep in contact (``|d| >> h``)."""
    if par[P_LAW] == deadband.LAW_ID:
        return deadband.bounded_contact_stiffness(par)
    return rub.bounded_contact_stiffness(par)


@nb.njit(**KERNEL)
def velocity_dependent(par):
    """Whether the contact force depends on the velocities (contact damping or sliding friction)."""
    if par[P_LAW] == deadband.LAW_ID:
        return deadband.velocity_dependent(par)
    return rub.velocity_dependent(par)


@nb.njit(**KERNEL)
def no_pull_damped(par):
    """Whether contact also ends where the normal force falls to zero (before ``|d| = h``; §4.3, §4.5)."""
    if par[P_LAW] == deadband.LAW_ID:
        return deadband.no_pull_damped(par)
    return rub.no_pull_damped(par)


@nb.njit(**KERNEL)
def normal_force(q, n, c, s, omega, par):
    """The radial normal force of the station's law (positive pushes the rotor back)."""
    if par[P_LAW] == deadband.LAW_ID:
        return deadband.normal_force(q, n, c, s, omega, par)
    return rub.normal_force(q, n, c, s, omega, par)


@nb.njit(**KERNEL)
def contact_force_cs(q, n, c, s, omega, par):
    """Contact force ``f_c`` of the station's law as ``(fx, fy)``, on the contact branch whatever ``|d|`` is.

    Its smooth extension holds below ``h`` (and, for ``no-pull``, below zero
    normal force): the integrator decides which branch holds (`switch_value`),
    so each step sees a smooth right-hand side.
    """
    if par[P_LAW] == deadband.LAW_ID:
        return deadband.force(q, n, c, s, omega, par)
    return rub.force(q, n, c, s, omega, par)


@nb.njit(**KERNEL)
def contact_torque_cs(q, c, s, fx, fy, par):
    """Torque on the shaft of the contact force ``f_c = (fx, fy)`` (eq. 55); positive drives the shaft."""
    if par[P_LAW] == deadband.LAW_ID:
        return deadband.torque(q, c, s, fx, fy, par)
    return rub.torque(q, c, s, fx, fy, par)


@nb.njit(**KERNEL)
def contact_heat_cs(q, n, c, s, omega, fx, fy, par):
    """The heat rate of the station's contact force ``f_c = (fx, fy)``: its friction times the slip velocity."""
    if par[P_LAW] == deadband.LAW_ID:
        return deadband.heat(q, n, c, s, omega, fx, fy, par)
    return rub.heat(q, n, c, s, omega, fx, fy, par)


@nb.njit(**KERNEL)
def in_contact_cs(y, n, c, s, omega, par):
    """Whether the contact branch holds in state ``y`` at phase ``(c, s)`` (the sign of `switch_value`)."""
    if par[P_LAW] == deadband.LAW_ID:
        return deadband.in_contact(y, n, c, s, omega, par)
    return rub.in_contact(y, n, c, s, omega, par)


@nb.njit(**KERNEL)
def contact_jacobian_cs(q, n, c, s, omega, par, out):
    """Exact Jacobian of `contact_force_cs` with respect to the state into ``out[2, 2n]``; returns ``df/dOmega``."""
    if par[P_LAW] == deadband.LAW_ID:
        return deadband.jacobian(q, n, c, s, omega, par, out)
    return rub.jacobian(q, n, c, s, omega, par, out)


@nb.njit(**KERNEL)
def aft_contact(Y, n, cs, sn, omega, par, F, JF, dF):
    """Piecewise contact force at the samples ``Y[j]`` (phase ``cs[j], sn[j]``): ``F[j] = f_c`` where contact holds, else 0.

    ``JF[j]`` receives the state Jacobian and ``dF[j]`` the derivative with
    respect to ``Omega`` at fixed phase. Returns the number of samples in contact.
    """
    if par[P_LAW] == deadband.LAW_ID:
        return deadband.aft(Y, n, cs, sn, omega, par, F, JF, dF)
    return rub.aft(Y, n, cs, sn, omega, par, F, JF, dF)


# --------------------------------------------------------------------------
# at time t, along records, over stations
# --------------------------------------------------------------------------


@nb.njit(**KERNEL)
def contact_force(t, q, n, omega, par):
    """The contact force at time ``t`` (contact branch)."""
    c, s, w, _ = shaft_state(t, q, omega, par)
    return contact_force_cs(q, n, c, s, w, par)


@nb.njit(**KERNEL)
def contact_mask_cs(y, n, c, s, omega, stations):
    """The stations where the contact branch holds in state ``y`` (`in_contact_cs`), as the bits of an integer.

    Bit ``k`` is station ``k`` (row ``stations[k]``): the integrator and the
    right-hand side carry this one number as the branch of every station.
    """
    mask = 0
    for k in range(stations.shape[0]):
        if in_contact_cs(y, n, c, s, omega, stations[k]):
            mask |= 1 << k
    return mask


@nb.njit(**KERNEL)
def switch_width(n, stations):
    """The leading state components that the switching functions of all stations read (`switch_components`)."""
    width = 0
    for k in range(stations.shape[0]):
        width = max(width, switch_components(n, stations[k]))
    return width


@nb.njit(**KERNEL)
def switch_value(t, y, n, omega, par):
    """Contact switching function: contact holds where it is positive (docs/theory.md §4.5).

    ``|d|^2 - h^2``; where contact also ends at zero normal force
    (`no_pull_damped`), ``min(|d|^2 - h^2, f_n)``. Continuous, so its roots
    can be bracketed.
    """
    c, s, w, _ = shaft_state(t, y, omega, par)
    if par[P_LAW] == deadband.LAW_ID:
        return deadband.switch(y, n, c, s, w, par)
    return rub.switch(y, n, c, s, w, par)


@nb.njit(**KERNEL)
def switch_components(n, par):
    """How many leading components of the state ``[q, q']`` `switch_value` reads (``n`` degrees of freedom).

    The gap reads the positions of the station's two nodes (``q`` up to the
    highest of its indices); where the normal force ends contact
    (`no_pull_damped`) it also reads their velocities, which come after all
    ``n`` positions. The integrator interpolates only these when it locates a
    switch. A free shaft's phase and speed are the state's last two
    components, so then it reads the whole state.
    """
    if par[P_PROFILE] == PROFILE_FREE:
        return 2 * n + 2
    top = max(max(par[P_RX], par[P_RY]), max(par[P_SX], par[P_SY]))
    if no_pull_damped(par):
        return n + int(top) + 1
    return int(top) + 1


@nb.njit(**KERNEL)
def switch_slope(t, y, f, n, omega, par):
    """`switch_value` and its time derivative along ``y' = f``."""
    c, s, w, dw = shaft_state(t, y, omega, par)
    if par[P_PROFILE] == PROFILE_FREE:
        dw = f[f.shape[0] - 1]
    if par[P_LAW] == deadband.LAW_ID:
        return deadband.switch_slope(y, f, n, c, s, w, dw, par)
    return rub.switch_slope(y, f, n, c, s, w, dw, par)


@nb.njit(**KERNEL)
def switch_gradient_cs(y, n, c, s, omega, par, grad):
    """Gradient of the geometric switching function ``g = |d|^2 - h^2`` (docs/theory.md §4.5).

    Writes ``dg/dy`` into ``grad`` (length ``2 n``) and returns the explicit
    rate ``dg/dt`` at fixed state, that of the turning rotor offset, so that
    along ``y' = f`` the rate is ``grad . f`` plus the return value (the
    saltation matrices of `rubdyn.hb.stability`). `switch_slope` gives the same
    rate as ``2 d . d'``.
    """
    dx, dy = gap_cs(y, c, s, par)
    for i in range(grad.shape[0]):
        grad[i] = 0.0
    grad[int(par[P_RX])] = 2.0 * dx
    grad[int(par[P_RY])] = 2.0 * dy
    grad[int(par[P_SX])] = -2.0 * dx
    grad[int(par[P_SY])] = -2.0 * dy
    erx, ery = par[P_ERX], par[P_ERY]
    return 2.0 * omega * (dx * -(erx * s + ery * c) + dy * (erx * c - ery * s))


@nb.njit(**KERNEL_INLINE)
def gap_radius(t, y, g, omega, par):
    """``|d|`` at ``(t, y)`` given its switching value ``g``: read off ``g = |d|^2 - h^2`` unless `no_pull_damped`."""
    if no_pull_damped(par):
        dx, dy = gap(t, y, omega, par)
        return math.sqrt(dx * dx + dy * dy)
    return math.sqrt(max(g + par[P_H] * par[P_H], 0.0))


@nb.njit(**KERNEL)
def contact_series(time, states, omega, par, out):
    """Contact force along a recorded trajectory: ``out[k] = (fx, fy, f_n, in contact)``.

    The same law and branch test the integrator uses (`contact_force_cs`,
    `switch_value`), so reported forces and contact fractions are the model's.
    """
    n = free_dofs(states.shape[1], par)
    for k in range(time.shape[0]):
        y = states[k]
        if switch_value(time[k], y, n, omega, par) > 0.0:
            c, s, w, _ = shaft_state(time[k], y, omega, par)
            fx, fy = contact_force_cs(y, n, c, s, w, par)
            out[k, 0] = fx
            out[k, 1] = fy
            out[k, 2] = normal_force(y, n, c, s, w, par)
            out[k, 3] = 1.0
        else:
            for j in range(4):
                out[k, j] = 0.0


@nb.njit(**KERNEL)
def gap_series(time, states, omega, par, out):
    for k in range(time.shape[0]):
        out[k, 0], out[k, 1] = gap(time[k], states[k], omega, par)


# --------------------------------------------------------------------------
# a station's law parameters for the solvers and records (plain Python)
# --------------------------------------------------------------------------


def contact_damped(par) -> bool:
    """Whether the station's law has contact damping (its force jumps where contact begins or ends)."""
    return bool(law_of(par).damped(par))


def static_normal_force(par, gap: float) -> float:
    """The elastic normal force of the station's law at a gap ``|d|`` (no damping; zero where ``|d| <= h``)."""
    return law_of(par).static_normal_force(par, gap)


def friction_coefficient(par) -> float:
    """The friction coefficient of the station's law (0 for a frictionless law)."""
    return law_of(par).friction(par)


def friction_radius(par):
    """The rotor radius at which the station's friction acts; one per row for a stack of rows."""
    if par.ndim == 2:
        return np.array([law_of(row).radius(row) for row in par])
    return law_of(par).radius(par)
