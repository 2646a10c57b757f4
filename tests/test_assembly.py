"""The assembler of general systems (`rubdyn.model.assembly`): presets, general tables, static loads.

The built-in formulations' presets must give the matrices of
`rubdyn.model.system.linear_matrices` bit for bit; a general config of the
same structure must give them to rounding; the other expected values are
written by hand here (dynamic stiffness matrices, static deflections).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from internals import _unbalance_load, assemble, linear_matrices, node_histories, preset, static_gaps
from rubdyn.config.schema import Config, config_from_dict, load_config
from rubdyn.errors import ConfigError

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
RTOL = 1e-14

PRESET_CASES = {
    "coupled default": {},
    "rotor-stator default": {"formulation": "rotor-stator"},
    "anisotropic": {
        "rotor": {"stiffness_xy": [0.7, 1.3], "damping_xy": [0.2, 3.0], "zeta": 0.031, "unbalance": [0.3, -0.7]},
        "stator": {"stiffness_xy": [1.1, 0.6], "damping_xy": [0.0, 2.5], "zeta": 0.07},
        "wing": {"zeta": 0.02, "mass_ratio": 2.2, "stiffness_ratio": 0.9},
    },
    "modal convention": {"stator": {"damping_convention": "modal", "zeta": 0.09, "mass_ratio": 0.37}},
    "rotor-stator modal anisotropic": {
        "formulation": "rotor-stator",
        "rotor": {"stiffness_xy": [0.9, 1.1], "unbalance": [0.0, 0.0]},
        "stator": {"damping_convention": "modal", "stiffness_xy": [3.0, 0.5]},
    },
    "dimensional coupled": {
        "dimensional": {
            "rotor_mass": 12.5,
            "rotor_stiffness": 3.1e6,
            "rotor_damping": 410.0,
            "stator_mass": 7.0,
            "stator_stiffness": 5.5e6,
            "stator_damping": 800.0,
            "wing_mass": 40.0,
            "wing_stiffness": 4.4e6,
            "wing_damping": 120.0,
            "unbalance": [0.02, 0.05],
        }
    },
    "dimensional rotor-stator modal": {
        "formulation": "rotor-stator",
        "stator": {"damping_convention": "modal"},
        "dimensional": {"rotor_mass": 3.0, "rotor_stiffness": 7.7e5, "stator_damping": 50.0},
    },
}


def assert_preset_exact(cfg: Config) -> None:
    A = preset(cfg)
    M, C, K = linear_matrices(cfg)
    a, b = _unbalance_load(cfg, M.shape[0])
    for name, got, want in (("M", A.M, M), ("C", A.C, C), ("K", A.K, K), ("a", A.a, a), ("b", A.b, b)):
        assert got.shape == want.shape, name
        assert np.array_equal(got, want), (name, got, want)
        np.testing.assert_allclose(got, want, rtol=RTOL, atol=0.0, err_msg=name)


@pytest.mark.parametrize("case", list(PRESET_CASES), ids=list(PRESET_CASES))
def test_preset_equals_linear_matrices_bit_for_bit(case):
    cfg = config_from_dict(PRESET_CASES[case])
    assert_preset_exact(cfg)
    A = preset(cfg)
    (station,) = A.stations
    assert station.rotor_dofs == (0, 1) and station.static_dofs == (2, 3)
    assert station.clearance == cfg.contact.clearance and station.stiffness == cfg.contact.stiffness_ratio
    assert station.rotor_offset == cfg.rotor.offset and station.static_offset == cfg.stator.offset
    assert A.dof_names == ("rotor_x", "rotor_y", "stator_x", "stator_y", "wing_y")[: A.M.shape[0]]
    assert np.array_equal(A.static_state, np.zeros(A.M.shape[0]))


finite = st.floats(0.05, 5.0, allow_nan=False)
factors = st.tuples(st.floats(0.1, 10.0), st.floats(0.1, 10.0)).map(list)
damping_factors = st.tuples(st.floats(0.0, 10.0), st.floats(0.0, 10.0)).map(list)


@SETTINGS
@given(
    formulation=st.sampled_from(["rotor-stator", "coupled"]),
    rotor_zeta=st.floats(0.0, 0.5),
    rotor_k=factors,
    rotor_c=damping_factors,
    unbalance=st.tuples(st.floats(-3, 3), st.floats(-3, 3)).map(list),
    gm=finite,
    gk=finite,
    stator_zeta=st.floats(0.0, 0.5),
    convention=st.sampled_from(["paper", "modal"]),
    stator_k=factors,
    stator_c=damping_factors,
    gw=finite,
    kw=finite,
    wing_zeta=st.floats(0.0, 0.3),
)
def test_preset_bit_for_bit_for_generated_configs(
    formulation,
    rotor_zeta,
    rotor_k,
    rotor_c,
    unbalance,
    gm,
    gk,
    stator_zeta,
    convention,
    stator_k,
    stator_c,
    gw,
    kw,
    wing_zeta,
):
    cfg = config_from_dict(
        {
            "formulation": formulation,
            "rotor": {"zeta": rotor_zeta, "stiffness_xy": rotor_k, "damping_xy": rotor_c, "unbalance": unbalance},
            "stator": {
                "mass_ratio": gm,
                "stiffness_ratio": gk,
                "zeta": stator_zeta,
                "damping_convention": convention,
                "stiffness_xy": stator_k,
                "damping_xy": stator_c,
            },
            "wing": {"mass_ratio": gw, "stiffness_ratio": kw, "zeta": wing_zeta},
        }
    )
    assert_preset_exact(cfg)


def test_paper_has_no_preset():
    with pytest.raises(ConfigError, match="not a physical assembly"):
        preset(Config(formulation="paper"))


def general(**tables) -> dict:
    return {"formulation": "general", **tables}


def jeffcott_general(cfg: Config, coupled: bool) -> dict:
    """The built-in config ``cfg`` written as general tables (rotor and stator on supports, or on a one-mode wing)."""
    r, s, w = cfg.rotor, cfg.stator, cfg.wing
    zr = 2.0 * r.zeta
    support = ["pylon"] if coupled else []
    nodes = {"rotor": {"part": "rotor", "mass": 1.0}, "stator": {"part": "static", "mass": s.mass_ratio}}
    data = general(
        node=nodes,
        spring={
            "bearing": {
                "nodes": ["rotor", *support],
                "stiffness": list(r.stiffness_xy),
                "damping": [zr * r.damping_xy[0], zr * r.damping_xy[1]],
            },
            "stator_support": {
                "nodes": ["stator", *support],
                "stiffness": [s.stiffness_ratio * s.stiffness_xy[0], s.stiffness_ratio * s.stiffness_xy[1]],
                "damping": [s.damping * s.damping_xy[0], s.damping * s.damping_xy[1]],
            },
        },
        contact={"tip": {"rotor": "rotor", "static": "stator", "static_offset": list(s.offset)}},
        unbalance={
            "u": {"node": "rotor", "amount": abs(r.eps_m), "phase": math.degrees(math.atan2(*r.unbalance[::-1]))}
        },
    )
    if coupled:
        nodes["pylon"] = {"part": "mount"}
        data["mode"] = {
            "wing": {
                "frequency": math.sqrt(w.stiffness_ratio / w.mass_ratio),
                "damping_ratio": w.zeta,
                "mass": w.mass_ratio,
                "participation": {"pylon": [0.0, 1.0]},
            }
        }
    return data


@pytest.mark.parametrize("formulation", ["rotor-stator", "coupled"])
@pytest.mark.parametrize("case", ["coupled default", "anisotropic", "modal convention"])
def test_general_tables_equal_the_preset(formulation, case):
    """A Jeffcott rotor in a spring-supported stator (on a one-mode wing) written as a general config."""
    cfg = config_from_dict({**PRESET_CASES[case], "formulation": formulation})
    A = assemble(config_from_dict(jeffcott_general(cfg, coupled=formulation == "coupled")))
    M, C, K = linear_matrices(cfg)
    a, b = _unbalance_load(cfg, M.shape[0])
    for name, got, want in (("M", A.M, M), ("C", A.C, C), ("K", A.K, K), ("a", A.a, a), ("b", A.b, b)):
        scale = np.max(np.abs(want))
        np.testing.assert_allclose(got, want, rtol=0.0, atol=RTOL * 10 * scale, err_msg=name)
    assert A.stations[0].static_offset == cfg.stator.offset


def two_mode_wing(m=1.3, kx=0.8, ky=1.1, cx=0.05, cy=0.07, modes=((0.7, 0.02, 3.0, 1.0), (1.9, 0.05, 1.2, -0.6))):
    """A rigid rotor mass on a bearing to the pylon, the pylon moved in y by two wing modes."""
    nodes = {"rotor": {"part": "rotor", "mass": m}, "ring": {"part": "static", "mass": 0.5}, "pylon": {"part": "mount"}}
    data = general(
        node=nodes,
        spring={
            "bearing": {"nodes": ["rotor", "pylon"], "stiffness": [kx, ky], "damping": [cx, cy]},
            "ring": {"nodes": ["ring"], "stiffness": [1.0, 1.0]},
        },
        mode={
            f"m{k}": {"frequency": w, "damping_ratio": z, "mass": mm, "participation": {"pylon": [0.0, p]}}
            for k, (w, z, mm, p) in enumerate(modes)
        },
        contact={"tip": {"rotor": "rotor", "static": "ring"}},
        unbalance={"u": {"node": "rotor", "amount": 0.4, "phase": 30.0}},
    )
    return data


def test_two_mode_wing_unbalance_response_against_hand_written_dynamic_stiffness():
    m, kx, ky, cx, cy = 1.3, 0.8, 1.1, 0.05, 0.07
    (w1, z1, m1, p1), (w2, z2, m2, p2) = modes = ((0.7, 0.02, 3.0, 1.0), (1.9, 0.05, 1.2, -0.6))
    A = assemble(config_from_dict(two_mode_wing(m, kx, ky, cx, cy, modes)))
    assert A.dof_names == ("rotor_x", "rotor_y", "ring_x", "ring_y", "m0", "m1")
    eps = 0.4 * complex(math.cos(math.radians(30.0)), math.sin(math.radians(30.0)))
    for W in (0.3, 0.95, 1.7, 2.6):
        # the assembled system, forced by Omega^2 (a cos + b sin) = Re(Omega^2 (a - i b) e^{i Omega t})
        D = A.K - W**2 * A.M + 1j * W * A.C
        X = np.linalg.solve(D, W**2 * (A.a - 1j * A.b))
        # by hand: x alone, x'' m + cx x' + kx x = Re(Omega^2 eps e^{i Omega t})
        x_hand = W**2 * eps / (kx - m * W**2 + 1j * W * cx)
        # y with the two modal coordinates: the bearing couples y - p1 q1 - p2 q2
        d = ky + 1j * W * cy  # the bearing's dynamic stiffness in y
        D3 = np.array(
            [
                [d - m * W**2, -d * p1, -d * p2],
                [-d * p1, m1 * w1**2 + 2j * z1 * w1 * m1 * W - m1 * W**2 + d * p1**2, d * p1 * p2],
                [-d * p2, d * p1 * p2, m2 * w2**2 + 2j * z2 * w2 * m2 * W - m2 * W**2 + d * p2**2],
            ]
        )
        y, q1, q2 = np.linalg.solve(D3, np.array([-1j * W**2 * eps, 0.0, 0.0]))
        np.testing.assert_allclose(X[[0, 1, 4, 5]], [x_hand, y, q1, q2], rtol=1e-12)
        np.testing.assert_allclose(X[2:4], 0.0, atol=1e-15)  # the ring is not coupled to the rotor


def test_mount_moves_with_its_participations():
    A = assemble(config_from_dict(two_mode_wing()))
    n = len(A.dof_names)
    rng = np.random.default_rng(3)
    record = rng.normal(size=(7, 2 * n))
    motion = node_histories(A, record)
    disp, vel = motion["pylon"]
    np.testing.assert_array_equal(disp[:, 0], 0.0)
    np.testing.assert_allclose(disp[:, 1], 1.0 * record[:, 4] - 0.6 * record[:, 5], rtol=1e-15)
    np.testing.assert_allclose(vel[:, 1], 1.0 * record[:, n + 4] - 0.6 * record[:, n + 5], rtol=1e-15)
    np.testing.assert_array_equal(motion["rotor"][0], record[:, 0:2])
    np.testing.assert_array_equal(motion["ring"][1], record[:, n + 2 : n + 4])
    with pytest.raises(ValueError, match="expected shape"):
        node_histories(A, record[:, :n])


def gravity_case(g=0.3, lf=2.0, m=1.7, k=2.5, mc=0.4, kc=6.0, offset=(0.0, 0.2), force=None, units=None):
    data = general(
        node={"rotor": {"part": "rotor", "mass": m}, "casing": {"part": "static", "mass": mc}},
        spring={
            "bearing": {"nodes": ["rotor"], "stiffness": [k, k]},
            "support": {"nodes": ["casing", "ground"], "stiffness": [kc, kc]},
        },
        contact={"tip": {"rotor": "rotor", "static": "casing", "static_offset": list(offset), "clearance": 1.0}},
        loads={"gravity": g, "load_factor": lf, **({"forces": {"casing": list(force)}} if force else {})},
    )
    if units:
        data["system"] = units
    return data


def test_gravity_on_a_mass_on_a_spring():
    g, lf, m, k, mc, kc = 0.3, 2.0, 1.7, 2.5, 0.4, 6.0
    A = assemble(config_from_dict(gravity_case(g, lf, m, k, mc, kc)))
    q_rotor, q_casing = -lf * m * g / k, -lf * mc * g / kc
    np.testing.assert_allclose(A.static_state, [0.0, q_rotor, 0.0, q_casing], rtol=1e-14, atol=1e-16)
    (station,) = A.stations
    # eps_s_eff = eps_s - (rotor - casing) static deflection
    assert station.static_offset[0] == 0.0
    assert station.static_offset[1] == pytest.approx(0.2 - (q_rotor - q_casing), rel=1e-14)
    (gap,) = static_gaps(A)
    assert gap.gap == pytest.approx((0.0, q_rotor - q_casing - 0.2), rel=1e-14)
    assert not gap.touches
    # the dynamics about q_s is unchanged by the loads
    unloaded = assemble(config_from_dict(gravity_case(0.0)))
    for name in ("M", "C", "K", "a", "b"):
        assert np.array_equal(getattr(A, name), getattr(unloaded, name)), name
    assert np.array_equal(unloaded.static_state, np.zeros(4))


def test_a_large_static_deflection_touches_at_rest():
    A = assemble(config_from_dict(gravity_case(g=2.0, lf=1.0, m=1.0, k=1.0, mc=0.1, kc=100.0, offset=(0.0, 0.0))))
    (gap,) = static_gaps(A)
    assert gap.largest == pytest.approx(2.0 - 0.1 * 2.0 / 100.0, rel=1e-14)  # the rotor sags 2, the casing 0.002
    assert gap.touches and gap.clearance == 1.0


def test_a_turning_rotor_offset_touches_at_some_angle():
    """``|eps_r| + |eps_s|`` reaches the clearance although the gap at angle 0 does not."""
    data = gravity_case(g=0.0, offset=(0.0, 0.6))
    data["contact"]["tip"]["rotor_offset"] = [0.0, 0.5]
    (gap,) = static_gaps(assemble(config_from_dict(data)))
    assert gap.gap == pytest.approx((0.0, -0.1), rel=1e-14)
    assert gap.largest == pytest.approx(1.1, rel=1e-14) and gap.touches


def test_constant_force_on_a_static_node():
    A = assemble(config_from_dict(gravity_case(g=0.0, force=(0.3, -0.6))))
    np.testing.assert_allclose(A.static_state, [0.0, 0.0, 0.3 / 6.0, -0.6 / 6.0], rtol=1e-14)


def test_si_input_is_normalised_by_the_reference():
    """SI: kg, N/m, N s/m, mm, Hz, m/s^2, N; reference = rotor mass and its support's y stiffness."""
    m, k, mc, kc = 20.0, 4.0e6, 8.0, 1.0e7
    data = gravity_case(g=9.81, lf=1.0, m=m, k=k, mc=mc, kc=kc, units={"units": "SI"})
    data["spring"]["bearing"]["damping"] = [800.0, 800.0]
    cfg = config_from_dict(data)
    A = assemble(cfg)
    # references: m_ref = 20 kg, k_ref = 4e6 N/m (the bearing's y stiffness)
    np.testing.assert_allclose(np.diag(A.M), [1.0, 1.0, mc / m, mc / m], rtol=1e-15)
    np.testing.assert_allclose(np.diag(A.K), [1.0, 1.0, kc / k, kc / k], rtol=1e-15)
    assert A.C[0, 0] == pytest.approx(800.0 / math.sqrt(k * m), rel=1e-14)
    # normalised lengths are mm: q_s = -m g / k in metres, times 1000
    np.testing.assert_allclose(A.static_state[[1, 3]], [-m * 9.81 / k * 1e3, -mc * 9.81 / kc * 1e3], rtol=1e-13)
    from rubdyn.config.units import rpm_to_speed

    omega_ref = math.sqrt(k / m)
    assert "SI input, reference mass 20 kg and stiffness 4e+06 N/m" in cfg.options()
    assert rpm_to_speed(cfg, 3000.0) == pytest.approx(3000.0 * 2 * math.pi / 60.0 / omega_ref, rel=1e-14)


