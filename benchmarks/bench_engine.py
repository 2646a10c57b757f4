"""Benchmark: the finite-element engine of examples/engine/ (a ROSS LP rotor, reduced; docs/theory.md §15).

On one core (CPU time of this process, `time.process_time`), in one run:

- the reduced model's size, its fastest eigenvalue (what sets an explicit
  step), the compiled right-hand side's cost and the reduction error (against
  the full model, at its critical speeds), for several cutoffs, the default
  error-controlled reduction and the unreduced rotor;
- one sweep point (`run_point` at a rubbing speed, default solver settings,
  a fixed transient and window) against scipy's `solve_ivp` (DOP853, same
  tolerances) on the same reduced equations (`oracles.general.GeneralOracle.rhs`)
  over a shorter stretch from the same start, scaled per period to a point;
  the two end states are compared;
- a whole up/down sweep (`rubdyn.sweep`, one worker) and what solve_ivp would
  take for it at its per-point cost;
- ROSS's own time response with its rub fault (`Rotor.run_rubbing`) on the same
  rotor with its bearings on the ground, one rub at the fan, against rubdyn on
  the same rotor and duration (the ring of the station made stiff, its mode
  ten times above the rotor's fastest), with the orbit radius of each.

    python benchmarks/bench_engine.py            # everything
    python benchmarks/bench_engine.py --quick    # shorter windows, fewer cutoffs, no ROSS run
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from scipy.integrate import solve_ivp

import oracle_path  # noqa: F401  (tests/ on sys.path for the oracles)
import rubdyn
from bench_simulate import rhs_ns
from bench_systems import rubdyn_stretch, sweep_point
from internals import S_EVENTS, S_RHS, assemble_at, import_ross, reduced_block, reduction_of, system_for
from oracles.general import GeneralOracle
from rubdyn import model
from rubdyn.config.schema import load_config
from rubdyn.config.units import rpm_to_speed

ENGINE = Path(__file__).resolve().parents[1] / "examples" / "engine" / "engine.toml"
POINT_RPM = 880.0  # a stable full annular rub at both stations
CUTOFFS = (170.0, 300.0, 450.0, 700.0)  # Hz
TRANSIENT, RECORD = 300, 100  # periods of a sweep point
IVP_PERIODS = 10
SWEEP_RPM = (400.0, 1600.0, 40.0)  # start, stop, step of the up/down sweep
ROSS_SECONDS, ROSS_DT = 0.5, 1e-4  # duration and step of ROSS's rub run
ROSS_RPM = 880.0
QUICK = dict(cutoffs=(170.0, 300.0), transient=30, record=10, ivp_periods=3, sweep=(600.0, 1200.0, 100.0))


def load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def with_cutoff(cfg, cutoff):
    return cfg.model_copy(update={"rotor_model": cfg.rotor_model.model_copy(update={"cutoff": cutoff})})


def with_reduction(cfg, method):
    """The config with ``rotor_model.reduction = method`` ("auto": to its tolerance; "none": unreduced)."""
    return cfg.model_copy(update={"rotor_model": cfg.rotor_model.model_copy(update={"reduction": method})})


def fastest(assembly) -> float:
    n = assembly.M.shape[0]
    A = np.block(
        [
            [np.zeros((n, n)), np.eye(n)],
            [-np.linalg.solve(assembly.M, assembly.K), -np.linalg.solve(assembly.M, assembly.C)],
        ]
    )
    return float(np.abs(np.linalg.eigvals(A)).max())


def point(cfg, system, w, y0):
    """`bench_systems.sweep_point` at the engine's speed ``w``."""
    return sweep_point(cfg, system, y0, w)


def stretch(cfg, system, w, y0, t_end):
    """`bench_systems.rubdyn_stretch` at the engine's speed ``w``."""
    return rubdyn_stretch(cfg, system, y0, t_end, w)


