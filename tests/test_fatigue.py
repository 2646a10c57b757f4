"""Rainflow counting and Miner damage of the support loads (`rubdyn.fatigue`, docs/theory.md §17, eqs. 61-63)."""

from __future__ import annotations

import math
import sys
import tomllib
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import rubdyn
from conftest import synthetic_loads
from rubdyn.cli.app import main
from rubdyn.io import provenance
from rubdyn.post.fatigue import count_cycles

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
RTOL = 1e-12
CURVE = {"slope": 4.0, "reference_load": 10.0, "reference_cycles": 1e6}
SECONDS = 0.01  # one time unit of the synthetic records, in s

# ASTM E1049-85, the rainflow counting example (Fig. 6 and its table): the load history and the
# cycle counts per range the standard lists (ranges without cycles omitted)
ASTM_HISTORY = [-2, 1, -3, 5, -1, 3, -4, 4, -2]
ASTM_COUNTS = {3: 0.5, 4: 1.5, 6: 0.5, 8: 1.0, 9: 0.5}


def loads_dataset(time, load_x, load_y=None, **attrs) -> xr.Dataset:
    """`conftest.synthetic_loads` of a steady window in physical units, ``SECONDS`` per unit of ``time``."""
    return synthetic_loads(
        np.asarray(time, dtype=float) * SECONDS,
        load_x,
        load_y,
        unit_system="physical",
        source_analysis="time response",
        **attrs,
    )


def sampled_periods(periods: int, samples: int = 64, period: float = 2.0) -> np.ndarray:
    """``periods`` whole periods sampled ``samples`` times each (the last sample one step before the end)."""
    return np.arange(periods * samples) * (period / samples)


def test_rainflow_reproduces_the_astm_example():
    counts = defaultdict(float)
    for load_range, _, count in count_cycles(np.array(ASTM_HISTORY, dtype=float)):
        counts[load_range] += count
    assert dict(counts) == ASTM_COUNTS


def test_miner_damage_of_a_sine_is_n_over_n_of_s():
    """``n`` cycles of amplitude ``S`` about any mean: damage ``n / N(S)``, ``N(S) = N_ref (S_ref/S)^m``."""
    cycles, period, amplitude_x, amplitude_y = 7, 2.0, 3.0, 12.0
    t = sampled_periods(cycles, period=period)
    phase = 2.0 * math.pi * t / period
    ds = loads_dataset(t, 1.0 + amplitude_x * np.sin(phase), -20.0 + amplitude_y * np.cos(phase))
    out = rubdyn.fatigue(ds, CURVE, duration=90.0).sel(support="mount")
    m, s_ref, n_ref = CURVE["slope"], CURVE["reference_load"], CURVE["reference_cycles"]
    window_s = cycles * period * SECONDS
    for component, amplitude in (("x", amplitude_x), ("y", amplitude_y)):
        damage = cycles / (n_ref * (s_ref / amplitude) ** m)
        got = out.sel(component=component)
        assert float(got.damage_window) == pytest.approx(damage, rel=RTOL)
        assert float(got.damage_per_hour) == pytest.approx(damage * 3600.0 / window_s, rel=RTOL)
        assert float(got.diversion_damage) == pytest.approx(damage * 3600.0 / window_s * 1.5, rel=RTOL)
        assert float(got.largest_amplitude) == pytest.approx(amplitude, rel=RTOL)
        assert float(got.cycles.sum()) == cycles
    assert out.attrs["window_seconds"] == pytest.approx(window_s, rel=RTOL)


