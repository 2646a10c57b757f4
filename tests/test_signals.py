"""Finished work is never lost: Ctrl-C (SIGINT) and SIGTERM, as a user's process boundary sees them.

Batch schedulers, ``timeout``, systemd and container runtimes stop a process with SIGTERM; every
command takes it as it takes Ctrl-C. Each long command runs as ``python -m rubdyn ...`` in a
subprocess whose progress bars are live (rich's ``TTY_INTERACTIVE``), and the signal comes once
they show a seeded random share of the work done. Then: exit 130, no temporary file left, what
was written is valid and labelled, and the same command run again gives what an uninterrupted
run gives (bit for bit, over what the interrupted run finished). A signal during the write
itself is sent by the child to itself, from inside the write (`SIGNAL_DURING_WRITE`), so that it
surely lands there. Last, ``study --overwrite`` deletes only a store rubdyn wrote.
"""

from __future__ import annotations

import os
import random
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from conftest import SETTLED_STUDY

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
INTERRUPTED_EXIT = 130
BAD_INPUT_EXIT = 2
#: rich draws its progress bars live (to a pipe) with these: the test reads how far a command got
LIVE_PROGRESS = {"TTY_INTERACTIVE": "1", "TTY_COMPATIBLE": "1", "COLUMNS": "160", "NO_COLOR": "1"}
ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")
PROGRESS = re.compile(r"(\d+)/(\d+)")
BAR = re.compile("[\u2501\u2578\u257a]")  # the characters rich draws a bar with: its label is before them
SIGNALS = [pytest.param(signal.SIGINT, id="SIGINT"), pytest.param(signal.SIGTERM, id="SIGTERM")]
#: SIGTERM in the default run, SIGINT (which tests/test_safety_results.py covers for a sweep) with the slow ones
SIGTERM_FIRST = [pytest.param(signal.SIGINT, id="SIGINT", marks=pytest.mark.slow), SIGNALS[1]]
WAIT_S = 300  # a generous bound on any one wait (a loaded machine, a cold numba cache)
POLL_S = 0.02

# the two-station example, the sweep of the report (coarser): two chains in two threads
SWEEP = ("sweep", EXAMPLES / "two_stations.toml", "--start", "0.3", "--stop", "1.5", "--step", "0.1")
SWEEP_POINTS = 13  # per direction

# the windmilling event with a tight tolerance: an integration of some seconds, long enough to be cut
SLOW_EVENT = (EXAMPLES / "windmilling_event.toml").read_text().replace(
    'torque = "windmilling_torque.csv"', f'torque = "{(EXAMPLES / "windmilling_torque.csv").as_posix()}"'
).replace(
    "duration = 20.0 ", "duration = 60.0\nsamples_per_period = 4 "
) + '\n[solver]\nmethod = "dopri5"\nrtol = 1e-12\natol = 1e-14\n'
EVENT_STEPS = 1000  # the event's progress bar counts to this


class Running:
    """``python -m rubdyn ARGS`` running in a subprocess, its output read as it comes."""

    def __init__(self, cli_process, *args, cwd: Path, own_group: bool = False) -> None:
        self.proc = subprocess.Popen(
            cli_process.command(*args),
            cwd=cwd,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=cli_process.env(LIVE_PROGRESS),
            start_new_session=own_group,  # its own process group, as a terminal or `timeout` has it
        )
        self._chunks: dict[str, list[bytes]] = {"out": [], "err": []}
        self._readers = [
            threading.Thread(target=self._read, args=(pipe, self._chunks[name]), daemon=True)
            for name, pipe in (("out", self.proc.stdout), ("err", self.proc.stderr))
        ]
        for reader in self._readers:
            reader.start()

    @staticmethod
    def _read(pipe, chunks: list[bytes]) -> None:
        while block := pipe.read1(65536):
            chunks.append(block)

    def text(self, name: str = "err") -> str:
        return ANSI.sub("", b"".join(self._chunks[name]).decode(errors="replace"))

    def done(self) -> int:
        """The work done so far, as the live progress bars show it (the sum of their last counts)."""
        last: dict[str, int] = {}
        for line in re.split(r"[\r\n]", self.text()):
            match = PROGRESS.search(line)
            if match:
                last[BAR.split(line[: match.start()])[0].strip()] = int(match.group(1))
        return sum(last.values())

    def wait_until(self, done: int) -> None:
        """Return once the progress shows ``done`` (fail if the command ends first)."""
        deadline = time.monotonic() + WAIT_S
        while self.done() < done:
            assert self.proc.poll() is None, f"ended before {done} were done:\n{self.text()}"
            assert time.monotonic() < deadline, f"no progress to {done} in {WAIT_S} s:\n{self.text()}"
            time.sleep(POLL_S)

    def send(self, sig: int, group: bool = False) -> None:
        if group:
            os.killpg(self.proc.pid, sig)
        else:
            self.proc.send_signal(sig)

    def finish(self) -> subprocess.CompletedProcess:
        self.proc.wait(timeout=WAIT_S)
        for reader in self._readers:
            reader.join(timeout=WAIT_S)
        return subprocess.CompletedProcess(self.proc.args, self.proc.returncode, self.text("out"), self.text())


