"""The unit constants of the package, defined once (`rubdyn.config.units` uses them for every conversion)."""

from __future__ import annotations

import math

SECONDS_PER_MINUTE = 60.0
RAD_PER_REV = 2.0 * math.pi
RPM_TO_RAD_PER_S = RAD_PER_REV / SECONDS_PER_MINUTE
MM_PER_M = 1e3
