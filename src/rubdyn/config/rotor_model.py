"""The ``[rotor_model]`` table: a ROSS finite-element rotor in a general config (docs/theory.md §15).

::

    formulation = "general"
    [system]
    units = "SI"
    [rotor_model]
    ross = "fan_rotor.toml"       # a rotor as ROSS saves it (Rotor.save), relative to the config file
    top_speed = 5200              # rpm: the top speed of interest
    reduction = "auto"            # "auto": error-controlled; "cutoff": modes up to `cutoff`; "none": full model
    tolerance = 1e-3              # "auto": the largest relative error of the linear response it accepts
    cutoff = 400                  # Hz: fixed-interface modes kept up to here at least (default 5 x top_speed)
    bearings_to = { "fan_bearing" = "casing" }   # a bearing acts between its node and a static node

ROSS node ``k`` is named ``shaft_<k>`` (`rubdyn.model.ross.node_name`):
contact stations (``rotor = "shaft_3"``) and unbalances (``node = "shaft_0"``)
name them like any rotor node. Bearings not in ``bearings_to`` act between
their node and the ground, as in ROSS. The ROSS package is imported only when
a config has this table.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, PrivateAttr

from rubdyn.config.base import Positive, _Section
from rubdyn.config.constants import RAD_PER_REV, SECONDS_PER_MINUTE
from rubdyn.config.limits import FREQUENCY_MAX, FREQUENCY_MIN, check_within
from rubdyn.errors import shown

#: the default cutoff: this many times the top shaft frequency (rpm / 60 in Hz). The rub excites the
#: rotor at the shaft frequency, its low multiples and the rotor's own modes near them; five times the
#: top speed keeps the modes up to the fifth engine order
CUTOFF_PER_TOP_SPEED = 5.0
#: the largest number of fixed-interface modes a reduction keeps
MAX_MODES = 200
#: the default tolerance of ``reduction = "auto"``: the relative error of the linear response it accepts
DEFAULT_TOLERANCE = 1e-3
#: the default size limit of an "auto" reduction (interface DOFs plus modes)
DEFAULT_MAX_SIZE = 200

Name = Annotated[str, Field(min_length=1, max_length=64)]


class RotorModel(_Section):
    """A ROSS rotor in a general config: its file, the top speed (rpm), the reduction, the casing bearings.

    ``reduction = "auto"`` (the default without a ``cutoff``) picks the
    retained modes and interface DOFs so that the linear response is within
    ``tolerance`` of the full model's (`rubdyn.model.ross.select_reduction`),
    with at most ``max_size`` coordinates and at least the modes below a
    given ``cutoff``; ``"cutoff"`` (the default with a ``cutoff``, as before)
    keeps the fixed-interface modes up to ``cutoff`` Hz on an x, y
    interface; ``"none"`` keeps every lateral DOF.
    """

    ross: Annotated[str, Field(min_length=1, max_length=4096)]
    top_speed: Annotated[float, Field(gt=0.0, le=1e6)]
    reduction: Literal["auto", "cutoff", "none"] | None = None
    tolerance: Annotated[float, Field(gt=0.0, lt=1.0)] = DEFAULT_TOLERANCE
    max_size: Annotated[int, Field(ge=1, le=10_000)] = DEFAULT_MAX_SIZE
    cutoff: Positive | None = None
    bearings_to: dict[Name, Name] = {}
    #: the folder of the config file that named ``ross`` (set by `rubdyn.load_config`; None for a config built
    #: in Python), so a result can record the rotor file relative to its config, as the user wrote it
    _config_dir: str | None = PrivateAttr(default=None)

    @property
    def file_as_written(self) -> str:
        """The rotor file relative to its config's folder where that is known, else its name."""
        import os

        if self._config_dir is None:
            return Path(self.ross).name
        return os.path.relpath(Path(self.ross).resolve(), self._config_dir)

    @property
    def method(self) -> str:
        """``reduction`` as given; if not given, ``"cutoff"`` when a ``cutoff`` is, else ``"auto"``."""
        if self.reduction is not None:
            return self.reduction
        return "cutoff" if self.cutoff is not None else "auto"

    @property
    def cutoff_hz(self) -> float:
        """The cutoff frequency (Hz): ``cutoff``, or `CUTOFF_PER_TOP_SPEED` times the top shaft frequency."""
        if self.cutoff is not None:
            return self.cutoff
        return CUTOFF_PER_TOP_SPEED * self.top_speed / SECONDS_PER_MINUTE


def resolve_paths(data: dict[str, Any], config_path: str | Path | None) -> dict[str, Any]:
    """``data`` with a relative ``rotor_model.ross`` made relative to the config file's folder."""
    table = data.get("rotor_model")
    if config_path is None or not isinstance(table, dict) or not isinstance(table.get("ross"), str):
        return data
    p = Path(table["ross"])
    if p.is_absolute():
        return data
    return {**data, "rotor_model": {**table, "ross": str(Path(config_path).parent / p)}}


def _msg(where: str, text: str) -> ValueError:
    return ValueError(f"{where}: {text}")


