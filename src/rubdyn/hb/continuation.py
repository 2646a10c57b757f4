"""Pseudo-arclength continuation of harmonic-balance solutions in the speed (docs/theory.md §10).

The pieces are small and separate, in the manner of pyHarm:

- a *problem* maps the unknowns ``z = [Q / q_scale, Omega]`` to the residual
  ``R(z)`` and its Jacobian ``dR/dz`` (``m x (m + 1)``): `SpeedProblem`
  wraps the periodic problem a *problem factory* builds (default
  `rubdyn.hb.problem.make_problem`, lengths in units of the clearance; the
  contract: `rubdyn.hb.strategies.ProblemFactory`);
- a *predictor* gives the direction of the next step: `TangentPredictor`
  (the unit tangent, the default) or `SecantPredictor` (the last chord);
- a *corrector* is the extra equation closing the system and its gradient:
  `ArcLengthCorrector` (``d . (z - z_pred) = 0``, the pseudo-arclength
  hyperplane normal to the predictor direction ``d``) or
  `FixedSpeedCorrector` (``Omega = Omega_pred``, to land on the end of the
  range); `correct` runs Newton's method on the bordered system
  (`rubdyn.hb.bordered`);
- a *step-size rule* adapts the arc-length step: `IterationStepRule`
  (grow when the corrector needs few iterations, shrink on failure or when
  the tangent turns too much over a step, accept a sharp bend at a tiny
  step);
- a *stability method* gives the Floquet multipliers of each point
  (`rubdyn.hb.strategies.FloquetStability`, ...);
- *stop criteria* end the branch: `SpeedWindow` (left the range: land on its
  end), `MaxPoints`, `AmplitudeLimit` (runaway); a step below ``ds_min``
  ends it too. Every stop has a reason and a place.

The strategies are objects with the protocols of `rubdyn.hb.strategies`
(where they live); `continuation` takes them, or the strings that are their
aliases.

The tangent is the null vector of ``dR/dz`` with the branch orientation
``sign det [J; t^T]`` kept (`oriented_tangent`), which survives folds and
sharp bends; where the grazing onset of a contact arc bends the branch by
more than any step can resolve, `corner_tangent` gives the way on. Folds are
sign changes of the tangent's speed component.

`follow` is the loop; `continuation` runs it on the HB problem of a config,
then adds orbit measures, stability and bifurcations
(`rubdyn.hb.branch.branch_dataset`, `rubdyn.hb.bifurcations`) and returns
the branch Dataset; `add_harmonic_check` re-solves a branch with twice the
harmonics. The names that lived here before those modules were split off
are still given here (the old import path is kept for one release).
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from rubdyn import model
from rubdyn.config import units
from rubdyn.config.checks import check_speed
from rubdyn.config.schema import Config
from rubdyn.errors import ConfigError, shown
from rubdyn.hb import problem as _hb
from rubdyn.hb import stability as _stab
from rubdyn.hb.bifurcations import (  # noqa: F401  (re-exported: the former names of this module)
    BIFURCATION_KINDS,
    _bifurcations,
    _folds,
    _hermite_fold,
    _hermite_value,
)
from rubdyn.hb.bordered import (  # noqa: F401  (re-exported: the former names of this module)
    Correction,
    _null_vector,
    bordered,
    corner_tangent,
    correct,
    orientation,
    oriented_tangent,
    residual_first,
    tangent_of,
)
from rubdyn.hb.branch import (  # noqa: F401  (re-exported: the former names of this module)
    BRANCH_ATTRIBUTES,
    MEASURE_NAMES,
    MEASURES,
    STATION_MEASURE_QUANTITIES,
    Measures,
    _labelled,
    branch_dataset,
)
from rubdyn.hb.strategies import (  # noqa: F401  (re-exported: the former names of this module)
    PREDICTORS,
    AmplitudeLimit,
    ArcLengthCorrector,
    BranchProblem,
    Corrector,
    FixedSpeedCorrector,
    IterationStepRule,
    MaxPoints,
    Predictor,
    ProblemFactory,
    SecantPredictor,
    SpeedWindow,
    StabilityMethod,
    StepSizeRule,
    TangentPredictor,
    corrector_of,
    predictor_of,
    stability_of,
    step_rule_of,
)
from rubdyn.model.handle import Model, config_and_system

# --------------------------------------------------------------------------
# problem
# --------------------------------------------------------------------------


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
    br = Branch(points=[z0], tangents=[t0], iterations=[iterations0], steps=[0.0])
    z, t = z0, t0
    try:
        sign = orientation(problem.evaluate(z0)[1], t0)
    except np.linalg.LinAlgError:  # a singular start: any orientation (the first step decides)
        sign = 1.0
    corner_tried = False
    ds = min(ds0, rule.ds_max)
    while not _stopped(br, z, max_points, amplitude, amplitude_of):
        d = predictor.direction(br.points, t)
        res, t_new, turn, failure = _step(problem, z, t, d, ds, sign, corrector, rule, tol, max_iter)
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
            return _land(problem, br, z, res.z, (d, t, sign), window, end, tol, max_iter, on_point, said)
        _append(br, res.z, t_new, res.iterations, z)
        if turn > rule.max_angle_deg:
            br.corners += 1
        ds = rule.accepted(ds, res.iterations, turn, float(np.abs(res.z).max()))
        z, t = res.z, t_new
        corner_tried = False
        if on_point is not None:
            on_point(br)
    return br


def _stopped(br: Branch, z: np.ndarray, max_points: MaxPoints, amplitude, amplitude_of) -> bool:
    """Whether the point limit or the amplitude limit holds at the last point ``z`` (``br`` then says which)."""
    reason = max_points.reason(len(br.points))
    if reason:
        br.stop_reason, br.stop_kind = reason, "max-points"
        return True
    if amplitude is not None and amplitude_of is not None:
        reason = amplitude.reason(amplitude_of(z))
        if reason:
            br.stop_reason, br.stop_kind = reason, "runaway"
            return True
    return False


def _step(problem, z, t, d, ds, sign, corrector, rule, tol, max_iter):
    """One predicted and corrected step from ``z`` along ``d``: ``(correction, tangent, turn, failure)``.

    ``failure`` (``None`` for an acceptable step) says why the step is
    refused: the corrector failed, the tangent system is singular, the point
    jumped away from the prediction or the tangent turned too much.
    """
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
    return res, t_new, turn, failure


def _append(br: Branch, z_new: np.ndarray, tangent: np.ndarray, iterations: int, z: np.ndarray) -> None:
    """Add an accepted point, its tangent, iterations and the chord from the previous point ``z``."""
    br.points.append(z_new)
    br.tangents.append(tangent)
    br.iterations.append(iterations)
    br.steps.append(float(np.linalg.norm(z_new - z)))


def _land(
    problem, br: Branch, z, z_past, way, window: SpeedWindow, end: float, tol, max_iter, on_point, said
) -> Branch:
    """End the branch on the end ``end`` of ``window`` that the step from ``z`` to ``z_past`` passed.

    The point there is solved with the fixed-speed corrector from the
    interpolated chord; ``way`` is the step's ``(direction, tangent, orientation)``.
    """
    d, t, sign = way
    frac = (end - z[-1]) / (z_past[-1] - z[-1]) if z_past[-1] != z[-1] else 1.0
    guess = z + frac * (z_past - z)
    guess[-1] = end
    land = correct(problem, guess, d, FixedSpeedCorrector(), tol=tol, max_iter=2 * max_iter)
    kind = "stop" if end == window.stop else "start"
    if land.converged:
        _append(br, land.z, oriented_tangent(land.jacobian, t, sign), land.iterations, z)
        if on_point is not None:
            on_point(br)
        where = "the stop speed" if kind == "stop" else "the start speed (the branch turned back)"
        br.stop_reason = f"reached {where} {said(end)}"
    else:
        br.stop_reason = f"passed the {kind} speed {said(end)} but the landing solve failed ({land.message})"
    br.stop_kind = "reached-stop" if kind == "stop" else "left-range"
    return br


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


@dataclass(frozen=True)
class Strategies:
    """The strategy objects of one continuation run (`rubdyn.hb.strategies`), resolved from aliases or given."""

    predictor: Predictor
    corrector: Corrector
    rule: StepSizeRule
    stability: StabilityMethod


def strategies_of(
    *,
    predictor: str | Predictor = "tangent",
    corrector: str | Corrector = "pseudo-arclength",
    step_rule: str | StepSizeRule = "iterations",
    stability: str | StabilityMethod = "floquet",
    ds_min: float = DEFAULT_DS_MIN,
    ds_max: float = DEFAULT_DS_MAX,
) -> Strategies:
    """The strategies of aliases or objects; a `ConfigError` naming the argument for anything else."""
    return Strategies(
        predictor=predictor_of(predictor),
        corrector=corrector_of(corrector),
        rule=step_rule_of(step_rule, ds_min, ds_max),
        stability=stability_of(stability),
    )


def check_arguments(
    start: float,
    stop: float,
    *,
    harmonics: int = _hb.DEFAULT_HARMONICS,
    samples: int | None = None,
    stability: str | StabilityMethod = "floquet",
    predictor: str | Predictor = "tangent",
    ds: float = DEFAULT_DS,
    ds_min: float = DEFAULT_DS_MIN,
    ds_max: float = DEFAULT_DS_MAX,
    max_points: int = DEFAULT_MAX_POINTS,
    tol: float = DEFAULT_TOL,
    corrector: str | Corrector = "pseudo-arclength",
    step_rule: str | StepSizeRule = "iterations",
) -> tuple[float, float]:
    """Check the arguments of `continuation` before any work; returns the start and stop speeds.

    Raises `ConfigError` naming the argument; a caller that shows progress
    (the CLI) calls it first, so bad input never follows a progress line.
    A given step-size rule object bounds ``ds`` by its own ``ds_min``, ``ds_max``.
    """
    w0 = check_speed(start, "start")
    w1 = check_speed(stop, "stop")
    if w0 == w1:
        raise ConfigError(f"start and stop must differ, both are {w0:g}", "start")
    stability_of(stability)
    predictor_of(predictor)
    corrector_of(corrector)
    for name, value in (("ds_max", ds_max), ("ds_min", ds_min), ("ds", ds), ("tol", tol)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ConfigError(f"{name} must be a finite number > 0, got {shown(value)}", name)
    rule = step_rule_of(step_rule, ds_min, ds_max)
    if not rule.ds_min <= ds <= rule.ds_max:
        raise ConfigError(f"ds must be within [ds_min, ds_max] = [{rule.ds_min:g}, {rule.ds_max:g}], got {ds:g}", "ds")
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
    stability: str | StabilityMethod = "floquet",
    ds: float = DEFAULT_DS,
    ds_min: float = DEFAULT_DS_MIN,
    ds_max: float = DEFAULT_DS_MAX,
    max_points: int = DEFAULT_MAX_POINTS,
    predictor: str | Predictor = "tangent",
    tol: float = DEFAULT_TOL,
    guess=None,
    check_harmonics: bool = False,
    progress: Callable[[str, int, int, float, int], None] | None = None,
    system: model.System | None = None,
    corrector: str | Corrector = "pseudo-arclength",
    step_rule: str | StepSizeRule = "iterations",
    problem_factory: ProblemFactory | None = None,
    measures: Measures | None = None,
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

    The strategies are objects (`rubdyn.hb.strategies`), or the strings that
    are their aliases: ``predictor`` (``"tangent"``, ``"secant"``),
    ``corrector`` (``"pseudo-arclength"``, ``"fixed-speed"``), ``step_rule``
    (``"iterations"``: `IterationStepRule` bounded by ``ds_min``, ``ds_max``;
    an object brings its own bounds) and ``stability``.
    ``problem_factory`` builds the problem that is followed (default
    `rubdyn.hb.problem.make_problem`; the contract:
    `rubdyn.hb.strategies.ProblemFactory`); ``measures(problem, Q, omega)``
    gives the orbit measures of each point (default
    `rubdyn.hb.problem.measures`): those of `MEASURES` fill their variables
    and any other becomes a variable of its own on ``arc_length``.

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
        corrector=corrector,
        step_rule=step_rule,
    )
    plan = strategies_of(
        predictor=predictor, corrector=corrector, step_rule=step_rule, stability=stability, ds_min=ds_min, ds_max=ds_max
    )
    factory = _hb.make_problem if problem_factory is None else problem_factory
    problem = factory(cfg, harmonics, samples, quadrature=quadrature, system=system)
    first, how = _hb.solve(problem, w0, _hb.as_guess(problem, guess), tol=tol)
    sp = SpeedProblem(problem, problem.length_scale)
    settings = _settings(problem, plan, w0, w1, ds, max_points, tol, sp.q_scale, how)

    def dataset(br: Branch, progress=None) -> xr.Dataset:
        return branch_dataset(
            cfg, sp, br, plan.stability, settings=settings, t_begin=t_begin, progress=progress, measures=measures
        )

    if not first.converged:
        br = Branch()
        br.stop_reason = (
            f"no periodic solution found at the start speed {units.said(w0, 'speed', units.scales_of(cfg), 6)}: "
            f"{first.message}"
        )
        br.stop_kind = "no-start"
        return _labelled(dataset(br), cfg)
    z0 = sp.pack(first.Q, w0)
    window = SpeedWindow(w0, w1)
    br = follow(
        sp,
        z0,
        start_tangent(sp, z0, window),
        window,
        predictor=plan.predictor,
        corrector=plan.corrector,
        rule=plan.rule,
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
    out = dataset(br, progress)
    if check_harmonics and out.sizes["arc_length"]:
        add_harmonic_check(out, problem, tol=tol, tangents=br.tangents, measures=measures)
        out.attrs["wall_time_s"] = _time.perf_counter() - t_begin
    return _labelled(out, cfg)


def start_tangent(sp: BranchProblem, z0: np.ndarray, window: SpeedWindow) -> np.ndarray:
    """The unit tangent at the first point, oriented towards the stop speed."""
    _, Jz = sp.evaluate(z0)
    e = np.zeros_like(z0)
    e[-1] = window.direction
    return tangent_of(Jz, e)


def _settings(problem, plan: Strategies, w0, w1, ds, max_points, tol, q_scale, how: str) -> dict:
    """The settings a branch records in its attributes."""
    return {
        "harmonics": problem.basis.harmonics,
        "aft_samples": problem.basis.samples,
        "quadrature": problem.kind,
        "start": w0,
        "stop": w1,
        "stability_method": plan.stability.name,
        "ds": ds,
        "ds_min": plan.rule.ds_min,
        "ds_max": plan.rule.ds_max,
        "max_points": int(max_points),
        "predictor": plan.predictor.name,
        "corrector": plan.corrector.name,
        "tol": tol,
        "length_scale": q_scale,
        "first_point_start": how,
    }


@_stab.with_solver_threads
def add_harmonic_check(
    ds: xr.Dataset,
    problem: _hb.HarmonicBalance,
    *,
    factor: int = 2,
    tol: float = 1e-10,
    tangents: list[np.ndarray] | None = None,
    measures: Measures | None = None,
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
    ``measures``: the orbit measures of the refined points (default
    `rubdyn.hb.problem.measures`). Modifies and returns ``ds``.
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
        vals = (measures or _hb.measures)(fine, fine_sp.coefficients(res.z), float(res.z[-1]))
        speed_refined[i] = res.z[-1]
        rel = []
        for k in refined:
            refined[k][i] = vals[k]
            b = base[k][i]
            if math.isfinite(b) and b > 0:
                rel.append(abs(vals[k] - b) / b)
        change[i] = max(rel) if rel else math.nan
    _store_harmonic_check(ds, refined, speed_refined, change, H, fine.basis.harmonics)
    return ds


def _store_harmonic_check(ds: xr.Dataset, refined: dict, speed_refined, change, H: int, Hf: int) -> None:
    """The variables and attributes of `add_harmonic_check` (``H`` -> ``Hf`` harmonics), into ``ds``."""
    speeds = ds.speed.values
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