def test_rpm_needs_si_input():
    from rubdyn.config.units import rpm_to_speed

    with pytest.raises(ConfigError, match=r"needs a general config in SI units \(\[system\] units = \"SI\""):
        rpm_to_speed(config_from_dict(gravity_case()), 3000.0)


def test_si_mode_frequency_in_hz():
    data = two_mode_wing(
        m=10.0, kx=1.0e6, ky=1.0e6, cx=0.0, cy=0.0, modes=((5.0, 0.0, 30.0, 1.0), (12.0, 0.1, 8.0, 1.0))
    )
    data["node"]["ring"]["mass"] = 5.0
    data["spring"]["ring"]["stiffness"] = [1.0e6, 1.0e6]
    data["system"] = {"units": "SI", "reference_mass": 10.0, "reference_stiffness": 1.0e6}
    A = assemble(config_from_dict(data))
    omega_ref = math.sqrt(1.0e6 / 10.0)
    # each mode alone: K/M of its coordinate (without the bearing) is (2 pi f / omega_ref)^2
    for r, (f, zeta, mass) in zip((4, 5), ((5.0, 0.0, 30.0), (12.0, 0.1, 8.0))):
        assert A.M[r, r] == pytest.approx(mass / 10.0, rel=1e-15)
        bearing = 1.0  # the bearing's y stiffness, normalised, times participation^2 = 1
        assert (A.K[r, r] - bearing) / A.M[r, r] == pytest.approx((2 * math.pi * f / omega_ref) ** 2, rel=1e-13)
        assert A.C[r, r] == pytest.approx(2 * zeta * 2 * math.pi * f / omega_ref * mass / 10.0, rel=1e-13, abs=0.0)


