"""Result datasets: schema, units, provenance attributes, atomic NetCDF writing.

Every result is an `xarray.Dataset` whose attributes hold the full config
(TOML text), the package and library versions and the solver settings, so a
file reproduces itself: ``rubdyn.config_from_dataset(ds)`` gives the config back.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

from rubdyn import __version__
from rubdyn.config.schema import Config, config_from_dict, parse_toml
from rubdyn.errors import RubdynError

LENGTH_UNITS = "h-units (normalised length, the unit of the clearance h)"
TIME_UNITS = "1/omega_r"
VELOCITY_UNITS = "h-units * omega_r"


def provenance(cfg: Config) -> dict[str, str | int | float]:
    """Attributes that make a result file reproduce itself."""
    import numba
    import scipy

    attrs: dict[str, str | int | float] = {
        "title": "rubdyn result",
        "rubdyn_version": __version__,
        "formulation": cfg.formulation,
        "config_toml": cfg.to_toml(),
        "solver_method": cfg.solver.method,
        "solver_rtol": cfg.solver.rtol,
        "solver_atol": cfg.solver.atol,
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "python_version": platform.python_version(),
        "numpy_version": np.__version__,
        "scipy_version": scipy.__version__,
        "numba_version": numba.__version__,
        "xarray_version": xr.__version__,
        "conventions": "lengths in clearance units, time in 1/omega_r, speed as Omega/omega_r (docs/theory.md §1)",
    }
    attrs["model_options"] = "; ".join(cfg.options()) or "none (the paper's model)"
    if cfg.dimensional is not None:
        attrs["omega_r_rad_per_s"] = cfg.dimensional.omega_r
        attrs["length_unit"] = "mm"
    return attrs


def config_from_dataset(ds: xr.Dataset) -> Config:
    """The config a result was computed with (from its ``config_toml`` attribute)."""
    text = ds.attrs.get("config_toml")
    if text is None:
        raise RubdynError("this dataset has no 'config_toml' attribute: not a rubdyn result")
    if not isinstance(text, str):
        raise RubdynError(f"the 'config_toml' attribute is a {type(text).__name__}, not TOML text")
    return config_from_dict(parse_toml(text, "config_toml attribute"), "config_toml attribute")


def _netcdf_safe(attrs: dict) -> dict:
    safe = {}
    for key, value in attrs.items():
        if value is None:
            continue
        if isinstance(value, (bool, np.bool_)):
            value = int(value)
        safe[key] = value
    return safe


def netcdf_ready(ds: xr.Dataset) -> xr.Dataset:
    """A copy whose attributes and object variables NetCDF can store (booleans as 0/1, no None)."""
    out = ds.copy()
    out.attrs = _netcdf_safe(ds.attrs)
    for name in out.variables:
        out[name].attrs = _netcdf_safe(out[name].attrs)
        if out[name].dtype == object:
            out[name] = out[name].astype(str)
    return out


def write_netcdf(ds: xr.Dataset, path: str | Path, groups: dict[str, xr.Dataset] | None = None) -> Path:
    """Write ``ds`` (and optional NetCDF ``groups``) with h5netcdf atomically: a temporary file, then a rename."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    try:
        netcdf_ready(ds).to_netcdf(tmp, engine="h5netcdf")
        for name, group in (groups or {}).items():
            netcdf_ready(group).to_netcdf(tmp, engine="h5netcdf", mode="a", group=name)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target
