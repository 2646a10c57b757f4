"""What the largest Lyapunov exponent costs: the same sweep with ``solver.lyapunov`` off, auto and all.

Runs a cold sweep on one core over speeds where the default responses do not
settle (so ``auto`` computes the exponent at most of them) and over the whole
default range, and prints the wall time of each setting and its ratio to
``off``. The goal (docs/theory.md §7.1): the exponent at most doubles the cost
of the point it labels, i.e. ``auto / off <= 2`` on the non-settling speeds.

    python benchmarks/bench_lyapunov.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import rubdyn

CASES = {
    # speeds of the default models that do not settle to a periodic orbit
    "rotor-stator, non-settling": ("rotor-stator", [1.15, 1.2, 1.25, 1.3, 1.35, 1.4, 1.45, 1.55, 1.65, 1.7]),
    "coupled, non-settling": ("coupled", [1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8]),
    "coupled, 0.2-2.0 step 0.05": ("coupled", list(np.round(np.arange(0.2, 2.0001, 0.05), 4))),
}


def timed(formulation: str, speeds: list[float], mode: str, repeat: int) -> tuple[float, int]:
    cfg = rubdyn.Config.model_validate({"formulation": formulation, "solver": {"lyapunov": mode}})
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        ds = rubdyn.sweep(cfg, speeds=speeds, direction="cold", workers=1)
        best = min(best, time.perf_counter() - start)
    return best, int(np.isfinite(ds.lyapunov.values).sum())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    timed("coupled", [1.3], "all", 1)  # compile
    timed("rotor-stator", [1.3], "all", 1)
    print(f"load average before: {os.getloadavg()[0]:.2f} (2 idle cores: ~0)")
    print(
        f"{'case':30s} {'points':>6s} {'off s':>7s} {'auto s':>7s} {'(exps)':>6s} {'auto/off':>8s} {'all s':>7s} {'all/off':>7s}"
    )
    for name, (formulation, speeds) in CASES.items():
        off, _ = timed(formulation, speeds, "off", args.repeat)
        auto, n_auto = timed(formulation, speeds, "auto", args.repeat)
        every, _ = timed(formulation, speeds, "all", args.repeat)
        print(
            f"{name:30s} {len(speeds):6d} {off:7.2f} {auto:7.2f} {n_auto:6d} {auto / off:8.2f} {every:7.2f} "
            f"{every / off:7.2f}"
        )
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
