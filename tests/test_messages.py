"""Messages say the truth and nothing else: user text printed as it is, no file content echoed, one line per
bad input file, errors before any progress display, numbers never cut, and modes/campbell as csv and json.

Where the process boundary matters (a pipe on stdout, a FIFO that could block
the read, the number of lines on stderr, library warnings) the command runs in
a fresh process; elsewhere in this one (`cli`).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import shutil
from pathlib import Path

import pytest

from conftest import QUICK_STUDY_CONFIG

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: a number printed with this many digits or more in a row is one nobody can read
UNREADABLE_DIGITS = 20
#: the bound on a command that must answer at once (a FIFO read would block it for ever)
PROMPT_TIMEOUT_S = 120
#: a dimensional rotor of 1e6 kg on 1e-3 N/m: omega_r = sqrt(k/m) rad/s, frequencies of order 1e-6 Hz
ROTOR_MASS, ROTOR_STIFFNESS = 1e6, 1e-3
SLOW_ROTOR = (
    f'formulation = "rotor-stator"\n[dimensional]\nrotor_mass = {ROTOR_MASS}\nrotor_stiffness = {ROTOR_STIFFNESS}\n'
)
#: the Table 1 rotor damping ratio: the rotor's damped frequency is sqrt(1 - zeta^2) omega_r
ROTOR_ZETA = 0.05
RAMP = ("ramp", "--start", "2", "--stop", "1.9", "--rate", "0.01")


def one_line(result, *needles: str) -> str:
    """The single ``error: ...`` line of a bad-input run (exit 2), checked to hold every needle."""
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr and "internal error" not in result.stderr, result.stderr
    lines = result.stderr.splitlines()  # not stripped: an empty line left by a progress display counts
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


# --- user text prints as it is ---------------------------------------------------------------


def test_a_path_with_emoji_codes_and_markup_prints_as_it_is(cli, tmp_path):
    name = "odd:x:[red]name[/red].toml"
    line = one_line(cli("modes", name, cwd=tmp_path), "config file not found")
    assert line == f"error: {name}: config file not found"


def test_progress_descriptions_print_as_they_are(capsys):
    from rubdyn.cli.common import progress_bar

    with progress_bar() as progress:
        progress.add_task("table [bold]r:x:.csv[/bold]", total=1, rate="")
    err = capsys.readouterr().err
    assert "table [bold]r:x:.csv[/bold]" in err, err


def test_bad_input_inside_a_progress_display_leaves_one_line(capsys):
    from rubdyn.cli.common import progress_bar
    from rubdyn.errors import ConfigError

    with pytest.raises(ConfigError), progress_bar() as progress:
        progress.add_task("ramp", total=10, rate="")
        raise ConfigError("found late")
    assert capsys.readouterr().err == ""  # not even an empty line


# --- no file content in a message --------------------------------------------------------------


@pytest.fixture
def private_file(tmp_path):
    """A link ``table.csv`` to a file that is not a table and holds a secret on its second line."""
    secret = tmp_path / "private"
    secret.write_text("speed, torque\ndaemon:x:1:1:TOPSECRET:/usr/sbin:/bin/sh\n")
    (tmp_path / "table.csv").symlink_to(secret)
    return tmp_path / "table.csv"


def test_torque_table_error_names_the_line_not_its_content(cli, private_file, tmp_path):
    event = EXAMPLES / "windmilling_event.toml"
    line = one_line(cli("event", event, "--torque", private_file, cwd=tmp_path), "table.csv:2", "not a number")
    assert "TOPSECRET" not in line and "daemon" not in line and "❌" not in line


def test_ramp_table_error_names_the_line_not_its_content(cli, private_file, tmp_path):
    line = one_line(cli("ramp", "--profile", "table", "--table", private_file, cwd=tmp_path), "table.csv:2")
    assert "TOPSECRET" not in line and "daemon" not in line


def test_ross_load_error_does_not_quote_the_file(cli, tmp_path):
    from rubdyn.config.ross_file import import_ross
    from rubdyn.errors import ConfigError

    try:
        import_ross()
    except ConfigError:
        pytest.skip("ROSS is not installed")
    shutil.copytree(EXAMPLES / "engine", tmp_path / "engine")
    (tmp_path / "engine" / "fan_rotor.toml").write_text('[parameters]\nhunter2 = "TOPSECRET"\n')
    line = one_line(cli("modes", tmp_path / "engine" / "engine.toml", cwd=tmp_path), "fan_rotor.toml", "ROSS")
    assert "hunter2" not in line and "TOPSECRET" not in line


# --- input files that are no regular file: one true line, at once -----------------------------


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe.toml"
    os.mkfifo(path)
    return path


def _inputs(tmp_path: Path, name: str) -> dict[str, tuple]:
    """Every command line that reads a user's file, with that file replaced by ``name``."""
    event = EXAMPLES / "windmilling_event.toml"
    engine = tmp_path / "engine"
    if not engine.exists():
        shutil.copytree(EXAMPLES / "engine", engine)
    ross = engine / f"engine_{Path(name).name}.toml"
    ross.write_text((engine / "engine.toml").read_text().replace('"fan_rotor.toml"', json.dumps(str(name))))
    return {
        "config": ("modes", name),
        "torque table": ("event", event, "--torque", name),
        "study": ("study", name, "--scheduler", "serial"),
        "ROSS rotor": ("modes", ross),
        "sweep NetCDF": ("hb", "--overlay", name, "--max-points", "2"),
    }


