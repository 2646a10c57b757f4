"""The ``rubdyn`` command line: a thin typed layer over the Python API.

`app` holds the application and the simulate/modes/sweep/study/reproduce
commands, `hb` and `ramp` one command each, `common` the shared options.

`main` is the entry point of the ``rubdyn`` process (the console script,
``python -m rubdyn``): it keeps Dask out of the commands that do not use it
(`keep_out_unused`), then runs `rubdyn.cli.app.main`.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

#: the commands that run on Dask (study) or read the Zarr stores it writes lazily (plot-study)
DASK_COMMANDS = frozenset({"study", "plot-study"})
#: the packages the other commands keep out of the process
DASK_PACKAGES = ("dask", "distributed")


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


def main() -> None:
    """The entry point of the ``rubdyn`` process: `keep_out_unused`, then `rubdyn.cli.app.main`."""
    keep_out_unused(sys.argv[1:])
    from rubdyn.cli.app import main as run

    run()
