"""The ``rubdyn`` command line: a thin typed layer over the Python API.

`app` assembles the application from one module per command (`simulate`,
`modes`, `sweep`, `reproduce`, `study`, `plot_study`, `hb`, `ramp`, `event`,
`campbell`); `common` holds the shared options.

`main` is the entry point of the ``rubdyn`` process (the console script,
``python -m rubdyn``): it makes SIGTERM stop a command as Ctrl-C does
(`terminate_as_interrupt`), keeps Dask out of the commands that do not use it
(`keep_out_unused`), runs `rubdyn.cli.app.main`, and on the way out removes
any temporary file an interrupted write left (`rubdyn.io.remove_temporaries`).
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Sequence

#: the commands that run on Dask (study) or read the Zarr stores it writes lazily (plot-study)
DASK_COMMANDS = frozenset({"study", "plot-study"})
#: the packages the other commands keep out of the process
DASK_PACKAGES = ("dask", "distributed")
#: the exit code of an interrupted command (`rubdyn.cli.common.EXIT_INTERRUPTED`, not imported before it is needed)
INTERRUPTED_EXIT = 130


def command_name(args: Sequence[str]) -> str | None:
    """The command a ``rubdyn`` command line runs: its first word that is not an option (None: no command)."""
    return next((arg for arg in args if not arg.startswith("-")), None)


def keep_out_unused(args: Sequence[str]) -> None:
    """Make Dask unimportable in this process unless the command of ``args`` uses it.

    xarray imports ``dask.array`` whenever it builds a Dataset and Dask is
    installed, and ``distributed`` when it writes NetCDF (some 0.8 s together),
    though no command but those of `DASK_COMMANDS` holds a Dask array. A
    ``None`` entry in `sys.modules` makes ``import dask`` fail and
    `importlib.util.find_spec` report it missing, so xarray works on NumPy
    alone. Only for a whole process (the entry point): xarray remembers
    whether Dask exists.
    """
    if command_name(args) in DASK_COMMANDS:
        return
    for name in DASK_PACKAGES:
        sys.modules.setdefault(name, None)


def _terminate(signum: int, frame) -> None:
    """SIGTERM handled as SIGINT is at this moment: by the handler in force, else as a KeyboardInterrupt."""
    handler = signal.getsignal(signal.SIGINT)
    if callable(handler):
        handler(signum, frame)
    else:  # SIGINT ignored (a background job) or not handled from Python: SIGTERM still stops the command
        raise KeyboardInterrupt


def terminate_as_interrupt() -> None:
    """Make SIGTERM do in this process what Ctrl-C does.

    Batch schedulers, ``timeout``, systemd and container runtimes stop a
    process with SIGTERM, whose default ends it at once, losing what it
    finished and leaving temporary files. With this, a SIGTERM goes to the
    SIGINT handler in force when it arrives: a command under
    `rubdyn.analysis.sweep.InterruptGuard` (sweep, reproduce, event) stops at
    the next finished piece of work and writes it; any other stops with a
    KeyboardInterrupt (exit 130), which removes the temporary of a write in
    progress. Worker threads are unaffected (Python runs signal handlers in
    the main thread only), and so are Dask's worker processes (fresh
    interpreters that do not run this entry point).
    """
    signal.signal(signal.SIGTERM, _terminate)


def main() -> None:
    """The entry point of the ``rubdyn`` process: `terminate_as_interrupt`, `keep_out_unused`, `rubdyn.cli.app.main`."""
    terminate_as_interrupt()
    try:
        keep_out_unused(sys.argv[1:])
        from rubdyn.cli import clock

        clock.start(sys.argv[1:])
        try:
            from rubdyn.cli.app import main as run
        except KeyboardInterrupt:  # before any command started: there is nothing to keep
            sys.stderr.write("interrupted\n")
            sys.exit(INTERRUPTED_EXIT)
        run()
    finally:
        io = sys.modules.get("rubdyn.io")  # loaded only by a command that writes
        if io is not None:
            io.remove_temporaries()