@pytest.mark.parametrize("what", ["config", "torque table", "study", "ROSS rotor", "sweep NetCDF"])
def test_a_fifo_as_input_is_refused_without_waiting(cli_process, tmp_path, fifo, what):
    args = _inputs(tmp_path, str(fifo))[what]
    result = cli_process(*args, cwd=tmp_path, timeout=PROMPT_TIMEOUT_S)
    one_line(result, str(fifo), "is a named pipe (FIFO), not a regular file", f"give a {what} file")


@pytest.mark.parametrize("device", ["/dev/null", "/dev/zero"])
@pytest.mark.parametrize("what", ["config", "torque table", "study", "ROSS rotor"])
def test_a_device_as_input_is_refused(cli, tmp_path, device, what):
    if what == "ROSS rotor":
        pytest.importorskip("ross", reason="ROSS is not installed")
    args = _inputs(tmp_path, device)[what]
    one_line(cli(*args, cwd=tmp_path), device, "is a character device, not a regular file", f"give a {what} file")


def test_empty_torque_key_is_called_empty_not_a_directory(cli, tmp_path):
    config = tmp_path / "event.toml"
    config.write_text('formulation = "coupled"\n[event]\ninertia = 1.0\nrelease_speed = 1.0\ntorque = ""\n')
    line = one_line(cli("event", config, cwd=tmp_path), "event.torque is empty")
    assert "directory" not in line


def test_empty_torque_table_is_called_empty(cli, tmp_path):
    (tmp_path / "empty.csv").write_text("")
    one_line(
        cli("event", EXAMPLES / "windmilling_event.toml", "--torque", "empty.csv", cwd=tmp_path),
        "empty.csv: the torque table file is empty",
    )


def test_a_huge_input_file_is_refused_before_reading(cli, tmp_path):
    size = 256 * 2**20 + 1  # one byte more than the documented 256 MiB
    path = tmp_path / "huge.toml"
    with path.open("wb") as fh:  # sparse: no disk used
        fh.truncate(size)
    one_line(cli("modes", path, cwd=tmp_path), "huge.toml", f"holds {size} bytes", "at most 256 MiB")


def test_crlf_config_reads_as_before(cli, tmp_path):
    path = tmp_path / "crlf.toml"
    path.write_bytes(b'formulation = "rotor-stator"\r\n[contact]\r\nfriction = 0.2\r\n')
    from rubdyn.config.schema import load_config

    assert load_config(path).contact.friction == 0.2


# --- bad input before any progress display -----------------------------------------------------


