"""Parameter studies on a real distributed.LocalCluster: equality with serial, resume, lost workers."""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from conftest import QUICK_STUDY_CONFIG, SETTLED_STUDY
from rubdyn.analysis.study import TASK_INTS, TASK_VARIABLES, load_study, run_study
from rubdyn.errors import ConfigError
from rubdyn.post.regimes import REGIMES

# the fast rotor-stator base every study here shares
BASE = QUICK_STUDY_CONFIG
STUDY = (
    BASE
    + """[speed]
start = 0.6
stop = 1.6
step = 0.2
[[axis]]
name = "contact.friction"
values = [0.05, 0.15]
[[axis]]
name = "contact.clearance"
start = 1.5
stop = 2.5
num = 3
"""
)
#: the characters of a run's output a failure message quotes
TAIL = 2000
VARS = ("rotor_max", "stator_max", "contact_fraction", "regime", "period_multiple", "task_status")


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def open_store(path: Path) -> xr.Dataset:
    return xr.open_zarr(path, zarr_format=2).load()


def assert_same(a: xr.Dataset, b: xr.Dataset) -> None:
    for name in VARS:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    study = load_study(write(tmp, STUDY))
    summary = run_study(study, tmp / "serial.zarr", scheduler="serial")
    assert summary["run"] == 6 and summary["failed"] == 0
    return open_store(tmp / "serial.zarr")


def test_grid_store_layout(serial) -> None:
    assert serial.rotor_max.dims == ("contact_friction", "contact_clearance", "direction", "speed")
    np.testing.assert_allclose(serial.contact_clearance.values, [1.5, 2.0, 2.5])
    assert (serial.task_status.values == 1).all()
    from rubdyn.post.regimes import REGIMES

    whip = serial.regime.values == REGIMES.index("runaway")
    assert np.isfinite(serial.rotor_max.values[~whip]).all() and np.isnan(serial.rotor_max.values[whip]).all()
    assert (serial.regime.values != REGIMES.index("not-run")).all()
    assert serial.attrs["parameters"] == "contact.friction contact.clearance"


def test_local_cluster_equals_serial_and_its_workers_write_it(serial, tmp_path, monkeypatch) -> None:
    """On a cluster of processes the client creates the store and writes no task's chunk: the workers do."""
    from zarr.storage import LocalStore

    import rubdyn.analysis.study.runner as study_module

    written: list[str] = []
    created: list[str] = []
    real_set, real_create = LocalStore.set, study_module._open_or_create

    async def spy(self, key, value):
        written.append(key)
        return await real_set(self, key, value)

    def create_then_watch(*args, **kwargs):
        out = real_create(*args, **kwargs)
        created.extend(written)
        written.clear()
        return out

    monkeypatch.setattr(LocalStore, "set", spy)
    monkeypatch.setattr(study_module, "_open_or_create", create_then_watch)
    study = load_study(write(tmp_path, STUDY))
    summary = run_study(study, tmp_path / "cluster.zarr", workers=2)
    assert summary["run"] == 6
    assert ".zmetadata" in created  # the spy sees this process's writes: the client made the store
    assert written == []  # ... and wrote nothing into it after that
    ds = open_store(tmp_path / "cluster.zarr")
    assert_same(ds, serial)
    np.testing.assert_array_equal(ds.task_message.values, serial.task_message.values)
    assert np.isfinite(ds.task_compute_s.values).all()


def test_interrupted_and_resumed_equals_uninterrupted(serial, tmp_path) -> None:
    study = load_study(write(tmp_path, STUDY))
    first = run_study(study, tmp_path / "resume.zarr", scheduler="serial", stop_after=2)
    assert first["interrupted"] and first["run"] == 2
    partial = open_store(tmp_path / "resume.zarr")
    assert int((partial.task_status.values == 1).sum()) == 2
    second = run_study(study, tmp_path / "resume.zarr", workers=2)
    assert second["skipped"] == 2 and second["run"] == 4
    assert_same(open_store(tmp_path / "resume.zarr"), serial)


