"""Newton's method at fixed speed on the harmonic-balance residual, with a contact homotopy (docs/theory.md §8).

`newton` solves ``R(Q, Omega) = 0`` with the exact Jacobian; `solve` adds the
starts (linear response, a coarser basis first, the contact switched on
gradually) used by the one-point solve and the first point of a branch.
Both work on any problem with the methods of `NewtonProblem`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

LADDER_HARMONICS = 8  # one-point solves without a guess start with this many harmonics


class NewtonProblem(Protocol):
    """What `newton` and `solve` need of a problem (`rubdyn.hb.problem.HarmonicBalance` is one).

    ``evaluate`` gives ``(R, dR/dQ, dR/dOmega, n_contact)`` (flat residual,
    Jacobians or ``None`` without ``jacobian``); ``basis.harmonics`` is the
    harmonic count that `with_harmonics` and `resize` change.
    """

    basis: object

    @property
    def length_scale(self) -> float: ...

    def shape(self, Q: np.ndarray) -> np.ndarray: ...

    def evaluate(self, Q, omega: float, *, jacobian: bool = True, contact_scale: float = 1.0): ...

    def residual_scale(self, Q, omega: float) -> float: ...

    def linear_guess(self, omega: float) -> np.ndarray: ...

    def with_harmonics(self, harmonics: int, samples: int | None = None) -> NewtonProblem: ...

    def resize(self, Q: np.ndarray, harmonics: int) -> np.ndarray: ...


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of a Newton solve: solution, convergence flag, history (residuals relative to the term size)."""

    Q: np.ndarray
    converged: bool
    iterations: int
    residuals: tuple[float, ...]
    steps: tuple[float, ...]
    message: str


def newton(
    problem: NewtonProblem,
    Q0,
    omega: float,
    *,
    tol: float = 1e-10,
    max_iter: int = 30,
    line_search: bool = True,
    contact_scale: float = 1.0,
) -> NewtonResult:
    """Solve ``R(Q, Omega) = 0`` at fixed ``Omega`` by Newton's method with the exact Jacobian.

    Converged when the step is below ``tol`` relative to ``h + max |Q|`` or
    the residual below ``tol`` relative to the size of its terms. With
    ``line_search`` a full step that does not reduce ``|R|`` is halved (up to
    six times), which helps from a far guess; near the solution full steps
    are taken and convergence is quadratic.
    """
    Q = problem.shape(Q0).copy()
    h = problem.length_scale
    residuals: list[float] = []
    steps: list[float] = []
    R, J, _, _ = problem.evaluate(Q, omega, contact_scale=contact_scale)
    for it in range(max_iter + 1):
        scale = problem.residual_scale(Q, omega)
        rel = float(np.abs(R).max() / scale)
        residuals.append(rel)
        if not np.isfinite(rel):
            return NewtonResult(Q, False, it, tuple(residuals), tuple(steps), "non-finite residual")
        if rel < tol * 1e-2 or (steps and steps[-1] < tol):
            return NewtonResult(Q, True, it, tuple(residuals), tuple(steps), "converged")
        if it == max_iter:
            break
        try:
            dQ = np.linalg.solve(J, -R).reshape(Q.shape)
        except (np.linalg.LinAlgError, ValueError):
            return NewtonResult(Q, False, it, tuple(residuals), tuple(steps), "singular Jacobian")
        alpha = 1.0
        norm0 = float(np.linalg.norm(R))
        for _ in range(7 if line_search else 1):
            trial = Q + alpha * dQ
            R_t, J_t, _, _ = problem.evaluate(trial, omega, contact_scale=contact_scale)
            if not line_search or np.linalg.norm(R_t) < norm0 or alpha < 0.02:
                break
            alpha *= 0.5
        Q, R, J = trial, R_t, J_t
        steps.append(float(alpha * np.abs(dQ).max() / (h + np.abs(Q).max())))
    return NewtonResult(Q, False, max_iter, tuple(residuals), tuple(steps), f"no convergence in {max_iter} iterations")


def solve(
    problem: NewtonProblem,
    omega: float,
    guess=None,
    *,
    tol: float = 1e-10,
    max_iter: int = 30,
    homotopy: bool = True,
) -> tuple[NewtonResult, str]:
    """Periodic solution at ``omega`` from ``guess`` (default: the linear response).

    If Newton's method fails from the guess and ``homotopy`` is set, the
    contact force is switched on gradually (``contact_scale`` 0 -> 1, the
    linear solution at 0) with adaptive steps. Without a guess and with more
    than `LADDER_HARMONICS` harmonics the solution is found with that many
    first and then polished with all of them (far cheaper, same branch).
    Returns the result and how it was reached (``"guess"``, ``"linear"``,
    ``"homotopy"``, with ``" via N harmonics"`` after a ladder).
    """
    H = problem.basis.harmonics
    if guess is None and H > LADDER_HARMONICS:
        coarse = problem.with_harmonics(LADDER_HARMONICS)
        res_c, how_c = solve(coarse, omega, None, tol=tol, max_iter=max_iter, homotopy=homotopy)
        if res_c.converged:
            res = newton(problem, problem.resize(res_c.Q, H), omega, tol=tol, max_iter=max_iter)
            if res.converged:
                return res, f"{how_c} via {LADDER_HARMONICS} harmonics"
    start = problem.linear_guess(omega) if guess is None else problem.shape(guess)
    res = newton(problem, start, omega, tol=tol, max_iter=max_iter)
    how = "linear" if guess is None else "guess"
    if res.converged or not homotopy:
        return res, how
    Q = problem.linear_guess(omega)
    lam, step = 0.0, 0.1
    total = 0
    while lam < 1.0 and step > 1e-4:
        target = min(1.0, lam + step)
        trial = newton(problem, Q, omega, tol=tol, max_iter=12, line_search=False, contact_scale=target)
        total += trial.iterations
        if trial.converged:
            lam, Q = target, trial.Q
            step = min(0.5, step * (2.0 if trial.iterations <= 4 else 1.0))
        else:
            step *= 0.5
    if lam < 1.0:
        return NewtonResult(
            res.Q,
            False,
            res.iterations + total,
            res.residuals,
            res.steps,
            f"{res.message}; contact homotopy stalled at {lam:.3g} of the contact force",
        ), "homotopy"
    final = newton(problem, Q, omega, tol=tol, max_iter=max_iter)
    return final, "homotopy"
