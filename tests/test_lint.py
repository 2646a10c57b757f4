"""The code passes ruff (lint and format), configured in pyproject.toml, as in the pre-commit hooks."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TREES = ["src", "tests", "benchmarks", "docs"]


@pytest.mark.parametrize("command", [["check"], ["format", "--check"]], ids=["lint", "format"])
def test_ruff(command: list[str]) -> None:
    res = subprocess.run(
        [sys.executable, "-m", "ruff", *command, *TREES], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]


#: the text files of the repository: sources, docs, examples and the top-level documents
TEXT_GLOBS = ("src/**/*.py", "tests/**/*.py", "benchmarks/*.py", "docs/**/*.md", "examples/**/*.toml", "*.md")
#: control characters no text file holds (tab, newline and carriage return aside): a backslash escape of LaTeX
#: such as ``\begin``, ``\frac`` or ``\varepsilon`` written through a string that turned it into one
CONTROL = {chr(c) for c in range(32)} - {"\t", "\n", "\r"}


def test_no_control_characters_in_text_files() -> None:
    bad = []
    for pattern in TEXT_GLOBS:
        for path in sorted(ROOT.glob(pattern)):
            text = path.read_text(encoding="utf-8")
            for number, line in enumerate(text.splitlines(), 1):
                if CONTROL & set(line) or ("\t" in line and path.suffix == ".md" and "$" in line):
                    bad.append(f"{path.relative_to(ROOT)}:{number}")
    assert not bad, "control characters (a mangled backslash escape?) at " + ", ".join(bad[:20])
