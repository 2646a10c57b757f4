"""A blade-release event: the shaft speed decided by the torques (docs/theory.md §16).

At the release the unbalance of the fan jumps from its residual value to the
blade-off value (eq. 50). The shaft is then free: its phase and speed are
states, its polar inertia turns under the windmilling torque of the air
against the drag and the rub of every station, and it exchanges torque with
the lateral motion through the unbalance (eq. 53-54), the coupling that can
hold a torque-limited rotor at a resonance (the Sommerfeld effect). The run
starts from the steady state at the release speed (`rubdyn.simulate`) and is
integrated by the same compiled integrator as every other run, on the state
``[q, q', phi, Omega]`` (`rubdyn.model.system.rhs`).

The result is a Dataset on ``time``: the state, speed, phase, the torques,
the station gaps and forces, the rub heat; `event_summary` reads off the
settled windmilling speed (or the resonance it is captured at), the rub
energy and the time spent in each rub regime.
"""

from __future__ import annotations

import math
import threading
import time as _time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numba as nb
import numpy as np
import xarray as xr
from pydantic import ValidationError
from scipy.integrate import trapezoid

from rubdyn import model
from rubdyn.analysis.simulate import STATE_ATTRS, add_node_motion, settled_start
from rubdyn.config import units
from rubdyn.config.checks import as_states, check_callable, check_instance
from rubdyn.config.event import Event, check_event, check_torque_table
from rubdyn.config.limits import MAX_RESULT_BYTES, excited_frequency, min_steps
from rubdyn.config.schema import Config, _format_error, read_pairs_csv
from rubdyn.config.system import reference_factors, unbalance_amount
from rubdyn.errors import ConfigError
from rubdyn.io import provenance
from rubdyn.model.assembly import PRESET_ROTOR
from rubdyn.model.handle import Model, as_model
from rubdyn.model.system import F_LOAD, F_RELEASE
from rubdyn.post import stations
from rubdyn.timeint.args import control_args, method_args
from rubdyn.timeint.integrate import I_T_STATUS, N_INFO, STEPS_PER_PERIOD_MIN, advance, run_counts
from rubdyn.timeint.status import Status, status_message
from rubdyn.timeint.steady import new_stats

CHUNKS = 200  # progress granularity
SAMPLE_ROUNDING = 1e-9  # a time this close (in samples) to a sample instant is on it
#: the last stretch of the run that decides whether the speed has settled: this share of the run ...
SETTLE_SHARE = 0.1
#: ... and at least these many revolutions at the final speed
SETTLE_REVOLUTIONS = 20
#: the speed has settled where it varies by less than this share of its mean over that stretch
SETTLED_SPREAD = 0.01
#: a settled speed this close (relative) to the torque balance is said to be at it (one speed in the verdict)
SAME_SPEED = 1e-3
#: a revolution in contact for at least this share of its samples is a full annular rub
FULL_RUB_SHARE = 0.95
REGIMES = ("no contact", "partial rub", "full annular rub")
#: the quantities of an event's scalar attributes (`rubdyn.config.units.finish`)
EVENT_ATTRIBUTES = {
    **dict.fromkeys(
        ("release_speed", "speed_limit", "natural_speeds", "final_speed", "balance_speed", "settled_speed"), "speed"
    ),
    "captured_near": "speed",
    "torque_table_speed": "speed",
    "torque_table_torque": "torque",
    "inertia": "inertia",
    **dict.fromkeys(("release_time", "release_duration", "sample_step"), "time"),
    **{f"time_{regime.replace(' ', '_')}": "time" for regime in REGIMES},
    "rub_energy": "energy",
}
INTERRUPTED = "interrupted"  # the status of an event stopped by `event`'s ``cancel``: its history so far
#: the model's validity range in speed: up to this factor times the largest of the release speed, the torque
#: table's last speed and the speed where the air torque and the drag balance (docs/theory.md §16). The table
#: holds no data beyond its last row, and a shaft at twice all three has no torque balance in reach and has
#: left every regime the model describes; a run that passes it stops (`Status.SPEED_RANGE`)
SPEED_REACH = 2.0
#: output words per sample of an event's record and result: the state twice (record and dataset), the words
#: of each station (gap, forces, torque, heat, flags and their work arrays), of each node (motion, loads),
#: and the torques, release fraction and time
WORDS_PER_STATE, WORDS_PER_STATION, WORDS_PER_NODE, WORDS_PER_SAMPLE = 2, 12, 4, 16
WORD_BYTES = 8


