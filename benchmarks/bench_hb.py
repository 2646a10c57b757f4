"""Benchmark: a harmonic-balance branch with stability against the time-integration sweep it replaces.

First (and alone with ``--parts``) the README's case,
``rubdyn hb examples/coupled.toml --start 0.2 --stop 2.0 --harmonics 20``: the
wall and CPU time of the branch split into its parts (residual and AFT, the
Jacobian, the linear solves of the corrector and of the tangents, the
Newton corrector as a whole, the Floquet stability), the number of
corrector solves, points and rejected steps, the densest stretch of the
branch (the folds near the wing mode) and the machine load before and after.
The solvers hold BLAS to one thread themselves (`rubdyn.hb.stability.solver_threads`).

Then, in the same run, for each formulation asked for:

- the HB branch from 0.2 to 2.0 (``--harmonics``, default 20) with Floquet
  stability, on one core (one BLAS thread inside the solvers, one numba thread);
- a warm-started time-integration sweep of the same range (each speed starts
  from the previous final state, the default transient and steady-state
  detection), on one core, with step ``--step`` (default 0.01; the paper's
  0.001 with ``--paper-step``), up, and down with ``--both``.

Prints: branch points, wall time with and without the stability part, the
sweep time and its number of periodic points, the speed-up (whole sweep and
per periodic point), the HB-vs-sweep agreement of max |rotor| where the
sweep is periodic and the branch stable, Newton's convergence (residual
history of one corrector solve) and the harmonic-count check (max
amplitudes with twice the harmonics).

    python benchmarks/bench_hb.py                        # rotor-stator, step 0.01 (about a minute)
    python benchmarks/bench_hb.py --formulation all --both
    python benchmarks/bench_hb.py --paper-step           # step 0.001 (several minutes)
    python benchmarks/bench_hb.py --quick                # 0.2..2.0, step 0.05, smoke run
    python benchmarks/bench_hb.py --parts                # the README case and its parts only (about 15 s)

The sweep is `rubdyn.sweep` with one worker (up and down chains one after
the other); without that module, a plain warm-started loop over
`rubdyn.simulate` (`time_integration_sweep`, the one place to change).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import time
from pathlib import Path

import numba
import numpy as np

import rubdyn
import rubdyn.hb.continuation as cont
from rubdyn.hb import problem as hb

README_CASE = Path(__file__).resolve().parents[1] / "examples" / "coupled.toml"
DENSE_WINDOW = 0.05  # width of the speed windows in which points are counted


class PartTimer:
    """Wall and CPU time spent in named functions, by wrapping them for the ``with`` block (restored after).

    Each entry is ``(name, owner, attribute)``; the total of a part counts
    its outermost calls only, so a part that calls itself is not counted twice.
    """

    def __init__(self, parts):
        self.parts = parts
        self.total = {name: 0.0 for name, _, _ in parts}
        self.cpu = {name: 0.0 for name, _, _ in parts}
        self.calls = {name: 0 for name, _, _ in parts}

    def _wrap(self, name, func):
        depth = [0]

        def timed(*args, **kwargs):
            depth[0] += 1
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                return func(*args, **kwargs)
            finally:
                depth[0] -= 1
                if depth[0] == 0:
                    self.total[name] += time.perf_counter() - t0
                    self.cpu[name] += time.process_time() - c0
                    self.calls[name] += 1

        return timed

    @contextlib.contextmanager
    def active(self):
        saved = [(owner, attr, getattr(owner, attr)) for _, owner, attr in self.parts]
        try:
            for (name, owner, attr), (_, _, func) in zip(self.parts, saved):
                setattr(owner, attr, self._wrap(name, func))
            yield self
        finally:
            for owner, attr, func in saved:
                setattr(owner, attr, func)


def readme_case_parts(harmonics: int = 20) -> None:
    """The README's coupled branch (0.2..2.0, ``harmonics``), timed as a whole and by parts, with the load."""
    from rubdyn.config.schema import load_config

    cfg = load_config(README_CASE)
    rubdyn.continuation(cfg, 1.5, 1.6, harmonics=harmonics)  # compile / load the caches outside the timings
    linalg = np.linalg
    timer = PartTimer(
        [
            ("residual + AFT", hb.HarmonicBalance, "evaluation"),
            ("Jacobian", hb.Evaluation, "jacobians"),
            ("corrector solves", linalg, "solve"),
            ("tangents", cont, "_null_vector"),
            ("Newton corrector", cont, "correct"),
        ]
    )
    load0 = os.getloadavg()
    t0, c0 = time.perf_counter(), time.process_time()
    with timer.active():
        ds = rubdyn.continuation(cfg, 0.2, 2.0, harmonics=harmonics)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    load1 = os.getloadavg()
    a = ds.attrs
    speeds = ds.speed.values
    edges = np.arange(0.2, 2.0 + DENSE_WINDOW, DENSE_WINDOW)
    counts, _ = np.histogram(speeds, bins=edges)
    k = int(np.argmax(counts))
    print(f"== README case: rubdyn hb examples/coupled.toml --start 0.2 --stop 2.0 --harmonics {harmonics} ==")
    print(
        f"load average before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}"
    )
    print(
        f"branch: {a['n_points']} points, {a['n_rejected_steps']} rejected steps, {a['n_corners']} corners, "
        f"{a['n_fold']} folds; densest {DENSE_WINDOW:g}-wide speed window [{edges[k]:.2f}, {edges[k + 1]:.2f}): "
        f"{counts[k]} points"
    )
    print(f"  {'whole branch':18s} {wall:8.2f} s wall {cpu:8.2f} s CPU  (the difference: waiting for a core)")
    for name in ("Newton corrector", "residual + AFT", "Jacobian", "corrector solves", "tangents"):
        indent = "    " if name in ("residual + AFT", "Jacobian", "corrector solves") else "  "
        print(
            f"{indent}{name:18s} {timer.total[name]:8.2f} s wall {timer.cpu[name]:8.2f} s CPU  ({timer.calls[name]} calls)"
        )
    print(f"  {'stability':18s} {a['stability_time_s']:8.2f} s wall                (Floquet, {a['n_points']} points)")
    rest = wall - timer.total["Newton corrector"] - timer.total["tangents"] - a["stability_time_s"]
    print(f"  {'other':18s} {rest:8.2f} s wall                (first point, orbit measures, bifurcations, dataset)")


