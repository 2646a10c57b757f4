"""Steady-state detection (stroboscopic map) and the batch driver."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rubdyn
from internals import STROBE_WINDOW, strobe_residual
from rubdyn.analysis.simulate import simulate_batch


def _sequence(count: int, fn) -> np.ndarray:
    return np.ascontiguousarray(np.array([fn(k) for k in range(count)], dtype=float))


def test_geometric_decay_distance_is_extrapolated() -> None:
    # z_k = z* + c rho^k: the distance of the last point to z* is |c| rho^(N-1)
    rho = 0.99
    fixed = np.array([1.0, -2.0, 0.5])
    c = np.array([1e-3, 2e-3, -1e-3])
    pts = _sequence(STROBE_WINDOW, lambda k: fixed + c * rho**k)
    m, est = strobe_residual(pts, pts.shape[0], 1e-14)
    true = np.abs(c * rho ** (STROBE_WINDOW - 1)).max() / np.abs(pts[-1]).max()
    assert m == 1
    # the successive differences alone would claim ~100x less
    diff = np.abs(pts[-1] - pts[-2]).max() / np.abs(pts[-1]).max()
    assert diff < true / 50
    assert true <= est <= 1.2 * true


def test_period_two_is_recognised() -> None:
    a = np.array([1.0, 0.0, 0.3])
    b = np.array([-1.0, 0.5, 0.3])
    pts = _sequence(STROBE_WINDOW, lambda k: a if k % 2 == 0 else b)
    m, est = strobe_residual(pts, pts.shape[0], 1e-12)
    assert m == 2 and est < 1e-15


def test_neutral_drift_below_floor_counts_as_converged() -> None:
    pts = _sequence(STROBE_WINDOW, lambda k: np.array([1.0 + 1e-10 * math.sin(0.3 * k), 2.0]))
    m, est = strobe_residual(pts, pts.shape[0], 1e-8)
    assert m == 1 and est < 1e-9


def test_quasi_periodic_sequence_is_not_converged() -> None:
    pts = _sequence(STROBE_WINDOW, lambda k: np.array([math.cos(0.7 * k), math.sin(0.7 * k)]))
    _, est = strobe_residual(pts, pts.shape[0], 1e-8)
    assert est == math.inf


def test_too_few_points() -> None:
    pts = _sequence(5, lambda k: np.array([1.0]))
    assert strobe_residual(pts, 5, 1e-8) == (0, math.inf)


def _coupled_linear_rotor_amplitude(speed: float) -> float:
    """|r_r| of the coupled linear steady state, from the equations of docs/theory.md §2.3 written out here."""
    zr, gm, gk, cs = 0.05, 0.5, 2.0, 2 * 0.05 * math.sqrt(2.0)
    gw, kw = 3.0, 1.6
    w = speed
    # unknowns: complex forward amplitudes of x_r, y_r, x_s, y_s, w for the real forcing
    # x_r'' + ... = Re(-i Omega^2 e^{i Omega t}) (eps_m = i), y_r'' + ... = Re(Omega^2 e^{i Omega t})
    M = np.diag([1, 1, gm, gm, gw]).astype(complex)
    C = np.array(
        [
            [2 * zr, 0, 0, 0, 0],
            [0, 2 * zr, 0, 0, -2 * zr],
            [0, 0, cs, 0, 0],
            [0, 0, 0, cs, -cs],
            [0, -2 * zr, 0, -cs, 2 * zr + cs],
        ],
        dtype=complex,
    )
    K = np.array(
        [[1, 0, 0, 0, 0], [0, 1, 0, 0, -1], [0, 0, gk, 0, 0], [0, 0, 0, gk, -gk], [0, -1, 0, -gk, kw + 1 + gk]],
        dtype=complex,
    )
    F = w**2 * np.array([-1j, 1, 0, 0, 0])
    X = np.linalg.solve(K - w**2 * M + 1j * w * C, F)
    t = np.linspace(0, 2 * np.pi / w, 4096, endpoint=False)
    xr = (X[0] * np.exp(1j * w * t)).real
    yr = (X[1] * np.exp(1j * w * t)).real
    return float(np.hypot(xr, yr).max())


def test_slow_coupled_wing_mode_needs_and_gets_a_longer_transient() -> None:
    # From rest the coupled wing mode (decay ~0.002 per time unit) dominates the transient.
    speed = 0.5
    base = {"initial": "rest", "transient_periods": 100, "record_periods": 4, "samples_per_period": 512}
    short = rubdyn.simulate(rubdyn.Config(solver={**base, "max_transient_periods": 100}), speed)
    assert not short.attrs["steady_converged"]
    assert short.attrs["steady_residual"] > 1e-6
    adaptive = rubdyn.simulate(rubdyn.Config(solver={**base, "max_transient_periods": 5000}), speed)
    assert adaptive.attrs["steady_converged"]
    assert adaptive.attrs["transient_periods_used"] > 300
    assert adaptive.attrs["steady_period_multiple"] == 1
    expected = _coupled_linear_rotor_amplitude(speed)
    assert adaptive.attrs["rotor_max"] == pytest.approx(expected, rel=2e-5)
    assert abs(short.attrs["rotor_max"] - expected) > abs(adaptive.attrs["rotor_max"] - expected)


def test_batch_equals_serial() -> None:
    cfg = rubdyn.Config(solver={"transient_periods": 40, "max_transient_periods": 40, "record_periods": 3})
    speeds = [0.5, 1.6, 2.0]
    batch = simulate_batch(cfg, speeds)
    for speed, ds in zip(speeds, batch):
        one = rubdyn.simulate(cfg, speed)
        for name in ("rotor_x", "rotor_y", "stator_x", "wing_y", "contact"):
            np.testing.assert_array_equal(ds[name].values, one[name].values)
        assert ds.attrs["n_steps"] == one.attrs["n_steps"]
