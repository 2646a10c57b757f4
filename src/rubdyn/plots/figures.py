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
    from rubdyn.io import config_from_dataset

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
            ax.text(
                0.5,
                0.5,
                ds.attrs.get("message", "no steady window"),
                ha="center",
                va="center",
                wrap=True,
                transform=ax.transAxes,
            )
            ax.set_axis_off()
        return fig
    p0 = ds.phase0.values.astype(bool)
    rr = ds.rotor_x.values + 1j * ds.rotor_y.values
    rs = ds.stator_x.values + 1j * ds.stator_y.values + eps_s
    d = ds.gap_x.values + 1j * ds.gap_y.values
    ax = axes[0]
    centre = rs.mean()
    ax.plot(
        (centre + h * circle).real,
        (centre + h * circle).imag,
        color="0.6",
        ls="--",
        lw=1,
        label=f"clearance h = {h:g} (about mean stator centre)",
    )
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


FIGURE_DPI = 150


def save_figure(fig, path: str | Path, *, dpi: float | None = FIGURE_DPI, close: bool = True) -> Path:
    """Save a figure atomically (`rubdyn.io.atomic_write`; format from the suffix) and close it.

    An existing file at ``path`` is replaced. ``dpi=None`` keeps matplotlib's
    default; ``close=False`` keeps the figure open (to save it again in another format).
    """
    from rubdyn.io import atomic_write, check_output_path

    plt = _pyplot()
    target = check_output_path(path, kind="figure", option="figure")
    with atomic_write(target, option="figure") as tmp:
        fig.savefig(tmp, format=target.suffix.lower().removeprefix("."), dpi=dpi)
    if close:
        plt.close(fig)
    return target


DIRECTION_STYLE = {
    "up": dict(color="tab:blue", ls="-", marker="", label="up sweep"),
    "down": dict(color="tab:red", ls="--", marker="", label="down sweep"),
    "cold": dict(color="0.2", ls="", marker=".", label="cold starts"),
}
REGIME_COLOURS = {
    "no-contact": "#d9d9d9",
    "full-annular-rub": "#1b9e77",
    "periodic-partial-rub": "#7fc97f",
    "quasi-periodic": "#fdc086",
    "chaotic": "#e7298a",
    "runaway": "#000000",
    "failed": "#7f0000",
    "not-run": "#ffffff",
}


def _regime_strip(ax, ds: xr.Dataset) -> None:
    """Colour bands of the regime label along speed, one row per direction."""
    from matplotlib.patches import Patch

    speeds = ds.speed.values
    edges = (
        np.concatenate([[speeds[0]], 0.5 * (speeds[1:] + speeds[:-1]), [speeds[-1]]])
        if speeds.size > 1
        else np.array([speeds[0] - 0.005, speeds[0] + 0.005])
    )
    for j, _direction in enumerate(ds.direction.values):
        for i, regime in enumerate(ds.regime.values[j]):
            ax.axvspan(
                edges[i],
                edges[i + 1],
                ymin=j / ds.sizes["direction"],
                ymax=(j + 1) / ds.sizes["direction"],
                color=REGIME_COLOURS.get(str(regime), "white"),
                lw=0,
            )
    ax.set_yticks((np.arange(ds.sizes["direction"]) + 0.5) / ds.sizes["direction"])
    ax.set_yticklabels([str(d) for d in ds.direction.values])
    ax.set_ylim(0, 1)
    present = sorted({str(r) for r in np.ravel(ds.regime.values)}, key=list(REGIME_COLOURS).index)
    ax.legend(
        handles=[Patch(color=REGIME_COLOURS[r], label=r) for r in present],
        loc="upper center",
        bbox_to_anchor=(0.5, -0.35),
        ncol=4,
        fontsize=8,
        frameon=False,
    )


def sweep_figure(ds: xr.Dataset):
    """Amplitude-speed curves of a sweep (up, down, cold), contact fraction and regime strip."""
    plt = _pyplot()
    has_wing = bool(np.isfinite(ds.wing_max.values).any())
    rows = [("rotor_max", "max |rotor|"), ("stator_max", "max |stator|")]
    if has_wing:
        rows.append(("wing_max", "max |wing|"))
    rows.append(("contact_fraction", "contact fraction"))
    heights = [3] * len(rows) + [0.6]
    fig, axes = plt.subplots(
        len(rows) + 1,
        1,
        figsize=(9, 2.1 * len(rows) + 1.6),
        sharex=True,
        gridspec_kw={"height_ratios": heights},
        constrained_layout=True,
    )
    unit = ds.attrs.get("length_unit", "h-units")
    for ax, (name, label) in zip(axes, rows):
        for j, direction in enumerate(ds.direction.values):
            style = DIRECTION_STYLE[str(direction)]
            ax.plot(ds.speed.values, ds[name].values[j], **style, lw=1.2, ms=3)
            bad = np.isin(ds.regime.values[j], ("runaway", "failed"))
            if bad.any():
                ax.plot(
                    ds.speed.values[bad],
                    np.zeros(bad.sum()),
                    "x",
                    color="k",
                    ms=5,
                    label="runaway / failed" if j == 0 else None,
                )
        ax.set_ylabel(label if name == "contact_fraction" else f"{label} [{unit}]")
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=8, loc="upper left")
    axes[0].set_title(f"{ds.attrs['formulation']}: speed sweep ({ds.attrs.get('directions', '')})")
    _regime_strip(axes[-1], ds)
    axes[-1].set_xlabel("Omega / omega_r")
    return fig


