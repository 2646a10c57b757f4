"""An independent largest Lyapunov exponent: scipy's `solve_ivp` on the plain-numpy equations.

Two trajectories of `oracles.reference.reference_rhs`, integrated by
``solve_ivp`` (DOP853, tight tolerances, no event location: the kink of the
contact force is resolved by step rejection), renormalised to ``d0`` every
forcing period, from a random starting direction. The exponent is the plain
mean of the log-growths (not rubdyn's least-squares slope), with the standard
error of ten block means. Nothing in the package calls it.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from oracles.reference import reference_rhs

BLOCKS = 10


def oracle_exponent(
    cfg, speed: float, state: np.ndarray, periods: int = 60, d0: float = 1e-4, rtol: float = 1e-10, seed: int = 1
) -> tuple[float, float]:
    """``(lambda, standard error)`` over ``periods`` forcing periods from ``state`` at ``t = 0``.

    ``state`` is taken at excitation phase 0 (a stroboscopic point), so the
    integration may start at ``t = 0``.
    """
    f = reference_rhs(cfg, speed)
    period = 2 * math.pi / speed
    rng = np.random.default_rng(seed)
    pert = rng.normal(size=state.size)
    pert *= d0 / np.linalg.norm(pert)
    a = np.array(state, dtype=float)
    logs = np.empty(periods)
    for k in range(periods):
        span = (k * period, (k + 1) * period)
        ya = solve_ivp(f, span, a, method="DOP853", rtol=rtol, atol=rtol * 1e-2).y[:, -1]
        yb = solve_ivp(f, span, a + pert, method="DOP853", rtol=rtol, atol=rtol * 1e-2).y[:, -1]
        dist = np.linalg.norm(yb - ya)
        logs[k] = math.log(dist / d0)
        pert = (yb - ya) * (d0 / dist)
        a = ya
    per_block = periods // BLOCKS
    means = logs[: per_block * BLOCKS].reshape(BLOCKS, per_block).mean(axis=1) / period
    return float(logs.mean() / period), float(means.std(ddof=1) / math.sqrt(BLOCKS))
