"""The largest Lyapunov exponent of a recorded steady window (docs/theory.md §7.1).

Two trajectories, renormalised every forcing period (Benettin's method): the
recorded window is the reference trajectory, and a companion starts at
distance ``d0`` from it at the beginning of each period, is integrated by the
same compiled integrator (`rubdyn.timeint.integrate.advance`, with its own
contact switches located exactly), and its distance to the reference at the
end of the period is logged and scaled back to ``d0`` along the direction it
grew in. The mean of the logged growth rates is the largest exponent; the
spread of block means gives its uncertainty.

Why two trajectories and not the variational equations: the contact force
has a kink at every switch, where a tangent vector needs a saltation matrix;
a companion trajectory goes through its own switch and so carries the
saltation with it, with nothing to write twice. The price is a separation
that must stay well above the integration error and well below the size of
the attractor (`SEPARATION`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from rubdyn.config.limits import LYAPUNOV_MIN_PERIODS
from rubdyn.model.contact import contact_mask_cs
from rubdyn.model.jit import WRAPPER
from rubdyn.timeint.args import control_args, method_args
from rubdyn.timeint.integrate import N_INFO, N_STATS, OK, advance

SEPARATION = 1e-4  # companion distance d0, relative to the largest state norm of the window
ALIGN_SHARE = 0.1  # share of the window's periods left out while the companion aligns with the fastest direction
BLOCKS = 10  # block means for the uncertainty
DEFAULT_PERIODS = 200  # the averaging window when ``solver.lyapunov_periods`` is not set
TINY = 1e-300
LYAPUNOV_NAMES = {  # output variables and their long names (units: 1/time, i.e. omega_r)
    "lyapunov": "largest Lyapunov exponent (NaN: not computed)",
    "lyapunov_spread": "uncertainty of the largest Lyapunov exponent (standard error of block means)",
}
# the starting direction: every component non-zero and of different weight, so it has a part along every mode
START_DIRECTION_STEP = 0.6180339887498949  # golden-ratio fractions 1 + (k * step mod 1)


@nb.njit(cache=True, nogil=True)
def _unit_start(direction):
    """The fixed starting direction of the companion (unit length)."""
    total = 0.0
    for i in range(direction.shape[0]):
        direction[i] = 1.0 + (i * START_DIRECTION_STEP) % 1.0
        total += direction[i] * direction[i]
    for i in range(direction.shape[0]):
        direction[i] /= math.sqrt(total)


@nb.njit(**WRAPPER, nogil=True)
def _one_period(t, period, y, contact, hstep, omega, system, method, control):
    """``y`` integrated in place over ``[t, t + period]``; returns ``(status, contact, next step)``."""
    stats = np.zeros(N_STATS, dtype=np.int64)
    info = np.zeros(N_INFO)
    no_samples = np.empty((0, y.shape[0]))
    status, _, contact, hstep = advance(
        t, y, contact, hstep, t + period, t, period, no_samples, omega, system, method, control, stats, info
    )
    return status, contact, hstep


@nb.njit(cache=True, nogil=True)
def growth_logs(omega, t0, record, samples, y_end, separation, system, method, control, logs, section):
    """Log-growth ``ln(|delta_{k+1}| / d0)`` of a companion over each of ``logs.size`` periods.

    ``record`` holds the reference trajectory at ``t0 + j T/samples``
    (``T = 2 pi/omega``) and ``y_end`` its state at the end of the record;
    beyond the record the reference is integrated on from a copy of
    ``y_end`` (``y_end`` itself is not changed). ``section[k]`` receives the
    reference state at the start of period ``k`` (the stroboscopic section
    of the window). ``d0`` is ``separation`` times the largest state norm of
    the record. Returns ``(status, periods done)``: a run that does not end
    ``OK`` (companion or reference) stops the exponent there.
    """
    m = y_end.shape[0]
    n = m // 2
    period = 2.0 * math.pi / omega
    n_record = record.shape[0] // samples
    n_periods = logs.shape[0]
    size = TINY
    for j in range(record.shape[0]):
        norm = 0.0
        for i in range(m):
            norm += record[j, i] * record[j, i]
        size = max(size, math.sqrt(norm))
    d0 = separation * size
    direction = np.empty(m)
    _unit_start(direction)
    companion = np.empty(m)
    reference = np.empty(m)  # the reference at the start of the current period
    target = np.empty(m)  # ... and at its end
    for i in range(m):
        reference[i] = record[0, i] if n_record > 0 else y_end[i]
    h_companion = -1.0
    h_reference = -1.0
    contact_reference = 0
    for k in range(n_periods):
        t = t0 + k * period
        c, s = math.cos(omega * t), math.sin(omega * t)
        for i in range(m):
            section[k, i] = reference[i]
            companion[i] = reference[i] + d0 * direction[i]
        if k + 1 < n_record:
            for i in range(m):
                target[i] = record[(k + 1) * samples, i]
        elif k + 1 == n_record:
            for i in range(m):
                target[i] = y_end[i]
        else:
            for i in range(m):
                target[i] = reference[i]
            if k == n_record:
                contact_reference = contact_mask_cs(target, n, c, s, omega, system.stations)
            status, contact_reference, h_reference = _one_period(
                t, period, target, contact_reference, h_reference, omega, system, method, control
            )
            if status != OK:
                return status, k
        contact = contact_mask_cs(companion, n, c, s, omega, system.stations)
        status, _, h_companion = _one_period(t, period, companion, contact, h_companion, omega, system, method, control)
        if status != OK:
            return status, k
        dist = 0.0
        for i in range(m):
            direction[i] = companion[i] - target[i]
            dist += direction[i] * direction[i]
        dist = math.sqrt(dist)
        if not dist > 0.0:
            # the companion fell onto the reference (contraction beyond resolution): start again
            logs[k] = math.log(TINY)
            _unit_start(direction)
        else:
            logs[k] = math.log(dist / d0)
            for i in range(m):
                direction[i] /= dist
        for i in range(m):
            reference[i] = target[i]
    return OK, n_periods


def exponent(logs: np.ndarray, period: float, blocks: int = BLOCKS) -> tuple[float, float]:
    """Largest exponent and its uncertainty from the log-growths of successive periods, 1/time.

    The exponent is the least-squares slope of the accumulated log-growth
    against time (docs/theory.md §7.1): on a periodic orbit whose leading
    Floquet multipliers are a complex pair, the growth of single periods
    oscillates, and the slope cancels that oscillation far better than the
    plain mean does (an error falling like ``1/N^2`` instead of ``1/N``
    over ``N`` periods). The uncertainty is the standard error of
    ``blocks`` block means of the growth rate. The first `ALIGN_SHARE` of
    the periods is left out: the companion starts along a fixed direction
    and needs a few periods to turn into the fastest-growing one. NaN when
    fewer than two periods per block remain.
    """
    logs = np.asarray(logs, dtype=float)
    skip = max(1, int(round(ALIGN_SHARE * logs.size)))
    used = logs[skip:]
    per_block = used.size // blocks
    if per_block < 2 or not np.isfinite(used).all():
        return math.nan, math.nan
    time = np.arange(1, used.size + 1) * period
    grown = np.cumsum(used)
    dt = time - time.mean()
    slope = float(np.dot(dt, grown - grown.mean()) / np.dot(dt, dt))
    tail = used[used.size - per_block * blocks :]
    means = tail.reshape(blocks, per_block).mean(axis=1) / period
    return slope, float(means.std(ddof=1) / math.sqrt(blocks))


def window_periods(cfg, transient_periods: int) -> int:
    """The averaging window of a point whose transient took ``transient_periods``.

    ``solver.lyapunov_periods`` if set; else `DEFAULT_PERIODS`, shortened so
    that the exponent costs at most as much as the point: a window of ``W``
    periods beyond a record of ``R`` integrates ``W`` companion periods and
    ``W - R`` reference periods, against ``transient + R`` for the point, so
    ``W <= (transient + 2 R) / 2`` (never below the schema's least window).
    """
    s = cfg.solver
    if s.lyapunov_periods is not None:
        return s.lyapunov_periods
    record = s.record_periods
    budget = record if DEFAULT_PERIODS <= record else (transient_periods + 2 * record) // 2
    return max(LYAPUNOV_MIN_PERIODS, min(DEFAULT_PERIODS, budget))


class Exponent(NamedTuple):
    """The largest Lyapunov exponent of a window, its uncertainty and the window's section."""

    value: float  # 1/time (normalised: units of omega_r)
    spread: float  # standard error of the block means, same units
    section: np.ndarray  # the reference state at the start of each period of the averaging window
    periods: int  # the averaging window


def wanted(cfg, ok: bool, converged: bool) -> bool:
    """Whether ``solver.lyapunov`` asks for the exponent of a window (``ok``: the run ended well)."""
    mode = cfg.solver.lyapunov
    return ok and (mode == "all" or (mode == "auto" and not converged))


def window_exponent(cfg, system, omega: float, t0: float, record: np.ndarray, y_end: np.ndarray) -> Exponent:
    """Largest Lyapunov exponent of the steady window ``record`` (starting at ``t0``) of a run of ``cfg``.

    Averages over `window_periods` forcing periods, the recorded
    window first and, if that is longer, the reference integrated on from
    ``y_end`` (docs/theory.md §7.1).
    """
    s = cfg.solver
    n_periods = window_periods(cfg, int(round(t0 * omega / (2.0 * math.pi))))
    logs = np.full(n_periods, np.nan)
    section = np.full((n_periods, y_end.shape[0]), np.nan)
    status, done = growth_logs(
        omega,
        t0,
        np.ascontiguousarray(record),
        s.samples_per_period,
        np.ascontiguousarray(y_end, dtype=float),
        SEPARATION,
        system.arrays,
        method_args(s.method),
        control_args(cfg),
        logs,
        section,
    )
    if status != OK:
        return Exponent(math.nan, math.nan, section[:done], n_periods)  # a failed companion: no exponent
    value, spread = exponent(logs, 2.0 * math.pi / omega)
    return Exponent(value, spread, section, n_periods)
