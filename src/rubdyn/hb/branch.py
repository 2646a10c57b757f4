"""The branch Dataset of a continuation: orbit measures, stability, bifurcations, stop reason (docs/theory.md §10).

`branch_dataset` turns the raw output of `rubdyn.hb.continuation.follow` (the
points in scaled unknowns, their tangents and step lengths) into the Dataset
`rubdyn.continuation` returns, along ``arc_length``, in steps of one job each:
the orbit measures of every point (`point_measures`), their multipliers
(`point_multipliers`), the bifurcations (`rubdyn.hb.bifurcations`), then the
variables, coordinates and attributes of the Dataset.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from rubdyn.config import units
from rubdyn.config.schema import Config
from rubdyn.hb import problem as _hb
from rubdyn.hb import stability as _stab
from rubdyn.hb.bifurcations import BIFURCATION_KINDS, _bifurcations
from rubdyn.hb.strategies import StabilityMethod, stability_of
from rubdyn.io import provenance
from rubdyn.post import stations as _stations

#: the quantities of a branch's scalar attributes (`rubdyn.config.units.finish`)
BRANCH_ATTRIBUTES = {"harmonic_check_speed": "speed", "start": "speed", "stop": "speed", "stop_speed": "speed"}


def _labelled(ds: xr.Dataset, cfg) -> xr.Dataset:
    """A branch in its config's units (`rubdyn.config.units.finish`)."""
    return units.finish(ds, units.scales_of(cfg), BRANCH_ATTRIBUTES)


MEASURES = ("rotor_max", "stator_max", "wing_max", "gap_max", "normal_force_max", "contact_fraction")
MEASURE_NAMES = {
    "rotor_max": ("max |rotor|", "length"),
    "stator_max": ("max |stator|", "length"),
    "wing_max": ("max |wing|", "length"),
    "gap_max": ("max |d|", "length"),
    "normal_force_max": ("max |k_c delta|", "force"),
    "contact_fraction": ("share of the period with |d| > h", "dimensionless"),
}
#: how near the undamped wing resonance (in speed) a runaway stop is said to be at it
WING_RESONANCE_WINDOW = 0.05
#: the quantity (`rubdyn.config.units.QUANTITIES`) of each per-station measure
STATION_MEASURE_QUANTITIES = {
    "rotor_max": "length",
    "stator_max": "length",
    "gap_max": "length",
    "normal_force_max": "force",
    "contact_fraction": "dimensionless",
    "contact_arcs": "dimensionless",
}


#: ``measures(problem, Q, omega) -> {name: value}``: the orbit measures of one branch point
Measures = Callable[[Any, np.ndarray, float], dict[str, float]]
#: ``progress(stage, done, total, speed, found)`` of `rubdyn.hb.continuation.continuation`
Progress = Callable[[str, int, int, float, int], None]


@dataclass
class PointMeasures:
    """The orbit measures of every branch point: `MEASURES`, contact arcs, per station, and any further ones.

    ``per`` and ``hardest`` are filled for a general system only;
    ``extra`` holds the measures a user-given ``measures`` adds to `MEASURES`.
    """

    values: dict[str, np.ndarray]
    n_arcs: np.ndarray
    per: dict[str, np.ndarray]
    hardest: np.ndarray
    extra: dict[str, np.ndarray]


def point_measures(
    problem, Qs: list[np.ndarray], speeds: np.ndarray, measures: Measures | None = None
) -> PointMeasures:
    """`MEASURES` of every point (``measures``, default `rubdyn.hb.problem.measures`) and its contact arcs."""
    n_pts = len(Qs)
    general = problem.system.formulation == _hb.GENERAL
    per = {
        k: np.zeros((n_pts, problem.n_stations), dtype=np.int32 if k == "contact_arcs" else float)
        for k in _hb.STATION_MEASURES
    }
    out = PointMeasures(
        {k: np.full(n_pts, math.nan) for k in MEASURES}, np.zeros(n_pts, dtype=np.int32), per, np.zeros(n_pts, int), {}
    )
    for i, Q in enumerate(Qs):
        if general:
            values = _hb.station_measures(problem, Q, speeds[i])
            for k, v in values.items():
                per[k][i] = v
            overall = _hb.overall_measures(problem, Q, speeds[i], values)
            out.hardest[i] = _hb.hardest_station(values)
        elif measures is None:
            overall = _hb.measures(problem, Q, speeds[i])
        if measures is not None:
            overall = measures(problem, Q, float(speeds[i]))
        for k, v in overall.items():
            if k not in MEASURES:
                out.extra.setdefault(k, np.full(n_pts, math.nan))
            (out.values if k in MEASURES else out.extra)[k][i] = v
        if general:
            out.n_arcs[i] = int(per["contact_arcs"][i].sum())
        else:
            arcs, full = problem.arcs(Q, speeds[i])
            out.n_arcs[i] = 0 if full else len(arcs)
    return out


