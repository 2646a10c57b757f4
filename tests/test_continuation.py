"""Pseudo-arclength continuation: the generic pieces on toy problems, then HB branches of the model.

Oracles: the toy problems' own curves, the closed forms of `hb_oracles`, and
warm-started up/down time-integration sweeps (`rubdyn.simulate`) for the fold.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

import rubdyn
import rubdyn.hb.continuation as cont
from oracles.common import FAR
from oracles.hb_oracles import annular_rub, free_multipliers, jeffcott, linear_amplitudes, match_sets

# --------------------------------------------------------------------------
# the pieces, on toy problems with known curves
# --------------------------------------------------------------------------


class Toy:
    """A BranchProblem from a residual and its Jacobian (z = [x, lambda])."""

    def __init__(self, f, jac):
        self.f, self.jac = f, jac

    def evaluate(self, z):
        return self.f(z), self.jac(z)

    def residual(self, z):
        return self.f(z)

    def residual_norm(self, z, R):
        return float(np.abs(R).max())


CIRCLE = Toy(
    lambda z: np.array([z[0] ** 2 + (z[1] - 1.0) ** 2 - 0.25]), lambda z: np.array([[2 * z[0], 2 * (z[1] - 1.0)]])
)
# lambda = 1 - |x|: a fold at a corner (the branch turns back by 90 degrees at x = 0)
TENT = Toy(lambda z: np.array([abs(z[0]) + z[1] - 1.0]), lambda z: np.array([[1.0 if z[0] >= 0 else -1.0, 1.0]]))


def _follow(toy, z0, window, **kw):
    t0 = cont.tangent_of(toy.evaluate(z0)[1], np.array([0.0, 1.0]))
    return cont.follow(toy, z0, t0, window, ds0=0.05, rule=cont.IterationStepRule(ds_max=0.1), **kw)


@pytest.mark.parametrize("predictor", [cont.TangentPredictor(), cont.SecantPredictor()])
def test_circle_fold_is_passed_and_detected(predictor):
    br = _follow(CIRCLE, np.array([-0.3, 0.6]), cont.SpeedWindow(0.6, 2.0), predictor=predictor)
    Z = np.array(br.points)
    assert br.stop_kind == "left-range"
    np.testing.assert_allclose(Z[-1], [0.3, 0.6], atol=1e-12)  # landed on the start speed, other side
    assert np.abs(CIRCLE.f(Z.T)).max() < 1e-10  # every point on the circle
    angle = np.unwrap(np.arctan2(Z[:, 1] - 1.0, Z[:, 0]))
    assert np.all(np.diff(angle) < 0)  # went round the top of the circle, never back
    tw = np.array(br.tangents)[:, 1]
    flips = np.flatnonzero(np.sign(tw[:-1]) != np.sign(tw[1:]))
    assert flips.size == 1
    i = flips[0]
    assert Z[i, 1] <= 1.5 <= Z[i, 1] + br.steps[i + 1] + 1e-12  # the fold lies in that step
    u = cont._hermite_fold(Z[i, 1], Z[i + 1, 1], tw[i], tw[i + 1], br.steps[i + 1])
    w = cont._hermite_value(Z[i, 1], Z[i + 1, 1], tw[i], tw[i + 1], br.steps[i + 1], u)
    assert w == pytest.approx(1.5, abs=1e-4)


def test_fold_at_a_corner_is_passed_without_walking_back():
    br = _follow(TENT, np.array([-0.8, 0.2]), cont.SpeedWindow(0.2, 2.0))
    Z = np.array(br.points)
    assert br.stop_kind == "left-range"
    np.testing.assert_allclose(Z[-1], [0.8, 0.2], atol=1e-10)
    assert np.abs(TENT.f(Z.T)).max() < 1e-10
    assert np.all(np.diff(Z[:, 0]) > -1e-12)  # x only grows: the corner was crossed, not reflected
    assert Z[:, 1].max() == pytest.approx(1.0, abs=1e-3)


def test_stop_criteria_and_step_rule():
    window = cont.SpeedWindow(2.0, 0.2)
    assert window.direction == -1.0
    assert window.passed(0.1) == 0.2 and window.passed(2.1) == 2.0 and window.passed(1.0) is None
    assert cont.MaxPoints(3).reason(3) and not cont.MaxPoints(3).reason(2)
    assert "runaway" in cont.AmplitudeLimit(10.0).reason(11.0) and cont.AmplitudeLimit(10.0).reason(9.0) is None
    rule = cont.IterationStepRule(ds_max=0.1)
    assert rule.accepted(0.01, 1) == pytest.approx(0.03)  # easy step: grow, at most max_growth
    assert rule.accepted(0.01, 8) == pytest.approx(0.005)  # hard step: shrink
    assert rule.accepted(0.09, 1) == pytest.approx(0.1)  # capped by ds_max
    assert rule.accepted(0.09, 1, size=5.0) == pytest.approx(0.27)  # a large orbit: larger steps
    assert rule.accepted(0.01, 1, angle_deg=15.0) == pytest.approx(0.01)  # turning: hold the step
    assert rule.rejected(0.01) == pytest.approx(0.005)
    assert rule.rejected(0.01, 60.0) == pytest.approx(0.00125)  # a sharp bend: cut by (30/60)^2/2
    assert rule.turn_ok(20.0, 0.01) and not rule.turn_ok(40.0, 0.01) and rule.turn_ok(40.0, 1e-4)


def test_corrector_fixed_speed_is_exact():
    res = cont.correct(CIRCLE, np.array([0.2, 1.3]), np.array([0.0, 1.0]), cont.FixedSpeedCorrector())
    assert res.converged and res.z[1] == 1.3
    assert res.z[0] == pytest.approx(math.sqrt(0.25 - 0.09), rel=1e-12)


def test_step_collapse_is_reported_with_place():
    # a residual without zeros: every correction fails and the step shrinks to ds_min
    dead = Toy(lambda z: np.array([z[0] ** 2 + 1.0 + 0 * z[1]]), lambda z: np.array([[2 * z[0], 0.0]]))
    z0 = np.array([0.0, 0.5])
    br = cont.follow(dead, z0, np.array([0.0, 1.0]), cont.SpeedWindow(0.5, 1.0), ds0=0.01)
    assert br.stop_kind == "step-collapse"
    assert "after the point at speed 0.5" in br.stop_reason


# --------------------------------------------------------------------------
# HB branches against closed forms
# --------------------------------------------------------------------------


@pytest.mark.parametrize("formulation", ["rotor-stator", "paper", "coupled"])
def test_linear_branch_equals_closed_forms(formulation):
    """No contact: every branch point is the linear response of the formulation (1e-10) and stable."""
    cfg = rubdyn.Config(formulation=formulation, contact=dict(clearance=FAR), wing=dict(zeta=0.02))
    ds = rubdyn.continuation(cfg, 0.2, 2.0, harmonics=3, tol=1e-12)
    assert ds.attrs["stop_kind"] == "reached-stop"
    assert ds.speed.values[0] == 0.2 and ds.speed.values[-1] == 2.0
    assert np.all(np.diff(ds.speed.values) > 0)  # no fold
    cw = 2 * 0.02 * math.sqrt(1.6 * 3.0)
    worst = 0.0
    for i in range(ds.sizes["arc_length"]):
        w = float(ds.speed[i])
        X = linear_amplitudes(formulation, w, cw=cw)
        got = ds.fourier_cos.values[i, :, 1] - 1j * ds.fourier_sin.values[i, :, 1]
        worst = max(worst, np.abs(got - X).max() / np.abs(X).max())
        rest = np.concatenate([ds.fourier_cos.values[i][:, [0, 2, 3]].ravel(), ds.fourier_sin.values[i][:, 2:].ravel()])
        assert np.abs(rest).max() < 1e-12 * np.abs(X).max()
        mult = ds.multiplier_x.values[i] + 1j * ds.multiplier_y.values[i]
        assert match_sets(mult, free_multipliers(formulation, w, cw=cw)) < 1e-9
    assert worst < 1e-10
    assert set(ds.stability.values) == {"stable"} and ds.sizes["bifurcation"] == 0
    assert (ds.contact_fraction.values == 0).all()


def test_paper_undamped_wing_resonance_stops_the_branch_with_a_reason():
    cfg = rubdyn.Config(formulation="paper")  # zeta_w = 0: unbounded at sqrt(1.6/3) = 0.7303
    ds = rubdyn.continuation(cfg, 0.2, 2.0, harmonics=4, stability="none")
    assert ds.attrs["stopped_early"] == 1 and ds.attrs["stop_kind"] == "runaway"
    assert ds.attrs["stop_speed"] == pytest.approx(math.sqrt(1.6 / 3.0), abs=2e-3)
    assert "0.7303" in ds.attrs["stop_reason"] and "zeta" in ds.attrs["stop_reason"]


def test_full_annular_rub_branch():
    """eps_s = 0: linear until the circular orbit reaches |d| = h, then the algebraic full-rub solution."""
    cfg = rubdyn.Config(formulation="rotor-stator", stator=dict(offset=(0.0, 0.0)))
    ds = rubdyn.continuation(cfg, 0.5, 1.2, harmonics=2)
    assert ds.attrs["stop_kind"] == "reached-stop"
    # onset: |jeffcott| = h = 2
    from scipy.optimize import brentq

    onset = brentq(lambda w: abs(jeffcott(w)) - 2.0, 0.6, 1.0)
    cf = ds.contact_fraction.values
    w = ds.speed.values
    first = int(np.argmax(cf > 0))
    assert w[first - 1] <= onset + 1e-9 and w[first] >= onset - 1e-6
    assert set(np.unique(cf)) == {0.0, 1.0}  # circular orbit: all or nothing
    Rr, Rs = annular_rub(w[first], (jeffcott(w[first]), 0j))
    checked = 0
    for i in range(first, w.size):
        Rr, Rs = annular_rub(w[i], (Rr, Rs))
        got_r = ds.fourier_cos.values[i, 0, 1] - 1j * ds.fourier_sin.values[i, 0, 1]
        got_s = ds.fourier_cos.values[i, 2, 1] - 1j * ds.fourier_sin.values[i, 2, 1]
        assert abs(got_r - Rr) < 1e-9 * abs(Rr) and abs(got_s - Rs) < 1e-9 * abs(Rr)
        assert float(ds.rotor_max[i]) == pytest.approx(abs(Rr), rel=1e-10)
        checked += 1
    assert checked >= 5


def _warm_sweep(cfg, speeds, state=None):
    """A warm-started sweep with `rubdyn.simulate` (each point starts from the previous final state)."""
    out = []
    for w in speeds:
        ds = rubdyn.simulate(cfg, float(w), state0=state)
        assert ds.attrs["status"] == "ok"
        state = ds.state_final.values
        out.append(
            (float(w), ds.attrs["rotor_max"], ds.attrs["steady_converged"] and ds.attrs["steady_period_multiple"] == 1)
        )
    return out


HYSTERESIS_STEP = 0.005


@pytest.fixture(scope="module")
def hysteresis():
    """Default rotor-stator, warm up and down sweeps near 0.97: the up points and the speeds where both
    directions are periodic and their amplitudes differ."""
    cfg = rubdyn.Config(formulation="rotor-stator")
    speeds = np.round(np.arange(0.95, 0.99 + 1e-9, HYSTERESIS_STEP), 6)
    up = _warm_sweep(cfg, speeds)
    down = _warm_sweep(cfg, speeds[::-1])[::-1]
    hyst = [w for (w, a, pa), (_, b, pb) in zip(up, down) if pa and pb and abs(a - b) > 1e-3 * max(a, b)]
    assert hyst, "no hysteresis between the sweeps"
    return up, hyst


def _folds(ds):
    return ds.bifurcation_speed.values[ds.bifurcation_type.values.astype(str) == "fold"]


def _assert_folds_close_the_loop(ds, up, hyst):
    """Folds within four sweep steps on both sides of the range, and the up-sweep amplitudes on stable HB points."""
    lo, hi, step = min(hyst), max(hyst), HYSTERESIS_STEP
    folds = _folds(ds)
    assert np.any((folds <= lo) & (folds >= lo - 4 * step)) and np.any((folds >= hi) & (folds <= hi + 4 * step))
    stable = ds.stable.values.astype(bool)
    for w, a, _ in up:
        if w in hyst:
            near = np.abs(ds.speed.values - w) < 2e-3
            assert np.any(near & stable & (np.abs(ds.rotor_max.values - a) < 2e-2))


def test_folds_close_the_hysteresis_loop_of_the_sweeps(default_branch, hysteresis):
    """Default rotor-stator at 10 harmonics: up/down sweeps disagree (both periodic) near 0.97; HB folds bound that range."""
    _assert_folds_close_the_loop(default_branch, *hysteresis)


@pytest.mark.slow
def test_fold_lies_in_the_hysteresis_range_of_the_sweeps(hysteresis):
    """The same at 20 harmonics, where a fold also lies within one sweep step of the range (minutes of continuation)."""
    up, hyst = hysteresis
    ds = rubdyn.continuation(rubdyn.Config(formulation="rotor-stator"), 0.2, 1.05, harmonics=20)
    folds = _folds(ds)
    assert np.any((folds >= min(hyst) - HYSTERESIS_STEP) & (folds <= max(hyst) + HYSTERESIS_STEP))
    _assert_folds_close_the_loop(ds, up, hyst)


# --------------------------------------------------------------------------
# the default case, the dataset, the options
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def default_branch():
    return rubdyn.continuation(rubdyn.Config(formulation="rotor-stator"), 0.2, 2.0, harmonics=10)


def test_default_branch_runs_through(default_branch):
    ds = default_branch
    assert ds.attrs["stop_kind"] == "reached-stop" and ds.attrs["stopped_early"] == 0
    assert ds.speed.values[0] == 0.2 and ds.speed.values[-1] == 2.0
    assert ds.attrs["n_fold"] >= 2  # the S-shaped stretches near 0.93-0.98
    # never walks back over itself
    Z = np.column_stack([ds.fourier_cos.values.reshape(ds.sizes["arc_length"], -1), ds.speed.values])
    for i in range(10, Z.shape[0]):
        assert np.linalg.norm(Z[: i - 5] - Z[i], axis=1).min() > 1e-6
    # stable at the periodic speeds of the time response (1.0, 1.6: docs/theory.md §9), unstable at 1.2 and 1.4
    for w, expect in ((1.0, "stable"), (1.2, "unstable"), (1.4, "unstable")):
        i = int(np.argmin(np.abs(ds.speed.values - w)))
        assert abs(float(ds.speed[i]) - w) < 0.02
        assert str(ds.stability.values[i]) == expect, w
    arc = ds.arc_length.values
    assert np.all(np.diff(arc) > 0)


def test_branch_dataset_schema_and_roundtrip(default_branch, tmp_path):
    ds = default_branch
    for name in (
        "speed",
        "rotor_max",
        "stator_max",
        "contact_fraction",
        "stability",
        "tangent_speed",
        "max_multiplier_modulus",
    ):
        assert ds[name].dims == ("arc_length",), name
    assert ds.fourier_cos.dims == ("arc_length", "dof", "harmonic")
    assert ds.multiplier_x.dims == ("arc_length", "multiplier") and ds.exponent_x.dims == ("arc_length", "multiplier")
    assert ds.bifurcation_type.dims == ("bifurcation",)
    assert set(ds.bifurcation_type.values.astype(str)) <= {"fold", "branch-point", "period-doubling", "neimark-sacker"}
    assert ds.speed.attrs["units"] == "1" and "Omega / omega_ref" in ds.speed.attrs["normalisation"]
    assert ds.rotor_max.attrs["units"] == "1" and "clearance" in ds.rotor_max.attrs["normalisation"]
    for key in (
        "harmonics",
        "aft_samples",
        "stability_method",
        "ds_max",
        "stop_reason",
        "stop_speed",
        "config_toml",
        "rubdyn_version",
    ):
        assert key in ds.attrs, key
    assert np.all(np.isnan(ds.wing_max.values))  # no wing in rotor-stator
    path = rubdyn.write_netcdf(ds, tmp_path / "branch.nc")
    back = xr.open_dataset(path, engine="h5netcdf")
    np.testing.assert_array_equal(back.speed.values, ds.speed.values)
    assert list(back.stability.values.astype(str)) == list(ds.stability.values.astype(str))
    assert rubdyn.config_from_dataset(back).formulation == "rotor-stator"
    # a branch point is a guess for a one-point solve
    point = rubdyn.harmonic_balance(
        rubdyn.config_from_dataset(back), float(back.speed[-1]), harmonics=10, guess=back.isel(arc_length=-1)
    )
    assert point.attrs["newton_iterations"] <= 1


def test_descending_range_and_predictors_agree():
    """2.0 -> 1.7 with the tangent and the secant predictor: the same curve (distance between curves)."""
    cfg = rubdyn.Config(formulation="rotor-stator")
    a = rubdyn.continuation(cfg, 2.0, 1.7, harmonics=8, stability="none", predictor="tangent", ds_max=0.02)
    b = rubdyn.continuation(cfg, 2.0, 1.7, harmonics=8, stability="none", predictor="secant", ds_max=0.02)
    for ds in (a, b):
        assert ds.attrs["stop_kind"] == "reached-stop"
        assert ds.speed.values[0] == 2.0 and ds.speed.values[-1] == 1.7
    # no fold here: compare rotor_max(speed) by interpolation
    wa, ra = a.speed.values[::-1], a.rotor_max.values[::-1]
    rb = np.interp(wa, b.speed.values[::-1], b.rotor_max.values[::-1])
    assert np.abs(ra - rb).max() < 1e-3 * ra.max()  # interpolation between different step placements


def test_harmonic_check_reports_changes():
    cfg = rubdyn.Config(formulation="rotor-stator", contact=dict(clearance=FAR))
    lin = rubdyn.continuation(cfg, 0.5, 0.8, harmonics=3, check_harmonics=True, stability="none")
    assert lin.attrs["harmonic_check_harmonics"] == 6
    assert lin.attrs["harmonic_check_max_change"] < 1e-10  # a linear response has no higher harmonics
    rub = rubdyn.continuation(
        rubdyn.Config(formulation="rotor-stator"), 1.9, 2.0, harmonics=5, check_harmonics=True, stability="none"
    )
    change = rub.max_amplitude_change.values
    assert np.all(np.isfinite(change))
    assert 1e-8 < rub.attrs["harmonic_check_max_change"] < 1e-2
    assert np.allclose(rub.speed_refined.values, rub.speed.values, atol=1e-2)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        (dict(start=1.0, stop=1.0), "differ"),
        (dict(start=-1.0), "start"),
        (dict(stop=math.nan), "stop"),
        (dict(ds=1.0, ds_max=0.1), r"ds must be within \[ds_min, ds_max\]"),
        (dict(ds_max=-1.0), "ds_max"),
        (dict(predictor="quadratic"), "predictor"),
        (dict(stability="energy"), "stability"),
        (dict(max_points=1), "max_points"),
        (dict(harmonics=0), "harmonics"),
        (dict(quadrature="simpson"), "quadrature"),
    ],
)
def test_bad_input_is_a_config_error(kwargs, needle):
    args = dict(start=0.2, stop=0.5)
    args.update(kwargs)
    with pytest.raises(rubdyn.ConfigError, match=needle):
        rubdyn.continuation(rubdyn.Config(), args.pop("start"), args.pop("stop"), **args)


def test_point_limit_stops_with_reason():
    ds = rubdyn.continuation(
        rubdyn.Config(formulation="rotor-stator"), 0.2, 2.0, harmonics=3, max_points=5, stability="none"
    )
    assert ds.sizes["arc_length"] == 5
    assert ds.attrs["stop_kind"] == "max-points" and "point limit" in ds.attrs["stop_reason"]
    assert ds.attrs["stopped_early"] == 1 and ds.attrs["stop_speed"] == float(ds.speed[-1])


def test_uniform_quadrature_follows_the_same_branch():
    cfg = rubdyn.Config(formulation="rotor-stator")
    ev = rubdyn.continuation(cfg, 2.0, 1.7, harmonics=8, stability="none", ds_max=0.02)
    un = rubdyn.continuation(
        cfg, 2.0, 1.7, harmonics=8, stability="none", quadrature="uniform", samples=512, ds_max=0.02
    )
    assert un.attrs["stop_kind"] == "reached-stop" and un.attrs["quadrature"] == "uniform"
    r = np.interp(ev.speed.values[::-1], un.speed.values[::-1], un.rotor_max.values[::-1])
    assert np.abs(r - ev.rotor_max.values[::-1]).max() < 5e-3 * ev.rotor_max.values.max()


def test_continuation_name_is_the_function_after_the_module_is_imported():
    """``rubdyn.continuation`` stays the function: its module is ``rubdyn.hb.continuation``."""
    import rubdyn.hb.continuation  # noqa: F401  (importing the module must not shadow the function)

    assert rubdyn.continuation is cont.continuation
    ds = rubdyn.continuation(
        rubdyn.Config(formulation="rotor-stator", contact=dict(clearance=FAR)), 0.5, 0.6, harmonics=2, stability="none"
    )
    assert ds.attrs["stop_kind"] == "reached-stop"
