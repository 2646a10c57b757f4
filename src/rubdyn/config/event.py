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
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import BeforeValidator, Field, model_validator

from rubdyn.config.base import NonNegative, Positive, _Section

MIN_TABLE_ROWS = 2  # a torque table is linear between its rows: it needs two at least
DEFAULT_SAMPLES_PER_PERIOD = 32  # output samples per shaft period at the release speed


def _rows(value):
    """TOML arrays of ``[speed, torque]`` pairs as a tuple of tuples (pydantic's strict mode wants tuples)."""
    if isinstance(value, list):
        return tuple(tuple(row) if isinstance(row, list) else row for row in value)
    return value


TorqueRows = Annotated[tuple[tuple[float, float], ...], BeforeValidator(_rows)]
Drag = Annotated[
    tuple[NonNegative, NonNegative, NonNegative], BeforeValidator(lambda v: tuple(v) if isinstance(v, list) else v)
]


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
    blade_off: NonNegative | None = None
    blade_angle: Annotated[float, Field(ge=-360.0, le=360.0)] = 0.0
    blade_node: str | None = None
    torque: str | None = None
    torque_table: TorqueRows | None = None
    windmill: Windmill | None = None
    torque_scale: Positive = 1.0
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
