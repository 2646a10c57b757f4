"""Pseudo-arclength continuation of harmonic-balance solutions in the speed (docs/theory.md §10).

The pieces are small and separate, in the manner of pyHarm:

- a *problem* maps the unknowns ``z = [Q / q_scale, Omega]`` to the residual
  ``R(z)`` and its Jacobian ``dR/dz`` (``m x (m + 1)``): `SpeedProblem`
  wraps `rubdyn.hb.problem.HarmonicBalance` (lengths in units of the clearance);
- a *predictor* gives the direction of the next step: `TangentPredictor`
  (the unit tangent, the default) or `SecantPredictor` (the last chord);
- a *corrector* is the extra equation closing the system and its gradient:
  `ArcLengthCorrector` (``d . (z - z_pred) = 0``, the pseudo-arclength
  hyperplane normal to the predictor direction ``d``) or
  `FixedSpeedCorrector` (``Omega = Omega_pred``, to land on the end of the
  range); `correct` runs Newton's method on the bordered system;
- a *step-size rule* adapts the arc-length step: `IterationStepRule`
  (grow when the corrector needs few iterations, shrink on failure or when
  the tangent turns too much over a step, accept a sharp bend at a tiny
  step);
- *stop criteria* end the branch: `SpeedWindow` (left the range: land on its
  end), `MaxPoints`, `AmplitudeLimit` (runaway); a step below ``ds_min``
  ends it too. Every stop has a reason and a place.

The tangent is the null vector of ``dR/dz`` with the branch orientation
``sign det [J; t^T]`` kept (`oriented_tangent`), which survives folds and
sharp bends; where the grazing onset of a contact arc bends the branch by
more than any step can resolve, `corner_tangent` gives the way on. Folds are
sign changes of the tangent's speed component.

`follow` is the loop; `continuation` runs it on the HB problem of a config,
then adds orbit measures, stability and bifurcations (`branch_dataset`) and
returns the branch Dataset; `add_harmonic_check` re-solves a branch with
twice the harmonics.
"""

from __future__ import annotations

import math
import time as _time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import scipy.linalg
import xarray as xr

from rubdyn import model
from rubdyn.config import units
from rubdyn.config.checks import check_speed
from rubdyn.config.schema import Config
from rubdyn.errors import ConfigError, shown
from rubdyn.hb import problem as _hb
from rubdyn.hb import stability as _stab
from rubdyn.io import provenance
from rubdyn.model.handle import Model, config_and_system
from rubdyn.post import stations as _stations

# --------------------------------------------------------------------------
# problem
# --------------------------------------------------------------------------