def ivp(cfg, assembly, w, y0, t_end):
    oracle = GeneralOracle(assembly, w)
    start = time.process_time()
    sol = solve_ivp(oracle.rhs, (0.0, t_end), y0, method="DOP853", rtol=cfg.solver.rtol, atol=cfg.solver.atol)
    return time.process_time() - start, sol.y[:, -1], sol.nfev


def ross_comparison(cfg) -> None:
    """ROSS's run_rubbing against rubdyn on the ROSS rotor alone, bearings on the ground, a rub at the fan."""
    rs = import_ross()
    block = reduced_block(cfg, assemble=assemble_at)
    rotor = block.fe.rotor
    station = cfg.stations["fan_tip"]
    unb = cfg.unbalance["fan"]
    m_ref, k_ref = block.m_ref, block.k_ref
    u_kgm = unb.amount * 1e-3 * m_ref
    kc = station.stiffness
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        rotor.save(str(folder / "rotor.toml"))
        w_rad = ROSS_RPM * 2 * math.pi / 60
        omega_ref = math.sqrt(k_ref / m_ref)
        ring_w = 10.0 * fastest(assemble_at(cfg, w_rad / omega_ref)) * omega_ref  # rad/s
        ring_m = 50.0
        text = f"""formulation = "general"
[system]
units = "SI"
reference_mass = {m_ref!r}
reference_stiffness = {k_ref!r}
[rotor_model]
ross = "rotor.toml"
top_speed = {cfg.rotor_model.top_speed!r}
cutoff = {cfg.rotor_model.cutoff_hz!r}
[node.ring]
part = "static"
mass = {ring_m!r}
[spring.ring]
nodes = ["ring"]
stiffness = [{ring_m * ring_w**2!r}, {ring_m * ring_w**2!r}]
[contact.fan_tip]
rotor = "shaft_0"
static = "ring"
clearance = {station.clearance!r}
stiffness = {kc!r}
friction = {station.friction!r}
[unbalance.fan]
node = "shaft_0"
amount = {unb.amount!r}
"""
        (folder / "c.toml").write_text(text)
        mine_cfg = load_config(folder / "c.toml")
        w = w_rad / omega_ref
        system = system_for(mine_cfg, w)
        t_end = ROSS_SECONDS * omega_ref
        y0 = np.zeros(system.n_state)
        stretch(mine_cfg, system, w, y0, 1.0)  # compile
        t_mine, y_mine, n_mine = stretch(mine_cfg, system, w, y0, t_end)
        a = assemble_at(mine_cfg, w)
        ix, iy = a.node_dofs["shaft_0"]
        r_mine = math.hypot(y_mine[ix], y_mine[iy])
        t = np.arange(0.0, ROSS_SECONDS, ROSS_DT)
        start = time.process_time()
        res = rotor.run_rubbing(
            n=0,
            distance=station.clearance * 1e-3,
            contact_stiffness=kc,
            contact_damping=0.0,
            friction_coeff=station.friction,
            node=[0],
            unbalance_magnitude=[u_kgm],
            unbalance_phase=[0.0],
            speed=w_rad,
            t=t,
        )
        t_ross = time.process_time() - start
        yout = np.asarray(res.yout)
        r_ross = math.hypot(yout[-1, 0], yout[-1, 1]) * 1e3
        print(
            f"ROSS run_rubbing: {ROSS_SECONDS:g} s at {ROSS_RPM:g} rpm, dt {ROSS_DT:g} s, full model "
            f"({rotor.ndof} DOFs): {t_ross:.2f} s CPU; rubdyn reduced ({system.n_dof} DOFs, ring at "
            f"{ring_w / 2 / math.pi:.0f} Hz): {t_mine:.3f} s CPU, {n_mine} f-evals: ratio {t_ross / t_mine:.0f}x. "
            f"fan radius at the end: ROSS {r_ross:.4f} mm, rubdyn {r_mine:.4f} mm"
        )
    del rs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter windows, two cutoffs, no ROSS run")
    args = parser.parse_args()
    quick = QUICK if args.quick else {}
    numba.set_num_threads(1)
    base = load_config(ENGINE)
    transient, record = quick.get("transient", TRANSIENT), quick.get("record", RECORD)
    cfg = base.model_copy(
        update={
            "solver": base.solver.model_copy(
                update={"transient_periods": transient, "max_transient_periods": transient, "record_periods": record}
            )
        }
    )
    w = rpm_to_speed(cfg, POINT_RPM)
    period = 2 * math.pi / w
    print(
        f"rubdyn {rubdyn.__version__}: examples/engine at {POINT_RPM:g} rpm (Omega/omega_ref {w:.4f}), one core, CPU time"
    )
    print(load())
    print(f"{'cutoff Hz':>9} {'size':>4} {'modes':>5} {'|lam| max':>9} {'RHS ns':>7} {'free ns':>7} {'error':>8}")
    reductions = [(f"{c:9.0f}", with_cutoff(cfg, c)) for c in quick.get("cutoffs", CUTOFFS)]
    reductions += [(f"{m:>9}", with_reduction(cfg, m)) for m in ("auto", "none")]
    for label, c in reductions:
        block = reduced_block(c, assemble=assemble_at)
        system = system_for(c, w)
        y = np.zeros(system.n_state)
        both = rhs_ns(system, y, 3, w, 200_000, 3)
        free = rhs_ns(system, y, 0, w, 200_000, 3)
        error = reduction_of(c, assemble_at).error
        print(
            f"{label} {system.n_dof:4d} {block.basis.n_modes:5d} {fastest(assemble_at(c, w)):9.2f} {both:7.0f} "
            f"{free:7.0f} {error:8.1e}"
        )
    system = system_for(cfg, w)
    assembly = assemble_at(cfg, w)
    y0 = model.initial_state(cfg, w, system)
    point(cfg, system, w, y0)
    t_point, stats, _, status = point(cfg, system, w, y0)
    ivp_periods = quick.get("ivp_periods", IVP_PERIODS)
    t_mine, y_mine, _ = stretch(cfg, system, w, y0, ivp_periods * period)
    t_ivp, y_ivp, n_ivp = ivp(cfg, assembly, w, y0, ivp_periods * period)
    per_point = (transient + record) / ivp_periods
    diff = float(np.abs(y_mine - y_ivp).max() / np.abs(y_ivp[: system.n_dof]).max())
    print(
        f"one point ({transient} + {record} periods): rubdyn {t_point:.3f} s, {stats[S_RHS]} f-evals, {stats[S_EVENTS]} "
        f"switches, status {status}; solve_ivp {t_ivp * per_point:.1f} s per point (from {ivp_periods} periods, "
        f"{n_ivp} f-evals); ratio {t_ivp * per_point / t_point:.0f}x per point, {t_ivp / t_mine:.0f}x on the same "
        f"stretch; end states differ by {diff:.1e} (relative)"
    )
    lo, hi, step = quick.get("sweep", SWEEP_RPM)
    grid = np.array([rpm_to_speed(cfg, r) for r in np.arange(lo, hi + step / 2, step)])
    start = time.process_time()
    ds = rubdyn.sweep(cfg, speeds=grid, direction="both", workers=1)
    t_sweep = time.process_time() - start
    n_points = 2 * grid.size
    print(
        f"up/down sweep {lo:g}-{hi:g} rpm step {step:g} ({n_points} points): rubdyn {t_sweep:.1f} s "
        f"({t_sweep / n_points:.2f} s per point, transient cut by the steady-state test); solve_ivp at its per-point "
        f"cost {t_ivp * per_point * n_points:.0f} s; regimes {ds.attrs.get('regime_counts')}"
    )
    if not args.quick:
        ross_comparison(base)
    print(load())


if __name__ == "__main__":
    main()
