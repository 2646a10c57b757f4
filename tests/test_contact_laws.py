"""Contact-law options beyond the paper (docs/theory.md §4.2-§4.4): Hertz exponent, no-pull contact damping, sliding friction.

Oracles: the independent complex-arithmetic law of `oracles.reference`, central
differences for the Jacobians, scipy's DOP853 on the reference equations,
harmonic balance against time integration, and the limits in which a law
must reduce to the paper's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import rubdyn
from oracles.common import EXAMPLES
from oracles.reference import reference_contact, reference_rhs
from rubdyn import model
from rubdyn.config.schema import config_from_dict
from rubdyn.errors import ConfigError
from rubdyn.hb import problem as hb

LAWS = {
    "paper": dict(),
    "hertz": dict(exponent=1.5),
    "no-pull": dict(damping=0.5),
    "paper-damping": dict(damping=0.5, damping_law="paper"),
    "hertz-no-pull": dict(exponent=1.3, damping=0.3),
    "sliding": dict(friction_law="sliding", radius=0.5, slip_regularisation=0.3),
    "sliding-hertz-no-pull": dict(
        friction_law="sliding", radius=0.5, slip_regularisation=0.3, damping=0.4, exponent=1.3
    ),
}


def _state(rng, n):
    q = rng.normal(size=2 * n) * 2.0
    q[0] += 3.0  # mostly in contact (h = 2)
    return q


@pytest.mark.parametrize("law", sorted(LAWS))
def test_force_matches_the_reference_law(law):
    """The compiled law equals the reference's complex formula wherever contact holds, and contact holds where the reference pushes."""
    cfg = rubdyn.Config(formulation="coupled", contact=LAWS[law], rotor=dict(offset=(0.1, 0.05)))
    sys = model.build(cfg)
    n = sys.n_dof
    ref = reference_contact(cfg)
    rng = np.random.default_rng(7)
    seen = 0
    for k in range(200):
        q = _state(rng, n)
        phi, w = 0.37 * k, 1.3
        c, s = math.cos(phi), math.sin(phi)
        expected = ref(phi, w, q[0] + 1j * q[1], q[2] + 1j * q[3], q[n] + 1j * q[n + 1], q[n + 2] + 1j * q[n + 3])
        on = model.in_contact_cs(q, n, c, s, w, sys.stations[0])
        assert on == (expected != 0.0)
        if on:
            fx, fy = model.contact_force_cs(q, n, c, s, w, sys.stations[0])
            assert abs(complex(fx, fy) - expected) <= 1e-12 * max(1.0, abs(expected))
            seen += 1
    assert seen > 50


@pytest.mark.parametrize("formulation", ["rotor-stator", "coupled"])
@pytest.mark.parametrize("law", sorted(LAWS))
def test_jacobian_and_speed_derivative_match_finite_differences(law, formulation):
    """`contact_jacobian_cs` (what HB and Floquet use) against central differences of the force, and its
    returned ``df/dOmega`` against scaling every velocity and the speed together."""
    cfg = rubdyn.Config(formulation=formulation, contact=LAWS[law], rotor=dict(offset=(0.3, -0.2)))
    sys = model.build(cfg)
    n = sys.n_dof
    rng = np.random.default_rng(3)
    for k in range(20):
        q = _state(rng, n)
        c, s, w = math.cos(0.7 * k), math.sin(0.7 * k), 1.3
        J = np.zeros((2, 2 * n))
        dfw = np.array(model.contact_jacobian_cs(q, n, c, s, w, sys.stations[0], J))
        fd = np.zeros_like(J)
        for j in range(2 * n):
            e = np.zeros(2 * n)
            e[j] = 1e-6
            plus = np.array(model.contact_force_cs(q + e, n, c, s, w, sys.stations[0]))
            minus = np.array(model.contact_force_cs(q - e, n, c, s, w, sys.stations[0]))
            fd[:, j] = (plus - minus) / 2e-6
        assert np.abs(J - fd).max() < 1e-7 * max(1.0, np.abs(J).max())
        eps = 1e-6
        up, down = q.copy(), q.copy()
        up[n:] *= 1 + eps
        down[n:] *= 1 - eps
        fdw = (
            np.array(model.contact_force_cs(up, n, c, s, w * (1 + eps), sys.stations[0]))
            - np.array(model.contact_force_cs(down, n, c, s, w * (1 - eps), sys.stations[0]))
        ) / (2 * eps * w)
        assert np.abs(dfw - fdw).max() < 1e-7 * max(1.0, np.abs(fdw).max())


