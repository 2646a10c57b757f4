"""Newton's method on the bordered system of continuation, and the oriented tangent (docs/theory.md §10).

`correct` solves ``[R(z); e(z)] = 0`` from a predicted point, ``e`` the
corrector's equation (`rubdyn.hb.strategies`); the tangent of the branch is
the null vector of ``dR/dz`` with the orientation ``sign det [J; t^T]`` kept
(`oriented_tangent`), which survives folds and sharp bends, and
`corner_tangent` gives the way on where the grazing onset of a contact arc
bends the branch by more than any step can resolve.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from rubdyn.hb.strategies import BranchProblem


def residual_first(problem: BranchProblem, z: np.ndarray) -> tuple[np.ndarray, Callable[[], np.ndarray]]:
    """``R`` at ``z`` and a function giving ``dR/dz`` there, computed on the first call only.

    A problem with a ``residual_first`` method (`SpeedProblem`) defers the
    Jacobian until it is asked for (a rejected Newton step never needs it);
    others evaluate both at once.
    """
    lazy = getattr(problem, "residual_first", None)
    if lazy is None:
        R, J = problem.evaluate(z)
        return R, lambda: J
    R, make = lazy(z)
    done: list[np.ndarray] = []

    def jacobian() -> np.ndarray:
        if not done:
            done.append(make())
        return done[0]

    return R, jacobian


def bordered(jacobian: np.ndarray, row: np.ndarray) -> np.ndarray:
    """``[J; row^T]``: in the spare last row of the array ``J`` is a view of, if it has one (`SpeedProblem`), else a copy.

    The result is only read (and copied by the solvers) before the next call
    borders the same ``J`` again.
    """
    base = jacobian.base
    m = jacobian.shape[0]
    if (
        isinstance(base, np.ndarray)
        and base.shape == (m + 1, jacobian.shape[1])
        and base.flags.c_contiguous
        and jacobian.__array_interface__["data"][0] == base.__array_interface__["data"][0]
    ):
        base[m] = row
        return base
    return np.vstack([jacobian, row])


@dataclass(frozen=True)
class Correction:
    """Corrector outcome; ``jacobian`` is ``dR/dz`` at the last iterate (for the tangent; ``None`` after most failures)."""

    z: np.ndarray
    converged: bool
    iterations: int
    residuals: tuple[float, ...]
    jacobian: np.ndarray | None
    message: str


def correct(
    problem: BranchProblem,
    z_pred: np.ndarray,
    tangent: np.ndarray,
    corrector,
    *,
    tol: float = 1e-10,
    max_iter: int = 12,
) -> Correction:
    """Newton's method on ``[R(z); corrector equation] = 0`` from ``z_pred``.

    Converged when a full step is below ``sqrt(tol)`` relative to ``1 + |z|``
    and leaves a relative residual below ``tol``, or the relative residual
    is below ``tol * 1e-2``. A step that does not
    reduce ``|R|^2 + e^2`` is halved (up to four times): near a grazing contact
    the residual bends sharply and full steps can overshoot. Fails on a
    non-finite residual, a singular system, a failed line search, a residual
    that has not halved in three iterations, or after ``max_iter`` iterations
    (the step rule then shortens the step).
    """
    z = z_pred.copy()
    history: list[float] = []
    step_tol = math.sqrt(tol)
    R, jacobian = residual_first(problem, z)
    value, row = corrector.equation(z, z_pred, tangent)
    for it in range(max_iter + 1):
        rel = problem.residual_norm(z, R)
        history.append(rel)
        if not math.isfinite(rel):
            return Correction(z, False, it, tuple(history), None, "non-finite residual")
        if rel < tol * 1e-2 and it > 0 and abs(value) < tol:
            return Correction(z, True, it, tuple(history), jacobian(), "converged")
        if it == max_iter:
            break
        if it >= 3 and rel > 0.5 * history[-4]:
            return Correction(z, False, it, tuple(history), None, "stagnating")
        Jz = jacobian()
        rhs = -np.append(R, value)
        try:
            dz = np.linalg.solve(bordered(Jz, row), rhs)
        except (np.linalg.LinAlgError, ValueError):
            return Correction(z, False, it, tuple(history), Jz, "singular corrector system")
        merit = float(R @ R + value * value)
        small = np.abs(dz).max() < step_tol * (1.0 + np.abs(z).max())
        trial = z + dz
        R_t, jac_t = residual_first(problem, trial)
        v_t, row_t = corrector.equation(trial, z_pred, tangent)
        if not small and not float(R_t @ R_t + v_t * v_t) <= (1.0 - 1e-4) * merit:
            alpha = 1.0
            for _ in range(4):
                alpha *= 0.5
                trial = z + alpha * dz
                R_t, jac_t = residual_first(problem, trial)
                v_t, row_t = corrector.equation(trial, z_pred, tangent)
                if float(R_t @ R_t + v_t * v_t) <= (1.0 - 1e-4 * alpha) * merit:
                    break
            else:
                return Correction(z, False, it, tuple(history), Jz, "line search failed")
        z, R, jacobian, value, row = trial, R_t, jac_t, v_t, row_t
        if small:
            rel = problem.residual_norm(z, R)
            if rel < tol:
                history.append(rel)
                return Correction(z, True, it + 1, tuple(history), jacobian(), "converged")
    return Correction(z, False, max_iter, tuple(history), None, f"no convergence in {max_iter} iterations")


def tangent_of(jacobian: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """Unit null vector of ``dR/dz``, oriented along ``previous`` (``t . previous > 0``).

    A branch point (the determinant of the bordered matrix changes sign) is
    passed straight through.
    """
    t, _ = _null_vector(jacobian, previous)
    return t


def _null_vector(jacobian: np.ndarray, border: np.ndarray) -> tuple[np.ndarray, float]:
    """Unit null vector ``x / |x|`` from ``[J; border^T] x = e_last`` (so ``x . border > 0``), and ``det`` sign."""
    system = bordered(jacobian, border)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
        lu, piv = scipy.linalg.lu_factor(system, check_finite=False)
    rhs = np.zeros(system.shape[0])
    rhs[-1] = 1.0
    x = scipy.linalg.lu_solve((lu, piv), rhs, check_finite=False)
    norm = np.linalg.norm(x)
    if not (np.isfinite(norm) and norm > 0.0):
        raise np.linalg.LinAlgError("singular bordered Jacobian")
    swaps = np.count_nonzero(piv != np.arange(piv.size))
    sign = float(np.prod(np.sign(np.diag(lu)))) * (-1.0) ** swaps
    return x / norm, sign


def orientation(jacobian: np.ndarray, tangent: np.ndarray) -> float:
    """Sign of ``det [J; t^T]`` (``t`` a unit null vector of ``J``): the orientation of the branch at a point."""
    return _null_vector(jacobian, tangent)[1]


def oriented_tangent(jacobian: np.ndarray, previous: np.ndarray, sign: float) -> np.ndarray:
    """Unit null vector of ``J`` with the branch orientation: ``sign det [J; t^T] = sign``.

    The orientation is invariant along a branch, through folds and across
    the bends of a piecewise-smooth residual (as in piecewise-linear
    continuation), where the usual rule ``t . t_prev > 0`` fails as soon as
    the tangent turns by more than 90 degrees within a step, which a fold
    right at the grazing onset of a contact arc does. (Only at a branch point
    does the determinant change sign; the branch then stops there with a
    step-collapse report.) ``previous`` only borders the system.
    """
    x, det_sign = _null_vector(jacobian, previous)
    return x * (sign * det_sign)


def corner_tangent(jacobian_after: np.ndarray, tangent: np.ndarray, sign: float) -> np.ndarray:
    """Direction of the branch beyond a sharp bend.

    Where a contact arc appears (or, with ``quadrature="uniform"``, a time
    sample crosses ``|d| = h``) the branch can bend by more than the step
    rule allows however small the step, possibly by more than 90 degrees (a
    fold at the bend), so that no point ahead of the pseudo-arclength
    hyperplane exists. As in piecewise-linear continuation the branch goes on
    along the null vector of the Jacobian beyond the bend whose orientation
    ``sign det [J; t^T]`` equals the one before it (``sign``).
    """
    # the null vector itself borders the system: bordering with ``tangent`` is singular at a 90 degree bend
    v = np.linalg.svd(jacobian_after)[2][-1]
    _, det_sign = _null_vector(jacobian_after, v)
    return v * (sign * det_sign)
