"""rubdyn's compiled integrator against scipy's DOP853 on the independent reference equations.

`oracles.reference.reference_rhs` is written from the complex equations of
docs/theory.md §2 without rubdyn's matrices; it has no contact-switch handling, so
scipy simply steps over the kinks at a tight tolerance.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import rubdyn
from oracles.reference import reference_rhs

FORMULATIONS = ("rotor-stator", "paper", "coupled")
SPEEDS = (0.5, 1.0, 1.2, 1.6)
TOL = 1e-6


@functools.cache
def default_run(formulation, speed):
    """The default steady response (default eps_s = i, Table 1 parameters, default solver)."""
    return rubdyn.simulate(rubdyn.Config(formulation=formulation), speed)


def states(ds):
    return np.stack([ds[name].values for name in ds.state.values], axis=1)


def scipy_run(cfg, speed, q0, t_eval, rtol, atol):
    sol = solve_ivp(
        reference_rhs(cfg, speed), (0.0, float(t_eval[-1])), q0, method="DOP853", rtol=rtol, atol=atol, t_eval=t_eval
    )
    assert sol.success, sol.message
    return sol.y.T


def relative_errors(actual, expected):
    """Max abs difference / max abs value, for displacements and velocities separately."""
    n = expected.shape[1] // 2
    diff = np.abs(actual - expected)
    return (
        float(diff[:, :n].max() / np.abs(expected[:, :n]).max()),
        float(diff[:, n:].max() / np.abs(expected[:, n:]).max()),
    )


def require_periodic(ds, formulation, speed):
    assert ds.attrs["status"] == "ok", ds.attrs["message"]
    if not ds.attrs["steady_converged"]:
        pytest.skip(
            f"{formulation} at {speed}: steady response not periodic "
            f"(residual {ds.attrs['steady_residual']:.3g}, period multiple {ds.attrs['steady_period_multiple']}, "
            f"after {ds.attrs['transient_periods_used']} periods)"
        )


@pytest.mark.parametrize("method", ["dop853", "dopri5"])
@pytest.mark.parametrize("speed", SPEEDS)
@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_steady_orbit_matches_solve_ivp(formulation, speed, method):
    ds = default_run(formulation, speed)
    require_periodic(ds, formulation, speed)
    q0 = ds.state_final.values
    assert np.all(np.isfinite(q0))
    # state_final is at an integer number of periods: restarting the clock at t = 0 is consistent
    period = 2 * np.pi / speed
    assert ds.attrs["end_time"] / period == pytest.approx(round(ds.attrs["end_time"] / period), abs=1e-9)
    cfg = rubdyn.Config(
        formulation=formulation,
        solver=dict(
            method=method,
            rtol=1e-10,
            atol=1e-12,
            transient_periods=0,
            max_transient_periods=0,
            record_periods=5,
            samples_per_period=64,
        ),
    )
    again = rubdyn.simulate(cfg, speed, state0=q0)
    assert again.attrs["status"] == "ok"
    t = again.time.values
    assert t[0] == 0.0
    ours = states(again)
    np.testing.assert_array_equal(ours[0], q0)
    ref = scipy_run(cfg, speed, q0, t, rtol=1e-10, atol=1e-12)
    err_x, err_v = relative_errors(ours, ref)
    assert err_x < TOL and err_v < TOL, (err_x, err_v)
    # and the rerun reproduces the default recorded window (the orbit is periodic)
    window = states(ds)[: ours.shape[0]]
    err_x, err_v = relative_errors(ours, window)
    assert err_x < TOL and err_v < TOL, (err_x, err_v)


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_each_formulation_has_a_periodic_rub_case(formulation):
    """The skips above must not hide every rub case of a formulation."""
    tested = [
        s
        for s in SPEEDS
        if default_run(formulation, s).attrs["steady_converged"]
        and default_run(formulation, s).attrs["contact_fraction"] > 0
    ]
    assert tested, f"no periodic rub case for {formulation} at speeds {SPEEDS}"


# rotating rotor offset, contact damping, modal stator damping, damped wing: the other code paths
OTHER_PATHS = dict(
    rotor=dict(offset=(0.2, 0.25)),
    contact=dict(damping=0.3),
    stator=dict(damping_convention="modal"),
    wing=dict(zeta=0.02),
)


@pytest.mark.parametrize(
    "formulation, speed, method, sections",
    [
        ("rotor-stator", 1.6, "dop853", {}),
        ("rotor-stator", 1.6, "dopri5", {}),
        ("rotor-stator", 2.0, "dop853", {}),
        ("paper", 1.6, "dop853", {}),
        ("coupled", 2.0, "dop853", {}),
        ("rotor-stator", 2.0, "dop853", OTHER_PATHS),
        ("coupled", 2.0, "dopri5", OTHER_PATHS),
    ],
    ids=lambda v: "other-paths" if v == OTHER_PATHS else ("defaults" if v == {} else None),
)
def test_transient_from_rest_matches_solve_ivp(formulation, speed, method, sections):
    """20 periods of transient with dozens of contact switches: rubdyn rtol 1e-10 vs scipy rtol 1e-12."""
    cfg = rubdyn.Config(
        formulation=formulation,
        solver=dict(
            method=method,
            initial="rest",
            rtol=1e-10,
            atol=1e-12,
            transient_periods=0,
            max_transient_periods=0,
            record_periods=20,
            samples_per_period=64,
        ),
        **sections,
    )
    ds = rubdyn.simulate(cfg, speed)
    assert ds.attrs["status"] == "ok"
    assert ds.attrs["n_events"] >= 20  # a genuinely switching transient
    contact = ds.contact.values
    assert 0 < contact.mean() < 1
    ours = states(ds)
    q0 = ds.state_initial.values
    if formulation != "paper":
        assert np.all(q0 == 0.0)
    ref = scipy_run(cfg, speed, q0, ds.time.values, rtol=1e-12, atol=1e-14)
    err_x, err_v = relative_errors(ours, ref)
    assert err_x < TOL and err_v < TOL, (err_x, err_v)
