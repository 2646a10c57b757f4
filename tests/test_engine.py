"""Finite-element engines from ROSS (docs/theory.md §15): import, reduction, gyroscopics, Campbell, rub transients.

References: ROSS itself (its Campbell diagram and unbalance response on the
same rotor), closed forms (the critical speeds of a rigid overhung disk, the
energy of a free undamped rotor), and the plain-numpy general-system oracle
integrated by scipy (`oracles.general`).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from internals import assemble_at, assemble_table, from_assembly, from_rotor, import_ross, system_for
from oracles.engine import TabledOracle, rigid_overhung, small_rotor, write_config
from oracles.general import GeneralOracle
from rubdyn.analysis.campbell import campbell, reduction_error
from rubdyn.config.schema import load_config
from rubdyn.config.units import normalised, rpm_to_speed
from test_stations import OK, orbit_error, run_rubdyn

ENGINE = Path(__file__).resolve().parents[1] / "examples" / "engine" / "engine.toml"
ROSS_RTOL = 1e-6  # rubdyn's full model against ROSS
REDUCTION_TOL = 0.01  # reduced against full, at the stations, up to the top speed
OMEGA_REF = 100.0  # rad/s: sqrt(reference_stiffness / reference_mass) of `write_config`
SPEEDS = np.array([300.0, 900.0])  # rad/s (ROSS's run_campbell costs some 2 s a speed)
UNBALANCE_KGM, UNBALANCE_PHASE = 1e-3, 30.0


@pytest.fixture(scope="module")
def rs():
    return import_ross()


@pytest.fixture(scope="module")
def small(rs, tmp_path_factory):
    rotor = small_rotor(rs)
    path = write_config(tmp_path_factory.mktemp("small"), rotor, 2, 2, UNBALANCE_KGM, UNBALANCE_PHASE)
    return rotor, load_config(path)


def test_lateral_dofs_do_not_couple_to_axial_and_torsional_ones(small):
    """The dropped z and theta DOFs have no entry coupling them to x, y, alpha, beta in M, K, C, G or a bearing."""
    rotor, _ = small
    fe = from_rotor(rotor)
    assert fe.n_dof == 4 * len(rotor.nodes)
    assert fe.uncoupled == 0.0


def test_campbell_matches_ross(small):
    """Damped natural frequencies of the full model equal ROSS's run_campbell at every speed (1e-6).

    ROSS lists the lowest modes of all six DOFs per node; the axial and
    torsional ones are the eigenvalues of the dropped block of ROSS's own
    matrices. Every ROSS frequency is one of rubdyn's lateral ones or of
    those, and every lateral one below ROSS's highest is in ROSS's list.
    """
    rotor, cfg = small
    ross = rotor.run_campbell(SPEEDS, frequencies=8)
    ds = campbell(cfg, SPEEDS / OMEGA_REF, n_modes=24, reduce=False)
    keep = np.array([6 * k + j for k in range(len(rotor.nodes)) for j in (0, 1, 3, 4)])
    drop = np.setdiff1d(np.arange(rotor.ndof), keep)
    for j, w in enumerate(SPEEDS):
        mine = ds.damped_frequency.values[j] * 2.0 * math.pi  # Hz -> rad/s
        mine = mine[np.isfinite(mine)]
        d = np.ix_(drop, drop)
        M, K, C = rotor.M(w)[d], rotor.K(w)[d], (rotor.C(w) + w * rotor.G())[d]
        n = drop.size
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
        other = np.linalg.eigvals(A).imag
        other = other[other > 1.0]
        theirs = ross.wd[j]
        theirs = theirs[theirs > 1.0]
        lateral_hits = 0
        for f in theirs:
            lat = np.abs(mine - f).min() / f
            ax = np.abs(other - f).min() / f if other.size else np.inf
            assert min(lat, ax) < ROSS_RTOL, (w, f)
            lateral_hits += lat < ROSS_RTOL
        assert lateral_hits >= 4
        for f in mine[mine <= theirs.max()]:
            assert np.abs(theirs - f).min() / f < ROSS_RTOL, (w, f)


def test_unbalance_response_matches_ross(small):
    """The unbalance response at every node (x and y, amplitude and phase) equals ROSS's run_unbalance_response.

    rubdyn's through the config as a user gives it: SI input, the unbalance
    ``m_u e / m_ref`` in mm, speeds normalised by ``omega_ref``, responses in mm.
    """
    rotor, cfg = small
    speeds = SPEEDS
    ross = rotor.run_unbalance_response(2, UNBALANCE_KGM, math.radians(UNBALANCE_PHASE), frequency=speeds)
    worst = 0.0
    for j, w in enumerate(speeds):
        a = assemble_at(cfg, w / OMEGA_REF, reduce=False)
        wn = w / OMEGA_REF
        X = np.linalg.solve(a.K - wn * wn * a.M + 1j * wn * a.C, wn * wn * (a.a - 1j * a.b))
        for k in range(len(rotor.nodes)):
            for axis, local in (("x", 0), ("y", 1)):
                mine = X[a.dof_names.index(f"shaft_{k}_{axis}")]
                theirs = ross.forced_resp[6 * k + local, j] * 1e3
                scale = np.abs(ross.forced_resp[:, j]).max() * 1e3
                worst = max(worst, abs(mine - theirs) / scale)
    assert worst < ROSS_RTOL


def test_reduced_engine_matches_the_full_one_and_converges_with_modes():
    """The example engine: station responses within 1 % up to the top speed; fewer modes, larger errors."""
    cfg = load_config(ENGINE)
    top = cfg.rotor_model.top_speed
    speeds = np.array([rpm_to_speed(cfg, r) for r in np.linspace(300.0, top, 25)])
    errors = []
    for cutoff in (140.0, 170.0, 300.0):  # 2, 4 and 6 fixed-interface modes
        c = cfg.model_copy(update={"rotor_model": cfg.rotor_model.model_copy(update={"cutoff": cutoff})})
        errors.append(max(reduction_error(c, speeds).values()))
    assert errors[2] < REDUCTION_TOL  # the example's own cutoff
    assert all(b <= a for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < errors[0] / 10.0, errors
    assert errors[0] > REDUCTION_TOL  # too few modes are visibly wrong: the check can fail


def test_gyroscopic_forces_do_no_work(rs):
    """A free undamped rotor spinning keeps its energy over a period; G changes the motion but its power is zero.

    The motion is the exact solution ``y(t) = expm(A t) y0`` of the linear
    system (no integrator error), with and without ``Omega G``.
    """
    fe = from_rotor(rigid_overhung(rs, a=0.3, L=0.6, m=50.0, Id=1.0, Ip=2.0, kA=2e6, kB=3e6, E=2e11))
    w = 400.0
    M, K, _ = fe.matrices(0.0)
    assert np.array_equal(fe.G, -fe.G.T)
    n = fe.n_dof
    y0 = np.zeros(2 * n)
    y0[0], y0[n + 1] = 1e-3, 0.05  # disk displaced in x, moving in y
    Minv = np.linalg.inv(M)

    def flow(G, t):
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ (w * G)]])
        return np.array([expm(A * tk) @ y0 for tk in t])

    def energy(y):
        return 0.5 * y[n:] @ M @ y[n:] + 0.5 * y[:n] @ K @ y[:n]

    period = 2.0 * math.pi / w
    t = np.linspace(0.0, period, 17)
    spin, still = flow(fe.G, t), flow(np.zeros_like(fe.G), t)
    e = np.array([energy(y) for y in spin])
    assert np.abs(e - e[0]).max() / e[0] < 1e-9
    power = np.array([y[n:] @ (w * fe.G) @ y[n:] for y in spin])
    assert np.abs(power).max() < 1e-12 * np.abs(w * fe.G).max() * np.abs(spin[:, n:]).max() ** 2
    assert np.abs(spin[-1, :n] - still[-1, :n]).max() > 1e-2 * np.abs(still[:, :n]).max()


def test_rigid_overhung_disk_critical_speeds_split_as_the_closed_form(rs, tmp_path):
    """Forward and backward critical speeds of a disk on two bearings: ``(k11 - m w^2)(k22 - (Id -+ Ip) w^2) = k12^2``.

    At a synchronous forward whirl the gyroscopic moment stiffens the tilt by
    ``Ip w^2``, at a backward one it softens it by as much: with ``Ip = 2 Id``
    there is one forward and two backward critical speeds.
    """
    a, L, m, Id, Ip, kA, kB = 0.3, 0.6, 50.0, 1.0, 2.0, 2e6, 3e6
    path = write_config(tmp_path, rigid_overhung(rs, a, L, m, Id, Ip, kA, kB), 0, 0, 0.0)
    cfg = load_config(path)
    k11, k12, k22 = kA + kB, kA * a + kB * (a + L), kA * a**2 + kB * (a + L) ** 2

    def roots(J):
        A, B, C = m * J, -(k11 * J + k22 * m), k11 * k22 - k12**2
        disc = math.sqrt(B * B - 4 * A * C)
        return sorted(math.sqrt(x) for x in ((-B - disc) / (2 * A), (-B + disc) / (2 * A)) if x > 0)

    forward, backward = roots(Id - Ip), roots(Id + Ip)
    assert len(forward) == 1 and len(backward) == 2
    speeds = np.linspace(10.0, 1.2 * max(backward), 200) / OMEGA_REF
    ds = campbell(cfg, speeds, n_modes=6, reduce=False)
    crit = ds.critical_speed.values * 2.0 * math.pi / 60.0  # rpm -> rad/s
    whirl = ds.critical_whirl.values
    assert crit.size == 3
    for expected, kind in ((forward[0], "forward"), (backward[0], "backward"), (backward[1], "backward")):
        k = int(np.argmin(np.abs(crit - expected)))
        assert abs(crit[k] - expected) / expected < 2e-4
        assert whirl[k] == kind


ENGINE_RUB_RPM = 900.0  # near the fan's bounce critical: both stations rub after the kick below
KICK = {"shaft_0_x": 2.0, "shaft_3_y": 0.5}  # mm: the fan beyond its clearance, the booster against its seal
RUB_PERIODS = 2


def _kicked(assembly):
    y0 = np.zeros(2 * len(assembly.dof_names))
    for name, value in KICK.items():
        y0[assembly.dof_names.index(name)] = value
    return y0


def test_reduced_engine_rub_transient_matches_the_reference():
    """The example engine at one speed: the compiled integrator and scipy on the same reduced equations (1e-6)."""
    cfg = load_config(ENGINE)
    w = rpm_to_speed(cfg, ENGINE_RUB_RPM)
    assembly = assemble_at(cfg, w)
    system = system_for(cfg, w)
    period = 2.0 * math.pi / w
    y0 = _kicked(assembly)
    mine, _, status = run_rubdyn(system, w, y0, RUB_PERIODS * period, period / 16)
    assert status == OK
    ref, switches = GeneralOracle(assembly, w).integrate(y0, np.arange(mine.shape[0]) * period / 16)
    assert np.all(switches > 0), switches
    assert orbit_error(mine, ref) < 1e-6


def test_speed_table_is_interpolated_linearly_between_speeds():
    """Off the table's nodes the compiled right-hand side uses the linear interpolation of K and C (oracle)."""
    cfg = load_config(ENGINE)
    w = rpm_to_speed(cfg, ENGINE_RUB_RPM)
    nodes = np.array([0.8, 1.3]) * w
    assembly = assemble_table(cfg, nodes)
    system = from_assembly("general", assembly)
    interp = TabledOracle(assembly.speeds, assembly.K_table, assembly.C_table)
    K, C = interp.at(w)
    exact = assemble_at(cfg, w)
    assert np.abs(K - exact.K).max() > 1e-9 * np.abs(exact.K).max()  # the bearings are not linear in the speed
    oracle_assembly = dataclasses.replace(assembly, K=K, C=C, speeds=None, K_table=None, C_table=None)
    period = 2.0 * math.pi / w
    y0 = _kicked(assembly)
    mine, _, status = run_rubdyn(system, w, y0, period, period / 16)
    assert status == OK
    ref, _ = GeneralOracle(oracle_assembly, w).integrate(y0, np.arange(mine.shape[0]) * period / 16)
    assert orbit_error(mine, ref) < 1e-6


