"""Time response at one speed (docs/theory.md §5, §6): transient, steady check, recorded window."""

from __future__ import annotations

import math
import time as _time
from typing import Any

import numba
import numpy as np
import xarray as xr

from rubdyn import model
from rubdyn.config import units
from rubdyn.config.checks import as_states, check_speed
from rubdyn.config.limits import check_step_budget
from rubdyn.config.schema import Config
from rubdyn.io import provenance
from rubdyn.model.handle import Model, as_model, config_and_system
from rubdyn.post import stations
from rubdyn.post.metrics import metric_quantity, window_metrics
from rubdyn.timeint.args import control_args, method_args, steady_args
from rubdyn.timeint.integrate import S_EVENTS, S_REDONE, S_REJECTED, S_RHS, S_STEPS
from rubdyn.timeint.lyapunov import wanted, window_exponent
from rubdyn.timeint.status import Status, status_message
from rubdyn.timeint.steady import (
    N_RESULT,
    R_STATUS,
    R_T,
    R_T_BELOW,
    R_T_STATUS,
    R_TRANSIENT,
    new_stats,
    run_batch,
    run_point,
    window_verdict,
)

#: the quantities of a time response's scalar attributes other than the window numbers (`rubdyn.config.units.finish`)
TIME_RESPONSE_ATTRIBUTES = {
    "speed": "speed",
    "status_time": "time",
    "end_time": "time",
    "runaway_time": "time",
    "runaway_onset_time": "time",
}
STATE_ATTRS = {"units": units.DIMENSIONLESS, "long_name": "solver state, in normalised units (docs/theory.md §1)"}

# former homes of the argument builders and the speed check, kept importable from here
__all__ = [
    "check_speed",
    "control_args",
    "method_args",
    "simulate",
    "simulate_batch",
    "settled_start",
    "steady_args",
    "time_response_dataset",
]


def _check_budget(cfg: Config, system: model.System, omega: float) -> None:
    """Refuse a run at ``omega`` that cannot finish inside ``solver.max_steps`` (`rubdyn.config.limits`)."""
    s = cfg.solver
    periods = s.transient_periods + s.record_periods
    check_step_budget(s.method, system.lin, system.frc, omega, periods, s.max_steps)


def simulate(cfg: Model | Config, speed: float, *, state0: np.ndarray | None = None) -> xr.Dataset:
    """Steady time response at ``speed = Omega/omega_r``.

    Starts from ``state0`` or from `model.initial_state`, integrates a
    transient until the stroboscopic map has converged (`rubdyn.timeint.steady`),
    then records ``record_periods`` forcing periods at ``samples_per_period``
    points each. A runaway or a numerical failure is reported in the
    ``status`` attribute (with its time) and leaves the window empty.
    ``cfg``: a `rubdyn.Model` (its system is not rebuilt) or a Config.
    """
    omega = check_speed(speed)
    cfg, system = config_and_system(cfg, omega)  # a ROSS rotor's linear part at this speed
    _check_budget(cfg, system, omega)
    if state0 is None:
        y = model.initial_state(cfg, omega, system)
    else:
        y = as_states(state0, "state0", (system.n_state,), f"{system.n_state} entries for '{cfg.formulation}'")
    s = cfg.solver
    n_samples = s.record_periods * s.samples_per_period
    record = np.zeros((n_samples, system.n_state))
    result = np.zeros(N_RESULT)
    stats = new_stats()
    y0 = y.copy()
    start = _time.perf_counter()
    run_point(
        omega,
        y,
        system.arrays,
        method_args(s.method),
        control_args(cfg),
        steady_args(cfg, system),
        record,
        result,
        stats,
    )
    wall = _time.perf_counter() - start
    return time_response_dataset(cfg, system, omega, y0, y, record, result, stats, wall)


def settled_start(
    cfg: Model | Config, speed: float, *, settle: bool = True
) -> tuple[np.ndarray, str, xr.Dataset | None]:
    """The start of a transient at ``speed`` (a ramp, an event): ``(state, how it was chosen, the steady run)``.

    ``settle``: the steady state there (`simulate`, whose window ends at phase
    0), or `rubdyn.model.system.initial_state` if that run failed; otherwise
    the initial state at once (no steady run).
    """
    held = as_model(cfg)
    cfg, system = held.config, held.system
    if not settle:
        return model.initial_state(cfg, speed, system), f"initial state at {speed:g} ({cfg.solver.initial})", None
    settled = simulate(held, speed)
    if settled.attrs["status"] == "ok":
        at = units.said(speed, "speed", units.scales_of(cfg), 6)
        return settled.state_final.values.copy(), f"steady state at {at} ({settled.attrs['regime']})", settled
    failed = f"initial state at {speed:g} ({cfg.solver.initial}); the steady run failed: {settled.attrs['message']}"
    return model.initial_state(cfg, speed, system), failed, settled