@pytest.mark.parametrize(
    "extra, needles",
    [
        (("--dt", "1e-300"), ("needs 1e+301 samples at dt = 1e-300", "at most 50000000")),
        (("--rate", "1e-300"), ("needs 1.02e+300 samples", "at most 50000000")),
        (("--window", "0"), ("--window must be a positive duration",)),
        (("--window", "1e308", "--dt", "1e-3"), ("--window (1e+308 time units) is longer than the record",)),
    ],
    ids=["tiny dt", "tiny rate", "zero window", "huge window"],
)
def test_ramp_bad_sampling_is_one_line_before_the_run(cli_process, tmp_path, extra, needles):
    args = list(RAMP)
    if "--rate" in extra:
        args[args.index("--rate") : args.index("--rate") + 2] = []
    line = one_line(cli_process(*args, *extra, cwd=tmp_path, timeout=PROMPT_TIMEOUT_S), *needles)
    assert not re.search(rf"\d{{{UNREADABLE_DIGITS}}}", line), line


STUDY = (
    QUICK_STUDY_CONFIG
    + """[speed]
start = 0.6
stop = 0.8
step = 0.2
[[axis]]
name = "contact.friction"
values = [0.1]
"""
)


def test_a_store_of_another_study_is_one_line(cli_process, tmp_path):
    from rubdyn.analysis.study import _open_or_create, load_study

    (tmp_path / "other.toml").write_text(STUDY.replace("[0.1]", "[0.3]"))
    _open_or_create(load_study(tmp_path / "other.toml"), tmp_path / "s.zarr", False)  # the store, no task run
    (tmp_path / "study.toml").write_text(STUDY)
    result = cli_process("study", "study.toml", "--scheduler", "serial", "--out", "s.zarr", cwd=tmp_path)
    one_line(result, "s.zarr holds a different study")