def _engine_config(tmp_path: Path, edit) -> Path:
    text = edit(ENGINE.read_text())
    (tmp_path / "fan_rotor.toml").write_text((ENGINE.parent / "fan_rotor.toml").read_text())
    path = tmp_path / "engine.toml"
    path.write_text(text)
    return path


BAD = {
    "rotor file that does not load": (
        lambda t: t,
        lambda tmp: (tmp / "fan_rotor.toml").write_text("this is = not [ a rotor"),
        "rotor_model.ross",
    ),
    "station on a node that does not exist": (
        lambda t: t.replace('rotor = "shaft_3"', 'rotor = "shaft_99"'),
        None,
        "contact.booster_seal.rotor: unknown node 'shaft_99'",
    ),
    "unbalance on a node that does not exist": (
        lambda t: t.replace('node = "shaft_11"', 'node = "shaft_12"'),
        None,
        "unbalance.lpt.node: unknown node 'shaft_12'",
    ),
    "cutoff that keeps no mode": (
        lambda t: t.replace("tolerance = 1e-3 ", "cutoff = 10 "),
        None,
        "rotor_model.cutoff: 10 Hz keeps no fixed-interface mode",
    ),
    "bearing that does not exist": (
        lambda t: t.replace("fan_bearing = ", "fan_bearings = "),
        None,
        "rotor_model.bearings_to: unknown bearing 'fan_bearings'",
    ),
    "casing on no mount": (
        lambda t: t.replace('nodes = ["casing", "pylon"]', 'nodes = ["seal", "fan_case"]'),
        None,
        "has no static equilibrium",
    ),
    "casing on no mount, under gravity": (
        lambda t: (
            t.replace('nodes = ["casing", "pylon"]', 'nodes = ["seal", "fan_case"]') + "\n[loads]\ngravity = 9.81\n"
        ),
        None,
        "has no static equilibrium",
    ),
}


