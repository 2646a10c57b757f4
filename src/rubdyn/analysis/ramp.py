"""Speed ramps: windmilling run-down and run-up transients (docs/theory.md §11).

After a fan-blade-off the engine spools down to its windmilling speed; the
rub is then a transient, not a steady state. Here the shaft speed is a
given function of time (`rubdyn.config.schema.RampProfile`), the shaft phase is
``phi = int Omega dt`` and the unbalance load is ``eps_m (Omega^2 - i Omega') e^{i phi}``
(`rubdyn.model.system.rhs`): the same model and the same compiled integrator as a
steady response, with the profile stored in the parameter vector
(`rubdyn.model.shaft.speed_at`). The record is sampled on a uniform time grid; the
waterfall and the speed envelope are in `rubdyn.post.waterfall`.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from pathlib import Path

import numba as nb
import numpy as np
import xarray as xr

from rubdyn import model
from rubdyn.analysis.simulate import STATE_ATTRS, add_node_motion, settled_start
from rubdyn.config import units
from rubdyn.config.checks import as_states, check_callable, check_flag, check_instance, check_number
from rubdyn.config.schema import Config, RampProfile, ramp_profile, read_pairs_csv
from rubdyn.errors import ConfigError, shown
from rubdyn.io import provenance
from rubdyn.model.handle import Model, as_model
from rubdyn.post import stations
from rubdyn.timeint.args import control_args, method_args
from rubdyn.timeint.integrate import (
    I_T_BELOW,
    I_T_STATUS,
    N_INFO,
    advance,
    run_counts,
)
from rubdyn.timeint.status import Status, status_message
from rubdyn.timeint.steady import new_stats

SAMPLES_PER_PERIOD = 32  # default output sampling, per period at the highest speed
MIN_SAMPLES_PER_PERIOD = 4  # the coarsest sampling of a record, per period at the highest speed
MAX_RECORD_SAMPLES = 50_000_000  # the most samples a record holds (8 bytes each per state variable)
CHUNKS = 200  # progress granularity


#: the quantities of a ramp's scalar attributes (`rubdyn.config.units.finish`)
RAMP_ATTRIBUTES = {
    "sample_step": "time",
    "ramp_duration": "time",
    "status_time": "time",
    "runaway_time": "time",
    "runaway_onset_time": "time",
}


def describe_profile(profile: RampProfile, scales: units.Scales) -> str:
    """`RampProfile.describe` in the config's own units (rpm, rpm/s, s for a physical config)."""
    if not scales.physical:
        return profile.describe()

    def said(value: float, quantity: str) -> str:
        return units.said(value, quantity, scales, 6)

    if profile.kind == "linear":
        return f"linear {said(profile.start, 'speed')} -> {said(profile.stop, 'speed')} at {said(profile.rate, 'speed_rate')}"
    if profile.kind == "exponential":
        return (
            f"exponential {said(profile.start, 'speed')} -> {said(profile.stop, 'speed')}, tau "
            f"{said(profile.tau, 'time')}, for {said(profile.length, 'time')}"
        )
    rows = profile.table or ()
    return f"table of {len(rows)} nodes, {said(rows[0][1], 'speed')} -> {said(rows[-1][1], 'speed')} over {said(profile.length, 'time')}"


def profile_parameters(profile: RampProfile) -> np.ndarray:
    """The profile part of the model's parameter vector (`rubdyn.model.shaft.profile_block`, `speed_at`)."""
    if profile.kind == "linear":
        rate = math.copysign(profile.rate, profile.stop - profile.start)
        return model.profile_block(
            {
                model.P_PROFILE: model.PROFILE_LINEAR,
                model.P_W0: profile.start,
                model.P_W1: profile.stop,
                model.P_RATE: rate,
                model.P_T1: profile.length,
            }
        )
    if profile.kind == "exponential":
        return model.profile_block(
            {
                model.P_PROFILE: model.PROFILE_EXPONENTIAL,
                model.P_W0: profile.start,
                model.P_W1: profile.stop,
                model.P_RATE: profile.tau,
                model.P_T1: profile.length,
            }
        )
    nodes = np.array(profile.table, dtype=float)
    t = nodes[:, 0] - nodes[0, 0]
    w = nodes[:, 1]
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t))])
    entries = {model.P_PROFILE: model.PROFILE_TABLE, model.P_W0: w[0], model.P_W1: w[-1], model.P_T1: t[-1]}
    return model.profile_block({**entries, model.P_NODES: t.size}, t, w, phi)


def ramp_system(cfg: Config, profile: RampProfile, system: model.System | None = None) -> model.System:
    """The model of ``cfg`` (its ``system``, default built) with the speed profile in its parameter vector."""
    sys = model.build(cfg) if system is None else system
    tail = profile_parameters(profile)
    rows = model.with_profile(sys.stations, tail)
    return model.System(**{**sys.__dict__, "stations": np.ascontiguousarray(rows)})


