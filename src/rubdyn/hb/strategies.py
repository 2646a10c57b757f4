"""The strategies of continuation as objects: predictors, correctors, step-size rules, stability (docs/theory.md §10).

Continuation (`rubdyn.hb.continuation.continuation`) is put together from
small exchangeable objects, in the manner of pyHarm's Predictors,
Correctors and StepSizeRules; each has a protocol here and the built-in
implementations, and the strings the API took before are aliases of them:

- a *problem factory* (`ProblemFactory`) builds the periodic problem that is
  followed; `rubdyn.hb.problem.make_problem` is the default;
- a *predictor* (`Predictor`) gives the direction of the next step:
  `TangentPredictor` (``"tangent"``) or `SecantPredictor` (``"secant"``);
- a *corrector* (`Corrector`) is the extra equation closing the system and
  its gradient: `ArcLengthCorrector` (``"pseudo-arclength"``) or
  `FixedSpeedCorrector` (``"fixed-speed"``);
- a *step-size rule* (`StepSizeRule`) adapts the arc-length step:
  `IterationStepRule` (``"iterations"``);
- a *stability method* (`StabilityMethod`) gives the Floquet multipliers of
  a point: `FloquetStability` (``"floquet"``), `HillStability`
  (``"hill"``), `NoStability` (``"none"``);
- *stop criteria* end the branch: `SpeedWindow`, `MaxPoints`, `AmplitudeLimit`.

`predictor_of`, `corrector_of`, `step_rule_of` and `stability_of` turn an
alias or an object into the object (and reject anything else with a
`rubdyn.errors.ConfigError` naming the argument).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from rubdyn import model
from rubdyn.errors import ConfigError, shown
from rubdyn.hb import stability as _stab

# --------------------------------------------------------------------------
# the contracts
# --------------------------------------------------------------------------


class BranchProblem(Protocol):
    """What the continuation loop (`rubdyn.hb.continuation.follow`) follows: ``R(z) = 0``, ``z = [x, lambda]``."""

    def evaluate(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(R, dR/dz)`` at ``z``; the last entry of ``z`` is the continuation parameter."""

    def residual(self, z: np.ndarray) -> np.ndarray:
        """``R`` alone (cheaper: no Jacobian)."""

    def residual_norm(self, z: np.ndarray, R: np.ndarray) -> float:
        """Size of ``R`` relative to the size of its terms."""


class ProblemFactory(Protocol):
    """The contract of a problem factory: how continuation gets the periodic problem it follows in the speed.

    ``factory(cfg, harmonics, samples, *, quadrature, system)`` returns the
    problem of a config (``system``: the model to balance, or ``None`` for
    the config's own). `rubdyn.hb.problem.make_problem` is the default and
    `rubdyn.hb.problem.HarmonicBalance` the reference implementation; another
    formulation (a quasi-periodic or multi-frequency balance, another basis)
    is one new module whose factory returns an object with:

    - ``cfg``, ``system`` (a `rubdyn.model.System`: ``n_state``,
      ``formulation``, ``dof_names``, ``stations``), ``n_dof``,
      ``n_stations``, ``kind`` (a label of its quadrature) and ``basis``
      with ``harmonics`` and ``samples``;
    - ``length_scale``: the length unit of the scaled unknowns (the unknowns
      are ``z = [Q.ravel() / length_scale, Omega]``, `rubdyn.hb.continuation.SpeedProblem`);
    - ``shape(Q)``: the coefficient array of a flat vector, of shape
      ``(n_dof, 2 harmonics + 1)`` (the layout the branch Dataset stores as
      ``fourier_cos``/``fourier_sin``);
    - ``evaluation(Q, omega)``: an object with the flat residual ``R``, the
      size of its terms ``scale`` and ``jacobians(scale, out)`` writing
      ``[scale dR/dQ | dR/dOmega]`` into ``out`` (`rubdyn.hb.problem.Evaluation`);
    - the methods of `rubdyn.hb.solver.NewtonProblem` (``evaluate``,
      ``residual_scale``, ``linear_guess``, ``resize``), with which the first
      point is solved, and ``with_harmonics`` where more than
      `rubdyn.hb.solver.LADDER_HARMONICS` harmonics start without a guess or
      ``check_harmonics`` is set;
    - ``arcs(Q, omega, station)``: the contact arcs of an orbit, and, for the
      stability methods, what `rubdyn.hb.stability.PeriodicOrbitProblem` lists.

    The orbit measures of the branch (``measures=`` of `continuation`) take
    ``(problem, Q, omega)`` of this problem; the default ones, and a general
    system's per-station ones, read the rub model's contact stations from it.
    A one-harmonic Duffing oscillator written in ``tests/test_hb_strategies.py``
    is a complete example of the contract with ``stability="none"``.
    """

    def __call__(
        self, cfg: Any, harmonics: int, samples: int | None, *, quadrature: str, system: model.System | None
    ) -> Any: ...