@pytest.mark.parametrize("case", BAD.values(), ids=BAD.keys())
def test_bad_rotor_model_input_is_one_line_and_exit_2(cli, tmp_path, case):
    edit, damage, expected = case
    path = _engine_config(tmp_path, edit)
    if damage is not None:
        damage(tmp_path)
    res = cli("campbell", path, "--rpm", "--start", "300", "--stop", "5200", cwd=tmp_path)
    assert res.returncode == 2, res.stdout + res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("error: ") and expected in lines[0], lines[0]
    assert "Traceback" not in res.stderr


def test_campbell_cli_writes_the_diagram(cli, tmp_path):
    """``rubdyn campbell`` on the example: critical speeds listed, NetCDF with named dims and units, a figure."""
    import xarray as xr

    out, fig = tmp_path / "c.nc", tmp_path / "c.png"
    res = cli("campbell", ENGINE, "--rpm", "--start", "300", "--stop", "5200", "--step", "100", "-o", out, "-p", fig)
    assert res.returncode == 0, res.stderr
    assert "critical speeds" in res.stdout and "reduced to" in res.stdout
    ds = xr.open_dataset(out)
    assert ds.damped_frequency.dims == ("speed", "mode")
    assert ds.damped_frequency.attrs["units"] == "Hz" and ds.speed.attrs["units"] == "rpm"
    assert ds.critical_speed.attrs["units"] == "rpm"
    assert ds.sizes["critical"] > 0
    assert set(np.unique(ds.whirl.values)) <= {"forward", "backward", "planar"}
    assert fig.stat().st_size > 10_000
    # the lowest mode is the wing's bending mode, lowered below its own 2.6 Hz by the engine hung on it
    assert ds.mode_part.values[0, 0] == "structure mode bending" and ds.mode_part_share.values[0, 0] > 0.5
    assert ds.damped_frequency.values[0, 0] < 2.6
    assert {"rotor", "casing"} <= set(np.unique(ds.mode_part.values))


