"""Full-spectrum figures: the spectrum at one speed, and maps of spectra over speed (the paper's Figs. 6-7)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from rubdyn.config import units
from rubdyn.plots.style import DIMENSIONLESS, ROTOR, STATOR, cell_edges, length_unit, pyplot, speed_label, speed_said


def _per_speed(ds) -> float:
    """What a shaft speed of ``ds`` is multiplied by to be a frequency of its spectra: 1 normalised, 1/60 (rpm to Hz)."""
    return 1.0 / units.SECONDS_PER_MINUTE if units.is_physical(ds) else 1.0


def _frequency_label(physical: bool) -> str:
    if physical:
        return "whirl frequency (backward < 0 < forward) [Hz]"
    return f"whirl frequency omega/omega_r (backward < 0 < forward) {DIMENSIONLESS}"


def spectrum_figure(spec: xr.Dataset, harmonics: int = 5):
    """Full spectrum at one speed: rotor blue, stator green (or one line per node); integer harmonics of Omega dashed."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 4.2), constrained_layout=True)
    speed = float(spec.attrs["speed"])
    physical = units.is_physical(spec)
    speed_hz = speed * _per_speed(spec)  # the shaft frequency in the spectrum's units
    for part, colour in (("rotor", ROTOR), ("stator", STATOR)):
        if f"{part}_db" in spec:
            ax.plot(spec.frequency.values, spec[f"{part}_db"].values, color=colour, lw=1, label=part)
    if "node" in spec.dims:  # a general system: one line per named node
        for node in spec.node.values:
            ax.plot(spec.frequency.values, spec.db.sel(node=node).values, lw=1, label=str(node))
    for k in range(-harmonics, harmonics + 1):
        if k:
            ax.axvline(k * speed_hz, color="0.5", ls="--", lw=0.6)
    ax.set_xlim(-harmonics * speed_hz * 1.05, harmonics * speed_hz * 1.05)
    names = ("rotor_db", "stator_db", "db")
    finite = np.concatenate([spec[name].values.ravel() for name in names if name in spec])
    top = np.nanmax(finite)
    ax.set_ylim(top - 120, top + 10)
    ax.set_xlabel(_frequency_label(physical))
    ax.set_ylabel(f"amplitude [dB re 1 {length_unit(spec)}]")
    ax.set_title(f"full spectrum, {spec.attrs['formulation']}, {speed_said(spec, speed)}  (dashed: k Omega)")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    return fig


def spectrum_map_axes(
    ax,
    ds: xr.Dataset,
    part: str,
    direction: str = "up",
    max_frequency: float | None = None,
    dynamic_range: float = 100.0,
):
    """Draw one full-spectrum map (speed across, signed whirl frequency up, dB colour) on ``ax``.

    ``part``: ``rotor`` or ``stator``, or for a general system's sweep a named node.
    """
    from rubdyn.post.spectrum import to_db

    if "node_spectrum" in ds:
        if part not in ds.node.values:
            raise ValueError(f"no node {part!r} in this sweep; its nodes: {', '.join(map(str, ds.node.values))}")
        values = ds.node_spectrum.sel(direction=direction, node=part).values
    elif f"{part}_spectrum" in ds:
        values = ds.sel(direction=direction)[f"{part}_spectrum"].values
    else:
        raise ValueError("this sweep has no spectra: run it with --keep spectra")
    speeds = ds.speed.values
    per = _per_speed(ds)
    S, O = np.meshgrid(cell_edges(speeds), cell_edges(ds.order.values), indexing="ij")
    db = to_db(values.astype(float))
    top = np.nanmax(db)
    mesh = ax.pcolormesh(
        S, S * O * per, db, shading="flat", vmin=top - dynamic_range, vmax=top, cmap="viridis", rasterized=True
    )
    for k in range(-5, 6):
        if k:
            ax.plot(speeds, k * speeds * per, color="w", ls="--", lw=0.4, alpha=0.5)
    fmax = max_frequency if max_frequency is not None else 3.0 * float(speeds.max()) * per
    ax.set_ylim(-fmax, fmax)
    ax.set_xlim(speeds.min(), speeds.max())
    ax.set_xlabel(speed_label(ds))
    return mesh


def spectrum_map_figure(
    datasets: dict[str, xr.Dataset], part: str = "rotor", direction: str = "up", max_frequency: float | None = None
):
    """Full-spectrum maps over speed, one panel per labelled sweep (the paper's Figs. 6-7).

    Needs sweeps run with ``keep=("spectra",)``. Dashed lines are the harmonics ``k Omega``.
    """
    plt = pyplot()
    fig, axes = plt.subplots(
        1, len(datasets), figsize=(5.2 * len(datasets) + 1, 4.8), sharey=True, constrained_layout=True, squeeze=False
    )
    mesh = None
    for ax, (label, ds) in zip(axes[0], datasets.items()):
        mesh = spectrum_map_axes(ax, ds, part, direction, max_frequency)
        ax.set_title(f"{label}: {part} ({direction} sweep)")
    first = next(iter(datasets.values()))
    axes[0, 0].set_ylabel(_frequency_label(units.is_physical(first)))
    fig.colorbar(mesh, ax=axes[0], label=f"level [dB re 1 {length_unit(first)}]")
    return fig
