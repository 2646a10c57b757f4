"""Harmonic balance and Floquet stability of systems with several contact stations (docs/theory.md §14).

The systems are assembled here by hand (`rubdyn.model.assembly`): two rotor
nodes joined by a shaft spring, each on a bearing spring and each rubbing
against its own spring-supported static node, the two static nodes offset
so that each station is in contact over part of the period only. The checks
are independent of the HB code: the time integrator's settled orbit and
its monodromy by finite differences, the energy balance over a period with
the contact law written out below, and a one-station system of doubled
stiffness built from a config.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import rubdyn
from internals import (
    N_INFO,
    N_RESULT,
    OK,
    R_RESIDUAL,
    R_STATUS,
    Assembly,
    Station,
    Steady,
    advance,
    contact_mask_cs,
    control_args,
    from_assembly,
    method_args,
    new_stats,
    run_point,
)
from oracles.hb_oracles import match_sets
from rubdyn import model
from rubdyn.hb import continuation as cont
from rubdyn.hb import problem as hb
from rubdyn.hb import stability as st

CFG = rubdyn.Config()
SPEED = 1.9  # both stations rub over part of the period (about 44 % and 49 %), one arc each; stable
MASSES = np.array([1.0, 1.0, 0.8, 0.8, 0.5, 0.5, 0.4, 0.4])
DOF_NAMES = ("r1_x", "r1_y", "r2_x", "r2_y", "s1_x", "s1_y", "s2_x", "s2_y")
UNBALANCES = ((0, (0.25, 0.0)), (2, (0.0, 0.2)))  # (rotor node's x index, eps_m) of the two unbalances


def _springs():
    """``K, C`` of the two-rotor structure: bearings, the shaft between the rotor nodes, the static supports."""
    n = MASSES.size
    K = np.zeros((n, n))
    C = np.zeros((n, n))

    def spring(i, j, k, c):
        for M, v in ((K, k), (C, c)):
            M[i, i] += v
            if j is not None:
                M[j, j] += v
                M[i, j] -= v
                M[j, i] -= v

    for ax in range(2):
        spring(0 + ax, None, 1.0, 0.1)  # bearing of rotor node 1
        spring(2 + ax, None, 1.3, 0.1)  # bearing of rotor node 2
        spring(0 + ax, 2 + ax, 0.8, 0.05)  # shaft
        spring(4 + ax, None, 2.0, 0.15)  # support of static node 1
        spring(6 + ax, None, 2.5, 0.15)  # support of static node 2
    return K, C


def _unbalance():
    """``a, b`` of ``Omega^2 m eps e^{i Omega t}`` at both rotor nodes."""
    a = np.zeros(MASSES.size)
    b = np.zeros(MASSES.size)
    for i, (ex, ey) in UNBALANCES:
        a[i], b[i] = MASSES[i] * ex, -MASSES[i] * ey
        a[i + 1], b[i + 1] = MASSES[i] * ey, MASSES[i] * ex
    return a, b


def two_rotor_system(kc=5.0, mu=0.05, cc=0.0):
    """Two rotor nodes, each rubbing on its own static node (offset, so the contact is partial at both)."""
    K, C = _springs()
    a, b = _unbalance()
    law = dict(clearance=1.0, stiffness=kc, damping=cc, friction=mu, no_pull=False)
    stations = (
        Station("s1", (0, 1), (4, 5), static_offset=(0.4, 0.0), **law),
        Station("s2", (2, 3), (6, 7), static_offset=(0.0, -0.3), **law),
    )
    asm = Assembly(M=np.diag(MASSES), C=C, K=K, a=a, b=b, stations=stations, dof_names=DOF_NAMES)
    return from_assembly("general", asm)


def _orbit(Q, theta):
    """Positions and velocities (per unit speed) of a Fourier orbit at the phases ``theta``."""
    E = hb.synthesis_matrix((Q.shape[1] - 1) // 2, theta)
    k = np.arange(1, (Q.shape[1] - 1) // 2 + 1)
    dE = np.zeros_like(E)
    dE[:, 1::2] = -k * np.sin(np.outer(theta, k))
    dE[:, 2::2] = k * np.cos(np.outer(theta, k))
    return E @ Q.T, dE @ Q.T


def _tight(system, omega):
    """The integrator's arguments at tight tolerances."""
    cfg = CFG.replace(solver=dict(rtol=1e-12, atol=1e-14))
    return system.arrays, method_args(cfg.solver.method), control_args(cfg)


