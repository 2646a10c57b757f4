"""Benchmark: a blade-release event with rubdyn against plain scipy `solve_ivp` on the same equations,
and the diversion-length fatigue estimate.

Event: `examples/windmilling_event.toml` (coupled rotor, stator and wing, dimensional, sliding friction):
the blade leaves at 3500 rpm, the rub and the air brake the shaft through its critical speed to the
windmilling speed, over ``--revolutions`` shaft revolutions (default 600: the duration is set so). Both
integrate the same state ``[q, q', phi, Omega]`` from the same settled start, with the same tolerances
(DOP853, the config's rtol/atol), sampled at the same instants. The baseline is
`oracles.event.free_shaft_rhs` (the independent numpy right-hand side of the tests, with the air torque
table interpolated by numpy) under `solve_ivp`. Prints the wall times, the ratio per core (both on one
core) and the agreement of the speed histories.

Fatigue: the diversion damage of the settled windmilling state (`rubdyn.fatigue` on ten revolutions,
extrapolated to 180 minutes) against the time it takes; integrating the 180 minutes instead would take
the rate of the event run times the diversion.

    python benchmarks/bench_event.py              # about a minute
    python benchmarks/bench_event.py --quick      # 100 revolutions
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

import numba
import numpy as np
from scipy.integrate import solve_ivp

import oracle_path  # noqa: F401  (tests/ on sys.path for the oracles)
import rubdyn
from oracles.event import free_shaft_rhs
from rubdyn.analysis.event import settled_window

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "windmilling_event.toml"


def air_torque(ds):
    """The normalised air torque minus drag of the run, by numpy (linear, end slopes extended)."""
    w_tab = np.asarray(ds.attrs["torque_table_speed"])
    t_tab = np.asarray(ds.attrs["torque_table_torque"])
    spec = rubdyn.load_config(EXAMPLE).event
    unit = ds.attrs["newton_metres_per_torque_unit"]
    w_r = 1.0 / ds.attrs["seconds_per_time_unit"]
    d0, d1, d2 = spec.drag[0] / unit, spec.drag[1] * w_r / unit, spec.drag[2] * w_r**2 / unit

    def torque(w):
        k = int(np.clip(np.searchsorted(w_tab, w) - 1, 0, w_tab.size - 2))
        drive = t_tab[k] + (t_tab[k + 1] - t_tab[k]) * (w - w_tab[k]) / (w_tab[k + 1] - w_tab[k])
        return drive - (d0 + d1 * w + d2 * w * w)

    return torque


def bench_event(revolutions: int) -> None:
    numba.set_num_threads(1)
    cfg = rubdyn.load_config(EXAMPLE)
    # the duration that holds `revolutions` turns of the shaft
    probe = rubdyn.event(cfg, duration=120.0)  # long enough for the revolutions asked
    phase = probe.phase.values
    k = int(np.searchsorted(phase, 2.0 * math.pi * revolutions))
    seconds = float(probe.time.values[min(k, phase.size - 1)]) * probe.attrs["seconds_per_time_unit"]
    t0 = time.perf_counter()
    ds = rubdyn.event(cfg, duration=seconds)
    wall_rubdyn = time.perf_counter() - t0
    wall_run = ds.attrs["wall_time_s"]
    state = np.column_stack([ds[name].values for name in ds.state.values])
    t = ds.time.values
    release = ds.attrs["release_time"], ds.attrs["release_duration"], complex(0.0, cfg.event.blade_off)
    f = free_shaft_rhs(cfg, ds.attrs["inertia"], air_torque(ds), blade=release)
    t0 = time.perf_counter()
    sol = solve_ivp(f, (0.0, t[-1]), state[0], method="DOP853", rtol=cfg.solver.rtol, atol=cfg.solver.atol, t_eval=t)
    wall_scipy = time.perf_counter() - t0
    turns = ds.phase.values[-1] / (2.0 * math.pi)
    print(
        f"event: {EXAMPLE.name}, {seconds:.3g} s, {turns:.0f} revolutions, {t.size} samples, "
        f"{ds.attrs['n_events']} contact switches, 1 core, load {os.getloadavg()[0]:.2f}"
    )
    print(f"  rubdyn      {wall_rubdyn:8.3f} s   (integration {wall_run:.3f} s, {ds.attrs['n_rhs']} f-evals)")
    print(f"  solve_ivp   {wall_scipy:8.3f} s   ({sol.nfev} f-evals, {sol.message})")
    print(f"  ratio       {wall_scipy / wall_rubdyn:8.1f} x (whole call), {wall_scipy / wall_run:.1f} x (integration)")
    n = sol.y.shape[1]
    speed_diff = np.abs(sol.y[-1] - state[:n, -1]).max() / state[0, -1]
    print(
        f"  speed history: largest difference / release speed {speed_diff:.2e}; final {state[n - 1, -1]:.6g} "
        f"(scipy {sol.y[-1, -1]:.6g})"
    )


def bench_fatigue() -> None:
    cfg = rubdyn.load_config(EXAMPLE)
    ds = rubdyn.event(cfg)
    t0 = time.perf_counter()
    window = settled_window(ds)
    damage = rubdyn.fatigue(rubdyn.mount_loads(window), cfg.fatigue, closed=True)
    wall = time.perf_counter() - t0
    seconds = window.time.values[-1] - window.time.values[0]
    rate = ds.attrs["wall_time_s"] / (ds.time.values[-1] * ds.attrs["seconds_per_time_unit"])
    print(
        f"fatigue: {cfg.fatigue.diversion_minutes:g} min diversion from {window.sizes['time']} samples "
        f"({seconds * ds.attrs['seconds_per_time_unit']:.3g} s of windmilling) in {wall:.3f} s"
    )
    print(
        f"  largest diversion damage {float(damage.diversion_damage.max()):.3g}; integrating the diversion instead: "
        f"about {rate * cfg.fatigue.diversion_minutes * 60:.0f} s at the event's rate"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--revolutions", type=int, default=600)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    bench_event(100 if args.quick else args.revolutions)
    bench_fatigue()


if __name__ == "__main__":
    main()
