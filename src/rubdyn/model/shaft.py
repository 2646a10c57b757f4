"""The shaft's phase, speed and acceleration: constant speed, a ramp profile (docs/theory.md §11), or free (§16).

A free shaft (``PROFILE_FREE``) carries its phase and speed as the last two
components of the state; its acceleration is the torque balance of
`rubdyn.model.system.rhs`, and this module gives the torques that do not
depend on the lateral motion (`free_torque`) and the blade release
(`release_fraction`).
"""

import math

import numba as nb
import numpy as np

from rubdyn.model.parameters import (
    N_DRAG,
    N_PAR,
    P_NODES,
    P_PROFILE,
    P_RATE,
    P_RELEASE,
    P_RELEASE_DURATION,
    P_SPEED_LIMIT,
    P_T1,
    P_W0,
    P_W1,
    PROFILE_CONSTANT,
    PROFILE_EXPONENTIAL,
    PROFILE_FREE,
    PROFILE_LINEAR,
)


def profile_block(entries: dict[int, float], *tables: np.ndarray) -> np.ndarray:
    """A speed profile as the block of a station row from ``P_PROFILE`` on: ``entries`` by their ``P_*`` index, then ``tables``."""
    block = np.zeros(N_PAR - P_PROFILE)
    for index, value in entries.items():
        block[index - P_PROFILE] = value
    return np.concatenate([block, *tables]) if tables else block


def with_profile(stations: np.ndarray, block: np.ndarray) -> np.ndarray:
    """The station rows ``stations`` with their speed profile replaced by ``block`` (`profile_block`)."""
    return np.hstack([stations[:, :P_PROFILE], np.tile(block, (stations.shape[0], 1))])


def profile_row(block: np.ndarray) -> np.ndarray:
    """A row with the speed profile ``block`` and no station (what `free_torque` and `shaft_motion` read)."""
    return np.concatenate([np.zeros(P_PROFILE), block])


@nb.njit(cache=True)
def table_interval(par, at, m, x):
    """The interval ``k`` (``0 .. m - 2``) of the ``m`` increasing nodes ``par[at:at + m]`` that holds ``x``, or the end one.

    Bisection: ``par[at + k] <= x < par[at + k + 1]`` inside the table; below
    it the first interval, above it the last.
    """
    if x <= par[at]:
        return 0
    if x >= par[at + m - 1]:
        return m - 2
    lo, hi = 0, m - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if par[at + mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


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
            lo = table_interval(par, t_at, m, t)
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
def shaft_state(t, y, omega, par):
    """``(cos phi, sin phi, Omega, Omega')`` in state ``y`` at time ``t``: `speed_at`, or read off a free shaft's state.

    A free shaft's ``phi, Omega`` are ``y[-2], y[-1]``; its ``Omega'`` is not a
    function of the state alone (it is the torque balance, eq. 53) and is
    returned as zero here: the callers that need it take it from ``y'``.
    """
    if par[P_PROFILE] == PROFILE_FREE:
        m = y.shape[0]
        return math.cos(y[m - 2]), math.sin(y[m - 2]), y[m - 1], 0.0
    return speed_at(t, omega, par)


@nb.njit(cache=True)
def free_dofs(m, par):
    """The number ``n`` of degrees of freedom in a state of length ``m`` (``[q, q']``, or ``[q, q', phi, Omega]`` when free)."""
    if par[P_PROFILE] == PROFILE_FREE:
        return (m - 2) // 2
    return m // 2


@nb.njit(cache=True)
def free_torque(w, par):
    """Driving minus resisting torque at speed ``w`` (eq. 52): the table, linear in between and beyond its ends, minus the drag.

    The table is the windmilling torque of the fan as the air drives it; its
    slope is extrapolated beyond the ends (a windmilling torque keeps falling
    past the free-windmilling speed, where it becomes a drag). The drag law is
    ``d_0 + d_1 Omega + d_2 Omega^2`` (bearing friction, oil churning, windage).
    """
    m = int(par[P_NODES])
    w_at = P_NODES + 1
    t_at = w_at + m
    d_at = t_at + m
    # a torque table has two rows at least (`rubdyn.config.event.check_torque_table`)
    lo = table_interval(par, w_at, m, w)
    w0, w1 = par[w_at + lo], par[w_at + lo + 1]
    drive = par[t_at + lo] + (par[t_at + lo + 1] - par[t_at + lo]) * (w - w0) / (w1 - w0)
    drag = 0.0
    for k in range(N_DRAG - 1, -1, -1):
        drag = drag * w + par[d_at + k]
    return drive - drag


@nb.njit(cache=True, inline="always")
def speed_limit(par):
    """A free shaft's highest speed of the model's validity range (0: none; docs/theory.md §16)."""
    return par[P_SPEED_LIMIT]


@nb.njit(cache=True)
def release_fraction(t, par):
    """How much of the blade-off unbalance has replaced the residual one at time ``t`` (eq. 50): 0 before the release, then 1."""
    t0, dur = par[P_RELEASE], par[P_RELEASE_DURATION]
    if t < t0:
        return 0.0
    if dur <= 0.0 or t >= t0 + dur:
        return 1.0
    return (t - t0) / dur