def simulate_batch(cfg: Model | Config, speeds, *, states0: np.ndarray | None = None) -> list[xr.Dataset]:
    """`simulate` at many independent speeds, in parallel over all cores (numba threads).

    Each point starts from its own ``states0[k]`` or from `model.initial_state`.
    Returns one Dataset per speed, in order; the sweeps build on this.
    ``cfg``: a `rubdyn.Model` (its system is not rebuilt) or a Config.
    """
    omegas = np.array([check_speed(v) for v in np.atleast_1d(speeds)], dtype=float)
    cfg, system = config_and_system(cfg, omegas if omegas.size else None)
    if omegas.size:
        _check_budget(cfg, system, float(omegas.min()))
    if states0 is None:
        y = np.array([model.initial_state(cfg, w, system) for w in omegas])
    else:
        y = as_states(states0, "states0", (omegas.size, system.n_state), f"one state per speed for '{cfg.formulation}'")
    y0 = y.copy()
    s = cfg.solver
    records = np.zeros((omegas.size, s.record_periods * s.samples_per_period, system.n_state))
    results = np.zeros((omegas.size, N_RESULT))
    stats = new_stats(omegas.size)
    start = _time.perf_counter()
    # points differ in cost (slow speeds have long periods): hand them out one at a time
    previous = numba.set_parallel_chunksize(1)
    try:
        run_batch(
            omegas,
            y,
            system.arrays,
            method_args(s.method),
            control_args(cfg),
            steady_args(cfg, system),
            records,
            results,
            stats,
        )
    finally:
        numba.set_parallel_chunksize(previous)
    wall = (_time.perf_counter() - start) / max(omegas.size, 1)
    return [
        time_response_dataset(cfg, system, omegas[k], y0[k], y[k], records[k], results[k], stats[k], wall)
        for k in range(omegas.size)
    ]


