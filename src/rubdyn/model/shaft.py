"""The shaft's phase, speed and acceleration at time ``t``: constant speed or a ramp profile (docs/theory.md §11)."""

import math

import numba as nb

from rubdyn.model.parameters import (
    P_NODES,
    P_PROFILE,
    P_RATE,
    P_T1,
    P_W0,
    P_W1,
    PROFILE_CONSTANT,
    PROFILE_EXPONENTIAL,
    PROFILE_LINEAR,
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
