"""Benchmark: the paper's speed sweep with rubdyn against plain scipy `solve_ivp`.

rubdyn runs the whole sweep (default: 0.2 to 2.0, step 0.001, up and down,
`coupled`, Table 1, default solver settings) on all cores. The baseline is a
sample of 30 of those points integrated with `scipy.integrate.solve_ivp`
(DOP853, the plain-numpy reference right-hand side, the same tolerances) from
the same initial state over the same number of periods that rubdyn used there;
its time per point is extrapolated to the whole sweep. Prints both, the
ratio per point and per core, and how far the two agree on the sampled points.

    python benchmarks/bench_sweep.py                 # the paper's sweep (a few minutes)
    python benchmarks/bench_sweep.py --step 0.01     # a tenth of it
"""

from __future__ import annotations

import argparse
import math
import time

import numba
import numpy as np
from scipy.integrate import solve_ivp

import oracle_path  # noqa: F401  (tests/ on sys.path for the oracles)
import rubdyn
from oracles.reference import reference_rhs
from rubdyn import model
from rubdyn.analysis.sweep import sweep


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--formulation", default="coupled", choices=["rotor-stator", "paper", "coupled"])
    parser.add_argument("--step", type=float, default=0.001)
    parser.add_argument("--sample", type=int, default=30, help="points integrated with solve_ivp")
    args = parser.parse_args()
    cfg = rubdyn.Config(formulation=args.formulation)
    cores = numba.config.NUMBA_NUM_THREADS
    sweep(cfg, speeds=[1.0, 1.01], direction="up")  # load the compiled code outside the timing

    start = time.perf_counter()
    ds = sweep(cfg, 0.2, 2.0, args.step, "both")
    wall = time.perf_counter() - start
    n_points = ds.sizes["speed"] * ds.sizes["direction"]
    core_seconds = float(np.nansum(ds.wall_time_s.values))
    print(
        f"rubdyn {rubdyn.__version__}: {args.formulation} sweep 0.2..2.0 step {args.step:g}, up and down = {n_points} points"
    )
    print(f"  wall time on {cores} cores:        {wall:8.1f} s   ({n_points / wall:.1f} points/s)")
    print(f"  compiled time per point (1 core): {core_seconds / n_points * 1e3:8.2f} ms")

    rng = np.random.default_rng(0)
    picks = rng.choice(n_points, size=min(args.sample, n_points), replace=False)
    system = model.build(cfg)
    base_time = 0.0
    worst_periodic = 0.0
    for flat in picks:
        j, i = divmod(int(flat), ds.sizes["speed"])
        point = ds.isel(direction=j, speed=i)
        speed = float(point.speed)
        if str(point.status.values) != "ok":
            continue
        # the state this point started from: the previous point's end (warm) or the initial state (first point)
        prev = i - 1 if str(point.direction.values) == "up" else i + 1
        if 0 <= prev < ds.sizes["speed"] and str(ds.isel(direction=j, speed=prev).status.values) == "ok":
            y0 = model.warm_state(cfg, speed, ds.isel(direction=j, speed=prev).state_final.values, system)
        else:
            y0 = model.initial_state(cfg, speed, system)
        periods = int(point.transient_periods_used) + cfg.solver.record_periods
        t_end = periods * 2 * math.pi / speed
        tick = time.perf_counter()
        sol = solve_ivp(
            reference_rhs(cfg, speed), (0.0, t_end), y0, method="DOP853", rtol=cfg.solver.rtol, atol=cfg.solver.atol
        )
        base_time += time.perf_counter() - tick
        if int(point.converged) == 1:
            worst_periodic = max(
                worst_periodic,
                float(np.abs(sol.y[:, -1] - point.state_final.values).max() / np.abs(point.state_final.values).max()),
            )
    per_base = base_time / len(picks)
    per_rub_core = core_seconds / n_points
    print(
        f"solve_ivp DOP853 (numpy RHS), {len(picks)} sampled points: {per_base:8.3f} s per point "
        f"-> {per_base * n_points / 60:.1f} min for the sweep on one core"
    )
    print(f"speed-up per point, per core:        {per_base / per_rub_core:8.1f} x")
    print(f"speed-up of the sweep (wall, {cores} cores): {per_base * n_points / wall:8.1f} x")
    print(
        f"end states of periodic sampled points, rubdyn vs solve_ivp: max relative difference {worst_periodic:.1e} "
        "(rubdyn extrapolates slow transients, so after the same periods solve_ivp may still be approaching the orbit)"
    )
    names, counts = np.unique(ds.regime.values, return_counts=True)
    print("regimes:", ", ".join(f"{n} {c}" for n, c in zip(names, counts)))


if __name__ == "__main__":
    main()
