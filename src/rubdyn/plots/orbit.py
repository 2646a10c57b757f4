"""Orbit figures: one time response (absolute orbits and the gap), and a grid of steady orbits over speed."""

from __future__ import annotations

import numpy as np
import xarray as xr

from rubdyn.plots.style import PHASE0, ROTOR, STATOR, length_unit, pyplot, speed_said


def orbit_figure(ds: xr.Dataset):
    """Orbits of a time response: absolute rotor and stator centres, and the gap ``d``.

    Left: rotor centre ``r_r`` (blue) and stator centre ``r_s + eps_s`` (green)
    with the clearance circle of radius ``h`` about the stator centre's mean
    position. Right: the gap vector ``d`` of eq. 1 with the clearance circle at
    the origin; contact is where the orbit leaves the circle. Phase-0 points
    (stroboscopic map) are black dots on both.
    """
    if "station" in ds.dims:
        return station_orbit_figure(ds)
    plt = pyplot()
    from rubdyn.io import config_from_dataset

    cfg = config_from_dataset(ds)
    h = cfg.contact.clearance
    eps_s = cfg.stator.eps_s
    unit = length_unit(ds)
    fig, axes = plt.subplots(1, 2, figsize=(11, 6.0), constrained_layout=True)
    title = f"{ds.attrs['formulation']}  {speed_said(ds, ds.attrs['speed'])}  ({ds.attrs['status']})"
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
    _orbit_axes(axes, unit)
    return fig


def station_orbit_figure(ds: xr.Dataset):
    """Orbits of a general system's time response (docs/theory.md §14): every node, then every station's gap.

    The first panel holds the absolute orbit of each named node; then one
    panel per contact station with its gap ``d`` (eq. 1) and its clearance
    circle ``|d| = h``. Phase-0 points are black dots.
    """
    plt = pyplot()
    unit = length_unit(ds)
    n_panels = 1 + ds.sizes["station"]
    fig, axes = plt.subplots(1, n_panels, figsize=(4.6 * n_panels, 5.4), constrained_layout=True, squeeze=False)
    axes = axes[0]
    fig.suptitle(f"{ds.attrs['formulation']}  {speed_said(ds, ds.attrs['speed'])}  ({ds.attrs['status']})")
    if ds.sizes["time"] == 0:
        for ax in axes:
            ax.text(0.5, 0.5, ds.attrs.get("message", "no steady window"), ha="center", va="center", wrap=True)
            ax.set_axis_off()
        return fig
    p0 = ds.phase0.values.astype(bool)
    circle = np.exp(1j * np.linspace(0.0, 2.0 * np.pi, 361))
    ax = axes[0]
    for node in ds.node.values:
        z = ds.displacement_x.sel(node=node).values + 1j * ds.displacement_y.sel(node=node).values
        ax.plot(z.real, z.imag, lw=1, label=str(node))
        ax.plot(z[p0].real, z[p0].imag, "o", color=PHASE0, ms=3)
    ax.set_title("absolute orbits of the nodes")
    for ax, station in zip(axes[1:], ds.station.values):
        sel = ds.sel(station=station)
        h = float(sel.clearance)
        d = sel.gap_x.values + 1j * sel.gap_y.values
        ax.plot((h * circle).real, (h * circle).imag, color="0.6", ls="--", lw=1, label=f"clearance h = {h:g}")
        ax.plot(d.real, d.imag, color=ROTOR, lw=1, label=f"gap d, {sel.rotor_node.item()} - {sel.static_node.item()}")
        ax.plot(d[p0].real, d[p0].imag, "o", color=PHASE0, ms=3, label="phase 0")
        share = 100 * float(sel.contact.mean())
        ax.set_title(f"station {station} (contact {share:.1f} % of the time)")
    _orbit_axes(axes, unit)
    return fig


def _orbit_axes(axes, unit: str) -> None:
    """Equal axes in ``unit``, a grid, and the legend below each panel (inside it would cover the circle or the orbit)."""
    for ax in axes:
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(f"x [{unit}]")
        ax.set_ylabel(f"y [{unit}]")
        ax.grid(True, lw=0.3)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, ncol=2, frameon=False)