def moment(*key) -> random.Random:
    """A random source seeded by the test case: a random-ish moment that a rerun of the case repeats."""
    return random.Random("-".join(map(str, key)))


def temporaries(folder: Path) -> list[Path]:
    """Temporary files of rubdyn's atomic writes (``.NAME.XXXXXXXX.tmp``) anywhere under ``folder``."""
    return sorted(folder.rglob(".*.tmp"))


def history_variables(ds: xr.Dataset) -> list[str]:
    return [name for name in ds.data_vars if "time" in ds[name].dims]


# --- sweep: the finished points of both chains ---------------------------------------------------


@pytest.fixture(scope="module")
def full_sweep(cli_process, tmp_path_factory) -> xr.Dataset:
    tmp = tmp_path_factory.mktemp("full_sweep")
    res = cli_process(*SWEEP, "--out", tmp / "full.nc", cwd=tmp)
    assert res.returncode == 0, res.stderr
    return xr.open_dataset(tmp / "full.nc", engine="h5netcdf").load()


@pytest.mark.parametrize("sig", SIGTERM_FIRST)
def test_sweep_stopped_by_a_signal_writes_its_finished_points(cli_process, tmp_path, full_sweep, sig) -> None:
    """Both chains stop at their next finished point and the file holds them, equal to a full run's."""
    out = tmp_path / "sweep.nc"
    run = Running(cli_process, *SWEEP, "--out", out, cwd=tmp_path)
    run.wait_until(moment("sweep", sig).randint(2, SWEEP_POINTS))
    run.send(sig)
    res = run.finish()
    assert res.returncode == INTERRUPTED_EXIT, res.stderr
    assert "interrupted: the file holds the points finished so far" in res.stderr
    assert temporaries(tmp_path) == []
    ds = xr.open_dataset(out, engine="h5netcdf").load()
    assert ds.attrs["interrupted"] == 1
    done = ds.regime.values != "not-run"
    assert 0 < done.sum() < done.size
    for name in ("rotor_max", "contact_fraction", "regime", "status", "station_normal_force_max"):
        np.testing.assert_array_equal(ds[name].values[done], full_sweep[name].values[done], err_msg=name)


# --- event: the history so far, labelled; a finished event whole ----------------------------------


