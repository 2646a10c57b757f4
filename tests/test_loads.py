"""Support and mount loads (`rubdyn.mount_loads`, docs/theory.md §17, eq. 60).

The loads are checked against the spring and damper forces recomputed here
from the config's own numbers (its ``[dimensional]`` or ``[spring]``,
``[mode]`` and ``[loads]`` tables), with the state history of a real run,
never from the assembly the code under test reads.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import rubdyn
from conftest import synthetic_loads
from rubdyn.config import units
from rubdyn.errors import RubdynError
from rubdyn.io import provenance

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: relative agreement of two evaluations of the same sums in another order
RTOL = 1e-12
SHORT = {"transient_periods": 20, "max_transient_periods": 20, "record_periods": 3}

# a coupled engine in SI units: anisotropic rotor support, a given stator damping
K_R, M_R, C_R = 2.5e7, 250.0, 7905.7  # N/m, kg, N s/m
K_S, M_S, C_S = 5.0e7, 125.0, 4000.0
ROTOR_KXY, ROTOR_CXY = (1.0, 1.3), (0.8, 1.1)
MM = 1e-3  # m per mm


def dimensional_config() -> rubdyn.Config:
    return rubdyn.config_from_dict(
        {
            "formulation": "coupled",
            "dimensional": {
                "rotor_mass": M_R,
                "rotor_stiffness": K_R,
                "rotor_damping": C_R,
                "stator_mass": M_S,
                "stator_stiffness": K_S,
                "stator_damping": C_S,
                "wing_mass": 750.0,
                "wing_stiffness": 4.0e7,
            },
            "rotor": {"stiffness_xy": list(ROTOR_KXY), "damping_xy": list(ROTOR_CXY)},
            "solver": SHORT,
        }
    )


def test_coupled_loads_in_newtons_equal_the_support_forces():
    """Rotor and stator supports of ``coupled`` end on the wing: F = k (r - w) + c (v - w') per axis, in N."""
    cfg = dimensional_config()
    ds = rubdyn.simulate(cfg, 2.5)  # the rotor rubs a third of the time
    assert ds.attrs["status"] == "ok" and ds.sizes["time"] > 0
    loads = rubdyn.mount_loads(ds)
    omega_r = math.sqrt(K_R / M_R)
    assert loads["load_x"].attrs["units"] == "N" and loads.time.attrs["units"] == "s"
    np.testing.assert_allclose(loads.time.values, units.normalised(ds).time.values / omega_r, rtol=RTOL)
    assert list(loads.support.values) == ["rotor_support", "stator_support"]
    assert list(loads.second_end.values) == ["pylon", "pylon"]

    def metres(name):  # h-units are mm in a dimensional config
        return ds[name].values * MM

    def metres_per_s(name):  # velocities are mm/s
        return ds[name].values * MM

    wing, wing_v = metres("wing_y"), metres_per_s("wing_vy")
    expected = {
        ("rotor_support", "x"): ROTOR_KXY[0] * K_R * metres("rotor_x") + ROTOR_CXY[0] * C_R * metres_per_s("rotor_vx"),
        ("rotor_support", "y"): ROTOR_KXY[1] * K_R * (metres("rotor_y") - wing)
        + ROTOR_CXY[1] * C_R * (metres_per_s("rotor_vy") - wing_v),
        ("stator_support", "x"): K_S * metres("stator_x") + C_S * metres_per_s("stator_vx"),
        ("stator_support", "y"): K_S * (metres("stator_y") - wing) + C_S * (metres_per_s("stator_vy") - wing_v),
    }
    for (support, axis), force in expected.items():
        got = loads[f"load_{axis}"].sel(support=support).values
        np.testing.assert_allclose(got, force, rtol=1e-9, atol=1e-9 * np.abs(force).max())
    magnitude = np.hypot(expected[("rotor_support", "x")], expected[("rotor_support", "y")])
    np.testing.assert_allclose(loads["load_magnitude"].sel(support="rotor_support").values, magnitude, rtol=1e-9)


def test_ramp_loads_follow_the_run_down():
    """A ramp's record: ground supports of ``rotor-stator`` give F = k x + c v (N), with the speed history."""
    k_r, m_r = 2.5e7, 250.0
    cfg = rubdyn.config_from_dict(
        {"formulation": "rotor-stator", "dimensional": {"rotor_mass": m_r, "rotor_stiffness": k_r}, "solver": SHORT}
    )
    ds = rubdyn.ramp(cfg, rubdyn.ramp_profile(kind="linear", start=0.9, stop=0.5, rate=0.01))
    loads = rubdyn.mount_loads(ds)
    c_r = 2.0 * 0.05 * math.sqrt(k_r * m_r)  # the default zeta_r = 0.05
    assert ds.rotor_vy.attrs["units"] == "mm/s"
    expected = k_r * ds.rotor_y.values * MM + c_r * ds.rotor_vy.values * MM
    got = loads.load_y.sel(support="rotor_support").values
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    np.testing.assert_array_equal(loads.speed.values, ds.speed.values)
    envelope = rubdyn.load_envelope(loads, bins=1)
    assert (
        float(envelope.load_max.sel(support="rotor_support")[0])
        == loads["load_magnitude"].sel(support="rotor_support").max()
    )


def _general_expected(cfg: rubdyn.Config, ds: xr.Dataset) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every [spring.NAME]'s force on its second end, from the config's tables and the run's states.

    The static state solves ``K q_s = f_0`` with K written here from the
    springs and the modes (``m omega^2``), f_0 from ``[loads]``.
    """
    nodes, modes = cfg.node, cfg.mode
    dofs = [f"{n}_{a}" for n, node in nodes.items() if node.part != "mount" for a in "xy"] + list(modes)
    index = {name: i for i, name in enumerate(dofs)}

    def row(node: str, axis: int) -> np.ndarray:
        """The displacement of ``node`` along ``axis`` as a row acting on the DOFs."""
        r = np.zeros(len(dofs))
        if node == "ground":
            return r
        if nodes[node].part != "mount":
            r[index[f"{node}_{'xy'[axis]}"]] = 1.0
            return r
        for name, mode in modes.items():
            r[index[name]] = mode.participation.get(node, (0.0, 0.0))[axis]
        return r

    K = np.zeros((len(dofs), len(dofs)))
    for spring in cfg.spring.values():
        for axis in range(2):
            d = row(spring.ends[0], axis) - row(spring.ends[1], axis)
            K += spring.stiffness[axis] * np.outer(d, d)
    for name, mode in modes.items():
        K[index[name], index[name]] += mode.mass * mode.frequency**2  # normalised input: omega in omega_r
    f0 = np.zeros(len(dofs))
    for name, node in nodes.items():
        if node.part != "mount":
            f0[index[f"{name}_y"]] -= node.mass * cfg.loads.gravity * cfg.loads.load_factor
    for name, (fx, fy) in cfg.loads.forces.items():
        f0 += fx * row(name, 0) + fy * row(name, 1)
    q_s = np.linalg.solve(K, f0)
    q = np.stack([ds[name].values for name in dofs], axis=1) + q_s
    v = np.stack([ds[f"{n[:-2]}_v{n[-1]}"].values if n not in modes else ds[f"{n}_v"].values for n in dofs], axis=1)
    out = {}
    for name, spring in cfg.spring.items():
        forces = []
        for axis in range(2):
            d = row(spring.ends[0], axis) - row(spring.ends[1], axis)
            forces.append(spring.stiffness[axis] * (q @ d) + spring.damping[axis] * (v @ d))
        out[name] = (forces[0], forces[1])
    return out


def test_general_loads_equal_the_spring_forces_with_the_static_preload():
    """Every [spring.NAME] of examples/two_stations.toml, static preload (gravity, forces) included."""
    cfg = rubdyn.load_config(EXAMPLES / "two_stations.toml").replace(solver=SHORT)
    ds = rubdyn.simulate(cfg, 1.2)
    loads = rubdyn.mount_loads(ds)
    assert loads.load_x.attrs["units"] == "1" and loads.attrs["unit_system"] == "normalised"
    assert list(loads.support.values) == list(cfg.spring)
    expected = _general_expected(cfg, ds)
    for name, (fx, fy) in expected.items():
        scale = max(np.abs(fx).max(), np.abs(fy).max())
        np.testing.assert_allclose(loads.load_x.sel(support=name).values, fx, rtol=0, atol=RTOL * 10 * scale)
        np.testing.assert_allclose(loads.load_y.sel(support=name).values, fy, rtol=0, atol=RTOL * 10 * scale)


def test_mounts_carry_the_engine_weight_at_rest():
    """The static preloads of the two mounts add up to the weights of all four masses plus the casing's force."""
    cfg = rubdyn.load_config(EXAMPLES / "two_stations.toml")
    record = {name: ("time", np.zeros(2)) for name in _state_names(cfg)}
    ds = xr.Dataset(record, coords={"time": [0.0, 1.0], "state": _state_names(cfg)}, attrs=provenance(cfg))
    loads = rubdyn.mount_loads(ds)
    weight = sum(node.mass for node in cfg.node.values() if node.part != "mount") * cfg.loads.gravity
    applied = cfg.loads.forces["casing"][1]
    mounts = loads.sel(support=["front_mount", "rear_mount"])
    assert float(mounts.preload_y.sum()) == pytest.approx(-weight + applied, rel=RTOL)
    assert float(mounts.preload_x.sum()) == pytest.approx(0.0, abs=RTOL)
    # at rest (q = 0) the load is the preload
    np.testing.assert_array_equal(loads.load_y.values[0], loads.preload_y.values)


def _state_names(cfg: rubdyn.Config) -> list[str]:
    from internals import build

    return list(build(cfg).state_names)


def test_rotor_stator_support_is_to_the_ground():
    """``rotor-stator``: both supports end on the ground; at q = 0, v = 1 the load is the damping coefficient."""
    cfg = rubdyn.config_from_dict({"formulation": "rotor-stator", "rotor": {"zeta": 0.07}})
    names = _state_names(cfg)
    values = {name: ("time", [1.0 if name == "rotor_vx" else 0.0]) for name in names}
    ds = xr.Dataset(values, coords={"time": [0.0], "state": names}, attrs=provenance(cfg))
    loads = rubdyn.mount_loads(ds)
    assert list(loads.second_end.values) == ["ground", "ground"]
    assert float(loads.load_x.sel(support="rotor_support")[0]) == pytest.approx(2.0 * 0.07, rel=RTOL)
    assert float(loads.load_y.sel(support="rotor_support")[0]) == 0.0


def test_envelope_is_the_largest_load_per_speed_bin():
    t = np.linspace(0.0, 50.0, 2001)
    speed = 2.0 - t / 50.0
    load_x = np.sin(3.0 * t) * (1.0 + t)
    loads = synthetic_loads(t, load_x, 0.5 * load_x)
    loads["speed"] = ("time", speed)
    env = rubdyn.load_envelope(loads, bins=[1.0, 1.25, 1.5, 2.0])
    for k, (lo, hi) in enumerate([(1.0, 1.25), (1.25, 1.5), (1.5, 2.0)]):
        inside = (speed >= lo) & ((speed < hi) | (hi == 2.0))
        assert float(env.load_x_max[k, 0]) == np.abs(load_x[inside]).max()
        assert float(env.load_max[k, 0]) == pytest.approx(np.hypot(1.0, 0.5) * np.abs(load_x[inside]).max())
    with pytest.raises(RubdynError, match="speed history"):
        rubdyn.load_envelope(synthetic_loads(t, load_x))


def test_spectrum_of_a_rotating_load_is_one_forward_line():
    """A load vector ``A e^{i Omega t}`` turning with the shaft plus a preload: lines at +Omega and 0."""
    spp, periods, speed, amplitude, preload = 32, 4, 1.5, 3.0, -2.0
    t = np.arange(spp * periods) * (2.0 * math.pi / speed / spp)
    load = amplitude * np.exp(1j * speed * t) + 1j * preload
    loads = synthetic_loads(t, load.real, load.imag, samples_per_period=spp, speed=speed)
    spectrum = rubdyn.load_spectrum(loads).sel(support="mount")
    lines = dict(zip(np.round(spectrum.frequency.values, 9), spectrum.amplitude.values))
    assert lines[speed] == pytest.approx(amplitude, rel=RTOL)
    assert lines[0.0] == pytest.approx(abs(preload), rel=RTOL)
    assert lines[-speed] == pytest.approx(0.0, abs=RTOL)


def test_states_after_the_structure_are_ignored():
    """A record with the shaft speed as one more state (after ``[q, q']``) gives the same loads."""
    cfg = rubdyn.config_from_dict({"formulation": "coupled"})
    names = _state_names(cfg)
    rng = np.random.default_rng(7)
    values = {name: ("time", rng.normal(size=5)) for name in names}
    base = xr.Dataset(values, coords={"time": np.arange(5.0), "state": names}, attrs=provenance(cfg))
    extended = base.assign({"shaft_speed": ("time", np.full(5, 0.4))}).assign_coords(state=[*names, "shaft_speed"])
    xr.testing.assert_identical(
        rubdyn.mount_loads(base)[["load_x", "load_y"]], rubdyn.mount_loads(extended)[["load_x", "load_y"]]
    )
    shuffled = base.assign_coords(state=names[::-1])
    with pytest.raises(RubdynError, match="degrees of freedom"):
        rubdyn.mount_loads(shuffled)


def test_loads_need_a_rubdyn_time_history():
    with pytest.raises(RubdynError, match="config_toml"):
        rubdyn.mount_loads(xr.Dataset({"x": ("time", [0.0])}))
    cfg = rubdyn.config_from_dict({"formulation": "paper"})
    ds = xr.Dataset({"x": ("time", [0.0])}, attrs=provenance(cfg))
    with pytest.raises(rubdyn.ConfigError, match="not a physical assembly"):
        rubdyn.mount_loads(ds)
