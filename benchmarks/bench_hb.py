"""Benchmark: a harmonic-balance branch with stability against the time-integration sweep it replaces.

In the same run, for each formulation asked for:

- the HB branch from 0.2 to 2.0 (``--harmonics``, default 10) with Floquet
  stability, on one core (``OPENBLAS_NUM_THREADS=1``, one numba thread);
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

The sweep is `rubdyn.sweep` with one worker (up and down chains one after
the other); without that module, a plain warm-started loop over
`rubdyn.simulate` (`time_integration_sweep`, the one place to change).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: small dense systems, one core
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402

import rubdyn  # noqa: E402
import rubdyn.hb.continuation as cont  # noqa: E402
from rubdyn.hb import problem as hb  # noqa: E402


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
    args = parser.parse_args()
    numba.set_num_threads(1)
    print(
        f"rubdyn {rubdyn.__version__}; one core (OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}, "
        f"numba threads {numba.get_num_threads()})"
    )
    forms = ["rotor-stator", "paper", "coupled"] if args.formulation == "all" else [args.formulation]
    for form in forms:
        run(form, args)
    if "paper" in forms:
        print(
            "\nnote: paper formulation run with wing zeta = 0.02 (undamped, its branch stops at the 0.730 resonance)."
        )


if __name__ == "__main__":
    main()
