"""rubdyn: nonlinear rotor/stator rub dynamics of a windmilling aero-engine on a flexible wing.

The public API is imported lazily (PEP 562), so that ``rubdyn --help`` and
error messages do not pay for numba and xarray.
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("rubdyn")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

_API = {
    "Config": "params",
    "config_from_dict": "params",
    "load_config": "params",
    "ConfigError": "errors",
    "RubdynError": "errors",
    "modes": "model",
    "simulate": "response",
    "harmonic_balance": "hb",
    "continuation": "arclength",
    "sweep": "sweeps",
    "ramp": "ramps",
    "ramp_profile": "params",
    "RampProfile": "params",
    "ramp_waterfall": "waterfall",
    "ramp_envelope": "waterfall",
    "config_from_dataset": "results",
    "write_netcdf": "results",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        value = getattr(import_module(f".{_API[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'rubdyn' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