def point_multipliers(
    problem, Qs: list[np.ndarray], speeds: np.ndarray, method: StabilityMethod, progress: Progress | None = None
) -> np.ndarray:
    """The Floquet multipliers of every point (NaN where the method gives none or fails), reporting progress."""
    mult = np.full((len(Qs), problem.system.n_state), complex(math.nan, math.nan))
    if not method.computes:
        return mult
    changes, previous = 0, None
    for i, Q in enumerate(Qs):
        try:
            mult[i] = method.multipliers(problem, Q, speeds[i])
        except (np.linalg.LinAlgError, ValueError, FloatingPointError):
            pass
        if progress is not None:
            current = _stab.label(mult[i])
            changes += previous is not None and current != previous
            previous = current
            progress("stability", i + 1, len(Qs), float(speeds[i]), int(changes))
    return mult


def contact_signature(pm: PointMeasures, general: bool) -> np.ndarray:
    """Per point, what a change of which is a grazing event: the contact arcs and permanent contact (of every station)."""
    if general:
        return np.hstack([pm.per["contact_arcs"], pm.per["contact_fraction"] >= 1.0])
    return np.column_stack([pm.n_arcs, pm.values["contact_fraction"] >= 1.0])


def branch_dataset(
    cfg: Config,
    sp,
    br,
    method: str | StabilityMethod,
    *,
    settings: dict,
    t_begin: float,
    progress: Progress | None = None,
    measures: Measures | None = None,
) -> xr.Dataset:
    """The branch Dataset of raw continuation output: measures, stability, bifurcations, provenance.

    ``sp``: the `rubdyn.hb.continuation.SpeedProblem` followed, ``br`` its
    `rubdyn.hb.continuation.Branch`; ``method``: a stability method or its
    alias (`rubdyn.hb.strategies.stability_of`); ``measures``: see
    `point_measures`; ``progress``: see `continuation` (stage ``"stability"``).
    """
    method = stability_of(method)
    problem = sp.hb
    general = problem.system.formulation == _hb.GENERAL
    Qs = [sp.coefficients(z) for z in br.points]
    speeds = np.array([z[-1] for z in br.points], dtype=float)
    pm = point_measures(problem, Qs, speeds, measures)
    t_stab = _time.perf_counter()
    mult = point_multipliers(problem, Qs, speeds, method, progress)
    t_stab = _time.perf_counter() - t_stab
    arc = np.cumsum(np.array(br.steps, dtype=float)) if Qs else np.zeros(0)
    tan_w = np.array([t[-1] for t in br.tangents], dtype=float) if Qs else np.zeros(0)
    bif = _bifurcations(speeds, arc, tan_w, mult, pm.values, method.computes, contact_signature(pm, general))
    data = _point_variables(problem, Qs, speeds, mult, pm, tan_w, br, method)
    data.update(_measure_variables(problem, pm, general))
    data.update(_bifurcation_variables(bif))
    attrs = _attributes(cfg, settings, br, speeds, bif, t_stab)
    attrs["wall_time_s"] = _time.perf_counter() - t_begin
    return xr.Dataset(data, coords=_coordinates(problem, arc, len(bif), general), attrs=attrs)