HB_SPEED = 0.2209  # a stable full annular rub of the example engine at both stations (about 880 rpm)


def test_hb_matches_time_integration_on_the_engine():
    """The HB orbit (K, C and G at the speed) equals the settled time response sample by sample (1e-8)."""
    from internals import harmonic_balance, time_series
    from rubdyn.analysis.simulate import simulate

    cfg = load_config(ENGINE)
    sim = normalised(simulate(cfg, HB_SPEED))
    assert sim.attrs["steady_converged"]
    hb = harmonic_balance(cfg, HB_SPEED, system=system_for(cfg, HB_SPEED))
    assert hb.attrs["converged"] and hb.attrs["stability"] == "stable"
    samples = sim.attrs["samples_per_period"]
    period = 2.0 * math.pi / HB_SPEED
    assert abs(sim.time.values[0] / period - round(sim.time.values[0] / period)) < 1e-9  # the window starts at phase 0
    ts = time_series(hb, samples_per_period=samples)
    names = [str(d) for d in hb.dof.values]
    mine = np.array([sim[name].values[:samples] for name in names])
    theirs = np.array([ts[name].values for name in names])
    assert np.all(hb.station_contact_fraction.values > 0)  # both stations rub
    assert np.abs(mine - theirs).max() / np.abs(theirs).max() < 1e-8


