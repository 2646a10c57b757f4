"""Figures from result datasets (never drawn as a side effect of an analysis).

Colours are fixed across rubdyn: rotor blue, stator green, wing orange,
points at excitation phase 0 in black.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

ROTOR = "tab:blue"
STATOR = "tab:green"
WING = "tab:orange"
PHASE0 = "black"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def orbit_figure(ds: xr.Dataset):
    """Orbits of a time response: absolute rotor and stator centres, and the gap ``d``.

    Left: rotor centre ``r_r`` (blue) and stator centre ``r_s + eps_s`` (green)
    with the clearance circle of radius ``h`` about the stator centre's mean
    position. Right: the gap vector ``d`` of eq. 1 with the clearance circle at
    the origin; contact is where the orbit leaves the circle. Phase-0 points
    (stroboscopic map) are black dots on both.
    """
    plt = _pyplot()
    from .results import config_from_dataset

    cfg = config_from_dataset(ds)
    h = cfg.contact.clearance
    eps_s = cfg.stator.eps_s
    unit = ds.attrs.get("length_unit", "h-units")
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.2), constrained_layout=True)
    title = f"{ds.attrs['formulation']}  Omega/omega_r = {ds.attrs['speed']:.4g}  ({ds.attrs['status']})"
    fig.suptitle(title)
    circle = np.exp(1j * np.linspace(0.0, 2.0 * np.pi, 361))
    if ds.sizes["time"] == 0:
        for ax in axes:
            ax.text(0.5, 0.5, ds.attrs.get("message", "no steady window"), ha="center", va="center", wrap=True, transform=ax.transAxes)
            ax.set_axis_off()
        return fig
    p0 = ds.phase0.values.astype(bool)
    rr = ds.rotor_x.values + 1j * ds.rotor_y.values
    rs = ds.stator_x.values + 1j * ds.stator_y.values + eps_s
    d = ds.gap_x.values + 1j * ds.gap_y.values
    ax = axes[0]
    centre = rs.mean()
    ax.plot((centre + h * circle).real, (centre + h * circle).imag, color="0.6", ls="--", lw=1, label=f"clearance h = {h:g} (about mean stator centre)")
    ax.plot(rr.real, rr.imag, color=ROTOR, lw=1, label="rotor centre")
    ax.plot(rs.real, rs.imag, color=STATOR, lw=1, label="stator centre")
    ax.plot(rr[p0].real, rr[p0].imag, "o", color=PHASE0, ms=3, label="phase 0")
    ax.plot(rs[p0].real, rs[p0].imag, "o", color=PHASE0, ms=3)
    ax.set_title("absolute orbits")
    ax = axes[1]
    ax.plot((h * circle).real, (h * circle).imag, color="0.6", ls="--", lw=1, label="clearance circle |d| = h")
    ax.plot(d.real, d.imag, color=ROTOR, lw=1, label="gap d = r_r + eps_r e^{i Omega t} - r_s - eps_s")
    ax.plot(d[p0].real, d[p0].imag, "o", color=PHASE0, ms=3, label="phase 0")
    ax.set_title(f"rotor relative to stator (contact {100 * ds.attrs['contact_fraction']:.1f} % of the time)")
    for ax in axes:
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(f"x [{unit}]")
        ax.set_ylabel(f"y [{unit}]")
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=8)
    return fig


def save_figure(fig, path: str | Path) -> Path:
    """Save a figure (format from the suffix: .png, .pdf, .svg) and close it."""
    plt = _pyplot()
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(target, dpi=150)
    plt.close(fig)
    return target
