"""The input of a blade-release event (``[event]``, `rubdyn.event`, docs/theory.md §16).

A fan blade leaves at ``release_speed``: from ``release_time`` on (over
``release_duration``) the unbalance of ``blade_node`` changes from its residual
value to ``blade_off`` at ``blade_angle``. The shaft speed is then a state:
the polar ``inertia`` turns under the windmilling torque of the air (a table of
torque against speed, or the linear law ``windmill``), times ``torque_scale``,
against the drag ``d_0 + d_1 Omega + d_2 Omega^2`` and the rub.

Units are the config's own: with a ``[dimensional]`` table or a general
config in SI units, speeds in rpm, times in s, the inertia in kg m^2 and
torques in N m (the drag coefficients in N m, N m s, N m s^2 per rad/s
powers); otherwise normalised (``Omega/omega_r``, ``1/omega_r``, ``m_r L^2``,
``k_r L^2``, docs/theory.md §1). The blade-off amount is in the unit of the
config's unbalance.

Every value is bounded relative to the references of the config
(`rubdyn.config.limits`, `check_event`): speeds to ``omega_r``, the inertia
to ``m_r L^2``, torques and the drag to ``k_r L^2``, the blade-off amount in
the length unit, the torque scale as a ratio.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import BeforeValidator, Field, model_validator

from rubdyn.config.base import NonNegative, Positive, _Section
from rubdyn.config.constants import MM_PER_M
from rubdyn.config.limits import (
    DURATION_MAX,
    FREQUENCY_MAX,
    FREQUENCY_MIN,
    INERTIA_MAX,
    INERTIA_MIN,
    LENGTH_MAX,
    SCALE_MAX,
    SCALE_MIN,
    TORQUE_MAX,
    check_within,
)
from rubdyn.errors import shown

MIN_TABLE_ROWS = 2  # a torque table is linear between its rows: it needs two at least
DEFAULT_SAMPLES_PER_PERIOD = 32  # output samples per shaft period at the release speed


def _rows(value):
    """TOML arrays of ``[speed, torque]`` pairs as a tuple of tuples (pydantic's strict mode wants tuples)."""
    if isinstance(value, list):
        return tuple(tuple(row) if isinstance(row, list) else row for row in value)
    return value


DRAG_TERMS = 3  # d0 + d1 Omega + d2 Omega^2


def _drag(value: Any) -> Any:
    """The three drag coefficients ``[d0, d1, d2]``, each a finite number >= 0, or a ValueError saying so."""
    ok = (
        isinstance(value, (list, tuple))
        and len(value) == DRAG_TERMS
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    )
    if not ok or any(v < 0.0 for v in value):
        raise ValueError(
            f"event.drag = {shown(value)}: takes three coefficients [d0, d1, d2] of the drag d0 + d1 Omega + "
            "d2 Omega^2, each a finite number >= 0"
        )
    return tuple(float(v) for v in value)


TorqueRows = Annotated[tuple[tuple[float, float], ...], BeforeValidator(_rows)]
Drag = Annotated[tuple[float, float, float], BeforeValidator(_drag)]


class Windmill(_Section):
    """The linear windmilling law ``T = stall_torque (1 - Omega / free_speed)``: the air drives the fan below ``free_speed``."""

    stall_torque: Positive
    free_speed: Positive


class Event(_Section):
    """A blade release and the run-down that follows (see the module docstring for the units)."""

    inertia: Positive
    release_speed: Positive | None = None
    release_time: NonNegative = 0.0
    release_duration: NonNegative = 0.0
    blade_off: Annotated[float, Field(ge=0.0, le=LENGTH_MAX)] | None = None
    blade_angle: Annotated[float, Field(ge=-360.0, le=360.0)] = 0.0
    blade_node: str | None = None
    torque: str | None = None
    torque_table: TorqueRows | None = None
    windmill: Windmill | None = None
    torque_scale: Annotated[float, Field(ge=SCALE_MIN, le=SCALE_MAX)] = 1.0
    drag: Drag = (0.0, 0.0, 0.0)
    duration: Positive | None = None
    samples_per_period: Annotated[int, Field(ge=4, le=1024)] = DEFAULT_SAMPLES_PER_PERIOD

    @model_validator(mode="after")
    def _one_torque(self) -> Event:
        given = [k for k in ("torque", "torque_table", "windmill") if getattr(self, k) is not None]
        if len(given) > 1:
            raise ValueError(f"give one driving torque, not {' and '.join(given)}")
        if self.torque_table is not None:
            check_torque_table(self.torque_table, "event.torque_table")
        return self

    @property
    def has_torque(self) -> bool:
        return any(getattr(self, k) is not None for k in ("torque", "torque_table", "windmill"))


def check_torque_table(rows, where: str) -> None:
    """A torque table must have two rows at least, finite numbers, and speeds that increase strictly."""
    if len(rows) < MIN_TABLE_ROWS:
        raise ValueError(
            f"{where}: a torque table needs at least {MIN_TABLE_ROWS} (speed, torque) rows, got {len(rows)}"
        )
    for k, (w, t) in enumerate(rows):
        if not (math.isfinite(w) and math.isfinite(t)) or w < 0.0:
            raise ValueError(f"{where}: row {k + 1} must be a speed >= 0 and a finite torque, got ({w}, {t})")
        if k and w <= rows[k - 1][0]:
            raise ValueError(
                f"{where}: speeds must increase strictly (a torque table is a function of speed), "
                f"got {w} after {rows[k - 1][0]} at row {k + 1}"
            )


def check_event(cfg: Any, spec: Event) -> None:
    """The values of ``spec`` within their bounds relative to ``cfg``'s references; one ValueError line naming the key.

    Speeds are ratios to ``omega_r`` (rpm in physical units), the inertia and
    torques in ``m_r L^2`` and ``k_r L^2`` (kg m^2 and N m): the conversions
    of `rubdyn.analysis.event.normalised_event`. The duration is at most
    `DURATION_MAX`; whether its record and steps fit memory and the step
    budget is checked with the system (`rubdyn.analysis.event.check_event_budget`).
    A torque table in a CSV file is read, and checked, where the event runs.
    """
    from rubdyn.config import units

    sc = units.output_scales(cfg)
    physical = sc is not None
    w_r = sc.omega_r if physical else 1.0
    t_unit = sc.rotor_stiffness / MM_PER_M**2 if physical else 1.0  # N m per normalised torque
    per_rpm = units.speed_per_rpm(cfg) if physical else 1.0
    speed = f"a ratio to omega_r ({w_r:g} rad/s)" if physical else "a speed Omega/omega_r"
    rpm = "rpm" if physical else ""
    torque_unit = f"a torque in k_r L^2 ({t_unit:g} N m)" if physical else "a torque in k_r L^2"
    newton_metres = "N m" if physical else ""
    if spec.release_speed is not None:
        w0 = spec.release_speed * per_rpm
        check_within("event.release_speed", spec.release_speed, w0, FREQUENCY_MIN, FREQUENCY_MAX, speed, rpm)
    inertia = spec.inertia * w_r * w_r / t_unit
    check_within(
        "event.inertia",
        spec.inertia,
        inertia,
        INERTIA_MIN,
        INERTIA_MAX,
        f"an inertia in m_r L^2{f' ({t_unit / w_r**2:g} kg m^2)' if physical else ''}",
        "kg m^2" if physical else "",
    )
    for k, d in enumerate(spec.drag):
        value = d * w_r**k / t_unit
        unit = f"N m{' s' * k}" if physical else ""
        check_within(f"event.drag[{k}]", d, value, 0.0, TORQUE_MAX, f"a coefficient in k_r L^2 / omega_r^{k}", unit)
    torque = f"{torque_unit}, times event.torque_scale,"
    for w, t in spec.torque_table or ():
        check_within("event.torque_table", [w, t], w * per_rpm, 0.0, FREQUENCY_MAX, speed, rpm)
        scaled = abs(t) * spec.torque_scale / t_unit
        check_within("event.torque_table", [w, t], scaled, 0.0, TORQUE_MAX, torque, newton_metres)
    law = spec.windmill
    if law is not None:
        check_within(
            "event.windmill.free_speed",
            law.free_speed,
            law.free_speed * per_rpm,
            FREQUENCY_MIN,
            FREQUENCY_MAX,
            speed,
            rpm,
        )
        scaled = law.stall_torque * spec.torque_scale / t_unit
        check_within("event.windmill.stall_torque", law.stall_torque, scaled, 0.0, TORQUE_MAX, torque, newton_metres)
    if spec.duration is not None:
        # the record's size and the step budget are checked with the system (rubdyn.analysis.event.check_event_budget)
        time = f"a time in 1/omega_r ({1.0 / w_r:g} s)" if physical else "a time in 1/omega_r"
        check_within(
            "event.duration", spec.duration, spec.duration * w_r, 0.0, DURATION_MAX, time, "s" if physical else ""
        )
    if spec.duration is not None and spec.release_speed is not None:
        if not spec.release_duration <= spec.duration:
            raise ValueError(
                f"event.release_duration = {shown(spec.release_duration)}: must be within [0, {spec.duration:g}] "
                "(event.duration): the unbalance changes within the run"
            )