def test_quarter_turn_unbalance_phases_are_exact():
    data = two_mode_wing()
    for phase, (re, im) in ((0.0, (1, 0)), (90.0, (0, 1)), (180.0, (-1, 0)), (-90.0, (0, -1)), (270.0, (0, -1))):
        data["unbalance"]["u"] = {"node": "rotor", "amount": 0.5, "phase": phase}
        A = assemble(config_from_dict(data))
        assert (A.a[0], -A.b[0], A.a[1], A.b[1]) == (0.5 * re, 0.5 * im, 0.5 * im, 0.5 * re)


def test_unbalances_add_on_a_node():
    data = two_mode_wing()
    data["unbalance"] = {
        "a": {"node": "rotor", "amount": 1.0, "phase": 0.0},
        "b": {"node": "rotor", "amount": 1.0, "phase": 180.0},
    }
    A = assemble(config_from_dict(data))
    assert np.array_equal(A.a, np.zeros(6)) and np.array_equal(A.b, np.zeros(6))


@SETTINGS
@given(
    k=st.lists(st.tuples(st.floats(0.05, 20.0), st.floats(0.05, 20.0)), min_size=4, max_size=4),
    c=st.lists(st.tuples(st.floats(0.0, 2.0), st.floats(0.0, 2.0)), min_size=4, max_size=4),
    masses=st.lists(st.floats(0.01, 50.0), min_size=3, max_size=3),
    phi=st.lists(st.tuples(st.floats(-2, 2), st.floats(-2, 2)), min_size=2, max_size=2),
)
def test_generated_structures_are_symmetric_and_positive(k, c, masses, phi):
    data = general(
        node={
            "fan": {"part": "rotor", "mass": masses[0]},
            "core": {"part": "rotor", "mass": masses[1]},
            "casing": {"part": "static", "mass": masses[2]},
            "pylon": {"part": "mount"},
        },
        spring={
            "shaft": {"nodes": ["fan", "core"], "stiffness": list(k[0]), "damping": list(c[0])},
            "fan": {"nodes": ["fan", "casing"], "stiffness": list(k[1]), "damping": list(c[1])},
            "core": {"nodes": ["core", "ground"], "stiffness": list(k[2]), "damping": list(c[2])},
            "mount": {"nodes": ["casing", "pylon"], "stiffness": list(k[3]), "damping": list(c[3])},
        },
        mode={
            "b": {"frequency": 0.8, "mass": 2.0, "participation": {"pylon": [phi[0][0], phi[0][1] + 3.0]}},
            "t": {"frequency": 1.7, "mass": 1.0, "participation": {"pylon": [phi[1][0] + 3.0, phi[1][1]]}},
        },
        contact={"tip": {"rotor": "fan", "static": "casing"}},
    )
    A = assemble(config_from_dict(data))
    for name in ("M", "C", "K"):
        mat = getattr(A, name)
        assert np.array_equal(mat, mat.T), name
    assert np.all(np.linalg.eigvalsh(A.K) > 0.0)
    assert np.all(np.linalg.eigvalsh(A.C) > -1e-12 * max(1.0, np.max(np.abs(A.C))))
    assert np.all(np.diag(A.M) > 0.0) and np.count_nonzero(A.M - np.diag(np.diag(A.M))) == 0