def _point_variables(problem, Qs, speeds, mult, pm: PointMeasures, tan_w, br, method: StabilityMethod) -> dict:
    """The variables on ``arc_length`` before the measures: speed, coefficients, multipliers, stability, steps."""
    n_pts, n, H, m = len(Qs), problem.n_dof, problem.basis.harmonics, problem.system.n_state
    with np.errstate(divide="ignore", invalid="ignore"):
        expo = np.log(mult) * (speeds[:, None] / (2.0 * np.pi)) if n_pts else np.zeros((0, m), complex)
    labels = [(_stab.label(mult[i]) if method.computes else "unknown") for i in range(n_pts)]
    cos = np.zeros((n_pts, n, H + 1))
    sin = np.zeros((n_pts, n, H + 1))
    for i, Q in enumerate(Qs):
        cos[i], sin[i] = _hb.split_coefficients(Q)
    dims = ("arc_length",)
    per_mode = ("arc_length", "multiplier")
    return {
        "speed": (dims, speeds, {"quantity": "speed", "long_name": "shaft speed Omega"}),
        "fourier_cos": (
            ("arc_length", "dof", "harmonic"),
            cos,
            {"quantity": "length", "long_name": "cos(k Omega t) coefficient (k = 0: mean)"},
        ),
        "fourier_sin": (
            ("arc_length", "dof", "harmonic"),
            sin,
            {"quantity": "length", "long_name": "sin(k Omega t) coefficient"},
        ),
        "contact_arcs": (dims, pm.n_arcs, {"long_name": "contact arcs per period (0 with permanent contact)"}),
        "multiplier_x": (per_mode, mult.real, {"long_name": f"Floquet multiplier ({method.name}), real part"}),
        "multiplier_y": (per_mode, mult.imag, {"long_name": f"Floquet multiplier ({method.name}), imaginary part"}),
        "exponent_x": (
            per_mode,
            expo.real,
            {"quantity": "rate", "long_name": "Floquet exponent log(mu)/T, real part (growth rate)"},
        ),
        "exponent_y": (
            per_mode,
            expo.imag,
            {"quantity": "angular_frequency", "long_name": "Floquet exponent, imaginary part (mod Omega)"},
        ),
        "max_multiplier_modulus": (
            dims,
            np.abs(mult).max(axis=1) if n_pts else np.zeros(0),
            {"quantity": "dimensionless"},
        ),
        "stability": (
            dims,
            np.array(labels, dtype=object),
            {"long_name": f"stable / unstable (some |mu| > 1 + {_stab.UNIT_TOL:g})"},
        ),
        "stable": (dims, np.array([lab == "stable" for lab in labels], dtype=np.int8), {"long_name": "1 if stable"}),
        "tangent_speed": (
            dims,
            tan_w,
            {"quantity": "dimensionless", "long_name": "speed component of the unit tangent (sign change: fold)"},
        ),
        "newton_iterations": (dims, np.array(br.iterations, dtype=np.int32)),
        "step_length": (
            dims,
            np.array(br.steps, dtype=float),
            {"quantity": "dimensionless", "long_name": "chord to the previous point, scaled unknowns"},
        ),
    }


def _measure_variables(problem, pm: PointMeasures, general: bool) -> dict:
    """`MEASURES` on ``arc_length``, any further measures, and each station's on ``station`` (a general system)."""
    dims = ("arc_length",)
    data = {}
    for k in MEASURES:
        long_name, quantity = MEASURE_NAMES[k]
        data[k] = (dims, pm.values[k], {"quantity": quantity, "long_name": long_name})
    for k, v in pm.extra.items():
        data[k] = (dims, v, {"quantity": "dimensionless", "long_name": f"{k} (a measure given to continuation)"})
    if general:
        for k in _hb.STATION_MEASURES:
            data[f"station_{k}"] = (
                ("arc_length", "station"),
                pm.per[k],
                {"quantity": STATION_MEASURE_QUANTITIES[k], "long_name": _hb.STATION_MEASURE_NAMES[k]},
            )
        data["hardest_station"] = (
            dims,
            np.array([problem.system.station_names[k] for k in pm.hardest], dtype=object),
            {"long_name": "the station that rubs hardest (largest max normal force): rotor_max, stator_max are its"},
        )
    return data


