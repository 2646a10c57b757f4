"""The figure of a blade-release event (docs/theory.md §16): speed, torques and rub over time.

It draws the Dataset of `rubdyn.analysis.event.event` with the conventions of
`rubdyn.plots.style` and returns the Figure (`rubdyn.plots.style.save_figure`
writes it).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from rubdyn.plots.style import DIMENSIONLESS, ROTOR, STATOR, WING, pyplot


def event_figure(ds: xr.Dataset):
    """Three panels on time: the shaft speed (release marked), the torques on the shaft, the rub at each station."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.0), sharex=True, constrained_layout=True)
    seconds = ds.attrs.get("seconds_per_time_unit")
    physical = seconds is not None
    t_scale = seconds if physical else 1.0
    w_scale = ds.attrs["rpm_per_speed_unit"] if physical else 1.0
    q_scale = ds.attrs["newton_metres_per_torque_unit"] if physical else 1.0
    t = ds.time.values * t_scale
    ax = axes[0]
    ax.plot(t, ds.speed.values * w_scale, color=ROTOR, lw=1.2, label="shaft speed")
    release = float(ds.attrs.get("release_time", 0.0)) * t_scale
    ax.axvline(release, color="0.4", ls="--", lw=0.8, label="blade release")
    settled = ds.attrs.get("settled_speed", float("nan"))
    if np.isfinite(settled):
        ax.axhline(settled * w_scale, color=STATOR, ls=":", lw=1.0, label=f"settled {settled * w_scale:.4g}")
    ax.set_ylabel("shaft speed (rpm)" if physical else f"Omega/omega_r {DIMENSIONLESS}")
    ax.set_title(f"{ds.attrs.get('formulation', '?')} event: {ds.attrs.get('verdict', '')}", fontsize=9)
    ax.legend(fontsize=8, loc="best")
    ax = axes[1]
    for name, colour in (("air_torque", STATOR), ("rub_torque", WING), ("unbalance_torque", ROTOR)):
        ax.plot(t, ds[name].values * q_scale, color=colour, lw=0.8, label=name.replace("_", " "))
    ax.set_ylabel("torque on the shaft (N m)" if physical else "torque on the shaft (k_r L^2)")
    ax.legend(fontsize=8, loc="best")
    ax = axes[2]
    force = ds.normal_force.values
    if force.ndim == 1:
        force = force[:, None]
        names = ["contact"]
    else:
        names = [str(s) for s in ds.station.values]
    for k, name in enumerate(names):
        ax.plot(t, force[:, k] * (ds.attrs["newtons_per_force_unit"] if physical else 1.0), lw=0.7, label=name)
    ax.set_ylabel("normal force (N)" if physical else "normal force (k_r h-units)")
    ax.set_xlabel("time (s)" if physical else "time (1/omega_r)")
    ax.legend(fontsize=8, loc="best")
    return fig


def load_envelope_figure(env: xr.Dataset, rpm_per_speed_unit: float | None = None):
    """The largest load of every support per bin of shaft speed (`rubdyn.post.loads.load_envelope`), speed in rpm if known."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 4.5), constrained_layout=True)
    scale = rpm_per_speed_unit if rpm_per_speed_unit is not None else 1.0
    speed = env.speed_bin.values * scale
    for support in env.support.values:
        ax.plot(speed, env.load_max.sel(support=support).values, lw=1.2, label=str(support))
    ax.set_xlabel("shaft speed (rpm)" if rpm_per_speed_unit is not None else f"Omega/omega_r {DIMENSIONLESS}")
    unit = env.load_max.attrs.get("units", "")
    ax.set_ylabel(f"largest support load ({unit})" if unit else "largest support load")
    ax.set_yscale("log")
    ax.set_title("support loads over the run-down: envelope per speed bin", fontsize=9)
    ax.legend(fontsize=8)
    return fig