TRANSIENTS = {
    # name: (config, speed, periods)
    "rotor-stator-no-pull": (dict(formulation="rotor-stator", contact=dict(damping=0.5)), 1.6, 40),
    "rotor-stator-paper-damping": (
        dict(formulation="rotor-stator", contact=dict(damping=0.5, damping_law="paper")),
        1.6,
        40,
    ),
    "rotor-stator-hertz": (dict(formulation="rotor-stator", contact=dict(exponent=1.5)), 1.3, 40),
    "coupled-all-options": (
        dict(
            formulation="coupled",
            rotor=dict(stiffness_xy=(1.2, 0.8), offset=(0.2, 0.1)),
            contact=dict(friction_law="sliding", radius=3.0, exponent=1.3, damping=0.2),
        ),
        2.0,
        30,
    ),
}


@pytest.mark.parametrize("case", sorted(TRANSIENTS))
def test_transient_matches_scipy(case):
    """A transient from rest with many contact switches, against scipy's DOP853 on the reference equations."""
    kwargs, speed, periods = TRANSIENTS[case]
    solver = dict(
        rtol=1e-11,
        atol=1e-13,
        transient_periods=0,
        max_transient_periods=0,
        record_periods=periods,
        samples_per_period=16,
        initial="rest",
    )
    cfg = rubdyn.Config(**kwargs, solver=solver)
    ds = rubdyn.simulate(cfg, speed)
    assert ds.attrs["status"] == "ok"
    assert ds.attrs["n_events"] > 10
    X = np.stack([ds[v].values for v in ds.state.values], axis=1)
    t = ds.time.values
    sol = solve_ivp(reference_rhs(cfg, speed), (0.0, t[-1]), X[0], method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t)
    assert sol.success
    n = X.shape[1] // 2
    err = np.abs(sol.y.T - X)[:, :n].max() / np.abs(X[:, :n]).max()
    assert err < 1e-6


def test_slip_reversal_matches_scipy():
    """Sliding friction through slip reversals: the rotor thrown into backward whirl against the stator (slip
    ``R Omega + v_t`` changes sign many times), against scipy on the reference equations."""
    solver = dict(
        rtol=1e-11, atol=1e-13, transient_periods=0, max_transient_periods=0, record_periods=6, samples_per_period=64
    )
    R = 2.0
    cfg = rubdyn.Config(
        formulation="rotor-stator",
        stator=dict(damping_convention="modal"),
        contact=dict(friction_law="sliding", radius=R, slip_regularisation=0.05),
        solver=solver,
    )
    y0 = np.array([0.0, 3.5, 0.0, 0.0, 8.0, 0.0, 0.0, 0.0])  # in contact, whirling backward at 8
    ds = rubdyn.simulate(cfg, 1.3, state0=y0)
    X = np.stack([ds[v].values for v in ds.state.values], axis=1)
    t = ds.time.values
    sol = solve_ivp(reference_rhs(cfg, 1.3), (0.0, t[-1]), X[0], method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t)
    assert np.abs(sol.y.T - X)[:, :4].max() < 1e-6 * np.abs(X[:, :4]).max()
    on = ds.contact.values == 1
    d = ds.gap_x.values + 1j * ds.gap_y.values
    dv = (ds.rotor_vx.values - ds.stator_vx.values) + 1j * (ds.rotor_vy.values - ds.stator_vy.values)
    slip = R * 1.3 + (np.conj(d / np.abs(d)) * dv).imag
    assert (on & (slip < -0.1)).sum() > 10 and (on & (slip > 0.1)).sum() > 10


def test_no_pull_force_never_pulls_and_the_paper_law_does():
    """Under ``no-pull`` the normal force in contact is >= 0 and contact ends before |d| = h; eq. 2 literally pulls."""
    solver = dict(
        transient_periods=0, max_transient_periods=0, record_periods=60, samples_per_period=256, initial="rest"
    )
    runs = {
        law: rubdyn.simulate(
            rubdyn.Config(formulation="rotor-stator", contact=dict(damping=0.5, damping_law=law), solver=solver), 1.6
        )
        for law in ("no-pull", "paper")
    }
    for law, ds in runs.items():
        on = ds.contact.values == 1
        assert on.sum() > 100
        dist = np.hypot(ds.gap_x.values, ds.gap_y.values)
        if law == "no-pull":
            assert ds.normal_force.values[on].min() >= 0.0
            assert np.any((dist > 2.0) & ~on)  # separated while |d| > h: the force fell to zero first
        else:
            assert ds.normal_force.values[on].min() < -0.05
            assert np.array_equal(on, dist > 2.0)


def test_sliding_law_is_the_paper_law_when_the_rotor_surface_speed_dominates():
    """``R Omega`` far above the whirl velocity: the smooth sign is 1 and both laws give the same orbit."""
    base = dict(formulation="rotor-stator", solver=dict(rtol=1e-10, atol=1e-12))
    paper = rubdyn.simulate(rubdyn.Config(**base), 1.6)
    sliding = rubdyn.simulate(rubdyn.Config(**base, contact=dict(friction_law="sliding", radius=1e4)), 1.6)
    a = paper.rotor_x.values + 1j * paper.rotor_y.values
    b = sliding.rotor_x.values + 1j * sliding.rotor_y.values
    assert paper.attrs["contact_fraction"] > 0.05
    assert np.abs(a - b).max() < 1e-7 * np.abs(a).max()