def _bifurcation_variables(bif: list[dict]) -> dict:
    """The bifurcations' variables on ``bifurcation``."""
    bdim = ("bifurcation",)

    def column(key, dtype=float):
        return np.array([b[key] for b in bif], dtype=dtype)

    return {
        "bifurcation_type": (
            bdim,
            column("type", object),
            {"long_name": "fold | branch-point | period-doubling | neimark-sacker"},
        ),
        "bifurcation_speed": (bdim, column("speed"), {"quantity": "speed"}),
        "bifurcation_arc_length": (bdim, column("arc_length"), {"quantity": "dimensionless"}),
        "bifurcation_rotor_max": (bdim, column("rotor_max"), {"quantity": "length"}),
        "bifurcation_stator_max": (bdim, column("stator_max"), {"quantity": "length"}),
        "bifurcation_wing_max": (bdim, column("wing_max"), {"quantity": "length"}),
        "bifurcation_multiplier_x": (bdim, np.array([b["multiplier"].real for b in bif], dtype=float)),
        "bifurcation_multiplier_y": (bdim, np.array([b["multiplier"].imag for b in bif], dtype=float)),
        "bifurcation_frequency": (
            bdim,
            column("frequency"),
            {
                "quantity": "angular_frequency",
                "long_name": "|arg mu| Omega / 2 pi: frequency of the critical Floquet mode (mod Omega)",
            },
        ),
        "bifurcation_grazing": (
            bdim,
            column("grazing", np.int8),
            {"long_name": "1 if the contact arcs change across it (a non-smooth, grazing-induced event)"},
        ),
        "bifurcation_after_point": (
            bdim,
            column("after", np.int32),
            {"long_name": "index of the branch point before it"},
        ),
    }


def _coordinates(problem, arc: np.ndarray, n_bif: int, general: bool) -> dict:
    """The coordinates of the branch Dataset."""
    coords = {
        "arc_length": (
            "arc_length",
            arc,
            {"quantity": "dimensionless", "long_name": "pseudo-arclength in (Q / h, Omega/omega_r)"},
        ),
        "dof": ("dof", list(problem.system.dof_names)),
        "harmonic": ("harmonic", np.arange(problem.basis.harmonics + 1)),
        "multiplier": ("multiplier", np.arange(problem.system.n_state)),
        "bifurcation": ("bifurcation", np.arange(n_bif)),
    }
    if general:
        coords.update(_stations.station_coords(problem.system))
    return coords


def stop_message(cfg: Config, br, stop_speed: float) -> str:
    """Why the branch ended, with the undamped wing resonance named where a paper-formulation branch ran away there."""
    msg = br.stop_reason
    early = br.stop_kind != "reached-stop"
    if early and br.points and br.stop_kind == "runaway" and cfg.formulation == "paper":
        if cfg.wing.zeta == 0.0:
            w_wing = math.sqrt(cfg.wing.stiffness_ratio / cfg.wing.mass_ratio)
            if abs(stop_speed - w_wing) < WING_RESONANCE_WINDOW:
                msg += (
                    f" near the undamped wing resonance sqrt(kappa_w/gamma_w) = {w_wing:.4f} of the paper formulation "
                    "(zeta_w = 0: the periodic response is unbounded there; set [wing] zeta > 0 or run each side "
                    "separately)"
                )
    return msg


def _attributes(cfg: Config, settings: dict, br, speeds: np.ndarray, bif: list[dict], t_stab: float) -> dict:
    """Provenance, settings, the stop reason and the counts of the branch (all but the wall time)."""
    n_pts = speeds.size
    attrs = provenance(cfg)
    attrs.update({"analysis": "harmonic balance continuation", **settings})
    stop_speed = float(speeds[-1]) if n_pts else math.nan
    early = br.stop_kind != "reached-stop"
    msg = stop_message(cfg, br, stop_speed)
    attrs.update(
        {
            "stop_reason": msg,
            "stop_kind": br.stop_kind,
            "stopped_early": int(early),
            "stop_speed": stop_speed,
            "message": ("ok: " if not early else "stopped early: ") + msg,
            "n_points": n_pts,
            "n_rejected_steps": br.rejected,
            "n_corners": br.corners,
            "newton_iterations_total": int(sum(br.iterations)),
            **{f"n_{kind.replace('-', '_')}": sum(1 for b in bif if b["type"] == kind) for kind in BIFURCATION_KINDS},
            "stability_time_s": t_stab,
        }
    )
    return attrs