def test_two_windows_of_a_periodic_record_give_twice_the_damage():
    """Counting the settled state over two windows doubles the damage: the extrapolation is exact (eq. 63)."""
    t = sampled_periods(6)
    phase = math.pi * t
    signal = np.sin(phase) + 0.4 * np.sin(3.0 * phase + 0.3) + 0.25 * np.cos(5.0 * phase) + 0.1 * np.sin(9 * phase)
    one = rubdyn.fatigue(loads_dataset(t[: t.size // 2], 8.0 * signal[: t.size // 2]), CURVE)
    two = rubdyn.fatigue(loads_dataset(t, 8.0 * signal), CURVE)
    x = {"support": "mount", "component": "x"}
    assert float(two.damage_window.sel(x)) == pytest.approx(2.0 * float(one.damage_window.sel(x)), rel=RTOL)
    assert float(two.damage_per_hour.sel(x)) == pytest.approx(float(one.damage_per_hour.sel(x)), rel=RTOL)
    assert float(one.damage_window.sel(x)) > 0.0


def test_two_windows_of_a_settled_run_give_twice_the_damage():
    """The same on a real steady window (periodic to the steady-state tolerance, docs/theory.md §6)."""
    cfg = rubdyn.config_from_dict(
        {
            "formulation": "coupled",
            "dimensional": {"rotor_mass": 250.0, "rotor_stiffness": 2.5e7},
            "fatigue": {"slope": 5.0, "reference_load": 2.0e4, "reference_cycles": 1e7, "diversion_minutes": 180},
            "solver": {"transient_periods": 100, "record_periods": 4, "samples_per_period": 64},
        }
    )
    ds = rubdyn.simulate(cfg, 0.6)
    assert ds.attrs["status"] == "ok" and ds.attrs["steady_converged"]
    whole = rubdyn.fatigue(ds)  # the config's [fatigue] table
    half = rubdyn.fatigue(ds.isel(time=slice(0, ds.sizes["time"] // 2)))
    np.testing.assert_allclose(whole.damage_window.values, 2.0 * half.damage_window.values, rtol=1e-5)
    assert whole.attrs["diversion_minutes"] == 180.0
    assert np.all(whole.damage_window.sel(component="y").values > 0.0)


def test_no_damage_at_or_below_the_endurance_limit():
    t = sampled_periods(3)
    ds = loads_dataset(t, 5.0 * np.sin(math.pi * t))
    below = rubdyn.fatigue(ds, {**CURVE, "endurance_limit": 5.0})
    above = rubdyn.fatigue(ds, {**CURVE, "endurance_limit": 4.9})
    x = {"support": "mount", "component": "x"}
    assert float(below.damage_window.sel(x)) == 0.0
    assert float(above.damage_window.sel(x)) == pytest.approx(3 * (5.0 / 10.0) ** 4 / 1e6, rel=RTOL)


def test_diversion_defaults_to_180_minutes():
    t = sampled_periods(2)
    out = rubdyn.fatigue(loads_dataset(t, np.sin(math.pi * t)), CURVE)
    assert out.attrs["diversion_minutes"] == 180.0
    np.testing.assert_allclose(out.diversion_damage.values, 3.0 * out.damage_per_hour.values, rtol=RTOL)


def test_a_general_config_carries_its_fatigue_table():
    """``[fatigue]`` is accepted by a general config and comes back from the result's config_toml."""
    text = (EXAMPLES / "two_stations.toml").read_text() + (
        "\n[fatigue]\nslope = 6\nreference_load = 1.5\nreference_cycles = 1e6\ndiversion_minutes = 120\n"
    )
    cfg = rubdyn.config_from_dict(tomllib.loads(text))
    back = rubdyn.config_from_dict(tomllib.loads(cfg.to_toml()))
    assert back.fatigue == cfg.fatigue and cfg.fatigue.diversion_minutes == 120.0


# --- bad input ---------------------------------------------------------------------------------

BAD_CURVES = {
    "zero slope": ({"slope": 0}, ("fatigue.slope = 0", "non-positive slope", "> 0")),
    "negative slope": ({"slope": -3.0}, ("fatigue.slope = -3.0", "non-positive slope")),
    "negative reference load": ({"reference_load": -1.0}, ("fatigue.reference_load", "non-positive reference load")),
    "zero reference cycles": ({"reference_cycles": 0}, ("fatigue.reference_cycles", "non-positive number")),
    "negative endurance limit": ({"endurance_limit": -2.0}, ("fatigue.endurance_limit", "negative endurance")),
}


@pytest.mark.parametrize("change, needles", BAD_CURVES.values(), ids=BAD_CURVES.keys())
def test_bad_curve_in_a_config_is_one_line_exit_2(monkeypatch, capsys, tmp_path, change, needles):
    curve = {**CURVE, **change}
    path = tmp_path / "bad.toml"
    path.write_text("[fatigue]\n" + "".join(f"{k} = {v}\n" for k, v in curve.items()))
    monkeypatch.setattr(sys, "argv", ["rubdyn", "modes", str(path)])
    with pytest.raises(SystemExit) as stop:
        main()
    err = capsys.readouterr().err.strip()
    assert stop.value.code == 2, err
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err
    for needle in ("bad.toml", *needles):
        assert needle in err, err


@pytest.mark.parametrize("change, needles", BAD_CURVES.values(), ids=BAD_CURVES.keys())
def test_bad_curve_argument_raises_config_error(change, needles):
    t = sampled_periods(1)
    with pytest.raises(rubdyn.ConfigError) as raised:
        rubdyn.fatigue(loads_dataset(t, np.sin(math.pi * t)), {**CURVE, **change})
    for needle in needles:
        assert needle in str(raised.value)


def test_normalised_record_needs_a_time_scale():
    cfg = rubdyn.config_from_dict({"formulation": "rotor-stator"})
    from internals import build

    names = list(build(cfg).state_names)
    t = sampled_periods(2)
    ds = xr.Dataset(
        {name: ("time", np.sin(math.pi * t) if name == "rotor_x" else 0.0 * t) for name in names},
        coords={"time": t, "state": names},
        attrs={**provenance(cfg), "analysis": "time response"},
    )
    with pytest.raises(rubdyn.ConfigError, match="omega_r"):
        rubdyn.fatigue(ds, CURVE)
    with pytest.raises(rubdyn.ConfigError, match="S-N curve"):
        rubdyn.fatigue(ds, omega_r=100.0)
    out = rubdyn.fatigue(ds, CURVE, omega_r=100.0)
    assert out.attrs["window_seconds"] == pytest.approx(4.0 / 100.0, rel=RTOL)
    assert float(out.damage_window.sel(support="rotor_support", component="x")) == pytest.approx(
        2 / (1e6 * (10.0 / 1.0) ** 4), rel=RTOL
    )