def test_killed_worker_loses_and_duplicates_nothing(serial, tmp_path) -> None:
    from distributed import Client, LocalCluster

    study = load_study(write(tmp_path, STUDY))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            pids = client.run(os.getpid)
        killed = []

        def kill_one(done: int, total: int) -> None:
            if not killed:
                victim = sorted(pids)[0]
                os.kill(pids[victim], signal.SIGKILL)  # a crashed worker, mid-study
                killed.append(victim)

        summary = run_study(study, tmp_path / "killed.zarr", scheduler=cluster.scheduler_address, progress=kill_one)
    assert killed
    assert summary["run"] == 6 and summary["failed"] == 0
    assert_same(open_store(tmp_path / "killed.zarr"), serial)


@pytest.fixture(scope="module")
def threads_cluster():
    """A cluster of two worker threads in this process: fast to start, for tests where no process boundary matters."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def test_blocks_of_tasks_equal_serial(serial, threads_cluster, tmp_path) -> None:
    study = load_study(write(tmp_path, STUDY))
    summary = run_study(study, tmp_path / "blocks.zarr", scheduler=threads_cluster, tasks_per_block=4)
    assert summary["run"] == 6 and summary["failed"] == 0  # blocks of 4 and 2
    assert_same(open_store(tmp_path / "blocks.zarr"), serial)
    for bad in (0, 1.5, True):
        with pytest.raises(ConfigError, match="tasks_per_block"):
            run_study(study, tmp_path / "never.zarr", scheduler="serial", tasks_per_block=bad)
    assert not (tmp_path / "never.zarr").exists()


def test_workers_that_cannot_see_the_store_are_refused(threads_cluster, tmp_path) -> None:
    """Workers write their own tasks: a store they cannot open, or that holds another study, stops the run."""
    from distributed import Client

    from rubdyn.analysis.study import _check_workers_see, _open_or_create, study_key, write_task
    from rubdyn.errors import RubdynError

    study = load_study(write(tmp_path, STUDY))
    other = load_study(write(tmp_path, STUDY.replace("0.15]", "0.25]"), "other.toml"))
    store = tmp_path / "s.zarr"
    _open_or_create(study, store, overwrite=False)
    with Client(threads_cluster) as client:
        _check_workers_see(client, str(store), study_key(study))  # every worker sees it: no error
        with pytest.raises(RubdynError, match="2 of 2 Dask workers cannot open.*shares"):
            _check_workers_see(client, str(tmp_path / "elsewhere.zarr"), study_key(study))
        with pytest.raises(RubdynError, match="another study"):
            _check_workers_see(client, str(store), study_key(other))
    before = sorted(p.name for p in (store / "rotor_max").iterdir())
    result = {"task": 0, "status": 1, "message": "", "compute_s": 0.0, "data": {"rotor_max": np.ones((2, 6))}}
    with pytest.raises(RubdynError, match="no longer holds this study"):
        write_task(str(store), study_key(other), (0, 0), result)  # a late writer of a study started afresh
    assert sorted(p.name for p in (store / "rotor_max").iterdir()) == before


# a task's data arrays (the float variables, regime, period multiple), then message, compute time, status
DATA_CHUNKS = len(TASK_VARIABLES) + len(TASK_INTS)


@pytest.mark.parametrize("crash_at", [5, DATA_CHUNKS, DATA_CHUNKS + 2])
def test_a_writer_killed_mid_task_leaves_it_not_done_and_resume_is_exact(serial, tmp_path, monkeypatch, crash_at):
    """The writer dies after ``crash_at`` of a task's chunk writes: the task is not done, and a resume redoes it."""
    from zarr.core.array import AsyncArray

    from rubdyn.errors import RubdynError

    calls = []
    real = AsyncArray.setitem

    async def dying(self, selection, value, **kwargs):
        calls.append(self.path)
        if len(calls) == crash_at + 1:
            raise OSError("killed")  # what a worker dying here would leave behind
        return await real(self, selection, value, **kwargs)

    study = load_study(write(tmp_path, STUDY))
    store = tmp_path / "crash.zarr"
    monkeypatch.setattr(AsyncArray, "setitem", dying)
    with pytest.raises(RubdynError, match="task 0 could not be written"):
        run_study(study, store, scheduler="serial")
    monkeypatch.undo()
    if crash_at == DATA_CHUNKS + 2:
        assert calls[-3:] == ["task_message", "task_compute_s", "task_status"]  # the status comes last
    partial = open_store(store)
    assert (partial.task_status.values == 0).all()  # written last: not done
    if crash_at >= DATA_CHUNKS:
        assert np.isfinite(partial.rotor_max.values[0, 0]).all()  # its data were all written, yet not done
    again = run_study(study, store, scheduler="serial")
    assert again["run"] == 6 and again["skipped"] == 0
    assert_same(open_store(store), serial)


