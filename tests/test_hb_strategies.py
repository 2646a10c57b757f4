"""Continuation put together from objects: a problem factory, predictors, correctors, step rules, stability methods.

Oracles: the closed-form frequency response of the one-harmonic balance of a
Duffing oscillator (written here, not taken from rubdyn), and the branch of
the built-in path with the string aliases, which a user-written strategy
object doing the same must reproduce bit for bit.
"""

from __future__ import annotations

import ast
import importlib
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import rubdyn
from internals import DEFAULT_DS_MIN
from rubdyn.hb import stability as st
from rubdyn.hb import strategies

# --------------------------------------------------------------------------
# a problem factory written here: the one-harmonic balance of a Duffing oscillator
# --------------------------------------------------------------------------

ZETA, GAMMA, FORCE = 0.05, 1.0, 0.1  # x'' + 2 zeta x' + x + gamma x^3 = F cos(Omega t)


class DuffingEvaluation:
    """``R`` at one point and its Jacobians, as `rubdyn.hb.problem.Evaluation` gives them."""

    def __init__(self, problem, Q, omega, contact_scale=1.0):
        a, b = Q[0, 1], Q[0, 2]
        w, g = omega, 0.75 * GAMMA * contact_scale
        r2 = a * a + b * b
        self.R = np.array([Q[0, 0], (1 - w * w) * a + 2 * ZETA * w * b + g * r2 * a - FORCE])
        self.R = np.append(self.R, (1 - w * w) * b - 2 * ZETA * w * a + g * r2 * b)
        self.scale = max(abs(a), abs(b), FORCE)
        self._J = np.array(
            [
                [1.0, 0.0, 0.0],
                [0.0, 1 - w * w + g * (3 * a * a + b * b), 2 * ZETA * w + 2 * g * a * b],
                [0.0, -2 * ZETA * w + 2 * g * a * b, 1 - w * w + g * (a * a + 3 * b * b)],
            ]
        )
        self._dw = np.array([0.0, -2 * w * a + 2 * ZETA * b, -2 * w * b - 2 * ZETA * a])

    def jacobians(self, scale=1.0, out=None):
        if out is None:
            out = np.empty((3, 4))
        out[:, :3] = scale * self._J
        out[:, 3] = self._dw
        return out[:, :3], out[:, 3]


class DuffingBalance:
    """The contract of `rubdyn.hb.strategies.ProblemFactory` for ``q = Q0 + Q1 cos + Q2 sin`` (one DOF, H = 1)."""

    n_dof, n_stations, kind, length_scale = 1, 0, "closed-form", 1.0
    basis = SimpleNamespace(harmonics=1, samples=0)
    system = SimpleNamespace(n_state=2, formulation="duffing", dof_names=("x",))

    def __init__(self, cfg):
        self.cfg = cfg

    def shape(self, Q):
        return np.asarray(Q, dtype=float).reshape(1, 3)

    def evaluation(self, Q, omega, *, contact_scale=1.0):
        return DuffingEvaluation(self, self.shape(Q), float(omega), contact_scale)

    def evaluate(self, Q, omega, *, jacobian=True, contact_scale=1.0):
        ev = self.evaluation(Q, omega, contact_scale=contact_scale)
        if not jacobian:
            return ev.R, None, None, 0
        J, dw = ev.jacobians()
        return ev.R, J.copy(), dw.copy(), 0

    def residual_scale(self, Q, omega):
        return self.evaluation(Q, omega).scale

    def linear_guess(self, omega):
        d = (1 - omega**2) ** 2 + (2 * ZETA * omega) ** 2
        return np.array([[0.0, FORCE * (1 - omega**2) / d, FORCE * 2 * ZETA * omega / d]])

    def resize(self, Q, harmonics):
        return self.shape(Q)

    def arcs(self, Q, omega=None, station=0):
        return (), False


def duffing_factory(cfg, harmonics, samples, *, quadrature, system):
    return DuffingBalance(cfg)


def amplitude(problem, Q, omega):
    """The measures of a Duffing orbit: its first-harmonic amplitude, as ``rotor_max`` and as a measure of its own."""
    A = math.hypot(Q[0, 1], Q[0, 2])
    return {"rotor_max": A, "duffing_amplitude": A}


