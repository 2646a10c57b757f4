"""Compiled adaptive embedded Runge-Kutta integration of the rub model.

One stepping loop (`advance`) serves every tableau of `rubdyn.timeint.tableaux`
(Dormand-Prince 5(4), DOP853). The step-size controller (`pi_factor`) is
separate from the step. Output is by dense interpolation at a uniform grid
of instants, so the integrator never shortens its steps to hit samples.

Contact switches. The contact force of eq. 2 has a kink at ``|d| = h``, which
an RK error estimate does not see as such: it rejects steps until the kink is
resolved by brute force. Instead every step integrates one smooth branch of
eq. 2 (contact or free, extended smoothly across ``|d| = h``), and after an
accepted step the switching function (`rubdyn.model.contact.switch_value`: ``|d|^2 - h^2``,
and the normal force for ``no-pull`` contact damping) is checked for a sign
change, or for an excursion inside the step (a cubic Hermite test on ``g, g'``
at the ends, confirmed by the dense output). The first crossing is located on
the dense output (Illinois method), the state there becomes the new initial
value and the branch flips. The accuracy promised by the tolerance then holds
across switches, and no step is wasted on the kink. scipy's event location on
dense output is the model; it is written by hand here because it must run
inside the compiled loop.

How a run ended is a `rubdyn.timeint.status.Status`; a status other than
``OK`` stops the run with the state, time and statistics where it stopped.
The tableau, the tolerances and the step limit come as the named records
`Method` and `Control` (numba takes named tuples as arguments).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from rubdyn.model.contact import gap_radius, switch_components, switch_slope, switch_value
from rubdyn.model.jit import KERNEL, KERNEL_INLINE, WRAPPER
from rubdyn.model.parameters import P_SPEED_LIMIT  # noqa: F401  (imported from here by former users)
from rubdyn.model.shaft import speed_limit
from rubdyn.model.system import rhs, rhs_inlined
from rubdyn.timeint.status import BELOW_FRACTION, STATUS, Status  # noqa: F401  (STATUS: the former table here)

# Status codes as compile-time integer constants of the compiled loop.
OK = int(Status.OK)
RUNAWAY = int(Status.RUNAWAY)
STEP_COLLAPSE = int(Status.STEP_COLLAPSE)
MAX_STEPS = int(Status.MAX_STEPS)
NOT_FINITE = int(Status.NOT_FINITE)
SPEED_RANGE = int(Status.SPEED_RANGE)

# Statistics counters (int64 array) and run information (float64 array).
S_STEPS, S_REJECTED, S_RHS, S_EVENTS, S_REDONE, N_STATS = 0, 1, 2, 3, 4, 5
I_T_BELOW, I_T_STATUS, N_INFO = 0, 1, 2

# step-size control
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
STEPS_PER_PERIOD_MIN = 8.0  # the step never exceeds a period over this
FIRST_STEP_PERIODS = 0.01  # first step, in periods, when no previous step size is given
ERR_FLOOR = 1e-4  # the previous error of the PI rule is at least this (and starts at it)
E3_WEIGHT = 0.01  # DOP853's blended estimate err5^2 / sqrt(err5^2 + E3_WEIGHT err3^2) (Hairer's)
EPS = 2.220446049250313e-16
H_MIN_EPS = 16.0  # a step below H_MIN_EPS * EPS * max(|t|, 1) is a step-size collapse
# time tolerances (relative to max(1, |t|), or to the sample step for the last sample)
T_END_RTOL = 1e-14
T_SAMPLE_RTOL = 1e-12
T_LAST_SAMPLE_RTOL = 1e-9
# switch location
ILLINOIS_MAX_ITER = 100
ILLINOIS_XTOL = 1e-13  # root bracket width, in units of the step
HERMITE_PROBES = 8  # an excursion is probed at x = q / HERMITE_PROBES, q = 1 .. HERMITE_PROBES - 1
HERMITE_MARGIN = 0.1  # probe where the Hermite cubic falls below this share of the smaller end value
# Arguments of a compiled call that are Python literals (``1``, ``False``) compile the callee once more for
# the literal's type, beside the one for ``int64``/``bool``: these typed values share the one specialisation.
FIRST_STAGE = np.int64(1)  # the stage after K[0], where a step's stage loop starts
NO_EXTRAS = np.bool_(False)  # the interpolant's extra stages not evaluated yet


def run_counts(stats) -> dict[str, int]:
    """The counters of a run (``S_*``) as a result's attributes: steps, rejected steps, f-evaluations, switches."""
    return {
        "n_steps": int(stats[S_STEPS]),
        "n_rejected": int(stats[S_REJECTED]),
        "n_rhs": int(stats[S_RHS]),
        "n_events": int(stats[S_EVENTS]),
    }


