"""Systems with several contact stations (docs/theory.md §14): the compiled integrator against an independent reference.

The reference is `oracles.general`: the equations of an `Assembly` and the
contact law of docs/theory.md §4 written again in plain numpy, integrated by
scipy's DOP853 with every station's switch located as a ``solve_ivp`` event.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import rubdyn
from internals import (
    N_INFO,
    OK,
    S_EVENTS,
    Assembly,
    Control,
    Station,
    advance,
    assemble,
    contact_mask_cs,
    from_assembly,
    method_args,
    new_stats,
    switch_slope,
)
from oracles.general import GeneralOracle, rotor_chain, station_force, station_switch
from oracles.reference import reference_contact
from rubdyn import model
from rubdyn.config.schema import load_config

RTOL, ATOL = 1e-10, 1e-12  # both integrators
TIGHTER = (1e-12, 1e-14)  # rtol, atol of the comparison of two rubdyn runs to 1e-9
AGREEMENT = 1e-6  # largest state difference, relative to the orbit's size
RUNAWAY = 1e3
MAX_STEPS = 50_000_000
SAMPLES = 16  # per forcing period
MIN_SWITCHES = 20  # per station, in the transient of the two-station rotor


def run_rubdyn(system, omega, y0, t_end, dt, rtol=RTOL, atol=ATOL):
    """rubdyn's `advance` from ``y0`` at ``t = 0`` to ``t_end``, sampled every ``dt``: ``(states, stats, status)``."""
    y = np.array(y0, dtype=float)
    mask = int(contact_mask_cs(y, y.size // 2, 1.0, 0.0, omega, system.stations))
    out = np.zeros((int(round(t_end / dt)) + 1, y.size))
    stats = new_stats()
    status, _, _, _ = advance(
        0.0,
        y,
        mask,
        -1.0,
        t_end,
        0.0,
        dt,
        out,
        omega,
        system.arrays,
        method_args("dop853"),
        Control(rtol, atol, RUNAWAY, MAX_STEPS),
        stats,
        np.zeros(N_INFO),
    )
    return out, stats, status


def orbit_error(actual, expected):
    """Largest state difference over the largest displacement of the reference."""
    n = expected.shape[1] // 2
    return float(np.abs(actual - expected).max() / np.abs(expected[:, :n]).max())


def two_station_rotor(**law) -> Assembly:
    """Two rotor nodes joined by a shaft spring, each on a bearing and rubbing at its own casing ring.

    DOFs: rotor nodes 0, 1 (``q[0:4]``), rings 0, 1 (``q[4:8]``). The rings
    are offset in different directions, and the two nodes carry unbalances
    90 degrees apart, so that the two stations switch at different times.
    """
    n = 8
    ring_mass, ring_stiffness, ring_zeta = 0.5, 2.0, 0.05
    bearing, shaft, rotor_damping = 1.0, 3.0, 0.1
    M = np.diag([1.0] * 4 + [ring_mass] * 4)
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for i in range(4):
        K[i, i] += bearing
        C[i, i] += rotor_damping
    for axis in range(2):
        i, j = axis, 2 + axis
        K[i, i] += shaft
        K[j, j] += shaft
        K[i, j] -= shaft
        K[j, i] -= shaft
    for i in range(4, 8):
        K[i, i] += ring_stiffness
        C[i, i] += 2.0 * ring_zeta * math.sqrt(ring_stiffness * ring_mass)
    a, b = np.zeros(n), np.zeros(n)
    a[0], b[1] = 1.0, 1.0  # node 0: unbalance 1 at phase 0
    a[3], b[2] = -0.8, 0.8  # node 1: unbalance 0.8 at phase 90 degrees
    fields = dict(clearance=1.0, stiffness=20.0, friction=0.1) | law
    stations = tuple(
        Station(
            name=f"ring{k}",
            rotor_dofs=(2 * k, 2 * k + 1),
            static_dofs=(4 + 2 * k, 5 + 2 * k),
            static_offset=((0.3, 0.0), (0.0, 0.3))[k],
            **fields,
        )
        for k in range(2)
    )
    return Assembly(M=M, C=C, K=K, a=a, b=b, stations=stations, dof_names=tuple(f"q{i}" for i in range(n)))


LAWS = {
    "paper": dict(),
    "no-pull damping": dict(damping=0.3, no_pull=True),
    "paper damping": dict(damping=0.3, no_pull=False),
    "hertz": dict(exponent=1.5, friction=0.05),
    "hertz no-pull damping": dict(exponent=1.5, damping=0.3),
    "sliding": dict(sliding=True, damping=0.2),
}
TWO_STATION_SPEED = 0.8
TWO_STATION_PERIODS = 20


@pytest.mark.parametrize("law", LAWS.values(), ids=LAWS.keys())
def test_two_stations_match_the_reference(law):
    """A transient with many switches at both stations: rubdyn and the event-located reference agree."""
    assembly = two_station_rotor(**law)
    omega = TWO_STATION_SPEED
    period = 2.0 * math.pi / omega
    y0 = np.zeros(16)
    y0[0] = 0.1
    mine, stats, status = run_rubdyn(
        from_assembly("general", assembly), omega, y0, TWO_STATION_PERIODS * period, period / SAMPLES
    )
    assert status == OK
    ref, switches = GeneralOracle(assembly, omega).integrate(
        y0, np.arange(mine.shape[0]) * period / SAMPLES, rtol=RTOL, atol=ATOL
    )
    assert switches.min() > MIN_SWITCHES, switches
    assert stats[S_EVENTS] == switches.sum()
    assert orbit_error(mine, ref) < AGREEMENT


EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "two_stations.toml"
EXAMPLE_SPEED = 1.0  # both stations rub, many times each


def test_the_two_station_example_matches_the_reference():
    """``examples/two_stations.toml`` built as a user runs it: the reference integrates its assembly."""
    cfg = load_config(EXAMPLE)
    system = model.build(cfg)
    omega = EXAMPLE_SPEED
    period = 2.0 * math.pi / omega
    y0 = np.zeros(system.n_state)
    mine, stats, status = run_rubdyn(system, omega, y0, 20 * period, period / SAMPLES)
    assert status == OK
    ref, switches = GeneralOracle(assemble(cfg), omega).integrate(
        y0, np.arange(mine.shape[0]) * period / SAMPLES, rtol=RTOL, atol=ATOL
    )
    assert switches.min() > MIN_SWITCHES, switches
    assert stats[S_EVENTS] == switches.sum()
    assert orbit_error(mine, ref) < AGREEMENT


def jeffcott_assembly(stations: tuple[Station, ...]) -> Assembly:
    """A rotor node (``q[0:2]``) on a unit spring against a stator node (``q[2:4]``), with the given stations."""
    M = np.diag([1.0, 1.0, 0.5, 0.5])
    K = np.diag([1.0, 1.0, 2.0, 2.0])
    C = np.diag([0.1, 0.1, 0.1, 0.1])
    a, b = np.array([1.0, 0.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0])
    return Assembly(M=M, C=C, K=K, a=a, b=b, stations=stations, dof_names=("rx", "ry", "sx", "sy"))


@pytest.mark.parametrize("law", LAWS.values(), ids=LAWS.keys())
def test_two_identical_stations_equal_one_of_double_stiffness(law):
    """Two identical stations on one node pair act as one with twice the contact stiffness and damping.

    Every law of docs/theory.md §4 is linear in ``(k_c, c_c)`` together, and
    so is the no-pull test of eq. 19: the two stations switch together. The
    pair's runs flip one station at a time (a second event at the same
    instant), so the two step sequences differ: they agree to the
    integration's accuracy, not bit for bit. That is why the tolerance is
    tighter here: at rtol 1e-10 the Hertz law (whose ``p^1.5`` has no second
    derivative at the switch) is accurate to about 2e-8 only.
    """
    one = Station(
        name="c",
        rotor_dofs=(0, 1),
        static_dofs=(2, 3),
        clearance=2.0,
        stiffness=10.0,
        friction=0.1,
        static_offset=(0.0, 1.0),
    )
    one = dataclasses.replace(one, **law)
    double = dataclasses.replace(one, stiffness=2.0 * one.stiffness, damping=2.0 * one.damping)
    omega = 0.8  # a partial rub that forgets its rounding errors (nearby speeds are sensitive to them)
    period = 2.0 * math.pi / omega
    y0 = np.zeros(8)
    pair, stats_pair, status_pair = run_rubdyn(
        from_assembly("general", jeffcott_assembly((one, one))), omega, y0, 20 * period, period / SAMPLES, *TIGHTER
    )
    single, stats, status = run_rubdyn(
        from_assembly("general", jeffcott_assembly((double,))), omega, y0, 20 * period, period / SAMPLES, *TIGHTER
    )
    assert status == status_pair == OK
    assert stats[S_EVENTS] > MIN_SWITCHES
    assert stats_pair[S_EVENTS] == 2 * stats[S_EVENTS]  # both stations switch, at the same times
    assert orbit_error(pair, single) < 1e-9


def builtin_station(cfg: rubdyn.Config) -> Station:
    """The contact of a built-in formulation as a `Station`, read off the config by hand."""
    con = cfg.contact
    return Station(
        name="contact",
        rotor_dofs=(0, 1),
        static_dofs=(2, 3),
        clearance=con.clearance,
        stiffness=con.stiffness_ratio,
        damping=con.damping,
        friction=con.friction,
        exponent=con.exponent,
        no_pull=con.damping_law == "no-pull",
        sliding=con.friction_law == "sliding",
        radius=con.radius,
        slip_regularisation=con.slip_regularisation,
        rotor_offset=cfg.rotor.offset,
        static_offset=cfg.stator.offset,
    )


@pytest.mark.parametrize("formulation", ["coupled", "rotor-stator"])
@pytest.mark.parametrize(
    "contact", [{}, {"damping": 0.2, "exponent": 1.5, "friction_law": "sliding"}], ids=["paper", "options"]
)
def test_builtin_rebuilt_from_its_assembly_is_bit_identical(formulation, contact):
    cfg = rubdyn.Config(formulation=formulation, contact=contact, rotor={"offset": (0.1, 0.0)})
    builtin = model.build(cfg)
    n = builtin.n_dof
    assembly = Assembly(
        M=builtin.M,
        C=builtin.C,
        K=builtin.K,
        a=builtin.a,
        b=builtin.b,
        stations=(builtin_station(cfg),),
        dof_names=tuple(f"q{i}" for i in range(n)),
    )
    omega = 1.1
    period = 2.0 * math.pi / omega
    y0 = np.zeros(2 * n)
    y0[0] = 0.5
    mine, stats, status = run_rubdyn(from_assembly("general", assembly), omega, y0, 20 * period, period / SAMPLES)
    theirs, stats_builtin, status_builtin = run_rubdyn(builtin, omega, y0, 20 * period, period / SAMPLES)
    assert status == status_builtin == OK
    assert stats[S_EVENTS] > 0
    assert np.array_equal(stats, stats_builtin)
    assert np.array_equal(mine, theirs)


CONFIG_LAWS = {
    "paper": {},
    "no-pull damping": {"damping": 0.3},
    "paper damping": {"damping": 0.3, "damping_law": "paper"},
    "hertz": {"exponent": 1.5},
    "hertz no-pull damping": {"exponent": 2.0, "damping": 0.3},
    "sliding": {"friction_law": "sliding", "damping": 0.2, "slip_regularisation": 0.5, "radius": 0.1},
}


@pytest.mark.parametrize("contact", CONFIG_LAWS.values(), ids=CONFIG_LAWS.keys())
def test_the_two_references_write_the_same_contact_law(contact):
    """`oracles.general.station_force` and `oracles.reference.reference_contact`, written apart, agree."""
    cfg = rubdyn.Config(contact=contact, rotor={"offset": (0.2, -0.1)}, stator={"offset": (0.1, 0.3)})
    law = reference_contact(cfg)
    st = builtin_station(cfg)
    rng = np.random.default_rng(3)
    inside = outside = 0
    for _ in range(200):
        rr, rs, vr, vs = rng.normal(scale=2.0, size=4) + 1j * rng.normal(scale=2.0, size=4)
        phi, omega = rng.uniform(0.0, 2.0 * math.pi), rng.uniform(0.2, 2.0)
        rot = complex(math.cos(phi), math.sin(phi))
        d = rr + cfg.rotor.eps_r * rot - rs - cfg.stator.eps_s
        dd = vr + 1j * omega * cfg.rotor.eps_r * rot - vs
        mine = station_force(st, d, dd, omega)
        assert mine == pytest.approx(law(phi, omega, rr, rs, vr, vs), rel=1e-12, abs=1e-12)
        inside += mine != 0.0
        outside += mine == 0.0
    assert inside > 20 and outside > 20


CHAIN_DOFS, CHAIN_STATIONS = 40, 4
CHAIN_PERIODS = 8


def test_forty_dofs_four_stations_run_and_match_the_reference():
    """A 40-DOF shaft rubbing at four rings: finite, every station touches, and the reference agrees."""
    assembly = rotor_chain(CHAIN_DOFS, CHAIN_STATIONS)
    system = from_assembly("general", assembly)
    omega = 0.95
    period = 2.0 * math.pi / omega
    y0 = np.zeros(2 * CHAIN_DOFS)
    dt = period / SAMPLES
    mine, stats, status = run_rubdyn(system, omega, y0, CHAIN_PERIODS * period, dt)
    assert status == OK
    assert np.all(np.isfinite(mine))
    touching = model.contact_record(system, omega, np.arange(mine.shape[0]) * dt, mine)["contact"]
    assert touching.shape[1] == CHAIN_STATIONS
    assert np.all(touching.any(axis=0))
    ref, switches = GeneralOracle(assembly, omega).integrate(y0, np.arange(mine.shape[0]) * dt, rtol=RTOL, atol=ATOL)
    assert np.all(switches > 0), switches
    assert stats[S_EVENTS] == switches.sum()
    assert orbit_error(mine, ref) < AGREEMENT


def test_switch_slope_reads_the_station_s_own_nodes():
    """``g'`` of a no-pull damped station on DOFs 4-7 is the time derivative of its eq. 21 along the flow.

    The reference differentiates the independent switching function by a
    central difference along the reference right-hand side.
    """
    law = dict(damping=0.3, no_pull=True)
    assembly = two_station_rotor(**law)
    system = from_assembly("general", assembly)
    omega = TWO_STATION_SPEED
    oracle = GeneralOracle(assembly, omega)
    rng = np.random.default_rng(7)
    n = 8
    station = 1
    st = assembly.stations[station]
    checked = 0
    for _ in range(50):
        y = rng.normal(scale=1.0, size=2 * n)
        t = float(rng.uniform(0.0, 10.0))
        f = oracle.branch_rhs(1 << station)(t, y)
        g, dg = switch_slope(t, y, f, n, omega, system.stations[station])
        d, dd = oracle._gap(st, t, y)
        pen = abs(d) - st.clearance
        if abs(pen) < 0.05 or station_switch(st, d, dd) != g:
            continue  # near the kink of |d|, or on the geometric part of the min
        dt = 1e-6
        g_plus = oracle.switch(station, t + dt, y + dt * f)
        g_minus = oracle.switch(station, t - dt, y - dt * f)
        assert dg == pytest.approx((g_plus - g_minus) / (2 * dt), rel=1e-5, abs=1e-6)
        checked += 1
    assert checked > 10


def test_no_pull_damping_from_coinciding_centres():
    """No-pull contact damping, rotor and stator starting at rest with coinciding centres (``d = 0``)."""
    cfg = rubdyn.Config(
        stator={"offset": (0.0, 0.0)},
        contact={"damping": 0.3},
        solver={"initial": "rest", "transient_periods": 20, "max_transient_periods": 20, "record_periods": 2},
    )
    ds = rubdyn.simulate(cfg, 1.0)
    assert ds.attrs["status"] == "ok"
    assert np.all(np.isfinite(ds.rotor_x.values))
