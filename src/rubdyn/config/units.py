"""The one boundary between the user's units and rubdyn's normalised ones (docs/theory.md §1).

A config in physical units (a ``[dimensional]`` table, or a general config with
``[system] units = "SI"``) is normalised once, on loading: lengths stay in mm,
a unit of time is ``1/omega_ref`` and a unit of speed ``omega_ref`` (rad/s),
forces are in units of the reference stiffness times 1 mm. `Scales` records
what one normalised unit of each quantity is in SI, computed once per config
(`scales_of`). Solvers see only normalised numbers.

Results are labelled here, at the way out (`finish`): each variable names its
*quantity* (``length``, ``force``, ``speed``, ...) in its ``quantity``
attribute, and `finish` writes its ``units`` (UDUNITS strings that pint
parses) and, for a physical config, multiplies it by its scale. A normalised
config keeps normalised numbers with ``units = "1"`` and a ``normalisation``
attribute saying what they are relative to. Every file carries its `Scales`
once, as JSON in the ``rubdyn_scales`` attribute, so `normalised` and
`physical` go either way. Numbers on the command line are in the config's own
units too (`to_normalised`).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

from rubdyn.config.constants import MM_PER_M, RAD_PER_REV, RPM_TO_RAD_PER_S, SECONDS_PER_MINUTE
from rubdyn.errors import ConfigError

__all__ = ["MM_PER_M", "RAD_PER_REV", "RPM_TO_RAD_PER_S", "SECONDS_PER_MINUTE"]

#: the dataset attribute that holds a result's `Scales` (JSON)
SCALES_ATTR = "rubdyn_scales"
#: the dataset attribute that says which units a result is in
SYSTEM_ATTR = "unit_system"
PHYSICAL = "physical"
NORMALISED = "normalised"
#: the attribute of a result that maps each converted scalar attribute to its units (JSON)
ATTRIBUTE_UNITS = "attribute_units"
#: the variable attribute that names a variable's quantity (a key of `QUANTITIES`)
QUANTITY = "quantity"
DIMENSIONLESS = "1"


@dataclass(frozen=True)
class Scales:
    """What one normalised unit is in SI: ``frequency`` (rad/s), ``stiffness`` (N/m) and ``length`` (m).

    The others follow: force ``stiffness * length`` (N), time
    ``1/frequency`` (s), torque and energy ``force * length`` (N m, J),
    inertia ``torque / frequency^2`` (kg m^2), and the shaft speed
    ``frequency`` rad/s in rpm. A normalised config has all of them 1 and
    ``physical = False``.
    """

    physical: bool
    frequency: float
    stiffness: float
    length: float

    @property
    def force(self) -> float:
        return self.stiffness * self.length

    @property
    def time(self) -> float:
        return 1.0 / self.frequency

    @property
    def torque(self) -> float:
        return self.force * self.length

    @property
    def energy(self) -> float:
        return self.force * self.length

    @property
    def inertia(self) -> float:
        return self.force * self.length / self.frequency**2

    @property
    def rpm(self) -> float:
        """The rpm of one unit of shaft speed."""
        return self.frequency / RPM_TO_RAD_PER_S

    @property
    def omega_r(self) -> float:
        """The unit speed in rad/s (``omega_r`` of the Jeffcott model, ``omega_ref`` of a general one)."""
        return self.frequency

    @property
    def rotor_stiffness(self) -> float:
        """The unit stiffness in N/m (``k_r`` of the Jeffcott model, ``k_ref`` of a general one)."""
        return self.stiffness

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> Scales:
        return cls(**json.loads(text))


NORMALISED_SCALES = Scales(physical=False, frequency=1.0, stiffness=1.0, length=1.0)


class Quantity(NamedTuple):
    """How one kind of result is labelled: its physical units, its scale, and what its normalised value is relative to."""

    units: str
    factor: Any  # Scales -> float: SI units of the physical unit per normalised unit
    normalisation: str


def _per_mm(s: Scales) -> float:
    return s.length * MM_PER_M


#: every kind of result rubdyn writes; lengths are in mm (the unit of a physical config's lengths)
QUANTITIES: dict[str, Quantity] = {
    "length": Quantity("mm", _per_mm, "length / clearance unit (h, or 1 mm for a physical config)"),
    "velocity": Quantity("mm/s", lambda s: _per_mm(s) * s.frequency, "velocity / (length unit * omega_ref)"),
    "acceleration": Quantity(
        "m/s^2", lambda s: s.length * s.frequency**2, "acceleration / (length unit * omega_ref^2)"
    ),
    "time": Quantity("s", lambda s: s.time, "time * omega_ref"),
    "speed": Quantity("rpm", lambda s: s.rpm, "shaft speed Omega / omega_ref"),
    "speed_rate": Quantity("rpm/s", lambda s: s.rpm * s.frequency, "dOmega/dt / omega_ref^2"),
    "angular_frequency": Quantity("rad/s", lambda s: s.frequency, "angular frequency / omega_ref"),
    "frequency": Quantity("Hz", lambda s: s.frequency / RAD_PER_REV, "angular frequency / omega_ref"),
    "rate": Quantity("1/s", lambda s: s.frequency, "rate / omega_ref"),
    "force": Quantity("N", lambda s: s.force, "force / (reference stiffness * length unit)"),
    "torque": Quantity("N m", lambda s: s.torque, "torque / (reference stiffness * length unit^2)"),
    "energy": Quantity("J", lambda s: s.energy, "energy / (reference stiffness * length unit^2)"),
    "power": Quantity(
        "W", lambda s: s.energy * s.frequency, "power / (reference stiffness * length unit^2 * omega_ref)"
    ),
    "inertia": Quantity("kg m^2", lambda s: s.inertia, "polar inertia / (reference mass * length unit^2)"),
    "angle": Quantity("rad", lambda s: 1.0, ""),
    "dimensionless": Quantity(DIMENSIONLESS, lambda s: 1.0, ""),
}


def _reference_factors(cfg: Any) -> dict[str, float]:
    from rubdyn.config.system import reference_factors

    return reference_factors(cfg)


def output_scales(cfg: Any) -> Scales | None:
    """The `Scales` of a dimensional config or of a general config in SI units, else ``None`` (normalised input)."""
    scales = scales_of(cfg)
    return scales if scales.physical else None


def scales_of(cfg: Any) -> Scales:
    """The `Scales` of ``cfg``: SI for a config in physical units, `NORMALISED_SCALES` otherwise.

    Lengths are in mm in both physical kinds, so a force unit is the unit
    stiffness times 1 mm.
    """
    length = 1.0 / MM_PER_M
    if getattr(cfg, "formulation", None) == "general":
        if cfg.system is None or cfg.system.units != "SI":
            return NORMALISED_SCALES
        ref = _reference_factors(cfg)
        return Scales(True, ref["omega_ref"], ref["reference_stiffness"], length)
    if getattr(cfg, "dimensional", None) is None:
        return NORMALISED_SCALES
    return Scales(True, cfg.dimensional.omega_r, cfg.dimensional.rotor_stiffness, length)


def omega_r(cfg, what: str = "a speed in rpm") -> float:
    """The unit speed in rad/s, or a ConfigError saying ``what`` needs a config in physical units."""
    scales = output_scales(cfg)
    if scales is not None:
        return scales.omega_r
    if getattr(cfg, "formulation", None) == "general":
        raise ConfigError(
            f'{what} needs a general config in SI units ([system] units = "SI"; omega_ref is unknown); '
            "give Omega/omega_r instead"
        )
    raise ConfigError(f"{what} needs a [dimensional] config (omega_r is unknown); give Omega/omega_r instead")


def speed_per_rpm(cfg) -> float:
    """The normalised speed ``Omega/omega_r`` of 1 rpm."""
    return RPM_TO_RAD_PER_S / omega_r(cfg)


def rpm_to_speed(cfg, rpm: float) -> float:
    """``Omega/omega_r`` of a shaft speed in rpm."""
    return rpm * speed_per_rpm(cfg)


def speed_to_rpm(cfg, speed: float) -> float:
    """The shaft speed in rpm of ``Omega/omega_r = speed``."""
    return speed * omega_r(cfg) / RPM_TO_RAD_PER_S


def hz_to_rpm(hz: float) -> float:
    """A frequency in Hz as revolutions per minute."""
    return hz * SECONDS_PER_MINUTE


# --- inputs in physical units, normalised (the config's own tables and the command line) ---------------------


class EventInputs(NamedTuple):
    """An ``[event]`` table's numbers normalised (`event_inputs`); ``duration`` None when not given."""

    speeds: Any
    torques: Any
    drag: tuple[float, float, float]
    inertia: float
    release_speed: float
    release_time: float
    release_duration: float
    duration: float | None


