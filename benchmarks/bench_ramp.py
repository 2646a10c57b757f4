"""Benchmark: a speed ramp with rubdyn against plain scipy `solve_ivp` on the same equations, and the cost of
the contact-law options.

Ramp: the default linear run-down 2.0 -> 0.2 at rate 1e-3 (1800 time units, rotor-stator unless
``--formulation``), from the same settled start state, sampled at the same instants, DOP853 at
rtol 1e-8 / atol 1e-10 for both. The baseline integrates `oracles.reference.reference_rhs` with
its own linear profile; both start from the steady state at the first speed. Prints the wall times, the ratio and the agreement of the two records.

Options: `rubdyn.simulate` at 20 speeds (300 + 100 periods) with the paper's law and with each
option of `contact` switched on, one core: seconds per point and the cost relative to the paper's law.

    python benchmarks/bench_ramp.py            # about 1-2 minutes
    python benchmarks/bench_ramp.py --quick    # a shorter ramp, 4 speeds
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from scipy.integrate import solve_ivp

import oracle_path  # noqa: F401  (tests/ on sys.path for the oracles)
import rubdyn
from oracles.reference import reference_linear_profile, reference_rhs
from rubdyn.analysis.ramp import ramp
from rubdyn.analysis.simulate import simulate_batch
from rubdyn.config.schema import ramp_profile

OPTIONS = {
    "paper law (default)": {},
    "Hertz exponent 1.5": dict(exponent=1.5),
    "no-pull damping c_c = 0.2": dict(damping=0.2),
    "sliding friction R = 5": dict(friction_law="sliding", radius=5.0),
    "all three": dict(exponent=1.5, damping=0.2, friction_law="sliding", radius=5.0),
}


def bench_ramp(formulation: str, start: float, stop: float, rate: float) -> None:
    cfg = rubdyn.Config(formulation=formulation)
    prof = ramp_profile(kind="linear", start=start, stop=stop, rate=rate)
    settled = ramp(cfg, ramp_profile(kind="linear", start=start, stop=start - 0.01, rate=0.01))  # compile, settle
    t0 = time.perf_counter()
    ds = ramp(cfg, prof, state0=settled.state_initial.values)
    wall_rubdyn = time.perf_counter() - t0
    X = np.stack([ds[v].values for v in ds.state.values], axis=1)
    t = ds.time.values
    t0 = time.perf_counter()
    sol = solve_ivp(
        reference_rhs(cfg, reference_linear_profile(start, stop, rate)),
        (0.0, t[-1]),
        X[0],
        method="DOP853",
        rtol=cfg.solver.rtol,
        atol=cfg.solver.atol,
        t_eval=t,
    )
    wall_scipy = time.perf_counter() - t0
    n = X.shape[1] // 2
    amp = np.abs(X[:, 0] + 1j * X[:, 1])
    amp_ref = np.abs(sol.y[0] + 1j * sol.y[1])
    print(
        f"ramp {formulation}: linear {start} -> {stop} at {rate} ({t[-1]:.0f} time units, {t.size} samples, "
        f"{ds.attrs['n_events']} contact switches)"
    )
    print(f"  rubdyn      {wall_rubdyn:8.3f} s   ({ds.attrs['n_rhs']} f-evals)")
    print(f"  solve_ivp   {wall_scipy:8.3f} s   ({sol.nfev} f-evals)")
    print(f"  ratio       {wall_scipy / wall_rubdyn:8.1f} x")
    print(
        f"  max |rotor| {amp.max():.6g} (scipy {amp_ref.max():.6g}); "
        f"largest state difference / max |state| {np.abs(sol.y.T - X)[:, :n].max() / np.abs(X[:, :n]).max():.2e}"
    )


def bench_options(points: int, transient: int, record: int) -> None:
    numba.set_num_threads(1)
    speeds = np.linspace(0.2, 2.0, points)
    base = None
    print(f"contact-law options: rotor-stator, {points} speeds, {transient} + {record} periods, 1 core")
    for name, contact in OPTIONS.items():
        cfg = rubdyn.Config(
            formulation="rotor-stator", contact=contact, solver=dict(transient_periods=transient, record_periods=record)
        )
        simulate_batch(cfg, speeds[:1])  # compile
        t0 = time.perf_counter()
        runs = simulate_batch(cfg, speeds)
        wall = (time.perf_counter() - t0) / points
        base = base or wall
        events = np.mean([r.attrs["n_events"] for r in runs])
        print(f"  {name:28s} {wall * 1e3:8.1f} ms/point  x{wall / base:5.2f}   {events:8.0f} switches/point")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--formulation", default="rotor-stator", choices=["rotor-stator", "paper", "coupled"])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    if args.quick:
        bench_ramp(args.formulation, 2.0, 1.5, 1e-2)
        bench_options(4, 50, 20)
    else:
        bench_ramp(args.formulation, 2.0, 0.2, 1e-3)
        bench_options(20, 300, 100)


if __name__ == "__main__":
    main()