def _flow(system, omega, y0, periods=1):
    """The state ``periods`` forcing periods after ``y0`` at ``t = 0`` (`rubdyn.timeint.integrate.advance`)."""
    arrays, method, control = _tight(system, omega)
    y = np.array(y0, dtype=float)
    contact = contact_mask_cs(y, system.n_dof, 1.0, 0.0, omega, system.stations)
    status = advance(
        0.0,
        y,
        contact,
        -1.0,
        periods * 2.0 * math.pi / omega,
        0.0,
        1.0,
        np.zeros((0, y.size)),
        omega,
        arrays,
        method,
        control,
        new_stats(),
        np.zeros(N_INFO),
    )[0]
    assert status == OK
    return y


@pytest.fixture(scope="module")
def two_rotor():
    """The two-rotor system and its HB orbit at `SPEED` (40 harmonics)."""
    system = two_rotor_system()
    ds = hb.harmonic_balance(CFG, SPEED, harmonics=40, system=system)
    assert ds.attrs["converged"]
    return system, ds


def test_both_stations_rub_part_of_the_period(two_rotor):
    """The case the other tests rely on, and the per-station measures of a general system."""
    system, ds = two_rotor
    frac = ds.station_contact_fraction.values
    assert list(ds.station.values) == ["s1", "s2"]
    assert np.all((frac > 0.3) & (frac < 0.6))
    assert list(ds.station_contact_arcs.values) == [1, 1]
    # the overall share: any station in contact, more than either alone and at most their sum
    assert max(frac) < ds.attrs["contact_fraction"] <= frac.sum()
    assert ds.attrs["gap_max"] == max(ds.station_gap_max.values) > 1.0
    assert np.isnan(ds.attrs["wing_max"])
    # rotor_max / stator_max: of the station with the largest normal force, as a time response reports them
    hardest = int(np.argmax(ds.station_normal_force_max.values))
    assert ds.attrs["hardest_station"] == ds.station.values[hardest]
    assert ds.attrs["rotor_max"] == ds.station_rotor_max.values[hardest]
    assert ds.attrs["stator_max"] == ds.station_stator_max.values[hardest]
    assert list(ds.rotor_node.values) == ["r1", "r2"] and list(ds.static_node.values) == ["s1", "s2"]


def test_orbit_matches_settled_time_integration(two_rotor):
    """The HB orbit against the orbit the time integrator settles on from rest (`run_point`)."""
    system, ds = two_rotor
    samples = 64
    steady = Steady(
        n_transient=200, n_transient_max=2000, steady_tol=1e-11, n_record=1, samples=samples, proj=np.eye(16)
    )
    arrays, method, control = _tight(system, SPEED)
    y = np.zeros(system.n_state)
    record = np.zeros((samples, system.n_state))
    result = np.zeros(N_RESULT)
    run_point(SPEED, y, arrays, method, control, steady, record, result, new_stats())
    assert result[R_STATUS] == OK and result[R_RESIDUAL] < 1e-9
    q, v = _orbit(hb.coefficients(ds), 2.0 * np.pi * np.arange(samples) / samples)
    scale = np.abs(record[:, :8]).max()
    # the truncation error of 40 harmonics (the force has kinks where contact starts and ends): about 1e-6
    # on the positions, 5e-5 on the velocities, falling as H^-3 and H^-2
    assert np.abs(q - record[:, :8]).max() < 1e-5 * scale
    assert np.abs(SPEED * v - record[:, 8:]).max() < 1e-4 * SPEED * scale