def event_inputs(cfg, spec, table) -> EventInputs:
    """The numbers of an ``[event]`` table (rpm, s, N m, kg m^2 for a physical config) and its torque ``table``.

    ``table``: ``(speed, torque)`` rows in the same units. The drag
    ``d0 + d1 Omega + d2 Omega^2`` has ``Omega`` in rad/s for a physical
    config. A normalised config's numbers are returned as they are.
    """
    sc = output_scales(cfg)
    length = 1.0 / MM_PER_M
    w_r, t_unit = (1.0, 1.0) if sc is None else (sc.omega_r, sc.rotor_stiffness * length * length)
    per_rpm = 1.0 if sc is None else speed_per_rpm(cfg)
    time_factor = 1.0 if sc is None else w_r
    inertia = spec.inertia if sc is None else spec.inertia * w_r * w_r / t_unit
    d0, d1, d2 = spec.drag
    return EventInputs(
        speeds=table[:, 0] * per_rpm,
        torques=table[:, 1] * spec.torque_scale / t_unit,
        drag=(d0 / t_unit, d1 * w_r / t_unit, d2 * w_r * w_r / t_unit),
        inertia=inertia,
        release_speed=spec.release_speed * per_rpm,
        release_time=spec.release_time * time_factor,
        release_duration=spec.release_duration * time_factor,
        duration=spec.duration * time_factor if spec.duration is not None else None,
    )