def test_sampled_study_records_rejected_parameter_sets(tmp_path) -> None:
    text = (
        BASE
        + """[speed]
start = 0.8
stop = 1.2
step = 0.2
[sampling]
method = "monte-carlo"
samples = 6
seed = 4
[[sampling.parameter]]
name = "contact.clearance"
distribution = "normal"
mean = 0.2
std = 1.0
"""
    )
    study = load_study(write(tmp_path, text))
    values = study.values[:, 0]
    assert (values <= 0).any() and (values > 0).any()  # the seed gives both kinds
    summary = run_study(study, tmp_path / "s.zarr", scheduler="serial")
    ds = open_store(tmp_path / "s.zarr")
    assert ds.rotor_max.dims == ("sample", "direction", "speed")
    np.testing.assert_allclose(ds.contact_clearance.values, values)
    bad = values <= 0
    assert (ds.task_status.values[bad] == 2).all() and (ds.task_status.values[~bad] == 1).all()
    assert all("contact.clearance" in m for m in ds.task_message.values[bad])
    assert summary["failed"] == int(bad.sum())


def test_lhs_samples_are_stratified(tmp_path) -> None:
    text = (
        STUDY.split("[[axis]]")[0]
        + """
[sampling]
method = "lhs"
samples = 10
seed = 1
[[sampling.parameter]]
name = "contact.friction"
low = 0.0
high = 1.0
"""
    )
    study = load_study(write(tmp_path, text))
    bins = np.floor(study.values[:, 0] * 10).astype(int)
    assert sorted(bins) == list(range(10))