def _paper_force(d, kc, mu, h):
    """Eq. 2-3 (``c_c = 0``) on complex gaps ``d``: ``(1 + i mu) k_c (1 - h/|d|) d`` where ``|d| > h``, else 0."""
    r = np.abs(d)
    return np.where(r > h, (1.0 + 1j * mu) * kc * (1.0 - h / np.maximum(r, h)) * d, 0.0)


def test_energy_balance_over_a_period():
    """Work of both unbalances = dissipation in the linear dampers + by friction at both rubbing stations."""
    mu = 0.3
    system = two_rotor_system(mu=mu)
    ds = hb.harmonic_balance(CFG, SPEED, harmonics=40, system=system, stability="none")
    assert ds.attrs["converged"]
    K, C = _springs()
    n_t = 1 << 15
    theta = 2.0 * np.pi * np.arange(n_t) / n_t
    q, v = _orbit(hb.coefficients(ds), theta)
    v *= SPEED
    T = 2.0 * np.pi / SPEED
    unbalance = 0.0
    for i, (ex, ey) in UNBALANCES:
        load = MASSES[i] * SPEED**2 * (ex + 1j * ey) * np.exp(1j * theta)
        unbalance += T * float(np.mean(load.real * v[:, i] + load.imag * v[:, i + 1]))
    dampers = T * float(np.mean(np.einsum("ti,ij,tj->t", v, C, v)))
    rubbing = []
    for (rx, sx), offset in (((0, 4), 0.4), ((2, 6), -0.3j)):
        d = q[:, rx] + 1j * q[:, rx + 1] - q[:, sx] - 1j * q[:, sx + 1] - offset
        f = _paper_force(d, 5.0, mu, 1.0)
        rel_v = v[:, rx] + 1j * v[:, rx + 1] - v[:, sx] - 1j * v[:, sx + 1]
        # minus on the rotor node, plus on the static node: the power taken out of the structure is f . d'
        rubbing.append(T * float(np.mean((f * np.conj(rel_v)).real)))
    assert min(rubbing) > 0.015 * unbalance  # each station takes a real share (2 % and 4.6 %)
    assert unbalance == pytest.approx(dampers + sum(rubbing), rel=1e-8)


def _doubled_pair(cc):
    """The rotor-stator structure as a general system with two identical stations between the same nodes."""
    cfg = rubdyn.Config(formulation="rotor-stator", contact=dict(damping=cc, damping_law="paper"))
    one = model.build(cfg)
    con = cfg.contact
    law = dict(
        clearance=con.clearance,
        stiffness=0.5 * con.stiffness_ratio,
        damping=0.5 * cc,
        friction=con.friction,
        no_pull=False,
        static_offset=cfg.stator.offset,
    )
    stations = (Station("a", (0, 1), (2, 3), **law), Station("b", (0, 1), (2, 3), **law))
    asm = Assembly(M=one.M, C=one.C, K=one.K, a=one.a, b=one.b, stations=stations, dof_names=one.dof_names)
    return cfg, from_assembly("general", asm)


@pytest.mark.parametrize("cc", [0.0, 0.3])
def test_two_identical_stations_equal_one_of_doubled_stiffness(cc):
    """Stations ``k_c/2, c_c/2`` twice between the same nodes == the built-in station of ``k_c, c_c``.

    With contact damping the force jumps where both switch at once (two saltations in a row).
    """
    cfg, two = _doubled_pair(cc)
    speed = 1.6  # partial rub
    single = hb.harmonic_balance(cfg, speed, harmonics=20)
    double = hb.harmonic_balance(cfg, speed, harmonics=20, system=two)
    assert single.attrs["converged"] and double.attrs["converged"]
    assert 0.0 < single.attrs["contact_fraction"] < 1.0
    Q1, Q2 = hb.coefficients(single), hb.coefficients(double)
    assert np.abs(Q1 - Q2).max() < 1e-10 * np.abs(Q1).max()
    m1 = single.multiplier_x.values + 1j * single.multiplier_y.values
    m2 = double.multiplier_x.values + 1j * double.multiplier_y.values
    assert match_sets(m1, m2) < 1e-8
    assert double.attrs["contact_fraction"] == pytest.approx(single.attrs["contact_fraction"], abs=1e-12)
    assert np.allclose(double.station_normal_force_max.values, 0.5 * single.attrs["normal_force_max"], rtol=1e-9)