def ramp_inputs(cfg, **fields) -> dict:
    """Ramp fields given in rpm, rpm/s and s (a config in physical units) as normalised ones.

    ``start``, ``stop`` in rpm become ``Omega/omega_r``; ``rate`` in rpm/s
    becomes ``omega_r^2`` units; ``tau``, ``duration`` in s and a table of
    ``(s, rpm)`` rows become ``1/omega_r`` and ``Omega/omega_r``.
    """
    w_r = omega_r(cfg, "a ramp in rpm")
    per_rpm = speed_per_rpm(cfg)
    out = dict(fields)
    for key in ("start", "stop"):
        if out.get(key) is not None:
            out[key] = out[key] * per_rpm
    if out.get("rate") is not None:
        out["rate"] = out["rate"] * per_rpm / w_r
    for key in ("tau", "duration"):
        if out.get(key) is not None:
            out[key] = out[key] * w_r
    if out.get("table") is not None:
        out["table"] = tuple((t * w_r, v * per_rpm) for t, v in out["table"])
    return out


# --- numbers on the command line ------------------------------------------------------------------------------


def to_normalised(cfg, quantity: str, value: float) -> float:
    """A number in the config's own units of ``quantity`` as a normalised one (identity for a normalised config)."""
    scales = scales_of(cfg)
    if not scales.physical:
        return value
    return value / QUANTITIES[quantity].factor(scales)


# --- results ---------------------------------------------------------------------------------------------------


def tag(quantity: str, **attrs) -> dict:
    """Variable attributes naming ``quantity`` (`finish` adds the units)."""
    if quantity not in QUANTITIES:
        raise KeyError(quantity)
    return {QUANTITY: quantity, **attrs}


def _label(attrs: dict, physical: bool) -> None:
    """Set ``units`` (and ``normalisation``) of a tagged variable's attributes, physical or normalised."""
    q = QUANTITIES[attrs[QUANTITY]]
    if physical:
        attrs["units"] = q.units
        attrs.pop("normalisation", None)
        return
    attrs["units"] = q.units if q.units in ("rad", DIMENSIONLESS) else DIMENSIONLESS
    if q.normalisation:
        attrs["normalisation"] = q.normalisation


def _rescale_variables(ds, scales: Scales, to_physical: bool) -> None:
    """Label every tagged variable of ``ds`` (in place) and multiply it by its scale, or divide it going back."""
    for name in list(ds.variables):
        attrs = dict(ds[name].attrs)
        if QUANTITY not in attrs:
            continue
        factor = float(QUANTITIES[attrs[QUANTITY]].factor(scales)) if scales.physical else 1.0
        _label(attrs, scales.physical and to_physical)
        if factor != 1.0:
            values = ds[name].values
            ds[name] = ds[name].copy(data=values * factor if to_physical else values / factor)
        ds[name].attrs = attrs


def _scaled(value, factor: float):
    import numpy as np

    if factor == 1.0:
        return value
    if isinstance(value, (list, tuple)):
        return [v * factor for v in value]
    return np.asarray(value) * factor if not isinstance(value, float) else value * factor