#: what ``orbit_grid_figure`` can draw: state columns (x, y) of each body in the recorded orbit, and its colour
GRID_BODIES = {"rotor": ((0, 1), ROTOR), "stator": ((2, 3), STATOR)}
GRID_MODES = ("rotor", "stator", "both")
GRID_PANEL_INCH = 2.5  # side of one orbit panel
GRID_COLUMNS = 6


def orbit_grid_figure(ds: xr.Dataset, direction: str = "up", what: str = "rotor"):
    """Grid of steady orbits over speed with phase-0 points (the paper's Figs. 4-5).

    Needs a sweep run with ``keep=("orbits",)``. ``what`` is ``rotor``,
    ``stator`` or ``both`` (rotor blue and stator green overlaid in each panel,
    as in the paper). Each panel shows the clearance circle of radius ``h``
    about the mean stator position, the phase-0 points in black and the full
    regime name of that speed.
    """
    if what not in GRID_MODES:
        raise ValueError(f"what must be one of {', '.join(GRID_MODES)}, got {what!r}")
    plt = pyplot()
    if "orbit" not in ds:
        raise ValueError("this sweep has no orbits: run it with --keep orbits")
    from matplotlib.lines import Line2D

    from rubdyn.io import config_from_dataset

    h = config_from_dataset(ds).contact.clearance
    unit = length_unit(ds)
    sel = ds.sel(direction=direction)
    speeds = ds.speed.values
    ncol = min(GRID_COLUMNS, speeds.size)
    nrow = int(np.ceil(speeds.size / ncol))
    height = GRID_PANEL_INCH * nrow + 1.6
    # a fixed layout: constrained layout costs seconds on a grid this size
    fig, axes = plt.subplots(nrow, ncol, figsize=(GRID_PANEL_INCH * ncol + 0.4, height), squeeze=False)
    fig.subplots_adjust(
        left=0.6 / (GRID_PANEL_INCH * ncol + 0.4),
        right=0.99,
        bottom=0.75 / height,
        top=1 - 0.95 / height,
        wspace=0.45,
        hspace=0.7,
    )
    bodies = ("rotor", "stator") if what == "both" else (what,)
    spp = int(ds.attrs["samples_per_period"])
    circle = np.exp(1j * np.linspace(0.0, 2.0 * np.pi, 181))
    for ax, (i, speed) in zip(axes.flat, enumerate(speeds)):
        orbit = sel.orbit.values[i]
        stator = orbit[:, 2] + 1j * orbit[:, 3]
        centre = np.nanmean(stator) if np.isfinite(stator).any() else 0.0
        ax.plot((centre + h * circle).real, (centre + h * circle).imag, color="0.6", ls="--", lw=0.6)
        for body in bodies:
            (cx, cy), colour = GRID_BODIES[body]
            ax.plot(orbit[:, cx], orbit[:, cy], color=colour, lw=0.6)
            ax.plot(orbit[::spp, cx], orbit[::spp, cy], "o", color=PHASE0, ms=2)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{speed_said(ds, speed, 3)}\n{sel.regime.values[i]}", fontsize=7)
        ax.set_xlabel(f"x [{unit}]", fontsize=6, labelpad=1)
        ax.set_ylabel(f"y [{unit}]", fontsize=6, labelpad=1)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[speeds.size :]:
        ax.set_axis_off()
    handles = [Line2D([], [], color=GRID_BODIES[b][1], label=f"{b} centre") for b in bodies]
    handles += [
        Line2D([], [], color=PHASE0, marker="o", ls="none", ms=3, label="phase 0"),
        Line2D([], [], color="0.6", ls="--", label=f"clearance h = {h:g} about the mean stator centre"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    names = " and ".join(bodies)
    fig.suptitle(f"{ds.attrs['formulation']}: {names} orbits ({direction} sweep)")
    return fig
