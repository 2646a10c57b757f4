"""What the CLI modules share: the consoles (no markup, so user text prints as it is), the options
every command spells the same way (config argument, --formulation, --out, --plot, --workers, --rpm,
--start/--stop), the config loader, speeds in rpm, the mapping of library argument names to flags,
the exit codes and the number format."""

from __future__ import annotations

import functools
import math
import os
import sys
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from rubdyn.errors import ConfigError, shown


class LazyConsole:
    """A `rich.console.Console` made at its first use, so that ``--help`` does not import rich (~40 ms).

    Every attribute is the console's; ``options`` are its constructor's.
    """

    def __init__(self, **options) -> None:
        self._options = options
        self._console = None

    def get(self):
        """The console itself (made now if it is not yet), for what takes a `rich.console.Console`."""
        if self._console is None:
            from rich.console import Console

            self._console = Console(**self._options)
        return self._console

    def __getattr__(self, name: str):
        return getattr(self.get(), name)


out = LazyConsole(markup=False, highlight=False)
err = LazyConsole(stderr=True, markup=False, highlight=False)

# exit codes of every command
EXIT_DONE = 0
EXIT_ENDED_EARLY = 1  # finished, but the physics ended a run early (runaway) or points/tasks failed numerically
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3
EXIT_INTERRUPTED = 130
EXIT_CODES_HELP = (
    "Exit codes (every command): 0 done; 1 finished and wrote its outputs, but the physics ended a run "
    "early (a runaway) or some points or tasks failed numerically (stderr says which); 2 bad input (one "
    "line on stderr naming it); 3 internal error (a bug: please report it, RUBDYN_DEBUG=1 shows the "
    "traceback); 130 interrupted (Ctrl-C or SIGTERM; what was finished is written)."
)

# the library's argument names and the flags the CLI takes them under (error messages say the flag)
FLAGS = {
    "speed": "--speed",
    "start": "--start",
    "stop": "--stop",
    "step": "--step",
    "direction": "--direction",
    "workers": "--workers",
    "keep": "--keep",
    "harmonics": "--harmonics",
    "samples": "--samples",
    "ds_max": "--ds-max",
    "max_points": "--max-points",
    "stability": "--stability",
    "quadrature": "--quadrature",
    "scheduler": "--scheduler",
    "dt": "--dt",
    "window": "--window",
}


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


def rpm_flag(extra: str = ""):
    """The ``--rpm`` flag: the speeds on the command line are in rpm (``extra``: what else changes units)."""
    return Annotated[
        bool,
        typer.Option(
            "--rpm",
            help="The speeds on this command line are in rpm (needs a [dimensional] config); without it they "
            f"are Omega/omega_r.{extra}",
        ),
    ]


RpmFlag = rpm_flag()
WorkersOpt = Annotated[
    int | None,
    typer.Option(
        "--workers",
        help="Parallel workers, an integer >= 1 (default: every core): threads for sweep, processes of the "
        "local Dask cluster for study.",
        show_default=False,
    ),
]
START_HELP = "Lowest speed of the range, > 0 (Omega/omega_r, or rpm with --rpm)."
STOP_HELP = "Highest speed of the range, > --start; --direction sets the order."
StartOpt = Annotated[float, typer.Option("--start", help=START_HELP)]
StopOpt = Annotated[float, typer.Option("--stop", help=STOP_HELP)]


def out_option(what: str):
    """The ``--out/-o`` option of a command that writes ``what`` as NetCDF."""
    return Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help=f"Write {what} as NetCDF (.nc; an existing file is replaced).", show_default=False
        ),
    ]


def plot_option(what: str):
    """The ``--plot/-p`` option of a command that saves ``what`` as a figure."""
    return Annotated[
        Path | None,
        typer.Option(
            "--plot", "-p", help=f"Save {what} (.png, .pdf, .svg; an existing file is replaced).", show_default=False
        ),
    ]


def flag_errors(command):
    """Run a command so that a library error names the flag (``--step``), not the argument (``step``)."""

    @functools.wraps(command)
    def run(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except ConfigError as exc:
            raise exc.renamed(FLAGS) from None

    return run


def load(config: Path | None, formulation: FormulationChoice | None):
    """The config of a command: the file (or the defaults) with the --formulation override."""
    from rubdyn.config.schema import load_config

    return load_config(config, formulation=formulation.value if formulation else None)


def speed_value(cfg, value: float, argument: str, rpm: bool) -> float:
    """A speed from the command line as ``Omega/omega_r``: checked, and converted from rpm with ``--rpm``."""
    from rubdyn.config.checks import check_speed
    from rubdyn.config.units import rpm_to_speed

    if not rpm:
        return check_speed(value, argument)
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(f"{argument} must be a finite number > 0 (rpm), got {shown(value)}", argument)
    from rubdyn.config.units import output_scales

    if output_scales(cfg) is None:
        raise ConfigError(
            f"--rpm needs a [dimensional] config or a general config in SI units (omega_r is unknown); "
            f"give {argument} as Omega/omega_r",
            argument,
        )
    return rpm_to_speed(cfg, value)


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
        console=err.get(),
        transient=False,
    )


#: a command-line usage error (unknown option, unparsable value) is cut to this many characters
USAGE_MESSAGE_LENGTH = 300


def click_exceptions():
    """The exception classes of the click that typer runs on (recent typer bundles its own copy)."""
    try:
        from typer import _click as click_module
    except ImportError:
        import click as click_module
    return click_module.exceptions


def usage_line(exc) -> str:
    """A click usage error as one bounded line that names the command."""
    message = " ".join(exc.format_message().split())
    ctx = getattr(exc, "ctx", None)
    command = ctx.info_name if ctx is not None and ctx.parent is not None else None
    text = f"rubdyn {command}: {message}" if command else message
    return text if len(text) <= USAGE_MESSAGE_LENGTH else text[: USAGE_MESSAGE_LENGTH - 3] + "..."


def print_reduction(attrs) -> None:
    """A ROSS rotor's reduction line (sizes and error) from a result's attributes, and its warning on stderr."""
    line = attrs.get("rotor_reduction_summary")
    if line:
        out.print(line, highlight=False, soft_wrap=True)
    if attrs.get("rotor_reduction_warning"):
        err.print(attrs["rotor_reduction_warning"], highlight=False, soft_wrap=True)
