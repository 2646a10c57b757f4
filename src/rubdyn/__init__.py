"""rubdyn: nonlinear rotor/stator rub dynamics of a windmilling aero-engine on a flexible wing."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("rubdyn")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

from .errors import ConfigError, RubdynError
from .params import Config, config_from_dict, load_config
from .model import modes
from .simulate import simulate
from .results import config_from_dataset, write_netcdf

__all__ = [
    "Config",
    "ConfigError",
    "RubdynError",
    "__version__",
    "config_from_dataset",
    "config_from_dict",
    "load_config",
    "modes",
    "simulate",
    "write_netcdf",
]