def time_integration_sweep(cfg: rubdyn.Config, start: float, stop: float, step: float, both: bool) -> list[dict]:
    """The warm-started sweep (`rubdyn.sweep`, one worker), or a plain loop over `rubdyn.simulate` without it.

    Returns one record per point: speed, max |rotor|, whether it is periodic with the forcing period.
    """
    try:
        from rubdyn.analysis.sweep import sweep
    except ImportError:
        sweep = None
    if sweep is not None:
        ds = sweep(cfg, start, stop, step, "both" if both else "up", workers=1)
        out = []
        for d in ds.direction.values:
            sel = ds.sel(direction=d)
            for i in range(sel.sizes["speed"]):
                out.append(
                    {
                        "speed": float(sel.speed[i]),
                        "rotor_max": float(sel.rotor_max[i]),
                        "periodic": bool(int(sel.converged[i]) and int(sel.period_multiple[i]) == 1),
                    }
                )
        return out
    speeds = np.round(np.arange(start, stop + 0.5 * step, step), 9)
    out = []
    for order in [speeds, speeds[::-1]] if both else [speeds]:
        state = None
        for w in order:
            run_ = rubdyn.simulate(cfg, float(w), state0=state)
            ok = run_.attrs["status"] == "ok"
            state = run_.state_final.values if ok else None
            out.append(
                {
                    "speed": float(w),
                    "rotor_max": run_.attrs["rotor_max"],
                    "periodic": bool(
                        ok and run_.attrs["steady_converged"] and run_.attrs["steady_period_multiple"] == 1
                    ),
                }
            )
    return out


