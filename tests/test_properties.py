"""Structural properties of the solutions: energy balance, rotation symmetry,
the paper formulation's reduction to the no-wing case, runaway reporting."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rubdyn
from oracles.common import TIGHT, rel_err, rotor, stator
from oracles.reference import reference_contact

# --------------------------------------------------------------------------
# energy balance over a steady period
# --------------------------------------------------------------------------


def steady_window(cfg_kwargs, speed, samples):
    """Reach the steady state, then record exactly one (multi-)period at ``samples`` points per period."""
    solver = dict(rtol=1e-11, atol=1e-13, steady_tol=1e-10, record_periods=1, samples_per_period=16)
    ds = rubdyn.simulate(rubdyn.Config(**cfg_kwargs, solver=solver), speed)
    assert ds.attrs["status"] == "ok"
    assert ds.attrs["steady_converged"], ds.attrs["steady_residual"]
    m = ds.attrs["steady_period_multiple"]
    solver.update(transient_periods=0, max_transient_periods=0, record_periods=m, samples_per_period=samples)
    cfg = rubdyn.Config(**cfg_kwargs, solver=solver)
    window = rubdyn.simulate(cfg, speed, state0=ds.state_final.values)
    assert window.attrs["status"] == "ok"
    return cfg, window, m * 2.0 * math.pi / speed


ENERGY_CASES = {
    # name: (config, speed, relative tolerance)
    "rotor-stator-1.6": (dict(formulation="rotor-stator"), 1.6, 1e-6),
    "rotor-stator-2.0": (dict(formulation="rotor-stator"), 2.0, 1e-6),
    "rotor-stator-2.0-modal-offset": (
        dict(
            formulation="rotor-stator",
            stator=dict(damping_convention="modal", offset=(0.4, 0.9)),
            contact=dict(friction=0.05),
        ),
        2.0,
        1e-6,
    ),
    "coupled-2.0": (dict(formulation="coupled"), 2.0, 1e-6),
    "coupled-2.0-damped-wing": (dict(formulation="coupled", wing=dict(zeta=0.02)), 2.0, 1e-6),
    # contact damping: the normal force jumps at contact entry, so the
    # periodic trapezoid rule is only first order there (1e-5 at 8192 samples)
    "rotor-stator-1.8-contact-damping-no-pull": (
        dict(formulation="rotor-stator", contact=dict(damping=0.5)),
        1.8,
        1e-4,
    ),
    "rotor-stator-1.6-contact-damping-paper": (
        dict(formulation="rotor-stator", contact=dict(damping=0.5, damping_law="paper")),
        1.6,
        1e-4,
    ),
    "coupled-2.0-contact-damping": (
        dict(formulation="coupled", wing=dict(zeta=0.02), contact=dict(damping=0.2)),
        2.0,
        1e-4,
    ),
    # options beyond the paper (docs/theory.md §4.2-§4.4, §12)
    "rotor-stator-1.6-hertz": (dict(formulation="rotor-stator", contact=dict(exponent=1.5)), 1.6, 1e-6),
    "rotor-stator-1.6-sliding": (
        dict(formulation="rotor-stator", contact=dict(friction_law="sliding", radius=1.0, slip_regularisation=0.05)),
        1.6,
        1e-6,
    ),
    "coupled-2.0-sliding-hertz-damping": (
        dict(
            formulation="coupled",
            wing=dict(zeta=0.02),
            contact=dict(friction_law="sliding", radius=3.0, exponent=1.3, damping=0.2),
        ),
        2.0,
        1e-4,
    ),
    "rotor-stator-1.8-anisotropic": (
        dict(
            formulation="rotor-stator",
            rotor=dict(stiffness_xy=(0.8, 1.2), damping_xy=(1.5, 0.5)),
            stator=dict(stiffness_xy=(1.1, 0.9), damping_xy=(0.7, 1.3)),
        ),
        1.8,
        1e-6,
    ),
    "coupled-2.0-anisotropic": (
        dict(formulation="coupled", wing=dict(zeta=0.02), rotor=dict(stiffness_xy=(1.2, 0.8), damping_xy=(1.0, 2.0))),
        2.0,
        1e-6,
    ),
}


@pytest.mark.parametrize("case", sorted(ENERGY_CASES))
def test_energy_balance_over_a_period(case):
    """Power of the unbalance = dissipation of the supports' dampers + work the contact force takes.

    The contact force comes from the independent `oracles.reference.reference_contact`,
    so the balance checks the integrated trajectory against the law as written there.
    """
    kwargs, speed, tol = ENERGY_CASES[case]
    cfg, ds, period = steady_window(kwargs, speed, samples=8192)
    assert 0.0 < ds.attrs["contact_fraction"] < 1.0  # partial rub
    t = ds.time.values
    rr, rs, vr, vs = (
        rotor(ds),
        stator(ds),
        ds.rotor_vx.values + 1j * ds.rotor_vy.values,
        ds.stator_vx.values + 1j * ds.stator_vy.values,
    )
    vw = ds.wing_vy.values if "wing_vy" in ds else np.zeros_like(t)

    zr = cfg.rotor.zeta
    gk, gm, zs = cfg.stator.stiffness_ratio, cfg.stator.mass_ratio, cfg.stator.zeta
    cs = 2 * zs * math.sqrt(gk) if cfg.stator.damping_convention == "paper" else 2 * zs * math.sqrt(gk * gm)
    cw = 2 * cfg.wing.zeta * math.sqrt(cfg.wing.stiffness_ratio * cfg.wing.mass_ratio)
    c = cfg.contact
    assert cfg.rotor.eps_r == 0  # then d' = v_r - v_s

    def damper(coef, factors, v):  # dissipation of a support damper with per-axis factors
        return coef * (factors[0] * v.real**2 + factors[1] * v.imag**2)

    # power of the unbalance force on the rotor (absolute rotor velocity in both formulations)
    force = speed**2 * cfg.rotor.eps_m * np.exp(1j * speed * t)
    p_in = np.real(np.conj(force) * vr)
    # dampers act on the velocity relative to their support (the wing in 'coupled')
    support_v = 1j * vw if cfg.formulation == "coupled" else 0.0
    p_damp = (
        damper(2 * zr, cfg.rotor.damping_xy, vr - support_v)
        + damper(cs, cfg.stator.damping_xy, vs - support_v)
        + cw * vw**2
    )
    # contact: f_c acts with - on the rotor, + on the stator
    law = np.vectorize(reference_contact(cfg), otypes=[complex])
    f_c = law(speed * t, speed, rr, rs, vr, vs)
    dd = vr - vs
    d = rr - rs - cfg.stator.eps_s
    pen = np.maximum(np.abs(d) - c.clearance, 0.0)
    p_contact = -np.real(np.conj(f_c) * dd)  # power the contact force puts into rotor + stator
    # d/dt of the contact potential gc pen^(e+1)/(e+1)
    p_elastic = c.stiffness_ratio * pen**c.exponent * np.real(np.conj(np.where(pen > 0, d / np.abs(d), 0)) * dd)

    def integral(p):  # periodic trapezoid rule (samples cover [t0, t0 + period) uniformly)
        assert p.size * (t[1] - t[0]) == pytest.approx(period, rel=1e-12)
        return float(p.mean() * period)

    e_in, e_damp, e_contact, e_elastic = (integral(p) for p in (p_in, p_damp, p_contact, p_elastic))
    assert e_in > 0 and e_damp > 0
    assert e_contact < 0  # the rub dissipates here
    assert abs(e_elastic) < 1e-6 * e_in
    assert abs(e_in + e_contact - e_damp) < tol * e_in, (e_in, e_damp, e_contact)


# --------------------------------------------------------------------------
# rotation symmetry of the no-wing case
# --------------------------------------------------------------------------

BASE_OFFSETS = dict(eps_m=0.9 * np.exp(1.2j), eps_r=0.3 * np.exp(0.5j), eps_s=1.0 * np.exp(1.9j))


def rotated_run(angle, speed):
    rot = np.exp(1j * angle)
    pair = lambda z: (float((z * rot).real), float((z * rot).imag))  # noqa: E731
    cfg = rubdyn.Config(
        formulation="rotor-stator",
        rotor=dict(unbalance=pair(BASE_OFFSETS["eps_m"]), offset=pair(BASE_OFFSETS["eps_r"])),
        stator=dict(offset=pair(BASE_OFFSETS["eps_s"])),
        # a fixed transient, so that every rotated run records the same window
        solver=dict(**TIGHT, transient_periods=150, max_transient_periods=150, record_periods=3, samples_per_period=64),
    )
    ds = rubdyn.simulate(cfg, speed)
    assert ds.attrs["status"] == "ok"
    return ds


_REFERENCE: dict[float, object] = {}


def reference_run(speed):
    if speed not in _REFERENCE:
        _REFERENCE[speed] = rotated_run(0.0, speed)
    return _REFERENCE[speed]


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    angle=st.floats(min_value=-math.pi, max_value=math.pi, allow_nan=False),
    speed=st.sampled_from([0.5, 1.0, 1.6, 2.0]),
)
def test_rotating_all_offsets_rotates_the_solution(angle, speed):
    base = reference_run(speed)
    ds = rotated_run(angle, speed)
    rot = np.exp(1j * angle)
    np.testing.assert_array_equal(ds.time.values, base.time.values)
    assert rel_err(rotor(ds), rot * rotor(base)) < 1e-6
    assert rel_err(stator(ds), rot * stator(base), scale=np.abs(rotor(base)).max()) < 1e-6
    assert ds.attrs["contact_fraction"] == pytest.approx(base.attrs["contact_fraction"], abs=2.0 / ds.sizes["time"])
    assert ds.attrs["rotor_max"] == pytest.approx(base.attrs["rotor_max"], rel=1e-6)


def test_rotation_cases_include_rub():
    assert reference_run(1.6).attrs["contact_fraction"] > 0
    assert reference_run(1.0).attrs["contact_fraction"] > 0


# --------------------------------------------------------------------------
# the 'paper' formulation is the no-wing motion relative to the wing
# --------------------------------------------------------------------------


@pytest.mark.parametrize("speed", [0.5, 0.75, 1.0, 1.6, 2.0])
def test_paper_relative_motion_is_rotor_stator(speed):
    solver = dict(**TIGHT, transient_periods=150, max_transient_periods=150, record_periods=3, samples_per_period=64)
    paper = rubdyn.simulate(rubdyn.Config(formulation="paper", solver=solver), speed)
    plain = rubdyn.simulate(rubdyn.Config(formulation="rotor-stator", solver=solver), speed)
    assert paper.attrs["status"] == plain.attrs["status"] == "ok"
    np.testing.assert_array_equal(paper.time.values, plain.time.values)
    w, vw = paper.wing_y.values, paper.wing_vy.values
    u_r = paper.rotor_x.values + 1j * (paper.rotor_y.values - w)
    u_s = paper.stator_x.values + 1j * (paper.stator_y.values - w)
    v_r = paper.rotor_vx.values + 1j * (paper.rotor_vy.values - vw)
    v_s = paper.stator_vx.values + 1j * (paper.stator_vy.values - vw)
    assert rel_err(u_r, rotor(plain)) < 1e-6
    assert rel_err(u_s, stator(plain), scale=np.abs(u_r).max()) < 1e-6
    assert rel_err(v_r, plain.rotor_vx.values + 1j * plain.rotor_vy.values) < 1e-6
    assert rel_err(v_s, plain.stator_vx.values + 1j * plain.stator_vy.values, scale=np.abs(v_r).max()) < 1e-6
    # the contact only sees the relative motion
    assert paper.attrs["contact_fraction"] == plain.attrs["contact_fraction"]
    if speed >= 1.0:
        assert plain.attrs["contact_fraction"] > 0


# --------------------------------------------------------------------------
# runaway (friction-driven dry whip) reporting
# --------------------------------------------------------------------------


def deep_contact_growth(mu, gc=20.0, gm=0.5, gk=2.0, zr=0.05, cs=0.1 * math.sqrt(2.0)):
    """Most unstable eigenvalue of the rotor-stator system deep in contact (f_c ~ (1 + i mu) gc d)."""
    k = (1 + 1j * mu) * gc
    M = np.diag([1.0, gm]).astype(complex)
    C = np.diag([2 * zr, cs]).astype(complex)
    K = np.array([[1 + k, -k], [-k, gk + k]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam = np.linalg.eigvals(A)
    return lam[np.argmax(lam.real)]


def test_deep_contact_eigenvalue_matches_theory():
    lam = deep_contact_growth(0.1)
    assert lam.real == pytest.approx(0.26, abs=0.01)
    assert lam.imag == pytest.approx(-7.95, abs=0.01)  # backward whirl
    assert deep_contact_growth(0.02).real < 0  # below mu ~ 0.03: no dry whip


@pytest.mark.parametrize(
    "formulation, speed, sections, mu",
    [
        ("rotor-stator", 1.0, dict(solver=dict(initial="linear")), 0.1),
        ("rotor-stator", 0.5, dict(contact=dict(clearance=0.01, friction=0.3)), 0.3),
        ("coupled", 1.0, dict(contact=dict(clearance=0.01, friction=0.3)), 0.3),
        ("paper", 2.0, dict(contact=dict(clearance=0.01, friction=0.3)), 0.3),
    ],
)
def test_runaway_is_reported(formulation, speed, sections, mu):
    cfg = rubdyn.Config(formulation=formulation, **sections)
    ds = rubdyn.simulate(cfg, speed)
    a = ds.attrs
    assert a["status"] == "runaway"
    assert ds.sizes["time"] == 0
    assert a["record_periods"] == 0
    assert math.isnan(a["rotor_max"]) and math.isnan(a["stator_max"]) and math.isnan(a["contact_fraction"])
    assert np.all(np.isnan(ds.state_final.values))
    assert not a["steady_converged"]
    assert 0.0 < a["runaway_onset_time"] < a["runaway_time"] == a["status_time"]
    assert "runaway" in a["message"]
    # growth from 1 % of the runaway amplitude to the runaway amplitude at the deep-contact rate
    rate = math.log(100.0) / (a["runaway_time"] - a["runaway_onset_time"])
    if formulation == "rotor-stator":
        assert rate == pytest.approx(deep_contact_growth(mu).real, rel=0.1)
    else:
        assert rate > 0.5 * deep_contact_growth(mu).real


def test_runaway_time_of_the_linear_start_at_resonance():
    """A quick check by the developers saw this run away at t ~ 23; keep it from drifting silently."""
    ds = rubdyn.simulate(rubdyn.Config(formulation="rotor-stator", solver=dict(initial="linear")), 1.0)
    assert 15.0 < ds.attrs["runaway_time"] < 35.0
