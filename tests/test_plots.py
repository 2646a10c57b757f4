"""The figure modules: they draw with the caller's matplotlib backend, and keep their former names.

Only the CLI chooses a backend (one that draws to files); a library call from a
notebook or a script must leave the backend its caller chose.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import matplotlib
import pytest

import rubdyn
import rubdyn.plots
from oracles.common import SHORT
from rubdyn.plots import orbit, spectrum, study, style, sweep
from rubdyn.post.spectrum import spectrum as full_spectrum

PACKAGE_DIR = Path(rubdyn.__file__).resolve().parent
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
#: a backend other than the CLI's that needs no display
CALLER_BACKEND = "svg"


@pytest.fixture()
def caller_backend():
    """The test process switched to `CALLER_BACKEND` as a user would, and switched back afterwards."""
    before = matplotlib.get_backend()
    matplotlib.use(CALLER_BACKEND)
    try:
        yield CALLER_BACKEND
    finally:
        matplotlib.use(before)


@pytest.fixture(scope="module")
def response():
    cfg = rubdyn.Config(formulation="rotor-stator", solver=dict(transient_periods=60, record_periods=8))
    return rubdyn.simulate(cfg, 1.6)


def test_figures_keep_the_callers_backend(caller_backend, response, tmp_path):
    small_sweep = rubdyn.sweep(rubdyn.Config(formulation="rotor-stator", solver=SHORT), 1.5, 1.7, 0.1, "up")
    figures = {
        "orbit": orbit.orbit_figure(response),
        "spectrum": spectrum.spectrum_figure(full_spectrum(response)),
        "sweep": sweep.sweep_figure(small_sweep),
    }
    for name, fig in figures.items():
        assert matplotlib.get_backend().lower() == caller_backend, name
        path = style.save_figure(fig, tmp_path / f"{name}.png")
        assert path.read_bytes()[:8] == PNG_MAGIC
        assert matplotlib.get_backend().lower() == caller_backend, name


def test_only_the_cli_selects_a_backend():
    """No library module calls `matplotlib.use` or switches pyplot's backend."""
    call = re.compile(r"\b(matplotlib\.use|switch_backend)\s*\(")
    offenders = [
        str(path.relative_to(PACKAGE_DIR))
        for path in PACKAGE_DIR.rglob("*.py")
        if path.parent.name != "cli" and call.search(path.read_text(encoding="utf-8"))
    ]
    assert offenders == []


#: the public names of the former single module ``rubdyn.plots``
FORMER_NAMES = {
    "orbit_figure": orbit,
    "orbit_grid_figure": orbit,
    "sweep_figure": sweep,
    "spectrum_figure": spectrum,
    "spectrum_map_axes": spectrum,
    "spectrum_map_figure": spectrum,
    "study_maps_figure": study,
    "study_distribution_figure": study,
    "save_figure": style,
    "ROTOR": style,
    "STATOR": style,
    "WING": style,
    "PHASE0": style,
    "DIRECTION_STYLE": style,
    "REGIME_COLOURS": style,
}


def test_the_former_plots_namespace_is_kept():
    """``from rubdyn.plots import X`` keeps working, and gives the family module's own object."""
    assert sorted(rubdyn.plots.__all__) == sorted(FORMER_NAMES)
    for name, home in FORMER_NAMES.items():
        assert getattr(rubdyn.plots, name) is getattr(home, name), name
        if callable(getattr(home, name)):
            assert getattr(home, name).__module__ == home.__name__, name


def test_the_cli_draws_with_agg_whatever_the_caller_chose(caller_backend, cli, tmp_path):
    png = tmp_path / "orbit.png"
    res = cli("simulate", "--formulation", "rotor-stator", "--speed", "1.6", "--plot", png)
    assert res.returncode == 0, res.stderr
    assert png.read_bytes()[:8] == PNG_MAGIC
    assert matplotlib.get_backend().lower() == "agg"


#: in a fresh process: the CLI's main() on a command that draws nothing, then the backend matplotlib gets
FRESH_MAIN = """
import sys
from rubdyn.cli.app import main
sys.argv = ["rubdyn", "--help"]
try:
    main()
except SystemExit:
    pass
imported = "matplotlib" in sys.modules
import matplotlib
print(imported, matplotlib.get_backend().lower(), file=sys.stderr)
"""


def test_a_fresh_cli_process_selects_agg_without_importing_matplotlib(cli_process):
    """``MPLBACKEND`` names another backend; ``rubdyn --help`` leaves matplotlib unimported, yet set to Agg."""
    res = subprocess.run(
        [sys.executable, "-c", FRESH_MAIN],
        capture_output=True,
        text=True,
        env=cli_process.env({"MPLBACKEND": CALLER_BACKEND}),
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert res.stderr.split() == ["False", "agg"]
