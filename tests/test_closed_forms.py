"""Time responses against closed forms written from docs/theory.md §2.

Every expected value here is computed in the test from the equations of the
theory document (complex coordinates, normalised units m_r = k_r = omega_r = 1),
never from `rubdyn.model.system`'s matrices or solvers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import rubdyn
from oracles.common import FAR, TIGHT, rel_err, rotor, stator
from oracles.hb_oracles import annular_rub as _annular_rub
from oracles.hb_oracles import coupled_matrices, jeffcott, stator_damping

RTOL = 1e-6


def cfg_of(formulation, *, solver=None, **sections):
    return rubdyn.Config(formulation=formulation, solver={**TIGHT, **(solver or {})}, **sections)


def assert_ok(ds):
    assert ds.attrs["status"] == "ok", ds.attrs["message"]
    assert ds.sizes["time"] > 0


# --------------------------------------------------------------------------
# rotor-stator, no contact: the Jeffcott unbalance response
# --------------------------------------------------------------------------


@pytest.mark.parametrize("speed", [0.3, 0.9, 0.98, 1.0, 1.02, 1.5, 3.0])
def test_rotor_stator_linear_unbalance_amplitude(speed):
    zeta, eps_m = 0.05, 0.7 * np.exp(0.4j)
    cfg = cfg_of(
        "rotor-stator",
        rotor=dict(zeta=zeta, unbalance=(eps_m.real, eps_m.imag)),
        contact=dict(clearance=FAR),
        solver=dict(transient_periods=5, max_transient_periods=200, record_periods=4, samples_per_period=64),
    )
    ds = rubdyn.simulate(cfg, speed)
    assert_ok(ds)
    amplitude = speed**2 * abs(eps_m) / math.sqrt((1.0 - speed**2) ** 2 + (2.0 * zeta * speed) ** 2)
    assert ds.attrs["rotor_max"] == pytest.approx(amplitude, rel=RTOL)
    # circular orbit with the phase of the closed form, over the whole window
    expected = jeffcott(speed, zeta, eps_m) * np.exp(1j * speed * ds.time.values)
    assert rel_err(rotor(ds), expected) < RTOL
    # no contact: the stator is never loaded and stays at rest
    assert ds.attrs["contact_fraction"] == 0.0
    assert ds.attrs["stator_max"] < 1e-12
    assert ds.attrs["n_events"] == 0


@pytest.mark.parametrize("speed", [0.5, 2.0])
def test_rotor_stator_linear_from_rest_converges(speed):
    """From rest the free vibration decays (rate zeta_r = 0.05) onto the same orbit."""
    cfg = cfg_of(
        "rotor-stator",
        contact=dict(clearance=FAR),
        solver=dict(initial="rest", transient_periods=200, max_transient_periods=200, record_periods=3),
    )
    ds = rubdyn.simulate(cfg, speed)
    assert_ok(ds)
    assert np.all(ds.state_initial.values == 0.0)
    assert ds.attrs["transient_periods_used"] == 200
    expected = jeffcott(speed) * np.exp(1j * speed * ds.time.values)
    assert rel_err(rotor(ds), expected) < RTOL
    assert ds.attrs["rotor_max"] == pytest.approx(abs(jeffcott(speed)), rel=RTOL)
    assert ds.attrs["stator_max"] < 1e-12
    assert ds.attrs["steady_converged"]


# --------------------------------------------------------------------------
# paper formulation: the wing is a linear oscillator driven by the unbalance
# --------------------------------------------------------------------------


@pytest.mark.parametrize("speed", [0.4, 0.7, 0.76, 1.2, 2.0])
def test_paper_wing_closed_form(speed):
    gw, kw = 3.0, 1.6
    eps_m = 1j
    cfg = cfg_of(
        "paper",
        wing=dict(mass_ratio=gw, stiffness_ratio=kw, zeta=0.0),
        contact=dict(clearance=FAR),
        solver=dict(transient_periods=5, max_transient_periods=5, record_periods=4, samples_per_period=64),
    )
    ds = rubdyn.simulate(cfg, speed)
    assert_ok(ds)
    t = ds.time.values
    w_exact = speed**2 * np.imag(eps_m * np.exp(1j * speed * t)) / (kw - gw * speed**2)
    assert rel_err(ds.wing_y.values, w_exact) < RTOL
    assert ds.attrs["wing_max"] == pytest.approx(np.abs(w_exact).max(), rel=RTOL)
    # relative to the wing the rotor does the Jeffcott orbit, the stator rests on the wing
    u_r = ds.rotor_x.values + 1j * (ds.rotor_y.values - ds.wing_y.values)
    u_s = ds.stator_x.values + 1j * (ds.stator_y.values - ds.wing_y.values)
    assert rel_err(u_r, jeffcott(speed) * np.exp(1j * speed * t)) < RTOL
    assert np.max(np.abs(u_s)) < 1e-9 * np.max(np.abs(u_r))


# --------------------------------------------------------------------------
# coupled formulation: linear steady state from its 5x5 dynamic stiffness
# --------------------------------------------------------------------------


COUPLED_CASES = {
    "defaults": dict(params={}, cfg={}),
    "modal-damped-wing": dict(
        params=dict(
            zr=0.03,
            gm=0.8,
            gk=1.5,
            cs=2 * 0.04 * math.sqrt(1.5 * 0.8),
            gw=2.0,
            kw=2.5,
            cw=2 * 0.02 * math.sqrt(2.5 * 2.0),
        ),
        cfg=dict(
            rotor=dict(zeta=0.03, unbalance=(0.6, -0.3)),
            stator=dict(mass_ratio=0.8, stiffness_ratio=1.5, zeta=0.04, damping_convention="modal"),
            wing=dict(mass_ratio=2.0, stiffness_ratio=2.5, zeta=0.02),
        ),
    ),
}


def coupled_linear_amplitudes(speed, eps_m, **params):
    """Complex amplitudes Q with q(t) = Re(Q e^{i Omega t}); unbalance on the rotor only."""
    M, C, K = coupled_matrices(**params)
    dyn = K - speed**2 * M + 1j * speed * C
    force = np.zeros(5, dtype=complex)
    force[0] = speed**2 * eps_m  # Re(Omega^2 eps_m e^{i Omega t})
    force[1] = -1j * speed**2 * eps_m  # Im(...) = Re(-i ...)
    return np.linalg.solve(dyn, force)


@pytest.mark.parametrize("case", sorted(COUPLED_CASES))
@pytest.mark.parametrize("speed", [0.3, 0.565, 0.8, 1.17, 1.6])
@pytest.mark.parametrize("start", ["auto", "hand"])
def test_coupled_linear_frequency_response(case, speed, start):
    spec = COUPLED_CASES[case]
    cfg = cfg_of(
        "coupled",
        contact=dict(clearance=FAR),
        solver=dict(transient_periods=3, max_transient_periods=3, record_periods=4, samples_per_period=64),
        **spec["cfg"],
    )
    eps_m = cfg.rotor.eps_m
    Q = coupled_linear_amplitudes(speed, eps_m, **spec["params"])
    state0 = None
    if start == "hand":  # start on the hand-computed orbit: the dynamics must keep it there
        state0 = np.concatenate([Q.real, (1j * speed * Q).real])
    ds = rubdyn.simulate(cfg, speed, state0=state0)
    assert_ok(ds)
    phase = np.exp(1j * speed * ds.time.values)
    names = ["rotor_x", "rotor_y", "stator_x", "stator_y", "wing_y"]
    scale = np.max(np.abs(Q))
    for k, name in enumerate(names):
        expected = (Q[k] * phase).real
        err = np.max(np.abs(ds[name].values - expected))
        assert err < RTOL * scale, (name, err, scale)
        vexpected = (1j * speed * Q[k] * phase).real
        verr = np.max(np.abs(ds[name.replace("_", "_v")].values - vexpected))
        assert verr < RTOL * speed * scale, (name, verr)
    assert ds.attrs["wing_max"] == pytest.approx(np.abs((Q[4] * phase).real).max(), rel=RTOL)


@pytest.mark.parametrize("speed", [0.3, 0.565, 0.8])
def test_coupled_linear_from_rest_converges(speed):
    """The lightly damped wing mode (~ -0.002 + 0.565i) must not be cut off by a fixed transient.

    From rest it needs some 10^4 time units to decay to 1e-6; the steady-state
    driver extends the transient beyond the minimum and extrapolates the
    stroboscopic iterates, and the result must be the closed form to 1e-6.
    """
    cfg = cfg_of(
        "coupled",
        contact=dict(clearance=FAR),
        solver=dict(initial="rest", steady_tol=1e-8, max_transient_periods=20000, record_periods=4),
    )
    ds = rubdyn.simulate(cfg, speed)
    assert_ok(ds)
    assert ds.attrs["steady_converged"]
    # the transient was extended beyond the fixed minimum
    assert ds.attrs["transient_periods_used"] > cfg.solver.transient_periods
    Q = coupled_linear_amplitudes(speed, 1j)
    phase = np.exp(1j * speed * ds.time.values)
    q = np.stack([ds[name].values for name in ("rotor_x", "rotor_y", "stator_x", "stator_y", "wing_y")])
    err = np.max(np.abs(q - (Q[:, None] * phase[None, :]).real)) / np.max(np.abs(Q))
    assert err < 1e-6


# --------------------------------------------------------------------------
# synchronous full annular rub (rotor-stator, eps_s = eps_r = 0)
# --------------------------------------------------------------------------


def annular_rub(speed, guess, **params):
    """The synchronous full annular rub of `hb_oracles.annular_rub`, its residual held below 1e-12 here."""
    return _annular_rub(speed, guess, residual_tol=1e-12, **params)


def annular_rub_branch(speed, mu):
    """Solve from the linear (no contact) guess at Omega = 1, then continue in speed.

    At Omega >= 1.1 the linear guess itself converges to a spurious root
    with |D| < h (a 'negative penetration'), so the contact branch is followed
    from Omega = 1 where the linear guess lands on it.
    """
    Rr, Rs = annular_rub(1.0, (jeffcott(1.0), 0j), mu=mu)
    for s in np.linspace(1.0, speed, max(2, int(round(abs(speed - 1.0) / 0.01)) + 1))[1:]:
        Rr, Rs = annular_rub(s, (Rr, Rs), mu=mu)
    return Rr, Rs


@pytest.mark.parametrize(
    "speed, mu, guess",
    [(0.9, 0.1, "linear"), (1.0, 0.1, "linear"), (1.0, 0.02, "linear"), (1.2, 0.02, "branch"), (1.3, 0.02, "branch")],
)
def test_synchronous_full_annular_rub(speed, mu, guess):
    h = 2.0
    if guess == "linear":
        Rr, Rs = annular_rub(speed, (jeffcott(speed), 0j), mu=mu, h=h)
    else:
        Rr, Rs = annular_rub_branch(speed, mu)
    assert abs(Rr - Rs) > h * (1 + 1e-3)  # a true contact solution
    cfg = cfg_of(
        "rotor-stator",
        stator=dict(offset=(0.0, 0.0)),
        contact=dict(clearance=h, friction=mu),
        solver=dict(
            initial="rest", transient_periods=100, max_transient_periods=2000, record_periods=3, steady_tol=1e-9
        ),
    )
    ds = rubdyn.simulate(cfg, speed)  # reached from rest, not imposed
    assert_ok(ds)
    assert ds.attrs["steady_converged"]
    assert ds.attrs["contact_fraction"] == 1.0
    assert ds.attrs["n_events"] >= 1  # the run started free and entered contact
    rr, rs = np.abs(rotor(ds)), np.abs(stator(ds))
    assert np.max(np.abs(rr / abs(Rr) - 1.0)) < RTOL
    assert np.max(np.abs(rs / abs(Rs) - 1.0)) < RTOL
    phase = np.exp(1j * speed * ds.time.values)
    assert rel_err(rotor(ds), Rr * phase) < RTOL
    assert rel_err(stator(ds), Rs * phase) < RTOL
    assert ds.attrs["normal_force_max"] == pytest.approx(20.0 * (abs(Rr - Rs) - h), rel=1e-5)


def test_annular_rub_spurious_root_is_not_contact():
    """Documents why the branch is continued: the linear guess at 1.2 gives |D| < h."""
    Rr, Rs = annular_rub(1.2, (jeffcott(1.2), 0j), mu=0.02)
    assert abs(Rr - Rs) < 2.0


# --------------------------------------------------------------------------
# linear modes
# --------------------------------------------------------------------------


def sorted_modes(cfg):
    m = rubdyn.modes(cfg)
    order = np.argsort(m.natural_frequency.values, kind="stable")
    return {k: m[k].values[order] for k in ("natural_frequency", "damped_frequency", "damping_ratio", "growth_rate")}


@pytest.mark.parametrize("convention", ["paper", "modal"])
def test_modes_rotor_stator(convention):
    zr, zs, gm, gk = 0.05, 0.05, 0.5, 2.0
    cfg = rubdyn.Config(
        formulation="rotor-stator", rotor=dict(zeta=zr), stator=dict(zeta=zs, damping_convention=convention)
    )
    m = sorted_modes(cfg)
    ws = math.sqrt(gk / gm)
    assert ws == pytest.approx(2.0)
    np.testing.assert_allclose(m["natural_frequency"], [1.0, 1.0, ws, ws], rtol=1e-12)
    zeta_s = stator_damping(zs, gk, gm, convention) / (2.0 * math.sqrt(gk * gm))
    expected_zeta_s = zs / math.sqrt(gm) if convention == "paper" else zs
    assert zeta_s == pytest.approx(expected_zeta_s)
    np.testing.assert_allclose(m["damping_ratio"], [zr, zr, zeta_s, zeta_s], rtol=1e-10)
    wd = np.array([1.0, 1.0, ws, ws]) * np.sqrt(1.0 - np.array([zr, zr, zeta_s, zeta_s]) ** 2)
    np.testing.assert_allclose(m["damped_frequency"], wd, rtol=1e-10)


def test_modes_paper_wing():
    cfg = rubdyn.Config(formulation="paper")
    m = sorted_modes(cfg)
    w_wing = math.sqrt(1.6 / 3.0)
    assert w_wing == pytest.approx(0.730297, abs=1e-6)
    np.testing.assert_allclose(m["natural_frequency"], [w_wing, 1.0, 1.0, 2.0, 2.0], rtol=1e-10)
    assert m["damping_ratio"][0] == pytest.approx(0.0, abs=1e-12)  # undamped wing


def coupled_eigenvalues(**params):
    M, C, K = coupled_matrices(**params)
    n = 5
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag >= 0]
    return lam[np.argsort(np.abs(lam))]


@pytest.mark.parametrize("case", sorted(COUPLED_CASES))
def test_modes_coupled_against_hand_matrices(case):
    spec = COUPLED_CASES[case]
    cfg = rubdyn.Config(formulation="coupled", **spec["cfg"])
    lam = coupled_eigenvalues(**spec["params"])
    m = sorted_modes(cfg)
    np.testing.assert_allclose(m["natural_frequency"], np.abs(lam), rtol=1e-9)
    np.testing.assert_allclose(m["damped_frequency"], lam.imag, rtol=1e-9)
    np.testing.assert_allclose(m["growth_rate"], lam.real, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(m["damping_ratio"], -lam.real / np.abs(lam), rtol=1e-7, atol=1e-12)


def test_coupled_lightest_mode_matches_theory():
    lam = coupled_eigenvalues()[0]
    assert lam.real == pytest.approx(-0.002, abs=5e-4)
    assert lam.imag == pytest.approx(0.565, abs=5e-4)
    m = sorted_modes(rubdyn.Config(formulation="coupled"))
    assert m["growth_rate"][0] == pytest.approx(lam.real, rel=1e-7)
    assert m["damped_frequency"][0] == pytest.approx(lam.imag, rel=1e-10)