def speed_history(system: model.System, time: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Omega, Omega', phi)`` of the system's profile at ``time`` (`rubdyn.model.shaft.shaft_motion`)."""
    time = np.ascontiguousarray(time, dtype=float)
    out = np.empty((time.size, 3))
    _shaft_series(time, system.par, out)
    return out[:, 1], out[:, 2], out[:, 0]


@nb.njit(cache=True)
def _shaft_series(time, par, out):
    for k in range(time.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = model.shaft_motion(time[k], 1.0, par)


def normalised_fields(cfg: Config, **fields) -> dict:
    """Ramp fields given in rpm, rpm/s and s (a config in physical units) as normalised ones (`rubdyn.config.units.ramp_inputs`)."""
    return units.ramp_inputs(cfg, **fields)


def read_table_csv(path: str | Path) -> tuple[tuple[float, float], ...]:
    """``(time, speed)`` rows of a CSV file (a header row and ``#`` comments are allowed)."""
    return read_pairs_csv(path, "ramp table", ("time", "speed"))


def read_profile_csv(path: str | Path) -> RampProfile:
    """A table profile from a CSV file of ``time, speed`` rows (``1/omega_r``, ``Omega/omega_r``)."""
    return ramp_profile(str(path), kind="table", table=read_table_csv(path))


def record_grid(profile: RampProfile, dt: float | None = None) -> tuple[float, int]:
    """The sample step and the number of samples of a ramp's record, or a ConfigError if they are out of range.

    ``dt`` defaults to `SAMPLES_PER_PERIOD` samples per period at the
    highest speed; it may be at most `MIN_SAMPLES_PER_PERIOD` per period, and
    the record at most `MAX_RECORD_SAMPLES` long. `ramp` records on this grid;
    the CLI checks it before the run starts.
    """
    w_high = profile.speeds[1]
    if dt is None:
        dt = 2.0 * math.pi / w_high / SAMPLES_PER_PERIOD
    if not (math.isfinite(dt) and dt > 0.0):
        raise ConfigError(f"dt must be a finite number > 0, got {shown(dt)}", "dt")
    if dt > 2.0 * math.pi / w_high / MIN_SAMPLES_PER_PERIOD:
        raise ConfigError(
            f"dt = {dt:g} is coarser than {MIN_SAMPLES_PER_PERIOD} samples per period at the highest speed {w_high:g}"
        )
    intervals = profile.length / dt + 1e-9  # a float: a tiny dt gives more intervals than an int prints sensibly
    if not intervals < MAX_RECORD_SAMPLES:
        needs = f"{intervals:.3g}" if math.isfinite(intervals) else "more than 1e308"
        raise ConfigError(
            f"the ramp ({profile.length:.4g} time units) needs {needs} samples at dt = {dt:g}, at most "
            f"{MAX_RECORD_SAMPLES} are allowed: use a larger dt or a shorter ramp"
        )
    return dt, int(math.floor(intervals)) + 1


def ramp(
    cfg: Model | Config,
    profile: RampProfile,
    *,
    dt: float | None = None,
    settle: bool = True,
    state0: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
) -> xr.Dataset:
    """Integrate the response over a speed ramp; a Dataset on ``time``.

    The run starts from ``state0``, or (``settle``) from the steady state at
    the initial speed (`rubdyn.simulate`, whose window ends at phase 0), or
    from `rubdyn.model.system.initial_state`. Samples every ``dt`` (default: 32 per
    period at the highest speed). Variables: the state, ``speed`` ``Omega(t)``,
    ``acceleration`` ``Omega'(t)``, ``phase`` ``phi(t)``, the gap, contact
    flag, normal and contact forces. A runaway or a numerical failure ends
    the record where it happened (``status`` attribute). ``progress(fraction)``
    is called as the run advances. ``cfg``: a `rubdyn.Model` (its system is not rebuilt) or a Config.
    """
    held = as_model(cfg)
    cfg = held.config
    check_instance(profile, RampProfile, "profile", "a rubdyn.config.schema.RampProfile (see rubdyn.ramp_profile)")
    settle = check_flag(settle, "settle")
    check_callable(progress, "progress")
    if dt is not None:
        dt = check_number(dt, "dt", "a finite number > 0 (1/omega_r)")
    system = ramp_system(cfg, profile, held.system)
    w_low, w_high = profile.speeds
    dt, n = record_grid(profile, dt)
    w0 = profile.initial_speed
    settled = None
    if state0 is not None:
        y = as_states(state0, "state0", (system.n_state,), f"{system.n_state} entries for '{cfg.formulation}'")
        start_from = "state0"
    else:
        y, start_from, settled = settled_start(held, w0, settle=settle)
    y_start = y.copy()
    record = np.full((n, system.n_state), np.nan)
    stats = new_stats()
    info = np.zeros(N_INFO)
    method = method_args(cfg.solver.method)
    control = control_args(cfg)
    n_state = system.n_state
    contact = int(model.contact_mask_cs(y, n_state // 2, 1.0, 0.0, w0, system.stations))
    t = 0.0
    hstep = -1.0
    status = Status.OK
    k0 = 0
    wall = _time.perf_counter()
    bounds = np.unique(np.linspace(0, n - 1, min(CHUNKS, n - 1) + 1).round().astype(int)) if n > 1 else np.array([0])
    if n == 1:
        record[0] = y
    for k_end in bounds[1:]:
        # one chunk writes the samples k0 .. k_end, from t = k0 dt (or the start) to k_end dt
        status, t, contact, hstep = advance(
            t,
            y,
            contact,
            hstep,
            k_end * dt,
            k0 * dt,
            dt,
            record[k0 : k_end + 1],
            w_high,
            system.arrays,
            method,
            control,
            stats,
            info,
        )
        if status != Status.OK:
            break
        k0 = k_end + 1
        if progress is not None:
            progress(k_end / (n - 1))
    wall = _time.perf_counter() - wall
    status = Status(status)
    valid = int(np.isfinite(record[:, 0]).sum()) if status != Status.OK else n
    record = record[:valid]
    return ramp_dataset(
        cfg, profile, system, dt, record, y_start, status, t, info, stats, wall, start_from, settled, state_stop=y
    )


def ramp_dataset(
    cfg, profile, system, dt, record, y_start, status, t_stop, info, stats, wall, start_from, settled, state_stop=None
) -> xr.Dataset:
    """Assemble the ramp record into a Dataset with units and provenance."""
    time = np.arange(record.shape[0]) * dt
    speed, accel, phase = speed_history(system, time)
    data = {}
    for k, name in enumerate(system.state_names):
        data[name] = ("time", record[:, k], {"quantity": "length" if k < system.n_dof else "velocity"})
    data["speed"] = ("time", speed, {"quantity": "speed", "long_name": "instantaneous shaft speed Omega"})
    data["acceleration"] = ("time", accel, {"quantity": "speed_rate", "long_name": "dOmega/dt"})
    data["phase"] = ("time", phase, {"quantity": "angle", "long_name": "shaft phase phi = int Omega dt"})
    rec = model.station_records(system, model.contact_record(system, 0.0, time, record))
    general = stations.is_general(system)
    along = ("time", "station") if general else "time"
    data["gap_x"] = (
        along,
        rec["gap_x"],
        {"quantity": "length", "long_name": "d = r_r + eps_r e^{i phi} - r_s - eps_s (eq. 1)"},
    )
    data["gap_y"] = (along, rec["gap_y"], {"quantity": "length"})
    data["contact"] = (along, rec["contact"].astype(np.int8), {"long_name": "1 where the contact branch holds"})
    data["normal_force"] = (
        along,
        rec["normal_force"],
        {"quantity": "force", "long_name": "radial normal force, 0 out of contact"},
    )
    coords = {"time": ("time", time, {"quantity": "time"}), "state": ("state", list(system.state_names))}
    if general:
        add_node_motion(system, record, data, coords)  # per node, mount points included
    data["state_initial"] = ("state", y_start, STATE_ATTRS)
    ds = xr.Dataset(data, coords=coords)
    attrs = provenance(cfg)
    attrs.update(
        {
            "analysis": "ramp",
            "profile": profile.kind,
            "profile_description": describe_profile(profile, units.scales_of(cfg)),
            "profile_json": profile.model_dump_json(exclude_none=True),
            "ramp_duration": profile.length,
            "sample_step": dt,
            "start_from": start_from,
            "status": status.label,
            **run_counts(stats),
            "wall_time_s": wall,
        }
    )
    if settled is not None:
        attrs["start_regime"] = settled.attrs["regime"]
    if status == Status.RUNAWAY:
        attrs["runaway_time"] = float(info[I_T_STATUS])
        attrs["runaway_onset_time"] = float(info[I_T_BELOW])
        w = model.speed_at(float(info[I_T_STATUS]), 1.0, system.par)[2]
        cause = None
        if state_stop is not None:
            cause = model.runaway_cause(cfg, system, 1.0, float(info[I_T_STATUS]), state_stop)
        attrs["message"] = status_message(status, info[I_T_STATUS], "ramp", speed=w, cause=cause)
    else:
        attrs["message"] = status_message(status, t_stop, "ramp")
    ds.attrs = attrs
    return units.finish(ds, units.scales_of(cfg), RAMP_ATTRIBUTES)