class EventRun(NamedTuple):
    """An `Event` in normalised numbers (docs/theory.md §1): what the compiled model takes."""

    inertia: float
    release_speed: float
    release_time: float
    release_duration: float
    blade_node: str
    residual: complex
    blade_off: complex
    torque_speeds: np.ndarray
    torque_values: np.ndarray
    drag: tuple[float, float, float]
    duration: float
    dt: float
    speed_limit: float = 0.0  # the top of the validity range (`SPEED_REACH`); 0: none


def _blade(cfg: Config, node: str | None) -> tuple[str, complex]:
    """The blade's rotor node and its residual unbalance (normalised, the sum of the unbalances at that node)."""
    if not cfg.is_general:
        if node not in (None, PRESET_ROTOR):
            raise ConfigError(
                f"event.blade_node = {node!r}: a built-in formulation has one rotor node, {PRESET_ROTOR!r}",
                "blade_node",
            )
        ex, ey = cfg.rotor.unbalance
        return PRESET_ROTOR, complex(ex, ey)
    unb = cfg.unbalance or {}
    # the rotor nodes of the tables, and those that carry an unbalance (a finite-element rotor's, kept physical)
    rotors = [name for name, nd in (cfg.node or {}).items() if nd.part == "rotor"]
    rotors += [u.node for u in unb.values() if u.node not in rotors]
    if node is None:
        node = next(iter(unb.values())).node if unb else rotors[0]
    if node not in rotors:
        raise ConfigError(
            f"event.blade_node = {node!r}: not a rotor node or a node with an unbalance; allowed: {', '.join(rotors)}",
            "blade_node",
        )
    f = reference_factors(cfg)["length"]
    return node, sum((_unbalance_eps(cfg, u) * f for u in unb.values() if u.node == node), 0j)


def _unbalance_eps(cfg: Config, u) -> complex:
    """`Unbalance.eps` with the amount of `unbalance_amount` (the same numbers when ``amount`` is given)."""
    amount, phase = unbalance_amount(cfg, u), math.radians(u.phase)
    return complex(amount * math.cos(phase), amount * math.sin(phase))


def read_torque_csv(path: str | Path) -> tuple[tuple[float, float], ...]:
    """``(speed, torque)`` rows of a CSV file (a header row and ``#`` comments are allowed), checked."""
    if not str(path).strip():
        raise ConfigError("event.torque is empty: give the torque table's CSV file (speed, torque rows)", "torque")
    rows = read_pairs_csv(path, "torque table", ("speed", "torque"))
    try:
        check_torque_table(rows, str(path))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return rows


def normalised_event(cfg: Config, spec: Event) -> EventRun:
    """The event of ``spec`` in normalised numbers, with its torque table read and scaled; ConfigError if incomplete."""
    if cfg.formulation == "paper":
        raise ConfigError(
            "formulation 'paper' cannot run an event: its rows act on the motion relative to the wing "
            "(docs/theory.md §2.1), not on a structure whose energy the shaft exchanges; use 'coupled'",
            "formulation",
        )
    if not spec.has_torque:
        raise ConfigError(
            "the event needs a driving torque: event.torque (a CSV of speed, torque rows), "
            "event.torque_table or event.windmill (or --torque FILE)",
            "torque",
        )
    if spec.release_speed is None:
        raise ConfigError("the event needs a release speed: event.release_speed or --release-speed", "release_speed")
    if spec.torque is not None:
        rows = read_torque_csv(spec.torque)
    elif spec.torque_table is not None:
        rows = spec.torque_table
    else:
        law = spec.windmill
        rows = ((0.0, law.stall_torque), (law.free_speed, 0.0))
    given = units.event_inputs(cfg, spec, np.array(rows, dtype=float))
    w0 = given.release_speed
    node, residual = _blade(cfg, spec.blade_node)
    if spec.blade_off is None:
        blade_off = residual
    else:
        f = reference_factors(cfg)["length"] if cfg.is_general else 1.0
        phase = math.radians(spec.blade_angle)
        blade_off = complex(spec.blade_off * f * math.cos(phase), spec.blade_off * f * math.sin(phase))
    period = 2.0 * math.pi / w0
    release_time, duration = given.release_time, given.duration
    if duration is None:
        raise ConfigError("the event needs a duration: event.duration or --duration", "duration")
    if not release_time < duration:
        raise ConfigError(
            f"event.release_time = {spec.release_time:g} is outside the run: it must be before the end of the run "
            f"(duration {spec.duration:g})",
            "release_time",
        )
    run = EventRun(
        inertia=given.inertia,
        release_speed=w0,
        release_time=release_time,
        release_duration=given.release_duration,
        blade_node=node,
        residual=residual,
        blade_off=blade_off,
        torque_speeds=given.speeds,
        torque_values=given.torques,
        drag=given.drag,
        duration=duration,
        dt=period / spec.samples_per_period,
    )
    return run._replace(speed_limit=speed_limit(run))


