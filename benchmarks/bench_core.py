"""Benchmark: the compiled core's cost per right-hand-side evaluation, this checkout against another one.

A refactoring of the model or the integrator must not make the compiled core
slower. This script times the core (`bench_simulate.core_cpu`: `run_batch` on
the same speeds, CPU time over its evaluations: step control, switch
location, dense output and the steady-state check included) of this checkout
and of ``--baseline CHECKOUT`` (a worktree of another commit), each in its own
process with its own sources and numba cache, alternating the two for
``--rounds`` rounds and pinned to one core when the machine allows it. Each
process compiles first, then keeps the best of ``--repeats`` timings; the
script prints every round and the ratio of the medians over the rounds, with
the load average.

    python benchmarks/bench_core.py --baseline ../rubdyn-previous
    python benchmarks/bench_core.py --baseline ../rubdyn-previous --rounds 5 --speeds 12
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: what each timing process runs: the checkout's own `bench_simulate.core_cpu`, best of the repeats
TIMER = """
import sys
import numpy as np
sys.path.insert(0, sys.argv[1] + "/benchmarks")
import bench_simulate
import rubdyn
cfg = rubdyn.Config(formulation=sys.argv[2])
speeds = np.linspace(0.2, 2.0, int(sys.argv[3]))
bench_simulate.core_cpu(cfg, speeds[:1])
best = min(t / n for t, n in (bench_simulate.core_cpu(cfg, speeds) for _ in range(int(sys.argv[4]))))
print(best * 1e9)
"""
#: the core a timing process is pinned to (the second one, when there are two: the first runs the system)
PINNED_CORE = 1


def load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def time_checkout(tree: Path, cache: Path, formulation: str, speeds: int, repeats: int) -> float:
    """Nanoseconds per evaluation of the compiled core of the checkout ``tree`` (its own process and cache)."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src"), "NUMBA_CACHE_DIR": str(cache)}
    command = [sys.executable, "-c", TIMER, str(tree), formulation, str(speeds), str(repeats)]
    if hasattr(os, "sched_setaffinity") and (os.cpu_count() or 1) > PINNED_CORE:
        command = ["taskset", "-c", str(PINNED_CORE), *command]
    res = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise SystemExit(f"timing {tree} failed:\n{res.stderr[-2000:]}")
    return float(res.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, required=True, help="a checkout (git worktree) of the other commit")
    parser.add_argument("--formulation", default="coupled", choices=["rotor-stator", "paper", "coupled"])
    parser.add_argument("--speeds", type=int, default=8, help="speeds 0.2..2.0 per timing (default 8)")
    parser.add_argument("--repeats", type=int, default=6, help="timings per process, the best kept (default 6)")
    parser.add_argument("--rounds", type=int, default=3, help="alternations of the two checkouts (default 3)")
    args = parser.parse_args()
    trees = {"baseline": args.baseline.resolve(), "this": ROOT}
    times: dict[str, list[float]] = {name: [] for name in trees}
    print(f"compiled core, formulation {args.formulation}, {args.speeds} speeds, best of {args.repeats}; {load()}")
    with tempfile.TemporaryDirectory() as caches:
        for r in range(1, args.rounds + 1):
            for name, tree in trees.items():
                ns = time_checkout(tree, Path(caches) / name, args.formulation, args.speeds, args.repeats)
                times[name].append(ns)
                print(f"round {r}  {name:8s} {ns:7.1f} ns/f-eval  ({tree})  {load()}")
    base, this = (statistics.median(times[name]) for name in ("baseline", "this"))
    print(f"median: baseline {base:.1f}, this {this:.1f} ns/f-eval; this / baseline = {this / base:.3f}")


if __name__ == "__main__":
    main()