def finish(ds, scales: Scales, attributes: dict[str, str] | None = None, *, convert: bool = True):
    """Label ``ds`` (units on every tagged variable, ``rubdyn_scales``) and, for a physical config, convert it.

    ``attributes`` maps scalar attributes to their quantity; they are
    converted alike and their units listed in ``attribute_units``. A
    normalised config's values are left untouched (bit for bit). Returns a
    new dataset; ``ds`` must be in normalised units. ``convert=False`` labels
    the result as normalised but keeps the scales, so `physical` converts it
    on demand (a result derived from a normalised copy, `finish_like`).
    """
    if ds.attrs.get(SYSTEM_ATTR) == PHYSICAL:
        raise ValueError("finish() takes a normalised dataset")
    if not convert:
        labelled = finish(ds, NORMALISED_SCALES, attributes)
        labelled.attrs[SCALES_ATTR] = scales.to_json()
        return labelled
    out = ds.copy()
    _rescale_variables(out, scales, True)
    _finish_attributes(out, scales, attributes or {}, 1)
    out.attrs[SCALES_ATTR] = scales.to_json()
    out.attrs[SYSTEM_ATTR] = PHYSICAL if scales.physical else NORMALISED
    return out


def _finish_attributes(ds, scales: Scales, attributes: dict[str, str], direction: int) -> None:
    """Convert the listed scalar attributes (``direction`` 1: to physical, -1: back) and list their units."""
    listed = json.loads(ds.attrs.get(ATTRIBUTE_UNITS, "{}"))
    quantities = {**{k: v["quantity"] for k, v in listed.items()}, **attributes}
    for name, quantity in quantities.items():
        if name not in ds.attrs:
            continue
        q = QUANTITIES[quantity]
        factor = float(q.factor(scales)) if scales.physical else 1.0
        if factor != 1.0:
            ds.attrs[name] = _scaled(ds.attrs[name], factor if direction > 0 else 1.0 / factor)
        physical = scales.physical and direction > 0
        listed[name] = {"quantity": quantity, "units": q.units if physical else DIMENSIONLESS}
    if listed:
        ds.attrs[ATTRIBUTE_UNITS] = json.dumps(listed, sort_keys=True)


def normalised_value(ds, quantity: str, value):
    """A number (or array) in the units of result ``ds`` as a normalised one (itself for a normalised result)."""
    if value is None or not is_physical(ds):
        return value
    import numpy as np

    factor = float(QUANTITIES[quantity].factor(scales_in(ds)))
    return np.asarray(value, dtype=float) / factor if np.ndim(value) else float(value) / factor


def finish_like(out, source, attributes: dict[str, str] | None = None):
    """`finish` a result derived from ``source``: in physical units if ``source`` is, with its scales."""
    return finish(out, scales_in(source), attributes, convert=is_physical(source))


def scales_in(ds) -> Scales:
    """The `Scales` a result carries (`NORMALISED_SCALES` for a result without them)."""
    text = ds.attrs.get(SCALES_ATTR)
    return Scales.from_json(text) if text else NORMALISED_SCALES


def is_physical(ds) -> bool:
    return ds.attrs.get(SYSTEM_ATTR) == PHYSICAL


def normalised(ds):
    """``ds`` in rubdyn's normalised units (itself if it already is)."""
    if not is_physical(ds):
        return ds
    scales = scales_in(ds)
    out = ds.copy()
    _rescale_variables(out, scales, False)
    _finish_attributes(out, scales, {}, -1)
    out.attrs[SYSTEM_ATTR] = NORMALISED
    return out


def physical(ds):
    """``ds`` in the config's physical units (itself if it already is, or if its config is normalised)."""
    if is_physical(ds):
        return ds
    scales = scales_in(ds)
    if not scales.physical:
        return ds
    found = json.loads(ds.attrs.get(ATTRIBUTE_UNITS, "{}"))
    return finish(ds, scales, {k: v["quantity"] for k, v in found.items()})


def factors(ds) -> dict[str, float]:
    """Per quantity, what a figure multiplies the normalised numbers of ``ds`` by to draw them in its config's units."""
    scales = scales_in(ds)
    return {name: float(q.factor(scales)) if scales.physical else 1.0 for name, q in QUANTITIES.items()}


def said(value: float, quantity: str, scales: Scales, digits: int = 5) -> str:
    """A normalised number for a message, in the config's own units (``"677.81 rpm"``, or ``"0.2245"``)."""
    if not scales.physical:
        return f"{value:.{digits}g}"
    q = QUANTITIES[quantity]
    return f"{value * q.factor(scales):.{digits}g} {q.units}"


def attribute_units(ds, name: str) -> str | None:
    """The units of a converted scalar attribute of ``ds``, or ``None``."""
    entry = json.loads(ds.attrs.get(ATTRIBUTE_UNITS, "{}")).get(name)
    return entry["units"] if entry else None