def speed_limit(run: EventRun) -> float:
    """The top of the model's validity range in speed (`SPEED_REACH`): where a run stops as out of range."""
    balance = balance_speed(run)
    return SPEED_REACH * max(run.release_speed, float(run.torque_speeds[-1]), balance or 0.0)


def free_parameters(run: EventRun) -> np.ndarray:
    """The profile part of a station row for a free shaft (`rubdyn.model.shaft.profile_block`)."""
    entries = {
        model.P_PROFILE: model.PROFILE_FREE,
        model.P_INERTIA: run.inertia,
        model.P_RELEASE: run.release_time,
        model.P_RELEASE_DURATION: run.release_duration,
        model.P_NODES: run.torque_speeds.size,
        model.P_SPEED_LIMIT: run.speed_limit,
    }
    return model.profile_block(entries, run.torque_speeds, run.torque_values, np.array(run.drag))


def event_system(cfg: Config, run: EventRun, system: model.System | None = None) -> model.System:
    """The model of ``cfg`` with a free shaft (eq. 53) and the blade release in its drive columns (eq. 50).

    ConfigError if the inertia is too small, or if the run does not fit the memory and step budgets
    (`check_event_budget`): every check an event makes before it runs. ``system``: the model's (default built).
    """
    sys = model.build(cfg) if system is None else system
    tail = free_parameters(run)
    rows = model.with_profile(sys.stations, tail)
    T = stations.node_maps(sys)[run.blade_node]
    change = run.blade_off - run.residual
    da = T[0] * change.real + T[1] * change.imag
    db = -T[0] * change.imag + T[1] * change.real
    drive = np.array(sys.arrays.frc)
    Minv = np.linalg.inv(sys.M)
    drive[:, F_RELEASE] = Minv @ da
    drive[:, F_RELEASE + 1] = Minv @ db
    drive[:, F_RELEASE + F_LOAD] = da
    drive[:, F_RELEASE + F_LOAD + 1] = db
    for a, b in ((sys.a, sys.b), (sys.a + da, sys.b + db)):
        own = unbalance_inertia(a, b, Minv)
        if not run.inertia > own:
            raise ConfigError(
                f"event.inertia = {run.inertia:.6g} (normalised) is not above the unbalance's own inertia {own:.6g}: "
                "the polar inertia includes the unbalance mass at its radius (eq. 54)",
                "inertia",
            )
    system = model.System(**{**sys.__dict__, "stations": np.ascontiguousarray(rows), "drive": drive})
    check_event_budget(cfg, run, system)
    return system


def event_samples(run: EventRun) -> int:
    """The samples of an event's record: one every ``dt`` from 0 to the duration."""
    return int(math.floor(run.duration / run.dt + SAMPLE_ROUNDING)) + 1


def event_sample_bytes(system: model.System) -> int:
    """Bytes per sample that an event's record and result hold in memory (`WORDS_PER_STATE` and the others)."""
    nodes = len(stations.node_maps(system)) if stations.is_general(system) else 0
    words = WORDS_PER_STATE * (system.n_state + 2) + WORDS_PER_STATION * system.n_stations
    return WORD_BYTES * (words + WORDS_PER_NODE * nodes + WORDS_PER_SAMPLE)


