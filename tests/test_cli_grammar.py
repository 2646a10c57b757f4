"""One grammar for every command: --rpm, --workers, the speed range and the exit codes.

The --rpm cases replace the library call of each command by a recorder, so
they check what the command passes on (the speeds in Omega/omega_r against
the closed form rpm * 2 pi / 60 / sqrt(k_r/m_r)) without integrating; the
exit codes of a runaway run the real command in a subprocess.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from rubdyn.cli.app import app, main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
DIMENSIONAL = EXAMPLES / "dimensional.toml"
# examples/dimensional.toml: rotor_mass = 250 kg, rotor_stiffness = 2.5e7 N/m
OMEGA_R = math.sqrt(2.5e7 / 250.0)


def per_rpm(rpm: float) -> float:
    return rpm * 2.0 * math.pi / 60.0 / OMEGA_R


class Called(Exception):
    """Raised by a recorder in place of the library call."""


def run_cli(monkeypatch, capsys, *args) -> tuple[int, str]:
    monkeypatch.setattr(sys, "argv", ["rubdyn", *map(str, args)])
    with pytest.raises(SystemExit) as stop:
        main()
    return (stop.value.code or 0), capsys.readouterr().err


@pytest.fixture
def cli(monkeypatch, capsys, tmp_path):
    monkeypatch.chdir(tmp_path)
    return lambda *args: run_cli(monkeypatch, capsys, *args)


def recorder(monkeypatch, module: str, name: str) -> dict:
    """Replace ``module.name`` by a function that stores its arguments and raises `Called`."""
    import importlib

    seen: dict = {}

    def record(*args, **kwargs):
        seen["args"], seen["kwargs"] = args, kwargs
        raise Called

    monkeypatch.setattr(importlib.import_module(module), name, record)
    return seen


def invoke(*args):
    from typer.testing import CliRunner

    return CliRunner().invoke(app, [str(a) for a in args])


def rubdyn(*args, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rubdyn", *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=timeout
    )


# --- --rpm: a flag wherever speeds are given ---------------------------------------------------


def test_simulate_rpm_flag(monkeypatch):
    seen = recorder(monkeypatch, "rubdyn.analysis.simulate", "simulate")
    res = invoke("simulate", DIMENSIONAL, "--rpm", "--speed", "1500")
    assert isinstance(res.exception, Called), res.output
    assert seen["args"][1] == pytest.approx(per_rpm(1500), rel=1e-14)


def test_sweep_rpm_flag(monkeypatch):
    seen = recorder(monkeypatch, "rubdyn.analysis.sweep", "sweep")
    res = invoke("sweep", DIMENSIONAL, "--rpm", "--start", "600", "--stop", "3000", "--step", "300")
    assert isinstance(res.exception, Called), res.output
    start, stop, step = seen["args"][1:4]
    assert (start, stop, step) == pytest.approx((per_rpm(600), per_rpm(3000), per_rpm(300)), rel=1e-14)


def test_hb_rpm_flag(monkeypatch):
    seen = recorder(monkeypatch, "rubdyn.hb.continuation", "continuation")
    res = invoke("hb", DIMENSIONAL, "--rpm", "--start", "1000", "--stop", "2000")
    assert isinstance(res.exception, Called), res.output
    assert seen["args"][1:3] == pytest.approx((per_rpm(1000), per_rpm(2000)), rel=1e-14)


def test_ramp_rpm_flag(monkeypatch):
    seen = recorder(monkeypatch, "rubdyn.analysis.ramp", "ramp")
    res = invoke("ramp", DIMENSIONAL, "--rpm", "--start", "3000", "--stop", "1500", "--rate", "100")
    assert isinstance(res.exception, Called), res.output
    profile = seen["args"][1]
    assert (profile.start, profile.stop) == pytest.approx((per_rpm(3000), per_rpm(1500)), rel=1e-14)
    assert profile.rate == pytest.approx(per_rpm(100) / OMEGA_R, rel=1e-14)


@pytest.mark.parametrize(
    "args",
    [
        ("simulate", "--rpm", "--speed", "1500"),
        ("sweep", "--rpm", "--start", "600", "--stop", "900"),
        ("hb", "--rpm", "--start", "600", "--stop", "900"),
        ("ramp", "--rpm", "--start", "900", "--stop", "600", "--rate", "10"),
    ],
    ids=lambda a: a[0],
)
def test_rpm_needs_a_dimensional_config(cli, args):
    code, stderr = cli(*args)
    assert code == 2 and "[dimensional]" in stderr, stderr


def test_simulate_rpm_is_no_longer_a_value(cli):
    # the old form 'simulate --rpm 1500' reads 1500 as the config file
    code, stderr = cli("simulate", "--rpm", "1500")
    assert code == 2 and "1500" in stderr and "not found" in stderr, stderr


# --- --workers: >= 1 everywhere ------------------------------------------------------------------

STUDY = '[speed]\nstart = 0.6\nstop = 1.0\nstep = 0.2\n[[axis]]\nname = "contact.friction"\nvalues = [0.1]\n'


@pytest.mark.parametrize("workers", ["-2", "0"])
def test_sweep_workers_must_be_positive(cli, workers):
    code, stderr = cli("sweep", "--start", "0.5", "--stop", "0.6", "--step", "0.1", "--workers", workers)
    assert code == 2 and "--workers" in stderr and ">= 1" in stderr and "internal" not in stderr, stderr


@pytest.mark.parametrize("workers", ["-2", "0"])
def test_study_workers_must_be_positive(tmp_path, workers):
    # a subprocess with a timeout: a local cluster of -2 workers would wait for them forever
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    res = rubdyn("study", path, "--workers", workers, "--out", "s.zarr", cwd=tmp_path, timeout=120)
    assert res.returncode == 2 and "--workers" in res.stderr and ">= 1" in res.stderr, res.stderr
    assert not (tmp_path / "s.zarr").exists()


# --- the speed range: --start < --stop, --direction sets the order -------------------------------


def test_sweep_stop_below_start_is_an_error(cli):
    code, stderr = cli("sweep", "--start", "1.0", "--stop", "0.5")
    assert code == 2 and "--stop (0.5) must be >= --start (1)" in stderr and "--direction" in stderr, stderr


def test_hb_stop_below_start_is_an_error(cli):
    code, stderr = cli("hb", "--start", "1.0", "--stop", "0.5")
    assert code == 2 and "--stop (0.5) must be > --start (1)" in stderr and "--direction down" in stderr, stderr


def test_hb_direction_down_follows_the_range_downwards(monkeypatch):
    seen = recorder(monkeypatch, "rubdyn.hb.continuation", "continuation")
    res = invoke("hb", "--start", "0.5", "--stop", "1.0", "--direction", "down")
    assert isinstance(res.exception, Called), res.output
    assert seen["args"][1:3] == (1.0, 0.5)


# --- exit codes ---------------------------------------------------------------------------------


def test_exit_codes_are_in_the_help():
    res = invoke("--help")
    assert res.exit_code == 0
    text = " ".join(res.output.split())
    for part in ("0 done", "1 finished", "runaway", "2 bad input", "3 internal error", "130 interrupted"):
        assert part in text, part


@pytest.fixture(scope="module")
def whip(tmp_path_factory) -> Path:
    """A rotor-stator case that whips from the linear start at Omega = 1 (dry whip: a runaway)."""
    path = tmp_path_factory.mktemp("whip") / "whip.toml"
    path.write_text('formulation = "rotor-stator"\n[solver]\ninitial = "linear"\n')
    return path


def test_runaway_exits_1_in_simulate(whip, tmp_path):
    res = rubdyn("simulate", whip, "--speed", "1.0", "--out", "whip.nc", cwd=tmp_path)
    assert res.returncode == 1, res.stderr
    assert "runaway" in res.stdout and (tmp_path / "whip.nc").is_file()


def test_runaway_exits_1_in_ramp(whip, tmp_path):
    res = rubdyn(
        "ramp",
        whip,
        "--start",
        "1.0",
        "--stop",
        "1.05",
        "--rate",
        "0.0002",
        "--no-settle",
        "--out",
        "r.nc",
        cwd=tmp_path,
    )
    assert res.returncode == 1, res.stderr
    assert "runaway" in res.stdout and (tmp_path / "r.nc").is_file()


def test_runaway_points_exit_1_in_sweep(whip, tmp_path):
    res = rubdyn("sweep", whip, "--start", "1.0", "--stop", "1.0", "--direction", "cold", "--out", "s.nc", cwd=tmp_path)
    assert res.returncode == 1, res.stderr
    assert "ran away" in res.stderr and (tmp_path / "s.nc").is_file()


def test_bad_input_exits_2_in_every_command(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[stator]\nmass_ratio = 0.0\n")
    for command in ("simulate", "modes", "sweep", "hb", "ramp"):
        extra = ("--speed", "1") if command == "simulate" else ("--start", "1", "--stop", "2", "--rate", "1")
        extra = extra if command in ("simulate", "ramp") else ()
        code, stderr = cli(command, bad, *extra)
        assert code == 2 and "stator.mass_ratio" in stderr, (command, stderr)
