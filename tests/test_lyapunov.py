"""The largest Lyapunov exponent (docs/theory.md §7.1) against closed forms, Floquet and scipy.

- a damped linear system: the exponent is the slowest modal decay rate, written from the parameters;
- a stable periodic rub orbit: ``ln |mu_max| / T`` of the harmonic-balance Floquet multipliers;
- a quasi-periodic torus: zero within its uncertainty; chaotic points of ``coupled`` and
  ``rotor-stator``: positive, and consistent with an independent two-trajectory estimate by
  ``solve_ivp`` on the plain-numpy equations (`oracles.lyapunov`);
- convergence: stable under halving the tolerance and doubling the averaging window.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import rubdyn
from internals import DEFAULT_PERIODS, exponent, window_periods
from oracles.common import FAR
from oracles.lyapunov import oracle_exponent
from rubdyn.post.regimes import CHAOS_SIGMAS


def config(formulation: str, **sections) -> rubdyn.Config:
    return rubdyn.Config.model_validate({"formulation": formulation, **sections})


def attrs(cfg: rubdyn.Config, speed: float) -> dict:
    return rubdyn.simulate(cfg, speed).attrs


@pytest.mark.parametrize("stator_zeta", [0.05, 0.01])
def test_damped_linear_system_decays_at_its_slowest_modal_rate(stator_zeta):
    """Without contact the separation obeys the free rotor and stator: x'' + 2 zeta_r x' + x = 0 and
    gamma_m x_s'' + c_s x_s' + gamma_k x_s = 0 (eq. 17: c_s = 2 zeta_s sqrt(gamma_k)), both underdamped."""
    cfg = config(
        "rotor-stator",
        contact={"clearance": FAR},
        stator={"zeta": stator_zeta},
        solver={"lyapunov": "all"},
    )
    zeta_r = cfg.rotor.zeta
    c_s = 2.0 * stator_zeta * math.sqrt(cfg.stator.stiffness_ratio)
    expected = max(-zeta_r, -c_s / (2.0 * cfg.stator.mass_ratio))
    a = attrs(cfg, 0.7)
    assert a["regime"] == "no-contact"
    assert a["lyapunov"] == pytest.approx(expected, abs=1e-3)
    assert a["lyapunov"] == pytest.approx(expected, rel=1e-3)


@pytest.mark.parametrize(
    "formulation, speed",
    [
        ("rotor-stator", 1.6),  # partial rub, a real leading multiplier and a complex pair next
        ("rotor-stator", 1.8),
        ("coupled", 2.0),
    ],
)
def test_periodic_orbit_exponent_is_the_floquet_rate(formulation, speed):
    cfg = config(formulation, solver={"lyapunov": "all"})
    a = attrs(cfg, speed)
    assert a["steady_converged"] and a["regime"] == "periodic-partial-rub"
    hb = rubdyn.harmonic_balance(rubdyn.Config(formulation=formulation), speed, harmonics=40)
    assert hb.attrs["converged"]
    mult = hb.multiplier_x.values + 1j * hb.multiplier_y.values
    floquet = math.log(np.abs(mult).max()) / (2 * math.pi / speed)
    assert a["lyapunov"] == pytest.approx(floquet, abs=1e-3)


def test_quasi_periodic_torus_has_zero_exponent():
    cfg = config("rotor-stator")
    ds = rubdyn.simulate(cfg, 1.2)
    a = ds.attrs
    assert not a["steady_converged"] and a["regime"] == "quasi-periodic"
    assert abs(a["lyapunov"]) <= CHAOS_SIGMAS * a["lyapunov_spread"]
    assert a["zero_one"] < 0.5
    lam, spread = oracle_exponent(cfg, 1.2, ds.state_final.values, periods=60)
    assert abs(lam) < 0.02  # zero up to the 1/N convergence of a 60-period plain mean


@pytest.mark.parametrize(
    "formulation, speed",
    [
        ("coupled", 1.6),
        ("rotor-stator", 1.45),  # narrowband chaos: a spectral spread of 0.006, below the former threshold
    ],
)
def test_chaotic_points_have_a_positive_exponent_also_for_scipy(formulation, speed):
    cfg = config(formulation)
    ds = rubdyn.simulate(cfg, speed)
    a = ds.attrs
    assert a["regime"] == "chaotic"
    assert a["lyapunov"] > CHAOS_SIGMAS * a["lyapunov_spread"] > 0
    lam, spread = oracle_exponent(cfg, speed, ds.state_final.values, periods=60)
    assert lam > 2 * spread > 0
    # the same attractor: the two estimates agree within their combined uncertainty
    assert abs(lam - a["lyapunov"]) < CHAOS_SIGMAS * math.hypot(spread, a["lyapunov_spread"])


