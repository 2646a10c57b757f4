"""`rubdyn event` as a user runs it: the example end to end, and one clear line for each bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import rubdyn

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
LONGEST_LINE = 400


def one_line(result, *needles):
    assert result.returncode == 2, result.stderr
    line = result.stderr.strip()
    assert line.startswith("error: ") and "\n" not in line and "Traceback" not in line, result.stderr
    assert len(line) < LONGEST_LINE
    for needle in needles:
        assert needle in line, line


@pytest.fixture
def example(tmp_path):
    """The windmilling example and its torque curve, copied to a folder of the test's own."""
    for name in ("windmilling_event.toml", "windmilling_torque.csv"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    return tmp_path / "windmilling_event.toml"


def test_example_runs_end_to_end_and_writes_the_file_and_figure(cli, example, tmp_path):
    result = cli("event", example, "--out", "event.nc", "--plot", "event.png", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    for needle in ("settled at", "rpm", "peak load rotor_support", "diversion damage rotor_support", "rub energy"):
        assert needle in result.stdout
    # the config's limit load (3e5 N): each peak load as a share of it
    assert "of the limit load 3e+05 N" in " ".join(result.stdout.split())
    assert (tmp_path / "event.png").stat().st_size > 10_000
    ds = xr.open_dataset(tmp_path / "event.nc")
    assert ds.attrs["analysis"] == "event" and ds.attrs["settled"] == "yes"
    # the verdict names the speed once, in the config's units
    assert ds.attrs["verdict"].startswith("settled at 677.") and ds.attrs["verdict"].count("rpm") == 1
    assert ds.attrs["verdict"].endswith("rpm, where the air and drag torques balance")
    # the settled speed is where the air torque table minus the drag balances (no rub, small unbalance): 678 rpm
    table = np.loadtxt(EXAMPLES / "windmilling_torque.csv", delimiter=",", skiprows=4)
    drag = lambda rpm: 20.0 + 0.5 * rpm * 2 * np.pi / 60  # noqa: E731
    grid = np.linspace(600.0, 700.0, 100001)
    net = np.interp(grid, table[:, 0], table[:, 1]) - drag(grid)
    balance = grid[np.argmin(abs(net))]
    assert ds.attrs["settled_speed"] == pytest.approx(balance, rel=2e-3)  # rpm, the config's own units
    assert json.loads(ds.attrs["attribute_units"])["settled_speed"]["units"] == "rpm"
    fat = xr.open_dataset(tmp_path / "event.nc", group="fatigue")
    assert (
        float(fat.diversion_minutes) == 180.0 if "diversion_minutes" in fat else fat.attrs["diversion_minutes"] == 180.0
    )
    env = xr.open_dataset(tmp_path / "event.nc", group="envelope")
    assert "support" in env.dims
    loads = rubdyn.mount_loads(ds)
    assert float(loads["load_magnitude"].max()) > 1e5  # newtons: the blade-off rub loads of the example


def test_options_replace_the_table(cli, example, tmp_path):
    result = cli("event", example, "--duration", "0.2", "--rpm", "--blade-off", "0", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "not settled" in result.stdout


@pytest.mark.parametrize(
    ("rows", "needles"),
    [
        ("0, 100\n500, 50\n400, 0\n", ("speeds must increase strictly", "row 3")),
        ("0, 100\n", ("at least 2", "got 1")),
    ],
)
def test_bad_torque_table(cli, example, tmp_path, rows, needles):
    (tmp_path / "bad.csv").write_text("speed, torque\n" + rows)
    one_line(cli("event", example, "--torque", "bad.csv", cwd=tmp_path), "bad.csv", *needles)


def test_release_time_outside_the_run(cli, example, tmp_path):
    one_line(cli("event", example, "--rpm", "--release-time", "30", cwd=tmp_path), "release_time", "outside the run")


def test_negative_inertia(cli, example, tmp_path):
    one_line(cli("event", example, "--inertia", "-3", cwd=tmp_path), "event.inertia", "> 0")


def test_inertia_below_the_unbalance_own(cli, tmp_path):
    """A polar inertia smaller than the unbalance mass at its radius cannot turn the shaft (eq. 54)."""
    path = tmp_path / "small.toml"
    path.write_text(
        'formulation = "rotor-stator"\n[event]\ninertia = 0.5\nrelease_speed = 1.0\n'
        "torque_table = [[0.0, 1.0], [1.0, 1.0]]\nduration = 10.0\n"
    )
    one_line(cli("event", path, cwd=tmp_path), "event.inertia", "unbalance's own inertia")


def test_non_positive_sn_slope(cli, example, tmp_path):
    text = example.read_text().replace("slope = 5.0", "slope = 0.0")
    example.write_text(text)
    one_line(cli("event", example, cwd=tmp_path), "fatigue.slope", "non-positive slope")


def test_no_event_table(cli, tmp_path):
    one_line(cli("event", "--formulation", "coupled", cwd=tmp_path), "[event]")


def test_missing_torque_file(cli, example, tmp_path):
    one_line(cli("event", example, "--torque", "nowhere.csv", cwd=tmp_path), "nowhere.csv", "not found")


def test_event_study_maps_the_settled_speed_and_resumes(cli, tmp_path):
    """Event tasks in a study: every task is one event, the store holds its summary, a rerun skips them all."""
    study = tmp_path / "study.toml"
    study.write_text(
        f'base = "{(EXAMPLES / "windmilling_event.toml").as_posix()}"\n'
        'task = "event"\n'
        "[[axis]]\n"
        'name = "event.blade_off"\n'
        "values = [1.0, 3.0]\n"
    )
    first = cli("study", study, "--out", "s.zarr", "--scheduler", "serial", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert "settled speed" in first.stdout
    ds = xr.open_zarr(tmp_path / "s.zarr", zarr_format=2)
    assert ds.attrs["task"] == "event" and (ds.task_status.values == 1).all()
    assert np.isfinite(ds.settled_speed.values).all()
    single = rubdyn.event(rubdyn.load_config(EXAMPLES / "windmilling_event.toml"), blade_off=3.0)
    assert float(ds.settled_speed.sel(event_blade_off=3.0)) == single.attrs["settled_speed"]
    # a larger blade-off unbalance loads the rotor support more
    peak = ds.peak_load.sel(support="rotor_support").values
    assert peak[1] > peak[0]
    again = cli("study", study, "--out", "s.zarr", "--scheduler", "serial", cwd=tmp_path)
    assert again.returncode == 0 and "2 already done" in again.stdout
    drawn = cli("plot-study", "s.zarr", "--out", "plots", cwd=tmp_path)
    assert drawn.returncode == 0, drawn.stderr
    assert (tmp_path / "plots" / "study_events.png").stat().st_size > 10_000


def test_event_study_refuses_a_speed_axis(cli, tmp_path):
    study = tmp_path / "study.toml"
    study.write_text(
        f'base = "{(EXAMPLES / "windmilling_event.toml").as_posix()}"\ntask = "event"\n'
        '[speed]\nstart = 0.5\n[[axis]]\nname = "event.blade_off"\nvalues = [1.0]\n'
    )
    one_line(cli("study", study, "--out", "s.zarr", "--scheduler", "serial", cwd=tmp_path), "no [speed] axis")