class Method(NamedTuple):
    """An embedded RK tableau as the compiled loop takes it (`rubdyn.timeint.tableaux.Tableau`)."""

    a: np.ndarray
    c: np.ndarray
    e5: np.ndarray
    e3: np.ndarray
    use_e3: bool
    p: np.ndarray
    n_stages: int
    err_exponent: float
    pi_alpha: float
    pi_beta: float


class Control(NamedTuple):
    """Tolerances and limits of one run (``solver.*`` of the config)."""

    rtol: float
    atol: float
    runaway_amplitude: float
    max_steps: int


@nb.njit(**KERNEL)
def pi_factor(err, err_old, alpha, beta):
    """PI step-size factor ``SAFETY err^-alpha err_old^beta``, clipped (``beta = 0``: plain I control)."""
    if err == 0.0:
        return MAX_FACTOR
    fac = SAFETY * err ** (-alpha) * err_old**beta
    return min(MAX_FACTOR, max(MIN_FACTOR, fac))


@nb.njit(**KERNEL)
def _dense_weights(p, x, w):
    """``w_s = sum_j p[s, j] x^(j+1)``: stage weights of the interpolant at ``x``."""
    for s in range(p.shape[0]):
        acc = 0.0
        xp = 1.0
        for j in range(p.shape[1]):
            xp *= x
            acc += p[s, j] * xp
        w[s] = acc


@nb.njit(**KERNEL)
def _dense(y0, K, hstep, x, p, w, n_use, out):
    """Dense output ``y(t + x h)`` of the first ``n_use`` components."""
    _dense_weights(p, x, w)
    for i in range(n_use):
        out[i] = y0[i]
    for s in range(p.shape[0]):
        ws = hstep * w[s]
        if ws != 0.0:
            for i in range(n_use):
                out[i] += ws * K[s, i]


@nb.njit(**KERNEL)
def _g_dense(t, hstep, x, y0, K, p, w, n, omega, par, tmp):
    """`switch_value` on the dense output at ``t + x h`` (interpolating only the components it reads)."""
    _dense(y0, K, hstep, x, p, w, switch_components(n, par), tmp)
    return switch_value(t + x * hstep, tmp, n, omega, par)


@nb.njit(**KERNEL)
def _locate(t, hstep, xa, ga, xb, gb, y0, K, p, w, n, omega, par, tmp):
    """First root of ``g`` on ``[xa, xb]`` of the dense output (Illinois method)."""
    side = 0
    for _ in range(ILLINOIS_MAX_ITER):
        xc = (xa * gb - xb * ga) / (gb - ga)
        if not (xa < xc < xb):
            xc = 0.5 * (xa + xb)
        gc = _g_dense(t, hstep, xc, y0, K, p, w, n, omega, par, tmp)
        if (gc > 0.0) == (gb > 0.0):
            xb, gb = xc, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            xa, ga = xc, gc
            if side == 1:
                gb *= 0.5
            side = 1
        if xb - xa < ILLINOIS_XTOL:
            break
    return xb


@nb.njit(**KERNEL)
def _combine(y, hstep, A, s, K, out):
    """``out = y + h sum_j A[s, j] K_j`` over the nonzero coefficients of row ``s``."""
    m = y.shape[0]
    for i in range(m):
        out[i] = y[i]
    for j in range(s):
        a = hstep * A[s, j]
        if a != 0.0:
            for i in range(m):
                out[i] += a * K[j, i]


