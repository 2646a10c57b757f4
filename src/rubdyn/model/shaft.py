"""The shaft's phase, speed and acceleration: constant speed, a ramp profile (docs/theory.md §11), or free (§16).

Each compiled function here takes the model's speed profile ``profile``
(`rubdyn.model.system.System.profile`, laid out by `rubdyn.model.parameters`),
held once by the model, not by a station's row. A free shaft
(``PROFILE_FREE``) carries its phase and speed as the last two components of
the state; its acceleration is the torque balance of
`rubdyn.model.system.rhs`, and this module gives the torques that do not
depend on the lateral motion (`free_torque`) and the blade release
(`release_fraction`).
"""

import dataclasses
import math

import numba as nb
import numpy as np

from rubdyn.model.parameters import (
    N_DRAG,
    N_PROFILE,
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
    """A speed profile (`rubdyn.model.system.System.profile`): ``entries`` by their ``P_*`` index, then ``tables``."""
    block = np.zeros(N_PROFILE)
    for index, value in entries.items():
        block[index] = value
    return np.concatenate([block, *tables]) if tables else block


def constant_profile() -> np.ndarray:
    """The profile of a shaft at the constant speed each run is given (``PROFILE_CONSTANT``), a model's default."""
    return profile_block({P_PROFILE: PROFILE_CONSTANT})


def with_speed_profile(system, profile: np.ndarray):
    """The `rubdyn.model.system.System` ``system`` with the speed profile ``profile`` (`profile_block`), its stations unchanged."""
    return dataclasses.replace(system, profile=np.ascontiguousarray(profile, dtype=float))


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
def shaft_motion(t, omega, profile):
    """``(phi, Omega, Omega')`` at time ``t``: the shaft's phase, speed and acceleration.

    At constant speed (the default, ``profile[P_PROFILE] = PROFILE_CONSTANT``)
    ``phi = omega t``. A ramp (`rubdyn.analysis.ramp`) sets the model's ``profile``:
    linear ``Omega = W0 + rate t`` until ``T1``, then ``W1``; exponential
    decay ``Omega = W1 + (W0 - W1) exp(-t/tau)`` (``tau`` in ``P_RATE``); or a
    table of nodes ``(t_k, Omega_k, phi_k)``, linear in between. The phase
    ``phi = int Omega dt`` is exact in every case.
    """
    kind = profile[P_PROFILE]
    if kind == PROFILE_CONSTANT:
        return omega * t, omega, 0.0
    w0, w1 = profile[P_W0], profile[P_W1]
    if kind == PROFILE_LINEAR:
        rate, t1 = profile[P_RATE], profile[P_T1]
        if t < t1:
            phi = w0 * t + 0.5 * rate * t * t
            w, dw = w0 + rate * t, rate
        else:
            phi = w0 * t1 + 0.5 * rate * t1 * t1 + w1 * (t - t1)
            w, dw = w1, 0.0
    elif kind == PROFILE_EXPONENTIAL:
        tau = profile[P_RATE]
        decay = math.exp(-t / tau)
        phi = w1 * t + (w0 - w1) * tau * (1.0 - decay)
        w, dw = w1 + (w0 - w1) * decay, -(w0 - w1) * decay / tau
    else:
        m = int(profile[P_NODES])
        t_at = P_NODES + 1
        w_at = t_at + m
        p_at = w_at + m
        if t <= profile[t_at]:
            phi = profile[p_at] + profile[w_at] * (t - profile[t_at])
            w, dw = profile[w_at], 0.0
        elif t >= profile[t_at + m - 1]:
            phi = profile[p_at + m - 1] + profile[w_at + m - 1] * (t - profile[t_at + m - 1])
            w, dw = profile[w_at + m - 1], 0.0
        else:
            lo = table_interval(profile, t_at, m, t)
            tau = t - profile[t_at + lo]
            dw = (profile[w_at + lo + 1] - profile[w_at + lo]) / (profile[t_at + lo + 1] - profile[t_at + lo])
            w = profile[w_at + lo] + dw * tau
            phi = profile[p_at + lo] + profile[w_at + lo] * tau + 0.5 * dw * tau * tau
    return phi, w, dw


@nb.njit(cache=True)
def speed_at(t, omega, profile):
    """``(cos phi, sin phi, Omega, Omega')`` at time ``t`` (`shaft_motion`)."""
    phi, w, dw = shaft_motion(t, omega, profile)
    return math.cos(phi), math.sin(phi), w, dw


@nb.njit(cache=True)
def shaft_state(t, y, omega, profile):
    """``(cos phi, sin phi, Omega, Omega')`` in state ``y`` at time ``t``: `speed_at`, or read off a free shaft's state.

    A free shaft's ``phi, Omega`` are ``y[-2], y[-1]``; its ``Omega'`` is not a
    function of the state alone (it is the torque balance, eq. 53) and is
    returned as zero here: the callers that need it take it from ``y'``.
    """
    if profile[P_PROFILE] == PROFILE_FREE:
        m = y.shape[0]
        return math.cos(y[m - 2]), math.sin(y[m - 2]), y[m - 1], 0.0
    return speed_at(t, omega, profile)


@nb.njit(cache=True)
def free_dofs(m, profile):
    """The number ``n`` of degrees of freedom in a state of length ``m`` (``[q, q']``, or ``[q, q', phi, Omega]`` when free)."""
    if profile[P_PROFILE] == PROFILE_FREE:
        return (m - 2) // 2
    return m // 2


@nb.njit(cache=True)
def free_torque(w, profile):
    """Driving minus resisting torque at speed ``w`` (eq. 52): the table, linear in between and beyond its ends, minus the drag.

    The table is the windmilling torque of the fan as the air drives it; its
    slope is extrapolated beyond the ends (a windmilling torque keeps falling
    past the free-windmilling speed, where it becomes a drag). The drag law is
    ``d_0 + d_1 Omega + d_2 Omega^2`` (bearing friction, oil churning, windage).
    """
    m = int(profile[P_NODES])
    w_at = P_NODES + 1
    t_at = w_at + m
    d_at = t_at + m
    # a torque table has two rows at least (`rubdyn.config.event.check_torque_table`)
    lo = table_interval(profile, w_at, m, w)
    w0, w1 = profile[w_at + lo], profile[w_at + lo + 1]
    drive = profile[t_at + lo] + (profile[t_at + lo + 1] - profile[t_at + lo]) * (w - w0) / (w1 - w0)
    drag = 0.0
    for k in range(N_DRAG - 1, -1, -1):
        drag = drag * w + profile[d_at + k]
    return drive - drag


@nb.njit(cache=True, inline="always")
def speed_limit(profile):
    """A free shaft's highest speed of the model's validity range (0: none; docs/theory.md §16)."""
    return profile[P_SPEED_LIMIT]


@nb.njit(cache=True)
def release_fraction(t, profile):
    """How much of the blade-off unbalance has replaced the residual one at time ``t`` (eq. 50): 0 before the release, then 1."""
    t0, dur = profile[P_RELEASE], profile[P_RELEASE_DURATION]
    if t < t0:
        return 0.0
    if dur <= 0.0 or t >= t0 + dur:
        return 1.0
    return (t - t0) / dur
