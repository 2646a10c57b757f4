"""General systems end to end, as a user runs them: the two-station example through the CLI, static loads, SI units.

The expected values are closed forms (static deflection of a mass on a spring)
or come from the config itself (station names, clearances), never from the code
under test.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from rubdyn.config.schema import config_from_dict, load_config

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "two_stations.toml"


def _short_example(tmp_path: Path, **solver) -> Path:
    """The example with a short solver setup (the physics unchanged)."""
    text = EXAMPLE.read_text()
    head, _, _ = text.partition("[solver]")
    settings = {"transient_periods": 40, "max_transient_periods": 200, "record_periods": 8, **solver}
    body = "\n".join(f"{k} = {v}" for k, v in settings.items())
    path = tmp_path / "two_stations.toml"
    path.write_text(f"{head}[solver]\n{body}\n")
    return path


def test_the_example_simulates_from_the_cli_with_one_variable_per_station(cli_process, tmp_path):
    config = _short_example(tmp_path)
    out = tmp_path / "run.nc"
    res = cli_process("simulate", config, "--speed", "1.2", "--out", out, "--plot", tmp_path / "orbit.png")
    assert res.returncode == 0, res.stderr
    assert "hardest-rubbing station" in res.stdout and "at rest (static loads)" in res.stdout
    cfg = load_config(config)
    with xr.open_dataset(out) as ds:
        assert list(ds.station.values) == list(cfg.contact)
        assert list(ds.clearance.values) == [cfg.contact[name].clearance for name in cfg.contact]
        assert ds.gap_x.dims == ("time", "station")
        assert set(ds.node.values) == set(cfg.node)
        assert ds.displacement_x.dims == ("time", "node")
        assert np.all(np.isfinite(ds.normal_force.values))
        assert ds.attrs["hardest_station"] in cfg.contact
        # every DOF and its velocity are variables of their own (a modal coordinate too)
        assert len(set(ds.state.values)) == ds.sizes["state"]
        assert not np.array_equal(ds["bending"].values, ds["bending_v"].values)
        assert "fan_vx" in ds and "seal_vy" in ds
    assert (tmp_path / "orbit.png").stat().st_size > 0


def test_the_example_sweeps_and_its_modes_name_the_nodes(cli, tmp_path):
    config = _short_example(tmp_path)
    out = tmp_path / "sweep.nc"
    res = cli("sweep", config, "--start", "0.8", "--stop", "1.2", "--step", "0.2", "--out", out)
    assert res.returncode == 0, res.stderr
    with xr.open_dataset(out) as ds:
        assert ds.station_normal_force_max.dims == ("direction", "speed", "station")
        assert ds.node_max.dims == ("direction", "speed", "node")
    res = cli("modes", config)
    assert res.returncode == 0, res.stderr
    # the wing modes are coordinates of their own: the dominant DOF of some mode is a named mode
    assert "bending" in res.stdout or "torsion" in res.stdout


def test_a_study_axis_on_a_named_station_runs(cli, tmp_path):
    config = _short_example(tmp_path)
    study = tmp_path / "study.toml"
    study.write_text(
        f'base = "{config.name}"\n[speed]\nstart = 1.0\nstop = 1.2\nstep = 0.2\ndirection = "up"\n'
        '[[axis]]\nname = "contact.seal.clearance"\nvalues = [0.4, 0.6]\n'
    )
    out = tmp_path / "study.zarr"
    res = cli("study", study, "--out", out, "--workers", "1")
    assert res.returncode == 0, res.stderr
    ds = xr.open_zarr(out)
    assert list(ds["contact_seal_clearance"].values) == [0.4, 0.6]
    assert ds["contact_seal_clearance"].attrs["parameter"] == "contact.seal.clearance"
    assert "station" in ds.station_normal_force_max.dims


def _gravity_config(g: float, units: dict | None = None):
    """A rotor on a bearing in a casing on a support, loaded by gravity (one station)."""
    m, k, mc, kc = 2.0, 4.0, 1.0, 10.0
    data = {
        "formulation": "general",
        "node": {"rotor": {"part": "rotor", "mass": m}, "casing": {"part": "static", "mass": mc}},
        "spring": {
            "bearing": {"nodes": ["rotor", "casing"], "stiffness": [k, k], "damping": [0.1, 0.1]},
            "support": {"nodes": ["casing"], "stiffness": [kc, kc], "damping": [0.2, 0.2]},
        },
        "contact": {"tip": {"rotor": "rotor", "static": "casing", "clearance": 1.0, "static_offset": [0.0, 0.3]}},
        "unbalance": {"rotor": {"node": "rotor", "amount": 0.1, "phase": 0.0}},
        "loads": {"gravity": g},
        "solver": {"transient_periods": 20, "record_periods": 4},
    }
    if units:
        data["system"] = units
    return config_from_dict(data), (m, k, mc, kc)


def test_the_static_equilibrium_is_reported_per_node_and_station(cli, tmp_path):
    cfg, (m, k, mc, kc) = _gravity_config(0.2)
    config = tmp_path / "gravity.toml"
    config.write_text(cfg.to_toml())
    out = tmp_path / "run.nc"
    res = cli("simulate", config, "--speed", "0.5", "--out", out)
    assert res.returncode == 0, res.stderr
    g = 0.2
    casing = -(m + mc) * g / kc  # the support carries both weights
    rotor = casing - m * g / k  # the bearing carries the rotor's
    with xr.open_dataset(out) as ds:
        assert float(ds.static_y.sel(node="rotor")) == pytest.approx(rotor, rel=1e-12)
        assert float(ds.static_y.sel(node="casing")) == pytest.approx(casing, rel=1e-12)
        # the gap at rest is -eps_s plus the relative sag (eq. 38), here along y
        assert float(ds.rest_gap_y.sel(station="tip")) == pytest.approx(-0.3 + (rotor - casing), rel=1e-12)
        assert not bool(ds.touches_at_rest.sel(station="tip"))


def test_a_sag_that_closes_the_gap_is_said_at_rest(cli, tmp_path):
    cfg, _ = _gravity_config(3.0)
    config = tmp_path / "sag.toml"
    config.write_text(cfg.to_toml())
    res = cli("simulate", config, "--speed", "0.5")
    assert res.returncode == 0, res.stderr
    assert "touches at rest" in res.stdout


def test_an_si_general_config_takes_rpm_and_reports_mm_and_newtons(cli, tmp_path):
    units = {"units": "SI"}
    data = {
        "formulation": "general",
        "system": units,
        "node": {"rotor": {"part": "rotor", "mass": 50.0}, "casing": {"part": "static", "mass": 25.0}},
        "spring": {
            "bearing": {"nodes": ["rotor"], "stiffness": [2.0e6, 2.0e6], "damping": [1000.0, 1000.0]},
            "support": {"nodes": ["casing"], "stiffness": [4.0e6, 4.0e6], "damping": [2000.0, 2000.0]},
        },
        "contact": {"tip": {"rotor": "rotor", "static": "casing", "clearance": 2.0, "stiffness": 4.0e7}},
        "unbalance": {"rotor": {"node": "rotor", "amount": 0.5, "phase": 0.0}},
        "solver": {"transient_periods": 20, "record_periods": 4},
    }
    cfg = config_from_dict(data)
    config = tmp_path / "si.toml"
    config.write_text(cfg.to_toml())
    omega_r = math.sqrt(2.0e6 / 50.0)  # the reference: the rotor's mass and its bearing's stiffness
    rpm = 0.8 * omega_r * 60.0 / (2.0 * math.pi)
    out = tmp_path / "run.nc"
    res = cli("simulate", config, "--speed", f"{rpm:.10g}", "--out", out)
    assert res.returncode == 0, res.stderr
    assert " mm" in res.stdout and "rpm" in res.stdout and " N" in res.stdout
    with xr.open_dataset(out) as ds:
        assert ds.attrs["speed"] == pytest.approx(rpm, rel=1e-9)
        assert json.loads(ds.attrs["rubdyn_scales"])["frequency"] == pytest.approx(omega_r, rel=1e-12)
        assert ds.node_max.attrs["units"] == "mm" and ds.time.attrs["units"] == "s"


def test_rpm_on_a_normalised_general_config_is_one_line(cli):
    res = cli("simulate", EXAMPLE, "--speed", "3000", "--rpm")
    assert res.returncode == 2
    assert "--rpm" in res.stderr and len(res.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("formulation", ["rotor-stator", "coupled"])
def test_the_paper_case_written_with_nodes_sweeps_like_the_built_in(formulation, tmp_path):
    """Table 1 as a general config (nodes, springs, a one-mode wing) gives the built-in sweep's amplitudes and regimes."""
    import rubdyn
    from test_assembly import TABLE_1_GENERAL, TABLE_1_ROTOR_STATOR

    solver = {"transient_periods": 100, "max_transient_periods": 600, "record_periods": 20}
    path = tmp_path / "table1.toml"
    text = TABLE_1_GENERAL if formulation == "coupled" else TABLE_1_ROTOR_STATOR
    path.write_text(text + "[solver]\n" + "\n".join(f"{k} = {v}" for k, v in solver.items()) + "\n")
    general = rubdyn.sweep(load_config(path), start=0.6, stop=1.8, step=0.4, direction="up")
    builtin = rubdyn.sweep(load_config(None, formulation=formulation, solver=solver), 0.6, 1.8, 0.4, direction="up")
    regimes = builtin.regime.values.ravel()
    assert list(general.regime.values.ravel()) == list(regimes)
    # a periodic response is the same to rounding; a chaotic one only in its regime (it amplifies the rounding)
    periodic = np.array([r in ("no-contact", "full-annular-rub", "periodic-partial-rub") for r in regimes])
    assert periodic.sum() >= 2, regimes
    for name in ("rotor_max", "stator_max", "contact_fraction", "normal_force_max"):
        got, want = general[name].values.ravel()[periodic], builtin[name].values.ravel()[periodic]
        np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-9, err_msg=name)
    # the one station of the general config is the built-in contact
    got = general.station_normal_force_max.values[..., 0].ravel()[periodic]
    np.testing.assert_allclose(got, builtin.normal_force_max.values.ravel()[periodic], rtol=1e-7, atol=1e-9)