@nb.njit(**KERNEL)
def _stages(t, y, hstep, first, last, K, contact, omega, system, A, c, ytmp):
    """Evaluate stages ``first .. last-1`` into ``K`` (``K[0] = f(t, y)`` given)."""
    lin, cols, frc, cin, stations, speeds = system
    for s in range(first, last):
        _combine(y, hstep, A, s, K, ytmp)
        rhs_inlined(t + c[s] * hstep, ytmp, contact, omega, lin, cols, frc, cin, stations, speeds, K[s])


@nb.njit(**KERNEL)
def _dense_stages(t, y, hstep, n_stages, K, contact, omega, system, A, c, ytmp, stats):
    """The extra stages the interpolant needs beyond the step's own (DOP853's three; none for DOPRI5)."""
    n_dense = K.shape[0]
    if n_dense > n_stages + 1:
        _stages(t, y, hstep, n_stages + 1, n_dense, K, contact, omega, system, A, c, ytmp)
        stats[S_RHS] += n_dense - n_stages - 1


@nb.njit(**KERNEL)
def _first_sample(t, t_out0, dt_out, n_out):
    """Index of the first output instant ``t_out0 + k dt_out`` not before ``t``."""
    k = 0
    while k < n_out and t_out0 + k * dt_out < t - T_SAMPLE_RTOL * max(1.0, abs(t)):
        k += 1
    return k


@nb.njit(**KERNEL)
def _error_norm(y, ynew, K, hs, e5, e3, use_e3, n_stages, rtol, atol, err5, err3):
    """Scaled RMS error of the step (``atol + rtol max(|y|, |y_new|)``), DOP853's blended 5th/3rd-order estimate."""
    m = y.shape[0]
    for i in range(m):
        err5[i] = 0.0
        err3[i] = 0.0
    for j in range(n_stages + 1):
        a5 = e5[j]
        a3 = e3[j]
        if a5 != 0.0 or a3 != 0.0:
            for i in range(m):
                err5[i] += a5 * K[j, i]
                err3[i] += a3 * K[j, i]
    s5 = 0.0
    s3 = 0.0
    for i in range(m):
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        s5 += (err5[i] / sc) ** 2
        s3 += (err3[i] / sc) ** 2
    if use_e3:
        denom = s5 + E3_WEIGHT * s3
        return 0.0 if denom == 0.0 else hs * s5 / math.sqrt(denom * m)
    return hs * math.sqrt(s5 / m)


@nb.njit(**KERNEL_INLINE)
def _may_dip(on, g0, dg0, g1, dg1, hs):
    """Whether ``g`` heads for the other side at the step start and back at its end (no sign change); ``on``: the station's branch."""
    sgn = 1.0 if on else -1.0
    return dg0 * hs * sgn < 0.0 and dg1 * hs * sgn > 0.0


@nb.njit(**KERNEL)
def _excursion(
    t, hs, on, g0, dg0, g1, dg1, y, K, p, w, tmp, n, par, extras, contact, omega, system, A, c, n_stages, ytmp, stats
):
    """First crossing of an excursion of one station's ``g`` to the other side and back within the step: ``(x or -1, extras)``.

    A cubic Hermite interpolant of ``g, g'`` at the ends is probed at
    `HERMITE_PROBES` points; where it dips towards the other side the dense
    output confirms. ``on`` is the station's branch, ``par`` its row;
    ``extras``: the interpolant's extra stages (`_dense_stages`, evaluated on
    the branches ``contact``) are in ``K``. Called when `_may_dip`.
    """
    sgn = 1.0 if on else -1.0
    h0 = g0 * sgn
    h1 = g1 * sgn
    d0 = dg0 * hs * sgn
    d1 = dg1 * hs * sgn
    for q in range(1, HERMITE_PROBES):
        xq = q / HERMITE_PROBES
        x2 = xq * xq
        x3 = x2 * xq
        herm = (2 * x3 - 3 * x2 + 1) * h0 + (x3 - 2 * x2 + xq) * d0 + (-2 * x3 + 3 * x2) * h1 + (x3 - x2) * d1
        if herm < HERMITE_MARGIN * min(h0, h1):
            if not extras:
                _dense_stages(t, y, hs, n_stages, K, contact, omega, system, A, c, ytmp, stats)
                extras = True
            gq = _g_dense(t, hs, xq, y, K, p, w, n, omega, par, tmp)
            if gq * sgn < 0.0:
                return _locate(t, hs, 0.0, g0, xq, gq, y, K, p, w, n, omega, par, tmp), extras
    return -1.0, extras


