"""The `hb` command: in this process through the entry point's `main` (the `cli` fixture), and in a fresh process."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

import rubdyn
from oracles.hb_oracles import jeffcott

LINEAR = 'formulation = "rotor-stator"\n[contact]\nclearance = 1000.0\n'


def assert_one_error_line(res, needle):
    """Exit 2 and one line ``error: ...`` naming ``needle`` on stderr, as `rubdyn.cli.app.main` reports bad input."""
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0], res.stderr
    assert "Traceback" not in res.stderr


def test_hb_writes_branch_and_figure(tmp_path, cli):
    cfg = tmp_path / "linear.toml"
    cfg.write_text(LINEAR)
    out, png = tmp_path / "branch.nc", tmp_path / "branch.png"
    res = cli("hb", cfg, "--start", "0.5", "--stop", "1.5", "-H", "3", "--out", out, "--plot", png)
    assert res.returncode == 0, res.stderr
    assert "reached the stop speed 1.5" in res.stdout
    assert png.stat().st_size > 10_000
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert ds.speed.values[0] == 0.5 and ds.speed.values[-1] == 1.5
    assert ds.attrs["harmonics"] == 3 and rubdyn.config_from_dataset(ds).contact.clearance == 1000.0
    # the values: the Jeffcott closed form at every point
    for i in range(ds.sizes["arc_length"]):
        R = jeffcott(float(ds.speed[i]))
        got = complex(float(ds.fourier_cos[i, 0, 1]), -float(ds.fourier_sin[i, 0, 1]))
        assert abs(got - R) < 1e-9 * abs(R)
    assert set(ds.stability.values.astype(str)) == {"stable"}


def test_hb_overlay_and_harmonic_check(tmp_path, cli):
    cfg = rubdyn.Config(formulation="rotor-stator")
    speeds = np.array([1.8, 1.9, 2.0])
    runs = [rubdyn.simulate(cfg, w) for w in speeds]
    sweep = xr.Dataset(
        {k: (("speed", "direction"), np.array([[r.attrs[k]] for r in runs])) for k in ("rotor_max", "stator_max")},
        coords={"speed": speeds, "direction": ["up"]},
    )
    sweep_path = rubdyn.write_netcdf(sweep, tmp_path / "sweep.nc")
    png = tmp_path / "overlay.png"
    res = cli(
        "hb",
        "--formulation",
        "rotor-stator",
        "--start",
        "1.8",
        "--stop",
        "2.0",
        "-H",
        "5",
        "--overlay",
        sweep_path,
        "--plot",
        png,
        "--check-harmonics",
    )
    assert res.returncode == 0, res.stderr
    assert "harmonics 5 -> 10" in res.stdout
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--start", "1.0", "--stop", "1.0"], "--start and --stop must differ"),
        (["--start", "-1"], "--start"),
        (["--stop", "nan"], "--stop"),
        (["-H", "0"], "--harmonics"),
        (["-H", "3", "--samples", "4"], "--samples"),
        (["--ds-max", "0"], "--ds-max"),
        (["--max-points", "1"], "--max-points"),
        (["--plot", "branch.xyz"], "--plot"),
        (["--overlay", "missing.nc"], "not found"),
    ],
)
def test_bad_input_is_one_error_line(args, needle, cli, tmp_path):
    res = cli("hb", *[a if a != "missing.nc" else tmp_path / a for a in args])
    assert_one_error_line(res, needle)


def test_overlay_must_be_a_sweep(tmp_path, cli):
    notnc = tmp_path / "notes.nc"
    notnc.write_text("not netcdf")
    assert_one_error_line(cli("hb", "--overlay", notnc), "not a NetCDF file")
    other = rubdyn.write_netcdf(xr.Dataset({"x": ("t", [1.0, 2.0])}), tmp_path / "other.nc")
    assert_one_error_line(cli("hb", "--overlay", other), "not a sweep")


# --------------------------------------------------------------------------
# as a user runs it: `python -m rubdyn hb` in a fresh process
# --------------------------------------------------------------------------


def test_subprocess_help_and_bad_input(tmp_path, cli_process):
    res = cli_process("hb", "--help")
    assert res.returncode == 0, res.stderr
    for option in (
        "--start",
        "--stop",
        "--harmonics",
        "--out",
        "--plot",
        "--overlay",
        "--stability",
        "--check-harmonics",
    ):
        assert option in res.stdout, option
    bad = tmp_path / "bad.toml"
    bad.write_text("[contact]\nclearance = -2.0\n")
    for args, needle in (([str(bad)], "contact.clearance"), (["--start", "2", "--stop", "2"], "--start and --stop")):
        assert_one_error_line(cli_process("hb", *args), needle)


def test_run_writes_file_and_reports_early_stop(tmp_path, cli):
    out = tmp_path / "paper.nc"
    res = cli(
        "hb",
        "--formulation",
        "paper",
        "--start",
        "0.6",
        "--stop",
        "0.9",
        "-H",
        "3",
        "--stability",
        "none",
        "--out",
        str(out),
    )
    # the undamped paper wing is unbounded at 0.730: the physics ended the branch early, reported, exit 1
    assert res.returncode == 1, res.stderr
    assert "stopped early" in res.stderr and "0.7303" in res.stderr
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert ds.attrs["stop_kind"] == "runaway"
    assert ds.attrs["stop_speed"] == pytest.approx(math.sqrt(1.6 / 3.0), abs=2e-3)


def test_cli_default_harmonics_is_the_api_default():
    import inspect

    from internals import DEFAULT_HARMONICS
    from rubdyn.cli.hb import hb

    assert inspect.signature(hb).parameters["harmonics"].default == DEFAULT_HARMONICS