def test_sliding_friction_reverses_in_backward_whirl_and_bounds_the_dry_whip():
    """Modal stator damping at 1.33 (1.32-1.34 all run away): the paper's fixed (1 + i mu) drives a dry-whip runaway. With sliding friction and a
    small rotor radius the backward whirl makes the slip R Omega + v_t negative, the friction turns round, and the
    motion stays bounded."""
    base = dict(formulation="rotor-stator", stator=dict(damping_convention="modal"))
    paper = rubdyn.simulate(rubdyn.Config(**base), 1.33)
    assert paper.attrs["status"] == "runaway"
    R = 2.0
    solver = dict(
        transient_periods=0, max_transient_periods=0, record_periods=400, samples_per_period=64, initial="rest"
    )
    ds = rubdyn.simulate(rubdyn.Config(**base, contact=dict(friction_law="sliding", radius=R), solver=solver), 1.33)
    assert ds.attrs["status"] == "ok"
    assert np.abs(ds.rotor_x.values + 1j * ds.rotor_y.values).max() < 20.0
    on = ds.contact.values == 1
    d = ds.gap_x.values + 1j * ds.gap_y.values
    u = d / np.abs(d)
    dv = (ds.rotor_vx.values - ds.stator_vx.values) + 1j * (ds.rotor_vy.values - ds.stator_vy.values)
    slip = R * 1.33 + (np.conj(u) * dv).imag
    tangential = (np.conj(u) * (ds.contact_force_x.values + 1j * ds.contact_force_y.values)).imag
    backward = on & (slip < -0.1)
    forward = on & (slip > 0.1)
    assert backward.sum() > 20 and forward.sum() > 20
    # the paper law's tangential component is mu f_n > 0 always; here it follows the slip
    assert np.all(tangential[forward] > 0.0)
    assert np.all(tangential[backward] < 0.0)


HB_CASES = {
    "hertz": (dict(formulation="rotor-stator", contact=dict(exponent=1.5)), 1.6),
    "sliding": (
        dict(formulation="rotor-stator", contact=dict(friction_law="sliding", radius=1.0, slip_regularisation=0.05)),
        1.6,
    ),
    "no-pull": (dict(formulation="rotor-stator", contact=dict(damping=0.5)), 1.8),
    "coupled-all-options": (
        dict(
            formulation="coupled",
            wing=dict(zeta=0.02),
            contact=dict(friction_law="sliding", radius=3.0, exponent=1.3, damping=0.2),
        ),
        2.0,
    ),
}


@pytest.mark.parametrize("case", sorted(HB_CASES))
def test_harmonic_balance_matches_time_integration(case):
    """The same law in HB (AFT over the located arcs, with the no-pull arcs cut where f_n = 0) and in time integration."""
    kwargs, speed = HB_CASES[case]
    cfg = rubdyn.Config(**kwargs, solver=dict(rtol=1e-10, atol=1e-12, steady_tol=1e-9))
    ti = rubdyn.simulate(cfg, speed)
    assert ti.attrs["steady_converged"]
    res = rubdyn.harmonic_balance(cfg, speed, harmonics=40)
    assert res.attrs["converged"]
    assert res.attrs["stability"] == "stable"  # time integration converged to it
    series = hb.time_series(res, samples_per_period=cfg.solver.samples_per_period)
    scale = np.abs(ti.rotor_x.values + 1j * ti.rotor_y.values).max()
    for part in ("rotor", "stator"):
        a = (
            ti[f"{part}_x"].values[: cfg.solver.samples_per_period]
            + 1j * ti[f"{part}_y"].values[: cfg.solver.samples_per_period]
        )
        b = series[f"{part}_x"].values + 1j * series[f"{part}_y"].values
        assert np.abs(a - b).max() < 2e-5 * scale
    assert res.attrs["contact_fraction"] == pytest.approx(
        ti.attrs["contact_fraction"], abs=2.0 / cfg.solver.samples_per_period
    )
    # both are maxima over samples (64 per period in time, the AFT grid in HB)
    assert res.attrs["normal_force_max"] == pytest.approx(ti.attrs["normal_force_max"], rel=5e-2)