@nb.njit(**KERNEL)
def _switch_all(t, y, f, n, omega, stations, g, dg):
    """`switch_slope` of every station: ``g[k], dg[k]``."""
    for k in range(stations.shape[0]):
        g[k], dg[k] = switch_slope(t, y, f, n, omega, stations[k])


@nb.njit(**KERNEL)
def _first_switch(t, hs, contact, g0, dg0, g1, dg1, y, K, p, w, tmp, n, omega, system, A, c, n_stages, ytmp, stats):
    """The earliest switch of any station inside the step: ``(x or -1, station, extras)``.

    Station ``k``'s branch is bit ``k`` of ``contact``; its switch is a sign
    change of ``g`` (located on the dense output) or an excursion and back
    (`_excursion`). ``x = 0``: a branch was already wrong at the step start.
    """
    stations = system.stations
    x_cross = -1.0
    k_cross = -1
    extras = NO_EXTRAS
    for k in range(stations.shape[0]):
        on = (contact >> k) & 1 == 1
        xk = -1.0
        if (g1[k] > 0.0) != on:
            if (g0[k] > 0.0) != on:
                xk = 0.0
            else:
                if not extras:
                    _dense_stages(t, y, hs, n_stages, K, contact, omega, system, A, c, ytmp, stats)
                    extras = True
                xk = _locate(t, hs, 0.0, g0[k], 1.0, g1[k], y, K, p, w, n, omega, stations[k], tmp)
        elif _may_dip(on, g0[k], dg0[k], g1[k], dg1[k], hs):
            xk, extras = _excursion(
                t,
                hs,
                on,
                g0[k],
                dg0[k],
                g1[k],
                dg1[k],
                y,
                K,
                p,
                w,
                tmp,
                n,
                stations[k],
                extras,
                contact,
                omega,
                system,
                A,
                c,
                n_stages,
                ytmp,
                stats,
            )
        if xk >= 0.0 and (x_cross < 0.0 or xk < x_cross):
            x_cross = xk
            k_cross = k
    return x_cross, k_cross, extras


@nb.njit(**KERNEL)
def _land(out, k_next, t_out0, dt_out, t_end, y):
    """At ``t_end``: the remaining output instants there (within rounding) are the state."""
    while k_next < out.shape[0] and t_out0 + k_next * dt_out <= t_end + T_LAST_SAMPLE_RTOL * dt_out:
        for i in range(y.shape[0]):
            out[k_next, i] = y[i]
        k_next += 1


@nb.njit(**KERNEL)
def _state_check(t, y, n, g0, omega, stations, runaway, info):
    """`NOT_FINITE`, `RUNAWAY` (amplitude or a station's ``|d|`` beyond ``runaway``), `SPEED_RANGE` or `OK` after a step.

    ``n`` degrees of freedom; a free shaft's phase and speed (after ``[q, q']``) are checked for finiteness, and
    its speed against the limit of the model's validity range (``P_SPEED_LIMIT``, if > 0). Notes the times.
    """
    finite = True
    amp = 0.0
    for i in range(n):
        if not math.isfinite(y[i]) or not math.isfinite(y[n + i]):
            finite = False
        amp = max(amp, abs(y[i]))
    for i in range(2 * n, y.shape[0]):
        if not math.isfinite(y[i]):
            finite = False
    if not finite:
        info[I_T_STATUS] = t
        return NOT_FINITE
    if y.shape[0] > 2 * n and stations.shape[0] > 0:
        limit = speed_limit(stations[0])
        if limit > 0.0 and y[2 * n + 1] > limit:
            info[I_T_STATUS] = t
            return SPEED_RANGE
    for k in range(stations.shape[0]):
        amp = max(amp, gap_radius(t, y, g0[k], omega, stations[k]))
    if amp < BELOW_FRACTION * runaway:
        info[I_T_BELOW] = t
    if amp > runaway:
        info[I_T_STATUS] = t
        return RUNAWAY
    return OK


