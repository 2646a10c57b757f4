"""Full spectrum of a whirling orbit (docs/theory.md §7; the paper's Figs. 6-7).

The orbit ``z = x + i y`` is transformed as one complex signal, so positive
frequencies are forward whirl and negative ones backward whirl. The recorded
window holds an integer number ``R`` of forcing periods, so every harmonic
``k Omega`` falls on a bin (``k R``) and there is no leakage for periodic
responses; a line of a circular orbit ``A e^{i w t}`` has amplitude ``A``
(dB re one length unit: ``20 log10 A``). Frequencies are ``omega/omega_r``;
the bins are multiples of ``Omega / R`` ("orders" of ``Omega`` in steps of
``1/R``), which is how sweeps store them on a speed-independent axis.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from rubdyn.config import units

DB_FLOOR = -200.0


#: decibels re 1 length unit (1 mm in a physical config, whose lengths are mm in either units)
DB_ATTRS = {"units": "dB", "reference": "1 length unit (1 mm for a physical config)"}


def to_db(amplitude: np.ndarray) -> np.ndarray:
    """``20 log10(amplitude)``, floored at `DB_FLOOR` for zero lines."""
    with np.errstate(divide="ignore"):
        return np.maximum(20.0 * np.log10(np.abs(amplitude)), DB_FLOOR)


def full_spectrum_lines(z: np.ndarray, samples_per_period: int) -> tuple[np.ndarray, np.ndarray]:
    """Signed orders ``omega/Omega`` and complex line amplitudes of a window of whole periods.

    ``z`` has ``R * samples_per_period`` samples; the orders run from
    ``-samples_per_period/2`` to below ``+samples_per_period/2`` in steps of ``1/R``.
    """
    n = z.shape[-1]
    if n == 0 or n % samples_per_period:
        raise ValueError("the window must hold a whole number of forcing periods")
    coeff = np.fft.fftshift(np.fft.fft(z, axis=-1), axes=-1) / n
    order = np.fft.fftshift(np.fft.fftfreq(n, d=1.0 / samples_per_period))
    return order, coeff


def spectrum(ds: xr.Dataset, parts: tuple[str, ...] | None = None, max_order: float | None = None) -> xr.Dataset:
    """Full spectra of a time-response Dataset (`rubdyn.simulate`), one per part.

    Returns a Dataset on ``frequency`` (``omega/omega_r``, signed) with
    ``{part}_amplitude`` and ``{part}_db`` for each part (``rotor``, ``stator``,
    the default, and ``wing`` for the vertical wing motion, which is a real
    signal and so has a symmetric spectrum). The time response of a general
    system (a ``node`` dimension, docs/theory.md §14) gives ``amplitude`` and
    ``db`` on ``(node, frequency)`` instead, one spectrum per named node
    (``parts``: which nodes, default all). ``max_order`` keeps
    ``|omega| <= max_order Omega``.
    """
    source = ds
    ds = units.normalised(ds)
    speed = float(ds.attrs["speed"])
    spp = int(ds.attrs["samples_per_period"])
    data = {}
    order = None
    if "node" in ds.dims:
        nodes = list(ds.node.values) if parts is None else list(parts)
        motion = ds.sel(node=nodes)
        z = (motion.displacement_x + 1j * motion.displacement_y).transpose("node", "time").values
        order, coeff = full_spectrum_lines(z, spp)
        amp = np.abs(coeff)
        data["amplitude"] = (("node", "frequency"), amp, units.tag("length"))
        data["db"] = (("node", "frequency"), to_db(amp), DB_ATTRS)
        parts = ()
    for part in ("rotor", "stator") if parts is None else parts:
        if part == "wing":
            z = ds.wing_y.values.astype(complex)
        else:
            z = ds[f"{part}_x"].values + 1j * ds[f"{part}_y"].values
        order, coeff = full_spectrum_lines(z, spp)
        amp = np.abs(coeff)
        data[f"{part}_amplitude"] = ("frequency", amp, units.tag("length"))
        data[f"{part}_db"] = ("frequency", to_db(amp), DB_ATTRS)
    coords = {
        "frequency": (
            "frequency",
            order * speed,
            units.tag("frequency", long_name="signed whirl frequency (forward > 0)"),
        )
    }
    if "node" in ds.dims:
        coords["node"] = ("node", nodes)
    out = xr.Dataset(data, coords=coords)
    out = out.assign_coords(order=("frequency", order, {"long_name": "omega/Omega"}))
    if max_order is not None:
        out = out.isel(frequency=np.abs(order) <= max_order + 1e-12)
    out.attrs = {k: v for k, v in ds.attrs.items() if k not in ("analysis",)}
    out.attrs["analysis"] = "full spectrum"
    return units.finish_like(out, source)
