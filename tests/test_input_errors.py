"""Every bad input gives one line naming the input, what is wrong and what is allowed; exit code 2.

The CLI cases run ``rubdyn.cli.app.main`` in this process (the error mapping
of ``python -m rubdyn``), except where the process boundary matters (the
unreachable scheduler's timeout). The API cases check that bad values raise
`rubdyn.ConfigError` (a ValueError), never pydantic's or Python's own errors.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import rubdyn
from rubdyn.cli.app import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
LONGEST_LINE = 400  # a message longer than this echoes something unbounded


def run_cli(monkeypatch, capsys, *args) -> tuple[int, str, str]:
    """Exit code, stdout and stderr of ``rubdyn ARGS`` as main() runs it."""
    monkeypatch.setattr(sys, "argv", ["rubdyn", *map(str, args)])
    with pytest.raises(SystemExit) as stop:
        main()
    captured = capsys.readouterr()
    code = stop.value.code
    return (0 if code is None else code), captured.out, captured.err


def assert_one_line(code: int, stderr: str, *needles: str) -> None:
    assert code == 2, stderr
    assert "internal error" not in stderr and "Traceback" not in stderr
    line = stderr.strip()
    assert line.startswith("error: ") and "\n" not in line, stderr
    assert len(line) < LONGEST_LINE, len(line)
    for needle in needles:
        assert needle in line, line


@pytest.fixture
def cli(monkeypatch, capsys, tmp_path):
    monkeypatch.chdir(tmp_path)
    return lambda *args: run_cli(monkeypatch, capsys, *args)


# --- configs -----------------------------------------------------------------------------------


CONFIGS = {
    "dimensional not a table": ("dimensional = 5\n", ("dimensional = 5", "table", "rotor_mass")),
    "deeply nested array": ("a = " + "[" * 3000 + "]" * 3000 + "\n", ("invalid TOML", "nested")),
    "tiny rotor mass": (
        "[dimensional]\nrotor_mass = 1e-300\nrotor_stiffness = 1e-300\n",
        ("dimensional.rotor_mass = 1e-300", ">= 1e-09"),
    ),
    "tiny rotor stiffness": (
        "[dimensional]\nrotor_mass = 1.0\nrotor_stiffness = 1e-300\n",
        ("dimensional.rotor_stiffness = 1e-300", ">= 1e-06"),
    ),
    "meaningless mass ratio": (
        "[stator]\nmass_ratio = 1e-300\n",
        ("stator.mass_ratio = 1e-300", ">= 1e-06", "<= 1e+06"),
    ),
    "huge wing stiffness ratio": ("[wing]\nstiffness_ratio = 1e9\n", ("wing.stiffness_ratio", "<= 1e+06")),
    # a stator of 10 g on a 100 kg rotor: gamma_m = 1e-7, out of range; the user wrote stator_mass, not mass_ratio
    "derived ratio in the user's key": (
        "[dimensional]\nrotor_mass = 100.0\nrotor_stiffness = 1e6\nstator_mass = 1e-5\n",
        ("dimensional.stator_mass = 1e-05", "stator.mass_ratio", ">= 1e-06"),
    ),
    "300-digit integer": (
        "[solver]\nrecord_periods = " + "9" * 300 + "\n",
        ("solver.record_periods = an integer of 300 digits", "<= 1000000"),
    ),
}


@pytest.mark.parametrize("text, needles", CONFIGS.values(), ids=CONFIGS.keys())
def test_bad_config_is_one_line(cli, tmp_path, text, needles):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, _, stderr = cli("modes", path)
    assert_one_line(code, stderr, "bad.toml", *needles)


def test_huge_string_is_not_echoed(cli, tmp_path):
    path = tmp_path / "big.toml"
    path.write_text('formulation = "' + "x" * 10_000_000 + '"\n')
    code, _, stderr = cli("modes", path)
    assert_one_line(code, stderr, "formulation", "'rotor-stator', 'paper', 'coupled' or 'general'", "...")


def test_directory_as_config_says_directory(cli, tmp_path):
    (tmp_path / "cfgdir").mkdir()
    code, _, stderr = cli("modes", tmp_path / "cfgdir")
    assert_one_line(code, stderr, "is a directory")


def test_byte_order_mark_is_accepted(cli, tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + b'formulation = "rotor-stator"\n')
    code, stdout, stderr = cli("modes", path)
    assert code == 0, stderr
    assert "rotor-stator" in stdout


# --- command-line values -----------------------------------------------------------------------


def test_subnormal_sweep_step(cli):
    code, _, stderr = cli("sweep", "--step", "1e-310")
    assert_one_line(code, stderr, "--step", "at most")


def test_binary_ramp_table(cli, tmp_path):
    path = tmp_path / "table.csv"
    path.write_bytes(bytes(range(128, 256)) * 8)
    code, _, stderr = cli("ramp", "--profile", "table", "--table", path)
    assert_one_line(code, stderr, "table.csv", "not a UTF-8 text file")


@pytest.mark.parametrize("kind", ["empty folder", "netcdf file", "toml file"])
def test_plot_study_on_something_else(cli, tmp_path, kind):
    if kind == "empty folder":
        target = tmp_path / "empty.zarr"
        target.mkdir()
        needle = "not a study store"
    else:
        target = tmp_path / ("x.nc" if kind == "netcdf file" else "x.toml")
        target.write_bytes(b"\x89HDF\r\n\x1a\n" if kind == "netcdf file" else b"[speed]\n")
        needle = "is a file"
    code, _, stderr = cli("plot-study", target)
    assert_one_line(code, stderr, str(target.name), needle)


# --- study files -------------------------------------------------------------------------------

SPEED = "[speed]\nstart = 0.6\nstop = 1.0\nstep = 0.2\n"
AXIS = '[[axis]]\nname = "contact.friction"\nvalues = [0.1, 0.2]\n'
SAMPLED = "[sampling]\nsamples = 4\n"
UNIFORM = '[[sampling.parameter]]\nname = "contact.friction"\nlow = 0.1\nhigh = 0.2\n'

STUDIES = {
    "tiny step": ("[speed]\nstart = 0.6\nstop = 1.0\nstep = 1e-300\n" + AXIS, ("speed.step 1e-300", "at most")),
    "axis twice": (SPEED + AXIS + AXIS, ("'contact.friction'", "two [[axis]] tables")),
    "huge lognormal mean": (
        SPEED
        + SAMPLED
        + '[[sampling.parameter]]\nname = "contact.friction"\ndistribution = "lognormal"\nmean = 1000\nsigma = 1\n',
        ("lognormal mean = 1000.0", "[-700, 700]"),
    ),
    "no sampled parameter": (SPEED + SAMPLED + "parameter = []\n", ("sampling.parameter",)),
    "negative seed": (SPEED + "[sampling]\nsamples = 4\nseed = -4\n" + UNIFORM, ("sampling.seed = -4", "0")),
}


@pytest.mark.parametrize("text, needles", STUDIES.values(), ids=STUDIES.keys())
def test_bad_study_is_one_line(cli, tmp_path, text, needles):
    path = tmp_path / "study.toml"
    path.write_text(text)
    code, _, stderr = cli("study", path, "--scheduler", "serial", "--out", tmp_path / "s.zarr")
    assert_one_line(code, stderr, "study.toml", *needles)


def test_scheduler_that_is_no_address(cli, tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(SPEED + AXIS)
    code, _, stderr = cli("study", path, "--scheduler", "foo", "--out", tmp_path / "s.zarr")
    assert_one_line(code, stderr, "--scheduler = 'foo'", "tcp://HOST:8786")


def test_unreachable_scheduler_is_reported_soon(tmp_path):
    """A closed port is one line before any progress display, at once (the port is tried before the run)."""
    path = tmp_path / "study.toml"
    path.write_text(SPEED + AXIS)
    begin = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "rubdyn", "study", str(path), "--scheduler", "tcp://127.0.0.1:1", "--out", "s.zarr"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    elapsed = time.monotonic() - begin
    assert len(proc.stderr.splitlines()) == 1, proc.stderr
    assert_one_line(proc.returncode, proc.stderr, "could not reach the Dask scheduler at 'tcp://127.0.0.1:1'")
    assert elapsed < 25, elapsed


# --- the Python API ----------------------------------------------------------------------------


def test_config_constructor_and_replace_raise_config_error():
    with pytest.raises(rubdyn.ConfigError, match=r"stator\.mass_ratio = -1"):
        rubdyn.Config(stator={"mass_ratio": -1.0})
    with pytest.raises(ValueError, match="formulation"):
        rubdyn.Config().replace(formulation="wingy")
    cfg = rubdyn.Config(formulation="paper")
    with pytest.raises(Exception, match="frozen"):
        cfg.formulation = "coupled"
    assert cfg.replace(formulation="rotor-stator").formulation == "rotor-stator"


def test_ramp_profile_accepts_lists_of_lists():
    from_lists = rubdyn.ramp_profile(kind="table", table=[[0, 1], [10, 2]])
    assert from_lists.table == ((0.0, 1.0), (10.0, 2.0))
    assert from_lists.length == 10.0


def test_config_from_dataset_with_bad_toml():
    import xarray as xr

    ds = xr.Dataset(attrs={"config_toml": "formulation = "})
    with pytest.raises(rubdyn.ConfigError, match="invalid TOML"):
        rubdyn.config_from_dataset(ds)


def test_api_takes_a_dict_or_names_the_type():
    from_dict = rubdyn.modes({"formulation": "rotor-stator"})
    from_config = rubdyn.modes(rubdyn.Config(formulation="rotor-stator"))
    assert np.array_equal(from_dict.natural_frequency.values, from_config.natural_frequency.values)
    with pytest.raises(rubdyn.ConfigError, match="NoneType"):
        rubdyn.modes(None)
    with pytest.raises(rubdyn.ConfigError, match="stator.mass_ratio"):
        rubdyn.simulate({"stator": {"mass_ratio": 0.0}}, 1.0)


def test_sweep_over_no_speeds():
    with pytest.raises(rubdyn.ConfigError, match="speeds is empty"):
        rubdyn.sweep(rubdyn.Config(), speeds=[])


def test_library_errors_name_arguments_not_flags():
    from rubdyn.analysis.sweep import speed_grid

    for call, argument in (
        (lambda: speed_grid(1.0, 0.5, 0.1), "stop"),
        (lambda: speed_grid(0.5, 1.0, 1e-300), "step"),
        (lambda: rubdyn.sweep(rubdyn.Config(), 0.5, 1.0, 0.1, workers=0), "workers"),
        (lambda: rubdyn.sweep(rubdyn.Config(), 0.5, 1.0, 0.1, direction="sideways"), "direction"),
        (lambda: rubdyn.continuation(rubdyn.Config(), 0.5, 1.0, harmonics=0), "harmonics"),
        (lambda: rubdyn.continuation(rubdyn.Config(), 0.5, 1.0, ds_max=-1.0), "ds_max"),
    ):
        with pytest.raises(rubdyn.ConfigError) as info:
            call()
        assert str(info.value).startswith(argument) and "--" not in str(info.value), str(info.value)
