"""The repository documents itself: no reference to material a user who clones it does not have.

Code, docstrings, tests, examples, docs and the texts the package writes into its
outputs (provenance attributes, ``report.md``) may cite ``docs/theory.md`` and its
sections, but not a design document, an issue tracker, the notes of a discussion
or a shared folder outside the repository. Every ``docs/theory.md §N`` that is
cited must name a section that exists, and the section numbers themselves are a
contract (docstrings everywhere cite them), so they are checked too.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
THEORY = ROOT / "docs" / "theory.md"
SCANNED = ("src", "docs", "tests", "examples", "benchmarks", "README.md", "CHANGELOG.md", "CONTRIBUTING.md")
TEXT_SUFFIXES = {".py", ".md", ".toml", ".csv", ".txt", ".yml", ".yaml", ".js", ".cfg", ".ini"}
THIS_FILE = Path(__file__).resolve()

# what a reader of the repository cannot follow
FORBIDDEN = {
    "a design document": re.compile(r"design\.md", re.IGNORECASE),
    "a shared folder": re.compile(r"/work/shared|\.\./shared/|(?<![\w/.-])shared/", re.IGNORECASE),
    "an issue number": re.compile(r"\bissues? ?#?\d+", re.IGNORECASE),
    "end-of-work notes": re.compile(r"closing\s+notes?", re.IGNORECASE),
    "a helper": re.compile(r"\bhelpers? ?-?\d+", re.IGNORECASE),
}

# the sections other documents cite by number; titles as they must appear in docs/theory.md
SECTIONS = {
    "1": "Normalisation and units",
    "2": "The three formulations",
    "2.1": "The paper's formulation",
    "2.2": "Rotor and stator without a wing",
    "2.3": "Supports that move with the wing",
    "2.4": "Errata of the reference paper",
    "3": "Stator damping conventions",
    "4": "Contact laws",
    "4.1": "The paper's law, eqs. (1)-(3)",
    "4.2": "Hertz exponent",
    "4.3": "No-pull contact damping",
    "4.4": "Sliding friction",
    "4.5": "The switching function",
    "5": "Time integration and event location",
    "6": "Steady-state detection",
    "7": "Regime classification",
    "8": "Harmonic balance and AFT",
    "9": "Stability (Floquet, Hill, saltation, bifurcations)",
    "10": "Continuation",
    "11": "Speed ramps",
    "12": "Anisotropic supports and whirl of modes",
    "13": "Parameter studies",
}
HEADING = re.compile(r"^#{2,4} §(\d+(?:\.\d+)*) (.+)$", re.MULTILINE)
# "docs/theory.md §6", "theory.md §4.2-§4.4, §12", "docs/theory.md §2 and §4"
CITATION = re.compile(r"theory\.md((?:(?:,| and|-| |)\s*§\d+(?:\.\d+)*)+)")
SECTION_NUMBER = re.compile(r"§(\d+(?:\.\d+)*)")


def _text_files():
    for name in SCANNED:
        path = ROOT / name
        if path.is_file():
            yield path
        elif path.is_dir():
            for file in sorted(path.rglob("*")):
                if file.is_file() and file.suffix in TEXT_SUFFIXES and "__pycache__" not in file.parts:
                    if file.resolve() != THIS_FILE:
                        yield file


def _theory_sections() -> dict[str, str]:
    return {number: title for number, title in HEADING.findall(THEORY.read_text(encoding="utf-8"))}


def test_scan_covers_the_package_and_the_docs():
    files = {f.relative_to(ROOT).as_posix() for f in _text_files()}
    assert "src/rubdyn/io.py" in files  # provenance attributes
    assert "src/rubdyn/analysis/reproduce.py" in files  # report.md text
    assert "docs/theory.md" in files and "README.md" in files
    assert any(f.startswith("examples/") for f in files) and any(f.startswith("tests/") for f in files)


@pytest.mark.parametrize("what", sorted(FORBIDDEN))
def test_no_reference_outside_the_repository(what):
    pattern = FORBIDDEN[what]
    hits = []
    for file in _text_files():
        for lineno, line in enumerate(file.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if pattern.search(line):
                hits.append(f"{file.relative_to(ROOT)}:{lineno}: {line.strip()}")
    assert not hits, f"references to {what}, which is not in the repository:\n" + "\n".join(hits)


def test_theory_has_the_cited_section_numbers_and_titles():
    found = _theory_sections()
    for number, title in SECTIONS.items():
        assert number in found, f"docs/theory.md lacks §{number} {title}"
        assert found[number].startswith(title), f"docs/theory.md §{number} is {found[number]!r}, expected {title!r}"


def test_every_cited_theory_section_exists():
    sections = set(_theory_sections())
    cited = 0
    missing = []
    for file in _text_files():
        text = file.read_text(encoding="utf-8", errors="replace")
        for match in CITATION.finditer(text):
            for number in SECTION_NUMBER.findall(match.group(1)):
                cited += 1
                if number not in sections:
                    lineno = text.count("\n", 0, match.start()) + 1
                    missing.append(f"{file.relative_to(ROOT)}:{lineno}: §{number}")
    assert cited > 20  # the package cites the theory throughout; a broken pattern would find none
    assert not missing, "citations of sections that docs/theory.md does not have:\n" + "\n".join(missing)


def test_src_cites_the_theory():
    """The package's own references go to docs/theory.md (the check above is not vacuous for src/)."""
    src = [f for f in _text_files() if f.is_relative_to(ROOT / "src")]
    citing = [f for f in src if CITATION.search(f.read_text(encoding="utf-8"))]
    assert len(citing) >= 10