@nb.njit(**KERNEL)
def _next_step(hs, fac, h_max, switched, contact, h_branch):
    """The next step size; after a switch, the last good one of the new branch (free or some contact: each keeps its own scale)."""
    h_next = min(hs * fac, h_max)
    now = 1 if contact != 0 else 0
    if not switched:
        hstep = h_next
    else:
        h_branch[1 - now] = h_next
        hstep = h_branch[now] if h_branch[now] > 0.0 else h_next
    h_branch[now] = hstep
    return hstep


@nb.njit(**WRAPPER)
def advance(t, y, contact, hstep, t_end, t_out0, dt_out, out, omega, system, method, control, stats, info):
    """Integrate from ``t`` to ``t_end`` (landing on it), writing ``out[k] = y(t_out0 + k dt_out)``.

    ``system`` is the model (`rubdyn.model.system.SystemArrays`: ``lin, cols, frc, cin, stations, speeds``),
    ``method`` a `Method`, ``control`` a `Control`; ``stats`` (``S_*``) and
    ``info`` (``I_*``) collect the counters and the times of note.
    ``y`` is updated in place. Returns ``(status, t, contact, h_next)``.
    Samples before ``t`` are not written; ``out`` may have zero rows.

    Allocates the work arrays and runs the stepping loop `_integrate`, which
    like every helper here is a `rubdyn.model.jit.KERNEL` (no reference
    counting). The records are unpacked once there, and the helpers take
    plain arrays and numbers; the sample loop and the sign-change test stay in
    the loop body (as inlined helpers they cost some 5-10 % of a run).
    """
    m = y.shape[0]
    n_dense = method.p.shape[0]
    K = np.zeros((n_dense, m))  # stage derivatives; K[0] = f(t, y), K[n_stages] = f(t + h, y_new) (FSAL)
    work = np.empty((5, m))  # a stage's argument, the new state, a dense-output state, the two error sums
    w = np.empty(n_dense)  # the interpolant's stage weights
    h_branch = np.array([-1.0, -1.0])  # last good step size on each branch (`_next_step`)
    switches = np.empty((4, system.stations.shape[0]))  # every station's g, g' at the step's start and end
    return _integrate(
        t,
        y,
        contact,
        hstep,
        t_end,
        t_out0,
        dt_out,
        out,
        omega,
        system,
        method,
        control,
        stats,
        info,
        K,
        work,
        w,
        h_branch,
        switches,
    )