def check_event_budget(cfg: Config, run: EventRun, system: model.System) -> None:
    """Refuse an event whose record does not fit `MAX_RESULT_BYTES` or whose steps cannot fit ``solver.max_steps``.

    The samples are counted exactly (`event_samples`); the steps from below:
    the integrator's step is at most 1/`STEPS_PER_PERIOD_MIN` of a period at
    the release speed, and no longer than the stability bound of the excited
    modes allows (`rubdyn.config.limits.min_steps`), so a run refused here
    would run out of memory or steps, after minutes or hours. The message
    gives the longest duration that fits.
    """
    scales = units.scales_of(cfg)
    unit = "" if scales.physical else " (1/omega_r)"
    duration = units.said(run.duration, "time", scales, 6) + unit
    speed = units.said(run.release_speed, "speed", scales, 6)
    per_period = round(2.0 * math.pi / run.dt / run.release_speed)
    n = event_samples(run)
    per_sample = event_sample_bytes(system)
    if n * per_sample > MAX_RESULT_BYTES:
        longest = units.said((MAX_RESULT_BYTES // per_sample - 1) * run.dt, "time", scales, 4) + unit
        raise ConfigError(
            f"event.duration = {duration} needs {n:.4g} samples ({per_period} per period at the release "
            f"speed {speed}) and {n * per_sample / 2**30:.4g} GiB of memory; at most {MAX_RESULT_BYTES / 2**30:g} "
            f"GiB: use a duration <= {longest}, fewer event.samples_per_period or a lower release speed",
            "duration",
        )
    s = cfg.solver
    period = 2.0 * math.pi / run.release_speed
    need = max(
        run.duration * STEPS_PER_PERIOD_MIN / period,
        min_steps(s.method, excited_frequency(system.lin, system.frc), run.duration),
    )
    if need > s.max_steps:
        longest = units.said(run.duration * s.max_steps / need, "time", scales, 4) + unit
        raise ConfigError(
            f"event.duration = {duration} needs at least {need:.4g} integration steps (a step spans at "
            f"most 1/{STEPS_PER_PERIOD_MIN:g} of a period at the release speed {speed}, or the stability bound of the "
            f"excited modes), more than solver.max_steps = {s.max_steps}: use a duration <= {longest} "
            "or a larger solver.max_steps",
            "duration",
        )


def unbalance_inertia(a: np.ndarray, b: np.ndarray, Minv: np.ndarray) -> float:
    """The largest ``v . M^-1 v`` over the phase (eq. 54): the inertia the unbalance adds, which ``J`` must exceed.

    ``v = a sin(phi) - b cos(phi)``, so ``v . M^-1 v`` is a quadratic form in
    ``(sin, cos)``; its largest value is the top eigenvalue of that form.
    """
    form = np.array([[a @ Minv @ a, -(a @ Minv @ b)], [-(b @ Minv @ a), b @ Minv @ b]])
    return float(np.linalg.eigvalsh(0.5 * (form + form.T))[-1])


def resolve(cfg: Config, spec: Event | None = None, **fields) -> Event:
    """The event of ``cfg``'s ``[event]`` table (or ``spec``) with the given fields replaced; ConfigError if none."""
    if spec is not None:
        check_instance(spec, Event, "spec", "a rubdyn.config.event.Event (an [event] table) or None")
    base = spec if spec is not None else cfg.event
    given = {k: v for k, v in fields.items() if v is not None}
    if base is None:
        if "inertia" not in given:
            raise ConfigError("the config has no [event] table: give one, or at least event.inertia", "inertia")
        data = {}
    else:
        data = base.model_dump(exclude_none=True)
    data.update(given)
    try:
        spec = Event.model_validate(data)
        check_event(cfg, spec)  # the bounds relative to the config's references, for the replaced fields too
    except ValidationError as exc:
        raise ConfigError(_format_error(exc, prefix="event")) from None
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return spec


def event(
    cfg: Model | Config,
    spec: Event | None = None,
    *,
    state0: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
    cancel: threading.Event | None = None,
    **fields,
) -> xr.Dataset:
    """Integrate a blade-release event (docs/theory.md §16); a Dataset on ``time``.

    ``spec`` (default: the config's ``[event]`` table) with ``fields``
    replaced (``release_speed=``, ``blade_off=``, ``torque=``, ``duration=``, ...).
    The run starts from ``state0`` (``[q, q']``) or from the steady state at
    the release speed under the residual unbalance. A runaway or a numerical
    failure ends the record where it happened (``status`` attribute); what
    was integrated is kept. ``progress(fraction)`` is called as it advances.
    Setting ``cancel`` (a Ctrl-C under `rubdyn.analysis.sweep.InterruptGuard`)
    stops the run at the end of the chunk in progress: the history so far is
    returned, labelled ``status = "interrupted"`` and ``interrupted = 1``.
    ``cfg``: a `rubdyn.Model` (its system is not rebuilt) or a Config.
    """
    held = as_model(cfg)
    cfg = held.config
    check_callable(progress, "progress")
    spec = resolve(cfg, spec, **fields)
    run = normalised_event(cfg, spec)
    system = event_system(cfg, run, held.system)
    n_dof = system.n_dof
    w0 = run.release_speed
    settled = None
    if state0 is not None:
        q0 = as_states(state0, "state0", (2 * n_dof,), f"{2 * n_dof} entries for '{cfg.formulation}'")
        start_from = "state0"
    else:
        q0, start_from, settled = settled_start(held, w0)
    # the steady window ends at phase 0 (`rubdyn.simulate`): the free shaft starts there
    y = np.concatenate([q0, [0.0, w0]])
    y_start = y.copy()
    dt = run.dt
    n = event_samples(run)
    record = np.full((n, y.size), np.nan)
    record[0] = y
    stats = new_stats()
    info = np.zeros(N_INFO)
    method = method_args(cfg.solver.method)
    control = control_args(cfg)
    contact = int(model.contact_mask_cs(y, n_dof, 1.0, 0.0, w0, system.stations))
    # chunk ends: sample instants for progress, and the release's kinks, where the load changes its law
    ends = set(np.linspace(0.0, run.duration, min(CHUNKS, n - 1) + 1)[1:].tolist()) | {run.duration}
    for kink in (run.release_time, run.release_time + run.release_duration):
        if 0.0 < kink < run.duration:
            ends.add(kink)
    t = 0.0
    hstep = -1.0
    status = Status.OK
    wall = _time.perf_counter()
    arrays = system.arrays
    interrupted = False
    for t_end in sorted(ends):
        if cancel is not None and cancel.is_set():
            interrupted = True
            break
        k_a = int(math.ceil(t / dt - SAMPLE_ROUNDING))
        k_b = min(int(math.floor(t_end / dt + SAMPLE_ROUNDING)), n - 1)
        status, t, contact, hstep = advance(
            t, y, contact, hstep, t_end, k_a * dt, dt, record[k_a : k_b + 1], w0, arrays, method, control, stats, info
        )
        if status != Status.OK:
            break
        if progress is not None:
            progress(t_end / run.duration)
    wall = _time.perf_counter() - wall
    status = Status(status)
    if interrupted:  # the samples before the next chunk's first: final, as in the uninterrupted run
        valid = max(1, int(math.ceil(t / dt - SAMPLE_ROUNDING)))
    else:
        valid = n if status == Status.OK else int(np.isfinite(record[:, 0]).sum())
    record = record[:valid]
    return event_dataset(
        cfg, spec, run, system, record, y_start, status, t, info, stats, wall, start_from, settled, interrupted
    )


@nb.njit(cache=True)
def _torque_series(time, states, arrays, per_station, out):
    """Along a record: ``out[k] = (Omega', T_air - T_drag, T_contact, v . q'', rub heat)``, ``per_station[k, j] = (torque, heat)``.

    The same right-hand side as the integrator (`rubdyn.model.system.rhs`), on
    the branch that holds at each sample (`rubdyn.model.contact.contact_mask_cs`).
    The heat is the friction force times the slip velocity ``R Omega + (d x d')/|d|``.
    """
    lin, cols, frc, cin, rows, speeds = arrays
    n = cols.shape[0]
    m = states.shape[1]
    f = np.empty(m)
    for k in range(time.shape[0]):
        y = states[k]
        c, s, w, _ = model.shaft_state(time[k], y, 0.0, rows[0])
        contact = model.contact_mask_cs(y, n, c, s, w, rows)
        model.rhs(time[k], y, contact, 0.0, lin, cols, frc, cin, rows, speeds, f)
        release = model.release_fraction(time[k], rows[0])
        coupling = 0.0
        for i in range(n):
            coupling += model.unbalance_lever(frc, i, F_LOAD, c, s, release) * f[n + i]
        torque = 0.0
        heat = 0.0
        for j in range(rows.shape[0]):
            per_station[k, j, 0] = 0.0
            per_station[k, j, 1] = 0.0
            if (contact >> j) & 1:
                par = rows[j]
                fx, fy = model.contact_force_cs(y, n, c, s, w, par)
                tj = model.contact_torque_cs(y, c, s, fx, fy, par)
                hj = model.contact_heat_cs(y, n, c, s, w, fx, fy, par)
                per_station[k, j, 0] = tj
                per_station[k, j, 1] = hj
                torque += tj
                heat += hj
        out[k, 0] = f[m - 1]
        out[k, 1] = model.free_torque(w, rows[0])
        out[k, 2] = torque
        out[k, 3] = coupling
        out[k, 4] = heat


def torque_record(system: model.System, time: np.ndarray, record: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`_torque_series` of a record: ``(time x 5, time x station x 2)``."""
    out = np.zeros((time.size, 5))
    per = np.zeros((time.size, system.n_stations, 2))
    if time.size:
        _torque_series(np.ascontiguousarray(time), np.ascontiguousarray(record), system.arrays, per, out)
    return out, per


def balance_speed(run: EventRun) -> float | None:
    """The lowest speed above zero where the air torque equals the drag (no rub, no unbalance), or ``None``."""
    par = free_parameters(run)
    grid = np.linspace(0.0, 4.0 * max(run.release_speed, run.torque_speeds.max()), 4001)
    values = np.array([model.free_torque(w, model.profile_row(par)) for w in grid])
    sign = np.flatnonzero(np.sign(values[1:]) != np.sign(values[:-1]))
    if sign.size == 0:
        return None
    k = sign[0]
    return float(grid[k] - values[k] * (grid[k + 1] - grid[k]) / (values[k + 1] - values[k]))


def natural_speeds(system: model.System) -> np.ndarray:
    """Undamped natural frequencies of the linear structure (``Omega/omega_r``), the speeds a 1x unbalance excites."""
    w2 = np.linalg.eigvals(np.linalg.solve(system.M, system.K)).real
    return np.sqrt(np.sort(w2[w2 > 0.0]))


def _resonance_between(natural: np.ndarray, settled: float, balance: float | None) -> float | None:
    """The natural frequency between the settled speed and the torque balance, nearest the settled speed, if any.

    A shaft that settles short of a resonance it would pass on the air and drag
    torques alone is held there by the lateral motion (the Sommerfeld effect).
    """
    if balance is None:
        return None
    lo, hi = sorted((settled, balance))
    between = natural[(natural > lo) & (natural < hi)]
    if between.size == 0:
        return None
    return float(between[np.argmin(abs(between - settled))])


def event_dataset(
    cfg, spec, run, system, record, y_start, status, t_stop, info, stats, wall, start_from, settled, interrupted=False
):
    """Assemble the event record into a Dataset with units and provenance (and the summary in its attributes).

    An ``interrupted`` record (a prefix of the run) has ``status = "interrupted"``
    and a message that says where it stops.
    """
    n_dof = system.n_dof
    time = np.arange(record.shape[0]) * run.dt
    data = {}
    names = system.state_names
    for k, name in enumerate(names):
        data[name] = ("time", record[:, k], {"quantity": "length" if k < n_dof else "velocity"})
    data["phase"] = ("time", record[:, 2 * n_dof], {"quantity": "angle", "long_name": "shaft phase phi (a state)"})
    data["speed"] = ("time", record[:, 2 * n_dof + 1], {"quantity": "speed", "long_name": "shaft speed Omega"})
    torques, per = torque_record(system, time, record)
    tq = {"quantity": "torque"}
    data["acceleration"] = ("time", torques[:, 0], {"quantity": "speed_rate", "long_name": "dOmega/dt (eq. 53)"})
    data["air_torque"] = ("time", torques[:, 1], {**tq, "long_name": "windmilling torque minus drag (eq. 52)"})
    data["rub_torque"] = (
        "time",
        torques[:, 2],
        {**tq, "long_name": "torque of the contact forces on the shaft (eq. 55)"},
    )
    data["unbalance_torque"] = ("time", torques[:, 3], {**tq, "long_name": "torque of the unbalance v . q'' (eq. 54)"})
    data["rub_heat"] = (
        "time",
        torques[:, 4],
        {"quantity": "power", "long_name": "friction power at the stations"},
    )
    data["release_fraction"] = (
        "time",
        np.array([model.release_fraction(t, system.par) for t in time]),
        {"quantity": "dimensionless", "long_name": "share of the blade-off unbalance in place (eq. 50)"},
    )
    rec = model.station_records(system, model.contact_record(system, 0.0, time, record))
    general = stations.is_general(system)
    along = ("time", "station") if general else "time"
    data["gap_x"] = (along, rec["gap_x"], {"quantity": "length", "long_name": "gap d (eq. 1)"})
    data["gap_y"] = (along, rec["gap_y"], {"quantity": "length"})
    data["contact"] = (along, rec["contact"].astype(np.int8), {"long_name": "1 where the contact branch holds"})
    data["normal_force"] = (along, rec["normal_force"], {"quantity": "force", "long_name": "radial normal force"})
    data["force_x"] = (
        along,
        rec["force_x"],
        {"quantity": "force", "long_name": "contact force on the static side"},
    )
    data["force_y"] = (along, rec["force_y"], {"quantity": "force"})
    station_torque = per[:, :, 0] if general else per[:, 0, 0]
    station_heat = per[:, :, 1] if general else per[:, 0, 1]
    data["station_rub_torque"] = (along, station_torque, tq)
    data["station_rub_heat"] = (along, station_heat, {"quantity": "power"})
    coords = {"time": ("time", time, {"quantity": "time"}), "state": ("state", list(names) + ["phase", "speed"])}
    if general:
        add_node_motion(system, record[:, : 2 * n_dof], data, coords)
    data["state_initial"] = ("state", y_start, STATE_ATTRS)
    ds = xr.Dataset(data, coords=coords)
    attrs = provenance(cfg)
    attrs.update(
        {
            "analysis": "event",
            "event_json": spec.model_dump_json(exclude_none=True),
            "torque_table_speed": run.torque_speeds,
            "torque_table_torque": run.torque_values,
            "inertia": run.inertia,
            "release_speed": run.release_speed,
            "release_time": run.release_time,
            "release_duration": run.release_duration,
            "blade_node": run.blade_node,
            "sample_step": run.dt,
            "start_from": start_from,
            "status": status.label,
            **run_counts(stats),
            "wall_time_s": wall,
        }
    )
    if settled is not None:
        attrs["start_regime"] = settled.attrs["regime"]
    where = float(info[I_T_STATUS]) if status != Status.OK else t_stop
    w_stop = float(record[-1, -1]) if record.shape[0] else run.release_speed
    if status == Status.SPEED_RANGE:
        w_stop = run.speed_limit  # the speed it passed (the record's last sample is below it)
    attrs["message"] = status_message(status, where, "ramp", speed=w_stop)
    attrs["speed_limit"] = run.speed_limit
    if status == Status.SPEED_RANGE:
        attrs["message"] += (
            f" (its top: {SPEED_REACH:g} x the largest of the release speed, the torque table's last speed and "
            "the speed where the air torque and the drag balance)"
        )
    attrs["interrupted"] = int(interrupted)
    if interrupted:
        last = float(time[-1]) if time.size else 0.0
        attrs["status"] = INTERRUPTED
        attrs["message"] = f"interrupted at t = {last:.6g} of {run.duration:.6g}: the record is the history so far"
    ds.attrs = attrs
    scales = units.scales_of(cfg)
    ds.attrs.update(event_summary(ds, system, run, scales))
    return units.finish(_with_loads(ds, cfg), scales, EVENT_ATTRIBUTES)


def _with_loads(ds: xr.Dataset, cfg: Config) -> xr.Dataset:
    """The event with the load history of every support (`rubdyn.mount_loads`: ``load_x``, ``load_y``, ``load_magnitude``)."""
    from rubdyn.post.loads import loads_dataset

    if ds.sizes["time"] == 0:
        return ds
    loads = loads_dataset(ds, cfg)
    names = ("load_x", "load_y", "load_magnitude")
    extra = {name: loads[name] for name in names}
    for name in loads.coords:
        if name not in ds.coords and "time" not in loads[name].dims:
            extra[name] = loads[name]
    return ds.assign(extra)


def event_summary(ds: xr.Dataset, system: model.System, run: EventRun, scales: units.Scales) -> dict:
    """The settled speed (or the resonance that holds the shaft), the rub energy, and the time in each rub regime.

    Numbers in normalised units (`rubdyn.config.units.finish` converts them);
    the verdict says speeds and times in the config's own units.
    """
    speed = ds.speed.values
    time = ds.time.values
    out: dict = {}

    def said(w: float) -> str:
        return units.said(w, "speed", scales)

    if speed.size < 2 or ds.attrs.get("status", "ok") != "ok":
        stopped = {"settled": "no", "settled_speed": math.nan, "balance_speed": math.nan, "final_speed": math.nan}
        if speed.size:
            stopped["final_speed"] = float(speed[-1])
        if ds.attrs.get("status", "ok") != "ok":
            stopped["verdict"] = f"the run ended before it could settle: {ds.attrs.get('message', 'no record')}"
        else:
            stopped["verdict"] = "the run is shorter than one sample step: there is no history to settle"
        return {**stopped, **_rub_summary(ds)}
    w_end = float(speed[-1])
    span = max(SETTLE_SHARE * time[-1], SETTLE_REVOLUTIONS * 2.0 * math.pi / max(w_end, 1e-12))
    tail = time >= time[-1] - span
    mean = float(speed[tail].mean())
    spread = float(np.ptp(speed[tail])) / mean if mean > 0 else math.inf
    balance = balance_speed(run)
    natural = natural_speeds(system)
    out["natural_speeds"] = natural
    out["final_speed"] = w_end
    out["balance_speed"] = balance if balance is not None else math.nan
    stationary = spread < SETTLED_SPREAD and time[-1] - time[0] > span
    out["settled"] = "yes" if stationary else "no"
    out["settled_speed"] = mean if stationary else math.nan
    if not stationary:
        stretch = units.said(span, "time", scales, 3)
        out["verdict"] = f"not settled: the speed still moves by {spread:.1%} over the last {stretch}"
    elif (near := _resonance_between(natural, mean, balance)) is not None:
        out["captured_near"] = near
        out["verdict"] = (
            f"captured at {said(mean)}, near the natural frequency {said(near)}: the air and drag torques alone "
            f"balance at {said(balance)} (Sommerfeld effect, docs/theory.md §16)"
        )
    elif balance is not None and abs(mean - balance) <= SAME_SPEED * balance:
        out["verdict"] = f"settled at {said(mean)}, where the air and drag torques balance"
    else:
        out["verdict"] = f"settled at {said(mean)} (the air and drag torques balance at {said(out['balance_speed'])})"
    out.update(_rub_summary(ds))
    return out


def _rub_summary(ds: xr.Dataset) -> dict:
    """The rub energy (the friction heat integrated over the record) and the time in each rub regime (per revolution)."""
    time = ds.time.values
    out: dict = {}
    heat = ds.rub_heat.values
    out["rub_energy"] = float(trapezoid(heat, time)) if heat.size > 1 else 0.0
    contact = ds.contact.values
    if contact.ndim == 2:
        contact = contact.max(axis=1)
    phase = ds.phase.values
    rev = np.floor((phase - phase[0]) / (2.0 * math.pi)).astype(int)
    spent = dict.fromkeys(REGIMES, 0.0)
    dt = float(time[1] - time[0]) if time.size > 1 else 0.0
    for r in np.unique(rev):
        inside = rev == r
        share = float(contact[inside].mean())
        regime = REGIMES[0] if share == 0.0 else REGIMES[2] if share >= FULL_RUB_SHARE else REGIMES[1]
        spent[regime] += dt * int(inside.sum())
    for regime, value in spent.items():
        out[f"time_{regime.replace(' ', '_')}"] = value
    return out


#: the settled window that the fatigue estimate counts: this many whole revolutions at the settled speed
FATIGUE_REVOLUTIONS = 10


def settled_window(ds: xr.Dataset, revolutions: int = FATIGUE_REVOLUTIONS) -> xr.Dataset | None:
    """The last ``revolutions`` whole shaft revolutions of a settled event (one period of its windmilling state), or ``None``."""
    if ds.attrs.get("settled") != "yes":
        return None
    phase = ds.phase.values
    turns = (phase[-1] - phase) / (2.0 * math.pi)
    inside = np.flatnonzero(turns < revolutions)
    if inside.size < 2 or turns[0] < revolutions:
        return None
    # end the window one sample short of a whole number of turns after its start, so that it closes on itself
    return ds.isel(time=slice(int(inside[0]), ds.sizes["time"] - 1))


def event_products(cfg: Config, ds: xr.Dataset, *, diversion_minutes: float | None = None):
    """The groups of an event file and the summary rows: support loads and their envelope, and the diversion damage.

    Returns ``(groups, rows)``: ``groups["envelope"]``, the largest load of each
    support per speed bin (`rubdyn.post.loads.load_envelope`), and with a
    ``[fatigue]`` table ``groups["fatigue"]``: rainflow counts and Miner damage
    of the settled windmilling state, per hour and over the diversion
    (`rubdyn.post.fatigue.fatigue`; docs/theory.md §17 says why a settled
    window extrapolates). ``rows`` say the peak load of each support and when,
    and each support's diversion damage.
    """
    from rubdyn.post.fatigue import fatigue
    from rubdyn.post.loads import load_envelope

    groups: dict[str, xr.Dataset] = {}
    rows: list[tuple[str, str]] = []
    if ds.sizes["time"] < 2:
        return groups, rows
    loads = ds  # the event carries its support loads (`_with_loads`): counted and binned as they are
    physical = units.is_physical(ds)
    unit = f" {loads['load_magnitude'].attrs['units']}" if physical else ""
    magnitude = loads["load_magnitude"].values
    limit = cfg.fatigue.limit_load if cfg.fatigue is not None else None
    for k, support in enumerate(loads.support.values):
        i = int(np.nanargmax(magnitude[:, k]))
        when = float(ds.time.values[i])
        at = f"t = {when:.4g} s" if physical else f"t = {when:.5g}"
        against = "" if limit is None else f", {magnitude[i, k] / limit:.3g} of the limit load {limit:.5g}{unit}"
        rows.append((f"peak load {support}", f"{magnitude[i, k]:.5g}{unit} at {at}{against}"))
    if np.ptp(ds.speed.values) > 0:
        groups["envelope"] = load_envelope(loads)
    if cfg.fatigue is None:
        rows.append(("diversion damage", "no [fatigue] table (an S-N curve of the mounts)"))
        return groups, rows
    window = settled_window(ds)
    if not physical:
        rows.append(("diversion damage", "needs a config in physical units (a time scale in seconds)"))
    elif window is None:
        rows.append(("diversion damage", "the speed has not settled: no windmilling state to extrapolate"))
    else:
        fat = fatigue(window, cfg.fatigue, diversion_minutes, closed=True)
        groups["fatigue"] = fat
        minutes = fat.attrs.get("diversion_minutes", diversion_minutes)
        damage = fat.diversion_damage.values  # support x component
        for k, support in enumerate(fat.support.values):
            j = int(np.nanargmax(damage[k])) if np.isfinite(damage[k]).any() else 0
            component = str(fat.component.values[j])
            rows.append((f"diversion damage {support}", f"{damage[k, j]:.4g} over {minutes:g} min (load {component})"))
    return groups, rows
