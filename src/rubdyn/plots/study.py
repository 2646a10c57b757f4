"""Figures of a parameter study: regime and amplitude maps of a grid, distributions of a sampled plan."""

from __future__ import annotations

import numpy as np
import xarray as xr

from rubdyn.plots.style import REGIME_COLOURS, ROTOR, WING, pyplot


def _regime_cmap():
    from matplotlib.colors import BoundaryNorm, ListedColormap

    from rubdyn.post.regimes import REGIMES

    cmap = ListedColormap([REGIME_COLOURS[r] for r in REGIMES])
    norm = BoundaryNorm(np.arange(len(REGIMES) + 1) - 0.5, len(REGIMES))
    return cmap, norm


def _value_text(value) -> str:
    return value if isinstance(value, str) else f"{float(value):.4g}"


def study_maps_figure(ds: xr.Dataset, direction: str | None = None):
    """Regime and amplitude maps of a grid study: speed across, the first parameter up.

    One row per value of a second parameter (at most 4); further parameters at their first value.
    """
    from matplotlib.patches import Patch

    from rubdyn.post.regimes import REGIMES

    plt = pyplot()
    params = ds.attrs["parameters"].split()
    dims = [p.replace(".", "_") for p in params]
    direction = direction or str(ds.direction.values[0])
    sel = ds.sel(direction=direction)
    for d in dims[2:]:
        sel = sel.isel({d: 0})
    rows = [None] if len(dims) < 2 else list(range(min(4, sel.sizes[dims[1]])))
    quantities = [
        ("regime", "regime"),
        ("rotor_max", "max |rotor|"),
        ("wing_max", "max |wing|"),
        ("contact_fraction", "contact fraction"),
    ]
    if not np.isfinite(sel.wing_max.values).any():
        quantities.remove(("wing_max", "max |wing|"))
    fig, axes = plt.subplots(
        len(rows),
        len(quantities),
        figsize=(4.2 * len(quantities), 3.4 * len(rows) + 0.8),
        squeeze=False,
        constrained_layout=True,
    )
    cmap, norm = _regime_cmap()
    y = ds[dims[0]].values
    names = y.dtype.kind in "USO"  # a categorical axis (e.g. contact.friction_law): one row each
    if names:
        y = np.arange(y.size)
    for r, row in enumerate(rows):
        part = sel if row is None else sel.isel({dims[1]: row})
        for c, (name, label) in enumerate(quantities):
            ax = axes[r, c]
            values = part[name].transpose(dims[0], "speed").values
            if name == "regime":
                ax.pcolormesh(ds.speed.values, y, values, cmap=cmap, norm=norm, shading="nearest")
            else:
                mesh = ax.pcolormesh(ds.speed.values, y, values, shading="nearest", cmap="magma")
                fig.colorbar(mesh, ax=ax, label=label)
            title = label if row is None else f"{label}, {params[1]} = {_value_text(part[dims[1]].values.item())}"
            ax.set_title(title, fontsize=9)
            ax.set_xlabel("Omega / omega_r")
            ax.set_ylabel(params[0])
            if names:
                ax.set_yticks(y, [str(v) for v in ds[dims[0]].values])
    present = sorted({int(v) for v in np.ravel(sel.regime.values)})
    fig.legend(
        handles=[Patch(color=REGIME_COLOURS[REGIMES[k]], label=REGIMES[k]) for k in present],
        loc="lower center",
        ncol=len(present),
        fontsize=8,
        frameon=False,
        bbox_to_anchor=(0.5, -0.02),
    )
    fig.suptitle(f"{ds.attrs['formulation']} parameter study ({direction} sweeps)")
    return fig


def study_distribution_figure(ds: xr.Dataset, threshold: float | None = None, direction: str | None = None):
    """Sampled study: distributions of the peak responses, and probabilities over speed.

    Top: histograms over samples of the largest |rotor| and |wing| along the
    speed axis. Bottom: the share of samples in contact at each speed and, with
    ``threshold``, the share whose max |rotor| exceeds it (the curves a
    certification engineer reads a probability of exceedance from).
    """
    plt = pyplot()
    direction = direction or str(ds.direction.values[0])
    sel = ds.sel(direction=direction)
    ok = sel.task_status.values == 1
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    for ax, name in zip(axes[0], ("rotor_max", "wing_max")):
        peaks = sel[name].max("speed").values[ok]
        peaks = peaks[np.isfinite(peaks)]
        if peaks.size:
            ax.hist(peaks, bins=min(30, max(5, peaks.size // 3)), color=ROTOR if name == "rotor_max" else WING)
        ax.set_xlabel(f"largest {name.replace('_max', '')} amplitude over speed [h-units]")
        ax.set_ylabel("samples")
        if threshold is not None and name == "rotor_max":
            ax.axvline(threshold, color="k", ls="--", label=f"threshold {threshold:g}")
            ax.legend(fontsize=8)
    n = max(int(ok.sum()), 1)
    from rubdyn.post.regimes import REGIMES

    runaway = sel.regime.values[ok] == REGIMES.index("runaway")  # unbounded amplitude (dry whip, an undamped resonance)
    contact = ((np.nan_to_num(sel.contact_fraction.values[ok]) > 0) | runaway).sum(axis=0) / n
    axes[1, 0].plot(ds.speed.values, contact, color="k")
    axes[1, 0].set_ylabel("P(contact)")
    axes[1, 0].set_ylim(-0.02, 1.02)
    if threshold is not None:
        exceed = ((np.nan_to_num(sel.rotor_max.values[ok]) > threshold) | runaway).sum(axis=0) / n
        axes[1, 1].plot(ds.speed.values, exceed, color=ROTOR)
        axes[1, 1].set_ylabel(f"P(max |rotor| > {threshold:g})")
        axes[1, 1].set_ylim(-0.02, 1.02)
    else:
        axes[1, 1].text(
            0.5,
            0.5,
            "give --threshold for the exceedance probability",
            ha="center",
            va="center",
            transform=axes[1, 1].transAxes,
        )
    for ax in axes[1]:
        ax.set_xlabel("Omega / omega_r")
        ax.grid(True, lw=0.3)
    fig.suptitle(f"{ds.attrs['formulation']}: {int(ok.sum())} samples of {ds.attrs['parameters']} ({direction} sweeps)")
    return fig
