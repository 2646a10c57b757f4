"""rubdyn: nonlinear rotor/stator rub dynamics of a windmilling aero-engine on a flexible wing.

The public API is imported lazily (PEP 562), so that ``rubdyn --help`` and
error messages do not pay for numba and xarray; so is ``__version__`` (reading
the installed metadata costs some 30 ms). The first use of the API also
registers the ``ds.rubdyn`` accessor (`rubdyn.accessor`).
"""

from importlib import import_module

from rubdyn import _compat

#: the version of a source tree that is not installed
UNKNOWN_VERSION = "0.0.0+unknown"

_API = {
    "Config": "config.schema",
    "config_from_dict": "config.schema",
    "load_config": "config.schema",
    "ConfigError": "errors",
    "RubdynError": "errors",
    "build": "model.handle",
    "Model": "model.handle",
    "modes": "model.modal",
    "simulate": "analysis.simulate",
    "simulate_batch": "analysis.simulate",
    "harmonic_balance": "hb.problem",
    "continuation": "hb.continuation",
    "sweep": "analysis.sweep",
    "ramp": "analysis.ramp",
    "event": "analysis.event",
    "run_study": "analysis.study",
    "load_study": "analysis.study",
    "ramp_profile": "config.schema",
    "RampProfile": "config.schema",
    "ramp_waterfall": "post.waterfall",
    "ramp_envelope": "post.waterfall",
    "config_from_dataset": "io",
    "write_netcdf": "io",
    "mount_loads": "post.loads",
    "load_envelope": "post.loads",
    "load_spectrum": "post.loads",
    "fatigue": "post.fatigue",
}

__all__ = ["__version__", *_API]

_compat.install()


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("rubdyn")
    except PackageNotFoundError:  # running from a source tree without installation
        return UNKNOWN_VERSION


def __getattr__(name: str):
    if name == "__version__":
        value = globals()["__version__"] = _version()
        return value
    if name in _API:
        import_module(f"{__name__}.accessor")  # ds.rubdyn on every result (it imports xarray, as the API does)
        value = getattr(import_module(f".{_API[name]}", __name__), name)
        globals()[name] = value
        return value
    if f"{__name__}.{name}" in _compat.MOVED:
        return import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'rubdyn' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
