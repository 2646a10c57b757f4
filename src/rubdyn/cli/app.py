"""The `rubdyn` command: the typer application, assembled from one module per command, and its entry point.

Every command reads a config (TOML, optional: none means the paper's Table 1
case), calls one API function, prints a summary and writes the Dataset.
Library errors (`RubdynError`) become one line on stderr and exit code 2; a
run the physics ended early, or numerical failures, exit 1 (`EXIT_CODES_HELP`).

The commands live in `rubdyn.cli.simulate`, `.modes`, `.sweep`, `.reproduce`,
`.study`, `.plot_study`, `.hb`, `.ramp`, `.event` and `.campbell`; their names
(and the helpers of simulate, sweep and study) are re-exported here, their old
place, for one release.
"""

from __future__ import annotations

import os
import sys

import typer

from rubdyn.cli.common import EXIT_CODES_HELP
from rubdyn.errors import RubdynError, shown

INTERNAL_MESSAGE_LENGTH = 400  # an internal error's text is cut there (it may hold user input)

app = typer.Typer(
    name="rubdyn",
    help=(
        "Nonlinear rotor/stator rub of a windmilling aero-engine on a flexible wing.\n\n"
        "A config in physical units ([dimensional], or a general config in SI) takes and gives numbers in its "
        "units: mm, s, rpm, N; a normalised one in units of the clearance h, 1/omega_r and Omega/omega_r. A CONFIG is a TOML file; every key is optional and an empty file "
        "(or no file) is the reference paper's Table 1 case. See README.md for every key.\n\n"
        "Numbers on the command line are in the config's units (--rpm is not needed); "
        "a speed range is --start < --stop and --direction sets the order."
    ),
    epilog=EXIT_CODES_HELP,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)
from rubdyn.cli.campbell import campbell  # noqa: E402
from rubdyn.cli.common import (  # noqa: E402
    EXIT_BAD_INPUT,
    EXIT_DONE,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    click_exceptions,
    err,
    usage_line,
    use_file_backend,
)
from rubdyn.cli.event import event  # noqa: E402
from rubdyn.cli.hb import hb  # noqa: E402
from rubdyn.cli.modes import modes  # noqa: E402
from rubdyn.cli.plot_study import plot_study  # noqa: E402
from rubdyn.cli.ramp import ramp  # noqa: E402
from rubdyn.cli.reproduce import reproduce  # noqa: E402
from rubdyn.cli.simulate import _normalised_line, _summary_table, simulate  # noqa: E402, F401
from rubdyn.cli.study import _study_results, study  # noqa: E402, F401
from rubdyn.cli.sweep import (  # noqa: E402, F401
    SWEEP_START,
    SWEEP_STEP,
    SWEEP_STOP,
    DirectionChoice,
    hardest_rotor_node,
    sweep,
    sweep_station_lines,
)
from rubdyn.cli.sweep import Bars as _Bars  # noqa: E402, F401

#: the commands in the order the help lists them
COMMANDS = (
    ("simulate", simulate),
    ("modes", modes),
    ("sweep", sweep),
    ("reproduce", reproduce),
    ("study", study),
    ("plot-study", plot_study),
    ("hb", hb),
    ("ramp", ramp),
    ("event", event),
    ("campbell", campbell),
)
for _name, _command_function in COMMANDS:
    app.command(name=_name)(_command_function)


class _Interrupted(BaseException):
    """A KeyboardInterrupt (Ctrl-C, SIGTERM) out of a command, carried past typer, which would make it a silent 130."""


def _command():
    """The click command of `app`, out of whose parsing and commands a KeyboardInterrupt comes as `_Interrupted`."""
    group = typer.main.get_command(app)

    def keeping_interrupts(method):
        def run(*args, **kwargs):
            try:
                return method(*args, **kwargs)
            except KeyboardInterrupt:
                raise _Interrupted from None

        return run

    group.make_context = keeping_interrupts(group.make_context)
    group.invoke = keeping_interrupts(group.invoke)
    return group


def main() -> None:
    """Entry point: run the app, turning library errors into one line and exit 2, an interrupt into exit 130."""
    use_file_backend()
    clicks = click_exceptions()
    try:
        code = _command().main(standalone_mode=False)
    except getattr(clicks, "NoArgsIsHelpError", ()) as exc:  # click >= 8.2: bare `rubdyn` shows the help
        exc.show()
        sys.exit(EXIT_DONE)
    except clicks.ClickException as exc:  # usage errors: an unknown option, a value that does not parse
        err.print(f"error: {usage_line(exc)}", highlight=False, soft_wrap=True)
        sys.exit(EXIT_BAD_INPUT)
    except (typer.Abort, KeyboardInterrupt, _Interrupted):
        err.print("interrupted: nothing more is written (a file reported as written is complete)", highlight=False)
        sys.exit(EXIT_INTERRUPTED)
    except RubdynError as exc:
        err.print(f"error: {exc}", highlight=False, soft_wrap=True)
        sys.exit(EXIT_BAD_INPUT)
    except Exception as exc:
        if os.environ.get("RUBDYN_DEBUG"):
            raise
        err.print(
            f"internal error: {type(exc).__name__}: {shown(str(exc), INTERNAL_MESSAGE_LENGTH)} "
            "(set RUBDYN_DEBUG=1 for the traceback; please report)",
            highlight=False,
            soft_wrap=True,
        )
        sys.exit(EXIT_INTERNAL)
    sys.exit(code if isinstance(code, int) else EXIT_DONE)


if __name__ == "__main__":
    main()