@pytest.mark.parametrize("speed, verdict", [(SPEED, "stable"), (1.8, "unstable")])
def test_floquet_multipliers_match_finite_difference_monodromy(speed, verdict):
    """Multipliers of the HB orbit against the monodromy of the time integrator (central differences, after
    Newton on the period map to the integrator's own orbit), and the verdict; at 1.8 a complex pair is out."""
    system = two_rotor_system()
    ds = hb.harmonic_balance(CFG, speed, harmonics=40, system=system)
    assert ds.attrs["converged"] and list(ds.station_contact_arcs.values) == [1, 1]
    m = system.n_state
    prob = hb.make_problem(CFG, 40, system=system)
    y = prob.state_at(hb.coefficients(ds), speed)
    for _ in range(2):
        f0 = _flow(system, speed, y)
        J = np.zeros((m, m))
        for j in range(m):
            e = np.zeros(m)
            e[j] = 1e-6
            J[:, j] = (_flow(system, speed, y + e) - _flow(system, speed, y - e)) / 2e-6
        y = y - np.linalg.solve(J - np.eye(m), f0 - y)
    assert np.abs(_flow(system, speed, y) - y).max() < 1e-10
    oracle = np.linalg.eigvals(J)
    mult = ds.multiplier_x.values + 1j * ds.multiplier_y.values
    assert match_sets(mult, oracle) < 1e-4
    assert np.abs(mult).max() == pytest.approx(np.abs(oracle).max(), abs=1e-5)
    assert ds.attrs["stability"] == verdict == ("stable" if np.abs(oracle).max() < 1.0 else "unstable")


def _centred_system(load):
    """The two-rotor structure with centred static nodes and ``load`` times the unbalance: circular orbits."""
    K, C = _springs()
    a, b = _unbalance()
    law = dict(clearance=1.0, stiffness=5.0, friction=0.05, no_pull=False)
    stations = (Station("s1", (0, 1), (4, 5), **law), Station("s2", (2, 3), (6, 7), **law))
    asm = Assembly(M=np.diag(MASSES), C=C, K=K, a=load * a, b=load * b, stations=stations, dof_names=DOF_NAMES)
    return from_assembly("general", asm)


@pytest.mark.parametrize("speed, fractions, verdict", [(1.0, [1.0, 0.0], "stable"), (1.9, [1.0, 1.0], "unstable")])
def test_hill_matches_floquet_in_permanent_contact(speed, fractions, verdict):
    """Permanent contact (no switch, where Hill's method is exact): Hill == monodromy, station by station."""
    system = _centred_system(2.0)
    ds = hb.harmonic_balance(CFG, speed, harmonics=10, system=system)
    assert ds.attrs["converged"]
    assert list(ds.station_contact_fraction.values) == fractions
    prob = hb.make_problem(CFG, 10, system=system)
    Q = hb.coefficients(ds)
    floquet = st.floquet_multipliers(prob, Q, speed)
    hill = st.floquet_multipliers(prob, Q, speed, method="hill")
    assert match_sets(floquet, hill) < 1e-6
    assert st.label(hill) == st.label(floquet) == verdict


def _linear_gap_max(system, speed, rotor, static, offset):
    """Largest ``|d|`` of one station over the no-contact orbit, from the dynamic stiffness (numpy alone)."""
    X = np.linalg.solve(system.K - speed**2 * system.M + 1j * speed * system.C, speed**2 * (system.a - 1j * system.b))
    phase = np.exp(1j * np.linspace(0.0, 2.0 * np.pi, 4096, endpoint=False))
    q = (X[:, None] * phase).real
    return np.abs(q[rotor] + 1j * q[rotor + 1] - q[static] - 1j * q[static + 1] - offset).max()