def test_hb_residual_derivative_in_speed_includes_the_tabulated_bearings_and_gyroscopics():
    """dR/dOmega of the HB residual on a speed-tabulated engine equals a central difference (1e-6)."""
    from internals import build, make_problem

    cfg = load_config(ENGINE)
    problem = make_problem(cfg, 6, system=build(cfg))
    Q = np.random.default_rng(3).normal(size=(problem.n_dof, problem.basis.size)) * 0.3
    w, h = 0.3, 1e-6  # inside one interval of the default table
    _, _, dRdw, _ = problem.evaluate(Q, w)
    plus = problem.evaluate(Q, w + h, jacobian=False)[0]
    minus = problem.evaluate(Q, w - h, jacobian=False)[0]
    assert np.abs((plus - minus) / (2 * h) - dRdw).max() < 1e-6 * np.abs(dRdw).max()


def test_without_ross_a_rotor_model_says_how_to_install_it(cli, tmp_path, monkeypatch):
    """ROSS missing: one line with the install command, exit 2 (ROSS is imported only for a [rotor_model])."""
    import rubdyn.config.ross_file as ross_file

    def missing(name, *args, **kwargs):
        raise ModuleNotFoundError(f"No module named {name!r}", name=name)

    path = _engine_config(tmp_path, lambda t: t)  # a new path: the rotor is not in the reader's cache
    monkeypatch.setattr(ross_file.importlib, "import_module", missing)
    res = cli("campbell", path, "--rpm", "--start", "300", "--stop", "5200", cwd=tmp_path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install 'rubdyn[ross]'" in lines[0], res.stderr


def test_modes_plot_draws_the_shaft_mode_shapes(cli, tmp_path):
    """``rubdyn modes --plot`` on a ROSS rotor writes the figure; on a config without one it is one line, exit 2."""
    fig = tmp_path / "modes.png"
    res = cli("modes", ENGINE, "--rpm", "--speed", "3000", "-p", fig)
    assert res.returncode == 0, res.stderr
    assert fig.stat().st_size > 10_000
    res = cli("modes", ENGINE.parents[1] / "two_stations.toml", "-p", tmp_path / "no.png")
    assert res.returncode == 2 and "[rotor_model]" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_modes_at_speed_split_forward_and_backward_whirl(cli):
    """At rest the engine's supports make every mode below the top speed planar; spinning, they whirl.

    (Above it, the reduced rotor's pairs of equal frequency at rest whirl either way: x and y
    modes of one frequency combine into any orbit.)
    """
    from internals import modes as linear_modes

    cfg = load_config(ENGINE)
    ds = linear_modes(cfg, speed=0.0)
    low = ds.natural_frequency.values < cfg.rotor_model.top_speed / 60.0  # Hz against rpm/60
    assert low.sum() >= 6 and set(ds.whirl.values[low]) == {"planar"}
    spinning = cli("modes", ENGINE, "--rpm", "--speed", "3000")
    assert spinning.returncode == 0, spinning.stderr
    assert "forwa" in spinning.stdout and "backw" in spinning.stdout


def test_casing_bearing_loads_are_the_ross_bearing_forces():
    """`rubdyn.mount_loads` on the engine: each casing bearing's load is ROSS's own k(Omega), c(Omega) on the relative motion."""
    import rubdyn

    ross = import_ross()
    cfg = load_config(ENGINE)
    rpm = 880.0
    ds = rubdyn.simulate(cfg, rpm_to_speed(cfg, rpm))
    loads = rubdyn.mount_loads(ds)
    rotor = ross.Rotor.load(str(ENGINE.parent / "fan_rotor.toml"))
    omega = rpm * 2.0 * math.pi / 60.0
    for bearing in rotor.bearing_elements:
        shaft = f"shaft_{bearing.n}"
        K = np.asarray(bearing.K(omega))[:2, :2]  # N/m on (x, y)
        C = np.asarray(bearing.C(omega))[:2, :2]  # N s/m
        du = np.stack(
            [
                (ds[f"displacement_{a}"].sel(node=shaft) - ds[f"displacement_{a}"].sel(node="casing")).values
                for a in "xy"
            ]
        )
        dv = np.stack(
            [(ds[f"velocity_{a}"].sel(node=shaft) - ds[f"velocity_{a}"].sel(node="casing")).values for a in "xy"]
        )
        force = K @ du * 1e-3 + C @ dv * 1e-3  # mm -> m, mm/s -> m/s
        got = np.stack([loads[f"load_{a}"].sel(support=bearing.tag).values for a in "xy"])
        assert np.abs(got - force).max() < 1e-6 * np.abs(force).max(), bearing.tag
    assert set(loads.second_end.sel(support=[b.tag for b in rotor.bearing_elements]).values) == {"casing"}


def test_casing_bearing_loads_follow_the_speed_over_a_ramp():
    """Over a run-down the bearing loads take k(Omega(t)), c(Omega(t)): ROSS's coefficients at each sample's speed (1e-4)."""
    import rubdyn

    ross = import_ross()
    cfg = load_config(ENGINE)
    w0 = rpm_to_speed(cfg, 900.0)
    profile = rubdyn.ramp_profile(kind="linear", start=w0, stop=0.8 * w0, rate=0.2 * w0 / 20.0)
    ds = rubdyn.ramp(cfg, profile, settle=False)
    loads = rubdyn.mount_loads(ds)
    rotor = ross.Rotor.load(str(ENGINE.parent / "fan_rotor.toml"))
    bearing = next(b for b in rotor.bearing_elements if b.tag == "lpt_bearing")  # the speed-dependent one
    shaft = f"shaft_{bearing.n}"
    # the bearing's node and the casing are physical DOFs of the reduced model: their states are in the record
    du = np.stack([(ds[f"{shaft}_{a}"] - ds[f"casing_{a}"]).values for a in "xy"])
    dv = np.stack([(ds[f"{shaft}_v{a}"] - ds[f"casing_v{a}"]).values for a in "xy"])
    omega = ds.speed.values * 2.0 * math.pi / 60.0  # rpm -> rad/s
    force = np.stack(
        [
            np.asarray(bearing.K(w))[:2, :2] @ du[:, k] * 1e-3 + np.asarray(bearing.C(w))[:2, :2] @ dv[:, k] * 1e-3
            for k, w in enumerate(omega)
        ],
        axis=1,
    )
    got = np.stack([loads[f"load_{a}"].sel(support="lpt_bearing").values for a in "xy"])
    assert np.ptp(omega) > 0.1 * omega.max()
    assert np.abs(got - force).max() < 1e-4 * np.abs(force).max()


def test_a_rotor_file_that_needs_a_missing_module_names_it(cli, tmp_path, monkeypatch):
    """ROSS's loader failing on an import is one line naming the module and the install line."""
    import rubdyn.config.ross_file as ross_file

    rs = ross_file.import_ross()

    def needs(*args, **kwargs):
        raise ModuleNotFoundError("No module named 'ccp'", name="ccp")

    path = _engine_config(tmp_path, lambda t: t)
    monkeypatch.setattr(rs.Rotor, "load", needs)
    res = cli("modes", path, cwd=tmp_path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert "needs the Python module ccp, which is not installed" in lines[0] and "rubdyn[ross]" in lines[0]
    assert "ModuleNotFoundError" not in lines[0]
