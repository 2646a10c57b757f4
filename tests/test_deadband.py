"""The radial-clearance deadband law (docs/theory.md §4.6) against closed forms written here.

A Jeffcott rotor (mass ``m = 1``, support ``k_r = 1``, damping ``c``, unbalance
``e``) in a bearing of clearance ``h`` and stiffness ``k``: on a circular
synchronous orbit of radius ``r > h`` the gap's radial velocity is zero, so the
damper carries nothing and the bearing acts as the linear spring
``k (1 - h/r)``. The rotor's equation then gives

    ((k_r + k - m w^2) r - k h)^2 + (c w r)^2 = (m e w^2)^2,

a quadratic in ``r``; the chosen cases have exactly one root beyond ``h`` (the
other lies inside the clearance, and the linear orbit without the bearing
would reach beyond ``h``). The housing of `examples/deadband.toml` is heavy
(``10^6``) and damped, so it moves by about ``10^-6``: the oracle solves the
same orbit with the housing's linear response in it (a scalar equation in
``r``), which lies that close to the quadratic's root; time integration and
harmonic balance must both find it.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import rubdyn
from rubdyn import model

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "deadband.toml"
H, K, C_ROTOR, E = 0.5, 3.0, 0.1, 0.5  # the example's clearance, bearing stiffness, rotor damping, unbalance
M_H, K_H, C_H = 1e6, 1e4, 1e5  # the example's housing: mass, support stiffness and damping
#: steady_tol of the stroboscopic map is 1e-6 (relative to the state) and the integrator's rtol 1e-8: the
#: settled radius is within 1e-6 of the orbit's; HB's Newton tolerance is 1e-10 and the orbit is one harmonic
RADIUS_TOL = 1e-6


def _config(damping: float) -> rubdyn.Config:
    data = tomllib.loads(EXAMPLE.read_text())
    data["contact"]["bearing"]["damping"] = damping
    return rubdyn.Config(**data)


def _orbit_radius(speed: float) -> float:
    """The root beyond ``h`` of the quadratic of the module docstring; there is exactly one."""
    a = 1.0 + K - speed**2
    roots = np.roots([a * a + (C_ROTOR * speed) ** 2, -2.0 * a * K * H, (K * H) ** 2 - (E * speed**2) ** 2])
    beyond = [float(r.real) for r in roots if abs(r.imag) == 0.0 and r.real > H]
    assert len(beyond) == 1
    linear = E * speed**2 / abs(1.0 - speed**2 + 1j * C_ROTOR * speed)
    assert linear > H  # without the bearing the rotor would reach beyond the clearance
    return beyond[0]


def _radius_with_housing(speed: float) -> float:
    """The same orbit with the housing's own motion: ``|X - S| = r`` for the linear 2-DOF response at ``k (1 - h/r)``.

    The unique root beyond ``h``, found by scanning for sign changes, then by bisection.
    """
    from scipy.optimize import brentq

    def residual(r: float) -> float:
        kappa = K * (1.0 - H / r)
        Z = np.array(
            [
                [1.0 - speed**2 + 1j * C_ROTOR * speed + kappa, -kappa],
                [-kappa, K_H - M_H * speed**2 + 1j * C_H * speed + kappa],
            ]
        )
        X, S = np.linalg.solve(Z, np.array([E * speed**2, 0.0]))
        return abs(X - S) - r

    grid = np.linspace(H * (1.0 + 1e-9), 10.0 * H, 2001)
    values = np.array([residual(r) for r in grid])
    changes = np.flatnonzero(np.sign(values[1:]) != np.sign(values[:-1]))
    assert changes.size == 1
    k = int(changes[0])
    return brentq(residual, grid[k], grid[k + 1], xtol=1e-15, rtol=1e-15)


CASES = [(0.8, 0.0), (0.8, 0.3), (1.5, 0.0), (1.5, 0.3)]


@pytest.mark.parametrize(("speed", "damping"), CASES)
def test_time_integration_settles_on_the_closed_form_radius(speed, damping):
    """The settled orbit is circular with the quadratic's radius, with and without the damper."""
    r = _radius_with_housing(speed)
    # the housing moves by about k (1 - h/r) r / (m_h w^2): the quadratic's radius is that close
    assert abs(r - _orbit_radius(speed)) < 2.0 * K * (r - H) / (M_H * speed**2)
    ds = rubdyn.simulate(_config(damping), speed)
    assert ds.attrs["status"] == "ok" and ds.attrs["steady_converged"]
    gap = np.hypot(ds.gap_x.values, ds.gap_y.values).ravel()
    assert np.abs(gap - r).max() < RADIUS_TOL
    assert bool(ds.contact.values.all())
    # no friction: the force is radial, along the gap, and it carries no rub torque
    assert np.abs(ds.rub_torque.values).max() == 0.0
    # the spring alone carries it: what is left of the transient moves |d| by ~1e-8 a period, so the damper's share is below
    assert ds.normal_force.values.ravel() == pytest.approx(K * (gap - H), rel=1e-7)


