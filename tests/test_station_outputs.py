"""Outputs of a general system per contact station and per named node (docs/theory.md §14).

The system is the two-station one of the ``two_stations`` fixture: a disk and
a fan on one shaft, the fan's tip (``fan_tip``, with a static offset) and the
disk's seal (``seal``) both facing one casing, and a mount point ``pylon``.
Every per-station number is checked against the contact law written out here
(no-pull, no contact damping, linear spring, friction of fixed sense, eqs.
(1)-(3)) applied to the recorded node displacements; the built-in
formulations must keep their outputs without any station or node dimension.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from conftest import TWO_STATIONS
from rubdyn.analysis.ramp import ramp
from rubdyn.analysis.simulate import simulate
from rubdyn.analysis.study import load_study, run_study
from rubdyn.analysis.sweep import sweep
from rubdyn.config.schema import load_config, ramp_profile
from rubdyn.post.stations import hardest_station

STATION_NAMES = tuple(TWO_STATIONS["stations"])
NODE_NAMES = ("disk", "fan", "casing", "pylon")
FAN_HARDEST, SEAL_HARDEST = 0.9, 1.1  # speeds at which each station rubs hardest (both rub partially)
WIDE = {"COLUMNS": "240"}  # a wide terminal: rich does not wrap the summary's cells


def node_xy(ds: xr.Dataset, node: str) -> tuple[np.ndarray, np.ndarray]:
    """A node's displacement from the recorded DOF variables (the mount point: its share of its parent's)."""
    mount, parent, share = TWO_STATIONS["mount"]
    if node == mount:
        return share * ds[f"{parent}_x"].values, share * ds[f"{parent}_y"].values
    return ds[f"{node}_x"].values, ds[f"{node}_y"].values


def expected_station(ds: xr.Dataset, name: str) -> dict[str, np.ndarray]:
    """Gap, contact, normal force, contact force and rub torque of station ``name``, from the law of eqs. (1)-(3)."""
    st = TWO_STATIONS["stations"][name]
    rx, ry = node_xy(ds, st["rotor"])
    sx, sy = node_xy(ds, st["static"])
    ex, ey = st.get("static_offset", (0.0, 0.0))
    d = (rx - sx - ex) + 1j * (ry - sy - ey)
    size = np.abs(d)
    contact = size > st["clearance"]
    fn = np.where(contact, st["stiffness"] * (size - st["clearance"]), 0.0)
    fc = (1.0 + 1j * st["friction"]) * fn * d / size
    return {
        "gap": d,
        "contact": contact,
        "normal_force": fn,
        "force": fc,
        "rub_torque": st["radius"] * st["friction"] * fn,
    }


@pytest.fixture
def runs(two_stations):
    """The steady responses at the two speeds, each station rubbing hardest at one of them."""
    cfg, _ = two_stations
    return {speed: simulate(cfg, speed) for speed in (FAN_HARDEST, SEAL_HARDEST)}


def test_simulate_reports_every_station_as_the_contact_law_gives_it(runs):
    shares = []
    for ds in runs.values():
        assert ds.attrs["status"] == "ok"
        assert tuple(ds.station.values) == STATION_NAMES
        for var in ("gap_x", "gap_y", "contact", "normal_force", "contact_force_x", "contact_force_y", "rub_torque"):
            assert ds[var].dims == ("time", "station"), var
        for k, name in enumerate(STATION_NAMES):
            want = expected_station(ds, name)
            shares.append(want["contact"].mean())
            np.testing.assert_allclose(ds.gap_x.values[:, k], want["gap"].real, rtol=0, atol=1e-14)
            np.testing.assert_allclose(ds.gap_y.values[:, k], want["gap"].imag, rtol=0, atol=1e-14)
            np.testing.assert_array_equal(ds.contact.values[:, k], want["contact"].astype(np.int8))
            np.testing.assert_allclose(ds.normal_force.values[:, k], want["normal_force"], rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(ds.contact_force_x.values[:, k], want["force"].real, rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(ds.contact_force_y.values[:, k], want["force"].imag, rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(ds.rub_torque.values[:, k], want["rub_torque"], rtol=1e-12, atol=1e-14)
            size = np.abs(want["gap"])
            assert ds.station_gap_max.values[k] == pytest.approx(size.max(), rel=1e-13)
            assert ds.station_gap_rms.values[k] == pytest.approx(np.sqrt(np.mean(size**2)), rel=1e-13)
            assert ds.station_contact_fraction.values[k] == want["contact"].mean()
            assert ds.station_normal_force_max.values[k] == pytest.approx(want["normal_force"].max(), rel=1e-12)
            assert ds.station_rub_torque_max.values[k] == pytest.approx(want["rub_torque"].max(), rel=1e-12)
        # system-wide: any station in contact, the largest force anywhere
        anywhere = np.any([expected_station(ds, n)["contact"] for n in STATION_NAMES], axis=0)
        assert ds.attrs["contact_fraction"] == anywhere.mean()
        assert ds.attrs["normal_force_max"] == pytest.approx(ds.normal_force.values.max(), rel=0)
    assert min(shares) > 0.0 and min(shares) < 1.0  # every station touches, and contact ends somewhere


def test_simulate_gives_displacement_and_velocity_per_node_mount_points_included(runs):
    ds = runs[FAN_HARDEST]
    assert tuple(ds.node.values) == NODE_NAMES
    for k, node in enumerate(NODE_NAMES):
        x, y = node_xy(ds, node)
        np.testing.assert_allclose(ds.displacement_x.values[:, k], x, rtol=0, atol=1e-15)
        np.testing.assert_allclose(ds.displacement_y.values[:, k], y, rtol=0, atol=1e-15)
        assert ds.node_max.values[k] == pytest.approx(np.hypot(x, y).max(), rel=1e-13)
    mount, parent, share = TWO_STATIONS["mount"]
    m, p = NODE_NAMES.index(mount), NODE_NAMES.index(parent)
    np.testing.assert_allclose(ds.velocity_y.values[:, m], share * ds[f"{parent}_vy"].values, rtol=0, atol=1e-15)
    np.testing.assert_allclose(ds.velocity_x.values[:, p], ds[f"{parent}_vx"].values, rtol=0, atol=1e-15)


def test_stations_carry_their_nodes_clearance_and_radius(runs):
    ds = runs[FAN_HARDEST]
    for name, st in TWO_STATIONS["stations"].items():
        sel = ds.sel(station=name)
        assert (sel.rotor_node.item(), sel.static_node.item()) == (st["rotor"], st["static"])
        assert (float(sel.clearance), float(sel.radius)) == (st["clearance"], st["radius"])


def test_full_spectrum_per_node(runs):
    from rubdyn.post.spectrum import spectrum

    ds = runs[SEAL_HARDEST]
    spec = spectrum(ds)
    assert spec.amplitude.dims == ("node", "frequency")
    assert tuple(spec.node.values) == NODE_NAMES
    for node in NODE_NAMES:
        x, y = node_xy(ds, node)
        coeff = np.fft.fft(x + 1j * y) / x.size
        # the forward line at the speed: order 1, bin R of a window of R periods
        line = spec.amplitude.sel(node=node).values[np.isclose(spec.order.values, 1.0)]
        assert line == pytest.approx(abs(coeff[ds.attrs["record_periods"]]), rel=1e-12)


def test_the_summary_describes_the_station_that_rubs_hardest(runs):
    for speed, ds in runs.items():
        force = [expected_station(ds, n)["normal_force"].max() for n in STATION_NAMES]
        hardest = STATION_NAMES[int(np.argmax(force))]
        assert hardest == ("fan_tip" if speed == FAN_HARDEST else "seal")
        assert ds.attrs["hardest_station"] == hardest
        # the rotor amplitude and whirl are those of the hardest station's rotor node
        rx, ry = node_xy(ds, TWO_STATIONS["stations"][hardest]["rotor"])
        assert ds.attrs["rotor_max"] == pytest.approx(np.hypot(rx, ry).max(), rel=1e-13)
        sx, sy = node_xy(ds, TWO_STATIONS["stations"][hardest]["static"])
        assert ds.attrs["stator_max"] == pytest.approx(np.hypot(sx, sy).max(), rel=1e-13)
        assert np.isnan(ds.attrs["wing_max"])
        assert ds.attrs["regime"] == "periodic-partial-rub"


def test_hardest_station_rule_breaks_ties_by_contact_time_then_order():
    assert hardest_station(np.array([0.1, 0.3, 0.2]), np.array([1.0, 0.5, 0.5])) == 1
    assert hardest_station(np.array([0.2, 0.2]), np.array([0.3, 0.6])) == 1  # equal force: longer in contact
    assert hardest_station(np.zeros(3), np.zeros(3)) == 0  # nothing touches: the first station
    assert hardest_station(np.array([np.nan, 0.0]), np.array([np.nan, 0.0])) == 1


def test_cold_sweep_carries_station_and_node_variables_equal_to_single_runs(two_stations, runs):
    cfg, _ = two_stations
    ds = sweep(cfg, speeds=[FAN_HARDEST, SEAL_HARDEST], direction="cold", keep=["spectra"])
    assert tuple(ds.station.values) == STATION_NAMES
    assert tuple(ds.node.values) == NODE_NAMES
    assert ds.station_normal_force_max.dims == ("direction", "speed", "station")
    assert ds.node_max.dims == ("direction", "speed", "node")
    assert ds.node_spectrum.dims == ("direction", "speed", "node", "order")
    for i, speed in enumerate((FAN_HARDEST, SEAL_HARDEST)):
        one = runs[speed]
        assert ds.hardest_station.values[0, i] == one.attrs["hardest_station"]
        for key in (
            "station_gap_max",
            "station_contact_fraction",
            "station_normal_force_max",
            "station_rub_torque_max",
        ):
            np.testing.assert_allclose(ds[key].values[0, i], one[key].values, rtol=1e-9, err_msg=key)
        np.testing.assert_allclose(ds.node_max.values[0, i], one.node_max.values, rtol=1e-9)
        # the node spectrum: a line of the full spectrum of x + i y per node (docs/theory.md §7)
        k = NODE_NAMES.index("fan")
        z = one.displacement_x.values[:, k] + 1j * one.displacement_y.values[:, k]
        coeff = np.fft.fft(z) / z.size
        line = ds.node_spectrum.sel(node="fan", order=1.0).values[0, i]
        # order 1 (the forward line at the speed) is bin R of a window of R periods
        assert line == pytest.approx(abs(coeff[one.attrs["record_periods"]]), rel=1e-5)


def test_sweep_figure_draws_one_line_per_station(two_stations, tmp_path):
    from rubdyn.plots.sweep import sweep_figure

    cfg, _ = two_stations
    ds = sweep(cfg, speeds=[FAN_HARDEST, SEAL_HARDEST], direction="up")
    fig = sweep_figure(ds)
    labels = [line.get_label() for line in fig.axes[1].get_lines()]
    assert labels == [f"up sweep, {name}" for name in STATION_NAMES]
    np.testing.assert_array_equal(fig.axes[1].get_lines()[1].get_ydata(), ds.station_normal_force_max.values[0, :, 1])


def test_ramp_reports_every_station_and_node(two_stations):
    cfg, _ = two_stations
    profile = ramp_profile("test", kind="linear", start=1.15, stop=1.05, rate=0.005)
    ds = ramp(cfg, profile)
    assert ds.attrs["status"] == "ok"
    assert ds.normal_force.dims == ("time", "station")
    assert tuple(ds.station.values) == STATION_NAMES
    assert ds.displacement_x.dims == ("time", "node")
    for k, name in enumerate(STATION_NAMES):
        want = expected_station(ds, name)
        assert want["contact"].any()
        np.testing.assert_array_equal(ds.contact.values[:, k], want["contact"].astype(np.int8))
        np.testing.assert_allclose(ds.normal_force.values[:, k], want["normal_force"], rtol=1e-12, atol=1e-14)
    x, _ = node_xy(ds, "pylon")
    np.testing.assert_allclose(ds.displacement_x.sel(node="pylon").values, x, rtol=0, atol=1e-15)
    # the waterfall of a named node is that of its displacement x + i y
    from rubdyn.post.waterfall import waterfall

    view = xr.Dataset(
        {"rotor_x": ("time", ds.fan_x.values), "rotor_y": ("time", ds.fan_y.values), "speed": ds.speed},
        coords={"time": ds.time},
    )
    np.testing.assert_array_equal(
        waterfall(ds, "fan", window=4.0).amplitude.values, waterfall(view, "rotor", window=4.0).amplitude.values
    )


def test_study_stores_the_task_variables_per_station(two_stations, tmp_path):
    cfg, _ = two_stations
    base = tmp_path / "base.toml"
    base.write_text(cfg.to_toml())
    spec = tmp_path / "study.toml"
    spec.write_text(
        f'base = "{base.name}"\n[speed]\nstart = {FAN_HARDEST}\nstop = {SEAL_HARDEST}\nstep = 0.2\ndirection = "cold"\n'
        '[[axis]]\nname = "solver.rtol"\nvalues = [1e-8]\n'
    )
    summary = run_study(load_study(spec), tmp_path / "s.zarr", scheduler="serial")
    assert summary["failed"] == 0
    store = xr.open_zarr(tmp_path / "s.zarr", zarr_format=2)
    assert tuple(store.station.values) == STATION_NAMES
    assert store.station_normal_force_max.dims == ("solver_rtol", "direction", "speed", "station")
    reference = sweep(cfg, speeds=[FAN_HARDEST, SEAL_HARDEST], direction="cold")
    for key in ("station_gap_max", "station_contact_fraction", "station_normal_force_max", "station_rub_torque_max"):
        np.testing.assert_allclose(store[key].values[0], reference[key].values, rtol=1e-12, err_msg=key)
    # resuming finds the task done, its per-station data included
    again = run_study(load_study(spec), tmp_path / "s.zarr", scheduler="serial")
    assert (again["skipped"], again["run"], again["repaired"]) == (1, 0, 0)


def test_cli_simulate_names_the_hardest_station_and_draws_its_figures(two_stations, cli, tmp_path):
    cfg, _ = two_stations
    path = tmp_path / "two.toml"
    path.write_text(cfg.to_toml())
    plots = [tmp_path / "orbit.png", tmp_path / "spectrum.png"]
    result = cli("simulate", path, "--speed", SEAL_HARDEST, "--plot", plots[0], "--spectrum-plot", plots[1], env=WIDE)
    assert result.returncode == 0, result.stderr
    assert all(p.stat().st_size > 0 for p in plots)
    line = next(line for line in result.stdout.splitlines() if "hardest-rubbing station" in line)
    assert "seal (max normal force" in line
    for name in STATION_NAMES:
        assert f"station {name}" in result.stdout
    assert "max |pylon|" in result.stdout
    assert "clearance h" not in result.stdout  # one clearance per station, none for the system


def test_cli_sweep_and_ramp_name_the_hardest_station(two_stations, cli, tmp_path):
    cfg, _ = two_stations
    path = tmp_path / "two.toml"
    path.write_text(cfg.to_toml())
    speeds = ("--start", FAN_HARDEST, "--stop", SEAL_HARDEST, "--step", 0.2, "--direction", "up")
    result = cli("sweep", path, *speeds, "--spectrum-plot", tmp_path / "map.png")
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "map.png").stat().st_size > 0  # the map of the hardest station's rotor node
    assert "up: hardest-rubbing station seal; fan_tip max normal force" in result.stdout
    assert "seal max normal force" in result.stdout
    args = ("--profile", "linear", "--start", 1.15, "--stop", 1.05, "--rate", 0.005, "--no-settle")
    result = cli("ramp", path, *args, "--plot", tmp_path / "waterfall.png", env=WIDE)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "waterfall.png").stat().st_size > 0  # of the hardest station's rotor node
    line = next(line for line in result.stdout.splitlines() if "hardest-rubbing station" in line)
    assert "seal (max normal force" in line
    assert "station fan_tip" in result.stdout and "station seal" in result.stdout


def test_builtin_outputs_have_no_station_or_node_dimension():
    cfg = load_config(
        None,
        formulation="rotor-stator",
        solver={"transient_periods": 20, "max_transient_periods": 40, "record_periods": 2, "samples_per_period": 16},
    )
    ds = simulate(cfg, 1.4)
    assert "station" not in ds.dims and "node" not in ds.dims
    assert ds.gap_x.dims == ds.normal_force.dims == ("time",)
    assert "rub_torque" not in ds and "hardest_station" not in ds.attrs
    sw = sweep(cfg, speeds=[1.4], direction="up", keep=["spectra"])
    assert "station" not in sw.dims and "node" not in sw.dims
    assert "hardest_station" not in sw and "rotor_spectrum" in sw and "node_spectrum" not in sw