def test_chaotic_exponent_is_stable_under_tolerance_and_window():
    base = attrs(config("coupled"), 1.3)
    finer = attrs(config("coupled", solver={"rtol": 0.5e-8, "atol": 0.5e-10}), 1.3)
    longer = attrs(config("coupled", solver={"lyapunov_periods": 500}), 1.3)
    for other in (finer, longer):
        assert other["regime"] == base["regime"] == "chaotic"
        combined = math.hypot(base["lyapunov_spread"], other["lyapunov_spread"])
        assert abs(other["lyapunov"] - base["lyapunov"]) < CHAOS_SIGMAS * combined


def test_periodic_exponent_is_stable_under_tolerance_and_window():
    base = attrs(config("rotor-stator", solver={"lyapunov": "all"}), 1.6)
    finer = attrs(config("rotor-stator", solver={"lyapunov": "all", "rtol": 0.5e-8, "atol": 0.5e-10}), 1.6)
    longer = attrs(config("rotor-stator", solver={"lyapunov": "all", "lyapunov_periods": 500}), 1.6)
    assert finer["lyapunov"] == pytest.approx(base["lyapunov"], abs=1e-5)
    assert longer["lyapunov"] == pytest.approx(base["lyapunov"], abs=1e-4)


def test_slope_estimator_cancels_an_oscillating_growth():
    """Log-growths ln rho + a cos(k theta) (a complex leading pair): the slope finds ln rho / T, the
    uncertainty is the standard error of ten block means."""
    period, rate = 2.0, -0.01
    k = np.arange(250)
    logs = rate * period + 0.5 * np.cos(2.0 * k + 0.3)
    lam, spread = exponent(logs, period)
    assert lam == pytest.approx(rate, abs=1e-4)
    used = logs[-220:]  # 225 periods after the 25 of alignment: ten blocks of 22, the latest ones
    means = used.reshape(10, -1).mean(axis=1) / period
    assert spread == pytest.approx(means.std(ddof=1) / math.sqrt(10), rel=1e-12)
    assert math.isnan(exponent(logs[:20], period)[0])  # fewer than two periods per block


def test_off_switch_and_outputs():
    """``solver.lyapunov = "off"``: no exponent, a response that does not settle is ``undetermined``;
    a sweep stores the exponent per direction and speed, a rate in units of omega_r."""
    off = attrs(config("coupled", solver={"lyapunov": "off"}), 1.3)
    assert math.isnan(off["lyapunov"]) and off["regime"] == "undetermined"
    ds = rubdyn.sweep(config("coupled"), speeds=[1.3, 2.0], direction="cold")
    assert ds.lyapunov.attrs["quantity"] == ds.lyapunov_spread.attrs["quantity"] == "rate"
    assert ds.lyapunov.attrs["units"] == "1" and "omega_ref" in ds.lyapunov.attrs["normalisation"]
    assert ds.lyapunov.dims == ("direction", "speed")
    lam = ds.lyapunov.values[0]
    assert lam[0] > 0 and math.isnan(lam[1])  # 2.0 settles: no exponent in "auto"
    assert ds.regime.values[0].tolist() == ["chaotic", "periodic-partial-rub"]


def test_default_window_at_most_doubles_the_cost_of_its_point():
    """Unset, the window W (W companion periods, W - R of them beyond the record R) costs at most the
    transient and record of the point; set, it is what the user asked."""
    for transient, record in ((300, 100), (50, 100), (0, 10), (5000, 100), (10, 300)):
        cfg = config("coupled", solver={"record_periods": record})
        w = window_periods(cfg, transient)
        assert w <= DEFAULT_PERIODS
        assert w == 40 or w + max(0, w - record) <= transient + record, (transient, record, w)
    assert window_periods(config("coupled"), 300) == DEFAULT_PERIODS
    assert window_periods(config("coupled", solver={"lyapunov_periods": 1234}), 0) == 1234
    short = attrs(config("coupled", solver={"transient_periods": 30, "max_transient_periods": 30}), 1.3)
    assert short["lyapunov_periods"] == (30 + 2 * 100) // 2


def test_cli_summaries_show_the_exponent(cli, tmp_path):
    res = cli("simulate", "--formulation", "coupled", "--speed", "1.3", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "Lyapunov exponent" in res.stdout and "omega_r (over 200 periods)" in res.stdout
    res = cli(
        "sweep",
        "--formulation",
        "coupled",
        "--start",
        "1.3",
        "--stop",
        "1.4",
        "--step",
        "0.1",
        "--direction",
        "up",
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    assert "largest Lyapunov exponent: up +" in res.stdout
