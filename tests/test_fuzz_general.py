"""Generated general configs, extreme values included: a finite answer or one line refusing the config.

Each example is a general system (rotor, static and mount nodes, springs, a
wing mode, a contact station, an unbalance, static loads, normalised or SI
units, a blade-release event) with up to three of its numbers replaced by an
extreme (0, negatives, 1e-300, 1e300, the largest and smallest doubles,
inf, nan), written as TOML and loaded as a user's file. Every config must
either load and give finite modes, a finite short simulate and, with an
[event], a finite short event, without a single numpy warning (warnings are
errors here), or be refused with one ConfigError line; through the CLI, exit
0 or 1, or exit 2 with one line on stderr. Runs are short (a few forcing
periods, few samples) and the examples derandomized, so the suite is
reproducible.
"""

from __future__ import annotations

import copy
import math
import re
import tempfile
import warnings
from pathlib import Path

import numpy as np
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rubdyn
from rubdyn.config.schema import load_config
from rubdyn.errors import ConfigError

LIBRARY = settings(
    max_examples=250, deadline=None, derandomize=True, database=None, suppress_health_check=list(HealthCheck)
)
COMMAND_LINE = settings(
    max_examples=30, deadline=None, derandomize=True, database=None, suppress_health_check=list(HealthCheck)
)
SPEED = 1.2
# a few forcing periods of a few samples: what matters is whether the numbers stay finite
SHORT_SOLVER = {
    "transient_periods": 3,
    "max_transient_periods": 3,
    "record_periods": 1,
    "samples_per_period": 8,
    "max_steps": 20_000,
    "lyapunov": "off",
}
# beyond every bound, and at the bounds themselves (1e-6, 1e6: the ratio bounds; 100: a damping ratio)
EXTREMES = [
    0.0,
    -1.0,
    1e-300,
    1e300,
    5e-324,
    1.7e308,
    -1e300,
    1e-7,
    1e7,
    1e-6,
    1e6,
    100.0,
    math.inf,
    -math.inf,
    math.nan,
]

MASSES = st.sampled_from([0.5, 1.0, 2.0])
STIFFNESSES = st.sampled_from([1.0, 2.0, 5.0])
DAMPINGS = st.sampled_from([0.0, 0.05, 0.1])


@st.composite
def general_configs(draw) -> dict:
    """A valid general config of normal numbers (a few shapes, normalised or SI units), as a dict of TOML tables."""
    si = draw(st.booleans())
    two_rotors = draw(st.booleans())
    wing = draw(st.booleans())
    pair = lambda values: [draw(values)] * 2  # noqa: E731 - an isotropic [x, y]
    nodes = {"fan": {"part": "rotor", "mass": draw(MASSES)}, "casing": {"part": "static", "mass": draw(MASSES)}}
    springs = {
        "fan_bearing": {"nodes": ["fan", "casing"], "stiffness": pair(STIFFNESSES), "damping": pair(DAMPINGS)},
        "casing_support": {"nodes": ["casing"], "stiffness": pair(STIFFNESSES), "damping": pair(DAMPINGS)},
    }
    if two_rotors:
        nodes["core"] = {"part": "rotor", "mass": draw(MASSES)}
        springs["shaft"] = {"nodes": ["fan", "core"], "stiffness": pair(STIFFNESSES)}
    data: dict = {"formulation": "general", "node": nodes, "spring": springs}
    if wing:
        nodes["pylon"] = {"part": "mount"}
        springs["mount"] = {"nodes": ["casing", "pylon"], "stiffness": pair(STIFFNESSES), "damping": pair(DAMPINGS)}
        frequency = draw(st.sampled_from([0.1, 0.3] if si else [0.7, 1.5]))  # Hz in SI, omega_ref otherwise
        data["mode"] = {
            "bending": {
                "frequency": frequency,
                "damping_ratio": draw(st.sampled_from([0.0, 0.02])),
                "mass": draw(MASSES),
                "participation": {"pylon": [0.1, 1.0]},
            }
        }
    data["contact"] = {
        "fan_tip": {
            "rotor": "fan",
            "static": "casing",
            "clearance": draw(st.sampled_from([1.0, 2.0])),
            "stiffness_ratio": draw(st.sampled_from([5.0, 20.0])),
            "friction": draw(st.sampled_from([0.0, 0.1])),
            "damping": draw(DAMPINGS),
            "static_offset": [0.0, draw(st.sampled_from([0.0, 0.5]))],
        }
    }
    data["unbalance"] = {"fan": {"node": "fan", "amount": draw(st.sampled_from([0.1, 1.0])), "phase": 90.0}}
    data["loads"] = {
        "gravity": draw(st.sampled_from([0.0, 0.001] if si else [0.0, 0.05])),
        "load_factor": draw(st.sampled_from([1.0, 2.5])),
        "forces": {"casing": [0.0, draw(st.sampled_from([0.0, 0.1] if not si else [0.0, 1e-4]))]},
    }
    if si:
        data["system"] = {"units": "SI"}
    elif draw(st.booleans()):
        data["event"] = {
            "inertia": draw(st.sampled_from([50.0, 200.0])),
            "release_speed": SPEED,
            "release_time": 2.0,
            "release_duration": 0.5,
            "blade_off": draw(st.sampled_from([0.5, 2.0])),
            "blade_angle": 45.0,
            "windmill": {"stall_torque": 0.5, "free_speed": 1.5},
            "torque_scale": 1.0,
            "drag": [0.01, 0.01, 0.0],
            "duration": 15.0,
            "samples_per_period": 8,
        }
    data["solver"] = dict(SHORT_SOLVER)
    return data


