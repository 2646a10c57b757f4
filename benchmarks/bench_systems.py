"""Benchmark: the compiled core on general systems of 4 to 80 DOFs with 1, 2 and 4 contact stations (docs/theory.md §14).

The systems are `oracles.general.rotor_chain`: a shaft of point masses
joined by springs on two end bearings (first mode at frequency 1), one
casing ring per station on its own support, an unbalance at the middle node,
the rotor running at 0.95 with each clearance set so that every station
rubs part of each revolution. For each system it measures, on one core
(CPU time of this process, `time.process_time`):

- the compiled right-hand side alone in a tight loop (every station on the
  contact branch, and none), in ns per evaluation;
- one sweep point: `rubdyn.timeint.steady.run_point` with the default solver
  settings (DOP853, rtol 1e-8, atol 1e-10, 64 samples per period) and a fixed
  transient and recorded window (300 + 100 periods; no steady-state early stop);
- scipy's `solve_ivp` (DOP853, the same rtol and atol) on the same equations
  (`oracles.general.GeneralOracle.rhs`, the branch of every station decided
  at each evaluation) over a shorter stretch from the same start, scaled per
  period to a point; rubdyn's `advance` over the same stretch gives the ratio
  on equal work, and the two end states are compared.

    python benchmarks/bench_systems.py                          # 4..80 DOFs x 1, 2, 4 stations
    python benchmarks/bench_systems.py --dofs 40 80 --stations 4
    python benchmarks/bench_systems.py --quick                  # a smoke run, shorter windows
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
from bench_simulate import rhs_ns
from internals import (
    N_INFO,
    N_RESULT,
    R_STATUS,
    S_EVENTS,
    S_RHS,
    advance,
    control_args,
    from_assembly,
    method_args,
    new_stats,
    run_point,
    steady_args,
)
from oracles.general import CHAIN_SPEED, GeneralOracle, rotor_chain
from rubdyn import model

DOFS = (4, 10, 20, 40, 80)
STATIONS = (1, 2, 4)
RHS_CALLS = 1_000_000  # evaluations per timing of the tight loop
RHS_REPEATS = 3  # timings of the tight loop; the least is reported
TRANSIENT, RECORD = 300, 100  # periods of a sweep point
IVP_PERIODS = 20  # periods of the solve_ivp stretch
QUICK = dict(dofs=(4, 20, 40), stations=(1, 2), transient=30, record=10, ivp_periods=5)


def chain_rhs_ns(system, q: np.ndarray, mask: int) -> float:
    """`bench_simulate.rhs_ns` at the chain's speed, with this benchmark's loop length."""
    return rhs_ns(system, q, mask, CHAIN_SPEED, RHS_CALLS, RHS_REPEATS)


def sweep_point(
    cfg: rubdyn.Config, system, y0: np.ndarray, speed: float = CHAIN_SPEED
) -> tuple[float, np.ndarray, np.ndarray, int]:
    """CPU time, counters, final state and status of one `run_point` from ``y0`` at ``speed``."""
    s = cfg.solver
    y = y0.copy()
    record = np.zeros((s.record_periods * s.samples_per_period, system.n_state))
    result = np.zeros(N_RESULT)
    stats = new_stats()
    args = (system.arrays, method_args(s.method), control_args(cfg), steady_args(cfg, system))
    start = time.process_time()
    run_point(speed, y, *args, record, result, stats)
    return time.process_time() - start, stats, y, int(result[R_STATUS])


def rubdyn_stretch(
    cfg: rubdyn.Config, system, y0: np.ndarray, t_end: float, speed: float = CHAIN_SPEED
) -> tuple[float, np.ndarray, int]:
    """CPU time, final state and evaluations of rubdyn's `advance` from ``y0`` over ``[0, t_end]`` (no samples)."""
    y = y0.copy()
    mask = int(model.contact_mask_cs(y, y.size // 2, 1.0, 0.0, speed, system.stations))
    stats = new_stats()
    out = np.zeros((0, y.size))
    start = time.process_time()
    advance(
        0.0,
        y,
        mask,
        -1.0,
        t_end,
        0.0,
        1.0,
        out,
        speed,
        system.arrays,
        method_args(cfg.solver.method),
        control_args(cfg),
        stats,
        np.zeros(N_INFO),
    )
    return time.process_time() - start, y, int(stats[S_RHS])


def ivp_stretch(cfg: rubdyn.Config, assembly, y0: np.ndarray, t_end: float) -> tuple[float, np.ndarray, int]:
    """CPU time, final state and evaluations of `solve_ivp` (DOP853) on the numpy right-hand side."""
    oracle = GeneralOracle(assembly, CHAIN_SPEED)
    start = time.process_time()
    sol = solve_ivp(oracle.rhs, (0.0, t_end), y0, method="DOP853", rtol=cfg.solver.rtol, atol=cfg.solver.atol)
    return time.process_time() - start, sol.y[:, -1], sol.nfev


def load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dofs", type=int, nargs="+", default=None, help=f"system sizes (default {DOFS})")
    parser.add_argument(
        "--stations", type=int, nargs="+", default=None, help=f"stations per system (default {STATIONS})"
    )
    parser.add_argument("--quick", action="store_true", help="fewer systems, 30 + 10 periods, 5 solve_ivp periods")
    args = parser.parse_args()
    quick = QUICK if args.quick else {}
    dofs = args.dofs or quick.get("dofs", DOFS)
    stations = args.stations or quick.get("stations", STATIONS)
    transient = quick.get("transient", TRANSIENT)
    record = quick.get("record", RECORD)
    ivp_periods = quick.get("ivp_periods", IVP_PERIODS)
    cfg = rubdyn.Config(
        solver={"transient_periods": transient, "max_transient_periods": transient, "record_periods": record}
    )
    s = cfg.solver
    period = 2.0 * math.pi / CHAIN_SPEED
    numba.set_num_threads(1)
    print(
        f"rubdyn {rubdyn.__version__}: rotor chains at speed {CHAIN_SPEED}, {s.method}, rtol {s.rtol:g}, atol {s.atol:g}; "
        f"a point is {transient} + {record} periods ({s.samples_per_period} samples per period); solve_ivp DOP853 "
        f"over the first {ivp_periods} periods from rest, scaled per period to a point; one core, CPU time"
    )
    print(load())
    header = (
        f"{'DOFs':>4} {'st':>2} | {'RHS ns':>7} {'free ns':>7} | {'point s':>8} {'f-evals':>9} {'events':>7} "
        f"{'ns/f all-in':>11} | {'ivp s/pt':>9} {'ivp f/pt':>9} {'ivp ns/f':>8} | {'ratio/pt':>8} {'same-stretch':>12} "
        f"{'end diff':>8}"
    )
    print(header)
    print("-" * len(header))
    for n_dof in dofs:
        for n_st in stations:
            try:
                assembly = rotor_chain(n_dof, n_st)
            except ValueError:
                print(f"{n_dof:>4} {n_st:>2} | (fewer than one rotor node per station: skipped)")
                continue
            system = from_assembly("general", assembly)
            y0 = np.zeros(system.n_state)
            sweep_point(cfg, system, y0)  # compile or load the caches outside the timing
            rubdyn_stretch(cfg, system, y0, period)
            t_point, stats, y_end, status = sweep_point(cfg, system, y0)
            contact = chain_rhs_ns(system, y_end, (1 << n_st) - 1)
            free = chain_rhs_ns(system, y_end, 0)
            t_mine, y_mine, _ = rubdyn_stretch(cfg, system, y0, ivp_periods * period)
            t_ivp, y_ivp, n_ivp = ivp_stretch(cfg, assembly, y0, ivp_periods * period)
            per_point = (transient + record) / ivp_periods
            ivp_point = t_ivp * per_point
            diff = float(np.abs(y_mine - y_ivp).max() / np.abs(y_ivp[:n_dof]).max())
            flag = "" if status == 0 else f"  status {status}"
            print(
                f"{n_dof:>4} {n_st:>2} | {contact:7.1f} {free:7.1f} | {t_point:8.4f} {stats[S_RHS]:9d} {stats[S_EVENTS]:7d} "
                f"{t_point / stats[S_RHS] * 1e9:11.0f} | {ivp_point:9.2f} {n_ivp * per_point:9.0f} "
                f"{t_ivp / n_ivp * 1e9:8.0f} | {ivp_point / t_point:7.0f}x {t_ivp / t_mine:11.0f}x {diff:8.1e}{flag}"
            )
    print(load())
    print(
        "RHS ns: the compiled right-hand side in a tight loop, every station on the contact branch; free: none.\n"
        "point s: one run_point (CPU s); ns/f all-in: its time over its evaluations (steps, switches, dense output).\n"
        "ivp: solve_ivp on the numpy right-hand side, its time and evaluations scaled from the stretch to a point.\n"
        "ratio/pt: solve_ivp per point over rubdyn per point; same-stretch: the same over the solve_ivp stretch alone.\n"
        "end diff: rubdyn vs solve_ivp at the end of the stretch, relative to the largest displacement (both at rtol "
        f"{s.rtol:g}; solve_ivp does not locate the switches)."
    )


if __name__ == "__main__":
    main()
