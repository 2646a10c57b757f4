"""Checks of run arguments given outside a config (a speed on the command line or in a call)."""

from __future__ import annotations

import math

from rubdyn.config.limits import FREQUENCY_MAX, FREQUENCY_MIN
from rubdyn.errors import ConfigError, shown


def check_speed(speed: float, name: str = "speed", *, step: bool = False) -> float:
    """A speed ``Omega/omega_r`` must be a finite number in ``[FREQUENCY_MIN, FREQUENCY_MAX]``.

    These are the bounds of every frequency of a config (`rubdyn.config.limits`):
    beyond the top ``Omega^2`` times a mass overflows, and a run would print
    amplitudes of 0 at an infinite speed with exit 0; below the bottom a
    period overflows. A ``step`` (of a sweep, a diagram) has no lower bound but 0:
    too small a step is refused by the count of speeds it gives.
    """
    try:
        value = float(speed)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"{name} must be a number > 0 (Omega/omega_r), got {shown(speed)}", name) from None
    low = 0.0 if step else FREQUENCY_MIN
    if not math.isfinite(value) or not low <= value <= FREQUENCY_MAX or value == 0.0:
        interval = f"(0, {FREQUENCY_MAX:g}]" if step else f"[{FREQUENCY_MIN:g}, {FREQUENCY_MAX:g}]"
        raise ConfigError(f"{name} must be a finite number in {interval} (Omega/omega_r), got {shown(speed)}", name)
    return value


def check_flag(value: object, name: str) -> bool:
    """A yes/no argument must be ``True`` or ``False`` (a numpy bool too): a string such as ``"yes"`` is refused."""
    import numpy as np

    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ConfigError(f"{name} = {shown(value)}: must be True or False", name)


def check_count(value: object, name: str, low: int, high: int, what: str) -> int:
    """A whole number of ``what`` in ``[low, high]`` (the upper bound keeps the arrays it sizes in memory)."""
    import numpy as np

    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
        raise ConfigError(f"{name} = {shown(value)}: must be a whole number of {what} from {low} to {high}", name)
    return int(value)


def check_instance(value: object, kind: type | tuple[type, ...], name: str, allowed: str) -> object:
    """``value`` if it is an instance of ``kind``, else a ConfigError naming ``name``, what is ``allowed`` and the type."""
    if isinstance(value, kind):
        return value
    raise ConfigError(f"{name} must be {allowed}, got {type(value).__name__} {shown(value)}", name)


def as_dataset(value: object, name: str):
    """``value`` as an xarray Dataset: a Dataset as it is, or the path (str or Path) of a result file, opened.

    A result file is one rubdyn wrote (``--out``, `rubdyn.write_netcdf`): its
    root group is read into memory and the file closed. Anything else is a
    ConfigError naming ``name``.
    """
    from pathlib import Path

    import xarray as xr

    if isinstance(value, xr.Dataset):
        return value
    if isinstance(value, (str, Path)):
        path = Path(value)
        if not path.is_file():
            raise ConfigError(f"{name} = {shown(str(value))}: no such result file", name)
        try:
            return xr.load_dataset(path)
        except Exception as exc:  # noqa: BLE001  (any reader's failure is a file that is not a result)
            raise ConfigError(
                f"{name} = {shown(str(value))}: not a result file rubdyn can read ({type(exc).__name__})", name
            ) from None
    raise ConfigError(
        f"{name} must be an xarray Dataset of a rubdyn result or the path of a result file, "
        f"got {type(value).__name__} {shown(value)}",
        name,
    )


def check_callable(value: object, name: str) -> None:
    """An optional callback (``progress=``) must be None or callable."""
    if value is not None and not callable(value):
        raise ConfigError(f"{name} must be a function or None, got {type(value).__name__} {shown(value)}", name)


def check_number(value: object, name: str, allowed: str, low: float = -math.inf) -> float:
    """A finite real number ``>= low`` (not a bool, not a string), else a ConfigError saying what is ``allowed``."""
    import numpy as np

    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f"{name} must be {allowed}, got {type(value).__name__} {shown(value)}", name)
    number = float(value)
    if not math.isfinite(number) or number < low:
        raise ConfigError(f"{name} must be {allowed}, got {shown(value)}", name)
    return number


def check_path(value: object, name: str) -> None:
    """A file argument must be a path: a str or an os.PathLike."""
    import os

    if not isinstance(value, (str, os.PathLike)):
        raise ConfigError(
            f"{name} must be a path (str or pathlib.Path), got {type(value).__name__} {shown(value)}", name
        )


def as_states(value: object, name: str, shape: tuple[int, ...], what: str):
    """A float array of ``shape`` from start states (``state0=``): ConfigError "``name`` must have ``what``" if not."""
    import numpy as np

    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        array = None
    if array is None or array.shape != shape:
        got = f"shape {array.shape}" if array is not None else f"{type(value).__name__} {shown(value)}"
        raise ConfigError(f"{name} must have {what} (numbers of shape {shape}), got {got}", name)
    return array
