"""Small ensembles of perturbed starts at the points of a sweep that do not settle (docs/theory.md §7.3).

A point whose response does not settle (chaotic, quasi-periodic, undetermined,
or one that ran away) has no single amplitude: its window maximum is a random
variable of the attractor, and next to the dry-whip boundary whether it runs
away at all depends on the start. `ensemble` reruns such points from starts
perturbed at a relative `ENSEMBLE_LEVEL`: each extra member follows the sweep's
chain from the first point of a stretch that does not settle, warm-starting
from its own end states, until it settles on the same orbit as the sweep
again (`MERGE_TOLERANCE`); everywhere else it is the sweep's own point.
The sweep itself is member 0 and is never changed.
"""

from __future__ import annotations

import time as _time
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
import xarray as xr

from rubdyn import model
from rubdyn.analysis.sweep import _Store, check_workers, perturb_state
from rubdyn.io import config_from_dataset
from rubdyn.model.system import system_for
from rubdyn.timeint.args import control_args, method_args, steady_args
from rubdyn.timeint.status import Status
from rubdyn.timeint.steady import N_RESULT, R_STATUS, new_stats, run_point

ENSEMBLE_MEMBERS = 5  # the sweep's own trajectory and four perturbed starts
ENSEMBLE_LEVEL = 1e-9  # relative size of the perturbation of a member's start
ENSEMBLE_SEED = 26  # the members' perturbations are drawn from (this, member, direction, speed index)
MERGE_TOLERANCE = 1e-6  # a settled member has rejoined the sweep's orbit: max |rotor| equal to this share
MEMBER_DIM = "member"


def _settled(ds: xr.Dataset, j: int, i: int) -> bool:
    return bool(ds.converged.values[j, i] == 1) and str(ds.status.values[j, i]) == "ok"


def _merged(main: xr.Dataset, store: _Store, j: int, i: int) -> bool:
    """Whether the member's point ``(j, i)`` is back on the sweep's own orbit (both settled, or both ran away)."""
    regime = str(store.text["regime"][0, i])
    if regime == "runaway":
        return str(main.regime.values[j, i]) == "runaway"
    if not (store.ints["converged"][0, i] == 1 and _settled(main, j, i)):
        return False
    if store.ints["period_multiple"][0, i] != main.period_multiple.values[j, i]:
        return False
    mine, theirs = store.scalars["rotor_max"][0, i], float(main.rotor_max.values[j, i])
    return bool(abs(mine - theirs) <= MERGE_TOLERANCE * max(abs(mine), abs(theirs)))


def _member_chain(main: xr.Dataset, cfg, system, store: _Store, j: int, member: int, level: float) -> int:
    """One perturbed member along the sweep's direction ``j``; returns the points it ran."""
    speeds = main.speed.values
    order = np.arange(speeds.size) if main.direction.values[j] == "up" else np.arange(speeds.size)[::-1]
    s = cfg.solver
    method, control = method_args(s.method), control_args(cfg)
    warm_steady, cold_steady = steady_args(cfg, system, warm=True), steady_args(cfg, system)
    record = np.zeros((s.record_periods * s.samples_per_period, system.n_state))
    finals = main.state_final.values[j]
    active, y, ran = False, None, 0
    for pos, i in enumerate(order):
        omega = float(speeds[i])
        if not active:
            if _settled(main, j, i):
                continue
            # branch off the sweep: the start the sweep's chain had at this point
            prev = order[pos - 1] if pos else None
            ok = prev is not None and str(main.status.values[j, prev]) == "ok"
            y = finals[prev] if ok else None
            active = True
        warm = y is not None
        state = model.warm_state(cfg, omega, y, system) if warm else model.initial_state(cfg, omega, system)
        state = perturb_state(state, level, (ENSEMBLE_SEED, member, j, int(i)))
        result, stats = np.zeros(N_RESULT), new_stats()
        start = _time.perf_counter()
        run_point(
            omega, state, system.arrays, method, control, warm_steady if warm else cold_steady, record, result, stats
        )
        store.put(0, int(i), record, state, result, stats, _time.perf_counter() - start)
        ran += 1
        y = state if int(result[R_STATUS]) == Status.OK else None
        if _merged(main, store, j, int(i)):
            active, y = False, None
    return ran


def _fill(member: xr.Dataset, main: xr.Dataset) -> xr.Dataset:
    """The member's points, the sweep's own where the member did not run."""
    own = member.regime != "not-run"
    out = main.copy()
    for name, var in member.data_vars.items():
        if name in main and main[name].dims == var.dims:
            out[name] = xr.where(own, var, main[name])
    return out


def ensemble(
    ds: xr.Dataset,
    members: int = ENSEMBLE_MEMBERS,
    level: float = ENSEMBLE_LEVEL,
    workers: int | None = None,
) -> xr.Dataset:
    """The sweep ``ds`` (up and/or down chains) as ``members`` trajectories, on a leading ``member`` axis.

    Member 0 is ``ds``; the others rerun its points that do not settle from starts perturbed by
    ``level`` (see the module doc) and equal ``ds`` elsewhere. ``ensemble_run`` is 1 where a member
    ran its own point. Every per-point variable of ``ds`` is kept (spectra too, if ``ds`` has them).
    """
    cfg = config_from_dataset(ds)
    speeds = ds.speed.values
    system = system_for(cfg, speeds)
    keep = {k for k, var in (("spectra", "rotor_spectrum"), ("orbits", "orbit")) if var in ds}
    workers = check_workers(workers, numba.config.NUMBA_NUM_THREADS)
    tasks = [(m, j) for m in range(1, members) for j in range(ds.direction.size)]
    stores = {task: _Store(cfg, system, speeds, (str(ds.direction.values[task[1]]),), keep) for task in tasks}

    def run(task):
        m, j = task
        return _member_chain(ds, cfg, system, stores[task], j, m, level)

    if workers == 1 or len(tasks) < 2:
        for task in tasks:
            run(task)
    else:
        with ThreadPoolExecutor(max_workers=min(workers, len(tasks))) as pool:
            list(pool.map(run, tasks))
    main = ds.drop_vars([v for v in ds.data_vars if "direction" not in ds[v].dims])
    out = [main.assign(ensemble_run=(("direction", "speed"), np.zeros((ds.direction.size, speeds.size), int)))]
    for m in range(1, members):
        parts = []
        for j in range(ds.direction.size):
            store = stores[(m, j)]
            member = store.dataset(False, 0.0) if store.scalars else None
            part = main.isel(direction=[j])
            if member is not None:
                part = _fill(member.drop_vars([v for v in member.data_vars if v not in part]), part)
                ran = (member.regime != "not-run").astype(int)
            else:
                ran = xr.zeros_like(part.converged)
            parts.append(part.assign(ensemble_run=ran))
        out.append(xr.concat(parts, dim="direction"))
    result = xr.concat(out, dim=MEMBER_DIM, coords="minimal", compat="override", join="override")
    result = result.assign_coords({MEMBER_DIM: np.arange(members)})
    result.attrs = dict(ds.attrs)
    result.attrs.update({"ensemble_members": members, "ensemble_level": level})
    return result
