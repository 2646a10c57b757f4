"""What the CLI modules share: the consoles (no markup, so user text prints as it is), the config
argument and formulation option every command takes, the config loader and the number format."""

from __future__ import annotations

import functools
import math
import os
import sys
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

out = Console(markup=False, highlight=False)
err = Console(stderr=True, markup=False, highlight=False)


class FormulationChoice(str, Enum):
    rotor_stator = "rotor-stator"
    paper = "paper"
    coupled = "coupled"


ConfigArg = Annotated[
    Path | None,
    typer.Argument(help="TOML config file; omitted: the paper's Table 1 defaults.", show_default=False),
]
FormulationOpt = Annotated[
    FormulationChoice | None,
    typer.Option(
        "--formulation",
        "-f",
        help="Override the config's formulation: rotor-stator (eq. 6-7), paper (eq. 8-13 made well-posed), "
        "coupled (supports move with the wing).",
        show_default=False,
    ),
]


#: the matplotlib backend of the CLI: it draws figures to files and never opens a window
FILE_BACKEND = "Agg"


def use_file_backend() -> None:
    """Make matplotlib draw off-screen, whatever backend the environment names (a headless server has no GUI).

    Before matplotlib is imported this only sets ``MPLBACKEND``, so commands that draw nothing
    (``--help``, bad input) do not pay for importing it.
    """
    if "matplotlib" in sys.modules:
        import matplotlib

        matplotlib.use(FILE_BACKEND)
    else:
        os.environ["MPLBACKEND"] = FILE_BACKEND


def load(config: Path | None, formulation: FormulationChoice | None):
    """The config of a command: the file (or the defaults) with the --formulation override."""
    from rubdyn.config.schema import load_config

    return load_config(config, formulation=formulation.value if formulation else None)


def check_outputs(out_path: Path | None, **plots: Path | None) -> None:
    """Refuse, before computing, a NetCDF ``--out`` or figure options rubdyn cannot write (`check_output_path`)."""
    from rubdyn.io import check_output_path

    if out_path is not None:
        check_output_path(out_path, kind="file", option="--out")
    for name, path in plots.items():
        if path is not None:
            check_output_path(path, kind="figure", option="--" + name.replace("_", "-"))


def keeps_finished_work(command):
    """Run a command under `rubdyn.analysis.sweep.InterruptGuard`: Ctrl-C stops its sweeps at the next
    finished point, and no later Ctrl-C (while it finishes or writes) loses what is done."""

    @functools.wraps(command)
    def guarded(*args, **kwargs):
        from rubdyn.analysis.sweep import InterruptGuard

        with InterruptGuard():
            return command(*args, **kwargs)

    return guarded


def fmt(value, digits: int = 5) -> str:
    """A number for a summary table; NaN or None as n/a."""
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}g}"


def progress_bar():
    """The progress display of the long commands (sweep, ramp, reproduce, study), on stderr."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=err,
        transient=False,
    )
