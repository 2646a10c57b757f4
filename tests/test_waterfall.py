"""Ramp post-processing (docs/theory.md §11): waterfall lines, chirp ridge, speed envelope, errors, figures.

All records are synthetic: the ramp Dataset is built by hand, no integration.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

import rubdyn
from rubdyn.plots.ramp import envelope_figure, waterfall_figure
from rubdyn.plots.style import save_figure
from rubdyn.post.waterfall import envelope, waterfall

DT = 0.05
N = 1024  # window samples in the fixed-frequency tests
BIN = 2 * math.pi / (N * DT)  # their bin spacing in omega/omega_r
ATTRS = {
    "formulation": "coupled",
    "profile": "linear 0.5 -> 2.0",
    "config": 'formulation = "coupled"\n',
    "analysis": "speed ramp",
}


def _ramp(
    time: np.ndarray,
    rotor: np.ndarray,
    speed: np.ndarray,
    wing: np.ndarray | None = None,
    stator: np.ndarray | None = None,
) -> xr.Dataset:
    """A ramp Dataset laid out as the ramp integrator writes it."""
    stator = np.zeros(time.size, complex) if stator is None else stator
    units = {"units": "h-units"}
    data = {
        "rotor_x": ("time", rotor.real, units),
        "rotor_y": ("time", rotor.imag, units),
        "stator_x": ("time", stator.real, units),
        "stator_y": ("time", stator.imag, units),
        "speed": ("time", speed, {"units": "omega_r"}),
        "phase": (
            "time",
            np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(time))]),
            {"units": "rad"},
        ),
    }
    if wing is not None:
        data["wing_y"] = ("time", wing, units)
    return xr.Dataset(data, coords={"time": ("time", time, {"units": "1/omega_r"})}, attrs=dict(ATTRS))


def _steady(z_of_t, windows: int = 6, w: float = 10 * BIN) -> xr.Dataset:
    time = np.arange(windows * N) * DT
    return _ramp(time, z_of_t(time), np.full(time.size, w))


def _line(wf: xr.Dataset, frequency: float) -> np.ndarray:
    """Amplitude of the bin at ``frequency``, per window."""
    k = int(np.argmin(np.abs(wf.frequency.values - frequency)))
    assert wf.frequency.values[k] == pytest.approx(frequency, abs=1e-9)
    return wf.amplitude.values[:, k]


@pytest.mark.parametrize("sign", [1, -1])
def test_circular_orbit_gives_one_line_of_its_amplitude(sign: int) -> None:
    w, amp = 10 * BIN, 2.5
    wf = waterfall(_steady(lambda t: amp * np.exp(sign * 1j * w * t + 0.3j), w=w), window=N * DT)
    assert wf.sizes["window"] == 11  # 6 records of N samples, hop N/2
    assert wf.attrs["window_samples"] == N and wf.attrs["frequency_resolution"] == pytest.approx(BIN)
    peaks = wf.frequency.values[np.argmax(wf.amplitude.values, axis=1)]
    np.testing.assert_allclose(peaks, sign * w, atol=1e-9)
    np.testing.assert_allclose(_line(wf, sign * w), amp, rtol=1e-3)
    np.testing.assert_allclose(_line(wf, -sign * w), 0.0, atol=1e-9)
    # a periodic Hann window spreads an on-bin line only onto its two neighbours (half amplitude)
    far = np.abs(wf.frequency.values - sign * w) > 1.5 * BIN
    assert wf.amplitude.values[:, far].max() < 1e-9 * amp
    np.testing.assert_allclose(_line(wf, sign * w + BIN), amp / 2, rtol=1e-9)
    assert wf.level_db.values.max() == pytest.approx(20 * math.log10(amp), abs=1e-6)


def test_ellipse_splits_into_forward_and_backward_lines() -> None:
    w, a, b = 12 * BIN, 2.0, 0.5
    wf = waterfall(_steady(lambda t: a * np.cos(w * t) + 1j * b * np.sin(w * t), w=w), window=N * DT, overlap=0.0)
    assert wf.sizes["window"] == 6
    np.testing.assert_allclose(_line(wf, w), (a + b) / 2, rtol=1e-3)
    np.testing.assert_allclose(_line(wf, -w), (a - b) / 2, rtol=1e-3)


def test_real_wing_signal_has_a_symmetric_spectrum() -> None:
    w, amp = 8 * BIN, 0.4
    time = np.arange(4 * N) * DT
    ds = _ramp(time, np.zeros(time.size, complex), np.full(time.size, w), wing=amp * np.cos(w * time))
    wf = waterfall(ds, part="wing", window=N * DT)
    np.testing.assert_allclose(_line(wf, w), amp / 2, rtol=1e-3)
    np.testing.assert_allclose(_line(wf, -w), amp / 2, rtol=1e-3)


def _chirp(start: float = 0.5, stop: float = 2.0, duration: float = 3000.0, amplitude=None) -> xr.Dataset:
    """``z = A(Omega) exp(i phi)`` with ``Omega`` linear in time and ``phi`` its exact integral."""
    time = np.arange(int(duration / DT) + 1) * DT
    rate = (stop - start) / duration
    speed = start + rate * time
    phi = start * time + 0.5 * rate * time**2
    amp = np.ones(time.size) if amplitude is None else amplitude(speed)
    ds = _ramp(time, amp * np.exp(1j * phi), speed)
    ds["phase"] = ("time", phi, {"units": "rad"})
    return ds


@pytest.mark.parametrize("start, stop", [(0.5, 2.0), (2.0, 0.5)])
def test_chirp_ridge_follows_the_window_centre_speed(start: float, stop: float) -> None:
    wf = waterfall(_chirp(start, stop), max_frequency=3.0)
    mean_speed = 0.5 * (start + stop)
    assert wf.attrs["window_length"] == pytest.approx(20 * 2 * math.pi / mean_speed, abs=DT)
    assert np.abs(wf.frequency.values).max() <= 3.0
    rate = (stop - start) / 3000.0
    np.testing.assert_allclose(wf.speed.values, start + rate * wf.time.values, atol=1e-12)
    peaks = wf.frequency.values[np.argmax(wf.amplitude.values, axis=1)]
    resolution = wf.attrs["frequency_resolution"]
    assert np.abs(peaks - wf.speed.values).max() <= resolution
    assert wf.amplitude.values.max(axis=1).min() > 0.7  # the smeared line keeps most of its amplitude
    assert wf.attrs["max_speed_change_in_window"] == pytest.approx(abs(rate) * (wf.attrs["window_samples"] - 1) * DT)


def test_waterfall_carries_provenance_and_units() -> None:
    wf = waterfall(_chirp(), window=100.0, overlap=0.75)
    for key in ("formulation", "profile", "config"):
        assert wf.attrs[key] == ATTRS[key]
    assert wf.attrs["analysis"] == "waterfall" and wf.attrs["source_analysis"] == "speed ramp"
    assert wf.attrs["overlap"] == 0.75 and wf.attrs["hop_samples"] == 500
    assert wf.amplitude.dims == ("window", "frequency")
    assert wf.amplitude.attrs["quantity"] == "length" and wf.level_db.attrs["units"] == "dB"
    assert wf.speed.dims == ("window",) and wf.time.dims == ("window",)


def test_envelope_matches_a_known_amplitude_profile() -> None:
    def profile(s):
        return 1.0 + (s - 1.2) ** 2

    ds = _chirp(amplitude=profile)
    wing = 0.3 * ds.speed.values
    ds["wing_y"] = ("time", wing, {"units": "h-units"})
    env = envelope(ds)
    assert env.sizes["speed"] == 200
    assert env.speed_lower.values[0] == pytest.approx(0.5) and env.speed_upper.values[-1] == pytest.approx(2.0)
    assert int(env.samples.sum()) == ds.sizes["time"]
    # within a bin the largest |z| is the profile at whichever edge is farther from its minimum
    expected = np.maximum(profile(env.speed_lower.values), profile(env.speed_upper.values))
    step = (2.0 - 0.5) / 3000.0 * DT  # speed change over one sample
    np.testing.assert_allclose(env.rotor_max.values, expected, atol=2 * step * 1.6)
    np.testing.assert_allclose(env.wing_max.values, 0.3 * env.speed_upper.values, atol=0.3 * step * 1.01)
    rr = ds.rotor_x.values + 1j * ds.rotor_y.values
    rel = np.abs(rr - 1j * wing)
    index = np.minimum(np.searchsorted(env.speed_lower.values, ds.speed.values, side="right") - 1, 199)
    brute = np.array([rel[index == k].max() for k in range(200)])
    np.testing.assert_allclose(env.rotor_rel_max.values, brute, rtol=1e-12)
    # the rotor's maximum sits at the bin's last sample above the profile's minimum (rising ramp)
    high = env.speed_lower.values > 1.25
    np.testing.assert_allclose(
        env.time_at_max.values[high], (env.speed_upper.values[high] - 0.5) / ((2.0 - 0.5) / 3000.0), atol=DT
    )
    assert env.attrs["ramp_direction"] == "up" and env.attrs["analysis"] == "ramp envelope"
    assert env.attrs["formulation"] == "coupled" and env.attrs["config"] == ATTRS["config"]


def test_envelope_without_wing_and_with_empty_bins() -> None:
    ds = _chirp(2.0, 0.5, duration=300.0)
    env = envelope(ds, bins=np.linspace(0.0, 3.0, 31))
    assert "wing_max" not in env and "rotor_rel_max" not in env
    # bins are half-open [lower, upper): the first sample, at exactly 2.0, opens the bin [2.0, 2.1)
    occupied = (env.speed_upper.values > 0.5) & (env.speed_lower.values <= 2.0)
    assert np.isnan(env.rotor_max.values[~occupied]).all() and (env.samples.values[~occupied] == 0).all()
    np.testing.assert_allclose(env.rotor_max.values[occupied], 1.0, rtol=1e-12)
    assert env.attrs["ramp_direction"] == "down"


def test_exports() -> None:
    assert rubdyn.ramp_waterfall is waterfall and rubdyn.ramp_envelope is envelope


def test_clear_errors() -> None:
    ds = _chirp(duration=100.0)
    with pytest.raises(ValueError, match="longer than the record"):
        waterfall(ds, window=200.0)
    uneven = ds.assign_coords(time=ds.time.values + 1e-3 * np.sin(ds.time.values))
    with pytest.raises(ValueError, match="not uniformly sampled"):
        waterfall(uneven, window=10.0)
    with pytest.raises(ValueError, match="stator_y"):
        waterfall(ds.drop_vars("stator_y"), part="stator", window=10.0)
    with pytest.raises(ValueError, match="wing_y"):
        waterfall(ds, part="wing", window=10.0)
    with pytest.raises(ValueError, match="speed"):
        envelope(ds.drop_vars("speed"))
    with pytest.raises(ValueError, match="part must be one of"):
        waterfall(ds, part="casing")
    with pytest.raises(ValueError, match="overlap"):
        waterfall(ds, window=10.0, overlap=1.0)
    with pytest.raises(ValueError, match="positive duration"):
        waterfall(ds, window=-1.0)
    with pytest.raises(ValueError, match="at least 16"):
        waterfall(ds, window=0.2)
    with pytest.raises(ValueError, match="does not vary"):
        envelope(ds.assign(speed=("time", np.ones(ds.sizes["time"]))))
    with pytest.raises(ValueError, match="strictly increasing"):
        envelope(ds, bins=[2.0, 1.0])
    with pytest.raises(ValueError, match="'time' dimension"):
        envelope(ds.rename_dims(time="sample"))


def _sweep() -> xr.Dataset:
    speed = np.linspace(0.5, 2.0, 16)
    amp = np.vstack([1 + speed, 1.2 + speed])
    return xr.Dataset(
        {
            "rotor_max": (("direction", "speed"), amp),
            "stator_max": (("direction", "speed"), 0.5 * amp),
            "wing_max": (("direction", "speed"), 0.1 * amp),
        },
        coords={"direction": ["up", "down"], "speed": speed},
        attrs={"formulation": "coupled", "analysis": "speed sweep"},
    )


def test_figures_draw_and_save(tmp_path) -> None:
    ds = _chirp(duration=600.0)
    ds["wing_y"] = ("time", 0.2 * np.cos(ds.phase.values), {"units": "h-units"})
    wf = waterfall(ds, max_frequency=4.0)
    fig = waterfall_figure(wf, orders=(1, -1, 2))
    ax = fig.axes[0]
    assert "whirl frequency" in ax.get_xlabel() and ax.get_ylabel().startswith("Omega/omega_r at the window centre")
    texts = {t.get_text() for t in ax.texts}
    assert {"1x", "-1x", "2x", "forward whirl", "backward whirl"} <= texts
    assert "coupled" in ax.get_title() and ATTRS["profile"] in ax.get_title()
    path = save_figure(fig, tmp_path / "waterfall.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    fig = envelope_figure(envelope(ds), sweep=_sweep())
    assert [a.get_ylabel() for a in fig.axes] == [
        "max |rotor| [h-units]",
        "max |stator| [h-units]",
        "max |wing| [h-units]",
    ]
    assert fig.axes[-1].get_xlabel() == "instantaneous speed Omega/omega_r [-]"
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert "sweep up" in labels and "sweep down" in labels
    path = save_figure(fig, tmp_path / "envelope.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_waterfall_figure_of_an_up_and_down_profile_needs_time_axis(tmp_path) -> None:
    half = _chirp(duration=300.0)
    time = np.arange(2 * half.sizes["time"]) * DT
    speed = np.concatenate([half.speed.values, half.speed.values[::-1]])
    phi = np.concatenate([[0.0], np.cumsum(speed[1:] * DT)])
    wf = waterfall(_ramp(time, np.exp(1j * phi), speed), window=50.0)
    with pytest.raises(ValueError, match="y='time'"):
        waterfall_figure(wf)
    fig = waterfall_figure(wf, y="time")
    assert fig.axes[0].get_ylabel().startswith("time")
    save_figure(fig, tmp_path / "up_down.png")
