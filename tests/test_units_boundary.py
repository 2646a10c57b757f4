"""Results in the user's units: every unit string parses with pint, and a physical result is the normalised one
times scales this file computes from the config's own kg and N/m (not from rubdyn's `Scales`).

The oracle for simulate and sweep is the config's normalised twin: the same problem written without its
``[dimensional]`` table, whose results are normalised. Its numbers times the SI value of each normalised unit
(``omega_r = sqrt(k_r/m_r)``, lengths in mm, forces in ``k_r`` times 1 mm) must equal the physical results
converted to SI base units by pint.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rubdyn
from rubdyn.config import units
from rubdyn.config.schema import load_config

pint = pytest.importorskip("pint")
UREG = pint.UnitRegistry()
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SRC = Path(rubdyn.__file__).resolve().parent


def si_per_normalised(k_r: float, m_r: float) -> dict[str, float]:
    """The SI base value of one normalised unit of each quantity, from the rotor's N/m and kg."""
    w = math.sqrt(k_r / m_r)
    mm = 1e-3
    return {
        "length": mm,
        "velocity": mm * w,
        "acceleration": mm * w * w,
        "time": 1.0 / w,
        "speed": w,  # rpm parses as revolution/minute, whose base is rad/s
        "speed_rate": w * w,
        "angular_frequency": w,
        "frequency": w / (2.0 * math.pi),  # Hz: cycles per second of an angular omega/omega_r
        "rate": w,
        "force": k_r * mm,
        "torque": k_r * mm * mm,
        "energy": k_r * mm * mm,
        "power": k_r * mm * mm * w,
        "inertia": k_r * mm * mm / (w * w),
        "dimensionless": 1.0,
        "angle": 1.0,
    }


def base_magnitude(values: np.ndarray, unit: str) -> np.ndarray:
    return np.asarray(UREG.Quantity(np.asarray(values, dtype=float), unit).to_base_units().magnitude)


def all_units(ds) -> list[tuple[str, str]]:
    """Every ``units`` string of a result: its variables, coordinates and listed scalar attributes."""
    found = [(str(name), var.attrs["units"]) for name, var in ds.variables.items() if "units" in var.attrs]
    listed = json.loads(ds.attrs.get(units.ATTRIBUTE_UNITS, "{}"))
    found += [(f"attrs.{name}", entry["units"]) for name, entry in listed.items()]
    return found


def check_parses(ds) -> None:
    """Every units string parses with pint (a registry of this module's own: ROSS loads its definitions into pint's
    application registry, and importing pint-xarray before ROSS breaks ROSS's import)."""
    for name, unit in all_units(ds):
        try:
            UREG.Quantity(1.0, unit)
        except Exception as exc:  # noqa: BLE001 - the test reports which string pint rejects
            raise AssertionError(f"{name}: pint cannot parse units {unit!r}: {exc}") from None
    for name, var in ds.data_vars.items():
        if "units" in var.attrs and var.dtype.kind in "fiu":
            assert UREG.Quantity(var.values, var.attrs["units"]).to_base_units().magnitude.shape == var.shape, name


def check_tagged(ds) -> None:
    """Every float variable that is a physical quantity carries units (the solver state vectors too)."""
    for name, var in ds.variables.items():
        if var.dtype.kind == "f" and name not in ("wall_time_s", "task_compute_s"):
            assert "units" in var.attrs, f"{name} has no units"


@pytest.fixture(scope="module")
def dimensional():
    cfg = load_config(EXAMPLES / "dimensional.toml")
    twin = cfg.model_copy(update={"dimensional": None})  # the same normalised sections, no [dimensional] table
    assert twin.dimensional is None and twin.rotor == cfg.rotor and twin.wing == cfg.wing
    return cfg, twin, si_per_normalised(cfg.dimensional.rotor_stiffness, cfg.dimensional.rotor_mass)


def compare_with_twin(physical, normalised, si: dict[str, float]) -> int:
    """Each tagged variable and listed attribute of ``physical`` in SI equals the twin's number times ``si``."""
    checked = 0
    for name, var in physical.variables.items():
        quantity = var.attrs.get(units.QUANTITY)
        if quantity is None:
            continue
        got = base_magnitude(var.values, var.attrs["units"])
        want = np.asarray(normalised[name].values, dtype=float) * si[quantity]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=0, equal_nan=True, err_msg=name)
        checked += 1
    for name, entry in json.loads(physical.attrs.get(units.ATTRIBUTE_UNITS, "{}")).items():
        got = base_magnitude(physical.attrs[name], entry["units"])
        want = np.asarray(normalised.attrs[name], dtype=float) * si[entry["quantity"]]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=0, equal_nan=True, err_msg=f"attrs.{name}")
        checked += 1
    return checked