@pytest.mark.parametrize("exponent", [1.0, 1.5])
def test_si_contact_stiffness_in_newtons_per_metre(exponent):
    """``k_c`` in N/m^e on a penetration in m, normalised: ``k_c/k_ref * (1 mm in m)^(e - 1)``."""
    k_c, k = 2.0e8 if exponent == 1.0 else 1.0e10, 4.0e6
    data = gravity_case(g=0.0, m=20.0, k=k, mc=8.0, kc=1.0e7, units={"units": "SI"})
    data["contact"]["tip"].update(stiffness=k_c, exponent=exponent, damping=500.0)
    (station,) = assemble(config_from_dict(data)).stations
    assert station.stiffness == pytest.approx(k_c / k * 1e-3 ** (exponent - 1.0), rel=1e-14)
    assert station.damping == pytest.approx(500.0 / math.sqrt(k * 20.0), rel=1e-14)
    assert station.exponent == exponent and station.clearance == 1.0


TABLE_1_GENERAL = """
# Table 1's coupled case written out as a general system
formulation = "general"
[node.rotor]
part = "rotor"
mass = 1.0
[node.stator]
part = "static"
mass = 0.5
[node.pylon]
part = "mount"
[spring.bearing]
nodes = ["rotor", "pylon"]
stiffness = [1.0, 1.0]
damping = [0.1, 0.1]                            # 2 zeta_r, zeta_r = 0.05
[spring.stator_support]
nodes = ["stator", "pylon"]
stiffness = [2.0, 2.0]
damping = [0.1414213562373095, 0.1414213562373095]  # 2 zeta_s sqrt(gamma_k), the paper's convention
[mode.wing]
frequency = 0.7302967433402214                  # sqrt(kappa_w / gamma_w) = sqrt(1.6 / 3)
mass = 3.0
participation = { pylon = [0.0, 1.0] }
[contact.tip]
rotor = "rotor"
static = "stator"
static_offset = [0.0, 1.0]
[unbalance.u]
node = "rotor"
amount = 1.0
phase = 90.0
"""