def test_no_pull_multipliers_need_no_jump_where_the_force_falls_to_zero():
    """Floquet with no-pull damping: the arc is cut where f_n = 0 and only the entry carries a saltation; against a
    shooting monodromy of the time integrator."""
    cfg = rubdyn.Config(formulation="rotor-stator", contact=dict(damping=0.5))
    ds = rubdyn.harmonic_balance(cfg, 2.0, harmonics=40)
    prob = hb.make_problem(cfg, 40)
    Q = hb.coefficients(ds)
    geometric, _ = prob.arcs(Q)
    pushing, _ = prob.arcs(Q, 2.0)
    assert pushing[0][0] == pytest.approx(geometric[0][0]) and pushing[0][1] < geometric[0][1] - 0.01
    one = cfg.replace(
        solver=dict(
            rtol=1e-12, atol=1e-14, transient_periods=0, max_transient_periods=0, record_periods=1, samples_per_period=4
        )
    )
    y0 = hb.state_at(prob, Q, 2.0)
    m = y0.size
    J = np.zeros((m, m))
    for j in range(m):
        e = np.zeros(m)
        e[j] = 1e-6
        J[:, j] = (
            rubdyn.simulate(one, 2.0, state0=y0 + e).state_final.values
            - rubdyn.simulate(one, 2.0, state0=y0 - e).state_final.values
        ) / 2e-6
    from rubdyn.hb import stability as stability

    assert np.abs(stability.monodromy(prob, Q, 2.0) - J).max() < 1e-3


def test_a_sweep_and_a_branch_run_with_every_option_on():
    cfg = rubdyn.Config(
        formulation="rotor-stator",
        rotor=dict(stiffness_xy=(0.9, 1.1)),
        contact=dict(friction_law="sliding", radius=5.0, exponent=1.5, damping=0.1),
        solver=dict(transient_periods=100, record_periods=20),
    )
    sw = rubdyn.sweep(cfg, speeds=[1.7, 1.8, 1.9], direction="down")
    assert set(sw.regime.values.ravel()) <= {
        "periodic-partial-rub",
        "quasi-periodic",
        "chaotic",
        "no-contact",
        "full-annular-rub",
    }
    assert np.all(sw.normal_force_max.values > 0)
    br = rubdyn.continuation(cfg, 1.9, 1.7, harmonics=12)
    assert br.sizes["arc_length"] > 5
    assert br.attrs["stop_kind"] == "reached-stop"


@settings(max_examples=40, deadline=None)
@given(
    key=st.sampled_from(["exponent", "radius", "slip_regularisation"]),
    value=st.one_of(st.floats(-10, 0.999), st.floats(3.001, 1e3), st.sampled_from([math.nan, math.inf])),
)
def test_bad_contact_options_are_named(key, value):
    if key != "exponent" and 0 < value <= (10.0 if key == "slip_regularisation" else math.inf) and math.isfinite(value):
        return
    with pytest.raises(ConfigError, match=rf"contact\.{key}"):
        config_from_dict({"contact": {key: value}})


@pytest.mark.parametrize("key, value", [("friction_law", "coulomb"), ("damping_law", "viscous")])
def test_unknown_law_names_the_choices(key, value):
    with pytest.raises(ConfigError, match=rf"contact\.{key}.*'paper'"):
        config_from_dict({"contact": {key: value}})


def test_cli_and_files_name_the_options_in_use(cli, tmp_path):
    import xarray as xr

    example = EXAMPLES / "options.toml"
    res = cli("simulate", example, "--speed", "1.8", "--out", "run.nc", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    for phrase in ("Hertz exponent 1.5", "contact damping 0.1 (no-pull)", "sliding friction, R = 5", "rotor supports"):
        assert phrase in res.stdout
    ds = xr.open_dataset(tmp_path / "run.nc", engine="h5netcdf")
    assert "sliding friction" in ds.attrs["model_options"]
    assert rubdyn.config_from_dataset(ds) == rubdyn.load_config(example)
    assert rubdyn.Config().options() == []


@pytest.mark.parametrize("law", sorted(LAWS))
@pytest.mark.parametrize("formulation", ["rotor-stator", "coupled"])
def test_switch_value_reads_only_the_components_it_declares(law, formulation):
    """`switch_components` covers what `switch_value` reads: other values in every later component leave it unchanged.

    The integrator locates switches on a dense output that interpolates only
    those components, so a component read beyond them would be stale.
    """
    cfg = rubdyn.Config(formulation=formulation, contact=LAWS[law], rotor=dict(offset=(0.1, 0.05)))
    sys = model.build(cfg)
    n = sys.n_dof
    used = model.contact.switch_components(n, sys.stations[0])
    rng = np.random.default_rng(11)
    for k in range(50):
        y = _state(rng, n)
        partial = y.copy()
        partial[used:] = rng.normal(size=y.size - used) * 10.0
        expected = model.contact.switch_value(0.21 * k, y, n, 1.3, sys.stations[0])
        assert model.contact.switch_value(0.21 * k, partial, n, 1.3, sys.stations[0]) == expected
        assert math.isfinite(expected)
