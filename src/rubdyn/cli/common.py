"""What the CLI modules share: the consoles (no markup and no emoji codes, so user text prints as it
is), the options every command spells the same way (config argument, --formulation, --out, --plot,
--workers, --rpm, --start/--stop), the config loader, speeds in rpm, the mapping of library argument
names to flags, the exit codes, the number format and the tables of numbers (never cut)."""

from __future__ import annotations

import functools
import math
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer

from rubdyn.errors import ConfigError, RubdynError, shown

#: the width of a console that writes to a pipe or a file: lines break where the text does, tables keep every digit
UNBOUNDED_WIDTH = 10_000


def _console_class():
    """`rich.console.Console` that never cuts a table cell, and is as wide as its text when it does not write to a terminal.

    rich takes the width of a pipe from ``COLUMNS`` or the terminal the process
    started in, and cuts table cells to fit it (``8.994...`` for ``8.9941e-11``);
    on a terminal the tables it prints fold a cell that does not fit (`folded`).
    """
    from rich.console import Console, ConsoleDimensions

    class NeverCut(Console):
        @property
        def size(self) -> ConsoleDimensions:
            size = super().size
            return size if self.is_terminal else ConsoleDimensions(UNBOUNDED_WIDTH, size.height)

        def print(self, *objects, **options) -> None:
            super().print(*map(folded, objects), **options)

    return NeverCut


class LazyConsole:
    """A `rich.console.Console` made at its first use, so that ``--help`` does not import rich (~40 ms).

    Every attribute is the console's; ``options`` are its constructor's.
    The consoles print text as it is: no markup (``[red]``), no emoji codes
    (``:x:``), no highlighting, whatever a file name or a user's value holds.
    """

    def __init__(self, **options) -> None:
        self._options = {"markup": False, "emoji": False, "highlight": False, **options}
        self._console = None

    def get(self):
        """The console itself (made now if it is not yet), for what takes a `rich.console.Console`."""
        if self._console is None:
            self._console = _console_class()(**self._options)
        return self._console

    def __getattr__(self, name: str):
        return getattr(self.get(), name)


out = LazyConsole()
err = LazyConsole(stderr=True)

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
            help="Not needed: the numbers on the command line are in the config's own units, rpm and s for a "
            "config in physical units ([dimensional] or SI), Omega/omega_r and 1/omega_r for a normalised one. "
            f"Kept for older command lines (an error with a normalised config).{extra}",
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
START_HELP = "Lowest speed of the range, > 0 (rpm for a physical config, else Omega/omega_r)"
STOP_HELP = "Highest speed of the range, > --start; --direction sets the order"


def start_option(default: float):
    """``--start``: a speed in the config's units; ``default`` (normalised) when not given."""
    help_text = f"{START_HELP}; default {default:g} omega_r (in rpm for a physical config)."
    return Annotated[float | None, typer.Option("--start", help=help_text, show_default=False)]


def stop_option(default: float):
    """``--stop``: a speed in the config's units; ``default`` (normalised) when not given."""
    help_text = f"{STOP_HELP}; default {default:g} omega_r (in rpm for a physical config)."
    return Annotated[float | None, typer.Option("--stop", help=help_text, show_default=False)]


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


def physical_numbers(cfg, rpm: bool) -> bool:
    """Whether the numbers on this command line are in physical units (rpm, s, rpm/s): those of a physical config.

    One rule for every command: numbers are in the config's own units.
    ``--rpm`` on a physical config is accepted and not needed (said once);
    on a normalised config it is an error, never a reinterpretation.
    """
    from rubdyn.config.units import output_scales

    physical = output_scales(cfg) is not None
    if rpm and not physical:
        raise ConfigError(
            "--rpm needs a [dimensional] config or a general config in SI units (omega_r is unknown); numbers on "
            "the command line of a normalised config are normalised (Omega/omega_r, 1/omega_r): leave --rpm out",
            "rpm",
        )
    if rpm and RPM_NOTE not in _NOTES:
        _NOTES.append(RPM_NOTE)
    return physical


RPM_NOTE = (
    "note: --rpm is not needed: the config is in physical units, so the numbers on the command line are in its "
    "units (rpm, s, rpm/s) with or without it"
)
_NOTES: list[str] = []  # said once the inputs are checked (`say_notes`): an error stays one line


def say_notes() -> None:
    """Print the notes on the command line's input (once each), now that every input is checked."""
    while _NOTES:
        err.print(_NOTES.pop(0), highlight=False, soft_wrap=True)


def speed_value(
    cfg, value: float | None, argument: str, rpm: bool, *, step: bool = False, default: float | None = None
) -> float:
    """A speed (or a speed ``step``) from the command line as ``Omega/omega_r``: in rpm for a physical config.

    ``value`` None: the command's ``default``, a normalised speed (the same shaft speed in either units).
    """
    from rubdyn.config.checks import check_speed
    from rubdyn.config.limits import FREQUENCY_MAX, FREQUENCY_MIN
    from rubdyn.config.units import rpm_to_speed, speed_to_rpm

    physical = physical_numbers(cfg, rpm)
    if value is None:
        if default is None:
            raise ConfigError(f"give {argument}", argument)
        return default
    if not physical:
        return check_speed(value, argument, step=step)
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(f"{argument} must be a finite number > 0 (rpm), got {shown(value)}", argument)
    speed = rpm_to_speed(cfg, value)
    if not step and not FREQUENCY_MIN <= speed <= FREQUENCY_MAX:
        low, high = speed_to_rpm(cfg, FREQUENCY_MIN), speed_to_rpm(cfg, FREQUENCY_MAX)
        raise ConfigError(
            f"{argument} must be a finite number in [{low:.6g}, {high:.6g}] rpm for this config "
            f"({FREQUENCY_MIN:g} to {FREQUENCY_MAX:g} times omega_r), got {shown(value)}",
            argument,
        )
    return speed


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


