"""Hostile config files, study files and CLI arguments, through the CLI entry point.

Every failure must be exit 2 with one line on stderr and never an internal
error; success is exit 0 or 1. The entry point (`rubdyn.cli.app.main`) runs
in-process with a patched ``sys.argv``. Inputs that pass validation would
start integrating: the compiled drivers and the study runner are replaced by
a stub that stops the command there (`_Accepted`), so each example costs
milliseconds and only the validation is under test.
"""

from __future__ import annotations

import contextlib
import io
import math
import sys
import tempfile
from pathlib import Path
from unittest import mock

import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rubdyn.config.schema import Config

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


class _Accepted(BaseException):
    """Raised where a command would start computing: its input was accepted."""


def _accept(*args, **kwargs):
    raise _Accepted


STUBS = (
    "rubdyn.analysis.simulate.run_point",
    "rubdyn.analysis.simulate.run_batch",
    "rubdyn.analysis.sweep.run_point",
    "rubdyn.analysis.sweep.run_batch",
    "rubdyn.analysis.study.run_study",
    "rubdyn.analysis.ramp.ramp",
)


def invoke(argv: list[str]) -> tuple[int, str]:
    """Run ``rubdyn ARGV`` in-process; ``(exit code, stderr)``, exit 0 if it reached the computation."""
    from rubdyn.cli.app import main

    stderr, stdout = io.StringIO(), io.StringIO()
    with contextlib.ExitStack() as stack:
        for target in STUBS:
            stack.enter_context(mock.patch(target, _accept))
        stack.enter_context(mock.patch.object(sys, "argv", ["rubdyn", *argv]))
        stack.enter_context(contextlib.redirect_stderr(stderr))
        stack.enter_context(contextlib.redirect_stdout(stdout))
        try:
            main()
            code = 0
        except _Accepted:
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return code, stderr.getvalue()


def check_outcome(argv: list[str], code: int, stderr: str) -> None:
    assert "internal error" not in stderr and "Traceback" not in stderr, (argv, stderr)
    if code in (0, 1):
        return
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert code == 2, (argv, code, stderr)
    assert len(lines) == 1, (argv, stderr)


# --------------------------------------------------------------------------
# hostile values
# --------------------------------------------------------------------------

HOSTILE_FLOATS = st.sampled_from([0.0, -1.0, 1e-300, 5e-324, 1e300, 1.7e308, -1e300, math.inf, -math.inf, math.nan])
NUMBERS = st.one_of(HOSTILE_FLOATS, st.floats(allow_nan=True, allow_infinity=True), st.integers(-(10**30), 10**30))
STRINGS = st.one_of(st.text(max_size=20), st.just("x" * 5000), st.just(""), st.just("\ufeff"))
SCALARS = st.one_of(NUMBERS, STRINGS, st.booleans())


def _nested(depth: int) -> list:
    value: list | int = 1
    for _ in range(depth):
        value = [value]
    return value


DEEP = st.integers(2, 200).map(_nested)
VALUES = st.one_of(st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=3), max_leaves=8), DEEP)
# text before the tables: a byte-order mark, or an array nested deeper than a recursive parser goes
PREFIXES = st.sampled_from(["", "\ufeff", "# comment\n", "deep = " + "[" * 3000 + "]" * 3000 + "\n"])


def _fields() -> dict[str, list[str]]:
    """The real keys of every config section (and their nested sections)."""
    out = {"": [k for k, f in Config.model_fields.items() if not hasattr(f.annotation, "model_fields")]}
    for name, field in Config.model_fields.items():
        model = field.annotation
        candidates = [model, *getattr(model, "__args__", ())]
        model = next((c for c in candidates if hasattr(c, "model_fields")), None)
        if model is not None:
            out[name] = list(model.model_fields)
    return out


FIELDS = _fields()
SECTIONS = st.sampled_from(sorted(FIELDS))


@st.composite
def config_tables(draw) -> dict:
    data: dict = {}
    for _ in range(draw(st.integers(1, 4))):
        section = draw(SECTIONS)
        key = draw(st.one_of(st.sampled_from(FIELDS[section] or ["formulation"]), st.text(min_size=1, max_size=8)))
        value = draw(VALUES)
        if section == "":
            data[key] = value
        else:
            data.setdefault(section, {})
            if isinstance(data[section], dict):
                data[section][key] = value
    return data


def toml_text(data: dict) -> str:
    """TOML text of ``data``; values TOML cannot hold (None, mixed nesting) become a quoted string."""
    try:
        return tomli_w.dumps(data)
    except (TypeError, ValueError, RecursionError):
        return "\n".join(f"{k} = {str(v)!r}" for k, v in data.items() if not isinstance(v, dict)) + "\n"


