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
from oracles.common import FORMULATIONS, NO_TRANSIENT, TIGHT, relative_errors, states
from oracles.reference import reference_rhs

#: speeds at which each formulation's default steady response has period 1 (`assert_periodic`):
#: free whirl, full annular rub (1.1) and partial rub. Not periodic, so not here: rotor-stator and
#: paper at 1.2-1.4 (the paper's no-wing maximum), coupled at 1.1-1.8.
SPEEDS = {
    "rotor-stator": (0.5, 1.0, 1.1, 1.6),
    "paper": (0.5, 1.0, 1.1, 1.6),
    "coupled": (0.5, 0.9, 1.0, 2.0),
}
CASES = [(formulation, speed) for formulation in FORMULATIONS for speed in SPEEDS[formulation]]
TOL = 1e-6


@functools.cache
def default_run(formulation, speed):
    """The default steady response (default eps_s = i, Table 1 parameters, default solver)."""
    return rubdyn.simulate(rubdyn.Config(formulation=formulation), speed)


def scipy_run(cfg, speed, q0, t_eval, rtol, atol):
    sol = solve_ivp(
        reference_rhs(cfg, speed), (0.0, float(t_eval[-1])), q0, method="DOP853", rtol=rtol, atol=atol, t_eval=t_eval
    )
    assert sol.success, sol.message
    return sol.y.T


def assert_periodic(ds, formulation, speed):
    assert ds.attrs["status"] == "ok", ds.attrs["message"]
    assert ds.attrs["steady_converged"] and ds.attrs["steady_period_multiple"] == 1, (
        f"{formulation} at {speed}: steady response not periodic "
        f"(residual {ds.attrs['steady_residual']:.3g}, period multiple {ds.attrs['steady_period_multiple']}, "
        f"after {ds.attrs['transient_periods_used']} periods): pick another speed for SPEEDS"
    )


@pytest.mark.parametrize("method", ["dop853", "dopri5"])
@pytest.mark.parametrize("formulation, speed", CASES)
def test_steady_orbit_matches_solve_ivp(formulation, speed, method):
    ds = default_run(formulation, speed)
    assert_periodic(ds, formulation, speed)
    q0 = ds.state_final.values
    assert np.all(np.isfinite(q0))
    # state_final is at an integer number of periods: restarting the clock at t = 0 is consistent
    period = 2 * np.pi / speed
    assert ds.attrs["end_time"] / period == pytest.approx(round(ds.attrs["end_time"] / period), abs=1e-9)
    cfg = rubdyn.Config(
        formulation=formulation,
        solver=dict(method=method, **TIGHT, **NO_TRANSIENT, record_periods=5, samples_per_period=64),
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
def test_each_formulation_has_periodic_rub_cases(formulation):
    """The cases of each formulation are not all free whirl: some rub, with and without leaving contact."""
    contact = [default_run(formulation, s).attrs["contact_fraction"] for s in SPEEDS[formulation]]
    assert any(0 < c < 1 for c in contact), f"no partial rub for {formulation} at speeds {SPEEDS[formulation]}"
    if formulation != "coupled":
        assert any(c == 1 for c in contact), f"no full annular rub for {formulation} at speeds {SPEEDS[formulation]}"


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
        solver=dict(method=method, initial="rest", **TIGHT, **NO_TRANSIENT, record_periods=20, samples_per_period=64),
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
