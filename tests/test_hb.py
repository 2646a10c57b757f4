"""Harmonic balance at one speed: exact Jacobians, Newton's method, closed forms, time integration.

Oracles: finite differences of the model's own force law (for the analytic
Jacobians), the closed forms of `hb_oracles` (linear response, free
multipliers, synchronous full annular rub and its rotating-frame
linearisation) and `rubdyn.simulate` (time integration of the same model).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

import rubdyn
from oracles.common import FAR, FORMULATIONS, NO_TRANSIENT
from oracles.hb_oracles import (
    annular_rub,
    free_multipliers,
    jeffcott,
    linear_amplitudes,
    match_sets,
    rotating_frame_multipliers,
)
from rubdyn.hb import problem as hb
from rubdyn.hb import stability as st


def tight(cfg, **solver):
    """Time integration settings for an oracle: tight tolerances, fine sampling of the window."""
    base = dict(
        rtol=1e-11, atol=1e-13, samples_per_period=1024, record_periods=2, steady_tol=1e-9, max_transient_periods=40000
    )
    return cfg.replace(solver={**base, **solver})


# --------------------------------------------------------------------------
# exact Jacobians
# --------------------------------------------------------------------------


def _partial_rub_point(cfg, speed, harmonics):
    ds = hb.harmonic_balance(cfg, speed, harmonics=harmonics, stability="none")
    assert ds.attrs["converged"]
    assert 0.02 < ds.attrs["contact_fraction"] < 0.98  # the switches move with Q
    return hb.coefficients(ds)


@pytest.mark.parametrize("quadrature", ["events", "uniform"])
@pytest.mark.parametrize("damping", [0.0, 0.5])
def test_residual_jacobian_matches_finite_differences(quadrature, damping):
    """dR/dQ and dR/dOmega against central differences of the residual, on a partial rub orbit."""
    cfg = rubdyn.Config(formulation="coupled", contact=dict(damping=damping), rotor=dict(offset=(0.1, 0.05)))
    speed = 2.0
    Q = _partial_rub_point(cfg, speed, 6)
    prob = hb.make_problem(cfg, 6, quadrature=quadrature)
    R, J, dRdw, count = prob.evaluate(Q, speed)
    assert count > 0
    x = Q.ravel()
    fd = np.zeros_like(J)
    h = 1e-7
    for j in range(x.size):
        e = np.zeros_like(x)
        e[j] = h
        fd[:, j] = (prob.evaluate(x + e, speed, jacobian=False)[0] - prob.evaluate(x - e, speed, jacobian=False)[0]) / (
            2 * h
        )
    scale = np.abs(J).max()
    # uniform AFT: a sample crossing |d| = h within +-h of a coefficient is a (tiny) kink
    assert np.abs(J - fd).max() < (1e-6 if quadrature == "events" else 1e-4) * scale
    dw = (prob.evaluate(Q, speed + h, jacobian=False)[0] - prob.evaluate(Q, speed - h, jacobian=False)[0]) / (2 * h)
    assert np.abs(dRdw - dw).max() < 1e-6 * max(1.0, np.abs(dw).max())


@pytest.mark.parametrize(
    "formulation, speed, damping",
    [("rotor-stator", 1.6, 0.0), ("coupled", 2.0, 0.0), ("paper", 1.5, 0.0), ("rotor-stator", 1.6, 0.5)],
)
def test_newton_converges_quadratically(formulation, speed, damping):
    """From a 1 % perturbation of a rubbing orbit: r_{k+1} <= C r_k^2 once in the basin, down to rounding."""
    cfg = rubdyn.Config(formulation=formulation, contact=dict(damping=damping))
    Q = _partial_rub_point(cfg, speed, 10)
    prob = hb.make_problem(cfg, 10)
    rng = np.random.default_rng(1)
    Q0 = Q + 1e-2 * np.abs(Q).max() * rng.normal(size=Q.shape) * (Q != 0)
    res = hb.newton(prob, Q0, speed, line_search=False, tol=1e-14)
    r = np.array(res.residuals)
    assert res.converged and res.iterations <= 10, r
    assert r[-1] < 1e-13
    pairs = [(a, b) for a, b in zip(r[:-1], r[1:]) if a < 1e-2 and b > 1e-14]
    assert len(pairs) >= 2, r  # at least two steps inside the basin above the rounding floor
    for a, b in pairs:
        assert b <= 100.0 * a * a, (a, b, r)


# --------------------------------------------------------------------------
# closed forms
# --------------------------------------------------------------------------


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("speed", [0.3, 0.9, 1.7])
def test_no_contact_equals_linear_closed_form(formulation, speed):
    wing = dict(zeta=0.02)  # a damped wing: the paper's undamped one is singular at 0.730 only
    cfg = rubdyn.Config(formulation=formulation, contact=dict(clearance=FAR), wing=wing)
    ds = rubdyn.harmonic_balance(cfg, speed, harmonics=5)
    assert ds.attrs["converged"] and ds.attrs["contact_fraction"] == 0.0
    cw = 2 * 0.02 * math.sqrt(1.6 * 3.0)
    X = linear_amplitudes(formulation, speed, cw=cw)
    n = X.size
    cos, sin = ds.fourier_cos.values, ds.fourier_sin.values
    assert cos.shape == (n, 6)
    scale = np.abs(X).max()
    assert np.abs(cos[:, 1] - X.real).max() < 1e-10 * scale
    assert np.abs(sin[:, 1] + X.imag).max() < 1e-10 * scale
    others = np.concatenate([cos[:, [0, 2, 3, 4, 5]].ravel(), sin[:, 2:].ravel()])
    assert np.abs(others).max() < 1e-12 * scale
    # max |rotor| of the ellipse x = Re(X0 e^{it}), y = Re(X1 e^{it}): largest singular value
    A = np.array([[X[0].real, -X[0].imag], [X[1].real, -X[1].imag]])
    assert ds.attrs["rotor_max"] == pytest.approx(np.linalg.svd(A, compute_uv=False)[0], rel=1e-10)
    # Floquet multipliers of the linear system: exp(lambda T)
    mult = ds.multiplier_x.values + 1j * ds.multiplier_y.values
    assert match_sets(mult, free_multipliers(formulation, speed, cw=cw)) < 1e-10
    assert ds.attrs["stability"] == "stable"


@pytest.mark.parametrize("method", ["floquet", "hill"])
def test_hill_and_floquet_free_multipliers(method):
    cfg = rubdyn.Config(formulation="coupled", contact=dict(clearance=FAR))
    ds = rubdyn.harmonic_balance(cfg, 0.8, harmonics=4, stability=method)
    mult = ds.multiplier_x.values + 1j * ds.multiplier_y.values
    assert match_sets(mult, free_multipliers("coupled", 0.8)) < 1e-9


@pytest.mark.parametrize("speed, mu", [(0.9, 0.1), (1.0, 0.1), (1.0, 0.02), (1.25, 0.1), (1.2, 0.02)])
def test_full_annular_rub_equals_algebraic_solution(speed, mu):
    """eps_s = 0: a circular synchronous orbit in permanent contact; HB from a guess near it."""
    Rr, Rs = annular_rub(speed, (jeffcott(speed), 0j), mu=mu) if speed <= 1.0 else _annular_branch(speed, mu)
    assert abs(Rr - Rs) > 2.0 * (1 + 1e-3)
    cfg = rubdyn.Config(formulation="rotor-stator", stator=dict(offset=(0.0, 0.0)), contact=dict(friction=mu))
    guess = np.zeros((4, 7))
    for i, X in enumerate((Rr, -1j * Rr, Rs, -1j * Rs)):
        guess[i, 1], guess[i, 2] = 1.01 * X.real, -1.01 * X.imag
    ds = rubdyn.harmonic_balance(cfg, speed, harmonics=3, guess=guess)
    assert ds.attrs["converged"]
    assert ds.attrs["contact_fraction"] == 1.0
    Q = hb.coefficients(ds)
    expect = np.zeros_like(Q)
    for i, X in enumerate((Rr, -1j * Rr, Rs, -1j * Rs)):
        expect[i, 1], expect[i, 2] = X.real, -X.imag
    assert np.abs(Q - expect).max() < 1e-10 * abs(Rr)
    assert ds.attrs["rotor_max"] == pytest.approx(abs(Rr), rel=1e-10)
    assert ds.attrs["stator_max"] == pytest.approx(abs(Rs), rel=1e-10)
    assert ds.attrs["normal_force_max"] == pytest.approx(20.0 * (abs(Rr - Rs) - 2.0), rel=1e-9)
    # stability: the rotating-frame linearisation of the same orbit
    mult = ds.multiplier_x.values + 1j * ds.multiplier_y.values
    oracle = rotating_frame_multipliers(speed, Rr, Rs, mu=mu)
    assert match_sets(mult, oracle) < 1e-6
    assert ds.attrs["stability"] == ("unstable" if np.abs(oracle).max() > 1 else "stable")


def _annular_branch(speed, mu):
    """Follow the algebraic solution from Omega = 1 (the linear guess lands on a spurious root beyond)."""
    Rr, Rs = annular_rub(1.0, (jeffcott(1.0), 0j), mu=mu)
    for s in np.linspace(1.0, speed, int(round(abs(speed - 1.0) / 0.01)) + 1)[1:]:
        Rr, Rs = annular_rub(s, (Rr, Rs), mu=mu)
    return Rr, Rs


def test_dry_whip_is_unstable():
    """Deep full annular rub with mu = 0.1 past Omega ~ 1.13: a growing backward-whirl Floquet mode."""
    Rr, Rs = _annular_branch(1.25, 0.1)
    oracle = rotating_frame_multipliers(1.25, Rr, Rs, mu=0.1)
    assert np.abs(oracle).max() > 1.05  # the oracle says unstable
    cfg = rubdyn.Config(formulation="rotor-stator", stator=dict(offset=(0.0, 0.0)))
    ds = rubdyn.harmonic_balance(cfg, 1.25, harmonics=3, guess=_circular_guess(Rr, Rs, 3))
    assert ds.attrs["stability"] == "unstable"
    lam = np.log(ds.multiplier_x.values[0] + 1j * ds.multiplier_y.values[0]) * 1.25 / (2 * math.pi)
    assert lam.real > 0


def _circular_guess(Rr, Rs, H):
    guess = np.zeros((4, 2 * H + 1))
    for i, X in enumerate((Rr, -1j * Rr, Rs, -1j * Rs)):
        guess[i, 1], guess[i, 2] = X.real, -X.imag
    return guess


# --------------------------------------------------------------------------
# time integration as the oracle (default offset eps_s = i)
# --------------------------------------------------------------------------

PERIODIC = [
    ("rotor-stator", 1.0),
    ("rotor-stator", 1.6),
    ("rotor-stator", 2.0),
    ("paper", 1.0),
    ("paper", 1.5),
    ("coupled", 1.0),
    ("coupled", 2.0),
]


@pytest.mark.parametrize("formulation, speed", PERIODIC)
def test_hb_agrees_with_long_time_integration(formulation, speed):
    """At stable periodic speeds the HB max amplitudes equal the converged time response's (1e-4)."""
    cfg = rubdyn.Config(formulation=formulation)
    ds = rubdyn.harmonic_balance(cfg, speed, harmonics=40)
    assert ds.attrs["converged"]
    assert ds.attrs["stability"] == "stable"
    ti = rubdyn.simulate(tight(cfg), speed)  # from the default initial state, independent of HB
    assert ti.attrs["status"] == "ok" and ti.attrs["steady_converged"]
    assert ti.attrs["steady_period_multiple"] == 1
    for key in ("rotor_max", "stator_max", "wing_max"):
        if formulation == "rotor-stator" and key == "wing_max":
            continue
        assert ds.attrs[key] == pytest.approx(ti.attrs[key], rel=1e-4), key
    assert ds.attrs["contact_fraction"] == pytest.approx(ti.attrs["contact_fraction"], abs=2.0 / 1024)
    # the whole orbit, not just its maximum: HB at the recorded phases (the light stator's
    # impact harmonics converge slowest)
    orbit = hb.time_series(ds, samples_per_period=1024, periods=1)
    for name in orbit.data_vars:
        ref = ti[name].values[:1024]
        assert np.abs(orbit[name].values - ref).max() < 5e-4 * np.abs(ref).max() + 1e-12, name