def test_simulate_of_a_dimensional_config_is_its_normalised_twin_in_si(dimensional):
    cfg, twin, si = dimensional
    speed = 0.9
    phys = rubdyn.simulate(cfg, speed)
    norm = rubdyn.simulate(twin, speed)
    assert phys.attrs[units.SYSTEM_ATTR] == units.PHYSICAL and norm.attrs[units.SYSTEM_ATTR] == units.NORMALISED
    assert phys.time.attrs["units"] == "s" and phys.normal_force.attrs["units"] == "N"
    assert compare_with_twin(phys, norm, si) > 20
    check_parses(phys)
    check_parses(norm)
    check_tagged(phys)
    np.testing.assert_allclose(phys.attrs["speed"], speed * si["speed"] * 60.0 / (2.0 * math.pi), rtol=1e-14)


def test_sweep_of_a_dimensional_config_is_its_normalised_twin_in_si(dimensional):
    cfg, twin, si = dimensional
    speeds = [0.6, 0.9]
    phys = rubdyn.sweep(cfg, speeds=speeds, direction="up", workers=1)
    norm = rubdyn.sweep(twin, speeds=speeds, direction="up", workers=1)
    assert phys.speed.attrs["units"] == "rpm" and norm.speed.attrs["units"] == "1"
    assert compare_with_twin(phys, norm, si) > 20
    check_parses(phys)
    check_parses(norm)


def _hb(cfg):
    return rubdyn.harmonic_balance(cfg, 0.9, harmonics=6)


def _branch(cfg):
    return rubdyn.continuation(cfg, 0.6, 0.8, harmonics=4, max_points=40)


def _ramp(cfg):
    profile = rubdyn.ramp_profile("r", kind="linear", start=1.0, stop=0.9, rate=0.01)
    return rubdyn.ramp(cfg, profile, settle=False)


def _campbell(cfg):
    from rubdyn.analysis.campbell import campbell

    return campbell(cfg, [0.5, 1.0, 1.5])


ANALYSES = {"harmonic balance": _hb, "branch": _branch, "ramp": _ramp, "modes": rubdyn.modes, "campbell": _campbell}


@pytest.mark.parametrize("analysis", sorted(ANALYSES))
def test_every_analysis_of_a_dimensional_config_is_its_normalised_twin_in_si(dimensional, analysis):
    cfg, twin, si = dimensional
    phys, norm = ANALYSES[analysis](cfg), ANALYSES[analysis](twin)
    assert phys.attrs[units.SYSTEM_ATTR] == units.PHYSICAL
    assert compare_with_twin(phys, norm, si) >= 3
    check_parses(phys)
    check_parses(norm)


def test_a_normalised_result_is_untouched_and_says_so():
    cfg = load_config(EXAMPLES / "paper.toml")
    ds = rubdyn.simulate(cfg, 0.75)
    assert ds.rotor_x.attrs["units"] == "1" and "clearance" in ds.rotor_x.attrs["normalisation"]
    assert units.scales_in(ds) == units.NORMALISED_SCALES
    assert units.physical(ds) is ds and units.normalised(ds) is ds
    check_parses(ds)


def test_physical_and_normalised_go_both_ways(dimensional):
    cfg, twin, _ = dimensional
    phys = rubdyn.simulate(cfg, 0.9)
    back = units.normalised(phys)
    norm = rubdyn.simulate(twin, 0.9)
    for name in ("rotor_x", "rotor_vx", "normal_force", "time"):
        np.testing.assert_allclose(back[name].values, norm[name].values, rtol=1e-13, atol=0)
    np.testing.assert_allclose(back.attrs["speed"], 0.9, rtol=1e-14)
    again = units.physical(back)
    np.testing.assert_allclose(again.normal_force.values, phys.normal_force.values, rtol=1e-14)


