"""What the command line imports: the help needs none of the numerical stack, and a simulate that
writes NetCDF never imports Dask or the harmonic-balance code.

Each case runs in a fresh interpreter and reports the modules it holds at the
end (`sys.modules`; an entry of ``None`` is a module kept out, not imported).
These are structural checks of the import graph, not timings.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rubdyn.cli import command_name

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: packages whose import alone costs a tenth of a second or more
NUMERICAL = ("numpy", "numba", "scipy", "xarray", "pandas", "h5netcdf", "matplotlib", "rich")
DASK = ("dask", "distributed")
HB_MODULES = ("rubdyn.hb",)
#: the rubdyn modules the help may import: the command line, its errors, the package root
HELP_MODULES = {
    "rubdyn",
    "rubdyn._compat",
    "rubdyn.errors",
    "rubdyn.cli",
    "rubdyn.cli.app",
    "rubdyn.cli.campbell",
    "rubdyn.cli.common",
    "rubdyn.cli.hb",
    "rubdyn.cli.ramp",
    "rubdyn.cli.event",
    "rubdyn.cli.modes",
    "rubdyn.cli.plot_study",
    "rubdyn.cli.reproduce",
    "rubdyn.cli.simulate",
    "rubdyn.cli.study",
    "rubdyn.cli.sweep",
}

#: run ARGV (``rubdyn`` command line) through RUNNER in this interpreter, then print the imported modules
PROGRAM = """
import json, runpy, sys
sys.argv = ["rubdyn", *json.loads(sys.argv[1])]
code = 0
try:
    {runner}
except SystemExit as exc:
    code = exc.code or 0
print(json.dumps({{"code": code, "modules": [m for m, mod in sys.modules.items() if mod is not None]}}))
"""
#: the application object alone (`rubdyn.cli.app.main`, as the in-process tests run it)
APP = PROGRAM.format(runner="from rubdyn.cli.app import main; main()")
#: the process entry point (``python -m rubdyn``, the console script)
ENTRY = PROGRAM.format(runner='runpy.run_module("rubdyn", run_name="__main__", alter_sys=True)')


def imported(program: str, args: list[str], cli_process, cwd: Path) -> tuple[int, set[str]]:
    """Run ``program`` with the command line ``args`` in a fresh interpreter: (exit code, modules imported)."""
    done = subprocess.run(
        [sys.executable, "-c", program, json.dumps(args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=cli_process.env(),
        timeout=600,
        check=False,
    )
    assert done.stdout.strip(), done.stderr[-2000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    return report["code"], set(report["modules"])


def under(modules: set[str], packages: tuple[str, ...]) -> list[str]:
    """The modules of ``modules`` that are one of ``packages`` or inside one."""
    return sorted(m for m in modules if any(m == p or m.startswith(p + ".") for p in packages))


@pytest.mark.parametrize("args", [["--help"], ["simulate", "--help"], ["hb", "--help"], ["ramp", "--help"]])
def test_help_imports_no_numerical_stack(args, cli_process, tmp_path) -> None:
    code, modules = imported(APP, args, cli_process, tmp_path)
    assert code == 0
    assert under(modules, NUMERICAL + DASK + HB_MODULES) == []
    assert set(under(modules, ("rubdyn",))) <= HELP_MODULES


def test_simulate_writing_netcdf_imports_no_dask_nor_hb(cli_process, tmp_path) -> None:
    out = tmp_path / "run.nc"
    args = ["simulate", str(EXAMPLES / "paper.toml"), "--speed", "0.75", "--out", str(out)]
    code, modules = imported(ENTRY, args, cli_process, tmp_path)
    assert code == 0
    assert out.is_file()
    assert "h5netcdf" in modules  # the file was written in this process
    assert under(modules, DASK + HB_MODULES) == []


@pytest.mark.parametrize("command", ["study", "plot-study"])
def test_dask_commands_keep_dask(command, cli_process, tmp_path) -> None:
    """The entry point leaves Dask importable for the commands that run on it."""
    program = ENTRY.replace(
        'runpy.run_module("rubdyn", run_name="__main__", alter_sys=True)',
        "from rubdyn.cli import keep_out_unused; keep_out_unused(sys.argv[1:]); import dask",
    )
    code, modules = imported(program, [command, "--help"], cli_process, tmp_path)
    assert code == 0
    assert "dask" in modules


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ([], None),
        (["--help"], None),
        (["simulate", "--speed", "1"], "simulate"),
        (["plot-study", "store.zarr"], "plot-study"),
    ],
)
def test_command_name(args, name) -> None:
    assert command_name(args) == name