@pytest.mark.parametrize(
    "formulation, start, speed",
    [("rotor-stator", 1.0, 1.2), ("rotor-stator", 1.0, 1.4), ("coupled", 1.0, 1.2), ("paper", 1.0, 1.25)],
)
def test_time_integration_leaves_unstable_hb_orbit(formulation, start, speed):
    """Where HB says unstable, a time response started on the HB orbit (perturbed by 1e-7) leaves it.

    The orbit is the branch's first arrival at ``speed`` from the stable
    periodic response at ``start`` (rotor-stator 1.2 and 1.4 are not periodic
    in time integration), refined to 30 harmonics.
    """
    cfg = rubdyn.Config(formulation=formulation)
    branch = rubdyn.continuation(cfg, start, speed, harmonics=10)
    assert branch.attrs["stop_kind"] == "reached-stop"
    point = rubdyn.harmonic_balance(cfg, speed, harmonics=30, guess=branch.isel(arc_length=-1))
    assert point.attrs["converged"] and point.attrs["stability"] == "unstable"
    prob = hb.make_problem(cfg, 30)
    y0 = hb.state_at(prob, hb.coefficients(point), speed) * (1.0 + 1e-7)
    n = prob.n_dof
    run = rubdyn.simulate(
        cfg.replace(solver=dict(rtol=1e-11, atol=1e-13, **NO_TRANSIENT, record_periods=400, samples_per_period=4)),
        speed,
        state0=y0,
    )
    assert run.attrs["status"] in ("ok", "runaway"), run.attrs["message"]
    if run.attrs["status"] == "ok":
        strobe = np.stack([run[name].values[::4] for name in run.state.values[:n]], axis=1)
        dist = np.abs(strobe - y0[:n]).max(axis=1) / np.abs(y0[:n]).max()
        assert dist[1] < 1e-2  # one period later it is still on the orbit (HB error times |mu|)
        assert dist[-50:].max() > max(5e-2, 20 * dist[1])  # and later it has left it