def test_event_campbell_loads_and_labelled_results_parse_with_pint():
    event_cfg = load_config(EXAMPLES / "windmilling_event.toml")
    event = rubdyn.event(event_cfg, duration=0.5)
    assert event.speed.attrs["units"] == "rpm" and event.load_x.attrs["units"] == "N"
    assert units.attribute_units(event, "rub_energy") == "J"
    assert units.attribute_units(event, "release_time") == "s"
    check_parses(event)
    check_tagged(event)
    # the event's SI numbers against the scales computed here from the config's kg and N/m
    dim = event_cfg.dimensional
    si = si_per_normalised(dim.rotor_stiffness, dim.rotor_mass)
    back = units.normalised(event)
    for name in ("speed", "time", "rub_torque", "load_magnitude", "acceleration", "rub_heat"):
        quantity = event[name].attrs[units.QUANTITY]
        got = base_magnitude(event[name].values, event[name].attrs["units"])
        np.testing.assert_allclose(got, back[name].values * si[quantity], rtol=1e-12, atol=0, err_msg=name)
    # the release speed of the config's [event] table, in rpm, comes back as written
    assert event.attrs["release_speed"] == pytest.approx(event_cfg.event.release_speed, rel=1e-12)
    loads = rubdyn.mount_loads(event)
    np.testing.assert_allclose(loads.load_x.values, event.load_x.values, rtol=1e-13)
    check_parses(rubdyn.load_envelope(event, bins=8))
    check_parses(
        rubdyn.ramp(
            load_config(EXAMPLES / "coupled.toml"),
            rubdyn.ramp_profile("r", kind="linear", start=1.2, stop=1.0, rate=0.05),
        )
    )
    check_parses(rubdyn.modes(event_cfg))


def test_no_module_converts_output_by_hand():
    """The old per-file scale attributes are gone, and only the boundary module multiplies by a scale's fields."""
    retired = re.compile(r"rpm_per_speed_unit|seconds_per_time_unit|newton_metres_per_torque_unit|omega_r_rad_per_s")
    scale_fields = re.compile(r"\b(?:scales?|sc)\.(?:frequency|stiffness|force|torque|energy|inertia|rpm|time)\b")
    allowed = {SRC / "config" / "units.py"}
    offenders = []
    for path in SRC.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        if retired.search(text):
            offenders.append(f"{path.relative_to(SRC)}: a retired scale attribute")
        if path not in allowed and scale_fields.search(text):
            offenders.append(f"{path.relative_to(SRC)}: multiplies by a scale")
    assert not offenders, offenders


def test_the_accessor_reads_a_result_file_back(dimensional, tmp_path):
    """``ds.rubdyn`` on a file opened with xarray: its config and model, both units, its summary and figure."""
    import xarray as xr

    cfg, twin, _ = dimensional
    path = rubdyn.write_netcdf(rubdyn.simulate(cfg, 0.9), tmp_path / "run.nc")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert ds.rubdyn.is_physical and ds.rubdyn.scales.omega_r == pytest.approx(cfg.dimensional.omega_r)
        assert ds.rubdyn.config == cfg and ds.rubdyn.model.config == cfg
        back = ds.rubdyn.normalised()
        np.testing.assert_allclose(back.rotor_vx.values, rubdyn.simulate(twin, 0.9).rotor_vx.values, rtol=1e-13)
        rows = dict(ds.rubdyn.summary_rows())
        assert rows["max normal force"].endswith(" N") and rows["max |rotor|"].endswith(" mm")
        assert "max normal force" in ds.rubdyn.summary()
        fig = ds.rubdyn.plot()
        assert fig.axes and "rpm" in fig._suptitle.get_text()


def test_a_result_of_an_analysis_without_a_figure_says_so():
    loads = rubdyn.mount_loads(rubdyn.simulate(load_config(EXAMPLES / "dimensional.toml"), 0.9))
    with pytest.raises(rubdyn.RubdynError, match="no figure"):
        loads.rubdyn.plot()


