"""Speed sweeps (docs/theory.md §6): warm-started up and down chains, and cold grids.

An ``up`` (``down``) sweep visits the speeds in increasing (decreasing) order
and starts every point from the steady end state of the previous one, so a
branch is followed as far as it exists and jumps and hysteresis show; after
a point that ran away or failed, the next one starts afresh
(`rubdyn.model.system.initial_state`). ``cold`` starts every point afresh, all in
parallel. Warm points need a shorter minimum transient
(``solver.warm_transient_periods``); the stroboscopic convergence check and
its extension are the same as for `rubdyn.simulate`.

The up and down chains run side by side in two threads (the compiled driver
releases the GIL); cold points are spread over the cores by numba. A point
that fails is labelled and the sweep goes on; an interrupt stops at the next
finished point and returns what is done (``attrs["interrupted"] = 1``).
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time as _time
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor, wait

import numba
import numpy as np
import xarray as xr

from rubdyn import model
from rubdyn.config import units
from rubdyn.config.checks import check_callable, check_instance, check_speed
from rubdyn.config.limits import MAX_SPEEDS, check_speed_count, check_step_budget, check_sweep_size
from rubdyn.config.schema import Config
from rubdyn.errors import ConfigError, shown
from rubdyn.io import provenance
from rubdyn.model.handle import Model, config_and_system
from rubdyn.post import stations as st
from rubdyn.post.metrics import metric_quantity, window_metrics
from rubdyn.post.spectrum import full_spectrum_lines
from rubdyn.timeint.args import control_args, method_args, steady_args
from rubdyn.timeint.integrate import S_EVENTS, S_STEPS
from rubdyn.timeint.lyapunov import LYAPUNOV_NAMES, Exponent, wanted, window_exponent
from rubdyn.timeint.status import Status, status_message
from rubdyn.timeint.steady import (
    N_RESULT,
    R_STATUS,
    R_T_STATUS,
    R_TRANSIENT,
    new_stats,
    run_batch,
    run_point,
    window_verdict,
)

DIRECTION_CHOICES = ("up", "down", "both", "cold")
KEEP_CHOICES = ("orbits", "spectra")
SPECTRUM_MAX_ORDER = 5.0
STROBE_DOFS = ("rotor_x", "rotor_y", "stator_x", "stator_y", "wing_y")
ERROR_STATUS = "error"  # the status of a point that raised an exception (regime "failed")
# a perturbed start moves every state component by up to its relative level times the state's largest
# component, or times this (one length unit, or one per time unit) when the state is smaller, as at rest
PERTURBATION_FLOOR = 1.0

Progress = Callable[[str, int], None]


#: the quantities of a sweep's scalar attributes (`rubdyn.config.units.finish`)
SWEEP_ATTRIBUTES = {"start": "speed", "stop": "speed", "step": "speed"}


def speed_grid(start: float, stop: float, step: float) -> np.ndarray:
    """Speeds ``start, start + step, ..., stop`` (inclusive within a tenth of a step)."""
    start = check_speed(start, "start")
    stop = check_speed(stop, "stop")
    step = check_speed(step, "step", step=True)
    if stop < start:
        raise ConfigError(f"stop ({stop:g}) must be >= start ({start:g}); direction sets the order", "stop")
    ratio = (stop - start) / step  # inf if the step is too small to divide the range at all
    count = int(math.floor(ratio + 0.1)) + 1 if ratio < 2 * MAX_SPEEDS else ratio + 1
    check_speed_count(count, step)
    count = int(count)
    return np.round(start + step * np.arange(count), 12)


class InterruptGuard:
    """Ctrl-C (SIGINT) as a request to stop that never loses finished work.

    Inside ``with InterruptGuard() as guard``, every Ctrl-C sets ``guard.event``,
    which every `sweep` started inside the block watches (unless given its own
    ``cancel``): the run stops after the points in progress and returns what
    is finished, and the caller writes it.
    A second or later Ctrl-C does not abort that (which would lose every
    finished point); it prints that the finished points are being kept.
    Outside the main thread, or for API use without it, a KeyboardInterrupt
    still stops a sweep at the next finished point.
    """

    FIRST = "interrupted: finishing the points in progress, then writing what is done\n"
    AGAIN = "still finishing the points in progress; what is done will be written (kill the process to drop it)\n"

    _active: list[InterruptGuard] = []

    def __init__(self) -> None:
        self.event = threading.Event()
        self.count = 0
        self._previous = None

    @classmethod
    def active_event(cls) -> threading.Event | None:
        """The event of the innermost guard in force, if any."""
        return cls._active[-1].event if cls._active else None

    def _handle(self, signum, frame) -> None:
        self.count += 1
        self.event.set()
        os.write(2, (self.FIRST if self.count == 1 else self.AGAIN).encode())

    def __enter__(self) -> InterruptGuard:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
            InterruptGuard._active.append(self)
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            InterruptGuard._active.remove(self)
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None


def _directions(direction: str) -> tuple[str, ...]:
    if direction not in DIRECTION_CHOICES:
        raise ConfigError(
            f"direction must be one of {', '.join(DIRECTION_CHOICES)}, got {shown(direction)}", "direction"
        )
    return ("up", "down") if direction == "both" else (direction,)


def _keep(keep: Iterable[str]) -> set[str]:
    if isinstance(keep, str) or not isinstance(keep, Iterable):
        keep = check_instance(keep, (list, tuple, set, frozenset), "keep", f"a list among {', '.join(KEEP_CHOICES)}")
    keep = set(keep)
    unknown = keep - set(KEEP_CHOICES)
    if unknown:
        raise ConfigError(
            f"keep must be among {', '.join(KEEP_CHOICES)}, got {shown(', '.join(sorted(map(str, unknown))))}", "keep"
        )
    return keep


def perturb_state(state: np.ndarray, level: float, seed: tuple[int, ...]) -> np.ndarray:
    """``state`` with each component moved by ``level`` times its scale, in a direction drawn from ``seed``.

    The scale is the state's largest component (at least `PERTURBATION_FLOOR`); the direction is
    uniform in ``[-1, 1]`` per component, the same for the same ``seed`` (docs/theory.md §7.3).
    """
    state = np.asarray(state, dtype=float)
    scale = max(float(np.max(np.abs(state))), PERTURBATION_FLOOR) if state.size else PERTURBATION_FLOOR
    return state + level * scale * np.random.default_rng(seed).uniform(-1.0, 1.0, state.size)


def check_workers(workers: int | None, default: int) -> int:
    """The number of parallel workers: ``None`` is ``default`` (every core), else an integer >= 1."""
    if workers is None:
        return default
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ConfigError(
            f"workers must be an integer >= 1 (omitted: every core, {default}), got {shown(workers)}", "workers"
        )
    return int(workers)


class _Store:
    """Per-point results of a sweep, filled as points finish (thread-safe by disjoint slots)."""

    def __init__(
        self, cfg: Config, system: model.System, speeds: np.ndarray, directions: tuple[str, ...], keep: set[str]
    ):
        self.cfg = cfg
        self.system = system
        self.proj = system.steady_projection
        self.speeds = speeds
        self.directions = directions
        self.keep = keep
        self.perturbation = 0.0  # relative perturbation of every start (`perturb_state`); 0: none
        shape = (len(directions), speeds.size)
        s = cfg.solver
        self.scalars: dict[str, np.ndarray] = {}  # one array per metric, made at its first value (`column`)
        self._columns_lock = threading.Lock()  # the chains of a "both" sweep put points from two threads
        self.text = {
            k: np.full(shape, "not-run" if k == "regime" else "", dtype=object) for k in ("regime", "status", "message")
        }
        self.ints = {
            k: np.zeros(shape, dtype=np.int64)
            for k in ("period_multiple", "transient_periods_used", "n_steps", "n_events", "converged")
        }
        self.floats = {k: np.full(shape, np.nan) for k in ("steady_residual", "wall_time_s", "status_time")}
        n_dof = system.n_dof
        self.general = st.is_general(system)
        # the built-in formulations' DOFs are the first of STROBE_DOFS; a general system names its own
        self.dof_names = system.dof_names if self.general else STROBE_DOFS[:n_dof]
        self.strobe = np.full((*shape, s.record_periods, max(len(STROBE_DOFS), n_dof)), np.nan)
        self.final = np.full((*shape, system.n_state), np.nan)
        self.state_names = system.state_names
        self.n_dof = n_dof
        if self.general:
            # per station and per node (docs/theory.md §14): (direction, speed, station | node)
            self.nodes = list(st.node_maps(system))
            self.per_part = {
                key: np.full((*shape, value.size), np.nan) for key, value in st.empty_metrics(system).items()
            }
            self.text["hardest_station"] = np.full(shape, "", dtype=object)
        if "spectra" in keep:
            order = full_spectrum_lines(
                np.zeros(s.samples_per_period * s.record_periods, complex), s.samples_per_period
            )[0]
            self.order_mask = np.abs(order) <= SPECTRUM_MAX_ORDER + 1e-12
            self.order = order[self.order_mask]
            parts = ("node",) if self.general else ("rotor", "stator")
            width = (len(self.nodes),) if self.general else ()
            self.spectra = {p: np.full((*shape, *width, self.order.size), np.nan, dtype=np.float32) for p in parts}
        if "orbits" in keep:
            self.orbits = np.full((*shape, s.record_periods * s.samples_per_period, n_dof), np.nan, dtype=np.float32)

    def column(self, key: str) -> np.ndarray:
        """The ``(direction, speed)`` array of metric ``key``, made (all NaN) at its first use.

        Made under a lock: two threads that both found it missing would each make one, and the
        value the first wrote into its array would be lost when the second replaced it.
        """
        values = self.scalars.get(key)
        if values is None:
            with self._columns_lock:
                values = self.scalars.get(key)
                if values is None:
                    values = np.full((len(self.directions), self.speeds.size), np.nan)
                    self.scalars[key] = values
        return values

    def put(
        self,
        j: int,
        i: int,
        record: np.ndarray,
        y_final: np.ndarray,
        result: np.ndarray,
        stats: np.ndarray,
        wall: float,
        exponent: Exponent | None = None,
    ) -> None:
        """Store point ``(j, i)``; its Lyapunov exponent is computed here unless given (or not wanted)."""
        cfg = self.cfg
        omega = float(self.speeds[i])
        status_code = Status(int(result[R_STATUS]))
        status = status_code.label
        m, resid, converged = window_verdict(cfg, self.proj, record, y_final, result)
        t0 = result[R_TRANSIENT] * 2.0 * math.pi / omega
        ok = status_code == Status.OK
        if exponent is None and wanted(cfg, ok, converged):
            exponent = window_exponent(cfg, self.system, omega, t0, record, y_final)
        lyapunov = (exponent.value, exponent.spread, exponent.section) if exponent is not None else None
        metrics = window_metrics(
            cfg, omega, t0, record if ok else record[:0], status, converged, system=self.system, lyapunov=lyapunov
        )
        self.text["regime"][j, i] = metrics.pop("regime")
        if self.general:
            self.text["hardest_station"][j, i] = metrics.pop("hardest_station")
            for key, values in self.per_part.items():
                values[j, i] = metrics.pop(key)
        for key, value in metrics.items():
            self.column(key)[j, i] = value
        self.text["status"][j, i] = status
        if not ok:
            cause = None
            if status_code == Status.RUNAWAY:
                cause = model.runaway_cause(cfg, self.system, omega, float(result[R_T_STATUS]), y_final)
            self.text["message"][j, i] = status_message(status_code, result[R_T_STATUS], "sweep", cause=cause)
        elif cfg.formulation == "paper" and model.paper_wing_response(cfg, omega, self.system) is None:
            self.text["message"][j, i] = model.UNBOUNDED_WING
        self.ints["period_multiple"][j, i] = m if converged else 0
        self.ints["converged"][j, i] = int(converged)
        self.ints["transient_periods_used"][j, i] = int(result[R_TRANSIENT])
        self.ints["n_steps"][j, i] = int(stats[S_STEPS])
        self.ints["n_events"][j, i] = int(stats[S_EVENTS])
        self.floats["steady_residual"][j, i] = resid
        self.floats["wall_time_s"][j, i] = wall
        self.floats["status_time"][j, i] = result[R_T_STATUS] if not ok else np.nan
        if not ok:
            return
        self.final[j, i] = y_final
        strobe = record[:: cfg.solver.samples_per_period, : self.n_dof]
        self.strobe[j, i, :, : self.n_dof] = strobe
        if "spectra" in self.keep:
            spp = cfg.solver.samples_per_period
            if self.general:
                motion = st.node_motion(self.system, record)
                z = (motion["displacement_x"] + 1j * motion["displacement_y"]).T
                coeff = full_spectrum_lines(z, spp)[1]
                self.spectra["node"][j, i] = np.abs(coeff[:, self.order_mask])
            for part, cols in () if self.general else (("rotor", (0, 1)), ("stator", (2, 3))):
                coeff = full_spectrum_lines(record[:, cols[0]] + 1j * record[:, cols[1]], spp)[1]
                self.spectra[part][j, i] = np.abs(coeff[self.order_mask])
        if "orbits" in self.keep:
            self.orbits[j, i] = record[:, : self.n_dof]

    def fail(self, j: int, i: int, exc: BaseException, wall: float) -> None:
        """Label point ``(j, i)`` failed by an exception (status ``error``, the exception as its message)."""
        if not self.scalars:  # no point has finished yet: the metrics' variables still have to exist
            empty = window_metrics(
                self.cfg, 1.0, 0.0, np.zeros((0, self.system.n_state)), ERROR_STATUS, False, system=self.system
            )
            del empty["regime"]
            for key in ("hardest_station", *st.STATION_METRICS, *st.NODE_METRICS):
                empty.pop(key, None)
            for key in empty:
                self.column(key)
        self.text["regime"][j, i] = "failed"
        self.text["status"][j, i] = ERROR_STATUS
        self.text["message"][j, i] = f"{ERROR_STATUS}: {type(exc).__name__}: {exc}"
        self.floats["wall_time_s"][j, i] = wall
        with self._columns_lock:  # a column another thread adds later is NaN here already
            columns = list(self.scalars.values())
        for values in columns:
            values[j, i] = np.nan
        for values in getattr(self, "per_part", {}).values():
            values[j, i] = np.nan
        self.final[j, i] = np.nan

    def dataset(self, interrupted: bool, wall: float) -> xr.Dataset:
        dims = ("direction", "speed")
        data: dict[str, tuple] = {}
        for key, values in self.scalars.items():
            quantity = metric_quantity(key)
            attrs = {"quantity": quantity} if quantity else {}
            if key in LYAPUNOV_NAMES:
                attrs["long_name"] = LYAPUNOV_NAMES[key]
            data[key] = (dims, values, attrs)
        for key, values in self.text.items():
            data[key] = (dims, values.astype(str))
        for key, values in self.ints.items():
            data[key] = (dims, values)
        for key, values in self.floats.items():
            data[key] = (dims, values)
        for key, values in getattr(self, "per_part", {}).items():
            part = "station" if key in st.STATION_METRICS else "node"
            data[key] = ((*dims, part), values, {"quantity": metric_quantity(key), "long_name": st.TITLES[key]})
        for k, name in enumerate(self.dof_names):
            data[f"strobe_{name}"] = (
                (*dims, "strobe"),
                self.strobe[..., k],
                {"quantity": "length", "long_name": f"{name} at excitation phase 0"},
            )
        data["state_final"] = ((*dims, "state"), self.final)
        coords = {
            "direction": ("direction", list(self.directions)),
            "speed": ("speed", self.speeds, {"quantity": "speed", "long_name": "shaft speed Omega"}),
            "strobe": ("strobe", np.arange(self.strobe.shape[2])),
            "state": ("state", list(self.state_names)),
        }
        if self.general:
            coords.update(st.station_coords(self.system))
            coords["node"] = ("node", self.nodes, {"long_name": "named node"})
            coords.update(st.static_displacements(self.system))
        if "spectra" in self.keep:
            for part, values in self.spectra.items():
                data[f"{part}_spectrum"] = (
                    (*dims, *(("node",) if part == "node" else ()), "order"),
                    values,
                    {"quantity": "length", "long_name": "full-spectrum line amplitude"},
                )
            coords["order"] = ("order", self.order, {"long_name": "omega/Omega (signed: forward > 0)"})
        if "orbits" in self.keep:
            data["orbit"] = ((*dims, "sample", "dof"), self.orbits, {"quantity": "length"})
            coords["dof"] = ("dof", list(self.dof_names))
            spp = self.cfg.solver.samples_per_period
            coords["sample"] = (
                "sample",
                np.arange(self.orbits.shape[2]),
                {"long_name": f"sample k at phase 2 pi k/{spp}"},
            )
        ds = xr.Dataset(data, coords=coords)
        attrs = provenance(self.cfg)
        regimes, counts = np.unique(self.text["regime"], return_counts=True)
        attrs.update(
            {
                "analysis": "speed sweep",
                "directions": " ".join(self.directions),
                "start": float(self.speeds[0]),
                "stop": float(self.speeds[-1]),
                "step": float(self.speeds[1] - self.speeds[0]) if self.speeds.size > 1 else 0.0,
                "record_periods": self.cfg.solver.record_periods,
                "samples_per_period": self.cfg.solver.samples_per_period,
                "lyapunov": self.cfg.solver.lyapunov,
                "lyapunov_periods": self.cfg.solver.lyapunov_periods or "auto",
                "interrupted": int(interrupted),
                "wall_time_s": wall,
                "regime_counts": ", ".join(f"{r}: {c}" for r, c in zip(regimes, counts)),
            }
        )
        if self.perturbation:
            attrs["start_perturbation"] = self.perturbation
        ds.attrs = attrs
        return units.finish(ds, units.scales_of(self.cfg), SWEEP_ATTRIBUTES)


def _chain(store, j, order, cfg, system, progress, stop) -> None:
    """One warm-started chain over the speed indices ``order``."""
    method, control = method_args(cfg.solver.method), control_args(cfg)
    s = cfg.solver
    warm_steady, cold_steady = steady_args(cfg, system, warm=True), steady_args(cfg, system)
    record = np.zeros((s.record_periods * s.samples_per_period, system.n_state))
    y = None
    free = False
    for i in order:
        if stop.is_set():
            return
        omega = float(store.speeds[i])
        warm = y is not None
        start = _time.perf_counter()
        try:
            if warm and free:
                # the previous point never touched, so it sat on the linear steady state;
                # if the new one does not touch either, that state is exact here too
                linear, touches = model.linear_steady_state(cfg, omega, system)
                state = model.warm_state(cfg, omega, y, system) if touches else linear
            else:
                state = model.warm_state(cfg, omega, y, system) if warm else model.initial_state(cfg, omega, system)
            if store.perturbation:
                state = perturb_state(state, store.perturbation, (int(j), int(i)))
            result = np.zeros(N_RESULT)
            stats = new_stats()
            run_point(
                omega,
                state,
                system.arrays,
                method,
                control,
                warm_steady if warm else cold_steady,
                record,
                result,
                stats,
            )
            store.put(j, i, record, state, result, stats, _time.perf_counter() - start)
        except Exception as exc:  # noqa: BLE001 - any failure of one point is labelled and the chain goes on
            store.fail(j, i, exc, _time.perf_counter() - start)
            y, free = None, False
        else:
            y = state if int(result[R_STATUS]) == Status.OK else None
            free = bool(store.scalars["contact_fraction"][j, i] == 0.0 and store.ints["converged"][j, i])
        if progress is not None:
            progress(store.directions[j], 1)


def _cold(store, j, cfg, system, workers, progress, stop) -> None:
    """Independent starts, in chunks spread over ``workers`` numba threads."""
    steady = steady_args(cfg, system)
    chunk = max(4 * workers, 8)
    previous_threads = numba.get_num_threads()
    numba.set_num_threads(max(1, min(workers, numba.config.NUMBA_NUM_THREADS)))
    previous_chunk = numba.set_parallel_chunksize(1)
    try:
        for lo in range(0, store.speeds.size, chunk):
            if stop.is_set():
                return
            done = _cold_chunk(
                store, j, np.arange(lo, min(lo + chunk, store.speeds.size)), cfg, system, steady, workers
            )
            if progress is not None:
                progress(store.directions[j], done)
    finally:
        numba.set_parallel_chunksize(previous_chunk)
        numba.set_num_threads(previous_threads)


def _exponents(store, run, records, finals, results, workers) -> dict[int, Exponent]:
    """The Lyapunov exponents that the points ``run`` of a cold chunk want, on ``workers`` threads.

    The compiled companion run releases the GIL, so the threads run in parallel.
    """
    cfg = store.cfg
    todo = []
    for k in range(run.size):
        if int(results[k, R_STATUS]) != Status.OK:
            continue
        converged = window_verdict(cfg, store.proj, records[k], finals[k], results[k])[2]
        if wanted(cfg, True, converged):
            todo.append(k)

    def one(k: int) -> Exponent:
        omega = float(store.speeds[run[k]])
        t0 = results[k, R_TRANSIENT] * 2.0 * math.pi / omega
        return window_exponent(cfg, store.system, omega, t0, records[k], finals[k])

    if workers == 1 or len(todo) < 2:
        return {k: one(k) for k in todo}
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return dict(zip(todo, pool.map(one, todo)))


def _cold_chunk(store, j, idx, cfg, system, steady, workers) -> int:
    """One chunk of cold starts, in parallel; a point that raises is labelled failed. Returns the points done."""
    s = cfg.solver
    starts = {}
    for i in idx:
        try:
            starts[int(i)] = model.initial_state(cfg, float(store.speeds[i]), system)
            if store.perturbation:
                starts[int(i)] = perturb_state(starts[int(i)], store.perturbation, (int(j), int(i)))
        except Exception as exc:  # noqa: BLE001 - labelled, the other points go on
            store.fail(j, int(i), exc, 0.0)
    run = np.array(sorted(starts), dtype=np.int64)
    if run.size == 0:
        return idx.size
    omegas = store.speeds[run].astype(float)
    y = np.array([starts[int(i)] for i in run])
    records = np.zeros((run.size, s.record_periods * s.samples_per_period, system.n_state))
    results = np.zeros((run.size, N_RESULT))
    stats = new_stats(run.size)
    start = _time.perf_counter()
    try:
        run_batch(omegas, y, system.arrays, method_args(s.method), control_args(cfg), steady, records, results, stats)
    except Exception as exc:  # noqa: BLE001 - the whole chunk is labelled, the sweep goes on
        wall = (_time.perf_counter() - start) / run.size
        for i in run:
            store.fail(j, int(i), exc, wall)
        return idx.size
    try:
        exponents = _exponents(store, run, records, y, results, workers)
    except Exception:  # noqa: BLE001 - each point then tries its own exponent in `put` and is labelled there
        exponents = {}
    wall = (_time.perf_counter() - start) / run.size
    for k, i in enumerate(run):
        try:
            store.put(j, int(i), records[k], y[k], results[k], stats[k], wall, exponents.get(k))
        except Exception as exc:  # noqa: BLE001
            store.fail(j, int(i), exc, wall)
    return idx.size


def check_sweep(
    cfg: Config,
    speeds: np.ndarray,
    direction: str,
    keep: Iterable[str] = (),
    workers: int | None = None,
    system: model.System | None = None,
) -> None:
    """Refuse, before anything runs, a sweep whose results do not fit in memory or whose slowest
    point cannot finish inside ``solver.max_steps`` (`rubdyn.config.limits`)."""
    directions = _directions(direction)
    keep = _keep(keep)
    system = model.build(cfg) if system is None else system
    workers = check_workers(workers, numba.config.NUMBA_NUM_THREADS)
    s = cfg.solver
    speeds = np.asarray(speeds, dtype=float)
    buffers = max(4 * workers, 8) if "cold" in directions else len(directions)
    check_sweep_size(speeds.size, len(directions), s.record_periods, s.samples_per_period, system.n_dof, keep, buffers)
    if speeds.size:
        # the slowest point is the longest run: a cold start unless it ends a down chain
        warm = directions == ("down",) and speeds.size > 1
        periods = (s.warm_transient_periods if warm else s.transient_periods) + s.record_periods
        check_step_budget(s.method, system.lin, system.frc, float(speeds.min()), periods, s.max_steps)


def sweep(
    cfg: Model | Config,
    start: float = 0.2,
    stop: float = 2.0,
    step: float = 0.01,
    direction: str = "both",
    *,
    speeds: Iterable[float] | None = None,
    workers: int | None = None,
    keep: Iterable[str] = (),
    progress: Progress | None = None,
    cancel: threading.Event | None = None,
    _perturbation: float = 0.0,
) -> xr.Dataset:
    """Sweep the speed ``Omega/omega_r`` from ``start`` to ``stop`` by ``step`` (or over ``speeds``).

    ``direction``: ``up``, ``down``, ``both`` (up and down, side by side) or
    ``cold``. ``keep``: ``"spectra"`` stores each point's rotor and stator
    full spectrum (orders ``|omega/Omega| <= 5``), ``"orbits"`` the recorded
    samples. ``progress(direction, n)`` is called as points finish. Setting
    ``cancel`` (default: the event of an `InterruptGuard` in force) stops at
    the next finished point, as a KeyboardInterrupt does; either way the result holds the finished
    points and ``attrs["interrupted"] = 1`` if any was not run. ``_perturbation`` (private, for
    robustness checks): move every start by this relative level (`perturb_state`).
    Returns a Dataset on ``(direction, speed)``; see the README for its variables.
    ``cfg``: a `rubdyn.Model` (its system is not rebuilt) or a Config.
    """
    check_callable(progress, "progress")
    if speeds is None:
        grid = speed_grid(start, stop, step)
    else:
        if isinstance(speeds, np.ndarray):
            values = speeds.ravel().tolist()
        else:
            values = list(speeds) if isinstance(speeds, Iterable) and not isinstance(speeds, str) else [speeds]
        grid = np.array([check_speed(v, "speeds") for v in values], dtype=float)
        if grid.size == 0:
            raise ConfigError("speeds is empty: give at least one speed Omega/omega_r > 0", "speeds")
    directions = _directions(direction)
    keep = _keep(keep)
    workers = check_workers(workers, numba.config.NUMBA_NUM_THREADS)
    cfg, system = config_and_system(cfg, grid)  # a ROSS rotor's bearings and gyroscopics exact at every sweep speed
    check_sweep(cfg, grid, direction, keep, workers, system)
    store = _Store(cfg, system, grid, directions, keep)
    store.perturbation = float(_perturbation)
    stop_event = cancel if cancel is not None else InterruptGuard.active_event() or threading.Event()
    begin = _time.perf_counter()
    interrupted = False
    tasks = []
    for j, d in enumerate(directions):
        if d == "cold":
            tasks.append((_cold, (store, j, cfg, system, workers, progress, stop_event)))
        else:
            order = np.arange(grid.size) if d == "up" else np.arange(grid.size)[::-1]
            tasks.append((_chain, (store, j, order, cfg, system, progress, stop_event)))
    try:
        if len(tasks) == 1 or workers == 1:
            for fn, args in tasks:
                fn(*args)
        else:
            with ThreadPoolExecutor(max_workers=min(workers, len(tasks))) as pool:
                futures = [pool.submit(fn, *args) for fn, args in tasks]
                try:
                    pending = set(futures)
                    while pending:
                        _, pending = wait(pending, timeout=0.2)
                except KeyboardInterrupt:
                    stop_event.set()
                    wait(futures)
                    interrupted = True
                for f in futures:
                    f.result()
    except KeyboardInterrupt:
        stop_event.set()
        interrupted = True
    if stop_event.is_set() and (store.text["regime"] == "not-run").any():
        interrupted = True
    return store.dataset(interrupted, _time.perf_counter() - begin)