# --------------------------------------------------------------------------
# results and input checking
# --------------------------------------------------------------------------


def test_point_dataset_schema_and_roundtrip(tmp_path):
    cfg = rubdyn.Config(formulation="coupled")
    ds = rubdyn.harmonic_balance(cfg, 2.0, harmonics=6)
    assert ds.fourier_cos.dims == ("dof", "harmonic")
    assert list(ds.dof.values) == ["rotor_x", "rotor_y", "stator_x", "stator_y", "wing_y"]
    assert ds.sizes["harmonic"] == 7 and ds.sizes["multiplier"] == 10
    assert ds.fourier_cos.attrs["units"] == "1" and "clearance" in ds.fourier_cos.attrs["normalisation"]
    assert ds.attrs["analysis"] == "harmonic balance" and ds.attrs["harmonics"] == 6
    assert rubdyn.config_from_dataset(ds) == cfg
    path = rubdyn.write_netcdf(ds, tmp_path / "point.nc")
    back = xr.open_dataset(path, engine="h5netcdf")
    np.testing.assert_array_equal(back.fourier_sin.values, ds.fourier_sin.values)
    assert back.attrs["converged"] == 1
    # a point Dataset is a guess for another solve (any harmonic count)
    again = rubdyn.harmonic_balance(cfg, 2.0, harmonics=12, guess=back)
    assert again.attrs["start"] == "guess" and again.attrs["converged"]


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        (dict(harmonics=0), "harmonics"),
        (dict(harmonics=2.5), "harmonics"),
        (dict(harmonics=3, samples=4), "samples"),
        (dict(stability="lyapunov"), "stability"),
        (dict(quadrature="gauss"), "quadrature"),
        (dict(guess=np.zeros((3, 5))), "guess"),
        (dict(guess=np.full((4, 5), np.nan)), "guess"),
    ],
)
def test_bad_input_is_a_config_error(kwargs, needle):
    cfg = rubdyn.Config(formulation="rotor-stator")
    with pytest.raises(rubdyn.ConfigError, match=needle):
        rubdyn.harmonic_balance(cfg, 1.0, **kwargs)


@pytest.mark.parametrize("speed", [0.0, -1.0, math.nan, math.inf])
def test_bad_speed_is_a_config_error(speed):
    with pytest.raises(rubdyn.ConfigError, match="speed"):
        rubdyn.harmonic_balance(rubdyn.Config(), speed)


def test_floquet_step_size_bound_is_enough():
    """The contact arcs' fixed steps: halving them moves the multipliers by far less than UNIT_TOL."""
    cfg = rubdyn.Config(formulation="rotor-stator")
    ds = rubdyn.harmonic_balance(cfg, 1.6, harmonics=10, stability="none")
    prob = hb.make_problem(cfg, 10)
    Q = hb.coefficients(ds)
    base = st.floquet_multipliers(prob, Q, 1.6)
    saved = st.STEP_H_RHO
    try:
        st.STEP_H_RHO = saved / 2
        finer = st.floquet_multipliers(prob, Q, 1.6)
    finally:
        st.STEP_H_RHO = saved
    assert match_sets(base, finer) < 1e-2 * st.UNIT_TOL + 1e-9