def closed_form_speeds2(A: float) -> np.ndarray:
    """The ``Omega^2`` with ``A^2 [(1 - Omega^2 + 3/4 gamma A^2)^2 + (2 zeta Omega)^2] = F^2``: two roots or none."""
    k = 1.0 + 0.75 * GAMMA * A * A
    c = k - 2 * ZETA**2
    disc = c * c - k * k + (FORCE / A) ** 2
    return np.array([c - math.sqrt(disc), c + math.sqrt(disc)]) if disc >= 0 else np.array([])


def duffing_branch(**kw):
    cfg = rubdyn.Config(formulation="rotor-stator")
    args = dict(harmonics=1, stability="none", problem_factory=duffing_factory, measures=amplitude, ds_max=0.05)
    args.update(kw)
    return rubdyn.continuation(cfg, 0.5, 2.0, **args)


def test_a_user_problem_factory_follows_the_duffing_closed_form_through_both_folds():
    """The Duffing branch of a factory written here: on its closed form at every point, two folds, landed at 2.0."""
    ds = duffing_branch()
    assert ds.attrs["stop_kind"] == "reached-stop" and ds.attrs["stop_speed"] == 2.0
    A = np.array([math.hypot(a, b) for a, b in zip(ds.fourier_cos.values[:, 0, 1], ds.fourier_sin.values[:, 0, 1])])
    for A_i, w in zip(A, ds.speed.values, strict=True):
        roots = closed_form_speeds2(A_i)
        assert roots.size and np.min(np.abs(roots - w * w)) < 1e-8 * max(1.0, w * w)
    assert ds.attrs["n_fold"] == 2
    folds = ds.bifurcation_speed.values[ds.bifurcation_type.values == "fold"]
    assert 1.0 < folds.min() < folds.max() < 2.0  # a hardening spring: the response bends to higher speeds
    np.testing.assert_array_equal(ds.duffing_amplitude.values, A)
    np.testing.assert_array_equal(ds.rotor_max.values, A)
    # the peak, where the two roots meet: A = F / (2 zeta sqrt(k - zeta^2)), k = 1 + 3/4 gamma A^2 (to the point spacing)
    peak = A.max()
    assert peak == pytest.approx(FORCE / (2 * ZETA * math.sqrt(1 + 0.75 * GAMMA * peak**2 - ZETA**2)), rel=1e-2)


class MyTangent:
    """The tangent predictor, written as a user would."""

    name = "my-tangent"

    def direction(self, points, tangent):
        return tangent


class MyArcLength:
    """The pseudo-arclength equation and its gradient, written as a user would."""

    name = "my-arclength"

    def equation(self, z, z_pred, tangent):
        return float(tangent @ (z - z_pred)), tangent


def test_user_strategy_objects_give_the_branch_of_the_string_aliases():
    """A predictor, corrector and step rule written here that do what the aliases name: the identical branch."""
    by_name = duffing_branch(predictor="tangent", corrector="pseudo-arclength", step_rule="iterations")
    rule = strategies.IterationStepRule(ds_min=DEFAULT_DS_MIN, ds_max=0.05)
    by_object = duffing_branch(predictor=MyTangent(), corrector=MyArcLength(), step_rule=rule)
    for name in ("speed", "fourier_cos", "fourier_sin", "tangent_speed", "step_length", "bifurcation_speed"):
        np.testing.assert_array_equal(by_object[name].values, by_name[name].values)
    assert by_object.attrs["predictor"] == "my-tangent" and by_object.attrs["corrector"] == "my-arclength"
    assert by_name.attrs["predictor"] == "tangent" and by_name.attrs["corrector"] == "pseudo-arclength"


class MyFloquet:
    """Floquet multipliers from the monodromy matrix of `rubdyn.hb.stability`, sorted by modulus, as a user would."""

    name = "my-floquet"
    computes = True

    def multipliers(self, problem, Q, omega):
        mult = np.linalg.eigvals(st.monodromy(problem, Q, omega))
        return mult[np.argsort(-np.abs(mult), kind="stable")]


