"""Every ``$ rubdyn ...`` line of README.md's console blocks runs as written.

Each command runs in this process (`conftest.run_in_process`), from a temporary folder
holding a copy of the repository's ``examples/``, so its relative paths resolve as from the
repository root and its outputs stay out of the tree. A command that reads a file another
README command writes (``--overlay sweep.nc``, ``plot-study study.zarr``) runs that command
first. Long runs get a short override appended (click keeps the last value of a repeated
option), so the README's own arguments are all parsed and checked; the longest are ``slow``.
"""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest

from conftest import run_in_process

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: what the commands need from the repository, copied into each run's folder
NEEDED = ("examples",)
#: exit codes of a command that ran: 0 done, 1 finished and wrote its outputs with a runaway or a failed point
RAN = (0, 1)
#: the README's placeholders, and what a user would put there
PLACEHOLDERS = {"CONFIG": "examples/coupled.toml"}
#: options whose value is a file the command reads
INPUT_OPTIONS = ("--overlay", "--table", "--torque")
#: options whose value is a file or folder the command writes
OUTPUT_OPTIONS = ("--out", "-o")
#: README commands that cannot run here, and why
SKIPPED = {
    "--scheduler tcp://HEAD:8786": "needs a running Dask scheduler at the placeholder address HEAD",
}
#: a short override appended to a long README command (its README prefix: the arguments added);
#: numbers are in the config's own units (rpm for examples/engine, Omega/omega_r otherwise)
SHORTER = {
    "rubdyn reproduce --out reproduction": ("--quick",),
    "rubdyn sweep examples/coupled.toml --start 0.2 --stop 2.0 --step 0.01": ("--step", "0.3"),
    "rubdyn sweep examples/options.toml": ("--step", "0.2"),
    "rubdyn ramp --profile linear": ("--rate", "0.05"),
    "rubdyn ramp examples/coupled.toml --profile linear": ("--rate", "0.05"),
    "rubdyn ramp CONFIG --profile exponential": ("--tau", "4"),
    "rubdyn hb examples/coupled.toml": ("--harmonics", "5", "--max-points", "12"),
    "rubdyn sweep examples/two_stations.toml": ("--step", "0.2"),
    "rubdyn hb examples/two_stations.toml": ("--harmonics", "5"),
    "rubdyn event examples/windmilling_event.toml --out": ("--duration", "5"),
    "rubdyn event examples/windmilling_event.toml --blade-off": ("--duration", "5"),
    "rubdyn campbell examples/engine/engine.toml": ("--step", "600"),
    "rubdyn sweep examples/engine/engine.toml": ("--step", "400"),
    "rubdyn hb examples/engine/engine.toml": ("-H", "4"),
}
#: README commands still too long for the default suite after their override (about 8 s or more each)
SLOW = (
    "rubdyn reproduce",
    "rubdyn study",
    "rubdyn plot-study",  # it draws the store a study writes first
    "rubdyn sweep examples/engine/engine.toml",  # the reduced engine's transients: 8 s at 4 speeds
    "rubdyn hb examples/engine/engine.toml",  # and the engine sweep it overlays
)


def readme_commands(text: str) -> list[str]:
    """The ``$ rubdyn ...`` lines of the console blocks of ``text``, continuation lines joined."""
    commands: list[str] = []
    for block in re.findall(r"^```console\n(.*?)^```", text, flags=re.S | re.M):
        current: str | None = None
        for line in block.splitlines():
            if current is not None:
                current += " " + line.strip()
            elif line.startswith("$ rubdyn"):
                current = line[2:].strip()
            else:
                continue  # output shown after a command, or another program
            if current.endswith("\\"):
                current = current[:-1].rstrip()
            else:
                commands.append(current)
                current = None
    return commands


COMMANDS = readme_commands(README.read_text())


def argv_of(command: str) -> list[str]:
    """The arguments after ``rubdyn``: comments dropped, placeholders filled in."""
    return [PLACEHOLDERS.get(word, word) for word in shlex.split(command, comments=True)[1:]]


def option_values(argv: list[str], options: tuple[str, ...]) -> list[str]:
    return [argv[k + 1] for k, word in enumerate(argv[:-1]) if word in options]


def files_read(argv: list[str]) -> list[str]:
    """The files a command reads that are not configs: option values, and plot-study's store."""
    read = option_values(argv, INPUT_OPTIONS)
    if argv[0] == "plot-study":
        read.append(argv[1])
    return read


def shortened(command: str) -> list[str]:
    extra = next((args for prefix, args in SHORTER.items() if command.startswith(prefix)), ())
    return [*argv_of(command), *extra]


def is_slow(command: str) -> bool:
    return any(command.startswith(prefix) for prefix in SLOW)


def test_the_readme_has_commands_and_every_override_matches_one() -> None:
    assert len(COMMANDS) >= 20, COMMANDS
    for prefix in (*SHORTER, *SLOW, *SKIPPED):
        assert any(c.startswith(prefix) or prefix in c for c in COMMANDS), f"no README command matches {prefix!r}"
    assert all(c.startswith("rubdyn ") and not c.endswith("\\") for c in COMMANDS)


def test_continued_lines_are_joined_and_comments_dropped() -> None:
    text = "```console\n$ rubdyn sweep a.toml --start 1 \\\n      --stop 2   # note\nshown output\n```\n"
    assert readme_commands(text) == ["rubdyn sweep a.toml --start 1 --stop 2   # note"]
    assert argv_of(readme_commands(text)[0]) == ["sweep", "a.toml", "--start", "1", "--stop", "2"]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    """A folder with a copy of what the README's commands need from the repository root."""
    where = tmp_path_factory.mktemp("readme")
    for name in NEEDED:
        shutil.copytree(ROOT / name, where / name)
    return where


def run(command: str, where: Path, ran: set[str]) -> None:
    """Run a README command in ``where``, after the README commands that write the files it reads."""
    argv = shortened(command)
    for needed in files_read(argv):
        if (where / needed).exists():
            continue
        writers = [c for c in COMMANDS if needed in option_values(argv_of(c), OUTPUT_OPTIONS)]
        assert writers, f"{command!r} reads {needed}, which no README command writes"
        run(writers[0], where, ran)
    res = run_in_process(*argv, cwd=where)
    assert res.returncode in RAN, f"{command!r} (run as {argv}) exited {res.returncode}:\n{res.stderr[-3000:]}"
    ran.add(command)


def _param(command: str):
    marks = [pytest.mark.slow] if is_slow(command) else []
    reason = next((why for needle, why in SKIPPED.items() if needle in command), None)
    if reason:
        marks.append(pytest.mark.skip(reason=reason))
    return pytest.param(command, marks=marks, id=" ".join(argv_of(command)[:2]))


@pytest.fixture(scope="module")
def ran() -> set[str]:
    return set()


@pytest.mark.parametrize("command", [_param(c) for c in COMMANDS])
def test_readme_command_runs_as_written(command: str, workdir: Path, ran: set[str]) -> None:
    if command in ran:  # already run first, for another command that reads what it writes
        return
    run(command, workdir, ran)
