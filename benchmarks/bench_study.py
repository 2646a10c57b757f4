"""Benchmark: a parameter study on Dask; efficiency of real tasks, and the throughput of tiny ones.

Default run: an 8 x 8 grid of friction and clearance (64 tasks), each task
an up and down sweep of the default `coupled` case over 0.2..2.0 in steps of
0.05 (74 points) -- the default chunking, one sweep per task -- on 1 and 2
Dask workers. The cluster is started before the clock. The Dask overhead per
task is what the workers do besides the physics: ``(workers x wall - sum of
task compute times) / tasks``, compared with the mean task time.

``--throughput``: the tasks per second the study pipeline sustains when the
tasks are tiny (one speed, a few periods: about 20 ms of physics), on a
``LocalCluster`` of 2 and of 8 worker processes (more workers than cores is
fine: it measures the overhead, not the physics). In the same cluster and
the same run it compares (each on an empty store created outside the clock)

- ``client``: the client writes every result into the store (how `run_study`
  worked before the workers wrote their own chunks; reproduced here),
- ``workers``: `run_study` as it is: every worker writes its own tasks,
- ``workers/B``: the same with ``tasks_per_block=B`` parameter sets per Dask task,

(``--empty``: the physics of every task replaced by a stored result, so only
the pipeline is timed)

and prints tasks/s, the ratio to ``client``, the CPU seconds the client's
process (client and, in a ``LocalCluster``, the scheduler) spends per task,
and the load average beside every number.

    python benchmarks/bench_study.py
    python benchmarks/bench_study.py --tasks-per-axis 4     # 16 tasks, a quick look
    python benchmarks/bench_study.py --throughput           # tiny tasks, 2 and 8 workers
    python benchmarks/bench_study.py --throughput --empty    # the pipeline alone
    python benchmarks/bench_study.py --throughput --tasks 200 --rounds 1
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr
from distributed import Client, LocalCluster, as_completed

from rubdyn.analysis import study as study_module
from rubdyn.analysis.study import ZARR_FORMAT, load_study, run_study

STUDY = """
[config]
formulation = "coupled"
[speed]
start = 0.2
stop = 2.0
step = {step}
[[axis]]
name = "contact.friction"
start = 0.05
stop = 0.2
num = {n}
[[axis]]
name = "contact.clearance"
start = 1.5
stop = 2.5
num = {n}
"""

# a tiny task: one speed, one direction, a few periods -- the pipeline's overhead, not the physics
TINY_STUDY = """
[config]
formulation = "rotor-stator"
[config.solver]
transient_periods = 2
warm_transient_periods = 1
record_periods = 2
[speed]
start = 1.0
stop = 1.0
step = 0.1
direction = "up"
[[axis]]
name = "contact.friction"
start = 0.05
stop = 0.2
num = {n}
"""
THROUGHPUT_WORKERS = (2, 8)
BLOCK = 10  # parameter sets per Dask task in the ``workers/B`` variant


def client_write(study, store: Path, result: dict) -> None:
    """The client's write of one task, as `run_study` did it before the workers wrote their own chunks."""
    idx = study.index(result["task"])
    region = {d: slice(int(i), int(i) + 1) for d, i in idx.items()}
    expand = tuple(1 for _ in study.dims())
    if result["status"] == study_module.DONE:
        dims = (*study.dims(), "direction", "speed")
        payload = xr.Dataset({k: (dims, np.asarray(v)[(None,) * len(study.dims())]) for k, v in result["data"].items()})
        payload.to_zarr(store, region=region, mode="r+", zarr_format=ZARR_FORMAT)
    status = xr.Dataset(
        {
            "task_status": (study.dims(), np.full(expand, result["status"], dtype=np.int8)),
            "task_message": (study.dims(), np.full(expand, result["message"][:200], dtype="<U200")),
            "task_compute_s": (study.dims(), np.full(expand, result["compute_s"])),
        }
    )
    status.to_zarr(store, region=region, mode="r+", zarr_format=ZARR_FORMAT)


def run_study_client_writes(study, store: Path, address: str) -> int:
    """The study pipeline with the client writing every result (the reference); the number of tasks run."""
    status, _ = study_module._open_or_create(study, store, overwrite=False)
    todo = [int(t) for t in np.flatnonzero(status == study_module.NOT_DONE)]
    speeds = [float(v) for v in study.speeds]
    direction = study.spec.speed.direction
    run = 0
    with Client(address) as client:
        futures = []
        for task, cfg_json, failed in study_module._payloads(study, todo):
            if failed is not None:
                client_write(study, store, failed)
                run += 1
            else:
                futures.append(
                    client.submit(study_module.run_task, cfg_json, speeds, direction, task, pure=False, retries=2)
                )
        for future in as_completed(futures):
            client_write(study, store, future.result())
            run += 1
    return run


