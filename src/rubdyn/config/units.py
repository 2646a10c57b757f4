"""Shaft speeds in rpm and the normalised speed ``Omega/omega_r`` (one conversion for the whole package).

A normalised speed needs ``omega_r = sqrt(k_r/m_r)`` in rad/s, which only a
config with a ``[dimensional]`` table knows (docs/theory.md §1).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from rubdyn.config.system import reference_factors
from rubdyn.errors import ConfigError

SECONDS_PER_MINUTE = 60.0
RAD_PER_REV = 2.0 * math.pi
RPM_TO_RAD_PER_S = RAD_PER_REV / SECONDS_PER_MINUTE


def omega_r(cfg, what: str = "a speed in rpm") -> float:
    """The rotor's natural frequency in rad/s, or a ConfigError saying ``what`` needs a [dimensional] config.

    A general config in SI units has ``omega_ref = sqrt(k_ref/m_ref)`` instead
    (`rubdyn.config.system.reference_scales`).
    """
    scales = output_scales(cfg)
    if scales is not None:
        return scales.omega_r
    if getattr(cfg, "formulation", None) == "general":
        raise ConfigError(
            f'{what} needs a general config in SI units ([system] units = "SI"; omega_ref is unknown); '
            "give Omega/omega_r instead"
        )
    raise ConfigError(f"{what} needs a [dimensional] config (omega_r is unknown); give Omega/omega_r instead")


class Scales(NamedTuple):
    """What one normalised unit is in SI: the unit speed ``omega_r`` (rad/s) and the unit stiffness (N/m)."""

    omega_r: float
    rotor_stiffness: float


def output_scales(cfg) -> Scales | None:
    """The SI scales of a dimensional config or of a general config in SI units, else ``None`` (normalised input).

    Lengths are in mm in both, so a force is the unit stiffness times 1e-3.
    """
    if getattr(cfg, "formulation", None) == "general":
        if cfg.system is None or cfg.system.units != "SI":
            return None
        ref = reference_factors(cfg)
        return Scales(ref["omega_ref"], ref["reference_stiffness"])
    if cfg.dimensional is None:
        return None
    return Scales(cfg.dimensional.omega_r, cfg.dimensional.rotor_stiffness)


def speed_per_rpm(cfg) -> float:
    """The normalised speed ``Omega/omega_r`` of 1 rpm."""
    return RPM_TO_RAD_PER_S / omega_r(cfg)


def rpm_to_speed(cfg, rpm: float) -> float:
    """``Omega/omega_r`` of a shaft speed in rpm."""
    return rpm * speed_per_rpm(cfg)


def speed_to_rpm(cfg, speed: float) -> float:
    """The shaft speed in rpm of ``Omega/omega_r = speed``."""
    return speed * omega_r(cfg) / RPM_TO_RAD_PER_S


def rad_per_s_to_rpm(value: float) -> float:
    """An angular frequency in rad/s as rpm."""
    return value / RPM_TO_RAD_PER_S


def hz_to_rpm(hz: float) -> float:
    """A frequency in Hz as revolutions per minute."""
    return hz * SECONDS_PER_MINUTE
