"""Benchmark: a parameter study on 1 and 2 Dask workers; throughput, efficiency, per-task overhead.

The study is an 8 x 8 grid of friction and clearance (64 tasks), each task an
up and down sweep of the default `coupled` case over 0.2..2.0 in steps of
0.05 (74 points) -- the default chunking, one sweep per task. The cluster is
started before the clock. The Dask overhead per task is what the workers do
besides the physics: ``(workers x wall - sum of task compute times) / tasks``,
compared with the mean task time.

    python benchmarks/bench_study.py
    python benchmarks/bench_study.py --tasks-per-axis 4     # 16 tasks, a quick look
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from distributed import Client, LocalCluster

from rubdyn.analysis.study import load_study, run_study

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks-per-axis", type=int, default=8)
    parser.add_argument("--step", type=float, default=0.05)
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp())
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
    shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
