"""Shared fixtures: the `rubdyn` command, in this process or in a fresh one.

`cli` runs the command in this process through `rubdyn.cli.app.main`, so a
library error becomes the same one line on stderr and exit code 2 as for a
user; it is the default for CLI tests. `cli_process` starts
``python -m rubdyn`` in a new interpreter, for what only a real process shows:
the exit code of the entry point, signals, the numba cache, a first run.
Both return a `subprocess.CompletedProcess` (``returncode``, ``stdout``,
``stderr``), so a test reads the same either way.
"""

from __future__ import annotations

import contextlib
import inspect
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import rubdyn

#: the folder whose ``rubdyn`` package this test run imported: the fresh process imports the same one
SOURCE_ROOT = Path(rubdyn.__file__).resolve().parents[1]
#: a generous bound on one CLI run in a fresh process (a cold numba cache compiles for a minute)
PROCESS_TIMEOUT_S = 600


def _exit_code(exc: SystemExit) -> int:
    """The process exit status `sys.exit(code)` gives: None is 0, a message is 1."""
    if exc.code is None:
        return 0
    return exc.code if isinstance(exc.code, int) else 1


def _runner() -> CliRunner:
    """A runner that keeps stderr apart (click < 8.2 mixes it into stdout unless told not to)."""
    if "mix_stderr" in inspect.signature(CliRunner).parameters:
        return CliRunner(mix_stderr=False)
    return CliRunner()


def run_in_process(*args, cwd: str | Path | None = None, env: dict[str, str] | None = None):
    """``rubdyn ARGS`` through `rubdyn.cli.app.main` in this process, output captured.

    `main` reads ``sys.argv`` and maps library errors to ``error: ...`` and exit 2
    (internal errors to exit 3) exactly as the installed command does.
    """
    from rubdyn.cli.app import main

    argv = ["rubdyn", *map(str, args)]
    runner = _runner()
    with contextlib.chdir(cwd or Path.cwd()), runner.isolation(env=env) as streams:
        stdout, stderr = streams[0], streams[1]
        saved, sys.argv = sys.argv, argv
        try:
            main()
            code = 0
        except SystemExit as exc:
            code = _exit_code(exc)
        finally:
            sys.argv = saved
            sys.stdout.flush()
            sys.stderr.flush()
        out = stdout.getvalue().decode(runner.charset, "replace")
        err = stderr.getvalue().decode(runner.charset, "replace")
    return subprocess.CompletedProcess(argv, code, out, err)


class ProcessRunner:
    """``python -m rubdyn ARGS`` in a fresh interpreter that imports the tested source tree."""

    def command(self, *args) -> list[str]:
        return [sys.executable, "-m", "rubdyn", *map(str, args)]

    def env(self, changes: dict[str, str | None] | None = None) -> dict[str, str]:
        """This process's environment with ``changes`` (a value of None removes the variable)."""
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(SOURCE_ROOT), env.get("PYTHONPATH", "")) if p)
        for key, value in (changes or {}).items():
            if value is None:
                env.pop(key, None)
            else:
                env[key] = value
        return env

    def __call__(self, *args, cwd=None, env=None, timeout: float = PROCESS_TIMEOUT_S):
        return subprocess.run(
            self.command(*args), capture_output=True, text=True, cwd=cwd, env=self.env(env), timeout=timeout
        )


@pytest.fixture(scope="session")
def cli():
    """Run ``rubdyn ARGS`` in this process: ``cli("simulate", "--speed", "1", cwd=tmp_path)``."""
    return run_in_process


@pytest.fixture(scope="session")
def cli_process():
    """Run ``python -m rubdyn ARGS`` in a new process; ``.command(...)``/``.env()`` for `subprocess.Popen`."""
    return ProcessRunner()
