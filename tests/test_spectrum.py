"""Full spectrum: forward/backward lines, dB level, no leakage on whole periods."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

import rubdyn
from rubdyn.post.spectrum import full_spectrum_lines, spectrum


def _orbit_dataset(z: np.ndarray, speed: float, spp: int) -> xr.Dataset:
    zeros = np.zeros(z.size)
    return xr.Dataset(
        {
            "rotor_x": ("time", z.real),
            "rotor_y": ("time", z.imag),
            "stator_x": ("time", zeros),
            "stator_y": ("time", zeros),
        },
        attrs={"speed": speed, "samples_per_period": spp, "formulation": "rotor-stator"},
    )


@pytest.mark.parametrize("sign, name", [(1, "forward"), (-1, "backward")])
def test_circular_orbit_is_one_line(sign: int, name: str) -> None:
    speed, spp, periods, amp = 1.3, 64, 20, 2.5
    t = np.arange(periods * spp) * (2 * math.pi / speed) / spp
    z = amp * np.exp(sign * 1j * speed * t + 0.4j)
    spec = spectrum(_orbit_dataset(z, speed, spp))
    peak = int(np.argmax(spec.rotor_amplitude.values))
    assert spec.frequency.values[peak] == pytest.approx(sign * speed)
    assert spec.rotor_amplitude.values[peak] == pytest.approx(amp, rel=1e-12)
    assert spec.rotor_db.values[peak] == pytest.approx(20 * math.log10(amp), abs=1e-9)
    others = np.delete(spec.rotor_amplitude.values, peak)
    assert others.max() < 1e-12 * amp  # no leakage: the window holds whole periods
    assert spec.order.values[peak] == pytest.approx(sign)


def test_harmonic_falls_on_a_bin_and_resolution() -> None:
    speed, spp, periods = 0.8, 32, 10
    t = np.arange(periods * spp) * (2 * math.pi / speed) / spp
    z = 1.0 * np.exp(1j * speed * t) + 0.1 * np.exp(-3j * speed * t) + 0.5
    order, coeff = full_spectrum_lines(z, spp)
    assert np.diff(order)[0] == pytest.approx(1 / periods)
    amp = dict(zip(np.round(order, 9), np.abs(coeff)))
    assert amp[1.0] == pytest.approx(1.0) and amp[-3.0] == pytest.approx(0.1) and amp[0.0] == pytest.approx(0.5)


def test_window_must_hold_whole_periods() -> None:
    with pytest.raises(ValueError, match="whole number"):
        full_spectrum_lines(np.zeros(100, complex), 64)


def test_linear_unbalance_response_is_forward_synchronous() -> None:
    speed = 0.7
    cfg = rubdyn.Config(formulation="rotor-stator", contact={"clearance": 1e3}, solver={"record_periods": 10})
    ds = rubdyn.simulate(cfg, speed)
    spec = spectrum(ds)
    peak = int(np.argmax(spec.rotor_amplitude.values))
    expected = speed**2 / math.hypot(1 - speed**2, 2 * 0.05 * speed)
    assert spec.frequency.values[peak] == pytest.approx(speed)
    assert spec.rotor_amplitude.values[peak] == pytest.approx(expected, rel=1e-7)
    assert ds.attrs["line1_frequency"] == pytest.approx(speed)
    assert ds.attrs["forward_fraction"] == pytest.approx(1.0, abs=1e-12)
    assert ds.attrs["whirl_speed"] == pytest.approx(speed, rel=1e-6)
