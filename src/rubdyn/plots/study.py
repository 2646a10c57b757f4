"""Figures of a parameter study: regime and amplitude maps of a grid, distributions of a sampled plan."""

from __future__ import annotations

import numpy as np
import xarray as xr

from rubdyn.plots.style import (
    DIMENSIONLESS,
    PARAMETER_UNIT,
    REGIME_COLOURS,
    ROTOR,
    SPEED_LABEL,
    WING,
    add_regime_key,
    length_unit,
    pyplot,
)

#: the unit of each mapped quantity (``{unit}``: the length unit of the Dataset)
QUANTITY_UNITS = {
    "rotor_max": "[{unit}]",
    "wing_max": "[{unit}]",
    "contact_fraction": DIMENSIONLESS,
    "lyapunov": "[omega_r]",
}
#: gap, in bar widths, between the last bounded bin and the runaway bar
RUNAWAY_GAP = 1.0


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
    if "lyapunov" in sel and np.isfinite(sel.lyapunov.values).any():
        quantities.append(("lyapunov", "largest Lyapunov exponent"))
    fig, axes = plt.subplots(
        len(rows),
        len(quantities),
        figsize=(4.2 * len(quantities), 3.4 * len(rows) + 0.8),
        squeeze=False,
        constrained_layout=True,
    )
    cmap, norm = _regime_cmap()
    unit = length_unit(ds)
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
            elif name == "lyapunov":  # signed: diverging colours centred on zero
                bound = float(np.nanmax(np.abs(values)))
                mesh = ax.pcolormesh(
                    ds.speed.values, y, values, shading="nearest", cmap="coolwarm", vmin=-bound, vmax=bound
                )
                fig.colorbar(mesh, ax=ax, label=f"{label} {QUANTITY_UNITS[name]}")
            else:
                mesh = ax.pcolormesh(ds.speed.values, y, values, shading="nearest", cmap="magma")
                fig.colorbar(mesh, ax=ax, label=f"{label} {QUANTITY_UNITS[name].format(unit=unit)}")
            title = label if row is None else f"{label}, {params[1]} = {_value_text(part[dims[1]].values.item())}"
            ax.set_title(title, fontsize=9)
            ax.set_xlabel(SPEED_LABEL)
            ax.set_ylabel(f"{params[0]} {PARAMETER_UNIT}")
            if names:
                ax.set_yticks(y, [str(v) for v in ds[dims[0]].values])
    add_regime_key(fig, "no value in an amplitude map (runaway, failed)")
    fig.suptitle(f"{ds.attrs['formulation']} parameter study ({direction} sweeps)")
    return fig


def _unbounded_samples(sel: xr.Dataset, ok: np.ndarray) -> np.ndarray:
    """Per finished sample: True where some speed ran away (dry whip: the amplitude is unbounded, not a number)."""
    from rubdyn.post.regimes import REGIMES

    return (sel.regime.values[ok] == REGIMES.index("runaway")).any(axis=-1)