class BranchProblem(Protocol):
    def evaluate(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(R, dR/dz)`` at ``z``; the last entry of ``z`` is the continuation parameter."""

    def residual(self, z: np.ndarray) -> np.ndarray:
        """``R`` alone (cheaper: no Jacobian)."""

    def residual_norm(self, z: np.ndarray, R: np.ndarray) -> float:
        """Size of ``R`` relative to the size of its terms."""


RESIDUAL_SCALES_KEPT = 4  # residuals whose term size `SpeedProblem` remembers


@dataclass(frozen=True)
class SpeedProblem:
    """HB in the scaled unknowns ``z = [Q.ravel() / q_scale, Omega]`` (lengths in units of the clearance)."""

    hb: _hb.HarmonicBalance
    q_scale: float
    _scales: list = field(default_factory=list, repr=False, compare=False)  # (R, its term size) of the last evaluations

    def coefficients(self, z: np.ndarray) -> np.ndarray:
        return self.hb.shape(z[:-1] * self.q_scale)

    def pack(self, Q: np.ndarray, omega: float) -> np.ndarray:
        return np.append(np.ravel(Q) / self.q_scale, omega)

    def evaluate(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        R, jacobian = self.residual_first(z)
        return R, jacobian()

    def residual_first(self, z: np.ndarray) -> tuple[np.ndarray, Callable[[], np.ndarray]]:
        """``R`` at ``z``, and ``dR/dz`` on demand (assembled without evaluating the contact force again).

        ``dR/dz`` is the first ``m`` rows of an ``(m + 1) x (m + 1)`` array,
        so that `bordered` adds a row to it without a copy.
        """
        ev = self.hb.evaluation(z[:-1] * self.q_scale, z[-1])
        self._scales.append((ev.R, ev.scale))
        del self._scales[:-RESIDUAL_SCALES_KEPT]

        def jacobian() -> np.ndarray:
            m = ev.R.size
            out = np.empty((m + 1, m + 1))
            ev.jacobians(self.q_scale, out=out[:m])
            return out[:m]

        return ev.R, jacobian

    def residual(self, z: np.ndarray) -> np.ndarray:
        return self.hb.evaluate(z[:-1] * self.q_scale, z[-1], jacobian=False)[0]

    def residual_norm(self, z: np.ndarray, R: np.ndarray) -> float:
        scale = None
        for known, value in self._scales:  # a residual of `residual_first` comes with its scale
            if known is R:
                scale = value
        if scale is None:
            scale = self.hb.residual_scale(z[:-1] * self.q_scale, z[-1])
        return float(np.abs(R).max() / scale)


# --------------------------------------------------------------------------
# predictors
# --------------------------------------------------------------------------


class TangentPredictor:
    """Along the unit tangent at the last point."""

    name = "tangent"

    def direction(self, points: list[np.ndarray], tangent: np.ndarray) -> np.ndarray:
        return tangent


class SecantPredictor:
    """Along the last chord ``(z_k - z_{k-1})/|z_k - z_{k-1}|`` (the tangent for the first step).

    The classical alternative: it needs no tangent, but lags one step behind
    a sharp bend (the grazing onset of a contact arc), where it costs extra
    rejected steps.
    """

    name = "secant"

    def direction(self, points: list[np.ndarray], tangent: np.ndarray) -> np.ndarray:
        if len(points) < 2:
            return tangent
        chord = points[-1] - points[-2]
        norm = np.linalg.norm(chord)
        return chord / norm if norm > 0 else tangent


PREDICTORS = {"tangent": TangentPredictor, "secant": SecantPredictor}


# --------------------------------------------------------------------------
# correctors
# --------------------------------------------------------------------------


class ArcLengthCorrector:
    """Pseudo-arclength: the corrected point lies on the hyperplane through the prediction normal to its direction."""

    name = "pseudo-arclength"

    def equation(self, z: np.ndarray, z_pred: np.ndarray, tangent: np.ndarray) -> tuple[float, np.ndarray]:
        return float(tangent @ (z - z_pred)), tangent


class FixedSpeedCorrector:
    """Natural parameter: the speed is held at the predicted value."""

    name = "fixed-speed"

    def equation(self, z: np.ndarray, z_pred: np.ndarray, tangent: np.ndarray) -> tuple[float, np.ndarray]:
        row = np.zeros_like(z)
        row[-1] = 1.0
        return float(z[-1] - z_pred[-1]), row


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


# --------------------------------------------------------------------------
# step size
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class IterationStepRule:
    """Arc-length step from the corrector's effort: ``ds * target / iterations``, bounded.

    Grows by at most ``max_growth`` after an easy step, shrinks by ``shrink``
    after a failure, and by more when the tangent turned by more than
    ``max_angle_deg`` over the step. A turn of up to ``corner_deg`` is
    accepted once the step is below ``corner_ds``: the grazing onset of a
    contact arc bends the branch like a square root, over an arc length that
    can be far below any practical step (and with ``quadrature="uniform"`` the
    residual has a true corner wherever a time sample crosses ``|d| = h``).
    Sharper bends are left to `corner_tangent`.
    """

    ds_min: float = 1e-6
    ds_max: float = 0.05
    target_iterations: int = 4
    max_growth: float = 3.0
    shrink: float = 0.5
    max_angle_deg: float = 30.0
    corner_ds: float = 1e-3
    corner_deg: float = 75.0

    def limit(self, size: float) -> float:
        """Largest step at a point of size ``size = max |z|``: ``ds_max`` relative to ``max(1, size)``."""
        return self.ds_max * max(1.0, size)

    def accepted(self, ds: float, iterations: int, angle_deg: float = 0.0, size: float = 1.0) -> float:
        """Next step after an accepted one that took ``iterations`` and turned the tangent by ``angle_deg``.

        The turn aims at half the allowed angle, so that the next step is
        rarely rejected for turning too much. ``size`` (``max |z|``) scales the
        largest step: a large orbit is followed in proportionally large steps.
        """
        factor = self.target_iterations / max(iterations, 1)
        if 0.0 < angle_deg <= self.max_angle_deg:  # (a wider turn was a corner, accepted as such)
            factor = min(factor, 0.5 * self.max_angle_deg / angle_deg)
        factor = min(self.max_growth, max(self.shrink, factor))
        return min(self.limit(size), ds * factor)

    @staticmethod
    def angle(t_old: np.ndarray, t_new: np.ndarray) -> float:
        return math.degrees(math.acos(min(1.0, max(-1.0, float(t_old @ t_new)))))

    def rejected(self, ds: float, angle_deg: float | None = None) -> float:
        """Step after a failure; after a too sharp bend, cut by ``(max_angle / angle)^2 / 2``
        (the bend at a grazing contact grows like the square root of the step)."""
        if angle_deg is None or angle_deg <= self.max_angle_deg:
            return ds * self.shrink
        return ds * min(self.shrink, max(0.1, 0.5 * (self.max_angle_deg / angle_deg) ** 2))

    def turn_ok(self, angle_deg: float, ds: float) -> bool:
        """Whether a turn of the tangent by ``angle_deg`` over a step ``ds`` is acceptable."""
        limit = self.corner_deg if ds <= self.corner_ds else self.max_angle_deg
        return angle_deg <= limit


# --------------------------------------------------------------------------
# stop criteria
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class SpeedWindow:
    """The speed range ``[start, stop]`` (either order): which end a point has passed, if any."""

    start: float
    stop: float

    @property
    def direction(self) -> float:
        return 1.0 if self.stop > self.start else -1.0

    def passed(self, speed: float) -> float | None:
        d = self.direction
        if d * speed > d * self.stop:
            return self.stop
        if d * speed < d * self.start:
            return self.start
        return None


@dataclass(frozen=True)
class MaxPoints:
    limit: int

    def reason(self, n_points: int) -> str | None:
        return f"point limit ({self.limit}) reached" if n_points >= self.limit else None


@dataclass(frozen=True)
class AmplitudeLimit:
    """Stop when the largest coefficient amplitude passes ``limit`` (``solver.runaway_amplitude``)."""

    limit: float

    def reason(self, amplitude: float) -> str | None:
        if amplitude > self.limit:
            return f"amplitude {amplitude:.4g} passed the runaway limit {self.limit:g}"
        return None


# --------------------------------------------------------------------------
# the loop
# --------------------------------------------------------------------------


@dataclass
class Branch:
    """Raw continuation output (scaled unknowns), before post-processing."""

    points: list[np.ndarray] = field(default_factory=list)
    tangents: list[np.ndarray] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    steps: list[float] = field(default_factory=list)
    rejected: int = 0
    corners: int = 0
    stop_reason: str = ""
    stop_kind: str = ""


def follow(
    problem: BranchProblem,
    z0: np.ndarray,
    t0: np.ndarray,
    window: SpeedWindow,
    *,
    predictor=None,
    corrector=None,
    rule: IterationStepRule | None = None,
    ds0: float = 0.01,
    max_points: MaxPoints | None = None,
    amplitude: AmplitudeLimit | None = None,
    amplitude_of=None,
    tol: float = 1e-10,
    max_iter: int = 12,
    iterations0: int = 0,
    on_point: Callable[[Branch], None] | None = None,
    said: Callable[[float], str] = "{:g}".format,
) -> Branch:
    """Follow the branch from the solution ``z0`` with tangent ``t0`` until a stop criterion holds.

    ``amplitude_of(z)`` gives the amplitude checked by ``amplitude``; ``said``
    writes a speed for the stop reason (in the config's units);
    ``on_point(branch)`` is called after every accepted point (progress display). A point
    past an end of ``window`` is replaced by the solution at that end
    (fixed-speed corrector from the interpolated chord) and ends the branch.
    """
    predictor = predictor or TangentPredictor()
    corrector = corrector or ArcLengthCorrector()
    rule = rule or IterationStepRule()
    max_points = max_points or MaxPoints(10_000)
    landing = FixedSpeedCorrector()
    br = Branch(points=[z0], tangents=[t0], iterations=[iterations0], steps=[0.0])
    z, t = z0, t0
    try:
        sign = orientation(problem.evaluate(z0)[1], t0)
    except np.linalg.LinAlgError:  # a singular start: any orientation (the first step decides)
        sign = 1.0
    corner_tried = False
    ds = min(ds0, rule.ds_max)
    while True:
        reason = max_points.reason(len(br.points))
        if reason:
            br.stop_reason, br.stop_kind = reason, "max-points"
            return br
        if amplitude is not None and amplitude_of is not None:
            reason = amplitude.reason(amplitude_of(z))
            if reason:
                br.stop_reason, br.stop_kind = reason, "runaway"
                return br
        d = predictor.direction(br.points, t)
        res = correct(problem, z + ds * d, d, corrector, tol=tol, max_iter=max_iter)
        failure = None if res.converged else res.message
        t_new = None
        turn = None
        if failure is None:
            try:
                t_new = oriented_tangent(res.jacobian, t, sign)
            except (np.linalg.LinAlgError, ValueError):
                failure = "singular tangent system"
        if failure is None:
            turn = rule.angle(t, t_new)
            if np.linalg.norm(res.z - z) > 3.0 * ds:
                failure = "corrector jumped away from the prediction"
            elif not rule.turn_ok(turn, ds):
                failure = f"tangent turned by {turn:.3g} degrees"
        if failure is not None and ds <= rule.corner_ds and not corner_tried:
            corner_tried = True
            z_from = br.points[-2] if len(br.points) > 1 else z - ds * t
            turned = _through_corner(problem, z_from, z, t, sign, corrector, rule, tol, max_iter)
            if turned is not None:
                res, t_new = turned
                failure = None
                turn = rule.angle(t, t_new)
        if failure is not None:
            br.rejected += 1
            ds = rule.rejected(ds, turn)
            if ds < rule.ds_min:
                br.stop_reason = (
                    f"corrector failed ({failure}) with the step below ds_min = {rule.ds_min:g} "
                    f"after the point at speed {z[-1]:.6g}"
                )
                br.stop_kind = "step-collapse"
                return br
            continue
        end = window.passed(res.z[-1])
        if end is not None:
            frac = (end - z[-1]) / (res.z[-1] - z[-1]) if res.z[-1] != z[-1] else 1.0
            guess = z + frac * (res.z - z)
            guess[-1] = end
            land = correct(problem, guess, d, landing, tol=tol, max_iter=2 * max_iter)
            kind = "stop" if end == window.stop else "start"
            if land.converged:
                br.points.append(land.z)
                br.tangents.append(oriented_tangent(land.jacobian, t, sign))
                br.iterations.append(land.iterations)
                br.steps.append(float(np.linalg.norm(land.z - z)))
                if on_point is not None:
                    on_point(br)
                where = "the stop speed" if kind == "stop" else "the start speed (the branch turned back)"
                br.stop_reason = f"reached {where} {said(end)}"
            else:
                br.stop_reason = f"passed the {kind} speed {said(end)} but the landing solve failed ({land.message})"
            br.stop_kind = "reached-stop" if kind == "stop" else "left-range"
            return br
        br.points.append(res.z)
        br.tangents.append(t_new)
        br.iterations.append(res.iterations)
        br.steps.append(float(np.linalg.norm(res.z - z)))
        if turn > rule.max_angle_deg:
            br.corners += 1
        ds = rule.accepted(ds, res.iterations, turn, float(np.abs(res.z).max()))
        z, t = res.z, t_new
        corner_tried = False
        if on_point is not None:
            on_point(br)


def _through_corner(problem, z_from, z, t, sign, corrector, rule, tol, max_iter):
    """Continue past a sharp bend just ahead of ``z``: ``(correction, tangent)`` or ``None``.

    The Jacobian beyond the bend is sampled a little ahead along ``t``; its
    null vector with the branch orientation ``sign`` (`corner_tangent`) gives
    the predictor direction. A point that does not get farther from
    ``z_from`` (the point before ``z``) than ``z`` is would walk back along the
    branch and is refused.
    """
    back = float(np.linalg.norm(z - z_from))
    for delta in (1e-6, 1e-5, 1e-4):
        _, J_after = problem.evaluate(z + delta * t)
        try:
            x = corner_tangent(J_after, t, sign)
        except (np.linalg.LinAlgError, ValueError):
            continue
        if float(x @ t) > 1.0 - 1e-10:
            continue  # no bend within delta: the same smooth piece
        for step in (rule.corner_ds, 0.1 * rule.corner_ds):
            res = correct(problem, z + step * x, x, corrector, tol=tol, max_iter=max_iter)
            if not res.converged or np.linalg.norm(res.z - z) > 3.0 * step:
                continue
            if float(np.linalg.norm(res.z - z_from)) <= back:
                continue
            try:
                return res, oriented_tangent(res.jacobian, x, sign)
            except (np.linalg.LinAlgError, ValueError):
                return None
    return None


# --------------------------------------------------------------------------
# the HB branch of a config
# --------------------------------------------------------------------------


#: defaults of `continuation` (and of `check_arguments`, which checks the same arguments)
DEFAULT_DS = 0.01  # first arc-length step, scaled unknowns
DEFAULT_DS_MIN = 1e-6  # the branch stops when the step falls below this
DEFAULT_DS_MAX = 0.25  # largest arc-length step
DEFAULT_MAX_POINTS = 5000
DEFAULT_TOL = 1e-10  # Newton tolerance on the scaled residual


def check_arguments(
    start: float,
    stop: float,
    *,
    harmonics: int = _hb.DEFAULT_HARMONICS,
    samples: int | None = None,
    stability: str = "floquet",
    predictor: str = "tangent",
    ds: float = DEFAULT_DS,
    ds_min: float = DEFAULT_DS_MIN,
    ds_max: float = DEFAULT_DS_MAX,
    max_points: int = DEFAULT_MAX_POINTS,
    tol: float = DEFAULT_TOL,
) -> tuple[float, float]:
    """Check the arguments of `continuation` before any work; returns the start and stop speeds.

    Raises `ConfigError` naming the argument; a caller that shows progress
    (the CLI) calls it first, so bad input never follows a progress line.
    """
    w0 = check_speed(start, "start")
    w1 = check_speed(stop, "stop")
    if w0 == w1:
        raise ConfigError(f"start and stop must differ, both are {w0:g}", "start")
    if stability not in _stab.STABILITY_METHODS:
        raise ConfigError(
            f"stability must be one of {', '.join(_stab.STABILITY_METHODS)}, got {shown(stability)}", "stability"
        )
    if predictor not in PREDICTORS:
        raise ConfigError(f"predictor must be one of {', '.join(PREDICTORS)}, got {shown(predictor)}", "predictor")
    for name, value in (("ds_max", ds_max), ("ds_min", ds_min), ("ds", ds), ("tol", tol)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ConfigError(f"{name} must be a finite number > 0, got {shown(value)}", name)
    if not ds_min <= ds <= ds_max:
        raise ConfigError(f"ds must be within [ds_min, ds_max] = [{ds_min:g}, {ds_max:g}], got {ds:g}", "ds")
    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 2:
        raise ConfigError(f"max_points must be an integer >= 2, got {shown(max_points)}", "max_points")
    _hb.check_harmonics(harmonics)
    _hb.fourier_basis(harmonics, samples)  # checks samples against harmonics before any work
    return w0, w1


@_stab.with_solver_threads
def continuation(
    cfg: Model | Config,
    start: float = 0.2,
    stop: float = 2.0,
    *,
    harmonics: int = _hb.DEFAULT_HARMONICS,
    samples: int | None = None,
    quadrature: str = "events",
    stability: str = "floquet",
    ds: float = DEFAULT_DS,
    ds_min: float = DEFAULT_DS_MIN,
    ds_max: float = DEFAULT_DS_MAX,
    max_points: int = DEFAULT_MAX_POINTS,
    predictor: str = "tangent",
    tol: float = DEFAULT_TOL,
    guess=None,
    check_harmonics: bool = False,
    progress: Callable[[str, int, int, float, int], None] | None = None,
    system: model.System | None = None,
) -> xr.Dataset:
    """The periodic response branch from ``start`` to ``stop`` (``Omega/omega_r``) by HB and pseudo-arclength.

    The first point is solved at ``start`` (``guess``: coefficients or an HB
    Dataset; default the linear response, with a contact homotopy if
    needed), then the branch is followed, folds included, until it leaves
    ``[start, stop]`` (landing exactly on the end it passes), its amplitude
    passes ``solver.runaway_amplitude``, ``max_points`` are reached or the
    step falls below ``ds_min``. ``ds``, ``ds_min``, ``ds_max`` bound the
    arc-length step in the scaled unknowns (lengths / clearance, speed); the
    largest step grows in proportion to the orbit once coefficients exceed
    one clearance. ``harmonics``, ``samples``, ``quadrature``: see
    `rubdyn.hb.problem.make_problem`. ``stability``: ``"floquet"`` (monodromy
    matrix), ``"hill"`` or ``"none"``. ``check_harmonics`` re-solves every
    point with twice the harmonics and stores the change of the max
    amplitudes (`add_harmonic_check`). ``progress(stage, done, total, speed,
    found)``, if given, is called as the work goes on: stage ``"branch"``
    after each accepted point (``done`` points of at most ``total``, at
    ``speed``, ``found`` folds so far: sign changes of the speed tangent),
    then stage ``"stability"`` after the multipliers of each point
    (``found``: changes of the stability label so far). It changes no result.

    Returns the branch Dataset along ``arc_length``: ``speed``, the Fourier
    coefficients, max amplitudes, contact fraction and number of contact
    arcs, Floquet multipliers and exponents, the stability label, the speed
    component of the tangent, and the bifurcations on the ``bifurcation``
    dimension; the attributes hold the settings, ``stop_reason`` (why) and
    ``stop_speed`` (where it ended). BLAS runs on one thread meanwhile
    (`rubdyn.hb.stability.solver_threads`): the many small dense solves are
    fastest so, and do not slow down on a busy machine.

    ``system``: the model to follow instead of the config's
    (`rubdyn.hb.problem.make_problem`); a general system of several contact
    stations (docs/theory.md §14) adds each station's measures on a
    ``station`` dimension (``station_gap_max`` ...). ``cfg``: a `rubdyn.Model` (its system is not rebuilt) or a Config.
    """
    cfg, system = config_and_system(cfg, system=system)
    t_begin = _time.perf_counter()
    w0, w1 = check_arguments(
        start,
        stop,
        harmonics=harmonics,
        samples=samples,
        stability=stability,
        predictor=predictor,
        ds=ds,
        ds_min=ds_min,
        ds_max=ds_max,
        max_points=max_points,
        tol=tol,
    )
    problem = _hb.make_problem(cfg, harmonics, samples, quadrature=quadrature, system=system)
    guess = _hb.as_guess(problem, guess)
    first, how = _hb.solve(problem, w0, guess, tol=tol)
    sp = SpeedProblem(problem, problem.length_scale)
    window = SpeedWindow(w0, w1)
    settings = {
        "harmonics": problem.basis.harmonics,
        "aft_samples": problem.basis.samples,
        "quadrature": problem.kind,
        "start": w0,
        "stop": w1,
        "stability_method": stability,
        "ds": ds,
        "ds_min": ds_min,
        "ds_max": ds_max,
        "max_points": int(max_points),
        "predictor": predictor,
        "corrector": ArcLengthCorrector.name,
        "tol": tol,
        "length_scale": sp.q_scale,
        "first_point_start": how,
    }
    if not first.converged:
        br = Branch()
        br.stop_reason = (
            f"no periodic solution found at the start speed {units.said(w0, 'speed', units.scales_of(cfg), 6)}: "
            f"{first.message}"
        )
        br.stop_kind = "no-start"
        return _labelled(branch_dataset(cfg, sp, br, stability, settings=settings, t_begin=t_begin), cfg)
    z0 = sp.pack(first.Q, w0)
    _, Jz = sp.evaluate(z0)
    e = np.zeros_like(z0)
    e[-1] = window.direction
    t0 = tangent_of(Jz, e)
    br = follow(
        sp,
        z0,
        t0,
        window,
        predictor=PREDICTORS[predictor](),
        rule=IterationStepRule(ds_min=ds_min, ds_max=ds_max),
        ds0=ds,
        max_points=MaxPoints(int(max_points)),
        amplitude=AmplitudeLimit(cfg.solver.runaway_amplitude),
        amplitude_of=lambda z: float(np.abs(z[:-1]).max() * sp.q_scale),
        tol=tol,
        iterations0=first.iterations,
        on_point=None
        if progress is None
        else lambda b: progress("branch", len(b.points), max_points, b.points[-1][-1], _folds(b)),
        said=lambda w: units.said(w, "speed", units.scales_of(cfg), 6),
    )
    out = branch_dataset(cfg, sp, br, stability, settings=settings, t_begin=t_begin, progress=progress)
    if check_harmonics and out.sizes["arc_length"]:
        add_harmonic_check(out, problem, tol=tol, tangents=br.tangents)
        out.attrs["wall_time_s"] = _time.perf_counter() - t_begin
    return _labelled(out, cfg)


#: the quantities of a branch's scalar attributes (`rubdyn.config.units.finish`)
BRANCH_ATTRIBUTES = {"harmonic_check_speed": "speed", "start": "speed", "stop": "speed", "stop_speed": "speed"}


def _labelled(ds: xr.Dataset, cfg) -> xr.Dataset:
    """A branch in its config's units (`rubdyn.config.units.finish`)."""
    return units.finish(ds, units.scales_of(cfg), BRANCH_ATTRIBUTES)


def _hermite_fold(w0: float, w1: float, dw0: float, dw1: float, length: float) -> float:
    """Fraction ``u`` in ``[0, 1]`` where the cubic Hermite ``Omega(u)`` between two points is stationary."""
    m0, m1 = dw0 * length, dw1 * length
    # Omega(u) = a u^3 + b u^2 + m0 u + w0
    a = 2 * w0 + m0 - 2 * w1 + m1
    b = -3 * w0 - 2 * m0 + 3 * w1 - m1
    roots = np.roots([3 * a, 2 * b, m0]) if abs(a) + abs(b) > 0 else np.array([])
    roots = [r.real for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12 and 0.0 <= r.real <= 1.0]
    if roots:
        return float(min(roots, key=lambda r: abs(r - 0.5)))
    return float(np.clip(m0 / (m0 - m1), 0.0, 1.0)) if m0 != m1 else 0.5


def _hermite_value(w0: float, w1: float, dw0: float, dw1: float, length: float, u: float) -> float:
    m0, m1 = dw0 * length, dw1 * length
    h00 = 2 * u**3 - 3 * u**2 + 1
    h10 = u**3 - 2 * u**2 + u
    h01 = -2 * u**3 + 3 * u**2
    h11 = u**3 - u**2
    return h00 * w0 + h10 * m0 + h01 * w1 + h11 * m1


MEASURES = ("rotor_max", "stator_max", "wing_max", "gap_max", "normal_force_max", "contact_fraction")
MEASURE_NAMES = {
    "rotor_max": ("max |rotor|", "length"),
    "stator_max": ("max |stator|", "length"),
    "wing_max": ("max |wing|", "length"),
    "gap_max": ("max |d|", "length"),
    "normal_force_max": ("max |k_c delta|", "force"),
    "contact_fraction": ("share of the period with |d| > h", "dimensionless"),
}
#: the quantity (`rubdyn.config.units.QUANTITIES`) of each per-station measure
STATION_MEASURE_QUANTITIES = {
    "rotor_max": "length",
    "stator_max": "length",
    "gap_max": "length",
    "normal_force_max": "force",
    "contact_fraction": "dimensionless",
    "contact_arcs": "dimensionless",
}
BIFURCATION_KINDS = (_stab.FOLD, _stab.BRANCH_POINT, _stab.PERIOD_DOUBLING, _stab.NEIMARK_SACKER)


def _folds(br: Branch) -> int:
    """Sign changes of the speed component of the tangent along the branch so far (folds, for progress)."""
    signs = np.sign([t[-1] for t in br.tangents])
    signs = signs[signs != 0]
    return int(np.count_nonzero(signs[1:] != signs[:-1]))


def branch_dataset(
    cfg: Config,
    sp: SpeedProblem,
    br: Branch,
    method: str,
    *,
    settings: dict,
    t_begin: float,
    progress: Callable[[str, int, int, float, int], None] | None = None,
) -> xr.Dataset:
    """The branch Dataset of raw continuation output: measures, stability, bifurcations, provenance.

    ``progress``: see `continuation` (stage ``"stability"``)."""
    problem = sp.hb
    n, H, m = problem.n_dof, problem.basis.harmonics, problem.system.n_state
    n_pts = len(br.points)
    Qs = [sp.coefficients(z) for z in br.points]
    speeds = np.array([z[-1] for z in br.points], dtype=float)
    meas = {k: np.full(n_pts, math.nan) for k in MEASURES}
    n_arcs = np.zeros(n_pts, dtype=np.int32)
    general = problem.system.formulation == _hb.GENERAL
    n_st = problem.n_stations
    per = {k: np.zeros((n_pts, n_st), dtype=np.int32 if k == "contact_arcs" else float) for k in _hb.STATION_MEASURES}
    hardest = np.zeros(n_pts, dtype=int)
    for i, Q in enumerate(Qs):
        if general:
            values = _hb.station_measures(problem, Q, speeds[i])
            for k, v in values.items():
                per[k][i] = v
            overall = _hb.overall_measures(problem, Q, speeds[i], values)
            hardest[i] = _hb.hardest_station(values)
        else:
            overall = _hb.measures(problem, Q, speeds[i])
        for k, v in overall.items():
            meas[k][i] = v
        if general:
            n_arcs[i] = int(per["contact_arcs"][i].sum())
        else:
            arcs, full = problem.arcs(Q, speeds[i])
            n_arcs[i] = 0 if full else len(arcs)
    t_stab = _time.perf_counter()
    mult = np.full((n_pts, m), complex(math.nan, math.nan))
    if method != "none":
        changes, previous = 0, None
        for i, Q in enumerate(Qs):
            try:
                mult[i] = _stab.floquet_multipliers(problem, Q, speeds[i], method=method)
            except (np.linalg.LinAlgError, ValueError, FloatingPointError):
                pass
            if progress is not None:
                current = _stab.label(mult[i])
                changes += previous is not None and current != previous
                previous = current
                progress("stability", i + 1, n_pts, float(speeds[i]), int(changes))
    t_stab = _time.perf_counter() - t_stab
    with np.errstate(divide="ignore", invalid="ignore"):
        expo = np.log(mult) * (speeds[:, None] / (2.0 * np.pi)) if n_pts else np.zeros((0, m), complex)
    arc = np.cumsum(np.array(br.steps, dtype=float)) if n_pts else np.zeros(0)
    tan_w = np.array([t[-1] for t in br.tangents], dtype=float) if n_pts else np.zeros(0)
    labels = [(_stab.label(mult[i]) if method != "none" else "unknown") for i in range(n_pts)]
    if general:
        # the contact of every station: a change of any station's arcs is a grazing event
        signature = np.hstack([per["contact_arcs"], per["contact_fraction"] >= 1.0])
    else:
        signature = np.column_stack([n_arcs, meas["contact_fraction"] >= 1.0])
    bif = _bifurcations(speeds, arc, tan_w, mult, meas, method, signature)
    cos = np.zeros((n_pts, n, H + 1))
    sin = np.zeros((n_pts, n, H + 1))
    for i, Q in enumerate(Qs):
        cos[i], sin[i] = _hb.split_coefficients(Q)
    dims = ("arc_length",)
    data = {
        "speed": (dims, speeds, {"quantity": "speed", "long_name": "shaft speed Omega"}),
        "fourier_cos": (
            ("arc_length", "dof", "harmonic"),
            cos,
            {"quantity": "length", "long_name": "cos(k Omega t) coefficient (k = 0: mean)"},
        ),
        "fourier_sin": (
            ("arc_length", "dof", "harmonic"),
            sin,
            {"quantity": "length", "long_name": "sin(k Omega t) coefficient"},
        ),
        "contact_arcs": (dims, n_arcs, {"long_name": "contact arcs per period (0 with permanent contact)"}),
        "multiplier_x": (
            ("arc_length", "multiplier"),
            mult.real,
            {"long_name": f"Floquet multiplier ({method}), real part"},
        ),
        "multiplier_y": (
            ("arc_length", "multiplier"),
            mult.imag,
            {"long_name": f"Floquet multiplier ({method}), imaginary part"},
        ),
        "exponent_x": (
            ("arc_length", "multiplier"),
            expo.real,
            {"quantity": "rate", "long_name": "Floquet exponent log(mu)/T, real part (growth rate)"},
        ),
        "exponent_y": (
            ("arc_length", "multiplier"),
            expo.imag,
            {"quantity": "angular_frequency", "long_name": "Floquet exponent, imaginary part (mod Omega)"},
        ),
        "max_multiplier_modulus": (
            dims,
            np.abs(mult).max(axis=1) if n_pts else np.zeros(0),
            {"quantity": "dimensionless"},
        ),
        "stability": (
            dims,
            np.array(labels, dtype=object),
            {"long_name": f"stable / unstable (some |mu| > 1 + {_stab.UNIT_TOL:g})"},
        ),
        "stable": (dims, np.array([lab == "stable" for lab in labels], dtype=np.int8), {"long_name": "1 if stable"}),
        "tangent_speed": (
            dims,
            tan_w,
            {"quantity": "dimensionless", "long_name": "speed component of the unit tangent (sign change: fold)"},
        ),
        "newton_iterations": (dims, np.array(br.iterations, dtype=np.int32)),
        "step_length": (
            dims,
            np.array(br.steps, dtype=float),
            {"quantity": "dimensionless", "long_name": "chord to the previous point, scaled unknowns"},
        ),
    }
    for k in MEASURES:
        long_name, quantity = MEASURE_NAMES[k]
        data[k] = (dims, meas[k], {"quantity": quantity, "long_name": long_name})
    if general:
        for k in _hb.STATION_MEASURES:
            data[f"station_{k}"] = (
                ("arc_length", "station"),
                per[k],
                {"quantity": STATION_MEASURE_QUANTITIES[k], "long_name": _hb.STATION_MEASURE_NAMES[k]},
            )
        data["hardest_station"] = (
            dims,
            np.array([problem.system.station_names[k] for k in hardest], dtype=object),
            {"long_name": "the station that rubs hardest (largest max normal force): rotor_max, stator_max are its"},
        )
    bdim = ("bifurcation",)

    def column(key, dtype=float):
        return np.array([b[key] for b in bif], dtype=dtype)

    data.update(
        {
            "bifurcation_type": (
                bdim,
                column("type", object),
                {"long_name": "fold | branch-point | period-doubling | neimark-sacker"},
            ),
            "bifurcation_speed": (bdim, column("speed"), {"quantity": "speed"}),
            "bifurcation_arc_length": (bdim, column("arc_length"), {"quantity": "dimensionless"}),
            "bifurcation_rotor_max": (bdim, column("rotor_max"), {"quantity": "length"}),
            "bifurcation_stator_max": (bdim, column("stator_max"), {"quantity": "length"}),
            "bifurcation_wing_max": (bdim, column("wing_max"), {"quantity": "length"}),
            "bifurcation_multiplier_x": (bdim, np.array([b["multiplier"].real for b in bif], dtype=float)),
            "bifurcation_multiplier_y": (bdim, np.array([b["multiplier"].imag for b in bif], dtype=float)),
            "bifurcation_frequency": (
                bdim,
                column("frequency"),
                {
                    "quantity": "angular_frequency",
                    "long_name": "|arg mu| Omega / 2 pi: frequency of the critical Floquet mode (mod Omega)",
                },
            ),
            "bifurcation_grazing": (
                bdim,
                column("grazing", np.int8),
                {"long_name": "1 if the contact arcs change across it (a non-smooth, grazing-induced event)"},
            ),
            "bifurcation_after_point": (
                bdim,
                column("after", np.int32),
                {"long_name": "index of the branch point before it"},
            ),
        }
    )
    coords = {
        "arc_length": (
            "arc_length",
            arc,
            {"quantity": "dimensionless", "long_name": "pseudo-arclength in (Q / h, Omega/omega_r)"},
        ),
        "dof": ("dof", list(problem.system.dof_names)),
        "harmonic": ("harmonic", np.arange(H + 1)),
        "multiplier": ("multiplier", np.arange(m)),
        "bifurcation": ("bifurcation", np.arange(len(bif))),
    }
    if general:
        coords.update(_stations.station_coords(problem.system))
    attrs = provenance(cfg)
    attrs.update({"analysis": "harmonic balance continuation", **settings})
    stop_speed = float(speeds[-1]) if n_pts else math.nan
    early = br.stop_kind != "reached-stop"
    msg = br.stop_reason
    if early and n_pts and br.stop_kind == "runaway" and cfg.formulation == "paper" and cfg.wing.zeta == 0.0:
        w_wing = math.sqrt(cfg.wing.stiffness_ratio / cfg.wing.mass_ratio)
        if abs(stop_speed - w_wing) < 0.05:
            msg += (
                f" near the undamped wing resonance sqrt(kappa_w/gamma_w) = {w_wing:.4f} of the paper formulation "
                "(zeta_w = 0: the periodic response is unbounded there; set [wing] zeta > 0 or run each side separately)"
            )
    attrs.update(
        {
            "stop_reason": msg,
            "stop_kind": br.stop_kind,
            "stopped_early": int(early),
            "stop_speed": stop_speed,
            "message": ("ok: " if not early else "stopped early: ") + msg,
            "n_points": n_pts,
            "n_rejected_steps": br.rejected,
            "n_corners": br.corners,
            "newton_iterations_total": int(sum(br.iterations)),
            **{f"n_{kind.replace('-', '_')}": sum(1 for b in bif if b["type"] == kind) for kind in BIFURCATION_KINDS},
            "stability_time_s": t_stab,
            "wall_time_s": _time.perf_counter() - t_begin,
        }
    )
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _bifurcations(speeds, arc, tan_w, mult, meas, method, contact) -> list[dict]:
    """Folds from the speed-tangent sign, and the multiplier crossings, merged and located.

    A multiplier crossing ``+1`` within one step of a fold of the tangent is
    that fold; elsewhere it is a branch point. ``grazing`` marks events across
    which the contact arcs change (discontinuity-induced rather than smooth):
    ``contact[i]`` is point ``i``'s number of contact arcs and permanent-contact
    flag (of every station).
    """
    events: list[dict] = []
    n = speeds.size

    def event(i: int, u: float, speed: float, kind: str, mu: complex) -> dict:
        vals = {k: float((1 - u) * meas[k][i] + u * meas[k][i + 1]) for k in ("rotor_max", "stator_max", "wing_max")}
        freq = abs(math.atan2(mu.imag, mu.real)) * speed / (2 * math.pi)
        grazing = bool(np.any(contact[i] != contact[i + 1]))
        return {
            "type": kind,
            "speed": float(speed),
            "arc_length": float((1 - u) * arc[i] + u * arc[i + 1]),
            "multiplier": mu,
            "frequency": freq,
            "grazing": grazing,
            "after": i,
            **vals,
        }

    folds: dict[int, dict] = {}
    for i in range(n - 1):
        if tan_w[i] * tan_w[i + 1] < 0.0:
            length = arc[i + 1] - arc[i]
            u = _hermite_fold(speeds[i], speeds[i + 1], tan_w[i], tan_w[i + 1], length)
            w = _hermite_value(speeds[i], speeds[i + 1], tan_w[i], tan_w[i + 1], length, u)
            folds[i] = event(i, u, w, _stab.FOLD, complex(1.0, 0.0))
    events.extend(folds.values())
    if method != "none":
        for i in range(n - 1):
            if not (np.all(np.isfinite(mult[i])) and np.all(np.isfinite(mult[i + 1]))):
                continue
            for c in _stab.crossings(mult[i], mult[i + 1]):
                kind = c.kind
                if kind == _stab.FOLD:
                    near = [j for j in (i, i - 1, i + 1) if j in folds]
                    if near:
                        folds[near[0]]["multiplier"] = c.multiplier
                        continue
                    kind = _stab.BRANCH_POINT
                w = (1 - c.fraction) * speeds[i] + c.fraction * speeds[i + 1]
                events.append(event(i, c.fraction, w, kind, c.multiplier))
    events.sort(key=lambda e: e["arc_length"])
    return events


# --------------------------------------------------------------------------
# harmonic-count convergence
# --------------------------------------------------------------------------


@_stab.with_solver_threads
def add_harmonic_check(
    ds: xr.Dataset,
    problem: _hb.HarmonicBalance,
    *,
    factor: int = 2,
    tol: float = 1e-10,
    tangents: list[np.ndarray] | None = None,
) -> xr.Dataset:
    """Re-solve every branch point with ``factor`` times the harmonics; store the change of the max amplitudes.

    Each point, padded with zeros, is corrected on the pseudo-arclength
    hyperplane through it normal to the branch tangent (``tangents`` from
    the continuation, else computed), so that steep stretches and folds are
    compared point for point. Adds on ``arc_length``: ``rotor_max_refined``,
    ``stator_max_refined``, ``wing_max_refined``, ``speed_refined`` and
    ``max_amplitude_change`` (largest relative change of the three max
    amplitudes); attributes ``harmonic_check_harmonics``,
    ``harmonic_check_max_change`` and ``harmonic_check_speed`` (where it is
    largest), ``harmonic_check_median_change``, ``harmonic_check_failed_points``.
    Modifies and returns ``ds``.
    """
    H = problem.basis.harmonics
    fine = problem.with_harmonics(min(factor * H, _hb.MAX_HARMONICS))
    q_scale = problem.length_scale
    coarse_sp = SpeedProblem(problem, q_scale)
    fine_sp = SpeedProblem(fine, q_scale)
    n_pts = ds.sizes["arc_length"]
    refined = {k: np.full(n_pts, math.nan) for k in ("rotor_max", "stator_max", "wing_max")}
    speed_refined = np.full(n_pts, math.nan)
    change = np.full(n_pts, math.nan)
    cos, sin, speeds = ds.fourier_cos.values, ds.fourier_sin.values, ds.speed.values
    base = {k: ds[k].values for k in refined}
    previous = None
    for i in range(n_pts):
        Q = np.zeros((problem.n_dof, 2 * H + 1))
        Q[:, 0], Q[:, 1::2], Q[:, 2::2] = cos[i, :, 0], cos[i, :, 1:], sin[i, :, 1:]
        z = coarse_sp.pack(Q, float(speeds[i]))
        if tangents is not None:
            t = tangents[i]
        else:
            border = previous if previous is not None else np.eye(z.size)[-1]
            t = tangent_of(coarse_sp.evaluate(z)[1], border)
            previous = t
        tq = fine.resize(t[:-1].reshape(problem.n_dof, -1), fine.basis.harmonics).ravel()
        t_fine = np.append(tq, t[-1])
        t_fine /= np.linalg.norm(t_fine)
        z_fine = fine_sp.pack(fine.resize(Q, fine.basis.harmonics), float(speeds[i]))
        res = correct(fine_sp, z_fine, t_fine, ArcLengthCorrector(), tol=tol, max_iter=12)
        if not res.converged:
            continue
        vals = _hb.measures(fine, fine_sp.coefficients(res.z), float(res.z[-1]))
        speed_refined[i] = res.z[-1]
        rel = []
        for k in refined:
            refined[k][i] = vals[k]
            b = base[k][i]
            if math.isfinite(b) and b > 0:
                rel.append(abs(vals[k] - b) / b)
        change[i] = max(rel) if rel else math.nan
    Hf = fine.basis.harmonics
    for k, v in refined.items():
        ds[f"{k}_refined"] = (
            "arc_length",
            v,
            {"quantity": "length", "long_name": f"{MEASURE_NAMES[k][0]} with {Hf} harmonics"},
        )
    ds["speed_refined"] = (
        "arc_length",
        speed_refined,
        {"quantity": "speed", "long_name": f"speed of the point with {Hf} harmonics"},
    )
    ds["max_amplitude_change"] = (
        "arc_length",
        change,
        {
            "quantity": "dimensionless",
            "long_name": f"largest relative change of the max amplitudes, {H} -> {Hf} harmonics",
        },
    )
    ds.attrs["harmonic_check_harmonics"] = Hf
    ds.attrs["harmonic_check_failed_points"] = int(np.count_nonzero(~np.isfinite(change)))
    if np.any(np.isfinite(change)):
        k = int(np.nanargmax(change))
        ds.attrs["harmonic_check_max_change"] = float(change[k])
        ds.attrs["harmonic_check_speed"] = float(speeds[k])
        ds.attrs["harmonic_check_median_change"] = float(np.nanmedian(change))
    else:
        ds.attrs["harmonic_check_max_change"] = math.nan
        ds.attrs["harmonic_check_speed"] = math.nan
        ds.attrs["harmonic_check_median_change"] = math.nan
    return ds