def test_a_store_without_consolidated_metadata_resumes_without_warnings(cli_process, tmp_path):
    import numpy as np
    import xarray as xr

    from rubdyn.analysis.study import load_study, run_study

    (tmp_path / "study.toml").write_text(STUDY)
    store = tmp_path / "s.zarr"
    run_study(load_study(tmp_path / "study.toml"), store, scheduler="serial")
    before = xr.open_zarr(store, zarr_format=2).load()
    (store / ".zmetadata").unlink()
    result = cli_process("study", "study.toml", "--scheduler", "serial", "--out", "s.zarr", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "1 already done" in result.stdout, result.stdout
    assert "Warning" not in result.stderr and "consolidated" not in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr  # the progress line
    after = xr.open_zarr(store, zarr_format=2, consolidated=False).load()
    np.testing.assert_array_equal(before.rotor_max.values, after.rotor_max.values)


@pytest.mark.parametrize("step, needle", [("1e-300", "gives 1.95e+300 speeds"), ("5e-324", "more than 1e308 speeds")])
def test_campbell_tiny_step_is_one_short_line(cli, step, needle):
    line = one_line(cli("campbell", "--step", step), needle, "at most 20001")
    assert not re.search(rf"\d{{{UNREADABLE_DIGITS}}}", line), line


def test_hb_step_and_phase_limits_are_one_line(cli):
    one_line(cli("hb", "--ds-max", "1e-300"), "--ds-max must be >= 1e-06", "got 1e-300")
    one_line(cli("hb", "--samples", "100000000"), "--samples must be at most 65536")


# --- numbers never cut; modes and campbell for programs ----------------------------------------


def _slow_rotor_hz(w: float) -> float:
    """A normalised frequency of the slow rotor in Hz: w omega_r / (2 pi), omega_r = sqrt(k/m)."""
    return w * math.sqrt(ROTOR_STIFFNESS / ROTOR_MASS) / (2.0 * math.pi)


@pytest.fixture
def slow_rotor(tmp_path):
    path = tmp_path / "slow.toml"
    path.write_text(SLOW_ROTOR)
    return path


def test_modes_through_a_pipe_keeps_every_digit(cli_process, slow_rotor, tmp_path):
    result = cli_process("modes", slow_rotor, cwd=tmp_path, env={"COLUMNS": "40"})
    assert result.returncode == 0, result.stderr
    assert "…" not in result.stdout and "..." not in result.stdout, result.stdout
    rotor = next(line for line in result.stdout.splitlines() if "rotor_x" in line)
    hz = _slow_rotor_hz(1.0)
    assert f"{hz:.5g}" in rotor and f"{hz * 60.0:.5g}" in rotor, rotor  # 5.0329e-06 Hz, 0.00030198 rpm


def test_modes_on_a_narrow_terminal_folds_numbers(cli_process, slow_rotor, tmp_path):
    result = cli_process("modes", slow_rotor, cwd=tmp_path, env={"COLUMNS": "40", "FORCE_COLOR": "1"})
    assert result.returncode == 0, result.stderr
    text = re.sub(r"\x1b\[[0-9;]*m", "", result.stdout)
    assert "…" not in text, text
    assert max(map(len, text.splitlines())) <= 40


def test_modes_csv_and_json_give_every_number_in_full(cli_process, slow_rotor, tmp_path):
    as_csv = cli_process("modes", slow_rotor, "--format", "csv", cwd=tmp_path, env={"COLUMNS": "40"})
    as_json = cli_process("modes", slow_rotor, "--format", "json", cwd=tmp_path, env={"COLUMNS": "40"})
    assert as_csv.returncode == 0 and as_json.returncode == 0, as_csv.stderr + as_json.stderr
    rows = list(csv.DictReader(io.StringIO(as_csv.stdout)))
    records = json.loads(as_json.stdout)
    assert len(rows) == len(records) >= 2
    rotor = next(r for r in records if r["dominant_dofs"] == ["rotor_x"])
    assert rotor["natural_frequency"] == pytest.approx(1.0, rel=1e-12)
    assert rotor["natural_frequency_hz"] == pytest.approx(_slow_rotor_hz(1.0), rel=1e-12)
    assert rotor["speed_rpm"] == pytest.approx(60.0 * _slow_rotor_hz(1.0), rel=1e-12)
    assert rotor["damping_ratio"] == pytest.approx(ROTOR_ZETA, rel=1e-12)
    for row, record in zip(rows, records):
        assert float(row["natural_frequency_hz"]) == record["natural_frequency_hz"]  # full precision both
        assert row["dominant_dofs"].split() == record["dominant_dofs"]


def test_modes_csv_keeps_notes_off_stdout(cli, tmp_path):
    result = cli("modes", EXAMPLES / "paper.toml", "--format", "csv", "--out", "m.nc", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    header, *rows = list(csv.reader(io.StringIO(result.stdout)))
    assert header[:3] == ["natural_frequency", "damped_frequency", "damping_ratio"]
    assert rows and all(len(row) == len(header) for row in rows)
    assert "paper formulation" in result.stderr and "wrote m.nc" in result.stderr


def test_campbell_csv_and_json_give_the_critical_speeds(cli, slow_rotor, tmp_path):
    as_csv = cli("campbell", slow_rotor, "--format", "csv", cwd=tmp_path)
    as_json = cli("campbell", slow_rotor, "--format", "json", cwd=tmp_path)
    assert as_csv.returncode == 0 and as_json.returncode == 0, as_csv.stderr + as_json.stderr
    records = json.loads(as_json.stdout)
    rows = list(csv.DictReader(io.StringIO(as_csv.stdout)))
    assert [float(r["speed_rpm"]) for r in rows] == [r["speed_rpm"] for r in records]
    # the isotropic rotor without gyroscopic terms: its damped frequency sqrt(1 - zeta^2) meets 1x there
    crossing = 60.0 * _slow_rotor_hz(math.sqrt(1.0 - ROTOR_ZETA**2))  # rpm
    rotor = min(records, key=lambda r: abs(r["speed_rpm"] - crossing))
    assert rotor["speed_rpm"] == pytest.approx(crossing, rel=1e-6)
    assert rotor["frequency_hz"] == pytest.approx(rotor["speed_rpm"] / 60.0, rel=1e-12)
    assert rotor["damping_ratio"] == pytest.approx(ROTOR_ZETA, rel=1e-9)
    assert set(records[0]) == {"speed_rpm", "frequency_hz", "mode", "whirl", "damping_ratio", "log_decrement"}


def test_format_is_documented_in_help(cli):
    for command in ("modes", "campbell"):
        text = " ".join(cli(command, "--help").stdout.split())
        assert "--format" in text and "csv" in text and "json" in text, text