@pytest.fixture(scope="module")
def event_dir(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("event")
    assert "samples_per_period = 4" in SLOW_EVENT and str(EXAMPLES) in SLOW_EVENT  # the example's lines were found
    (tmp / "event.toml").write_text(SLOW_EVENT)
    return tmp


@pytest.fixture(scope="module")
def full_event(cli_process, event_dir) -> xr.Dataset:
    res = cli_process("event", event_dir / "event.toml", "--out", event_dir / "full.nc", cwd=event_dir)
    assert res.returncode == 0, res.stderr
    return xr.open_dataset(event_dir / "full.nc", engine="h5netcdf").load()


@pytest.mark.parametrize("sig", SIGTERM_FIRST)
def test_event_stopped_by_a_signal_writes_the_history_so_far(cli_process, tmp_path, event_dir, full_event, sig):
    """The integration stops at the end of a chunk; the file holds the history up to there, labelled
    interrupted, and it is the start of the uninterrupted event's, bit for bit."""
    out = tmp_path / "event.nc"
    run = Running(cli_process, "event", event_dir / "event.toml", "--out", out, cwd=tmp_path)
    run.wait_until(moment("event", sig).randint(EVENT_STEPS // 20, EVENT_STEPS // 3))
    run.send(sig)
    res = run.finish()
    assert res.returncode == INTERRUPTED_EXIT, res.stderr
    assert temporaries(tmp_path) == []
    assert f"{out} holds the history up to there, labelled interrupted" in res.stderr
    ds = xr.open_dataset(out, engine="h5netcdf").load()
    assert ds.attrs["status"] == "interrupted" and ds.attrs["interrupted"] == 1
    assert ds.attrs["message"].startswith("interrupted at t = ")
    n = ds.sizes["time"]
    assert 1 < n < full_event.sizes["time"]
    for name in history_variables(full_event):
        np.testing.assert_array_equal(ds[name].values, full_event[name].values[:n], err_msg=name)
    assert full_event.attrs["status"] == "ok" and full_event.attrs["interrupted"] == 0


# The child sends ``SIG`` to itself from inside the NetCDF write (after the temporary file exists),
# then runs the command as ``python -m rubdyn ARGS`` does.
SIGNAL_DURING_WRITE = (
    "import os, signal, sys; import rubdyn.io as io; real = io.netcdf_ready\n"
    "def ready(ds):\n"
    "    os.kill(os.getpid(), signal.{sig}); return real(ds)\n"
    "io.netcdf_ready = ready; sys.argv = ['rubdyn', *sys.argv[1:]]\n"
    "from rubdyn.cli import main; main()\n"
)


def signalled_during_write(cli_process, sig: str, *args, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", SIGNAL_DURING_WRITE.format(sig=sig), *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        env=cli_process.env(),
        timeout=WAIT_S,
    )


@pytest.fixture(scope="module")
def example_event(cli_process, tmp_path_factory) -> xr.Dataset:
    """The example event, run to its end by the CLI."""
    tmp = tmp_path_factory.mktemp("example_event")
    res = cli_process("event", EXAMPLES / "windmilling_event.toml", "--out", tmp / "event.nc", cwd=tmp)
    assert res.returncode == 0, res.stderr
    return xr.open_dataset(tmp / "event.nc", engine="h5netcdf").load()


@pytest.mark.parametrize("sig", ["SIGTERM", pytest.param("SIGINT", marks=pytest.mark.slow)])
def test_event_signalled_while_writing_is_written_whole(cli_process, tmp_path, example_event, sig) -> None:
    """A signal once the run is done (here: while its file is written) loses nothing: the whole event is written."""
    out = tmp_path / "event.nc"
    res = signalled_during_write(
        cli_process, sig, "event", EXAMPLES / "windmilling_event.toml", "--out", out, cwd=tmp_path
    )
    assert res.returncode == 0, res.stderr
    assert "interrupted after the run was done: the outputs hold the whole event" in res.stderr
    assert temporaries(tmp_path) == []
    ds = xr.open_dataset(out, engine="h5netcdf").load()
    assert ds.attrs["status"] == "ok" and ds.attrs["interrupted"] == 0
    for name in history_variables(example_event):
        np.testing.assert_array_equal(ds[name].values, example_event[name].values, err_msg=name)


@pytest.mark.parametrize(
    "args",
    [
        pytest.param(("simulate", "--speed", "1.2"), id="simulate"),
        pytest.param(
            ("ramp", "--profile", "linear", "--start", "1.2", "--stop", "1.0", "--rate", "0.02"),
            id="ramp",
            marks=pytest.mark.slow,
        ),
        pytest.param(("campbell", "--stop", "1.0", "--step", "0.25"), id="campbell", marks=pytest.mark.slow),
        pytest.param(("hb", "--start", "1.0", "--stop", "1.1"), id="hb", marks=pytest.mark.slow),
    ],
)
def test_sigterm_while_writing_leaves_no_temporary(cli_process, tmp_path, args) -> None:
    """SIGTERM during the write of a command that keeps no partial result: exit 130, the target not
    written, its temporary removed (the default action of SIGTERM would leave it, tens of MB)."""
    out = tmp_path / "result.nc"
    res = signalled_during_write(cli_process, "SIGTERM", *args, "--out", out, cwd=tmp_path)
    assert res.returncode == INTERRUPTED_EXIT, res.stderr
    assert res.stderr.strip().splitlines()[-1].startswith("interrupted: nothing more is written")
    assert not out.exists()
    assert temporaries(tmp_path) == []


# As SIGNAL_DURING_WRITE, and a second SIGTERM comes while the first one's cleanup removes the temporary.
SECOND_SIGNAL_IN_CLEANUP = (
    "import os, pathlib, signal, sys; import rubdyn.io as io; ready, unlink = io.netcdf_ready, pathlib.Path.unlink\n"
    "def signalled(ds):\n"
    "    os.kill(os.getpid(), signal.SIGTERM); return ready(ds)\n"
    "def cut_short(path, missing_ok=False):\n"
    "    if path.suffix == '.tmp' and not sys.modules.get('second'):\n"
    "        sys.modules['second'] = sys; os.kill(os.getpid(), signal.SIGTERM)\n"
    "    return unlink(path, missing_ok=missing_ok)\n"
    "io.netcdf_ready, pathlib.Path.unlink = signalled, cut_short; sys.argv = ['rubdyn', *sys.argv[1:]]\n"
    "from rubdyn.cli import main; main()\n"
)


def test_a_second_sigterm_during_the_cleanup_still_leaves_no_temporary(cli_process, tmp_path) -> None:
    """The entry point removes, on the way out, a temporary whose removal a second signal cut short."""
    out = tmp_path / "result.nc"
    res = subprocess.run(
        [sys.executable, "-c", SECOND_SIGNAL_IN_CLEANUP, "simulate", "--speed", "1.2", "--out", str(out)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=cli_process.env(),
        timeout=WAIT_S,
    )
    assert res.returncode == INTERRUPTED_EXIT, res.stderr
    assert not out.exists()
    assert temporaries(tmp_path) == []


# --- study: the finished tasks kept, on a local cluster whose workers get the signal too -----------

STUDY = SETTLED_STUDY
STUDY_TASKS = 6
STUDY_VARS = ("rotor_max", "stator_max", "contact_fraction", "regime", "period_multiple", "task_status")


def open_store(path: Path) -> xr.Dataset:
    return xr.open_zarr(path, zarr_format=2).load()


@pytest.mark.slow
@pytest.mark.parametrize("sig", SIGNALS)
def test_study_on_a_cluster_stopped_by_a_signal_resumes_exactly(cli_process, tmp_path, sig) -> None:
    """The signal goes to the whole process group (a terminal's Ctrl-C, ``timeout``, systemd): client,
    scheduler and workers. Exit 130, the finished tasks kept, and the same command ends with the
    store of an uninterrupted run."""
    study = tmp_path / "study.toml"
    study.write_text(STUDY)
    store = tmp_path / "study.zarr"
    args = ("study", study, "--out", store, "--workers", "2")
    run = Running(cli_process, *args, cwd=tmp_path, own_group=True)
    run.wait_until(moment("study", sig).randint(1, STUDY_TASKS // 2))
    run.send(sig, group=True)
    res = run.finish()
    done = int((open_store(store).task_status.values == 1).sum())
    if done < STUDY_TASKS:  # it was still running when the signal came
        assert res.returncode == INTERRUPTED_EXIT, res.stderr
        assert "interrupted: run the same command again to resume" in res.stderr
    again = cli_process(*args[:-2], "--scheduler", "serial", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert f"{done} already done" in again.stdout and f"{STUDY_TASKS - done} run" in again.stdout
    fresh = cli_process("study", study, "--out", tmp_path / "fresh.zarr", "--scheduler", "serial", cwd=tmp_path)
    assert fresh.returncode == 0, fresh.stderr
    resumed, uninterrupted = open_store(store), open_store(tmp_path / "fresh.zarr")
    for name in STUDY_VARS:
        np.testing.assert_array_equal(resumed[name].values, uninterrupted[name].values, err_msg=name)


# --- reproduce: the data of the finished sweeps ----------------------------------------------------


@pytest.mark.slow
def test_reproduce_stopped_by_sigterm_keeps_its_finished_data(cli_process, tmp_path) -> None:
    out = tmp_path / "reproduction"
    run = Running(cli_process, "reproduce", "--quick", "--out", out, cwd=tmp_path)
    run.wait_until(moment("reproduce").randint(5, 40))
    run.send(signal.SIGTERM)
    res = run.finish()
    assert res.returncode == INTERRUPTED_EXIT, res.stderr
    assert "interrupted: wrote the" in res.stderr
    assert temporaries(tmp_path) == []
    assert not (out / "report.md").exists()
    labels = []
    for path in sorted((out / "data").glob("*.nc")):
        ds = xr.open_dataset(path, engine="h5netcdf").load()
        done = ds.regime.values != "not-run"
        assert done.any() and np.all(ds.status.values[done] != ""), path
        labels.append(int(ds.attrs["interrupted"]))
    assert labels and labels.count(1) <= 1  # whole sweeps, and the one the signal stopped, labelled so


# --- study --overwrite: only what rubdyn wrote ------------------------------------------------------

TINY_STUDY = (
    STUDY.replace("stop = 1.6", "stop = 0.8").replace("[0.03, 0.04, 0.05]", "[0.05]").replace("[1.5, 1.75]", "[1.75]")
)


def test_overwrite_leaves_a_folder_that_only_claims_to_be_a_store(cli, tmp_path) -> None:
    """A ``.zattrs`` anyone can write does not make a folder rubdyn's: the user's files in it stay."""
    study = tmp_path / "study.toml"
    study.write_text(TINY_STUDY)
    folder = tmp_path / "results"
    (folder / "data").mkdir(parents=True)
    (folder / ".zattrs").write_text('{"analysis": "parameter study", "rubdyn_version": "0"}')
    (folder / "thesis.tex").write_text("four years")
    (folder / "data" / "runs.csv").write_text("1,2\n")
    res = cli("study", study, "--out", folder, "--scheduler", "serial", "--overwrite")
    assert res.returncode == BAD_INPUT_EXIT, res.stderr
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith(f"error: --out {folder}: holds what is no part of a study store")
    assert "data, thesis.tex" in line
    assert (folder / "thesis.tex").read_text() == "four years" and (folder / "data" / "runs.csv").exists()


@pytest.fixture(scope="module")
def tiny_template(cli, tmp_path_factory) -> Path:
    """A folder with a study file and the store rubdyn wrote for it (copied by `tiny_store`)."""
    tmp = tmp_path_factory.mktemp("tiny")
    (tmp / "study.toml").write_text(TINY_STUDY)
    res = cli("study", tmp / "study.toml", "--out", tmp / "tiny.zarr", "--scheduler", "serial")
    assert res.returncode == 0, res.stderr
    return tmp


@pytest.fixture
def tiny_store(tiny_template, tmp_path) -> tuple[Path, Path]:
    """A study file and a copy of the store rubdyn wrote for it, this test's own."""
    shutil.copytree(tiny_template, tmp_path, dirs_exist_ok=True)
    return tmp_path / "study.toml", tmp_path / "tiny.zarr"


@pytest.mark.parametrize("extra", ["notes.txt", "rotor_max/mine.csv", "rotor_max/0.0.0.0.0"])
def test_overwrite_leaves_a_store_that_holds_anything_else(cli, tiny_store, extra) -> None:
    """A user's file beside the arrays, inside an array's folder, or a chunk of more dims than its array's."""
    study, store = tiny_store
    (store / extra).write_text("mine")
    res = cli("study", study, "--out", store, "--scheduler", "serial", "--overwrite")
    assert res.returncode == BAD_INPUT_EXIT, res.stderr
    assert f"(1 in all: {extra})" in res.stderr.strip().splitlines()[-1]
    assert (store / extra).read_text() == "mine" and (store / ".zmetadata").is_file()


def test_overwrite_replaces_a_store_with_what_zarr_left_when_killed(cli, tiny_store) -> None:
    """The files Zarr was writing when a worker was killed (``NAME.<32 hex>.partial``) are the store's own."""
    study, store = tiny_store
    (store / "rotor_max" / f"0.0.0.{'a' * 32}.partial").write_bytes(b"cut")
    (store / f".zattrs.{'b' * 32}.partial").write_bytes(b"cut")
    res = cli("study", study, "--out", store, "--scheduler", "serial", "--overwrite")
    assert res.returncode == 0, res.stderr
    assert "0 already done" in res.stdout and "1 run" in res.stdout
    assert not list(store.rglob("*.partial"))


def test_overwrite_through_a_symbolic_link_is_refused(cli, tiny_store, tmp_path) -> None:
    study, store = tiny_store
    link = tmp_path / "link.zarr"
    link.symlink_to(store, target_is_directory=True)
    res = cli("study", study, "--out", link, "--scheduler", "serial", "--overwrite")
    assert res.returncode == BAD_INPUT_EXIT, res.stderr
    assert res.stderr.strip().splitlines()[-1] == (
        f"error: --out {link}: is a symbolic link (to {store}); --overwrite deletes a study store only "
        "at its own path: give that path"
    )
    assert (store / ".zmetadata").is_file()
    resumed = cli("study", study, "--out", link, "--scheduler", "serial")  # resuming through it is fine
    assert resumed.returncode == 0 and "1 already done" in resumed.stdout
