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


class Timed:
    """``with Timed() as run: ...``: the wall time of the block and the compiling done in it (``run.wall``, ``run.compile``)."""

    def __enter__(self) -> Timed:
        self._compiled, self._started = compile_seconds() or 0.0, elapsed()
        return self

    def __exit__(self, *exc) -> None:
        self.wall = elapsed() - self._started
        self.compile = (compile_seconds() or 0.0) - self._compiled


def stamp(ds, run: Timed) -> None:
    """Record in ``ds``'s attributes the command's time so far, its compile time, and the ``run`` without compiling."""
    seconds = compile_seconds()
    if seconds is None:
        return
    ds.attrs["compile_time_s"] = seconds
    ds.attrs["command_wall_time_s"] = elapsed()
    ds.attrs["computation_time_s"] = max(run.wall - run.compile, 0.0)