def _numbers(data, path=()):
    """The paths of every physical number of ``data`` (list elements by index), the solver's excepted."""
    items = data.items() if isinstance(data, dict) else enumerate(data)
    for key, value in items:
        if path == () and key == "solver":
            continue
        if isinstance(value, (dict, list)):
            yield from _numbers(value, (*path, key))
        elif isinstance(value, float):
            yield (*path, key)


@st.composite
def extreme_configs(draw) -> dict:
    """A `general_configs` example with up to three of its numbers replaced by extremes."""
    data = copy.deepcopy(draw(general_configs()))
    paths = list(_numbers(data))
    for path in draw(st.lists(st.sampled_from(paths), max_size=3, unique=True)):
        node = data
        for part in path[:-1]:
            node = node[part]
        node[path[-1]] = draw(st.sampled_from(EXTREMES))
    return data


def _write(data: dict) -> Path:
    folder = Path(tempfile.mkdtemp(prefix="rubdyn-fuzz-general-"))
    path = folder / "general.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


def _one_line(exc: ConfigError) -> None:
    """One line, naming no computed nan (a nan in the message is the user's own value, ``= nan``)."""
    line = str(exc)
    assert line and "\n" not in line and "internal error" not in line, line
    assert not re.search(r"\bnan\b", line) or re.search(r"= \[?[^=]*\bnan\b", line), line


def _finite(ds, what: str) -> None:
    """Every floating-point variable of ``ds`` is finite."""
    for name, var in ds.data_vars.items():
        if np.issubdtype(var.dtype, np.floating):
            assert np.all(np.isfinite(var.values)), (what, name, var.values)


@LIBRARY
@given(extreme_configs())
def test_a_generated_config_runs_finite_or_is_refused_in_one_line(data: dict) -> None:
    path = _write(data)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            cfg = load_config(path)
        except ConfigError as exc:
            _one_line(exc)
            return
        _finite(rubdyn.modes(cfg), "modes")
        try:
            ds = rubdyn.simulate(cfg, SPEED)
        except ConfigError as exc:
            _one_line(exc)
            return
        if ds.attrs["status"] == "ok":
            _finite(ds, "simulate")
        if cfg.event is not None:
            try:
                ev = rubdyn.event(cfg)
            except ConfigError as exc:
                _one_line(exc)
                return
            if ev.attrs["status"] == "ok":
                _finite(ev, "event")


@COMMAND_LINE
@given(extreme_configs(), st.sampled_from(["modes", "simulate"]))
def test_a_generated_config_through_the_cli_is_exit_2_with_one_line_or_runs(cli, data: dict, command: str) -> None:
    path = _write(data)
    args = [command, path] + (["--speed", SPEED] if command == "simulate" else [])
    proc = cli(*args)
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr, proc.stderr
    if proc.returncode == 2:
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
        return
    assert proc.returncode in (0, 1), (proc.returncode, proc.stderr)
    assert "Warning" not in proc.stderr, proc.stderr