#: the same without the wing: the supports end on the ground
TABLE_1_ROTOR_STATOR = (
    TABLE_1_GENERAL.replace('"pylon"]', '"ground"]')
    .replace('[node.pylon]\npart = "mount"\n', "")
    .replace(
        "[mode.wing]\nfrequency = 0.7302967433402214                  # sqrt(kappa_w / gamma_w) = sqrt(1.6 / 3)\n"
        "mass = 3.0\nparticipation = { pylon = [0.0, 1.0] }\n",
        "",
    )
)


@pytest.mark.parametrize("formulation", ["coupled", "rotor-stator"])
def test_table_1_written_as_general_toml(formulation, tmp_path):
    text = TABLE_1_GENERAL if formulation == "coupled" else TABLE_1_ROTOR_STATOR
    assert ("[mode.wing]" in text) == (formulation == "coupled")
    path = tmp_path / "table1.toml"
    path.write_text(text, encoding="utf-8")
    A = assemble(load_config(path))
    cfg = Config(formulation=formulation)
    M, C, K = linear_matrices(cfg)
    a, b = _unbalance_load(cfg, M.shape[0])
    for name, got, want in (("M", A.M, M), ("C", A.C, C), ("K", A.K, K), ("a", A.a, a), ("b", A.b, b)):
        np.testing.assert_allclose(got, want, rtol=0.0, atol=RTOL * np.max(np.abs(want)) * 10, err_msg=name)
    (station,) = A.stations
    assert (station.clearance, station.stiffness, station.friction) == (2.0, 20.0, 0.1)


@pytest.mark.parametrize("case", list(PRESET_CASES), ids=list(PRESET_CASES))
def test_the_system_of_a_preset_equals_build(case):
    """`from_assembly` on the preset gives the compiled solvers' arrays of `build`, bit for bit."""
    from internals import _steady_projection, build, from_assembly

    cfg = config_from_dict(PRESET_CASES[case])
    built = build(cfg)
    system = from_assembly(cfg.formulation, preset(cfg), _steady_projection(cfg, built.n_dof))
    for name in ("M", "C", "K", "B", "a", "b", "lin", "frc", "cin", "stations", "par", "steady_projection"):
        assert np.array_equal(getattr(system, name), getattr(built, name)), name
    assert system.dof_names == built.dof_names