def spectrum_figure(spec: xr.Dataset, harmonics: int = 5):
    """Full spectrum at one speed: rotor blue, stator green; integer harmonics of Omega dashed."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 4.2), constrained_layout=True)
    speed = float(spec.attrs["speed"])
    for part, colour in (("rotor", ROTOR), ("stator", STATOR)):
        if f"{part}_db" in spec:
            ax.plot(spec.frequency.values, spec[f"{part}_db"].values, color=colour, lw=1, label=part)
    for k in range(-harmonics, harmonics + 1):
        if k:
            ax.axvline(k * speed, color="0.5", ls="--", lw=0.6)
    ax.set_xlim(-harmonics * speed * 1.05, harmonics * speed * 1.05)
    finite = np.concatenate([spec[f"{p}_db"].values for p in ("rotor", "stator") if f"{p}_db" in spec])
    top = np.nanmax(finite)
    ax.set_ylim(top - 120, top + 10)
    ax.set_xlabel("whirl frequency omega/omega_r  (backward < 0 < forward)")
    ax.set_ylabel("amplitude [dB re 1 length unit]")
    ax.set_title(f"full spectrum, {spec.attrs['formulation']}, Omega/omega_r = {speed:.4g}  (dashed: k Omega)")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    return fig


def _edges(values: np.ndarray) -> np.ndarray:
    if values.size == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    mid = 0.5 * (values[1:] + values[:-1])
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


def spectrum_map_axes(
    ax,
    ds: xr.Dataset,
    part: str,
    direction: str = "up",
    max_frequency: float | None = None,
    dynamic_range: float = 100.0,
):
    """Draw one full-spectrum map (speed across, signed whirl frequency up, dB colour) on ``ax``."""
    from rubdyn.post.spectrum import to_db

    if f"{part}_spectrum" not in ds:
        raise ValueError("this sweep has no spectra: run it with --keep spectra")
    speeds = ds.speed.values
    S, O = np.meshgrid(_edges(speeds), _edges(ds.order.values), indexing="ij")
    db = to_db(ds.sel(direction=direction)[f"{part}_spectrum"].values.astype(float))
    top = np.nanmax(db)
    mesh = ax.pcolormesh(
        S, S * O, db, shading="flat", vmin=top - dynamic_range, vmax=top, cmap="viridis", rasterized=True
    )
    for k in range(-5, 6):
        if k:
            ax.plot(speeds, k * speeds, color="w", ls="--", lw=0.4, alpha=0.5)
    fmax = max_frequency if max_frequency is not None else 3.0 * float(speeds.max())
    ax.set_ylim(-fmax, fmax)
    ax.set_xlim(speeds.min(), speeds.max())
    ax.set_xlabel("Omega / omega_r")
    return mesh


def spectrum_map_figure(
    datasets: dict[str, xr.Dataset], part: str = "rotor", direction: str = "up", max_frequency: float | None = None
):
    """Full-spectrum maps over speed, one panel per labelled sweep (the paper's Figs. 6-7).

    Needs sweeps run with ``keep=("spectra",)``. Dashed lines are the harmonics ``k Omega``.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(
        1, len(datasets), figsize=(5.2 * len(datasets) + 1, 4.8), sharey=True, constrained_layout=True, squeeze=False
    )
    mesh = None
    for ax, (label, ds) in zip(axes[0], datasets.items()):
        mesh = spectrum_map_axes(ax, ds, part, direction, max_frequency)
        ax.set_title(f"{label}: {part} ({direction} sweep)")
    axes[0, 0].set_ylabel("whirl frequency omega/omega_r (backward < 0 < forward)")
    fig.colorbar(mesh, ax=axes[0], label="dB re 1 length unit")
    return fig


def orbit_grid_figure(ds: xr.Dataset, direction: str = "up", what: str = "rotor"):
    """Grid of steady orbits over speed with phase-0 points (the paper's Figs. 4-5).

    Needs a sweep run with ``keep=("orbits",)``; ``what`` is ``rotor`` or ``stator``.
    """
    plt = _pyplot()
    if "orbit" not in ds:
        raise ValueError("this sweep has no orbits: run it with --keep orbits")
    sel = ds.sel(direction=direction)
    speeds = ds.speed.values
    ncol = min(6, speeds.size)
    nrow = int(np.ceil(speeds.size / ncol))
    # a fixed layout: constrained layout costs seconds on a grid this size
    fig, axes = plt.subplots(nrow, ncol, figsize=(2.3 * ncol, 2.3 * nrow + 0.4), squeeze=False)
    fig.subplots_adjust(left=0.04, right=0.99, bottom=0.04, top=1 - 0.5 / (2.3 * nrow + 0.4), wspace=0.35, hspace=0.4)
    cols = (0, 1) if what == "rotor" else (2, 3)
    colour = ROTOR if what == "rotor" else STATOR
    spp = int(ds.attrs["samples_per_period"])
    for ax, (i, speed) in zip(axes.flat, enumerate(speeds)):
        orbit = sel.orbit.values[i]
        ax.plot(orbit[:, cols[0]], orbit[:, cols[1]], color=colour, lw=0.6)
        ax.plot(orbit[::spp, cols[0]], orbit[::spp, cols[1]], "o", color=PHASE0, ms=2)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{speed:.2f}  {str(sel.regime.values[i])[:14]}", fontsize=7)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[speeds.size :]:
        ax.set_axis_off()
    fig.suptitle(f"{ds.attrs['formulation']}: {what} orbits ({direction} sweep), black: phase 0")
    return fig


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

    plt = _pyplot()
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
    plt = _pyplot()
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