def _peak_histogram(ax, peaks: np.ndarray, n_runaway: int, n: int, colour: str, include: float | None = None) -> None:
    """Histogram of bounded peaks, and the runaway samples as a hatched bar of their own beyond the axis.

    A runaway sample has no largest amplitude: counting it among the bounded
    ones (at whatever amplitude the integration stopped) would hide it, so it
    gets a bar to the right of every finite value, labelled with its count.
    """
    if peaks.size:
        _, edges, _ = ax.hist(peaks, bins=min(30, max(5, peaks.size // 3)), color=colour, label="bounded samples")
        width = edges[1] - edges[0] if edges.size > 1 else 1.0
        right = edges[-1]
    else:
        width, right = 1.0, 0.0
    if include is not None and include < ax.get_xlim()[0]:  # e.g. a threshold below every peak
        ax.set_xlim(left=include - 0.05 * (right - include))
    if n_runaway:
        where = right + RUNAWAY_GAP * width
        ax.bar(
            where,
            n_runaway,
            width=width,
            align="edge",
            color="white",
            edgecolor=REGIME_COLOURS["runaway"],
            hatch="///",
            label=f"runaway (unbounded): {n_runaway} of {n} samples",
        )
        ax.annotate(
            str(n_runaway),
            (where + 0.5 * width, n_runaway),
            xytext=(0, 2),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize=8,
        )
        ax.set_xlim(right=where + 1.5 * width)
        # the bar's place on the axis is no amplitude: its tick says so, the numbers stop at the bounded values
        ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= right]
        ax.set_xticks([*ticks, where + 0.5 * width], [f"{t:g}" for t in ticks] + ["runaway"])
    elif peaks.size == 0:
        ax.text(0.5, 0.5, "no bounded sample", ha="center", va="center", transform=ax.transAxes)


def study_distribution_figure(ds: xr.Dataset, threshold: float | None = None, direction: str | None = None):
    """Sampled study: distributions of the peak responses, and probabilities over speed.

    Top: histograms over samples of the largest |rotor| and |wing| along the
    speed axis; a sample that ran away at some speed (dry whip, regime
    ``runaway``) has no largest amplitude and is drawn as a bar of its own
    beyond the axis, with its count. Bottom: the share of samples in contact
    at each speed and, with ``threshold``, the share whose max |rotor|
    exceeds it (the curves a certification engineer reads a probability of
    exceedance from); a runaway point counts as in contact and exceeding.
    Failed tasks are left out of every share and their number is in the title.
    """
    from rubdyn.post.regimes import REGIMES

    plt = pyplot()
    direction = direction or str(ds.direction.values[0])
    sel = ds.sel(direction=direction)
    ok = sel.task_status.values == 1
    n_ok = int(ok.sum())
    n = max(n_ok, 1)
    unbounded = _unbounded_samples(sel, ok)
    n_runaway = int(unbounded.sum())
    unit = length_unit(ds)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.6), constrained_layout=True)
    for ax, name in zip(axes[0], ("rotor_max", "wing_max")):
        peaks = sel[name].max("speed").values[ok][~unbounded]
        peaks = peaks[np.isfinite(peaks)]
        include = threshold if name == "rotor_max" else None
        _peak_histogram(ax, peaks, n_runaway, n_ok, ROTOR if name == "rotor_max" else WING, include)
        ax.set_xlabel(f"largest {name.replace('_max', '')} amplitude over speed [{unit}]")
        ax.set_ylabel("samples [count]")
        if threshold is not None and name == "rotor_max":
            ax.axvline(threshold, color="k", ls="--", label=f"threshold {threshold:g}")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, frameon=False)
    runaway = sel.regime.values[ok] == REGIMES.index("runaway")  # dry whip: deep contact, unbounded amplitude
    note = f" (incl. {n_runaway} runaway of {n_ok})" if n_runaway else ""
    contact = ((np.nan_to_num(sel.contact_fraction.values[ok]) > 0) | runaway).sum(axis=0) / n
    axes[1, 0].plot(ds.speed.values, contact, color="k", label=f"P(contact){note}")
    axes[1, 0].set_ylabel(f"P(contact) {DIMENSIONLESS}")
    axes[1, 0].set_ylim(-0.02, 1.02)
    if threshold is not None:
        exceed = ((np.nan_to_num(sel.rotor_max.values[ok]) > threshold) | runaway).sum(axis=0) / n
        axes[1, 1].plot(ds.speed.values, exceed, color=ROTOR, label=f"P(max |rotor| > {threshold:g}){note}")
        axes[1, 1].set_ylabel(f"P(max |rotor| > {threshold:g}) {DIMENSIONLESS}")
        axes[1, 1].set_ylim(-0.02, 1.02)
        if n_runaway:
            share = runaway.sum(axis=0) / n
            axes[1, 1].plot(ds.speed.values, share, color=REGIME_COLOURS["runaway"], ls=":", label="P(runaway)")
    else:
        axes[1, 1].text(
            0.5,
            0.5,
            "give --threshold for the exceedance probability",
            ha="center",
            va="center",
            transform=axes[1, 1].transAxes,
        )
        axes[1, 1].set_ylabel(f"P(exceedance) {DIMENSIONLESS}")
    for ax in axes[1]:
        ax.set_xlabel(SPEED_LABEL)
        ax.grid(True, lw=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, frameon=False)
    failed = int((sel.task_status.values == 2).sum())
    counts = (
        f"{n_ok} samples" + (f", {n_runaway} runaway" if n_runaway else "") + (f", {failed} failed" if failed else "")
    )
    fig.suptitle(f"{ds.attrs['formulation']}: {counts} of {ds.attrs['parameters']} ({direction} sweeps)")
    return fig


#: what an event study's figure shows, per task (`rubdyn.analysis.study_event`)
EVENT_PANELS = (
    ("settled_speed", "settled speed"),
    ("peak_load", "peak support load"),
    ("diversion_damage", "diversion damage (Miner)"),
)


def event_study_figure(ds: xr.Dataset):
    """An event study over its parameters: the settled speed, each support's peak load and diversion damage.

    Against the first parameter: one curve per value of the other grid
    parameters (the line style) and per support (the colour); a sampled
    study shows its samples as points.
    """
    plt = pyplot()
    parameter = ds.attrs.get("parameters", "").split()[0]
    x_name = [c for c in ds.coords if ds[c].attrs.get("parameter") == parameter][0]
    sampled = "sample" in ds.dims
    along = "sample" if sampled else x_name
    others = [] if sampled else [d for d in ds.task_status.dims if d != along]
    combos = [{}]
    for d in others:
        combos = [{**c, d: v} for c in combos for v in ds[d].values]
    styles = ("-", "--", ":", "-.")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(1, len(EVENT_PANELS), figsize=(4.0 * len(EVENT_PANELS), 3.8), constrained_layout=True)
    x = ds[x_name].values
    for ax, (name, label) in zip(axes, EVENT_PANELS):
        var = ds[name]
        supports = list(ds.support.values) if "support" in var.dims else [None]
        for j, support in enumerate(supports):
            values = var if support is None else var.sel(support=support)
            for k, combo in enumerate(combos):
                y = values.sel(combo).values if combo else values.values
                tag = ", ".join(f"{d} {v:g}" for d, v in combo.items())
                text = ", ".join(t for t in (str(support) if support is not None else "", tag) if t)
                ax.plot(
                    x,
                    y,
                    ls="none" if sampled else styles[k % len(styles)],
                    marker="o",
                    ms=3,
                    color=colours[j % len(colours)],
                    label=text or None,
                )
        if name == "diversion_damage" and np.nanmax(var.values, initial=0.0) > 0:
            ax.set_yscale("log")
        ax.set_xlabel(parameter)
        unit = var.attrs.get("units", "")
        ax.set_title(f"{label} [{unit}]" if unit and unit != "1" else label, fontsize=9)
        if ax.get_legend_handles_labels()[1]:
            ax.legend(fontsize=6)
    return fig