def _write(text: str, name: str) -> Path:
    folder = Path(tempfile.mkdtemp(prefix="rubdyn-fuzz-"))
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


# --------------------------------------------------------------------------
# the properties
# --------------------------------------------------------------------------


@SETTINGS
@given(config_tables(), st.sampled_from(["modes", "simulate"]), PREFIXES)
def test_hostile_config_files(data: dict, command: str, prefix: str) -> None:
    path = _write(prefix + toml_text(data), "config.toml")
    argv = [command, str(path)] + (["--speed", "1.2"] if command == "simulate" else [])
    check_outcome(argv, *invoke(argv))


STUDY_KEYS = {
    "speed": ["start", "stop", "step", "direction"],
    "axis": ["name", "values", "start", "stop", "num"],
    "sampling": ["method", "samples", "seed", "parameter"],
    "parameter": ["name", "distribution", "low", "high", "mean", "std", "sigma"],
}
PARAMETER_NAMES = st.sampled_from(["contact.friction", "contact.clearance", "rotor.zeta", "solver.rtol", "nope", ""])


@st.composite
def study_tables(draw) -> dict:
    data: dict = {}
    speed = {k: draw(VALUES) for k in draw(st.lists(st.sampled_from(STUDY_KEYS["speed"]), max_size=2, unique=True))}
    if speed:
        data["speed"] = speed
    if draw(st.booleans()):
        axes = []
        for _ in range(draw(st.integers(1, 2))):
            axis = {"name": draw(PARAMETER_NAMES)}
            for key in draw(st.lists(st.sampled_from(STUDY_KEYS["axis"][1:]), min_size=1, max_size=3, unique=True)):
                axis[key] = draw(VALUES)
            axes.append(axis)
        data["axis"] = axes
    else:
        sampling = {
            k: draw(VALUES) for k in draw(st.lists(st.sampled_from(["method", "samples", "seed"]), unique=True))
        }
        parameter = {"name": draw(PARAMETER_NAMES)}
        for key in draw(st.lists(st.sampled_from(STUDY_KEYS["parameter"][1:]), max_size=3, unique=True)):
            parameter[key] = draw(VALUES)
        sampling["parameter"] = [parameter]
        data["sampling"] = sampling
    if draw(st.booleans()):
        data[draw(st.text(min_size=1, max_size=6))] = draw(VALUES)
    return data


@SETTINGS
@given(study_tables(), PREFIXES)
def test_hostile_study_files(data: dict, prefix: str) -> None:
    path = _write(prefix + toml_text(data), "study.toml")
    argv = ["study", str(path), "--out", str(path.parent / "out.zarr"), "--scheduler", "serial"]
    check_outcome(argv, *invoke(argv))


COMMAND_OPTIONS = {
    "modes": [],
    "simulate": ["--speed", "--rpm", "--formulation"],
    "sweep": ["--start", "--stop", "--step", "--direction", "--workers", "--keep", "--formulation"],
    "ramp": ["--start", "--stop", "--rate", "--tau", "--duration", "--kind", "--formulation"],
    "study": ["--scheduler", "--workers"],
    "plot-study": [],
}
OPTION_VALUES = st.one_of(
    st.sampled_from(["0", "-1", "1e-300", "1e300", "nan", "inf", "-inf", "1.2", "x" * 300, "", "up", "paper", "[]"]),
    st.floats().map(repr),
    st.integers(-(10**20), 10**20).map(str),
    st.text(max_size=10).filter(lambda s: "\x00" not in s),
)


@st.composite
def command_lines(draw) -> list[str]:
    command = draw(st.sampled_from(sorted(COMMAND_OPTIONS)))
    argv = [command]
    if command in ("study", "plot-study"):
        argv.append(draw(st.sampled_from(["/nonexistent/study.toml", tempfile.gettempdir(), ""])))
    for option in draw(st.lists(st.sampled_from(COMMAND_OPTIONS[command] or ["--help"]), max_size=3, unique=True)):
        if option == "--help":
            continue
        argv += [option, draw(OPTION_VALUES)]
    if command == "simulate" and "--speed" not in argv and "--rpm" not in argv:
        argv += ["--speed", draw(OPTION_VALUES)]
    return argv


@SETTINGS
@given(command_lines())
def test_hostile_command_lines(argv: list[str]) -> None:
    check_outcome(argv, *invoke(argv))