class ErasedOnError:
    """A rich progress display that leaves nothing behind when bad input (a `RubdynError`) stops the command.

    The error is then the one line on stderr: a pipe or a file gets a progress
    display once, when it stops, and a terminal keeps its last state, unless
    the display is transient. ``with`` gives the display itself.
    """

    def __init__(self, progress) -> None:
        self.progress = progress

    def __enter__(self):
        return self.progress.__enter__()

    def __exit__(self, kind, exc, traceback):
        if kind is not None and issubclass(kind, RubdynError):
            # stop the live display alone: `Progress.stop` would end a display on a pipe with an empty line
            self.progress.live.transient = True
            self.progress.live.stop()
            return False
        return self.progress.__exit__(kind, exc, traceback)


def progress_bar():
    """The progress display of the long commands (sweep, ramp, reproduce, study), on stderr.

    Descriptions print as they are (no markup): they may hold a file name.
    The inputs are checked by then: the notes on them are said first.
    """
    say_notes()
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return ErasedOnError(
        Progress(
            TextColumn("{task.description}", markup=False),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}", markup=False),
            TimeElapsedColumn(),
            TextColumn("ETA", markup=False),
            TimeRemainingColumn(),
            console=err.get(),
            transient=False,
        )
    )


def folded(renderable):
    """``renderable`` with the columns of its tables (a `rich.console.Group` of them too) folding a cell that does
    not fit onto more lines: no number is cut to ``...``. Anything else is returned as it is."""
    for column in getattr(renderable, "columns", ()):
        column.overflow = "fold"
    for part in getattr(renderable, "renderables", ()):
        folded(part)
    return renderable


class OutputFormat(str, Enum):
    table = "table"
    csv = "csv"
    json = "json"


def format_option(what: str):
    """The ``--format`` option of a command that prints ``what`` as a table on stdout."""
    return Annotated[
        OutputFormat,
        typer.Option(
            "--format",
            help=f"How stdout gives {what}: table (for reading), csv or json (one record per row, every number "
            "in full, for programs; the notes and 'wrote FILE' lines then go to stderr).",
        ),
    ]


@dataclass(frozen=True)
class Field:
    """A column of a printed table: its ``key`` in csv and json, its ``header`` and ``cell`` text in the table."""

    key: str
    header: str
    cell: Callable[[Any], str] = str


def _plain(value):
    """A cell's value as csv and json write it: Python numbers, strings and lists (NaN and infinities as None)."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item"):  # a numpy scalar
        value = value.item()
    if isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return str(value)


def _csv_cell(value) -> str:
    """A plain value (`_plain`) as a csv cell: floats in full (``repr``), lists space-separated, None empty."""
    if value is None:
        return ""
    if isinstance(value, list):
        return " ".join(_csv_cell(v) for v in value)
    return repr(value) if isinstance(value, float) else str(value)


def print_rows(title: str, fields: list[Field], rows: list[dict], output_format: OutputFormat) -> None:
    """Print ``rows`` (dicts keyed by the fields' keys) on stdout as a table, csv or json (`OutputFormat`).

    The table shows each value as its field's ``cell`` says, folded to fit a
    narrow terminal; csv has a header of keys and json is a list of objects,
    both with every number in full (``repr``): a program reads the values.
    The notes on the inputs are said first (on stderr).
    In csv a list is one cell, its items separated by spaces; a NaN is empty
    in csv and null in json.
    """
    say_notes()
    if output_format is OutputFormat.table:
        from rich.table import Table

        table = Table(title=title)
        for field in fields:
            table.add_column(field.header, justify="right")
        for row in rows:
            table.add_row(*(field.cell(row[field.key]) for field in fields))
        out.print(table)
        return
    records = [{field.key: _plain(row[field.key]) for field in fields} for row in rows]
    if output_format is OutputFormat.json:
        import json

        sys.stdout.write(json.dumps(records, allow_nan=False) + "\n")
        return
    import csv

    writer = csv.writer(sys.stdout, lineterminator="\n")
    writer.writerow([field.key for field in fields])
    writer.writerows([_csv_cell(value) for value in record.values()] for record in records)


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


def print_reduction(attrs, console=None) -> None:
    """A ROSS rotor's reduction line (sizes and error) from a result's attributes, and its warning on stderr.

    ``console``: where the line goes (default stdout; stderr where stdout holds csv or json rows).
    """
    line = attrs.get("rotor_reduction_summary")
    if line:
        (console or out).print(line, highlight=False, soft_wrap=True)
    if attrs.get("rotor_reduction_warning"):
        err.print(attrs["rotor_reduction_warning"], highlight=False, soft_wrap=True)
