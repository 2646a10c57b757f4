"""Each regime label on a case known to be in it.

Chaos and quasi-periodicity are told apart independently of the classifier
by the largest Lyapunov exponent, estimated with scipy on the plain-numpy
reference equations (two nearby trajectories, renormalised every period).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

import rubdyn
from oracles.reference import reference_rhs
from rubdyn.post.regimes import REGIMES, classify


def largest_lyapunov(cfg: rubdyn.Config, speed: float, state: np.ndarray, periods: int = 60) -> float:
    f = reference_rhs(cfg, speed)
    period = 2 * math.pi / speed
    d0 = 1e-5
    rng = np.random.default_rng(1)
    pert = rng.normal(size=state.size)
    pert *= d0 / np.linalg.norm(pert)
    a, total = state.copy(), 0.0
    for k in range(periods):
        span = (k * period, (k + 1) * period)
        ya = solve_ivp(f, span, a, method="DOP853", rtol=1e-11, atol=1e-13).y[:, -1]
        yb = solve_ivp(f, span, a + pert, method="DOP853", rtol=1e-11, atol=1e-13).y[:, -1]
        dist = np.linalg.norm(yb - ya)
        total += math.log(dist / d0)
        pert = (yb - ya) * (d0 / dist)
        a = ya
    return total / (periods * period)


def run(formulation: str, speed: float, **sections):
    return rubdyn.simulate(rubdyn.Config(formulation=formulation, **sections), speed)


def test_no_contact() -> None:
    ds = run("rotor-stator", 0.5)
    assert ds.attrs["contact_fraction"] == 0.0
    assert ds.attrs["regime"] == "no-contact"


def test_full_annular_rub() -> None:
    ds = run("rotor-stator", 1.0)
    assert ds.attrs["contact_fraction"] == 1.0 and ds.attrs["steady_converged"]
    assert ds.attrs["regime"] == "full-annular-rub"


def test_periodic_partial_rub_period_one_and_two() -> None:
    ds = run("rotor-stator", 1.6)
    assert 0 < ds.attrs["contact_fraction"] < 1
    assert ds.attrs["regime"] == "periodic-partial-rub" and ds.attrs["steady_period_multiple"] == 1
    # with the paper's literal contact damping (eq. 2, which pulls) this case settles on a period-2 orbit
    ds2 = run("rotor-stator", 1.6, contact={"damping": 0.5, "damping_law": "paper"}, solver={"steady_tol": 1e-8})
    assert ds2.attrs["regime"] == "periodic-partial-rub" and ds2.attrs["steady_period_multiple"] == 2
    p0 = ds2.phase0.values.astype(bool)
    strobe = ds2.rotor_x.values[p0]
    assert abs(strobe[1] - strobe[0]) > 1e-3 and abs(strobe[2] - strobe[0]) < 1e-6


def test_quasi_periodic_has_zero_exponent() -> None:
    cfg = rubdyn.Config(formulation="rotor-stator")
    ds = rubdyn.simulate(cfg, 1.2)
    assert not ds.attrs["steady_converged"]
    assert ds.attrs["regime"] == "quasi-periodic"
    lam = largest_lyapunov(cfg, 1.2, ds.state_final.values)
    assert abs(lam) < 0.03  # zero up to the 1/t convergence of a 60-period estimate


def test_chaotic_has_positive_exponent() -> None:
    cfg = rubdyn.Config(formulation="coupled")
    ds = rubdyn.simulate(cfg, 1.6)
    assert ds.attrs["regime"] == "chaotic"
    lam = largest_lyapunov(cfg, 1.6, ds.state_final.values)
    assert lam > 0.08


def test_runaway_and_failed() -> None:
    whip = run("rotor-stator", 1.0, solver={"initial": "linear"})
    assert whip.attrs["regime"] == "runaway"
    failed = run("rotor-stator", 0.8, solver={"max_steps": 1000})
    assert failed.attrs["regime"] == "failed"


def test_classify_rules() -> None:
    assert classify("runaway", False, math.nan)[0] == "runaway"
    assert classify("step-size collapse", False, math.nan)[0] == "failed"
    assert classify("ok", True, 0.0)[0] == "no-contact"
    assert classify("ok", True, 1.0)[0] == "full-annular-rub"
    assert classify("ok", True, 0.3)[0] == "periodic-partial-rub"
    t = np.arange(6400) * 0.01
    two_tone = np.exp(1j * t) + 0.3 * np.exp(1j * math.sqrt(2) * t)
    assert classify("ok", False, 0.3, None, two_tone)[0] == "quasi-periodic"
    noise = np.random.default_rng(0).normal(size=6400) + 0j
    assert classify("ok", False, 0.3, None, noise)[0] == "chaotic"
    assert set(REGIMES) >= {
        "no-contact",
        "full-annular-rub",
        "periodic-partial-rub",
        "quasi-periodic",
        "chaotic",
        "runaway",
        "failed",
    }


def _spread_by_full_distance_matrix(points: np.ndarray, neighbours: int = 6) -> float:
    """The section spread written out with the full N x N distance matrix (the definition)."""
    pts = np.asarray(points, dtype=float)
    extent = pts.max(axis=0) - pts.min(axis=0)
    keep = extent > 1e-6 * max(extent.max(), 1e-300)
    if not keep.any():
        return 0.0
    x = (pts[:, keep] - pts[:, keep].mean(axis=0)) / extent[keep]
    dist = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    ratios = []
    for row in dist:
        near = np.argsort(row)[: neighbours + 1]
        sv = np.linalg.svd(x[near] - x[near].mean(axis=0), compute_uv=False)
        if sv[0] > 0:
            ratios.append(sv[1] / sv[0])
    return float(np.median(ratios)) if ratios else 0.0


def _point_sets():
    rng = np.random.default_rng(7)
    t = np.arange(400) * 2 * np.pi * 0.618034
    yield "torus section", np.column_stack([np.cos(t), np.sin(t), 0.3 * np.cos(2 * t), 0.1 * np.sin(3 * t)])
    yield "cloud", rng.normal(size=(300, 5))
    yield "lattice (ties)", rng.integers(0, 3, size=(200, 4)).astype(float)
    half = rng.normal(size=(60, 5))
    yield "duplicated points", np.vstack([half, half])
    yield "a constant coordinate", np.column_stack([rng.normal(size=(100, 3)), np.ones(100)])


def test_section_spread_equals_the_full_distance_matrix_definition() -> None:
    from rubdyn.post.regimes import section_spread

    for name, pts in _point_sets():
        assert section_spread(pts) == _spread_by_full_distance_matrix(pts), name


def test_section_spread_memory_is_linear_in_the_points() -> None:
    """3000 points: the N x N x d difference array alone would be 216 MB; the measure needs a few MB."""
    import tracemalloc

    from rubdyn.post.regimes import section_spread

    rng = np.random.default_rng(3)
    t = np.arange(3000) * 2 * np.pi * 0.618034
    pts = np.column_stack([np.cos(t), np.sin(t), 0.3 * np.cos(2 * t)]) + 1e-3 * rng.normal(size=(3000, 3))
    tracemalloc.start()
    try:
        value = section_spread(pts)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert 0.0 < value < 1.0
    assert peak < 20e6, f"peak {peak / 1e6:.0f} MB"
