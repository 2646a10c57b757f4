"""Benchmark: rubdyn's compiled integrator against plain scipy `solve_ivp` on the same equations.

Both integrate the same speed points (default: 20 speeds from 0.2 to 2.0),
the same transient (300 periods) and recorded window (100 periods sampled at
64 points per period), from the same initial state, with the same method
family (DOP853) and tolerances (rtol 1e-8, atol 1e-10); rubdyn's Lyapunov
exponent (`solver.lyapunov`) is off, as the baseline has none
(`benchmarks/bench_lyapunov.py` measures what it costs). The baseline uses
`oracles.reference.reference_rhs`, the plain-numpy right-hand side; rubdyn
uses its compiled model. Prints seconds per point for each, the ratio on one
core and on all cores, evaluations per point, and the cost per right-hand-side
evaluation: of the compiled right-hand side alone in a tight loop (contact
branch, and the free branch: the same function without the contact law), and
all-in (a run's time over its evaluations: step control, switch location,
dense output and the steady-state check included).

The one-core figures and the baseline are CPU time of this process
(`time.process_time`), which a machine shared with other jobs inflates far
less than wall time; the all-cores figure is wall time. The load average is
printed beside them.

    python benchmarks/bench_simulate.py            # full run (about 4 minutes)
    python benchmarks/bench_simulate.py --quick    # 4 points, shorter windows
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numba
import numpy as np
from scipy.integrate import solve_ivp

import oracle_path  # noqa: F401  (tests/ on sys.path for the oracles)
import rubdyn
from internals import N_RESULT, S_RHS, control_args, method_args, new_stats, run_batch, steady_args
from oracles.reference import reference_rhs
from rubdyn import model
from rubdyn.analysis.simulate import simulate_batch


def baseline_point(cfg: rubdyn.Config, speed: float) -> tuple[float, int, np.ndarray]:
    s = cfg.solver
    period = 2 * math.pi / speed
    y0 = model.initial_state(cfg, speed)
    t0 = s.transient_periods * period
    t_eval = t0 + np.arange(s.record_periods * s.samples_per_period) * period / s.samples_per_period
    start = time.process_time()
    sol = solve_ivp(
        reference_rhs(cfg, speed),
        (0.0, t0 + s.record_periods * period),
        y0,
        method="DOP853",
        rtol=s.rtol,
        atol=s.atol,
        t_eval=t_eval,
    )
    cpu = time.process_time() - start
    return cpu, sol.nfev, sol.y.T


RHS_CALLS = 2_000_000  # evaluations per timing of the tight loop
RHS_REPEATS = 5  # timings of the tight loop; the least is reported (the others were interrupted more)


@numba.njit(cache=True)
def rhs_loop(n_calls, q, contact, omega, lin, cols, frc, cin, stations, speeds, out):
    """``n_calls`` compiled right-hand sides in a tight loop (``system.arrays`` after ``omega``)."""
    acc = 0.0
    for k in range(n_calls):
        model.rhs(0.001 * k, q, contact, omega, lin, cols, frc, cin, stations, speeds, out)
        acc += out[-1]
    return acc


def rhs_floor_ns(cfg: rubdyn.Config, contact: bool = True) -> float:
    """CPU time of one compiled right-hand-side evaluation in a tight loop, on the contact or the free branch."""
    sys_ = model.build(cfg)
    q = model.initial_state(cfg.replace(solver={**cfg.solver.model_dump(), "initial": "linear"}), 1.0, sys_)
    mask = (1 << sys_.n_stations) - 1 if contact else 0  # every station on the contact branch, or none
    return rhs_ns(sys_, q, mask, 1.0)


def rhs_ns(system, q: np.ndarray, mask: int, omega: float, calls: int = RHS_CALLS, repeats: int = RHS_REPEATS) -> float:
    """CPU time of one compiled right-hand side at ``q`` in a tight loop, the stations in ``mask`` in contact."""
    out = np.zeros_like(q)
    args = (q, mask, omega, *system.arrays, out)
    rhs_loop(10, *args)
    best = math.inf
    for _ in range(repeats):
        start = time.process_time()
        rhs_loop(calls, *args)
        best = min(best, time.process_time() - start)
    return best / calls * 1e9


def core_cpu(cfg: rubdyn.Config, speeds: np.ndarray) -> tuple[float, int]:
    """CPU time and evaluations of the compiled core alone (`run_batch`: what `simulate_batch` runs before its datasets)."""
    system = model.build(cfg)
    s = cfg.solver
    y = np.array([model.initial_state(cfg, w, system) for w in speeds])
    records = np.zeros((speeds.size, s.record_periods * s.samples_per_period, system.n_state))
    results = np.zeros((speeds.size, N_RESULT))
    stats = new_stats(speeds.size)
    args = (system.arrays, method_args(s.method), control_args(cfg), steady_args(cfg, system))
    start = time.process_time()
    run_batch(speeds, y, *args, records, results, stats)
    return time.process_time() - start, int(stats[:, S_RHS].sum())


def load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--formulation", default="coupled", choices=["rotor-stator", "paper", "coupled"])
    parser.add_argument("--points", type=int, default=20)
    parser.add_argument("--quick", action="store_true", help="4 points, 30 + 10 periods (smoke run)")
    args = parser.parse_args()
    n_points = 4 if args.quick else args.points
    transient, record = (30, 10) if args.quick else (300, 100)
    cfg = rubdyn.Config(
        formulation=args.formulation,
        solver={
            "rtol": 1e-8,
            "atol": 1e-10,
            "transient_periods": transient,
            "max_transient_periods": transient,
            "record_periods": record,
            "samples_per_period": 64,
            "lyapunov": "off",  # the baseline integrates the one trajectory; bench_lyapunov.py costs the exponent
        },
    )
    speeds = np.linspace(0.2, 2.0, n_points)
    cores = numba.config.NUMBA_NUM_THREADS
    print(
        f"rubdyn {rubdyn.__version__}, formulation {cfg.formulation}, {n_points} speeds 0.2..2.0, "
        f"{transient} + {record} periods, rtol {cfg.solver.rtol:g}, atol {cfg.solver.atol:g}, {cores} cores"
    )

    print(load())
    simulate_batch(cfg, speeds[:1])  # compile or load the cache outside the timing
    numba.set_num_threads(1)
    start = time.process_time()
    one = simulate_batch(cfg, speeds)
    t_one = time.process_time() - start
    t_core, n_core = core_cpu(cfg, speeds)
    numba.set_num_threads(cores)
    start = time.perf_counter()
    simulate_batch(cfg, speeds)
    t_all = time.perf_counter() - start
    n_rhs = sum(ds.attrs["n_rhs"] for ds in one)

    t_base = 0.0
    n_base = 0
    worst = 0.0
    for speed, ds in zip(speeds, one):
        wall, nfev, yref = baseline_point(cfg, speed)
        t_base += wall
        n_base += nfev
        if ds.attrs["status"] == "ok" and ds.attrs["steady_converged"]:
            mine = np.column_stack([ds[name].values for name in ds.state.values])
            worst = max(worst, float(np.abs(mine - yref).max() / np.abs(yref).max()))

    per_base = t_base / n_points
    per_one = t_one / n_points
    per_all = t_all / n_points
    floor = rhs_floor_ns(cfg)
    free = rhs_floor_ns(cfg, contact=False)
    all_in = t_core / n_core * 1e9
    print(
        f"solve_ivp DOP853 (numpy RHS):  {per_base:9.4f} s/point   {n_base / n_points:10.0f} f-evals/point   "
        f"{t_base / n_base * 1e9:8.0f} ns/f-eval"
    )
    print(
        f"rubdyn, 1 core:                {per_one:9.4f} s/point   {n_rhs / n_points:10.0f} f-evals/point   "
        f"{t_one / n_rhs * 1e9:8.0f} ns/f-eval (whole run, datasets included)"
    )
    print(
        f"rubdyn compiled core, 1 core:  {t_core / n_points:9.4f} s/point   {n_core / n_points:10.0f} f-evals/point   "
        f"{all_in:8.0f} ns/f-eval (all-in: steps, switches, dense output, steady state)"
    )
    print(f"rubdyn, {cores} cores:               {per_all:9.4f} s/point")
    print(f"compiled RHS alone:            {floor:9.1f} ns/f-eval (tight loop, contact branch)")
    print(f"compiled RHS, free branch:     {free:9.1f} ns/f-eval (tight loop, no contact law)")
    print(
        f"ratios: RHS / free branch {floor / free:.2f}, all-in / RHS {all_in / floor:.2f}   "
        "(CPU time; solve_ivp and 1 core also CPU time, all cores wall time)"
    )
    print(
        f"speed-up per point, 1 core:    {per_base / per_one:9.1f} x   (compiled core alone: {t_base / t_core:.1f} x)"
    )
    print(
        f"speed-up per point, {cores} cores:   {per_base / per_all:9.1f} x   (parallel efficiency "
        f"{per_one / per_all / cores:.0%})"
    )
    print(
        f"largest orbit difference rubdyn vs solve_ivp on the periodic points (relative): {worst:.2e} "
        f"(both at rtol {cfg.solver.rtol:g}; rubdyn may have extrapolated a slow transient, see rubdyn.timeint.steady)"
    )
    print(load())
    statuses = [ds.attrs["status"] for ds in one]
    print("statuses:", {s: statuses.count(s) for s in set(statuses)})
    if os.environ.get("OPENBLAS_CORETYPE"):
        print("note: OPENBLAS_CORETYPE is set; numpy's baseline may be slowed by it")


if __name__ == "__main__":
    main()
