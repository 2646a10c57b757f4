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

#: the quick rotor-stator solver of the CLI study tests (a study file's ``[config]`` table)
QUICK_STUDY_CONFIG = """[config]
formulation = "rotor-stator"
[config.solver]
transient_periods = 40
warm_transient_periods = 20
record_periods = 16
"""
#: a study of six tasks well away from dry whip (at higher friction some points are knife-edge: a last-bit
#: difference flips them between runaway and bounded); not every point settles (see `SETTLED_STUDY`), so two
#: runs compare bit for bit only on the same machine and build
STEADY_STUDY = (
    QUICK_STUDY_CONFIG
    + """[speed]
start = 0.6
stop = 1.6
step = 0.2
[[axis]]
name = "contact.friction"
values = [0.03, 0.05]
[[axis]]
name = "contact.clearance"
values = [1.5, 1.75, 2.0]
"""
)
#: six tasks whose every point settles (steady residual about 1e-8, below ``solver.steady_tol``) on a periodic orbit
#: or at rest: a 1e-9 change of a parameter moves the amplitudes by about 1e-9 and changes no regime. Of
#: `STEADY_STUDY`, clearance 2.0 does not settle at speed 1.6 within the window (residual about 1e9), nor does
#: 1.25: there a last-bit difference between two runs can grow
SETTLED_STUDY = STEADY_STUDY.replace("values = [0.03, 0.05]", "values = [0.03, 0.04, 0.05]").replace(
    "values = [1.5, 1.75, 2.0]", "values = [1.5, 1.75]"
)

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


#: the two-station system of `two_stations`: a disk and a fan on one shaft, each facing one casing
TWO_STATIONS = {
    "dofs": ("disk_x", "disk_y", "fan_x", "fan_y", "casing_x", "casing_y"),
    "mass": (1.0, 1.0, 0.3, 0.3, 2.0, 2.0),
    "fan_unbalance": 0.05,
    "stations": {
        # name: rotor node, static node and the contact law's data (no-pull, no contact damping, fixed-sense friction)
        "fan_tip": {
            "rotor": "fan",
            "static": "casing",
            "clearance": 0.1,
            "stiffness": 20.0,
            "friction": 0.1,
            "radius": 5.0,
            "static_offset": (0.03, 0.0),
        },
        "seal": {
            "rotor": "disk",
            "static": "casing",
            "clearance": 0.09,
            "stiffness": 10.0,
            "friction": 0.05,
            "radius": 2.0,
        },
    },
    "mount": ("pylon", "casing", 0.5),  # a massless point moving with half the casing's displacement
}


def _two_station_assembly():
    """The `rubdyn.model.assembly.Assembly` of `TWO_STATIONS`, built by hand."""
    import numpy as np

    from internals import Assembly, Station

    spec = TWO_STATIONS
    names = spec["dofs"]
    node = {name[:-2]: (names.index(name), names.index(name) + 1) for name in names[::2]}
    n = len(names)
    M = np.diag(spec["mass"])
    K = np.zeros((n, n))

    def spring(i, j, k):
        for axis in range(2):
            a = node[i][axis]
            K[a, a] += k
            if j is not None:
                b = node[j][axis]
                K[b, b] += k
                K[a, b] -= k
                K[b, a] -= k

    spring("disk", None, 1.0)
    spring("disk", "fan", 4.0)
    spring("casing", None, 5.0)
    C = 0.03 * K + 0.02 * M
    a, b = np.zeros(n), np.zeros(n)
    fx, fy = node["fan"]
    a[fx] = b[fy] = spec["fan_unbalance"]
    stations = tuple(
        Station(
            name=name,
            rotor_dofs=node[st["rotor"]],
            static_dofs=node[st["static"]],
            clearance=st["clearance"],
            stiffness=st["stiffness"],
            friction=st["friction"],
            radius=st["radius"],
            static_offset=st.get("static_offset", (0.0, 0.0)),
        )
        for name, st in spec["stations"].items()
    )
    maps = {}
    for name, (ix, iy) in node.items():
        m = np.zeros((2, n))
        m[0, ix] = m[1, iy] = 1.0
        maps[name] = m
    mount, parent, share = spec["mount"]
    maps[mount] = share * maps[parent]
    return Assembly(M=M, C=C, K=K, a=a, b=b, stations=stations, dof_names=names, node_dofs=node, node_maps=maps)


@pytest.fixture
def two_stations(monkeypatch):
    """A general system with two contact stations (``fan_tip``, ``seal``) and a mount point, and its config.

    The system is assembled by hand (`TWO_STATIONS`), apart from the config
    layer and with a mount that moves with half the casing (no wing mode
    gives that), and every ``build`` the analyses call returns it for the
    config given here (a short solver setup); the tests read the station data
    from `TWO_STATIONS`. The same analyses on a general TOML config are in
    tests/test_general_systems.py. Returns ``(cfg, system)``.
    """
    import rubdyn.model
    import rubdyn.model.system
    import rubdyn.post.metrics
    from rubdyn.config.schema import load_config

    system = rubdyn.model.system.from_assembly("general", _two_station_assembly())
    for module in (rubdyn.model.system, rubdyn.model, rubdyn.post.metrics):
        monkeypatch.setattr(module, "build", lambda cfg: system)
    cfg = load_config(
        None,
        formulation="rotor-stator",
        solver={"transient_periods": 60, "max_transient_periods": 120, "record_periods": 4, "samples_per_period": 32},
    )
    return cfg, system


def synthetic_loads(time, load_x, load_y=None, **attrs):
    """A one-support loads dataset (N) laid out as `rubdyn.mount_loads` writes it, from given load histories."""
    import numpy as np
    import xarray as xr

    load_x = np.asarray(load_x, dtype=float)
    load_y = np.zeros_like(load_x) if load_y is None else np.asarray(load_y, dtype=float)
    along = ("time", "support")
    return xr.Dataset(
        {
            "load_x": (along, load_x[:, None], {"units": "N"}),
            "load_y": (along, load_y[:, None], {"units": "N"}),
            "load_magnitude": (along, np.hypot(load_x, load_y)[:, None], {"units": "N"}),
        },
        coords={"time": np.asarray(time, dtype=float), "support": ["mount"]},
        attrs=attrs,
    )