def test_event_duration_on_the_command_line_is_in_seconds_for_a_physical_config(cli, tmp_path):
    """``rubdyn event examples/windmilling_event.toml --duration T`` runs T seconds (it ran T/omega_r)."""
    import xarray as xr

    duration = 0.3
    res = cli("event", EXAMPLES / "windmilling_event.toml", "--duration", str(duration), "--out", "e.nc", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    with xr.open_dataset(tmp_path / "e.nc", engine="h5netcdf") as ds:
        assert ds.time.attrs["units"] == "s"
        step = float(ds.attrs["sample_step"])
        assert duration - step <= float(ds.time.values[-1]) <= duration
    old = cli("event", EXAMPLES / "windmilling_event.toml", "--rpm", "--duration", str(duration), cwd=tmp_path)
    assert old.returncode == 0 and "--rpm is not needed" in old.stderr


def test_rpm_on_a_normalised_config_is_one_line_and_exit_2(cli):
    res = cli("sweep", EXAMPLES / "coupled.toml", "--rpm", "--start", "1000", "--stop", "2000")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "--rpm" in lines[0] and "normalised" in lines[0]


def test_a_study_of_a_dimensional_config_stores_its_sweeps_in_rpm_mm_and_n(tmp_path):
    """The store of a sweep study has the sweep's own physical numbers, its speeds in rpm."""
    from rubdyn.analysis.study import load_study, open_store, run_study

    base = EXAMPLES / "dimensional.toml"
    spec = tmp_path / "study.toml"
    spec.write_text(
        f'base = "{base.as_posix()}"\n[speed]\nstart = 0.8\nstop = 0.9\nstep = 0.1\n'
        '[[axis]]\nname = "contact.friction"\nvalues = [0.1, 0.2]\n'
    )
    run_study(load_study(spec), tmp_path / "s.zarr", scheduler="serial")
    store = open_store(tmp_path / "s.zarr")
    assert store.speed.attrs["units"] == "rpm" and store.normal_force_max.attrs["units"] == "N"
    check_parses(store)
    cfg = load_config(base).replace(contact={"friction": 0.2})
    direct = rubdyn.sweep(cfg, speeds=[0.8, 0.9], direction="up", workers=1)
    np.testing.assert_allclose(store.speed.values, direct.speed.values, rtol=1e-15)
    got = store.normal_force_max.sel(contact_friction=0.2).sel(direction="up").values
    np.testing.assert_array_equal(got, direct.normal_force_max.sel(direction="up").values)


def test_the_summary_tells_the_command_time_the_compile_time_and_the_computation_apart(cli_process, tmp_path):
    """The ``rubdyn`` process's summary: its total wall time, numba's compiling, and the computation without it."""
    res = cli_process("simulate", EXAMPLES / "paper.toml", "--speed", "0.75", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    rows = {}
    for line in res.stdout.splitlines():
        cells = [cell.strip() for cell in line.strip("│ ").split("│")]
        if len(cells) == 2:
            rows[cells[0]] = cells[1]
    seconds = {
        key: float(rows[key].split(" s")[0]) for key in ("command wall time", "compiling kernels", "computation")
    }
    assert 0.0 <= seconds["compiling kernels"] < seconds["command wall time"]
    assert 0.0 < seconds["computation"] < seconds["command wall time"]
    assert seconds["computation"] + seconds["compiling kernels"] <= seconds["command wall time"]


#: the smallest magnitude of the property test's numbers (far from the subnormals, after any scale)
NORMAL_ENOUGH = 1e-200


@settings(max_examples=60, deadline=None)
@given(
    frequency=st.floats(1e-3, 1e6),
    stiffness=st.floats(1e-3, 1e12),
    # normal numbers: a subnormal one keeps fewer digits than the round trip's 1e-14
    values=st.lists(st.floats(-1e6, 1e6).filter(lambda v: v == 0.0 or abs(v) >= NORMAL_ENOUGH), min_size=1, max_size=8),
    quantity=st.sampled_from(sorted(units.QUANTITIES)),
)
def test_to_physical_and_back_is_the_identity(frequency, stiffness, values, quantity):
    """For any scales, `finish` then `normalised` gives the numbers back, and `physical` gives `finish`'s again."""
    import xarray as xr

    scales = units.Scales(True, frequency, stiffness, 1e-3)
    ds = xr.Dataset({"v": ("i", np.array(values), units.tag(quantity))}, attrs={"x": float(values[0])})
    phys = units.finish(ds, scales, {"x": quantity})
    back = units.normalised(phys)
    np.testing.assert_allclose(back.v.values, ds.v.values, rtol=1e-14, atol=0)
    assert back.attrs["x"] == pytest.approx(ds.attrs["x"], rel=1e-14, abs=0)
    again = units.physical(back)
    np.testing.assert_allclose(again.v.values, phys.v.values, rtol=1e-14, atol=0)
    assert phys.v.attrs["units"] == units.QUANTITIES[quantity].units and back.v.attrs["units"] in ("1", "rad")
