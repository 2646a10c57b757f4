"""The command's clock: its wall time so far, and the time numba spent compiling kernels.

An analysis's ``wall_time_s`` is timed by the analysis and includes any
kernel it compiled on the way: on an empty cache that is most of a first
command (docs/performance.md). The entry point starts this clock
(`rubdyn.cli.main`) and, for the commands that run kernels, listens to
numba's compile events (a kernel loaded from the cache is not compiled), so a
summary can say the three apart.
"""

from __future__ import annotations

import time

#: asking for a command's help runs no kernel
HELP_FLAGS = frozenset({"--help", "-h"})
#: the commands that run compiled kernels, whose compile time is measured
KERNEL_COMMANDS = frozenset({"simulate", "sweep", "hb", "ramp", "event", "campbell", "modes", "study", "reproduce"})

_started = time.perf_counter()
_listeners: list = []


def start(args) -> None:
    """Start the clock at the command's start; listen to numba's compiles if the command of ``args`` runs kernels."""
    global _started
    _started = time.perf_counter()
    command = next((arg for arg in args if not arg.startswith("-")), None)
    if command in KERNEL_COMMANDS and not HELP_FLAGS.intersection(args) and not _listeners:
        from numba.core import event

        listener = event.TimingListener()
        event.register("numba:compile", listener)
        _listeners.append(listener)


def elapsed() -> float:
    """Seconds since the command started."""
    return time.perf_counter() - _started


def compile_seconds() -> float | None:
    """Seconds numba spent compiling kernels so far (``None``: not measured in this process)."""
    if not _listeners:
        return None
    listener = _listeners[0]
    return float(listener.duration) if listener.done else 0.0


def stamp(ds, compiled_before: float | None) -> None:
    """Record in ``ds``'s attributes the command's time so far, its compile time, and the computation without it.

    ``compiled_before``: `compile_seconds` when the analysis started, so the
    compiling done inside the analysis's own clock is taken out of it.
    """
    seconds = compile_seconds()
    if seconds is None or compiled_before is None:
        return
    ds.attrs["compile_time_s"] = seconds
    ds.attrs["command_wall_time_s"] = elapsed()
    ds.attrs["computation_time_s"] = max(float(ds.attrs["wall_time_s"]) - (seconds - compiled_before), 0.0)
