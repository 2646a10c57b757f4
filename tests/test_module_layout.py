"""Modules with one job: a module per command, the config's readers and error lines apart from its models,
the paper's validation as its own package; the old import paths name the same objects.

Read from the source with `ast` and from the imported modules; the oracles are
the layout itself (file names, line counts) and hand-written expected messages.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path
from typing import Annotated

import pytest
from pydantic import BaseModel, ConfigDict, Field, ValidationError

import rubdyn
from rubdyn.cli.app import app

PACKAGE_DIR = Path(rubdyn.__file__).resolve().parent
#: the longest module of the command line, the config and the validation
MAX_MODULE_LINES = 800
#: the longest function of the command modules split out of the application module
MAX_FUNCTION_LINES = 100
#: the command modules that hold what the application module held
SPLIT_COMMANDS = ("simulate", "modes", "sweep", "reproduce", "study", "plot_study")


def test_every_command_lives_in_its_own_module():
    """The application only assembles: command ``plot-study`` is ``rubdyn.cli.plot_study.plot_study``, and so on."""
    commands = {c.name: c.callback for c in app.registered_commands}
    assert list(commands) == [
        "simulate",
        "modes",
        "sweep",
        "reproduce",
        "study",
        "plot-study",
        "hb",
        "ramp",
        "event",
        "campbell",
    ]
    for name, callback in commands.items():
        assert callback.__module__ == f"rubdyn.cli.{name.replace('-', '_')}", name


def test_the_application_module_defines_no_command():
    tree = ast.parse((PACKAGE_DIR / "cli" / "app.py").read_text(encoding="utf-8"))
    defined = {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}
    assert defined == {"_command", "main"}


@pytest.mark.parametrize("place", ["cli", "config", "validation", "analysis/reproduce.py"])
def test_modules_stay_under_the_size_limit(place):
    """The modules of the command line, the config, the validation package and the validation's old path."""
    target = PACKAGE_DIR / place
    paths = sorted(target.glob("*.py")) if target.is_dir() else [target]
    assert all(path.is_file() for path in paths) and paths
    lines = {path.name: len(path.read_text(encoding="utf-8").splitlines()) for path in paths}
    assert not {name: n for name, n in lines.items() if n > MAX_MODULE_LINES}


@pytest.mark.parametrize("module", SPLIT_COMMANDS)
def test_no_long_function_in_the_split_command_modules(module):
    path = PACKAGE_DIR / "cli" / f"{module}.py"
    tree = ast.parse(path.read_text(encoding="utf-8"))
    long = {
        node.name: node.end_lineno - node.lineno + 1
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef) and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES
    }
    assert not long, long


@pytest.mark.parametrize(
    ("old", "name", "new"),
    [
        ("rubdyn.cli.app", "simulate", "rubdyn.cli.simulate"),
        ("rubdyn.cli.app", "modes", "rubdyn.cli.modes"),
        ("rubdyn.cli.app", "sweep", "rubdyn.cli.sweep"),
        ("rubdyn.cli.app", "hardest_rotor_node", "rubdyn.cli.sweep"),
        ("rubdyn.cli.app", "sweep_station_lines", "rubdyn.cli.sweep"),
        ("rubdyn.cli.app", "SWEEP_STEP", "rubdyn.cli.sweep"),
        ("rubdyn.cli.app", "DirectionChoice", "rubdyn.cli.sweep"),
        ("rubdyn.cli.app", "reproduce", "rubdyn.cli.reproduce"),
        ("rubdyn.cli.app", "study", "rubdyn.cli.study"),
        ("rubdyn.cli.app", "plot_study", "rubdyn.cli.plot_study"),
        ("rubdyn.config.schema", "parse_toml", "rubdyn.config.readers"),
        ("rubdyn.config.schema", "read_toml", "rubdyn.config.readers"),
        ("rubdyn.config.schema", "read_text", "rubdyn.config.readers"),
        ("rubdyn.config.schema", "read_pairs_csv", "rubdyn.config.readers"),
        ("rubdyn.config.schema", "files_beside", "rubdyn.config.readers"),
        ("rubdyn.analysis.reproduce", "reproduce", "rubdyn.validation.runs"),
        ("rubdyn.analysis.reproduce", "run_all", "rubdyn.validation.runs"),
        ("rubdyn.analysis.reproduce", "QUICK_SOLVER", "rubdyn.validation.cases"),
        ("rubdyn.analysis.reproduce", "VERDICTS", "rubdyn.validation.thresholds"),
        ("rubdyn.analysis.reproduce", "PEAK_TOLERANCE", "rubdyn.validation.thresholds"),
        ("rubdyn.analysis.reproduce", "Spread", "rubdyn.validation.measures"),
        ("rubdyn.analysis.reproduce", "_peak", "rubdyn.validation.measures"),
        ("rubdyn.analysis.reproduce", "statement_rows", "rubdyn.validation.statements"),
        ("rubdyn.analysis.reproduce", "_by_parts", "rubdyn.validation.statements"),
        ("rubdyn.analysis.reproduce", "report_text", "rubdyn.validation.report"),
        ("rubdyn.analysis.reproduce", "fig3_figure", "rubdyn.validation.figures"),
    ],
)
def test_the_old_path_names_the_moved_object(old, name, new):
    assert getattr(importlib.import_module(old), name) is getattr(importlib.import_module(new), name)


class _Inner(BaseModel):
    model_config = ConfigDict(extra="forbid")
    x: Annotated[float, Field(ge=0, le=1)] = 0.5


class _Root(BaseModel):
    model_config = ConfigDict(extra="forbid")
    inner: _Inner = _Inner()


@pytest.mark.parametrize(
    ("data", "line"),
    [
        ({"inner": {"x": 2}}, "f.toml: inner.x = 2: must be a finite number >= 0 and <= 1"),
        ({"inner": {"y": 1}}, "f.toml: unknown key 'inner.y' (allowed: x)"),
        ({"inner": 3}, "f.toml: inner = 3: must be a table of keys (allowed: x)"),
    ],
)
def test_the_error_line_reads_any_schema_it_is_given(data, line):
    """`format_error` is not tied to `Config`: a model of two levels gets its bounds and keys named."""
    from rubdyn.config.messages import SchemaTree, format_error

    with pytest.raises(ValidationError) as caught:
        _Root.model_validate(data)
    assert format_error(caught.value, SchemaTree(_Root, {}), "f.toml") == line