@pytest.mark.parametrize(("speed", "damping"), CASES)
def test_harmonic_balance_finds_the_closed_form_radius(speed, damping):
    """Harmonic balance of the same general config: the same radius, in contact all round, stable."""
    r = _radius_with_housing(speed)
    ds = rubdyn.harmonic_balance(_config(damping), speed, harmonics=4)
    assert ds.attrs["converged"] and ds.attrs["stability"] == "stable"
    assert float(ds.station_contact_fraction.values[0]) == 1.0
    assert abs(float(ds.station_gap_max.values[0]) - r) < RADIUS_TOL
    assert float(ds.station_normal_force_max.values[0]) == pytest.approx(K * (r - H), abs=K * RADIUS_TOL)


def test_the_options_name_the_law():
    """What a run lists as the config's options names the station's law, not the rub's options."""
    assert "bearing: deadband law (radial clearance), damping 0.3" in rubdyn.load_config(EXAMPLE).options()


def _row(damping: float) -> np.ndarray:
    return model.build(_config(damping)).stations[0]


def _state(dx, dy, vx, vy):
    """The example's state ``[disc x, y, housing x, y, velocities]`` with the housing at rest at the origin."""
    return np.array([dx, dy, 0.0, 0.0, vx, vy, 0.0, 0.0])


def test_force_inside_and_beyond_the_clearance():
    """Zero contact inside the clearance; beyond it ``(k (|d| - h) + c |d|') d/|d|``, written out here."""
    c_b = 0.3
    par = _row(c_b)
    n = 4
    inside = _state(0.3, 0.2, 1.0, -2.0)
    assert not model.in_contact_cs(inside, n, 1.0, 0.0, 1.0, par)
    assert model.switch_value(0.0, inside, n, 1.0, par) < 0.0
    dx, dy, vx, vy = 0.6, -0.4, 0.2, 0.5
    y = _state(dx, dy, vx, vy)
    rad = math.hypot(dx, dy)
    fr = K * (rad - H) + c_b * (dx * vx + dy * vy) / rad
    assert model.in_contact_cs(y, n, 1.0, 0.0, 1.0, par)
    assert model.contact_force_cs(y, n, 1.0, 0.0, 1.0, par) == pytest.approx((fr * dx / rad, fr * dy / rad), rel=1e-14)
    assert model.normal_force(y, n, 1.0, 0.0, 1.0, par) == pytest.approx(fr, rel=1e-14)
    assert model.contact_torque_cs(y, 1.0, 0.0, 1.0, 2.0, par) == 0.0


def test_the_damper_never_pulls():
    """Beyond the clearance but leaving fast, ``k (|d| - h) + c |d|' < 0``: contact has ended (no pull)."""
    par = _row(0.3)
    dx, dy = 0.55, 0.0
    y = _state(dx, dy, -1.0, 0.0)  # f_r = 3 * 0.05 - 0.3 * 1 < 0
    assert K * (dx - H) - 0.3 < 0.0
    assert not model.in_contact_cs(y, 4, 1.0, 0.0, 1.0, par)
    assert model.switch_value(0.0, y, 4, 1.0, par) == pytest.approx(K * (dx - H) - 0.3, rel=1e-14)
    assert model.contact_mask_cs(y, 4, 1.0, 0.0, 1.0, model.build(_config(0.3)).stations) == 0
    # undamped, the same state is in contact
    assert model.in_contact_cs(y, 4, 1.0, 0.0, 1.0, _row(0.0))


def test_jacobian_against_central_differences():
    """`contact_jacobian_cs` of the deadband against central differences of its force, positions and velocities."""
    par = _row(0.3)
    n = 4
    y = _state(0.6, -0.4, 0.2, 0.5)
    y[2], y[3], y[6], y[7] = 0.01, -0.02, 0.03, 0.04
    J = np.zeros((2, 2 * n))
    model.contact_jacobian_cs(y, n, 1.0, 0.0, 1.0, par, J)
    step = 1e-6
    for j in range(2 * n):
        up, down = y.copy(), y.copy()
        up[j] += step
        down[j] -= step
        fd = (
            np.array(model.contact_force_cs(up, n, 1.0, 0.0, 1.0, par))
            - model.contact_force_cs(down, n, 1.0, 0.0, 1.0, par)
        ) / (2.0 * step)
        assert J[:, j] == pytest.approx(fd, abs=1e-8)


@pytest.mark.parametrize(
    ("key", "value", "words"),
    [
        ("friction", "0.2", 'contact.bearing.friction: not a key of law = "deadband"'),
        ("damping", "-0.1", "contact.bearing.damping = -0.1: must be a finite number >= 0"),
        ("stiffness_ratio", "0.0", "contact.bearing.stiffness_ratio = 0.0: must be a finite number >= 1e-06"),
        ("law", '"spring"', "contact.bearing.law = 'spring': Input should be 'rub' or 'deadband'"),
    ],
)
def test_bad_deadband_input_is_one_line_and_exit_2(key, value, words, tmp_path, cli):
    """A wrong value or a key of another law: one line naming it and what is allowed, exit 2."""
    text = EXAMPLE.read_text()
    lines = [line for line in text.splitlines() if not line.startswith(f"{key} =")]
    at = lines.index("[contact.bearing]") + 1
    lines.insert(at, f"{key} = {value}")
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(lines) + "\n")
    result = cli("simulate", path, "--speed", "0.8", "--out", tmp_path / "run.nc")
    assert result.returncode == 2
    message = result.stderr.strip()
    assert len(message.splitlines()) == 1 and words in message
    assert "Traceback" not in result.stderr + result.stdout
