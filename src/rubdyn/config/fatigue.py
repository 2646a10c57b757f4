"""The ``[fatigue]`` table: a Basquin S-N curve of a mount in load terms and the diversion time (docs/theory.md §17).

The curve gives the number of cycles to failure of a load amplitude ``S``,

    N(S) = N_ref (S_ref / S)^m        (eq. 61)

with slope ``m > 0`` (``slope``), reference amplitude ``S_ref`` (``reference_load``)
and its life ``N_ref`` (``reference_cycles``). An optional ``endurance_limit`` is an
amplitude at or below which a cycle does no damage (a plain cut-off). Loads are in
newtons for a dimensional config or a general config in SI units, else in the
normalised force unit ``k_r`` times one length unit (docs/theory.md §1); the curve is
given in the same unit as the loads it is applied to. ``diversion_minutes`` is the
time spent windmilling at the analysed state (the diversion flight, default 180 min).

Bounds (one line naming the key): ``0 < slope <= 100``, ``1 <= reference_cycles
<= 1e30``, ``0 < diversion_minutes <= 1e4``, and, relative to the config's
force unit (`check_fatigue`), ``reference_load`` within ``[1e-12, 1e12]`` and
``endurance_limit`` at most ``1e12`` of it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import model_validator

from rubdyn.config.base import _Section
from rubdyn.config.constants import MM_PER_M
from rubdyn.config.limits import LOAD_MAX, LOAD_MIN, check_within
from rubdyn.errors import shown

#: the default time of a diversion flight spent windmilling (minutes)
DIVERSION_MINUTES = 180.0
#: the longest diversion (minutes): about a week, past any flight
DIVERSION_MINUTES_MAX = 1e4
#: the steepest Basquin exponent: measured S-N curves of metals and composites stay below 30
SLOPE_MAX = 100.0
#: the life at the reference load: at least one cycle, at most far past any S-N test
CYCLES_MIN, CYCLES_MAX = 1.0, 1e30


class Fatigue(_Section):
    """A Basquin S-N curve ``N = N_ref (S_ref/S)^m`` on the load amplitude, the diversion duration, and a limit load.

    ``limit_load`` (optional, the config's force units: N for a physical
    config) is the supports' static allowable: an event draws it on its
    load envelope and gives each support's peak load against it.
    Every error names the key and says the allowed range in one line
    (``fatigue.slope = 0: an S-N curve with a non-positive slope ...``).
    """

    slope: float
    reference_load: float
    reference_cycles: float
    endurance_limit: float | None = None
    diversion_minutes: float = DIVERSION_MINUTES
    limit_load: float | None = None

    @model_validator(mode="after")
    def _physical(self) -> Fatigue:
        checks = (
            ("slope", self.slope > 0.0, "an S-N curve with a non-positive slope; the Basquin exponent m must be > 0"),
            (
                "reference_load",
                self.reference_load > 0.0,
                "an S-N curve with a non-positive reference load; the amplitude S_ref must be > 0",
            ),
            (
                "reference_cycles",
                self.reference_cycles > 0.0,
                "an S-N curve with a non-positive number of reference cycles; N_ref must be > 0",
            ),
            (
                "endurance_limit",
                self.endurance_limit is None or self.endurance_limit >= 0.0,
                "an S-N curve with a negative endurance limit; it must be >= 0 (or unset: no limit)",
            ),
            (
                "diversion_minutes",
                self.diversion_minutes > 0.0,
                "a diversion must last a time > 0 (minutes)",
            ),
            (
                "limit_load",
                self.limit_load is None or self.limit_load > 0.0,
                "a limit load must be > 0 (the supports' static allowable, in the config's force units)",
            ),
            ("slope", self.slope <= SLOPE_MAX, f"the Basquin exponent m must be within (0, {SLOPE_MAX:g}]"),
            (
                "reference_cycles",
                CYCLES_MIN <= self.reference_cycles <= CYCLES_MAX,
                f"N_ref must be within [{CYCLES_MIN:g}, {CYCLES_MAX:g}] cycles",
            ),
            (
                "diversion_minutes",
                self.diversion_minutes <= DIVERSION_MINUTES_MAX,
                f"a diversion must last a time within (0, {DIVERSION_MINUTES_MAX:g}] minutes",
            ),
        )
        for key, ok, text in checks:
            if not ok:
                raise ValueError(f"fatigue.{key} = {shown(getattr(self, key))}: {text}")
        return self

    def cycles_to_failure(self, amplitude: np.ndarray) -> np.ndarray:
        """``N(S)`` of eq. 61 for each amplitude ``S``; infinite at or below the endurance limit and at ``S = 0``."""
        return 1.0 / self.damage_per_cycle(amplitude)

    def damage_per_cycle(self, amplitude: np.ndarray) -> np.ndarray:
        """``1/N(S) = (S/S_ref)^m / N_ref`` for each amplitude (0 at or below the endurance limit).

        Taken as ``exp(m log(S/S_ref))`` so that a steep slope on a small
        amplitude underflows to 0 instead of raising, and a huge one is inf.
        """
        s = np.abs(np.asarray(amplitude, dtype=float))
        with np.errstate(divide="ignore", over="ignore"):  # a cycle far above S_ref breaks the part: inf
            out = np.exp(self.slope * np.log(s / self.reference_load)) / self.reference_cycles
        limit = self.endurance_limit
        if limit is not None:
            out = np.where(s <= limit, 0.0, out)
        return out

    def describe(self) -> str:
        """One line for reports: the curve and the diversion time."""
        text = f"N = {self.reference_cycles:g} ({self.reference_load:g}/S)^{self.slope:g}"
        if self.endurance_limit is not None:
            text += f", no damage at S <= {self.endurance_limit:g}"
        return f"{text}; diversion {self.diversion_minutes:g} min"


def check_fatigue(cfg: Any, curve: Fatigue) -> None:
    """The curve's loads within `LOAD_MIN` ... `LOAD_MAX` of ``cfg``'s force unit (``k_r`` times the length unit).

    In N for a dimensional config or a general config in SI units (the unit
    is ``k_r`` times 1 mm); one ValueError line naming the key.
    """
    from rubdyn.config import units

    sc = units.output_scales(cfg)
    newtons = sc.rotor_stiffness / MM_PER_M if sc is not None else 1.0
    quantity = f"a load in k_r L ({newtons:g} N)" if sc is not None else "a load in k_r L"
    unit = "N" if sc is not None else ""
    load = curve.reference_load
    check_within("fatigue.reference_load", load, load / newtons, LOAD_MIN, LOAD_MAX, quantity, unit)
    limit = curve.endurance_limit
    if limit is not None:
        check_within("fatigue.endurance_limit", limit, limit / newtons, 0.0, LOAD_MAX, quantity, unit)
    if curve.limit_load is not None:
        load = curve.limit_load
        check_within("fatigue.limit_load", load, load / newtons, LOAD_MIN, LOAD_MAX, quantity, unit)
