"""Each regime label on a case known to be in it, and the classifier's rules.

Chaos and quasi-periodicity are decided by the largest Lyapunov exponent; its
checks against closed forms, Floquet multipliers and scipy are in
`tests/test_lyapunov.py`.
"""

from __future__ import annotations

import math

import numpy as np

import rubdyn
from rubdyn.post.regimes import REGIMES, classify, settling, zero_one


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


def test_runaway_and_failed() -> None:
    whip = run("rotor-stator", 1.0, solver={"initial": "linear"})
    assert whip.attrs["regime"] == "runaway"
    failed = run("rotor-stator", 0.8, solver={"max_steps": 1000})
    assert failed.attrs["regime"] == "failed"


def test_classify_rules() -> None:
    assert classify("runaway", False, math.nan).regime == "runaway"
    assert classify("step-size collapse", False, math.nan).regime == "failed"
    assert classify("ok", True, 0.0).regime == "no-contact"
    assert classify("ok", True, 1.0).regime == "full-annular-rub"
    assert classify("ok", True, 0.3).regime == "periodic-partial-rub"
    torus = _torus_section(400)
    noise = np.random.default_rng(0).normal(size=(400, 2))
    # a window that did not settle: the exponent decides, its uncertainty sets the margin (CHAOS_SIGMAS)
    assert classify("ok", False, 0.3, lyapunov=0.01, lyapunov_spread=0.001).regime == "chaotic"
    assert classify("ok", False, 0.3, lyapunov=0.002, lyapunov_spread=0.001, section=torus).regime == "quasi-periodic"
    assert classify("ok", False, 0.3, lyapunov=0.002, lyapunov_spread=0.001, section=noise).regime == "undetermined"
    assert classify("ok", False, 0.3, lyapunov=-0.01, lyapunov_spread=0.001).regime == "periodic-partial-rub"
    assert classify("ok", False, 1.0, lyapunov=-0.01, lyapunov_spread=0.001).regime == "full-annular-rub"
    # zero within the uncertainty, but the section spirals in: a periodic orbit not yet reached
    k = np.arange(400)
    spiral = np.column_stack([np.cos(2.1 * k), np.sin(2.1 * k)]) * np.exp(-0.02 * k)[:, None]
    assert classify("ok", False, 0.3, lyapunov=-0.002, lyapunov_spread=0.001, section=spiral).regime == (
        "periodic-partial-rub"
    )
    period_two = np.column_stack([(-1.0) ** k, np.zeros(400)]) * (1 + np.exp(-0.02 * k))[:, None]
    assert settling(period_two) and not settling(torus)
    unforced = classify("ok", False, 0.3, lyapunov=0.0, lyapunov_spread=0.001, section=torus, forced=False)
    assert unforced.regime == "self-excited-whirl"
    assert classify("ok", False, 0.3, lyapunov=0.01, lyapunov_spread=0.001, forced=False).regime == "chaotic"
    assert classify("ok", False, 0.3).regime == "undetermined"  # no exponent (solver.lyapunov = "off")
    assert set(REGIMES) >= {
        "no-contact",
        "full-annular-rub",
        "periodic-partial-rub",
        "quasi-periodic",
        "chaotic",
        "self-excited-whirl",
        "undetermined",
        "runaway",
        "failed",
    }


def test_regime_codes_of_existing_study_stores_are_kept() -> None:
    """Study stores hold regimes as codes (indices of REGIMES): new labels only come after the old ones."""
    old = ("no-contact", "full-annular-rub", "periodic-partial-rub", "quasi-periodic", "chaotic", "runaway")
    assert REGIMES[: len(old) + 2] == (*old, "failed", "not-run")


def _torus_section(n: int) -> np.ndarray:
    """Stroboscopic points of a two-frequency torus: the section is a closed curve."""
    k = np.arange(n)
    angle = 2 * np.pi * k * (math.sqrt(5) - 1) / 2
    return np.column_stack([np.cos(angle) + 0.2 * np.cos(2 * angle), np.sin(angle)])


def test_zero_one_test_tells_regular_from_chaotic_series() -> None:
    """The 0-1 test (docs/theory.md §7.2): K near 0 on periodic and quasi-periodic series, near 1 on the
    logistic map at r = 4 (chaotic, exponent ln 2) and on white noise."""
    k = np.arange(1000)
    periodic = np.cos(2 * np.pi * k / 7)
    quasi = np.cos(2 * np.pi * k * (math.sqrt(5) - 1) / 2) + 0.5 * np.cos(2 * np.pi * k * (math.sqrt(2) - 1))
    x = np.empty(1000)
    x[0] = 0.3
    for j in range(999):
        x[j + 1] = 4.0 * x[j] * (1.0 - x[j])
    for series in (periodic, quasi, _torus_section(400)[:, 0]):
        assert zero_one(series) < 0.2
    assert zero_one(x) > 0.8
    assert zero_one(np.random.default_rng(3).normal(size=1000)) > 0.8
    assert math.isnan(zero_one(x[:10]))
    assert zero_one(np.ones(100)) == 0.0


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