def time_response_dataset(
    cfg: Config,
    system: model.System,
    omega: float,
    y0: np.ndarray,
    y_final: np.ndarray,
    record: np.ndarray,
    result: np.ndarray,
    stats: np.ndarray,
    wall: float,
) -> xr.Dataset:
    """Assemble the time-response Dataset from the compiled driver's output."""
    s = cfg.solver
    status = Status(int(result[R_STATUS]))
    period = 2.0 * math.pi / omega
    t0 = result[R_TRANSIENT] * period
    valid = status == Status.OK
    if not valid:
        record = record[:0]
    n = record.shape[0]
    time = t0 + np.arange(n) * period / s.samples_per_period
    data: dict[str, tuple] = {}
    for k, name in enumerate(system.state_names):
        data[name] = ("time", record[:, k], {"quantity": "length" if k < system.n_dof else "velocity"})
    rec = model.station_records(system, model.contact_record(system, omega, time, record))
    general = stations.is_general(system)
    along = ("time", "station") if general else "time"
    data["gap_x"] = (
        along,
        rec["gap_x"],
        {"quantity": "length", "long_name": "d = r_r + eps_r e^{i Omega t} - r_s - eps_s (eq. 1)"},
    )
    data["gap_y"] = (along, rec["gap_y"], {"quantity": "length"})
    data["contact"] = (
        along,
        rec["contact"].astype(np.int8),
        {"long_name": "1 where the contact branch holds (|d| > h; pushing force for no-pull)"},
    )
    data["normal_force"] = (
        along,
        rec["normal_force"],
        {"quantity": "force", "long_name": "radial normal force k_c pen^e + c_c pen' (eq. 2), 0 out of contact"},
    )
    data["contact_force_x"] = (
        along,
        rec["force_x"],
        {"quantity": "force", "long_name": "f_c (eq. 3), acting with - on the rotor"},
    )
    data["contact_force_y"] = (along, rec["force_y"], {"quantity": "force"})
    if general:
        data.update(_station_node_variables(system, rec, record))
    data["phase0"] = (
        "time",
        (np.arange(n) % s.samples_per_period == 0).astype(np.int8),
        {"long_name": "1 at excitation phase 0"},
    )
    data["state_initial"] = ("state", y0, STATE_ATTRS)
    data["state_final"] = ("state", y_final if valid else np.full_like(y_final, np.nan), STATE_ATTRS)
    coords = {
        "time": ("time", time, {"quantity": "time"}),
        "state": ("state", list(system.state_names)),
    }
    if general:
        coords.update(general_coords(system))
    ds = xr.Dataset(data, coords=coords)
    m_rec, resid_rec, converged = window_verdict(cfg, system.steady_projection, record, y_final, result)
    start = _time.perf_counter()
    exponent = window_exponent(cfg, system, omega, t0, record, y_final) if wanted(cfg, valid, converged) else None
    wall += _time.perf_counter() - start
    attrs: dict[str, Any] = dict(provenance(cfg))  # the window's metrics add arrays (per-station numbers)
    attrs.update(
        {
            "analysis": "time response",
            "speed": omega,
            "status": status.label,
            "status_time": float(result[R_T_STATUS]) if status != Status.OK else math.nan,
            "transient_periods_used": int(result[R_TRANSIENT]),
            "record_periods": s.record_periods if valid else 0,
            "samples_per_period": s.samples_per_period,
            "steady_residual": float(resid_rec),
            "steady_period_multiple": int(m_rec),
            "steady_converged": converged,
            "steady_tol": s.steady_tol,
            "initial": s.initial,
            "n_steps": int(stats[S_STEPS]),
            "n_rejected": int(stats[S_REJECTED]),
            "n_rhs": int(stats[S_RHS]),
            "n_events": int(stats[S_EVENTS]),
            "n_redone": int(stats[S_REDONE]),
            "wall_time_s": wall,
            "end_time": float(result[R_T]),
        }
    )
    if status == Status.RUNAWAY:
        attrs["runaway_time"] = float(result[R_T_STATUS])
        attrs["runaway_onset_time"] = float(result[R_T_BELOW])
    cause = (
        model.runaway_cause(cfg, system, omega, float(result[R_T_STATUS]), y_final)
        if status == Status.RUNAWAY
        else None
    )
    attrs["message"] = status_message(
        status,
        result[R_T_STATUS],
        "point",
        speed=omega,
        runaway_amplitude=s.runaway_amplitude,
        t_below=result[R_T_BELOW],
        cause=cause,
    )
    if status == Status.OK and cfg.formulation == "paper" and model.paper_wing_response(cfg, omega, system) is None:
        attrs["message"] = model.UNBOUNDED_WING
    lyapunov = (exponent.value, exponent.spread, exponent.section) if exponent is not None else None
    metrics = window_metrics(cfg, omega, t0, record, status.label, converged, rec, system, lyapunov)
    if general:
        # the per-station and per-node numbers are variables on those dimensions, not attributes
        for key in (*stations.STATION_METRICS, *stations.NODE_METRICS):
            dim = "station" if key in stations.STATION_METRICS else "node"
            quantity = metric_quantity(key)
            ds[key] = (
                dim,
                metrics.pop(key),
                {"long_name": stations.TITLES[key], **({"quantity": quantity} if quantity else {})},
            )
    attrs.update(metrics)
    attrs["lyapunov_periods"] = exponent.periods if exponent is not None else 0
    ds.attrs = attrs
    quantities = {key: q for key in metrics if (q := metric_quantity(key)) is not None}
    return units.finish(ds, units.scales_of(cfg), {**TIME_RESPONSE_ATTRIBUTES, **quantities})


def add_node_motion(system: model.System, record: np.ndarray, data: dict, coords: dict) -> None:
    """A general system's time history per node (docs/theory.md §14): the displacements and the node and station coordinates."""
    motion = stations.node_motion(system, record)
    for key in ("displacement_x", "displacement_y"):
        data[key] = (("time", "node"), motion[key], {"quantity": "length"})
    coords.update(general_coords(system))


def general_coords(system: model.System) -> dict[str, tuple]:
    """The ``station`` and ``node`` coordinates of a general system's results (docs/theory.md §14)."""
    return {
        **stations.station_coords(system),
        "node": ("node", list(stations.node_maps(system)), {"long_name": "named node"}),
        **stations.static_displacements(system),
    }


def _station_node_variables(system: model.System, rec: dict[str, np.ndarray], record: np.ndarray) -> dict:
    """A general system's rub torque per station and displacement and velocity per node, along ``time``."""
    data: dict[str, tuple] = {
        "rub_torque": (
            ("time", "station"),
            stations.rub_torque(system, rec),
            {
                "quantity": "torque",
                "long_name": "friction torque R f_t on the rotor, positive braking (docs/theory.md §4.4)",
            },
        )
    }
    motion = stations.node_motion(system, record)
    for key in ("displacement_x", "displacement_y", "velocity_x", "velocity_y"):
        quantity = "length" if key.startswith("displacement") else "velocity"
        data[key] = (("time", "node"), motion[key], {"quantity": quantity})
    return data