def test_the_ramp_envelope_of_a_general_system_is_per_node_and_station(cli, tmp_path):
    """Each bin holds the largest node amplitude and station normal force of the samples whose speed falls in it."""
    from rubdyn.analysis.ramp import ramp
    from rubdyn.config.schema import ramp_profile
    from rubdyn.post.waterfall import envelope

    cfg = load_config(_short_example(tmp_path))
    ds = ramp(cfg, ramp_profile(kind="linear", start=1.6, stop=0.9, rate=0.01), settle=False)
    env = envelope(ds, bins=7)
    assert env.node_max.dims == ("speed", "node") and env.station_normal_force_max.dims == ("speed", "station")
    speed = ds.speed.values
    amplitude = np.hypot(ds.displacement_x.values, ds.displacement_y.values)
    for k in range(env.sizes["speed"]):
        lower, upper = float(env.speed_lower[k]), float(env.speed_upper[k])
        inside = (speed >= lower) & ((speed < upper) if k < env.sizes["speed"] - 1 else (speed <= upper))
        np.testing.assert_allclose(env.node_max.values[k], amplitude[inside].max(axis=0), rtol=1e-14)
        np.testing.assert_array_equal(
            env.station_normal_force_max.values[k], ds.normal_force.values[inside].max(axis=0)
        )
    config = _short_example(tmp_path)
    res = cli(
        "ramp",
        config,
        "--profile",
        "linear",
        "--start",
        "1.6",
        "--stop",
        "0.9",
        "--rate",
        "0.01",
        "--envelope-plot",
        tmp_path / "env.png",
        "--out",
        tmp_path / "ramp.nc",
    )
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "env.png").stat().st_size > 0
    with xr.open_dataset(tmp_path / "ramp.nc", group="envelope") as saved:
        assert "node_max" in saved and list(saved.station.values) == list(cfg.contact)


def test_the_hb_branch_figure_has_a_panel_of_station_forces(cli, tmp_path):
    from rubdyn.plots.branch import branch_figure

    config = _short_example(tmp_path)
    out = tmp_path / "branch.nc"
    res = cli("hb", config, "--start", "0.4", "--stop", "0.6", "--harmonics", "6", "--out", out)
    assert res.returncode == 0, res.stderr
    with xr.open_dataset(out) as ds:
        fig = branch_figure(ds.load())
    last = fig.axes[-1]
    labels = [line.get_label() for line in last.get_lines() if not line.get_label().startswith("_")]
    assert labels == list(load_config(config).contact)
    # the seal touches near the wing mode (0.52), the fan tip does not: the panel shows the seal's force
    seal = max(float(np.nanmax(line.get_ydata())) for line in last.get_lines() if line.get_color() == "C1")
    assert seal > 0.0