@runtime_checkable
class Predictor(Protocol):
    """The direction of the next step from the accepted points and the unit tangent at the last one."""

    name: str

    def direction(self, points: list[np.ndarray], tangent: np.ndarray) -> np.ndarray: ...


@runtime_checkable
class Corrector(Protocol):
    """The equation ``e(z) = 0`` that closes ``R(z) = 0``, and its gradient ``de/dz`` (a row of the bordered system)."""

    name: str

    def equation(self, z: np.ndarray, z_pred: np.ndarray, tangent: np.ndarray) -> tuple[float, np.ndarray]: ...


@runtime_checkable
class StepSizeRule(Protocol):
    """The arc-length step: its bounds, its change after an accepted or a rejected step, the allowed turn.

    ``corner_ds`` is the step below which a sharp bend is passed by
    `rubdyn.hb.bordered.corner_tangent`; ``max_angle_deg`` the turn above
    which an accepted step counts as a corner.
    """

    ds_min: float
    ds_max: float
    corner_ds: float
    max_angle_deg: float

    def accepted(self, ds: float, iterations: int, angle_deg: float = 0.0, size: float = 1.0) -> float: ...

    def rejected(self, ds: float, angle_deg: float | None = None) -> float: ...

    def angle(self, t_old: np.ndarray, t_new: np.ndarray) -> float: ...

    def turn_ok(self, angle_deg: float, ds: float) -> bool: ...


@runtime_checkable
class StabilityMethod(Protocol):
    """The Floquet multipliers of an orbit ``Q`` at ``omega``, sorted by modulus (largest first).

    ``computes`` is false for a method that gives none (`NoStability`): the
    branch then has no stability labels and no multiplier crossings.
    """

    name: str
    computes: bool

    def multipliers(self, problem: _stab.PeriodicOrbitProblem, Q, omega: float) -> np.ndarray | None: ...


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
# stability methods
# --------------------------------------------------------------------------


class FloquetStability:
    """The monodromy matrix along the orbit (`rubdyn.hb.stability.monodromy`)."""

    name = "floquet"
    computes = True

    def multipliers(self, problem: _stab.PeriodicOrbitProblem, Q, omega: float) -> np.ndarray:
        return _stab.floquet_multipliers(problem, Q, omega, method=self.name)


class HillStability(FloquetStability):
    """Hill's method (`rubdyn.hb.stability.hill_exponents`)."""

    name = "hill"


class NoStability:
    """No stability analysis: no multipliers."""

    name = "none"
    computes = False

    def multipliers(self, problem: _stab.PeriodicOrbitProblem, Q, omega: float) -> None:
        return None


# --------------------------------------------------------------------------
# the string aliases
# --------------------------------------------------------------------------


CORRECTORS = {"pseudo-arclength": ArcLengthCorrector, "fixed-speed": FixedSpeedCorrector}
STEP_RULES = {"iterations": IterationStepRule}
STABILITY = {"floquet": FloquetStability, "hill": HillStability, "none": NoStability}


def _resolved(value, aliases: dict, kind: type, name: str, what: str):
    """``aliases[value]()`` for an alias, ``value`` itself if it implements ``kind``, else a `ConfigError`."""
    if isinstance(value, str) and value in aliases:
        return aliases[value]()
    if not isinstance(value, str) and isinstance(value, kind):
        return value
    raise ConfigError(f"{name} must be one of {', '.join(aliases)} or {what}, got {shown(value)}", name)


def predictor_of(value: str | Predictor) -> Predictor:
    """The predictor of an alias of `PREDICTORS` or a `Predictor` object."""
    return _resolved(value, PREDICTORS, Predictor, "predictor", "an object with a direction method")


def corrector_of(value: str | Corrector) -> Corrector:
    """The corrector of an alias of `CORRECTORS` or a `Corrector` object."""
    return _resolved(value, CORRECTORS, Corrector, "corrector", "an object with an equation method")


def stability_of(value: str | StabilityMethod) -> StabilityMethod:
    """The stability method of an alias of `STABILITY` or a `StabilityMethod` object."""
    return _resolved(value, STABILITY, StabilityMethod, "stability", "an object with a multipliers method")


def step_rule_of(value: str | StepSizeRule, ds_min: float, ds_max: float) -> StepSizeRule:
    """The step-size rule of an alias of `STEP_RULES` (bounded by ``ds_min``, ``ds_max``) or a `StepSizeRule` object."""
    if isinstance(value, str) and value in STEP_RULES:
        return STEP_RULES[value](ds_min=ds_min, ds_max=ds_max)
    return _resolved(value, STEP_RULES, StepSizeRule, "step_rule", "an object with the methods of StepSizeRule")