def test_continuation_follows_a_two_station_branch():
    """A branch from no contact to both stations rubbing: contact starts where the linear orbit first reaches the
    clearance, the free points are the linear response, and points agree with one-point solves."""
    system = two_rotor_system()
    br = cont.continuation(CFG, 1.5, 2.0, harmonics=10, system=system)
    assert br.attrs["stop_kind"] == "reached-stop"
    assert br.station_contact_arcs.dims == ("arc_length", "station")
    speeds = br.speed.values
    arcs = br.station_contact_arcs.values
    onsets = [int(np.argmax(arcs[:, k] > 0)) for k in range(2)]
    assert 0 < onsets[0] < onsets[1]  # station s1 touches first, then s2 as well
    assert np.all(arcs[onsets[0] :, 0] > 0) and np.all(arcs[onsets[1] :, 1] > 0)
    for k, (rotor, static, offset) in enumerate(((0, 4, 0.4), (2, 6, -0.3j))):
        free = [_linear_gap_max(system, w, rotor, static, offset) for w in speeds[: onsets[0]]]
        assert np.max(free) < 1.0
        assert np.allclose(br.station_gap_max.values[: onsets[0], k], free, rtol=1e-6)
    assert _linear_gap_max(system, speeds[onsets[0]], 0, 4, 0.4) > 1.0
    assert np.all(br.contact_arcs.values == br.station_contact_arcs.values.sum(axis=1))
    for i in (10, len(speeds) - 1):
        point = hb.harmonic_balance(CFG, float(speeds[i]), harmonics=10, system=system, guess=br.isel(arc_length=i))
        assert np.abs(hb.coefficients(point) - hb.coefficients(br.isel(arc_length=i))).max() < 1e-8
        assert point.attrs["stability"] == br.stability.values[i]
    # the onset of contact at a station is a grazing event on the branch (here: a complex pair leaves, returns)
    assert np.any(br.bifurcation_grazing.values == 1)


def test_offsets_that_do_not_round_exactly():
    """Offsets such as 0.3 (not a binary fraction): the gap map is exact and the built-in HB solves (it used to stop
    on an internal assertion); a built-in result carries no ``station`` dimension."""
    cfg = rubdyn.Config(formulation="rotor-stator", rotor=dict(offset=(0.3, 0.1)), stator=dict(offset=(0.2, -0.1)))
    S = hb.gap_map(model.build(cfg))
    assert S.tolist() == [[[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, -1.0]]]
    ds = hb.harmonic_balance(cfg, 1.5, harmonics=8)
    assert ds.attrs["converged"] and "station" not in ds.dims


def test_general_config_against_its_time_response():
    """`examples/two_stations.toml` as a user runs it: the HB orbit of every node against `rubdyn.simulate`'s
    settled window (the fan tip rubs on two arcs a period, the seal on four)."""
    cfg = rubdyn.load_config(Path(__file__).resolve().parents[1] / "examples" / "two_stations.toml")
    speed, H = 1.45, 40
    ds = rubdyn.harmonic_balance(cfg, speed, harmonics=H)
    assert ds.attrs["converged"] and ds.attrs["stability"] == "stable"
    assert list(ds.station.values) == ["fan_tip", "seal"] and list(ds.station_contact_arcs.values) == [2, 4]
    sim = rubdyn.simulate(cfg.replace(solver=dict(rtol=1e-10, atol=1e-12)), speed)
    assert sim.attrs["steady_converged"]
    nodes = [f"{node}_{axis}" for node in ("fan", "core", "casing", "seal") for axis in "xy"]
    record = np.stack([sim[name].values for name in nodes], axis=1)
    theta = 2.0 * np.pi * np.arange(record.shape[0]) / cfg.solver.samples_per_period
    columns = [list(ds.dof.values).index(name) for name in nodes]
    q = (hb.synthesis_matrix(H, theta) @ hb.coefficients(ds).T)[:, columns]
    # 40 harmonics: 9e-5 of the largest displacement (20: 9e-4; the error falls as H^-3)
    assert np.abs(q - record).max() < 2e-4 * np.abs(record).max()
