"""Floquet multipliers against a shooting monodromy of the time integrator, and the crossing classification."""

from __future__ import annotations

import numpy as np
import pytest

import rubdyn
from oracles.hb_oracles import match_sets
from rubdyn.hb import problem as hb
from rubdyn.hb import stability as st


def _shooting_monodromy(cfg, speed, y0):
    """The true periodic orbit near ``y0`` and its monodromy, by Newton on the period map of `rubdyn.simulate`
    with central-difference Jacobians (independent of the HB code)."""
    one = cfg.replace(
        solver=dict(
            rtol=1e-12, atol=1e-14, transient_periods=0, max_transient_periods=0, record_periods=1, samples_per_period=4
        )
    )

    def flow(y):
        run = rubdyn.simulate(one, speed, state0=y)
        assert run.attrs["status"] == "ok"
        return run.state_final.values

    m = y0.size
    y = y0.copy()
    for _ in range(3):
        f0 = flow(y)
        J = np.zeros((m, m))
        for j in range(m):
            e = np.zeros(m)
            e[j] = 1e-6 * max(1.0, abs(y[j]))
            J[:, j] = (flow(y + e) - flow(y - e)) / (2 * e[j])
        y = y - np.linalg.solve(J - np.eye(m), f0 - y)
    assert np.abs(flow(y) - y).max() < 1e-10
    return J


@pytest.mark.parametrize(
    "formulation, speed, damping, tol",
    [
        ("rotor-stator", 1.6, 0.0, 1e-3),  # partial rub: the HB orbit's truncation error dominates
        ("rotor-stator", 2.0, 0.5, 3e-4),  # contact damping: the force jumps at the switches (saltation)
        ("coupled", 2.0, 0.3, 3e-4),
        ("rotor-stator", 1.0, 0.5, 1e-7),  # permanent contact: smooth, HB exact to rounding
    ],
)
def test_floquet_multipliers_match_shooting(formulation, speed, damping, tol):
    cfg = rubdyn.Config(formulation=formulation, contact=dict(damping=damping))
    ds = rubdyn.harmonic_balance(cfg, speed, harmonics=40)
    assert ds.attrs["converged"]
    prob = hb.make_problem(cfg, 40)
    J = _shooting_monodromy(cfg, speed, hb.state_at(prob, hb.coefficients(ds), speed))
    oracle = np.linalg.eigvals(J)
    mult = ds.multiplier_x.values + 1j * ds.multiplier_y.values
    assert match_sets(mult, oracle) < tol
    assert np.abs(mult).max() == pytest.approx(np.abs(oracle).max(), abs=tol)


def test_saltation_matters_with_contact_damping(monkeypatch):
    """Leaving out the jump of the damping force at the switches spoils the multipliers: the test above can see it."""
    cfg = rubdyn.Config(formulation="rotor-stator", contact=dict(damping=0.5))
    ds = rubdyn.harmonic_balance(cfg, 2.0, harmonics=40)
    prob = hb.make_problem(cfg, 40)
    Q = hb.coefficients(ds)
    with_jump = st.floquet_multipliers(prob, Q, 2.0)
    monkeypatch.setattr(st, "_saltation", lambda problem, *a, **k: np.eye(problem.system.n_state))
    without = st.floquet_multipliers(prob, Q, 2.0)
    assert match_sets(with_jump, without) > 3e-4  # the tolerance of the shooting comparison above


def test_free_monodromy_is_the_matrix_exponential():
    cfg = rubdyn.Config(formulation="coupled", contact=dict(clearance=1e3))
    prob = hb.make_problem(cfg, 3)
    Q = prob.linear_guess(0.7)
    Phi = st.monodromy(prob, Q, 0.7)
    from scipy.linalg import expm

    np.testing.assert_allclose(Phi, expm(st.free_matrix(prob.system) * 2 * np.pi / 0.7), rtol=1e-10, atol=1e-12)


def _mults(*values):
    m = np.array(values, dtype=complex)
    return m[np.argsort(-np.abs(m), kind="stable")]


def test_crossing_types():
    inside = _mults(0.9, 0.5 + 0.2j, 0.5 - 0.2j, 0.1)
    fold = _mults(1.1, 0.5 + 0.2j, 0.5 - 0.2j, 0.1)
    pd = _mults(-1.2, 0.5 + 0.2j, 0.5 - 0.2j, 0.1)
    ns = _mults(0.9, 0.3 + 1.0j, 0.3 - 1.0j, 0.1)
    assert st.crossings(inside, inside) == []
    (c,) = st.crossings(inside, fold)
    assert c.kind == st.FOLD and c.fraction == pytest.approx(0.5)  # |mu| 0.9 -> 1.1
    (c,) = st.crossings(fold, inside)
    assert c.kind == st.FOLD and c.fraction == pytest.approx(0.5)
    (c,) = st.crossings(inside, pd)
    assert c.kind == st.PERIOD_DOUBLING
    (c,) = st.crossings(inside, ns)
    assert c.kind == st.NEIMARK_SACKER and c.multiplier.imag > 0
    both = _mults(-1.2, 0.3 + 1.0j, 0.3 - 1.0j, 0.1)
    kinds = sorted(c.kind for c in st.crossings(inside, both))
    assert kinds == [st.NEIMARK_SACKER, st.PERIOD_DOUBLING]
    assert st.label(inside) == "stable" and st.label(ns) == "unstable"
    assert st.label(_mults(1.0 + 0.5 * st.UNIT_TOL, 0.2)) == "stable"  # a neutral mode (undamped wing) stays stable
    assert st.label(None) == "unknown"