def agreement(branch, sweep: list[dict]) -> tuple[float, float, float, int]:
    """Relative difference of max |rotor| between periodic sweep points and the stable branch at their speed.

    The branch is interpolated linearly on each stable stretch crossing the
    speed; of several, the one closest to the sweep's amplitude is taken.
    Returns (median, 90th percentile, max, number of points compared).
    """
    w = branch.speed.values
    r = branch.rotor_max.values
    stable = branch.stable.values.astype(bool)
    diffs = []
    for p in sweep:
        if not p["periodic"]:
            continue
        cands = []
        for i in range(w.size - 1):
            if stable[i] and stable[i + 1] and (w[i] - p["speed"]) * (w[i + 1] - p["speed"]) <= 0 and w[i] != w[i + 1]:
                u = (p["speed"] - w[i]) / (w[i + 1] - w[i])
                cands.append((1 - u) * r[i] + u * r[i + 1])
        if cands:
            best = min(cands, key=lambda v: abs(v - p["rotor_max"]))
            diffs.append(abs(best - p["rotor_max"]) / p["rotor_max"])
    if not diffs:
        return math.nan, math.nan, math.nan, 0
    return float(np.median(diffs)), float(np.percentile(diffs, 90)), float(np.max(diffs)), len(diffs)


def newton_history(cfg: rubdyn.Config, harmonics: int) -> list[float]:
    """Residuals of Newton's method at 1.6 (coupled: 2.0) from a 0.1 % perturbation of the rubbing orbit."""
    ds = rubdyn.harmonic_balance(
        cfg, 1.6 if cfg.formulation != "coupled" else 2.0, harmonics=harmonics, stability="none"
    )
    prob = hb.make_problem(cfg, harmonics)
    Q = hb.coefficients(ds)
    rng = np.random.default_rng(1)
    Q0 = Q + 1e-3 * np.abs(Q).max() * rng.normal(size=Q.shape) * (Q != 0)
    return list(hb.newton(prob, Q0, ds.attrs["speed"], line_search=False, tol=1e-14).residuals)


