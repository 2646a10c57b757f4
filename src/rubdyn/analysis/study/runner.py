"""The runner of a parameter study: its tasks on Dask (a local cluster or a scheduler) or serially (docs/theory.md §13).

The client creates or checks the store, sends the tasks not done and records
the status each worker returns; the workers compute (`rubdyn.analysis.study.tasks.StudyTask.run`)
and write their own tasks (`rubdyn.analysis.study.store.write_task`). Ctrl-C or
SIGTERM (a ``KeyboardInterrupt``) ends the run with the tasks written so far:
the same call again resumes it.
"""

from __future__ import annotations

import json
import time as _time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from rubdyn.analysis.study.spec import Study
from rubdyn.analysis.study.store import DONE, FAILED, NOT_DONE, ZARR_FORMAT, _open_or_create, study_key, write_task
from rubdyn.analysis.study.tasks import StudyTask
from rubdyn.analysis.sweep import check_workers
from rubdyn.config.checks import check_callable, check_flag, check_instance, check_path
from rubdyn.config.schema import Config
from rubdyn.errors import ConfigError, RubdynError, shown

SCHEDULER_CONNECT_TIMEOUT_S = 10  # a scheduler that does not answer within this is reported as unreachable
RETRIES = 2  # a Dask task whose worker died is sent again this many times


def compute_task(task: StudyTask, config_json: str, number: int) -> dict[str, Any]:
    """One parameter set (task ``number``, its config as JSON) computed: its status, message, time and data.

    Runs on a worker, which needs only rubdyn installed: the config travels as JSON.
    """
    start = _time.perf_counter()
    try:
        data = task.run(Config.model_validate(json.loads(config_json)))
    except Exception as exc:  # recorded for this task; the study goes on
        message = f"{type(exc).__name__}: {exc}"
        return {"task": number, "status": FAILED, "message": message, "compute_s": _time.perf_counter() - start}
    return {"task": number, "status": DONE, "message": "", "data": data, "compute_s": _time.perf_counter() - start}


def run_block(store: str, key: str, task: StudyTask, items: list[tuple]) -> list[dict]:
    """Compute and write a block of tasks ``(task number, index, config JSON)``, one after the other, on a worker.

    Each task is written (`write_task`) as soon as it is computed, so a block
    cut short keeps the tasks it finished. Returns each task's status, message
    and compute time, without the data: the client only records them.
    """
    out = []
    for number, index, config_json in items:
        result = compute_task(task, config_json, number)
        write_task(store, key, index, result)
        out.append({k: result[k] for k in ("task", "status", "message", "compute_s")})
    return out


def _payloads(study: Study, tasks: list[int]):
    """``(task, config JSON)`` per task, or a failed result for a parameter set the config rejects."""
    for task in tasks:
        try:
            yield task, json.dumps(study.config(task).to_dict()), None
        except ConfigError as exc:
            yield task, None, {"task": task, "status": FAILED, "message": str(exc), "compute_s": 0.0}


def _check_workers_see(client, store: str, key: str) -> None:
    """A RubdynError unless every worker of ``client`` opens the store and finds this study in it."""

    def sees(store: str, key: str) -> str:
        import hashlib

        import zarr

        try:
            group = zarr.open_group(store, mode="r", zarr_format=ZARR_FORMAT, use_consolidated=True)
            found = hashlib.sha256(str(group.attrs.get("study", "")).encode()).hexdigest()
        except Exception as exc:  # noqa: BLE001 - reported below
            return f"{type(exc).__name__}: {exc}"
        return "" if found == key else "it holds another study"

    answers = client.run(sees, store, key)
    blind = {worker: why for worker, why in answers.items() if why}
    if blind:
        worker, why = next(iter(sorted(blind.items())))
        raise RubdynError(
            f"{len(blind)} of {len(answers)} Dask workers cannot open the study store {store} "
            f"(e.g. {worker}: {why}); the workers write their tasks into it, so --out must be on a "
            "file system every worker shares, at the same path"
        )


