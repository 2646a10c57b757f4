"""The figure modules: they draw with the caller's matplotlib backend, and keep their former names.

Only the CLI chooses a backend (one that draws to files); a library call from a
notebook or a script must leave the backend its caller chose.
"""

from __future__ import annotations

import re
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


def test_the_cli_draws_to_files_whatever_backend_the_environment_names(cli_process, tmp_path):
    """A GUI backend in ``MPLBACKEND`` on a machine without a display: the CLI still writes its figure."""
    headless_gui = {"MPLBACKEND": "TkAgg", "DISPLAY": None, "WAYLAND_DISPLAY": None}
    png = tmp_path / "orbit.png"
    res = cli_process("simulate", "--formulation", "rotor-stator", "--speed", "1.6", "--plot", png, env=headless_gui)
    assert res.returncode == 0, res.stderr
    assert png.read_bytes()[:8] == PNG_MAGIC
