"""`rubdyn reproduce --quick` as a user runs it: every figure, the data behind it, the report."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

import rubdyn.analysis.reproduce as reproduce_module

FORMULATIONS = ("paper", "coupled", "rotor-stator")
CONVENTIONS = ("paper", "modal")
#: a coarse run for the default test suite: four sweep speeds, three orbits per grid
SMALL_STEP = 0.6
SMALL_ORBIT_SPEEDS = (0.4, 1.2, 2.0)


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory, cli):
    """`rubdyn reproduce --quick` as documented (about half a minute)."""
    out = tmp_path_factory.mktemp("repro")
    res = cli("reproduce", "--quick", "--out", out)
    assert res.returncode == 0, res.stderr[-3000:]
    return out


@pytest.fixture(scope="module")
def small_reproduction(tmp_path_factory, cli):
    """The same command on a coarse speed grid with three orbits per grid: every file, in seconds."""
    out = tmp_path_factory.mktemp("small_repro")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(reproduce_module, "ORBIT_SPEEDS", SMALL_ORBIT_SPEEDS)
        res = cli("reproduce", "--quick", "--step", SMALL_STEP, "--out", out)
    assert res.returncode == 0, res.stderr[-3000:]
    return out


def figure_names() -> list[str]:
    names = []
    for conv in CONVENTIONS:
        names += [f"fig3_wing_amplitude_{conv}", f"fig6_rotor_spectrum_map_{conv}", f"fig7_stator_spectrum_map_{conv}"]
        names += [f"sweep_{f}_{conv}" for f in FORMULATIONS]
    names += [f"fig{k}_{part}_orbits_{f}_paper" for k, part in ((4, "rotor"), (5, "stator")) for f in FORMULATIONS]
    return names


def assert_every_figure_and_data_file(out) -> None:
    for name in figure_names():
        for suffix in (".png", ".pdf"):
            path = out / f"{name}{suffix}"
            assert path.stat().st_size > 5_000, path
    for f in FORMULATIONS:
        for conv in CONVENTIONS:
            for kind in ("sweep", "orbits"):
                assert (out / "data" / f"{kind}_{f}_{conv}.nc").stat().st_size > 0
    assert "convention: `modal`" in (out / "report.md").read_text()


def test_a_small_reproduction_writes_every_file(small_reproduction) -> None:
    assert_every_figure_and_data_file(small_reproduction)
    orb = xr.open_dataset(small_reproduction / "data" / "orbits_paper_paper.nc", engine="h5netcdf")
    np.testing.assert_array_equal(orb.speed.values, SMALL_ORBIT_SPEEDS)


@pytest.mark.slow
def test_every_figure_is_written(reproduction) -> None:
    assert_every_figure_and_data_file(reproduction)


@pytest.mark.slow
def test_data_behind_the_figures(reproduction) -> None:
    for f in FORMULATIONS:
        for conv in CONVENTIONS:
            sw = xr.open_dataset(reproduction / "data" / f"sweep_{f}_{conv}.nc", engine="h5netcdf")
            assert sw.attrs["formulation"] == f
            assert f'damping_convention = "{conv}"' in sw.attrs["config_toml"]
            assert list(sw.direction.values) == ["up", "down"]
            assert "rotor_spectrum" in sw
            orb = xr.open_dataset(reproduction / "data" / f"orbits_{f}_{conv}.nc", engine="h5netcdf")
            np.testing.assert_allclose(orb.speed.values, np.round(np.arange(0.4, 2.0001, 0.1), 10))


@pytest.mark.slow
def test_report_states_the_claims_with_numbers(reproduction) -> None:
    text = (reproduction / "report.md").read_text()
    for claim in ("0.75", "near 1.2", "contact range is wider", "no new nonlinear behaviour"):
        assert claim in text
    for conv in CONVENTIONS:
        assert f"convention: `{conv}`" in text
    # the wing peak quoted for the paper formulation is the one in the data
    sw = xr.open_dataset(reproduction / "data" / "sweep_paper_paper.nc", engine="h5netcdf")
    wing = sw.sel(direction="up").wing_max.values
    peak = sw.speed.values[int(np.nanargmax(wing))]
    assert f"peak at {peak:.3g} (max {np.nanmax(wing):.3g})" in text
    # and it sits at the wing's own frequency sqrt(kappa_w/gamma_w), within the quick grid's step
    assert abs(peak - math.sqrt(1.6 / 3.0)) <= 0.05 + 1e-9