def efficiency(args, tmp: Path) -> None:
    path = tmp / "study.toml"
    path.write_text(STUDY.format(n=args.tasks_per_axis, step=args.step))
    study = load_study(path)
    print(f"{study.n_tasks} tasks, each a sweep of {study.speeds.size} speeds x {len(study.directions)} directions")
    rates = {}
    for workers in (1, 2):
        store = tmp / f"w{workers}.zarr"
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            with Client(cluster) as client:
                client.run(
                    lambda: __import__("rubdyn.analysis.sweep")
                )  # import (and load the compiled cache) outside the clock
            start = time.perf_counter()
            summary = run_study(study, store, scheduler=cluster.scheduler_address)
            wall = time.perf_counter() - start
        mean_task = summary["compute_s"] / summary["run"]
        overhead = (workers * wall - summary["compute_s"]) / summary["run"]
        rates[workers] = summary["run"] / wall
        print(
            f"{workers} worker(s): {wall:7.1f} s wall, {rates[workers]:6.2f} tasks/s, mean task {mean_task:6.2f} s, "
            f"overhead per task {overhead * 1e3:7.1f} ms = {overhead / mean_task:6.1%} of a task"
        )
        shutil.rmtree(store)
    print(f"parallel efficiency 2 vs 1 worker: {rates[2] / (2 * rates[1]):.0%}")


def _load() -> str:
    return "load {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def _warm(config_json: str, speeds: list[float], direction: str, empty: bool) -> None:
    """Import rubdyn and load its compiled code on a worker, outside the clock.

    ``empty``: replace the task's physics on this worker by a copy of one real
    result, so that only the pipeline (scheduling, transfer, writing) is timed.
    """
    canned = study_module.run_task(config_json, speeds, direction, 0)
    if empty:

        def no_physics(self, cfg) -> dict:
            return canned["data"]

        study_module.SweepTask.run = no_physics


def throughput(args, tmp: Path) -> None:
    import json

    path = tmp / "tiny.toml"
    path.write_text(TINY_STUDY.format(n=args.tasks))
    study = load_study(path)
    speeds = [float(v) for v in study.speeds]
    direction = study.spec.speed.direction
    warm_args = (json.dumps(study.config(0).to_dict()), speeds, direction)
    what = "empty tasks (no physics: a stored result)" if args.empty else "tiny tasks (1 speed, a few periods)"
    print(f"{study.n_tasks} {what}; {os.cpu_count()} cores; {_load()}")
    variants = {
        "client": lambda store, address: run_study_client_writes(study, store, address),
        "workers": lambda store, address: run_study(study, store, scheduler=address)["run"],
        f"workers/{BLOCK}": lambda store, address: run_study(study, store, scheduler=address, tasks_per_block=BLOCK)[
            "run"
        ],
    }
    for workers in THROUGHPUT_WORKERS:
        rates: dict[str, list[float]] = {name: [] for name in variants}
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            with Client(cluster) as client:
                client.run(_warm, *warm_args, args.empty)
            for round_ in range(args.rounds):
                for name, variant in variants.items():  # interleaved, so a change of load hits all alike
                    store = tmp / f"{name.replace('/', '_')}_{workers}.zarr"
                    study_module._open_or_create(study, store, overwrite=True)  # the empty store, outside the clock
                    before = _load()
                    cpu, start = time.process_time(), time.perf_counter()
                    run = variant(store, cluster.scheduler_address)
                    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
                    assert run == study.n_tasks, (name, run)
                    rates[name].append(run / wall)
                    print(
                        f"{workers} workers, round {round_ + 1}, {name:>10}: {run / wall:7.1f} tasks/s, "
                        f"client process {cpu / run * 1e3:5.1f} ms CPU per task  ({before}; after: {_load()})"
                    )
                    shutil.rmtree(store)
        base = float(np.mean(rates["client"]))
        for name, values in rates.items():
            mean = float(np.mean(values))
            print(f"{workers} workers, {name:>10}: mean {mean:7.1f} tasks/s = {mean / base:5.2f} x client writes")
    print(_load())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks-per-axis", type=int, default=8)
    parser.add_argument("--step", type=float, default=0.05)
    parser.add_argument("--throughput", action="store_true", help="tiny tasks on 2 and 8 workers (see above)")
    parser.add_argument("--tasks", type=int, default=400, help="tiny tasks per run (with --throughput)")
    parser.add_argument("--rounds", type=int, default=2, help="runs of each variant (with --throughput)")
    parser.add_argument("--empty", action="store_true", help="with --throughput: tasks without physics")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp())
    try:
        (throughput if args.throughput else efficiency)(args, tmp)
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