def shaft_nodes(cfg: Any) -> list[str]:
    """The names of the ROSS nodes of a config's rotor model (empty without ``[rotor_model]``)."""
    if getattr(cfg, "rotor_model", None) is None:
        return []
    from rubdyn.config.ross_file import node_name

    return [node_name(n) for n in _read(cfg).nodes]


def _read(cfg: Any):
    from rubdyn.config.ross_file import read_rotor

    try:
        return read_rotor(cfg.rotor_model.ross)
    except ValueError as exc:
        raise ValueError(str(exc)) from None


def check_rotor_model(cfg: Any) -> None:
    """Check ``[rotor_model]`` against the ROSS rotor and the config's tables (one line per error).

    ``bearings_to`` names ROSS bearings to the ground and static nodes of the
    config; forces and springs do not act on shaft nodes (they reach the
    rotor through its bearings). Whether the cutoff keeps a mode is checked
    where the rotor is reduced (`rubdyn.model.ross.reduced_block`).
    """
    model = cfg.rotor_model
    if cfg.system is None or cfg.system.units != "SI":
        raise _msg("rotor_model", 'a ROSS rotor is in SI units: give [system] units = "SI"')
    fe = _read(cfg)
    nodes = cfg.node or {}
    tags = [b.tag for b in fe.bearings]
    for tag, static in model.bearings_to.items():
        if tag not in tags:
            raise _msg(
                "rotor_model.bearings_to",
                f"unknown bearing {shown(tag)} (the ROSS rotor's bearings: {', '.join(tags) or 'none'})",
            )
        if static not in nodes or nodes[static].part != "static":
            raise _msg(f"rotor_model.bearings_to.{tag}", f"{shown(static)} must be a static node of the config")
        b = fe.bearing_by_tag(tag)
        if b.linked is not None:
            raise _msg(
                f"rotor_model.bearings_to.{tag}",
                f"the bearing links ROSS nodes {b.node} and {b.linked}; only a bearing to the ground can be moved "
                "onto a static node",
            )
        if list(b.rows) != [0, 1]:
            raise _msg(
                f"rotor_model.bearings_to.{tag}",
                "the bearing has rotational coefficients; only an x, y bearing can be moved onto a static node",
            )
    names = set(shaft_nodes(cfg))
    for name, spring in (cfg.spring or {}).items():
        for end in spring.nodes:
            if end in names:
                raise _msg(
                    f"spring.{name}.nodes",
                    f"{shown(end)} is a node of the ROSS rotor: connect it through its bearings "
                    "(rotor_model.bearings_to)",
                )
    if cfg.loads is not None:
        for node in cfg.loads.forces:
            if node in names:
                raise _msg("loads.forces", f"{shown(node)} is a node of the ROSS rotor; forces act on config nodes")


def check_rotor_model_bounds(model: RotorModel, omega_ref: float) -> None:
    """The top speed and the cutoff within the frequency bounds relative to ``omega_ref`` (rad/s), one line each.

    The default cutoff (`CUTOFF_PER_TOP_SPEED` times the top speed) is not
    checked: a top speed in bounds gives one the reduction can keep modes at.
    """
    quantity = f"a ratio to the reference frequency ({omega_ref:g} rad/s)"
    top = model.top_speed * RAD_PER_REV / SECONDS_PER_MINUTE / omega_ref
    check_within("rotor_model.top_speed", model.top_speed, top, FREQUENCY_MIN, FREQUENCY_MAX, quantity, "rpm")
    if model.cutoff is not None:
        cutoff = model.cutoff * RAD_PER_REV / omega_ref
        check_within("rotor_model.cutoff", model.cutoff, cutoff, FREQUENCY_MIN, FREQUENCY_MAX, quantity, "Hz")


def rotor_mass_stiffness(cfg: Any) -> tuple[float, float]:
    """The ROSS rotor's total mass (kg) and its bearings' summed ``k_yy`` at rest (N/m): its share of the references.

    The mass is ``e^T M e`` for a rigid translation ``e`` in x (the mass the
    elements carry); the stiffness that of every bearing, on the ground or a
    casing node, as a point rotor's springs count (`rubdyn.config.system.Units`). Both are computed
    once per rotor file (`FERotor.mass_and_rest_stiffness`): the references are read many times a run.
    """
    return _read(cfg).mass_and_rest_stiffness


def rotor_model_option(cfg: Any) -> str:
    """The ROSS rotor as a short phrase for `Config.options`: file, nodes, bearings, how it is reduced."""
    fe = _read(cfg)
    model = cfg.rotor_model
    reduced = {
        "auto": f"reduced to a tolerance of {model.tolerance:g}",
        "cutoff": f"reduced with modes up to {model.cutoff_hz:g} Hz",
        "none": "unreduced",
    }[model.method]
    return (
        f"ROSS rotor {Path(model.ross).name}: {len(fe.nodes)} nodes, {len(fe.bearings)} bearings "
        f"({len(model.bearings_to)} on casing nodes), {reduced}"
    )
