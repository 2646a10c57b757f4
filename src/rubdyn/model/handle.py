"""The model a user holds: a validated config with its system built once (`build`, `Model`).

Every analysis (`rubdyn.simulate`, `rubdyn.sweep`, `rubdyn.harmonic_balance`,
...) takes a `Model` or a `Config`; with a `Model` it runs on the system the
model holds instead of assembling it again, and its results are the same bits
as from the config. `Model.replace` gives the model of changed config values
(a fit, a study by hand), validated as a config file is.

The entry helpers `config_of`, `config_and_system` and `as_model` turn an
analysis's ``cfg`` argument into what it needs, and refuse anything else in
one line naming the argument.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rubdyn.config.checks import check_instance
from rubdyn.config.dotted import set_dotted
from rubdyn.config.schema import Config, as_config, config_from_dict
from rubdyn.config.units import Scales, scales_of
from rubdyn.model import system as _system
from rubdyn.model.system import System

#: what an analysis's config argument may be, as its error message says
ALLOWED_INPUT = "a rubdyn Model (rubdyn.build), a Config or a dict of its keys"
#: the source that `Model.replace` names in a message about a changed value
REPLACE_SOURCE = "Model.replace"


@dataclass(frozen=True, eq=False)
class Model:
    """A validated config, its compiled system and its output scales, built once (`build`).

    ``config``: the `rubdyn.Config`; ``system``: its `rubdyn.model.system.System`
    (the linear matrices and contact data the solvers run on); ``scales``: the
    SI value of one normalised unit (`rubdyn.config.units.scales_of`;
    ``scales.physical`` is false for a normalised config). Frozen: a changed model is a new one
    (`replace`). Two models compare by identity (the system holds arrays).
    """

    config: Config
    system: System
    scales: Scales

    def replace(self, **changes: Any) -> Model:
        """The model of this config with values changed, validated as a config file is.

        Keys are dotted paths, ``model.replace(**{"contact.friction": 0.2})``,
        or sections given as nested dicts, ``model.replace(contact={"friction": 0.2})``
        (merged into the section: the values not named stay). A named table of a
        general config (``contact.fan_tip.clearance``) must exist. A bad value is
        the `rubdyn.ConfigError` a config file with it would give, naming the key.
        This model is unchanged.
        """
        data = self.config.to_dict()
        for dotted, value in _flattened(changes):
            set_dotted(data, dotted, value)
        return build(config_from_dict(data, REPLACE_SOURCE))

    def system_at(self, speeds: float | np.ndarray | None = None) -> System:
        """The system an analysis at ``speeds`` runs on: the held one, unless its linear part depends on the speed.

        A ROSS rotor's bearings and gyroscopics are tabulated at exactly the
        run's speeds (`rubdyn.model.system.system_for`), as for a config; every
        other model's system is the same at every speed and is not rebuilt.
        """
        if speeds is None or not _system.speed_dependent(self.config):
            return self.system
        return _system.system_for(self.config, speeds)


def _flattened(changes: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    """``(dotted key, value)`` of every leaf of ``changes``: a nested dict is a section whose keys are set one by one."""
    for key, value in changes.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            yield from _flattened(value, f"{dotted}.")
        else:
            yield dotted, value


def build(cfg: Config | dict[str, Any]) -> Model:
    """The `Model` of a config (or of a dict of its keys): validated, its system assembled and compiled once."""
    cfg = config_of(cfg)
    return Model(config=cfg, system=_system.build(cfg), scales=scales_of(cfg))


def config_of(value: object, what: str = "cfg") -> Config:
    """The config of an analysis's ``value``: a Model's, a Config, a dict validated; else a ConfigError naming ``what``."""
    if isinstance(value, Model):
        return value.config
    check_instance(value, (Config, dict), what, ALLOWED_INPUT)
    return as_config(value, what)


def config_and_system(
    value: object, speeds: float | np.ndarray | None = None, *, system: System | None = None, what: str = "cfg"
) -> tuple[Config, System]:
    """The config of ``value`` (`config_of`) and the system an analysis at ``speeds`` runs on.

    ``system`` given: that one (an analysis's own ``system=`` argument). A
    Model: its held system (`Model.system_at`). A config: its system built,
    at ``speeds`` for a ROSS rotor (`rubdyn.model.system.system_for`), as the
    analyses always built it.
    """
    cfg = config_of(value, what)
    if system is not None:
        return cfg, system
    if isinstance(value, Model):
        return cfg, value.system_at(speeds)
    return cfg, _system.build(cfg) if speeds is None else _system.system_for(cfg, speeds)


def as_model(value: object, what: str = "cfg") -> Model:
    """``value`` as a Model: a Model as it is, a Config (or a dict of its keys) built (`build`)."""
    return value if isinstance(value, Model) else build(config_of(value, what))