@nb.njit(**KERNEL)
def _integrate(
    t,
    y,
    contact,
    hstep,
    t_end,
    t_out0,
    dt_out,
    out,
    omega,
    system,
    method,
    control,
    stats,
    info,
    K,
    work,
    w,
    h_branch,
    switches,
):
    """The stepping loop of `advance`, in the work arrays it allocates: ``K`` the stages, ``work`` five states, ``w`` the interpolant's weights."""
    lin, cols, frc, cin, stations, speeds = system
    g0, dg0, g1, dg1 = switches[0], switches[1], switches[2], switches[3]
    A, c, e5, e3, p = method.a, method.c, method.e5, method.e3, method.p
    n_stages, use_e3 = method.n_stages, method.use_e3
    rtol, atol = control.rtol, control.atol
    m = y.shape[0]
    n = cols.shape[0]  # degrees of freedom: the state is [q, q'], or [q, q', phi, Omega] with a free shaft
    ytmp, ynew, tmp, err5, err3 = work[0], work[1], work[2], work[3], work[4]
    n_out = out.shape[0]
    k_next = _first_sample(t, t_out0, dt_out, n_out)
    period = 2.0 * math.pi / omega
    h_max = period / STEPS_PER_PERIOD_MIN
    if hstep <= 0.0:
        hstep = FIRST_STEP_PERIODS * period
    hstep = min(hstep, h_max)
    rhs(t, y, contact, omega, lin, cols, frc, cin, stations, speeds, K[0])
    stats[S_RHS] += 1
    err_old = ERR_FLOOR
    rejected_last = False
    _switch_all(t, y, K[0], n, omega, stations, g0, dg0)
    while True:
        remaining = t_end - t
        if remaining <= T_END_RTOL * max(1.0, abs(t_end)):
            _land(out, k_next, t_out0, dt_out, t_end, y)
            return OK, t_end, contact, hstep
        if stats[S_STEPS] + stats[S_REJECTED] >= control.max_steps:
            info[I_T_STATUS] = t
            return MAX_STEPS, t, contact, hstep
        if hstep < H_MIN_EPS * EPS * max(abs(t), 1.0):
            info[I_T_STATUS] = t
            return STEP_COLLAPSE, t, contact, hstep
        last = hstep >= remaining
        hs = remaining if last else hstep
        # the step: stages, new state, FSAL stage, error
        _stages(t, y, hs, FIRST_STAGE, n_stages, K, contact, omega, system, A, c, ytmp)
        _combine(y, hs, A, n_stages, K, ynew)
        rhs(t + hs, ynew, contact, omega, lin, cols, frc, cin, stations, speeds, K[n_stages])
        stats[S_RHS] += n_stages
        err = _error_norm(y, ynew, K, hs, e5, e3, use_e3, n_stages, rtol, atol, err5, err3)
        if not math.isfinite(err):
            stats[S_REJECTED] += 1
            hstep = hs * MIN_FACTOR
            rejected_last = True
            continue
        if err > 1.0:
            stats[S_REJECTED] += 1
            fac = pi_factor(err, err_old, method.err_exponent, 0.0)
            hstep = hs * min(1.0, fac)
            rejected_last = True
            continue
        # accepted
        fac = pi_factor(err, err_old, method.pi_alpha, method.pi_beta)
        if rejected_last:
            fac = min(fac, 1.0)
        rejected_last = False
        err_old = max(err, ERR_FLOOR)
        _switch_all(t + hs, ynew, K[n_stages], n, omega, stations, g1, dg1)
        # a switch of a station's branch inside the step: a sign change of its g, or an excursion and back
        x_cross, k_cross, extras = _first_switch(
            t, hs, contact, g0, dg0, g1, dg1, y, K, p, w, tmp, n, omega, system, A, c, n_stages, ytmp, stats
        )
        if x_cross == 0.0:
            # the branch was already wrong at the step start (round-off at a switch): flip, redo
            contact ^= 1 << k_cross
            stats[S_REDONE] += 1
            stats[S_EVENTS] += 1
            rhs(t, y, contact, omega, lin, cols, frc, cin, stations, speeds, K[0])
            stats[S_RHS] += 1
            continue
        stats[S_STEPS] += 1
        t_new = t + (1.0 if x_cross < 0.0 else x_cross) * hs
        # samples inside the step
        while k_next < n_out:
            tk = t_out0 + k_next * dt_out
            if tk > t_new + T_SAMPLE_RTOL * max(1.0, abs(t_new)) or (x_cross >= 0.0 and tk > t_new):
                break
            if not extras:
                _dense_stages(t, y, hs, n_stages, K, contact, omega, system, A, c, ytmp, stats)
                extras = True
            xk = min(1.0, max(0.0, (tk - t) / hs))
            _dense(y, K, hs, xk, p, w, m, tmp)
            for i in range(m):
                out[k_next, i] = tmp[i]
            k_next += 1
        if x_cross >= 0.0:
            # stop at the switch, flip the branch
            _dense(y, K, hs, x_cross, p, w, m, tmp)
            for i in range(m):
                y[i] = tmp[i]
            t = t_new
            contact ^= 1 << k_cross
            stats[S_EVENTS] += 1
            rhs(t, y, contact, omega, lin, cols, frc, cin, stations, speeds, K[0])
            stats[S_RHS] += 1
            _switch_all(t, y, K[0], n, omega, stations, g0, dg0)
        else:
            for i in range(m):
                y[i] = ynew[i]
                K[0, i] = K[n_stages, i]
            if last:
                t = t_end
                _switch_all(t, y, K[0], n, omega, stations, g0, dg0)
            else:
                # the step's end is the next step's start: its switching values are already known
                t = t + hs
                for k in range(g0.shape[0]):
                    g0[k] = g1[k]
                    dg0[k] = dg1[k]
        status = _state_check(t, y, n, g0, omega, stations, control.runaway_amplitude, info)
        if status != OK:
            return status, t, contact, hstep
        hstep = _next_step(hs, fac, h_max, x_cross >= 0.0, contact, h_branch)