@pytest.mark.parametrize(
    "text, needle",
    [
        (STUDY + "\n[extra]\nx = 1\n", "unknown key 'extra'"),
        (STUDY.replace('name = "contact.friction"', 'name = "contact.frction"'), "contact.frction"),
        (STUDY.replace("values = [0.05, 0.15]", "values = [-0.05, 0.15]"), "contact.friction"),
        (STUDY + '\n[sampling]\n[[sampling.parameter]]\nname = "contact.friction"\nlow = 0\nhigh = 1\n', "not both"),
        (STUDY.replace("start = 1.5\nstop = 2.5\nnum = 3", "start = 1.5"), "start, stop and num"),
        (STUDY.replace("stop = 1.6", "stop = 0.1"), "speed.stop"),
    ],
)
def test_bad_study_files(tmp_path, text: str, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        load_study(write(tmp_path, text))


def test_study_cli_and_plots(cli, tmp_path) -> None:
    path = write(tmp_path, STUDY)
    store, plots = tmp_path / "cli.zarr", tmp_path / "plots"
    res = cli("study", path, "--out", store, "--scheduler", "serial")
    assert res.returncode == 0, res.stderr
    assert "6 run" in res.stdout
    again = cli("study", path, "--out", store, "--scheduler", "serial")
    assert again.returncode == 0 and "6 already done" in again.stdout
    other = write(tmp_path, STUDY.replace("0.15]", "0.25]"), "other.toml")
    clash = cli("study", other, "--out", store, "--scheduler", "serial")
    assert clash.returncode == 2 and "different study" in clash.stderr
    res = cli("plot-study", store, "--out", plots)
    assert res.returncode == 0, res.stderr
    assert (plots / "study_maps_up.png").stat().st_size > 10_000


def differing_tasks(a: xr.Dataset, b: xr.Dataset) -> str:
    """The tasks where two stores differ in `VARS`: their parameters, regimes and task messages in each."""
    dims = a.task_status.dims
    lines = []
    for index in np.ndindex(a.task_status.shape):
        at = dict(zip(dims, index))
        names = [n for n in VARS if not np.array_equal(a[n].isel(at).values, b[n].isel(at).values, equal_nan=True)]
        if not names:
            continue
        where = ", ".join(f"{dim} = {a[dim].values[i]}" for dim, i in at.items())
        lines.append(f"{where}: {', '.join(names)} differ")
        for label, ds in (("resumed", a), ("fresh", b)):
            regimes = [REGIMES[int(r)] for r in ds.regime.isel(at).values.ravel()]
            lines.append(f"{where} {label}: regimes {regimes}; message {str(ds.task_message.isel(at).values)!r}")
    return "\n".join(lines)


#: the regimes of a settled point: at rest, or on a periodic orbit
SETTLED_REGIMES = ("no-contact", "full-annular-rub", "periodic-partial-rub")


def unsettled_points(ds: xr.Dataset, steady_tol: float) -> str:
    """The tasks of a store with a point that did not settle (residual above ``steady_tol`` or another regime)."""
    lines = []
    for index in np.ndindex(ds.task_status.shape):
        at = dict(zip(ds.task_status.dims, index))
        regimes = {REGIMES[int(r)] for r in ds.regime.isel(at).values.ravel()}
        residual = float(np.max(ds.steady_residual.isel(at).values))
        if not regimes <= set(SETTLED_REGIMES) or not residual < steady_tol:
            where = ", ".join(f"{dim} = {ds[dim].values[i]}" for dim, i in at.items())
            lines.append(f"{where}: regimes {sorted(regimes)}, largest steady residual {residual:.3g}")
    return "\n".join(lines)


def test_sigterm_then_same_command_resumes(cli_process, tmp_path) -> None:
    """SIGTERM (a batch scheduler's stop) mid-study, then the same command: the done tasks are skipped, not
    computed again, and the store equals that of a fresh, uninterrupted run of the same command, bit for bit.

    Every point of its tasks settles (checked in the fresh store): on a point that does not, a last-bit
    difference between two runs may grow, and the comparison would say nothing about the resume.
    """
    import time

    path = write(tmp_path, SETTLED_STUDY)
    fresh = cli_process("study", path, "--out", tmp_path / "fresh.zarr", "--scheduler", "serial")
    assert fresh.returncode == 0, fresh.stderr
    uninterrupted = open_store(tmp_path / "fresh.zarr")
    assert (uninterrupted.task_status.values == 1).all()
    unsettled = unsettled_points(uninterrupted, load_study(path).base_config.solver.steady_tol)
    assert not unsettled, f"the study's tasks must all settle:\n{unsettled}"
    store = tmp_path / "term.zarr"
    args = ("study", path, "--out", store, "--scheduler", "serial")
    proc = subprocess.Popen(
        cli_process.command(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=cli_process.env()
    )
    deadline = time.time() + 300
    while time.time() < deadline:
        try:
            if int((xr.open_zarr(store, zarr_format=2, consolidated=True).task_status.values == 1).sum()) >= 1:
                break
        except Exception:  # the store is not created yet
            pass
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=300)
    partial = open_store(store)
    finished = partial.task_status.values == 1
    done = int(finished.sum())
    # what each run said, in every failure message: the moment of the signal is not reproducible
    story = f"SIGTERM with {done} of 6 tasks done: exit {proc.returncode}, stderr:\n{stderr[-TAIL:]}"
    if done < 6:  # it was still running when the signal came
        assert proc.returncode == 130, story
        assert "resume" in stderr, story
    again = cli_process(*args)
    story += f"\nthe same command again: exit {again.returncode}, stdout:\n{again.stdout[-TAIL:]}{again.stderr[-TAIL:]}"
    assert again.returncode == 0, story
    assert f"{done} already done" in again.stdout and f"{6 - done} run" in again.stdout, story
    resumed = open_store(store)
    # a task computed again would have its own compute time: the finished ones kept theirs
    kept = resumed.task_compute_s.values[finished]
    np.testing.assert_array_equal(kept, partial.task_compute_s.values[finished], err_msg=story)
    different = differing_tasks(resumed, uninterrupted)
    assert not different, f"the resumed store differs from a fresh run in:\n{different}\n{story}"


@pytest.mark.slow
def test_sigkill_of_a_cluster_study_then_resume_is_exact(serial, cli_process, tmp_path) -> None:
    """SIGKILL of the whole study (client, scheduler and the workers writing) after its first task: the same
    study resumes, redoes exactly the tasks not done, and ends with the store of an uninterrupted run."""
    import time

    path = write(tmp_path, STUDY)
    store = tmp_path / "killed.zarr"
    proc = subprocess.Popen(
        cli_process.command("study", path, "--out", store, "--workers", "2"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=cli_process.env(),
        start_new_session=True,  # its own process group: the nannies' workers die with it
    )
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        try:
            if int((xr.open_zarr(store, zarr_format=2, consolidated=True).task_status.values == 1).sum()) >= 1:
                break
        except Exception:  # the store is not created yet
            pass
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    done = int((open_store(store).task_status.values == 1).sum())
    again = cli_process("study", path, "--out", store, "--scheduler", "serial")
    assert again.returncode == 0, again.stderr
    assert f"{done} already done" in again.stdout and f"{6 - done} run" in again.stdout
    assert_same(open_store(store), serial)


def test_a_grid_axis_of_names_compares_contact_laws(tmp_path) -> None:
    """A categorical axis (``values = ["paper", "sliding"]``): each task runs its law, as `rubdyn.sweep` would."""
    import rubdyn

    text = STUDY.replace(
        'name = "contact.friction"\nvalues = [0.05, 0.15]',
        'name = "contact.friction_law"\nvalues = ["paper", "sliding"]',
    )
    text = text.replace("[config.solver]", "[config.contact]\nradius = 0.5\n[config.solver]")
    study = load_study(write(tmp_path, text))
    assert [study.config(k).contact.friction_law for k in range(study.n_tasks)] == ["paper"] * 3 + ["sliding"] * 3
    run_study(study, tmp_path / "laws.zarr", scheduler="serial")
    ds = open_store(tmp_path / "laws.zarr")
    assert list(ds.contact_friction_law.values) == ["paper", "sliding"]
    assert np.all(ds.task_status.values == 1)
    direct = rubdyn.sweep(study.config(4), speeds=study.speeds, direction="up")
    got = ds.rotor_max.sel(contact_friction_law="sliding").isel(contact_clearance=1).sel(direction="up").values
    np.testing.assert_array_equal(got, direct.rotor_max.sel(direction="up").values)
    assert not np.array_equal(
        got, ds.rotor_max.sel(contact_friction_law="paper").isel(contact_clearance=1).sel(direction="up").values
    )
    from rubdyn.plots.study import study_maps_figure

    study_maps_figure(ds, "up").savefig(tmp_path / "laws.png")
    bad = text.replace('values = ["paper", "sliding"]', 'values = ["paper", "coulomb"]')
    with pytest.raises(ConfigError, match="contact.friction_law"):
        load_study(write(tmp_path, bad, "bad.toml"))