def run(formulation: str, args) -> None:
    # the paper's undamped wing is unbounded at 0.730 (the branch would stop there) and never settles
    # in a sweep: give it the damping of a real wing
    wing = dict(zeta=0.02) if formulation == "paper" else {}
    cfg = rubdyn.Config(formulation=formulation, wing=wing)
    start, stop = 0.2, 2.0
    step = 0.001 if args.paper_step else (0.05 if args.quick else args.step)
    # compile / load the caches outside the timings
    rubdyn.continuation(cfg, 1.5, 1.6, harmonics=args.harmonics)
    time_integration_sweep(cfg, 1.5, 1.6, 0.05, args.both)

    t0 = time.perf_counter()
    branch = rubdyn.continuation(cfg, start, stop, harmonics=args.harmonics, stability="floquet")
    t_branch = time.perf_counter() - t0
    t_stab = branch.attrs["stability_time_s"]
    t0 = time.perf_counter()
    points = time_integration_sweep(cfg, start, stop, step, args.both)
    t_sweep = time.perf_counter() - t0
    n_sweep = len(points)
    n_periodic = sum(p["periodic"] for p in points)
    med, p90, worst, n_cmp = agreement(branch, points)
    a = branch.attrs
    print(f"\n== {formulation}{' (wing zeta 0.02)' if wing else ''} ==")
    print(
        f"HB branch {start:g}..{stop:g}, {args.harmonics} harmonics: {a['n_points']} points ({a['n_rejected_steps']} rejected steps), "
        f"{a['stop_reason']}"
    )
    print(f"  wall time with stability   {t_branch:8.3f} s   ({t_branch / a['n_points'] * 1e3:.2f} ms/point)")
    print(f"  of which Floquet stability {t_stab:8.3f} s")
    print(
        f"  bifurcations: {a['n_fold']} folds, {a['n_branch_point']} branch points, {a['n_period_doubling']} period doublings, "
        f"{a['n_neimark_sacker']} Neimark-Sacker; stable share {100 * branch.stable.values.mean():.1f} %"
    )
    directions = "up + down" if args.both else "up"
    print(f"time-integration sweep, step {step:g} ({directions}): {n_sweep} points, {n_periodic} periodic")
    print(f"  wall time                  {t_sweep:8.3f} s   ({t_sweep / n_sweep * 1e3:.1f} ms/point)")
    print(f"speed-up, branch vs sweep:   {t_sweep / t_branch:8.1f} x  (whole range)")
    if n_periodic:
        print(f"speed-up per periodic point: {t_sweep / n_periodic / (t_branch / a['n_points']):8.1f} x")
    print(
        f"max |rotor| HB vs sweep where periodic and HB stable: median {med:.2e}, 90 % {p90:.2e}, max {worst:.2e} "
        f"({n_cmp} points; the largest are coexisting solutions or stability misjudged at {args.harmonics} harmonics)"
    )
    hist = newton_history(cfg, args.harmonics)
    print("Newton residuals from a 0.1 % perturbation: " + " ".join(f"{r:.1e}" for r in hist))
    pairs = [(x, y) for x, y in zip(hist[:-1], hist[1:]) if x < 1e-2 and y > 1e-14]
    if pairs:
        print("  r_{k+1} / r_k^2 in the basin: " + " ".join(f"{y / (x * x):.2g}" for x, y in pairs))
    if not args.quick:
        t0 = time.perf_counter()
        checked = cont.add_harmonic_check(branch.copy(), hb.make_problem(cfg, args.harmonics))
        t_check = time.perf_counter() - t0
        ch = checked.max_amplitude_change.values
        st = checked.stable.values.astype(bool)
        print(
            f"harmonics {args.harmonics} -> {checked.attrs['harmonic_check_harmonics']} ({t_check:.1f} s): max amplitude change "
            f"median {np.nanmedian(ch):.1e}, max {np.nanmax(ch):.1e} (stable points: median {np.nanmedian(ch[st]):.1e}, "
            f"max {np.nanmax(ch[st]):.1e}); {checked.attrs['harmonic_check_failed_points']} points not re-solved"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--formulation", default="rotor-stator", choices=["rotor-stator", "paper", "coupled", "all"])
    parser.add_argument("--harmonics", type=int, default=20)
    parser.add_argument("--step", type=float, default=0.01, help="sweep step (default 0.01)")
    parser.add_argument("--paper-step", action="store_true", help="sweep with the paper's step 0.001")
    parser.add_argument("--both", action="store_true", help="sweep up and down")
    parser.add_argument("--quick", action="store_true", help="sweep step 0.05, no harmonic check")
    parser.add_argument("--parts", action="store_true", help="only the README case, timed by parts")
    args = parser.parse_args()
    numba.set_num_threads(1)
    from threadpoolctl import threadpool_info

    blas = sorted({lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"})
    print(
        f"rubdyn {rubdyn.__version__}; BLAS threads outside the HB solvers {blas} (1 inside), "
        f"numba threads {numba.get_num_threads()}, {os.cpu_count()} cores"
    )
    readme_case_parts()
    if args.parts:
        return
    forms = ["rotor-stator", "paper", "coupled"] if args.formulation == "all" else [args.formulation]
    for form in forms:
        run(form, args)
    if "paper" in forms:
        print(
            "\nnote: paper formulation run with wing zeta = 0.02 (undamped, its branch stops at the 0.730 resonance)."
        )


if __name__ == "__main__":
    main()
