"""Blade-release events with a free shaft (docs/theory.md §16): closed forms, energy, the Sommerfeld effect, ramps."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp, trapezoid
from scipy.optimize import brentq

import rubdyn
from oracles.event import free_shaft_rhs
from rubdyn.analysis.event import event
from rubdyn.config import units
from rubdyn.config.schema import config_from_dict

FAR = 1000.0  # a clearance the orbit never reaches: no rub
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def jeffcott_event(torque, drag, *, inertia=20.0, release_speed=0.5, duration=600.0, **extra):
    """A rotor-stator config whose event has a constant air torque (a flat table) and a viscous drag."""
    return config_from_dict(
        {
            "formulation": "rotor-stator",
            "contact": extra.pop("contact", {"clearance": FAR}),
            "event": {
                "inertia": inertia,
                "release_speed": release_speed,
                "torque_table": [[0.0, torque], [1.0, torque]],
                "drag": [0.0, drag, 0.0],
                "duration": duration,
                **extra,
            },
        },
        "test",
    )


def test_settles_where_the_torques_balance_and_then_matches_the_steady_response():
    """No rub: T_0 = d_1 Omega + c Omega |X|^2 (the drag and the power the unbalance response absorbs, per radian)."""
    torque, drag = 2.0, 3.0
    cfg = jeffcott_event(torque, drag, duration=1500.0)
    ds = event(cfg)
    zeta, eps = cfg.rotor.zeta, abs(cfg.rotor.eps_m)

    def amplitude(w):
        return eps * w * w / abs(1.0 - w * w + 2j * zeta * w)

    balance = brentq(lambda w: torque - drag * w - 2.0 * zeta * w * amplitude(w) ** 2, 0.1, 0.99)
    assert ds.attrs["settled"] == "yes"
    assert ds.attrs["settled_speed"] == pytest.approx(balance, rel=1e-4)
    tail = ds.time > ds.time[-1] - 100.0
    radius = np.hypot(ds.rotor_x[tail], ds.rotor_y[tail])
    assert float(radius.mean()) == pytest.approx(amplitude(balance), rel=1e-3)
    steady = rubdyn.simulate(cfg, float(ds.attrs["settled_speed"]))
    assert float(radius.max()) == pytest.approx(float(np.hypot(steady.rotor_x, steady.rotor_y).max()), rel=1e-3)


def _passes(final_speed):
    return final_speed > 1.2  # beyond the critical speed 1


def test_capture_at_the_critical_speed_brackets_the_same_threshold_as_solve_ivp():
    """The Sommerfeld effect: a weak torque stalls below the critical speed, a strong one passes; solve_ivp agrees."""
    drag = 3.0
    lo, hi = 6.0, 8.0
    assert not _passes(float(event(jeffcott_event(lo, drag)).speed[-1]))
    assert _passes(float(event(jeffcott_event(hi, drag)).speed[-1]))
    for _ in range(3):
        mid = 0.5 * (lo + hi)
        if _passes(float(event(jeffcott_event(mid, drag)).speed[-1])):
            hi = mid
        else:
            lo = mid
    captured = event(jeffcott_event(lo, drag))
    assert captured.attrs["captured_near"] == pytest.approx(1.0, rel=1e-9)
    for torque, passes in ((lo, False), (hi, True)):
        cfg = jeffcott_event(torque, drag)
        ds = event(cfg)
        f = free_shaft_rhs(cfg, 20.0, lambda w, T=torque: T - drag * w)
        sol = solve_ivp(f, (0.0, 600.0), ds.state_initial.values, method="DOP853", rtol=1e-9, atol=1e-9)
        assert bool(_passes(sol.y[-1, -1])) is passes
        assert float(ds.speed[-1]) == pytest.approx(sol.y[-1, -1], rel=1e-4)


def test_event_with_rub_and_release_follows_solve_ivp():
    """A release into rub (two switches and more), the whole state against the independent free-shaft RHS."""
    cfg = jeffcott_event(
        0.5,
        0.2,
        inertia=200.0,
        release_speed=1.6,
        duration=60.0,
        blade_off=1.6,
        blade_angle=90.0,
        release_time=5.0,
        release_duration=3.0,
        contact={"clearance": 2.0, "friction": 0.1},
    )
    cfg = cfg.model_copy(update={"solver": cfg.solver.model_copy(update={"rtol": 1e-10, "atol": 1e-10})})
    ds = event(cfg)
    assert ds.contact.values.any() and (~ds.contact.values.astype(bool)).any()
    f = free_shaft_rhs(cfg, 200.0, lambda w: 0.5 - 0.2 * w, blade=(5.0, 3.0, 1.6j))
    sol = solve_ivp(
        f, (0.0, 60.0), ds.state_initial.values, method="DOP853", rtol=1e-11, atol=1e-11, t_eval=ds.time.values
    )
    y = np.column_stack([ds[name].values for name in ds.state.values])
    scale = np.abs(sol.y.T).max(axis=0)
    assert np.max(np.abs(y - sol.y.T) / scale) < 1e-6


def _energy_terms(ds, cfg, inertia, drag):
    """Mechanical energy (without the contact's elastic energy) and the power into it, from the record alone (numpy)."""
    from oracles.hb_oracles import linear_matrices, stator_damping

    n = 4 if cfg.formulation == "rotor-stator" else 5
    M, C, K = linear_matrices(cfg.formulation, zr=cfg.rotor.zeta, cs=stator_damping())
    q = np.column_stack([ds[name].values for name in ds.state.values[:n]])
    v = np.column_stack([ds[name].values for name in ds.state.values[n : 2 * n]])
    phi, w = ds.phase.values, ds.speed.values
    eps = cfg.rotor.eps_m * np.exp(1j * phi)
    lever = 1j * eps  # d(unbalance position)/d(phi)
    coupling = w * (np.conj(lever) * (v[:, 0] + 1j * v[:, 1])).real  # Omega Re(conj(i eps e^{i phi}) r_r')
    kinetic = 0.5 * np.einsum("ti,ij,tj->t", v, M, v) + coupling + 0.5 * inertia * w**2
    potential = 0.5 * np.einsum("ti,ij,tj->t", q, K, q)
    fc = ds.force_x.values + 1j * ds.force_y.values
    d = ds.gap_x.values + 1j * ds.gap_y.values
    dd = (v[:, 0] + 1j * v[:, 1]) - (v[:, 2] + 1j * v[:, 3])
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(np.abs(d) > 0, d / np.abs(d), 0.0)
    slip = dd + w * cfg.contact.radius * 1j * u
    elastic = cfg.contact.stiffness_ratio * np.maximum(np.abs(d) - cfg.contact.clearance, 0.0)
    # the contact force's power on the system, minus the rate of its elastic energy k_c pen pen'
    pen_rate = (np.conj(u) * dd).real
    contact_power = -(np.conj(fc) * slip).real + elastic * pen_rate
    air = 0.5 - drag * w
    power = air * w - np.einsum("ti,ij,tj->t", v, C, v) + contact_power
    elastic_energy = 0.5 * cfg.contact.stiffness_ratio * np.maximum(np.abs(d) - cfg.contact.clearance, 0.0) ** 2
    return kinetic + potential + elastic_energy, power, coupling


@pytest.mark.parametrize("formulation", ["rotor-stator", "coupled"])
def test_energy_balance_with_rub_with_and_without_the_wing(formulation):
    """Energy change = work of the air and drag minus damping and rub dissipation; the unbalance exchange matters."""
    inertia, drag = 50.0, 0.2
    cfg = config_from_dict(
        {
            "formulation": formulation,
            "contact": {"clearance": 2.0, "friction": 0.1, "friction_law": "sliding"},
            "solver": {"rtol": 1e-10, "atol": 1e-10},
            "event": {
                "inertia": inertia,
                "release_speed": 1.6,
                "torque_table": [[0.0, 0.5], [1.0, 0.5]],
                "drag": [0.0, drag, 0.0],
                "duration": 40.0,
                "samples_per_period": 512,
            },
        },
        "test",
    )
    ds = event(cfg)
    assert ds.contact.values.any()
    energy, power, coupling = _energy_terms(ds, cfg, inertia, drag)
    t = ds.time.values
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    scale = energy.max()
    assert np.max(np.abs(energy - energy[0] - work)) < 1e-4 * scale
    # the unbalance's share of the energy is far above that tolerance: without it the balance could not hold
    assert np.ptp(coupling) > 100 * 1e-4 * scale


def _two_stations_sliding():
    """`examples/two_stations.toml` (a general system) with sliding friction at both stations."""
    data = tomllib.loads((EXAMPLES / "two_stations.toml").read_text())
    for station in data["contact"].values():
        station["friction_law"] = "sliding"
    return data


def _engine_event(inertia: float, rate: float):
    """The finite-element engine example (ROSS rotor, reduced, speed tables) with a constant torque ``J rate``, SI units."""
    from rubdyn.config import units
    from rubdyn.config.event import Event

    cfg = rubdyn.load_config(EXAMPLES / "engine" / "engine.toml")
    w_r = units.omega_r(cfg)
    torque = inertia * rate * w_r * w_r  # N m: rate in omega_r^2 units
    seconds = 50.0 / w_r
    spec = Event(inertia=inertia, release_speed=900.0, torque_table=((0.0, torque), (1.0, torque)), duration=seconds)
    return cfg.model_copy(
        update={"event": spec, "solver": cfg.solver.model_copy(update={"rtol": 1e-10, "atol": 1e-12})}
    )


# the engine case (35 s: the error-controlled reduction keeps 24 coordinates) runs with -m slow; the other two
# check the same identity in the default suite
@pytest.mark.parametrize("system", ["coupled", "two_stations", pytest.param("engine", marks=pytest.mark.slow)])
def test_very_large_inertia_is_the_ramp_of_the_same_speed_history(system):
    """J -> infinity with T = J rate: Omega' -> rate, and the event is `rubdyn.ramp` of that linear profile.

    On a built-in formulation, a general system with two rubbing stations, and the finite-element engine
    (whose gyroscopic and bearing terms follow the speed through its tables in both runs).
    """
    inertia, rate = 1e13, -0.01  # the rub torque / J (up to 1e-9 here) is what the event adds to the ramp
    if system == "engine":
        rate = -0.001  # from about 900 rpm (0.226 omega_ref): the speed stays positive over the run
        cfg = _engine_event(inertia, rate)
    else:
        data = {"formulation": "coupled"} if system == "coupled" else _two_stations_sliding()
        data["event"] = {
            "inertia": inertia,
            "release_speed": 2.0 if system == "coupled" else 1.48,
            "torque_table": [[0.0, inertia * rate], [1.0, inertia * rate]],
            "duration": 50.0,
        }
        data["solver"] = {**data.get("solver", {}), "rtol": 1e-10, "atol": 1e-12}
        cfg = config_from_dict(data, "test")
    ds = units.normalised(event(cfg))  # the engine's event is in rpm and s: compared in the solver's units
    w0 = float(ds.speed[0])
    profile = rubdyn.ramp_profile(
        kind="linear", start=w0, stop=w0 + 1.2 * rate * 50.0, rate=-rate
    )  # outlasts the event
    dt = float(ds.attrs["sample_step"])
    rp = units.normalised(rubdyn.ramp(cfg, profile, dt=dt, state0=ds.state_initial.values[:-2]))
    k = ds.time.size
    np.testing.assert_allclose(ds.speed.values, rp.speed.values[:k], rtol=1e-6)
    names = [name for name in ds.state.values[: ds.sizes["state"] // 2 - 1]]
    scale = max(float(np.abs(rp[name]).max()) for name in names)
    worst = max(float(np.abs(ds[name].values - rp[name].values[:k]).max()) for name in names)
    assert worst < 1e-6 * scale
    if system == "two_stations":
        assert ds.contact.values.any()  # the rub at the stations is part of the comparison


def test_no_unbalance_torque_means_a_free_shaft_keeps_the_energy_of_its_torques():
    """Without unbalance, contact and lateral motion: J Omega' = T_0 - d_1 Omega, Omega(t) in closed form."""
    cfg = config_from_dict(
        {
            "formulation": "rotor-stator",
            "rotor": {"unbalance": [0.0, 0.0]},
            "contact": {"clearance": FAR},
            "event": {
                "inertia": 4.0,
                "release_speed": 1.0,
                "torque_table": [[0.0, 1.0], [1.0, 1.0]],
                "drag": [0.0, 0.5, 0.0],
                "duration": 20.0,
            },
        },
        "test",
    )
    ds = event(cfg)
    t = ds.time.values
    expected = 2.0 + (1.0 - 2.0) * np.exp(-0.5 * t / 4.0)
    np.testing.assert_allclose(ds.speed.values, expected, rtol=1e-7)
    np.testing.assert_allclose(ds.phase.values, 2.0 * t - 8.0 * (1.0 - np.exp(-t / 8.0)), rtol=1e-7, atol=1e-9)
    assert math.isfinite(float(trapezoid(ds.air_torque.values, t)))
