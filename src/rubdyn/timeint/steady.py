"""Transient removal by the stroboscopic map, then a recorded steady window.

The stroboscopic map samples the state at excitation phase 0 (``t = k T``,
``T = 2 pi/Omega``). A periodic response of period ``m T`` is a fixed point of
the ``m``-th iterate. Successive differences of the iterates only bound the
distance to the fixed point when they shrink fast; the `coupled` wing mode
contracts by only ~1 % a period (docs/theory.md §6), so the distance is
estimated by geometric extrapolation, ``D / (1 - rho)``, with ``rho`` the
measured contraction of the differences per iterate. The transient runs at
least ``transient_periods`` and is extended in blocks until that estimate is
below ``steady_tol`` (relative to the state's size), the estimate stops
improving (``STAGNATION_BLOCKS`` blocks without a 10 % gain, or
``DIVERGENT_BLOCKS`` blocks whose differences do not shrink at all: a
quasi-periodic or chaotic response), or ``max_transient_periods`` is
reached; the result says which. While the estimate converges slowly, the
transient is shortened by minimal polynomial extrapolation of the
stroboscopic iterates (`extrapolate_fixed_point`): the integration restarts
from the extrapolated fixed point when that lies within the geometric
estimate of the distance. Every verdict is still made on integrated
iterates, never on an extrapolated one.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np
from numba.core import types

from rubdyn.model.contact import contact_mask_cs
from rubdyn.timeint.integrate import I_T_BELOW, I_T_STATUS, N_INFO, N_STATS, OK, advance

MAX_PERIOD_MULTIPLE = 6
LAG_BLOCKS = 6
STROBE_WINDOW = 2 * LAG_BLOCKS * MAX_PERIOD_MULTIPLE + 1
BLOCK_PERIODS = 50
STAGNATION_BLOCKS = 3
DIVERGENT_BLOCKS = 2  # blocks whose differences do not shrink at all: not periodic
MPE_ORDER = 5  # iterates per extrapolation (handles two complex modes)
MAX_JUMPS = 8
MPE_MAX_RESIDUAL = 1e-2  # extrapolate only sequences already within 1 % of their limit
NOISE_FLOOR = 10.0  # stroboscopic differences below NOISE_FLOOR * rtol are integration noise
MULTIPLE_SLACK = 10.0  # the period multiple is the smallest whose differences are within this factor of the least
STAGNATION_GAIN = 0.9  # a block improves the estimate when it brings it below this share of the best so far
JUMP_SLACK = 3.0  # an extrapolated fixed point is taken within this factor of the geometric distance estimate
MPE_MIN_WEIGHT = 1e-12  # MPE weights summing to less than this (in modulus) are degenerate
TINY = 1e-300  # floor of a state's size, so that a zero state scales to zero differences

#: LAPACK's least-squares solver ``dgelsd`` through numba's own wrapper (a workspace query, then the solve),
#: the call ``np.linalg.lstsq`` makes: called directly, it compiles in a fraction of the time
#: ``np.linalg.lstsq`` takes (its checks, copies and messages for every layout), to the same numbers
GELSD = types.ExternalFunction(
    "numba_ez_gelsd",
    types.intc(
        types.char,  # kind
        types.intp,  # rows m
        types.intp,  # columns n
        types.intp,  # right-hand sides
        types.CPointer(types.float64),  # the matrix, column-major, overwritten
        types.intp,  # its leading dimension
        types.CPointer(types.float64),  # the right-hand side, overwritten by the solution
        types.intp,  # its leading dimension (>= max(m, n))
        types.CPointer(types.float64),  # the singular values
        types.float64,  # rcond (< 0: machine precision)
        types.CPointer(types.intc),  # the effective rank
    ),
)
GELSD_DOUBLE = ord("d")  # the kind of a float64 system
GELSD_RCOND = -1.0  # np.linalg.lstsq's default

# Layout of the per-point result vector (float64: the status code and counts are stored as floats).
R_STATUS, R_T, R_CONTACT, R_TRANSIENT, R_RESIDUAL, R_PERIOD, R_T_BELOW, R_T_STATUS = range(8)
N_RESULT = 8


class Steady(NamedTuple):
    """Transient and window settings of `run_point` (``solver.*`` of the config)."""

    n_transient: int  # periods the transient runs at least
    n_transient_max: int  # ... and at most
    steady_tol: float
    n_record: int  # periods recorded after the transient
    samples: int  # samples per period of the record
    proj: np.ndarray  # maps a state to what must settle (`rubdyn.model.system.System.steady_projection`)


#: the one specialisation of `strobe_residual` (C-contiguous points, an integer count, a float floor): given
#: up front, so that a literal count in a compiled caller is converted instead of compiled once more
STROBE_RESIDUAL_SIGNATURE = (nb.float64[:, ::1], nb.int64, nb.float64)


@nb.njit(STROBE_RESIDUAL_SIGNATURE, cache=True)
def strobe_residual(points, count, floor):
    """Period multiple ``m`` (1..6) of the stroboscopic sequence and its distance to steady.

    ``points[:count]`` are successive stroboscopic states, oldest first. ``m``
    is the smallest multiple whose recent ``m``-step differences are within a
    factor 10 of the least over all multiples (a period-2 orbit has large
    1-step and tiny 2-step differences). The estimate is the relative distance
    to the ``m``-periodic fixed point by geometric extrapolation; differences
    below ``floor`` (relative: the integrator's own accuracy) count as
    converged whatever their trend, since a neutral mode (an undamped wing)
    drifts at that level forever. ``(0, inf)`` if there are too few points.
    """
    width = points.shape[1]
    scale = TINY
    for i in range(width):
        scale = max(scale, abs(points[count - 1, i]))
    n_diff = 2 * LAG_BLOCKS
    recent = np.full(MAX_PERIOD_MULTIPLE + 1, math.inf)
    older = np.full(MAX_PERIOD_MULTIPLE + 1, math.inf)
    least = math.inf
    for m in range(1, MAX_PERIOD_MULTIPLE + 1):
        if count < n_diff * m + 1:
            break
        rec = 0.0
        old = 0.0
        for j in range(n_diff):
            a = count - 1 - j * m
            b = a - m
            diff = 0.0
            for i in range(width):
                diff = max(diff, abs(points[a, i] - points[b, i]))
            if j < LAG_BLOCKS:
                rec = max(rec, diff)
            else:
                old = max(old, diff)
        recent[m] = rec
        older[m] = old
        least = min(least, rec)
    if least == math.inf:
        return 0, math.inf
    m = 1
    while recent[m] > MULTIPLE_SLACK * least + floor * scale:
        m += 1
    rec, old = recent[m], older[m]
    if rec <= floor * scale:
        return m, rec / scale
    if old > 0.0 and rec < old:
        rho = (rec / old) ** (1.0 / LAG_BLOCKS)
        return m, rec / (1.0 - rho) / scale
    return m, math.inf


@nb.njit(cache=True)
def _project(proj, y, out):
    for r in range(proj.shape[0]):
        acc = 0.0
        for i in range(proj.shape[1]):
            acc += proj[r, i] * y[i]
        out[r] = acc


@nb.njit(cache=True)
def extrapolate_fixed_point(points, last, m, k, out):
    """Minimal polynomial extrapolation (MPE) of the fixed point of an ``m``-periodic map.

    Uses the iterates ``x_j = points[last - (k - j) m]``, ``j = 0..k``: with
    ``u_j = x_{j+1} - x_j``, it solves ``min |sum_{j<k-1} c_j u_j + u_{k-1}|``
    (least squares), sets ``c_{k-1} = 1`` and returns
    ``sum_j c_j x_j / sum_j c_j`` in ``out``. For a sequence converging like a
    few (possibly complex) geometric modes, as the lightly damped wing mode
    makes it, this is the limit up to the faster modes. ``False`` if the
    differences are rank deficient or the weights degenerate.
    """
    width = points.shape[1]
    first = last - k * m
    n_c = k - 1
    if first < 0 or n_c < 1:
        return False
    U = np.empty((n_c, width))  # the differences by columns: row j is column j of the least-squares matrix
    c = np.empty(max(width, n_c))  # the right-hand side, then the solution in its first n_c entries
    for i in range(width):
        for j in range(n_c):
            U[j, i] = points[first + (j + 1) * m, i] - points[first + j * m, i]
        c[i] = -(points[first + k * m, i] - points[first + n_c * m, i])
    for i in range(width):
        for j in range(n_c):
            if not math.isfinite(U[j, i]):
                raise np.linalg.LinAlgError("Array must not contain infs or NaNs.")
        if not math.isfinite(c[i]):
            raise np.linalg.LinAlgError("Array must not contain infs or NaNs.")
    singular = np.empty(min(width, n_c))
    rank = np.empty(1, dtype=np.intc)
    info = GELSD(
        GELSD_DOUBLE, width, n_c, 1, U.ctypes, width, c.ctypes, c.shape[0], singular.ctypes, GELSD_RCOND, rank.ctypes
    )
    if info != 0:
        raise ValueError("Internal algorithm failed to converge.")
    if rank[0] < n_c:
        return False
    total = 1.0
    for j in range(n_c):
        total += c[j]
    if abs(total) < MPE_MIN_WEIGHT or not math.isfinite(total):
        return False
    for i in range(width):
        acc = points[first + n_c * m, i]
        for j in range(n_c):
            acc += c[j] * points[first + j * m, i]
        out[i] = acc / total
    return True


@nb.njit(cache=True, nogil=True)
def run_point(omega, y0, system, method, control, steady, record, result, stats):
    """One speed: transient until steady (see module doc), then ``n_record`` periods sampled.

    ``system``, ``method``, ``control`` as in `rubdyn.timeint.integrate.advance`;
    ``steady`` a `Steady`.
    ``record`` (``n_record * samples`` rows) receives the window, ``y0`` the
    final state; ``result`` the layout ``R_*``; ``stats`` the counters.
    """
    stations = system.stations
    rtol = control.rtol
    n_transient = steady.n_transient
    n_transient_max = steady.n_transient_max
    steady_tol = steady.steady_tol
    n_record = steady.n_record
    samples = steady.samples
    proj = steady.proj
    m = y0.shape[0]
    width = proj.shape[0]
    period = 2.0 * math.pi / omega
    info = np.zeros(N_INFO)
    strobe = np.empty((STROBE_WINDOW, width))
    _project(proj, y0, strobe[0])
    count = 1
    t = 0.0
    hstep = -1.0
    status = OK
    done = 0
    contact = contact_mask_cs(y0, m // 2, 1.0, 0.0, omega, stations)
    block = np.empty((BLOCK_PERIODS + 1, m))
    best_m = 0
    resid = math.inf
    stagnant = 0
    divergent = 0
    last_resid = math.inf
    jumps = 0
    guess = np.empty(m)
    limit = max(n_transient, n_transient_max)
    while done < limit:
        n_block = min(BLOCK_PERIODS, limit - done)
        if done < n_transient:
            n_block = min(n_block, n_transient - done)
        t_end = (done + n_block) * period
        status, t, contact, hstep = advance(
            t,
            y0,
            contact,
            hstep,
            t_end,
            done * period,
            period,
            block[: n_block + 1],
            omega,
            system,
            method,
            control,
            stats,
            info,
        )
        if status != OK:
            break
        done += n_block
        # push the block's strobe points (the first one is the previous end)
        for k in range(1, n_block + 1):
            if count < STROBE_WINDOW:
                dst = count
                count += 1
            else:
                for r in range(STROBE_WINDOW - 1):
                    for i in range(width):
                        strobe[r, i] = strobe[r + 1, i]
                dst = STROBE_WINDOW - 1
            _project(proj, block[k], strobe[dst])
        if done < n_transient:
            continue
        best_m, resid = strobe_residual(strobe, count, NOISE_FLOOR * rtol)
        if resid < steady_tol:
            break
        if (
            resid < MPE_MAX_RESIDUAL
            and best_m > 0
            and jumps < MAX_JUMPS
            and n_block >= MPE_ORDER * best_m
            and extrapolate_fixed_point(block, n_block, best_m, MPE_ORDER, guess)
        ):
            # accept the extrapolated fixed point if it lies where the geometric estimate says
            size = TINY
            jump = 0.0
            for i in range(m):
                size = max(size, abs(y0[i]))
                jump = max(jump, abs(guess[i] - y0[i]))
            if jump <= JUMP_SLACK * resid * size:
                for i in range(m):
                    y0[i] = guess[i]
                _project(proj, y0, strobe[0])
                count = 1
                contact = contact_mask_cs(y0, m // 2, 1.0, 0.0, omega, stations)
                jumps += 1
                last_resid = math.inf
                stagnant = 0
                continue
        if resid == math.inf and count == STROBE_WINDOW:
            divergent += 1
            if divergent >= DIVERGENT_BLOCKS:
                break
        else:
            divergent = 0
        if resid < STAGNATION_GAIN * last_resid:
            stagnant = 0
            last_resid = resid
        else:
            stagnant += 1
            if stagnant >= STAGNATION_BLOCKS:
                break
    result[R_TRANSIENT] = done
    result[R_RESIDUAL] = resid
    result[R_PERIOD] = best_m
    if status == OK and n_record > 0:
        t0 = done * period
        status, t, contact, hstep = advance(
            t,
            y0,
            contact,
            hstep,
            t0 + n_record * period,
            t0,
            period / samples,
            record,
            omega,
            system,
            method,
            control,
            stats,
            info,
        )
    result[R_STATUS] = status
    result[R_T] = t
    result[R_CONTACT] = 1.0 if contact else 0.0
    result[R_T_BELOW] = info[I_T_BELOW]
    result[R_T_STATUS] = info[I_T_STATUS]


@nb.njit(cache=True, parallel=True)
def run_batch(omegas, y0s, system, method, control, steady, records, results, stats):
    """`run_point` for many independent speeds in parallel (one thread per point)."""
    for k in nb.prange(omegas.shape[0]):
        run_point(omegas[k], y0s[k], system, method, control, steady, records[k], results[k], stats[k])


def new_stats(n_points: int | None = None) -> np.ndarray:
    shape = (N_STATS,) if n_points is None else (n_points, N_STATS)
    return np.zeros(shape, dtype=np.int64)


def window_verdict(
    cfg, proj: np.ndarray, record: np.ndarray, y_final: np.ndarray, result: np.ndarray
) -> tuple[int, float, bool]:
    """Period multiple, residual and verdict of a recorded window (its phase-0 points and the end state).

    ``proj`` maps a state to the part that must settle, as in `run_point`.

    Falls back to the transient's last estimate when the window is too short
    for one. ``converged`` requires a successful run and a residual below
    ``solver.steady_tol``.
    """
    s = cfg.solver
    valid = int(result[R_STATUS]) == OK
    m, resid = 0, math.inf
    if valid:
        strobe = np.ascontiguousarray(np.vstack([record[:: s.samples_per_period], y_final[None, :]]) @ proj.T)
        m, resid = strobe_residual(strobe, strobe.shape[0], NOISE_FLOOR * s.rtol)
    if m == 0:
        m, resid = int(result[R_PERIOD]), float(result[R_RESIDUAL])
    return int(m), float(resid), bool(valid and resid < s.steady_tol)