def _check_address(scheduler: str) -> None:
    """A ConfigError unless ``scheduler`` looks like a Dask scheduler address (``tcp://HOST:PORT``)."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port

    allowed = "'serial', or a Dask scheduler address such as tcp://HOST:8786"
    if not isinstance(scheduler, str) or not scheduler:
        raise ConfigError(f"scheduler must be {allowed}, got {shown(scheduler)}", "scheduler")
    try:
        protocol, location = parse_address(scheduler)
        if protocol in ("tcp", "tls"):
            parse_host_port(location)
    except (ValueError, TypeError) as exc:
        raise ConfigError(
            f"scheduler = {shown(scheduler)} is not an address ({exc}); use {allowed}", "scheduler"
        ) from None


def check_run_options(scheduler: str | None, workers: int | None) -> int:
    """Check the ``scheduler`` and ``workers`` arguments of `run_study`; the number of local workers."""
    import numba

    if scheduler not in (None, "serial"):
        _check_address(scheduler)
    return check_workers(workers, numba.config.NUMBA_NUM_THREADS)


def _unreachable(scheduler: str, exc: BaseException) -> RubdynError:
    return RubdynError(
        f"could not reach the Dask scheduler at {shown(scheduler)} within {SCHEDULER_CONNECT_TIMEOUT_S} s "
        f"({type(exc).__name__}); start it (dask scheduler), or leave the scheduler out for a local cluster"
    )


def check_scheduler(scheduler: str | None) -> None:
    """A RubdynError, before any work, if nothing accepts a connection at a ``tcp://`` or ``tls://`` scheduler address.

    Only the port is tried (`run_study` connects the client itself); the CLI
    asks before its progress display. Other protocols are left to the client.
    """
    if scheduler in (None, "serial"):
        return
    _check_address(scheduler)
    import socket

    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port

    protocol, location = parse_address(scheduler)
    if protocol not in ("tcp", "tls"):
        return
    host, port = parse_host_port(location)
    try:
        socket.create_connection((host, port), timeout=SCHEDULER_CONNECT_TIMEOUT_S).close()
    except OSError as exc:  # refused, unreachable, unknown host, timed out
        raise _unreachable(scheduler, exc) from None


def _connect(client_class, scheduler: str):
    """A client of the scheduler at ``scheduler``, or a RubdynError saying it could not be reached."""
    try:
        return client_class(scheduler, timeout=SCHEDULER_CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise _unreachable(scheduler, exc) from None


class _Progress:
    """What the client records of one run: the counts, the progress calls and when to stop."""

    def __init__(self, study: Study, store: str, key: str, todo: int, progress, stop_after: int | None):
        self.study, self.store, self.key = study, store, key
        self.progress, self.stop_after = progress, stop_after
        self.done0 = study.n_tasks - todo
        self.finished = 0
        self.summary: dict[str, Any] = {
            "tasks": study.n_tasks,
            "skipped": self.done0,
            "repaired": 0,
            "run": 0,
            "failed": 0,
            "compute_s": 0.0,
            "interrupted": False,
        }

    def index(self, task: int) -> tuple[int, ...]:
        return tuple(int(i) for i in self.study.index(task).values())

    def handle(self, results: list[dict]) -> bool:
        """Record finished tasks (already written); whether to stop."""
        for result in results:
            self.finished += 1
            self.summary["run"] += 1
            self.summary["compute_s"] += result["compute_s"]
            self.summary["failed"] += int(result["status"] == FAILED)
            if self.progress is not None:
                self.progress(self.done0 + self.finished, self.study.n_tasks)
            if self.stop_after is not None and self.finished >= self.stop_after:
                return True
        return False

    def rejected(self, result: dict) -> bool:
        """A parameter set the config rejects never reaches a worker: its status is written here."""
        write_task(self.store, self.key, self.index(result["task"]), result)
        return self.handle([result])


def _run_serial(run: _Progress, todo: list[int]) -> bool:
    """The tasks one after the other in this process; whether the run stopped early."""
    for number, cfg_json, failed in _payloads(run.study, todo):
        if failed is not None:
            stop = run.rejected(failed)
        else:
            stop = run.handle(run_block(run.store, run.key, run.study.task, [(number, run.index(number), cfg_json)]))
        if stop:
            return True
    return False


def _run_on_cluster(run: _Progress, todo: list[int], scheduler: str | None, workers: int, per_block: int) -> bool:
    """The tasks on a new ``LocalCluster`` (``scheduler`` None) or a running scheduler; whether it stopped early."""
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = _connect(Client, scheduler)
    try:
        _check_workers_see(client, run.store, run.key)
        stop = False
        items = []
        for number, cfg_json, failed in _payloads(run.study, todo):
            if failed is not None:
                stop = stop or run.rejected(failed)
            else:
                items.append((number, run.index(number), cfg_json))
        blocks = [items[k : k + per_block] for k in range(0, len(items), per_block)]
        n = len(blocks)
        task = run.study.task
        futures = client.map(run_block, [run.store] * n, [run.key] * n, [task] * n, blocks, pure=False, retries=RETRIES)
        # results gathered on the client's event loop, a batch at a time: no round trip per task
        for batch in as_completed(futures, with_results=True).batches():
            for _, results in batch:
                stop = stop or run.handle(results)
            if stop:
                break
        if stop:
            client.cancel(futures)
        return stop
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_study(
    study: Study,
    store: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    overwrite: bool = False,
    progress: Callable[[int, int], None] | None = None,
    stop_after: int | None = None,
    tasks_per_block: int = 1,
) -> dict[str, Any]:
    """Run the tasks not yet done; each is written into ``store`` by the worker that computed it.

    ``scheduler``: ``None`` starts a ``LocalCluster`` of ``workers`` processes
    (default: every core), ``"serial"`` runs in this process, anything else is
    the address of a running Dask scheduler whose workers all see ``store`` at
    the same path (checked before any task is sent). The client writes no task
    data: it creates or checks the store, sends the tasks and records the
    status each worker returns (`run_block`). ``tasks_per_block`` parameter
    sets go into one Dask task (fewer, longer tasks: less scheduler work per
    parameter set, a coarser progress and rerun unit). ``progress(done,
    total)`` is called as tasks finish. ``stop_after`` stops after that many
    new tasks (an interruption, for tests; on a cluster, tasks already running
    may still finish and be written). Returns counts and timings; ``repaired``
    counts the tasks marked done whose data was found damaged and that were
    computed again.
    """
    if isinstance(tasks_per_block, bool) or not isinstance(tasks_per_block, int) or tasks_per_block < 1:
        raise ConfigError(
            f"tasks_per_block must be a whole number >= 1, got {shown(tasks_per_block)}", "tasks_per_block"
        )
    check_instance(study, Study, "study", "a rubdyn study (rubdyn.load_study)")
    check_path(store, "store")
    overwrite = check_flag(overwrite, "overwrite")
    check_callable(progress, "progress")
    store = Path(store)
    workers = check_run_options(scheduler, workers)
    status, repaired = _open_or_create(study, store, overwrite)
    todo = [int(t) for t in np.flatnonzero(status == NOT_DONE)]
    # the store's absolute path: a worker's working directory is not ours
    run = _Progress(study, str(store.resolve()), study_key(study), len(todo), progress, stop_after)
    run.summary["repaired"] = repaired
    start = _time.perf_counter()
    try:
        if scheduler == "serial":
            run.summary["interrupted"] = _run_serial(run, todo)
        else:
            run.summary["interrupted"] = _run_on_cluster(run, todo, scheduler, workers, tasks_per_block)
    except KeyboardInterrupt:
        run.summary["interrupted"] = True
    run.summary["wall_s"] = _time.perf_counter() - start
    return run.summary