def test_a_user_stability_method_and_predictor_on_the_model_give_the_built_in_branch():
    """On the rub model: user objects for the predictor and the stability method, the built-in path's branch."""
    cfg = rubdyn.Config(formulation="rotor-stator")
    kw = dict(harmonics=3, ds_max=0.05)
    built_in = rubdyn.continuation(cfg, 1.7, 2.0, stability="floquet", predictor="tangent", **kw)
    user = rubdyn.continuation(cfg, 1.7, 2.0, stability=MyFloquet(), predictor=MyTangent(), **kw)
    assert built_in.sizes["arc_length"] >= 3
    for name in ("speed", "fourier_cos", "multiplier_x", "multiplier_y", "stability", "rotor_max"):
        np.testing.assert_array_equal(user[name].values, built_in[name].values)
    assert user.attrs["stability_method"] == "my-floquet"
    point = rubdyn.harmonic_balance(cfg, 1.8, harmonics=3, stability=MyFloquet())
    alias = rubdyn.harmonic_balance(cfg, 1.8, harmonics=3, stability="floquet")
    np.testing.assert_array_equal(point.multiplier_x.values, alias.multiplier_x.values)
    assert point.attrs["stability"] == alias.attrs["stability"]


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        (dict(predictor=object()), "predictor must be one of tangent, secant or an object"),
        (dict(corrector="newton"), "corrector must be one of pseudo-arclength, fixed-speed or an object"),
        (dict(step_rule=3), "step_rule must be one of iterations or an object"),
        (dict(stability=MyTangent()), "stability must be one of floquet, hill, none or an object"),
    ],
)
def test_a_strategy_that_is_neither_an_alias_nor_an_object_of_its_kind_is_a_config_error(kwargs, needle):
    with pytest.raises(rubdyn.ConfigError, match=needle):
        rubdyn.continuation(rubdyn.Config(), 0.2, 0.5, **kwargs)


# --------------------------------------------------------------------------
# the layout: modules of one job, the old import paths kept
# --------------------------------------------------------------------------

HB_DIR = Path(rubdyn.__file__).resolve().parent / "hb"
MAX_MODULE_LINES = 800
MAX_BRANCH_FUNCTION_LINES = 60


def test_no_module_of_hb_is_over_800_lines():
    sizes = {p.name: len(p.read_text(encoding="utf-8").splitlines()) for p in HB_DIR.glob("*.py")}
    assert {name: n for name, n in sizes.items() if n > MAX_MODULE_LINES} == {}


def test_the_branch_dataset_is_built_by_functions_of_at_most_60_lines():
    tree = ast.parse((HB_DIR / "branch.py").read_text(encoding="utf-8"))
    lengths = {n.name: n.end_lineno - n.lineno + 1 for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    assert "branch_dataset" in lengths
    assert {name: n for name, n in lengths.items() if n > MAX_BRANCH_FUNCTION_LINES} == {}


@pytest.mark.parametrize(
    "old, new, names",
    [
        ("problem", "basis", ["FourierBasis", "fourier_basis", "synthesis_matrix", "basis_at", "split_coefficients"]),
        ("problem", "aft", ["contact_arcs_of", "contact_switches", "arc_nodes", "Quadrature", "gap_coefficients"]),
        ("problem", "assembly", ["assemble_jacobian"]),
        ("problem", "solver", ["newton", "solve", "NewtonResult", "LADDER_HARMONICS"]),
        ("problem", "orbit_measures", ["measures", "station_measures", "max_modulus", "union_share", "MEASURES"]),
        ("continuation", "branch", ["branch_dataset", "MEASURE_NAMES", "BRANCH_ATTRIBUTES"]),
        ("continuation", "bifurcations", ["_bifurcations", "_hermite_fold", "_hermite_value", "BIFURCATION_KINDS"]),
        ("continuation", "bordered", ["correct", "tangent_of", "oriented_tangent", "corner_tangent", "Correction"]),
        ("continuation", "strategies", ["TangentPredictor", "ArcLengthCorrector", "IterationStepRule", "SpeedWindow"]),
    ],
)
def test_the_former_module_gives_the_moved_names(old, new, names):
    """``rubdyn.hb.problem`` and ``rubdyn.hb.continuation`` give the very objects of the modules they moved to."""
    old_module = importlib.import_module(f"rubdyn.hb.{old}")
    new_module = importlib.import_module(f"rubdyn.hb.{new}")
    for name in names:
        assert getattr(old_module, name) is getattr(new_module, name), name
