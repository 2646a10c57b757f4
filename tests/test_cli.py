"""The CLI as a user runs it, then the output file reopened.

In this process through the entry point's `main` (the `cli` fixture: exit codes and
stderr as a user sees them), and a first run in a fresh process (`cli_process`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import rubdyn
from oracles.common import EXAMPLES


def test_simulate_writes_dataset_and_plot(cli_process, tmp_path: Path) -> None:
    out = tmp_path / "run.nc"
    png = tmp_path / "orbit.png"
    res = cli_process(
        "simulate", str(EXAMPLES / "paper.toml"), "--speed", "0.75", "--out", str(out), "--plot", str(png)
    )
    assert res.returncode == 0, res.stderr
    assert "max |rotor|" in res.stdout and "contact fraction" in res.stdout
    assert "Traceback" not in res.stderr
    assert png.stat().st_size > 10_000
    ds = xr.open_dataset(out, engine="h5netcdf")
    for name in ("rotor_x", "rotor_y", "stator_x", "stator_y", "wing_y", "contact"):
        assert ds[name].dims == ("time",)
    cfg = rubdyn.config_from_dataset(ds)
    assert cfg.formulation == "paper"
    spp = ds.attrs["samples_per_period"]
    assert ds.sizes["time"] == ds.attrs["record_periods"] * spp
    period = 2 * math.pi / ds.attrs["speed"]
    dt = np.diff(ds.time.values)
    np.testing.assert_allclose(dt, period / spp, rtol=1e-9)
    # the window starts at excitation phase 0 and spans whole periods
    assert ds.time.values[0] / period == pytest.approx(round(ds.time.values[0] / period), abs=1e-9)
    assert ds.attrs["rubdyn_version"] == rubdyn.__version__
    assert ds.attrs["status"] == "ok"
    assert ds.attrs["steady_converged"] in (0, 1)
    # the paper wing is the linear oscillator driven by the unbalance alone (docs/theory.md §2.1)
    w_expected = 0.75**2 / abs(1.6 - 3.0 * 0.75**2)
    assert float(np.abs(ds.wing_y).max()) == pytest.approx(w_expected, rel=1e-5)
    assert ds.attrs["wing_max"] == pytest.approx(w_expected, rel=1e-5)


def test_formulation_override_and_defaults(cli, tmp_path: Path) -> None:
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    out = tmp_path / "rs.nc"
    res = cli("simulate", str(empty), "--speed", "0.5", "--formulation", "rotor-stator", "--out", str(out))
    assert res.returncode == 0, res.stderr
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert ds.attrs["formulation"] == "rotor-stator"
    assert "wing_y" not in ds


def test_dimensional_summary_is_in_the_configs_units(cli) -> None:
    """A dimensional config: --speed in rpm (--rpm not needed), the summary in rpm, mm and N."""
    res = cli("simulate", str(EXAMPLES / "dimensional.toml"), "--speed", "1500")
    assert res.returncode == 0, res.stderr
    assert "at 1500 rpm" in res.stdout and " mm" in res.stdout and " N" in res.stdout
    assert "normalised parameters" in res.stdout
    old = cli("simulate", str(EXAMPLES / "dimensional.toml"), "--rpm", "--speed", "1500")
    assert old.returncode == 0 and "--rpm is not needed" in old.stderr and "at 1500 rpm" in old.stdout


def test_modes_lists_paper_wing_mode(cli) -> None:
    res = cli("modes", str(EXAMPLES / "paper.toml"))
    assert res.returncode == 0, res.stderr
    assert "0.730297" in res.stdout
    res = cli("modes", "--formulation", "coupled")
    assert res.returncode == 0, res.stderr
    assert "0.565117" in res.stdout


def test_help_explains_every_command(cli) -> None:
    for cmd in ([], ["simulate"], ["modes"]):
        res = cli(*cmd, "--help")
        assert res.returncode == 0
        assert "Usage" in res.stdout
    assert "--formulation" in cli("simulate", "--help").stdout


BAD_CONFIGS = {
    "negative mass": ("[stator]\nmass_ratio = -1.0\n", "stator.mass_ratio"),
    "zero stiffness": ("[stator]\nstiffness_ratio = 0.0\n", "stator.stiffness_ratio"),
    "zero gap": ("[contact]\nclearance = 0.0\n", "contact.clearance"),
    "negative gap": ("[contact]\nclearance = -2.0\n", "contact.clearance"),
    "nan": ("[contact]\nfriction = nan\n", "contact.friction"),
    "inf": ("[wing]\nmass_ratio = inf\n", "wing.mass_ratio"),
    "unknown key": ("[rotor]\nzeta_r = 0.1\n", "rotor.zeta_r"),
    "unknown section": ("[bearing]\nk = 1\n", "bearing"),
    "unknown formulation": ('formulation = "wingy"\n', "formulation"),
    "bad pair": ("[rotor]\nunbalance = [1.0]\n", "rotor.unbalance"),
    "wrong type": ('[contact]\nclearance = "big"\n', "contact.clearance"),
    "bad toml": ("[rotor\n", "invalid TOML"),
    "dimensional missing": ("[dimensional]\nrotor_mass = 1.0\n", "dimensional.rotor_stiffness"),
    "dimensional clash": (
        "[dimensional]\nrotor_mass = 1.0\nrotor_stiffness = 1.0\n[contact]\nclearance = 1.0\n",
        "contact.clearance",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_config_gives_one_line(cli, tmp_path: Path, case: str) -> None:
    text, field = BAD_CONFIGS[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    res = cli("simulate", str(path), "--speed", "1.0")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("error:")
    assert field in lines[0]
    assert "Traceback" not in res.stderr


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--speed", "0"], "--speed"),
        (["--speed", "-1"], "--speed"),
        (["--speed", "nan"], "--speed"),
        (["--speed", "inf"], "--speed"),
        ([], "--speed"),
        (["--rpm", "--speed", "1000"], "--rpm"),
    ],
)
def test_bad_speed(cli, args: list[str], needle: str) -> None:
    res = cli("simulate", *args)
    assert res.returncode == 2
    assert needle in res.stderr
    assert "Traceback" not in res.stderr


def test_missing_file_and_unknown_formulation_option(cli, tmp_path: Path) -> None:
    res = cli("simulate", str(tmp_path / "nope.toml"), "--speed", "1")
    assert res.returncode == 2
    assert "not found" in res.stderr and "nope.toml" in res.stderr
    res = cli("simulate", "--speed", "1", "--formulation", "wingy")
    assert res.returncode == 2
    assert "--formulation" in res.stderr
    assert "Traceback" not in res.stderr


def test_runaway_is_reported_not_an_amplitude(cli, tmp_path: Path) -> None:
    cfg = tmp_path / "whip.toml"
    cfg.write_text('formulation = "rotor-stator"\n[solver]\ninitial = "linear"\n')
    out = tmp_path / "whip.nc"
    res = cli("simulate", str(cfg), "--speed", "1.0", "--out", str(out))
    assert res.returncode == 1, res.stderr  # finished, but the physics ended the run early
    assert "runaway" in res.stdout
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert ds.attrs["status"] == "runaway"
    assert ds.sizes["time"] == 0
    assert math.isnan(ds.attrs["rotor_max"])
    assert 0 < ds.attrs["runaway_onset_time"] < ds.attrs["runaway_time"]


def test_step_limit_failure_is_a_clear_message(cli, tmp_path: Path) -> None:
    cfg = tmp_path / "short.toml"
    # enough steps to pass the up-front budget check (rubdyn.config.limits), too few to finish
    cfg.write_text("[solver]\nmax_steps = 1000\n")
    res = cli("simulate", str(cfg), "--speed", "0.8")
    assert res.returncode == 1
    assert "speed 0.8" in res.stderr and "step limit" in res.stderr and "t =" in res.stderr
    assert "Traceback" not in res.stderr
