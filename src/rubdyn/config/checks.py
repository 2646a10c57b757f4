"""Checks of run arguments given outside a config (a speed on the command line or in a call)."""

from __future__ import annotations

import math

from rubdyn.errors import ConfigError, shown


def check_speed(speed: float, name: str = "speed") -> float:
    """A speed ``Omega/omega_r`` must be a finite number > 0."""
    try:
        value = float(speed)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"{name} must be a number > 0 (Omega/omega_r), got {shown(speed)}", name) from None
    if not math.isfinite(value) or value <= 0.0:
        raise ConfigError(f"{name} must be a finite number > 0 (Omega/omega_r), got {shown(speed)}", name)
    return value
