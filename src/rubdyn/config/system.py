"""The input of a general system (``formulation = "general"``, docs/theory.md §14).

A general config names its parts in TOML tables whose keys are the names:

- ``[node.NAME]``: a ``rotor`` node (spins; carries unbalances and is the rotor
  side of a station), a ``static`` node (a casing, a stator ring), or a
  ``mount``, a massless point of the wing that moves with the wing modes;
- ``[spring.NAME]``: a spring and damper per axis between two nodes, or a node
  and the ground;
- ``[mode.NAME]``: a wing mode (frequency, damping ratio, modal mass and the
  displacement of each mount per unit modal coordinate);
- ``[contact.NAME]``: a contact station between a rotor node and a static node
  (every key of the built-in ``[contact]`` plus the two offsets);
- ``[unbalance.NAME]``: an unbalance on a rotor node;
- ``[loads]``: gravity times a load factor on every mass, and constant forces;
- ``[system]``: the units of the input (normalised by default, or SI with a
  reference mass and stiffness).

The models here check each table alone; `check_general` checks the tables
against each other (names, parts, static equilibrium) and every value against
its physical bounds relative to the references (`check_bounds`), in one line
per error.
Nothing here assembles the equations (that is `rubdyn.model.assembly`),
except the stiffness matrix the static-equilibrium check needs.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, Field, model_validator

from rubdyn.config.base import (
    RATIO_MAX,
    RATIO_MIN,
    Complex2,
    DampingFactors,
    NonNegative,
    Positive,
    _pair,
    _Section,
    contact_law_options,
)
from rubdyn.config.constants import MM_PER_M, RAD_PER_REV
from rubdyn.config.limits import (
    ACCELERATION_MAX,
    DAMPING_MAX,
    DAMPING_RATIO_MAX,
    FORCE_MAX,
    FREQUENCY_MAX,
    FREQUENCY_MIN,
    FRICTION_MAX,
    LENGTH_MAX,
    LENGTH_MIN,
    LOAD_FACTOR_MAX,
    MASS_MAX_KG,
    MASS_MIN_KG,
    PARTICIPATION_MAX,
    STIFFNESS_MAX,
    STIFFNESS_MIN,
    check_within,
)
from rubdyn.errors import shown

GROUND = "ground"
PARTS = ("rotor", "static", "mount")
#: the parts whose nodes carry degrees of freedom (and so need a mass)
MASSIVE_PARTS = ("rotor", "static")
#: the tables of a general config (and the built-in sections it must not have)
GENERAL_TABLES = ("node", "spring", "mode", "unbalance", "loads", "system", "rotor_model")
#: the tables of a general config whose keys are names (``[contact.NAME]`` ...)
NAMED_TABLES = ("node", "spring", "mode", "contact", "unbalance")
BUILTIN_SECTIONS = {
    "rotor": 'give rotor nodes as [node.NAME] with part = "rotor", their bearings as [spring.NAME] '
    "and unbalances as [unbalance.NAME]",
    "stator": 'give static nodes as [node.NAME] with part = "static" and their supports as [spring.NAME]',
    "wing": 'give the wing as [mode.NAME] tables and its attachment points as [node.NAME] with part = "mount"',
    "dimensional": 'give [system] units = "SI" and the values in SI units in the tables themselves',
}
#: relative size (to the largest stiffness) below which an eigenvalue of K counts as zero: a few
#: hundred times the rounding of the eigenvalues (n eps |K|), far below any physical stiffness ratio
SINGULAR_RTOL = 1e-13
#: SI input: lengths are in mm, so a length in metres is this many normalised length units

Pair = Annotated[tuple[float, float], BeforeValidator(_pair)]
Name = Annotated[str, Field(min_length=1, max_length=64)]


def _names(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(value)
    return value


class Node(_Section):
    """A named point: ``part`` is ``rotor``, ``static`` or ``mount``; ``mass`` (> 0 unless a mount)."""

    part: Literal["rotor", "static", "mount"]
    mass: NonNegative | None = None


class Spring(_Section):
    """A spring and a viscous damper per axis ``[x, y]`` between ``nodes`` (one node: to the ground)."""

    nodes: Annotated[tuple[Name] | tuple[Name, Name], BeforeValidator(_names)]
    stiffness: DampingFactors
    damping: DampingFactors = (0.0, 0.0)

    @property
    def ends(self) -> tuple[str, str]:
        """The two ends, the ground for a one-node spring."""
        return (self.nodes[0], self.nodes[1] if len(self.nodes) == 2 else GROUND)


class Mode(_Section):
    """A wing mode: natural ``frequency``, ``damping_ratio``, modal ``mass``, mount ``participation`` ``[x, y]``.

    The mode adds ``mass`` to the mass matrix, ``mass omega^2`` to the
    stiffness and ``2 zeta omega mass`` to the damping of its modal coordinate.
    """

    frequency: Positive
    damping_ratio: NonNegative = 0.0
    mass: Positive
    participation: dict[Name, Complex2] = {}


class Unbalance(_Section):
    """An unbalance ``eps = amount e^{i phase}`` (phase in degrees) on a rotor ``node``.

    ``amount`` is ``m_u e / m_ref`` (mm in SI); an SI config may give instead
    ``mass_eccentricity``, ``m_u e`` in kg m as ROSS and balancing write it
    (`unbalance_amount` turns it into ``amount``). Exactly one of the two.
    """

    node: Name
    amount: NonNegative | None = None
    mass_eccentricity: NonNegative | None = None
    phase: Annotated[float, Field(ge=-360.0, le=360.0)] = 0.0

    @property
    def eps(self) -> complex:
        phase = math.radians(self.phase)
        return complex(self.amount * math.cos(phase), self.amount * math.sin(phase))


def unbalance_amount(cfg: Any, unbalance: Unbalance) -> float:
    """An unbalance's ``amount`` in the config's length unit: as given, or ``mass_eccentricity / m_ref`` in mm (SI)."""
    if unbalance.amount is not None:
        return unbalance.amount
    m_ref, _ = reference_scales(cfg)
    return unbalance.mass_eccentricity / m_ref * MM_PER_M


class Loads(_Section):
    """Static loads: ``load_factor * gravity`` on every mass along ``-y``, plus constant ``forces`` ``[x, y]``."""

    gravity: float = 0.0
    load_factor: float = 1.0
    forces: dict[Name, Complex2] = {}


class Units(_Section):
    """The units of a general config's values (``[system]``).

    ``units = "normalised"`` (default): the values are the normalised set
    (docs/theory.md §1). ``units = "SI"``: masses in kg, stiffnesses in N/m,
    damping coefficients in N s/m, lengths (clearances, offsets, unbalances,
    radii) in mm, mode frequencies in Hz, gravity in m/s^2, forces in N. They
    are normalised by a reference mass and stiffness: ``reference_mass``
    and ``reference_stiffness`` if given, else the total mass of the rotor
    nodes and the sum of the y stiffnesses of the springs attached to them
    (other rotor nodes excepted); ``omega_ref = sqrt(k_ref/m_ref)``.
    """

    units: Literal["normalised", "SI"] = "normalised"
    reference_mass: Annotated[float, Field(ge=MASS_MIN_KG, le=MASS_MAX_KG)] | None = None
    reference_stiffness: Annotated[float, Field(ge=STIFFNESS_MIN, le=STIFFNESS_MAX)] | None = None

    @model_validator(mode="after")
    def _si_only(self) -> Units:
        if self.units != "SI":
            for key in ("reference_mass", "reference_stiffness"):
                if getattr(self, key) is not None:
                    raise ValueError(f'system.{key} applies to units = "SI" only (the input is normalised)')
        return self


def _msg(where: str, text: str) -> ValueError:
    return ValueError(f"{where}: {text}")


def check_general(cfg: Any) -> None:
    """Check the tables of a general config against each other; raise a one-line ValueError naming the input."""
    nodes: dict[str, Node] = cfg.node or {}
    # a ROSS rotor alone is a structure: its Campbell diagram and modes need no casing and no station
    rotor_alone = getattr(cfg, "rotor_model", None) is not None
    if not nodes and not rotor_alone:
        raise ValueError("a general config needs [node.NAME] tables (rotor, static and mount nodes)")
    if GROUND in nodes:
        raise _msg(f"node.{GROUND}", f"'{GROUND}' is the fixed ground a spring may end on; give the node another name")
    for name, node in nodes.items():
        if node.part in MASSIVE_PARTS and not (node.mass or 0.0) > 0.0:
            raise _msg(
                f"node.{name}",
                f"a {node.part} node needs a mass > 0, got {shown(node.mass) if node.mass is not None else 'none'}",
            )
        if node.part == "mount" and node.mass is not None:
            raise _msg(
                f"node.{name}.mass",
                "a mount is a massless point of the wing (it moves with the wing modes); give the wing's mass "
                "as the modal masses of [mode.NAME]",
            )

    def known(where: str, name: str, parts: tuple[str, ...] = PARTS, ground: bool = False) -> None:
        if ground and name == GROUND:
            return
        if name not in nodes:
            raise _msg(where, f"unknown node {shown(name)} (nodes: {', '.join(nodes)})")
        if nodes[name].part not in parts:
            raise _msg(
                where, f"node {shown(name)} is a {nodes[name].part} node; it must be a {' or '.join(parts)} node"
            )

    for name, spring in (cfg.spring or {}).items():
        for end in spring.nodes:
            known(f"spring.{name}.nodes", end, ground=True)
        a, b = spring.ends
        if a == b or a == GROUND:
            raise _msg(
                f"spring.{name}.nodes",
                f"{shown(list(spring.nodes))}: a spring joins two different nodes, or one node and the ground",
            )
    moved: set[str] = set()
    dofs = {f"{n}_{axis}" for n, node in nodes.items() if node.part in MASSIVE_PARTS for axis in "xy"}
    for name, mode in (cfg.mode or {}).items():
        if name in dofs:
            raise _msg(f"mode.{name}", f"the name {shown(name)} is that of a node's displacement; rename the mode")
        for node, phi in mode.participation.items():
            known(f"mode.{name}.participation", node, parts=("mount",))
            if phi != (0.0, 0.0):
                moved.add(node)
    for name, node in nodes.items():
        if node.part == "mount" and name not in moved:
            raise _msg(
                f"node.{name}",
                "no mode moves this mount, so it would be the ground: give it a participation in a [mode.NAME] "
                "or attach its springs to the ground",
            )
    if getattr(cfg, "rotor_model", None) is not None:
        from rubdyn.config.rotor_model import shaft_nodes

        # stations and unbalances may name ROSS nodes (docs/theory.md §15)
        nodes = {**nodes, **{name: Node(part="rotor") for name in shaft_nodes(cfg)}}
    stations = cfg.stations
    if not stations and not rotor_alone:
        raise ValueError(
            "a general config needs at least one contact station [contact.NAME] (rotor, static, clearance, ...)"
        )
    for name, st in stations.items():
        known(f"contact.{name}.rotor", st.rotor, parts=("rotor",))
        known(f"contact.{name}.static", st.static, parts=("static",))
        _check_station_stiffness(cfg, name, st)
        _check_station_law(name, st)
    for name, unb in (cfg.unbalance or {}).items():
        known(f"unbalance.{name}.node", unb.node, parts=("rotor",))
        if (unb.amount is None) == (unb.mass_eccentricity is None):
            raise _msg(
                f"unbalance.{name}",
                "give exactly one of amount (m_u e / m_ref, mm) and mass_eccentricity (m_u e, kg m)",
            )
        if unb.mass_eccentricity is not None and (cfg.system is None or cfg.system.units != "SI"):
            raise _msg(f"unbalance.{name}.mass_eccentricity", 'kg m needs [system] units = "SI"; give amount')
    if cfg.loads is not None:
        for node in cfg.loads.forces:
            known("loads.forces", node)
    check_bounds(cfg)
    if getattr(cfg, "rotor_model", None) is not None:
        from rubdyn.config.rotor_model import check_rotor_model

        check_rotor_model(cfg)
        return
    _check_equilibrium(cfg, nodes)


def _each(
    where: str,
    pair: tuple[float, ...],
    factor: float,
    low: float,
    high: float,
    quantity: str,
    unit: str,
    zero: bool = False,
) -> None:
    """`check_within` on every element of a pair ``[x, y]``, the message showing the whole pair."""
    for v in pair:
        check_within(where, list(pair), v * factor, low, high, quantity, unit, zero)


def check_bounds(cfg: Any) -> None:
    """Every physical value of a general config within its bounds relative to the references (`rubdyn.config.limits`).

    Masses and stiffnesses are ratios to ``m_ref`` and ``k_ref`` (1 in
    normalised input), frequencies to ``omega_ref``, damping coefficients to
    ``m_ref omega_ref``, lengths in the length unit (h-units, mm in SI),
    forces in ``k_ref`` times it. SI values are first checked in their own
    units, so a huge mass is named before it becomes the reference. One
    ValueError line naming the key and its range.
    """
    nodes: dict[str, Node] = cfg.node or {}
    modes: dict[str, Mode] = cfg.mode or {}
    si = cfg.system is not None and cfg.system.units == "SI"
    if si:
        for name, node in nodes.items():
            if node.mass is not None:
                check_within(f"node.{name}.mass", node.mass, node.mass, MASS_MIN_KG, MASS_MAX_KG, "a mass in kg")
        for name, mode in modes.items():
            check_within(f"mode.{name}.mass", mode.mass, mode.mass, MASS_MIN_KG, MASS_MAX_KG, "a mass in kg")
        for name, spring in (cfg.spring or {}).items():
            _each(
                f"spring.{name}.stiffness",
                spring.stiffness,
                1.0,
                STIFFNESS_MIN,
                STIFFNESS_MAX,
                "a stiffness in N/m",
                "",
                True,
            )
        m_ref, k_ref = reference_scales(cfg)
        check_within("system: the reference mass", m_ref, m_ref, MASS_MIN_KG, MASS_MAX_KG, "a mass in kg")
        check_within(
            "system: the reference stiffness", k_ref, k_ref, STIFFNESS_MIN, STIFFNESS_MAX, "a stiffness in N/m"
        )
    f = reference_factors(cfg)
    ref = {
        "mass": f" ({f['reference_mass']:g} kg)" if si else "",
        "stiffness": f" ({f['reference_stiffness']:g} N/m)" if si else "",
        "frequency": f" ({f['omega_ref']:g} rad/s)" if si else "",
    }
    unit = {
        "mass": "kg" if si else "",
        "stiffness": "N/m" if si else "",
        "damping": "N s/m" if si else "",
        "frequency": "Hz" if si else "",
        "length": "mm" if si else "",
        "force": "N" if si else "",
        "acceleration": "m/s^2" if si else "",
    }
    mass_ratio = f"a ratio to the reference mass{ref['mass']}"
    length = "a length in mm" if si else "a length in h-units"
    for name, node in nodes.items():
        if node.mass is not None:
            check_within(
                f"node.{name}.mass", node.mass, node.mass * f["mass"], RATIO_MIN, RATIO_MAX, mass_ratio, unit["mass"]
            )
    for name, spring in (cfg.spring or {}).items():
        _each(
            f"spring.{name}.stiffness",
            spring.stiffness,
            f["stiffness"],
            RATIO_MIN,
            RATIO_MAX,
            f"a ratio to the reference stiffness{ref['stiffness']}",
            unit["stiffness"],
            zero=True,
        )
        _each(
            f"spring.{name}.damping",
            spring.damping,
            f["damping"],
            0.0,
            DAMPING_MAX,
            "a damping coefficient in m_ref omega_ref",
            unit["damping"],
        )
    for name, mode in modes.items():
        where = f"mode.{name}"
        omega = mode.frequency * f["frequency"]
        check_within(
            f"{where}.frequency",
            mode.frequency,
            omega,
            FREQUENCY_MIN,
            FREQUENCY_MAX,
            f"a ratio to the reference frequency{ref['frequency']}",
            unit["frequency"],
        )
        mass = mode.mass * f["mass"]
        check_within(f"{where}.mass", mode.mass, mass, RATIO_MIN, RATIO_MAX, mass_ratio, unit["mass"])
        stiffness = mass * omega * omega
        if not RATIO_MIN <= stiffness <= RATIO_MAX:
            raise _msg(
                where,
                f"its modal stiffness mass x omega^2 = {stiffness:.6g} (to the reference stiffness) must be within "
                f"[{RATIO_MIN:g}, {RATIO_MAX:g}]: a lighter or heavier modal mass, or another frequency",
            )
        check_within(
            f"{where}.damping_ratio", mode.damping_ratio, mode.damping_ratio, 0.0, DAMPING_RATIO_MAX, "a damping ratio"
        )
        for node, phi in mode.participation.items():
            _each(
                f"{where}.participation.{node}",
                phi,
                1.0,
                -PARTICIPATION_MAX,
                PARTICIPATION_MAX,
                "a displacement per unit modal coordinate",
                "",
            )
    for name, st in cfg.stations.items():
        where = f"contact.{name}"
        for key in ("clearance", "radius"):
            value = getattr(st, key)
            check_within(f"{where}.{key}", value, value * f["length"], LENGTH_MIN, LENGTH_MAX, length)
        for key in ("rotor_offset", "static_offset"):
            _each(f"{where}.{key}", getattr(st, key), f["length"], -LENGTH_MAX, LENGTH_MAX, length, "")
        check_within(
            f"{where}.damping",
            st.damping,
            st.damping * f["damping"],
            0.0,
            DAMPING_MAX,
            "a damping coefficient in m_ref omega_ref",
            unit["damping"],
        )
        check_within(f"{where}.friction", st.friction, st.friction, 0.0, FRICTION_MAX, "a friction coefficient")
    for name, unb in (cfg.unbalance or {}).items():
        key, given = ("amount", unb.amount) if unb.amount is not None else ("mass_eccentricity", unb.mass_eccentricity)
        amount = unbalance_amount(cfg, unb)  # m_u e / m_ref in the length unit, whichever form was given
        check_within(f"unbalance.{name}.{key}", given, amount * f["length"], 0.0, LENGTH_MAX, length)
    if si and getattr(cfg, "rotor_model", None) is not None:
        from rubdyn.config.rotor_model import check_rotor_model_bounds

        check_rotor_model_bounds(cfg.rotor_model, f["omega_ref"])
    loads = cfg.loads
    if loads is not None:
        check_within(
            "loads.gravity",
            loads.gravity,
            loads.gravity * f["acceleration"],
            -ACCELERATION_MAX,
            ACCELERATION_MAX,
            "an acceleration in length units x omega_ref^2",
            unit["acceleration"],
        )
        check_within(
            "loads.load_factor", loads.load_factor, loads.load_factor, -LOAD_FACTOR_MAX, LOAD_FACTOR_MAX, "a factor"
        )
        for node, force in loads.forces.items():
            _each(
                f"loads.forces.{node}",
                force,
                f["force"],
                -FORCE_MAX,
                FORCE_MAX,
                "a force in k_ref x length units",
                unit["force"],
            )


#: the keys of the rub law (`rubdyn.config.schema.Contact`) that a ``law = "deadband"`` station does not take
DEADBAND_FOREIGN_KEYS = ("friction", "exponent", "damping_law", "friction_law", "radius", "slip_regularisation")


def _check_station_law(name: str, station: Any) -> None:
    """A station takes only its law's keys: a deadband (docs/theory.md §4.6) has no friction, exponent or radius."""
    if getattr(station, "law", "rub") != "deadband":
        return
    extra = [key for key in DEADBAND_FOREIGN_KEYS if key in station.model_fields_set]
    if extra:
        raise _msg(
            f"contact.{name}.{extra[0]}",
            'not a key of law = "deadband", which takes clearance, stiffness_ratio (or stiffness) and damping >= 0',
        )


def _check_station_stiffness(cfg: Any, name: str, station: Any) -> None:
    """``stiffness`` (SI, N/m^exponent) or ``stiffness_ratio``, not both; the ratio it gives in the ratio bounds."""
    if station.stiffness is None:
        return
    si = cfg.system is not None and cfg.system.units == "SI"
    if not si:
        raise _msg(
            f"contact.{name}.stiffness",
            'applies to units = "SI" only; in normalised input give stiffness_ratio = k_c/k_r',
        )
    if "stiffness_ratio" in station.model_fields_set:
        raise _msg(f"contact.{name}", "give either stiffness (N/m^exponent) or stiffness_ratio, not both")
    ratio = station_stiffness(cfg, station)
    if not RATIO_MIN <= ratio <= RATIO_MAX:
        raise _msg(
            f"contact.{name}.stiffness",
            f"{shown(station.stiffness)} N/m^{station.exponent:g} gives stiffness_ratio = {shown(ratio)} "
            f"(to the reference stiffness); it must be within [{RATIO_MIN:g}, {RATIO_MAX:g}]",
        )


def station_stiffness(cfg: Any, station: Any) -> float:
    """A station's normalised contact stiffness: ``stiffness_ratio``, or from ``stiffness`` in SI input.

    ``k_c`` in N/m^e acts on a penetration in m; normalised, lengths are mm
    and forces ``k_ref`` times 1 mm, so the ratio is ``k_c/k_ref 1e-3^(e-1)``.
    """
    if station.stiffness is None:
        return station.stiffness_ratio
    m_ref, k_ref = reference_scales(cfg)
    return station.stiffness / k_ref * (1.0 / MM_PER_M) ** (station.exponent - 1.0)


def node_maps(cfg: Any) -> tuple[list[str], dict[str, np.ndarray]]:
    """The names of ``q`` and, for every node, the ``2 x n`` map from ``q`` to its ``(x, y)`` displacement.

    ``q`` is the x, y of every rotor and static node (config order), then one
    coordinate per mode; a mount's rows are its participations.
    """
    nodes: dict[str, Node] = cfg.node or {}
    modes: dict[str, Mode] = cfg.mode or {}
    names = [f"{n}_{axis}" for n, node in nodes.items() if node.part in MASSIVE_PARTS for axis in "xy"]
    names += list(modes)
    size = len(names)
    maps: dict[str, np.ndarray] = {}
    k = 0
    for name, node in nodes.items():
        T = np.zeros((2, size))
        if node.part in MASSIVE_PARTS:
            T[0, k] = T[1, k + 1] = 1.0
            k += 2
        maps[name] = T
    for r, mode in enumerate(modes.values()):
        for node, (px, py) in mode.participation.items():
            maps[node][0, k + r] = px
            maps[node][1, k + r] = py
    return names, maps


def _check_equilibrium(cfg: Any, nodes: dict[str, Node]) -> None:
    """A structure without static equilibrium (a singular K) is an error naming the node it leaves free."""
    names, maps = node_maps(cfg)
    factors = reference_factors(cfg)
    K = np.zeros((len(names), len(names)))
    for spring in (cfg.spring or {}).values():
        a, b = spring.ends
        Ta = maps[a]
        Tb = maps[b] if b != GROUND else np.zeros_like(Ta)
        for axis in range(2):
            d = Ta[axis] - Tb[axis]
            at = np.flatnonzero(d)  # the DOFs the spring moves: the other products are zeros
            K[np.ix_(at, at)] += spring.stiffness[axis] * np.outer(d[at], d[at])
    first_mode = len(names) - len(cfg.mode or {})
    for r, mode in enumerate((cfg.mode or {}).values()):
        omega = mode.frequency * factors["frequency"]
        K[first_mode + r, first_mode + r] += mode.mass * omega**2
    scale = float(np.max(np.abs(K))) if K.size else 0.0
    bound = SINGULAR_RTOL * (scale if scale > 0.0 else 1.0)
    if not np.any(np.linalg.eigvalsh(K) <= bound):  # the eigenvalues alone, a third of the work
        return
    values, vectors = np.linalg.eigh(K)
    free = values <= bound
    v = vectors[:, int(np.argmax(free))]
    dof = int(np.argmax(np.abs(v)))
    what = names[dof]
    node = what.rpartition("_")[0] if dof < first_mode else None
    axis = what.rpartition("_")[2] if node else None
    if node is not None:
        raise _msg(
            f"node.{node}",
            f"no spring holds it in {axis} (to the ground, directly or through other nodes): the structure has no "
            "static equilibrium (its stiffness matrix is singular); add a [spring.NAME] with a stiffness > 0 in "
            f"{axis}",
        )
    raise _msg(f"mode.{what}", "the structure has no static equilibrium along this mode (singular stiffness)")


def reference_factors(cfg: Any) -> dict[str, float]:
    """Factors from the input's units to the normalised set (all 1 for normalised input).

    Keys: ``mass``, ``stiffness``, ``damping``, ``frequency`` (Hz to
    ``Omega/omega_ref`` in SI), ``length`` (mm stay mm), ``force`` and
    ``acceleration``; plus ``reference_mass``, ``reference_stiffness`` and
    ``omega_ref`` (rad/s) in SI.
    """
    units = cfg.system
    if units is None or units.units != "SI":
        return dict.fromkeys(("mass", "stiffness", "damping", "frequency", "length", "force", "acceleration"), 1.0)
    m_ref, k_ref = reference_scales(cfg)
    omega = math.sqrt(k_ref) / math.sqrt(m_ref)
    return {
        "mass": 1.0 / m_ref,
        "stiffness": 1.0 / k_ref,
        "damping": 1.0 / (math.sqrt(k_ref) * math.sqrt(m_ref)),
        "frequency": RAD_PER_REV / omega,
        "length": 1.0,
        "force": MM_PER_M / k_ref,
        "acceleration": MM_PER_M / omega**2,
        "reference_mass": m_ref,
        "reference_stiffness": k_ref,
        "omega_ref": omega,
    }


def reference_scales(cfg: Any) -> tuple[float, float]:
    """The reference mass (kg) and stiffness (N/m) of an SI general config (`Units`)."""
    units = cfg.system
    nodes: dict[str, Node] = cfg.node or {}
    rotors = [n for n, node in nodes.items() if node.part == "rotor"]
    m_ref = units.reference_mass
    if m_ref is None:
        m_ref = sum(nodes[n].mass or 0.0 for n in rotors)
    k_ref = units.reference_stiffness
    if k_ref is None:
        k_ref = 0.0
        for spring in (cfg.spring or {}).values():
            a, b = spring.ends
            if (a in rotors) != (b in rotors):
                k_ref += spring.stiffness[1]
    if getattr(cfg, "rotor_model", None) is not None:
        from rubdyn.config.rotor_model import rotor_mass_stiffness

        rotor_mass, bearing_stiffness = rotor_mass_stiffness(cfg)
        m_ref += rotor_mass if units.reference_mass is None else 0.0
        k_ref += bearing_stiffness if units.reference_stiffness is None else 0.0
    if not m_ref > 0.0:
        raise ValueError('system: units = "SI" needs a rotor node with a mass, or system.reference_mass')
    if not k_ref > 0.0:
        raise ValueError(
            'system: units = "SI" needs springs with a y stiffness > 0 on the rotor nodes, or system.reference_stiffness'
        )
    return m_ref, k_ref


class Stations(dict):
    """The ``[contact.NAME]`` tables of a general config, marked so that `Config` reads them as stations."""


def general_layout(data: Any) -> Any:
    """The raw config ``data`` checked for the layout of its formulation; a ValueError names a misplaced table.

    A general config has no built-in ``[rotor]``, ``[stator]``, ``[wing]`` or
    ``[dimensional]`` (the message says where their values go) and its
    ``[contact]`` holds named stations; a built-in formulation has none of the
    general tables.
    """
    if not isinstance(data, dict):
        return data
    if data.get("formulation") == "general":
        for section, where in BUILTIN_SECTIONS.items():
            if data.get(section) is not None:
                raise ValueError(f'[{section}] does not apply to formulation = "general": {where}')
        contact = data.get("contact")
        if isinstance(contact, dict) and not isinstance(contact, Stations):
            loose = [k for k, v in contact.items() if not isinstance(v, (dict, BaseModel))]
            if loose:
                raise ValueError(
                    f"contact.{loose[0]}: a general config's [contact] holds named stations "
                    f"([contact.NAME] tables with rotor, static, clearance, ...), not keys"
                )
            data = {**data, "contact": Stations(contact)}
        return data
    given = [t for t in GENERAL_TABLES if data.get(t) is not None]
    if given:
        formulation = data.get("formulation", "coupled")
        raise ValueError(
            f'[{given[0]}] tables apply to formulation = "general" only (this config is {shown(formulation)})'
        )
    contact = data.get("contact")
    if isinstance(contact, dict) and contact and all(isinstance(v, dict) for v in contact.values()):
        name = next(iter(contact))
        raise ValueError(
            f'contact.{name}: named contact stations apply to formulation = "general" only; '
            "a built-in formulation has one [contact] table"
        )
    return data


def general_options(cfg: Any) -> list[str]:
    """The parts of a general system as short phrases (what `Config.options` lists for it)."""
    nodes = cfg.node or {}
    counts = {part: sum(1 for n in nodes.values() if n.part == part) for part in PARTS}
    out = [
        f"general system: {counts['rotor']} rotor, {counts['static']} static, {counts['mount']} mount nodes, "
        f"{len(cfg.spring or {})} springs, {len(cfg.mode or {})} wing modes, {len(cfg.stations)} contact stations, "
        f"{len(cfg.unbalance or {})} unbalances"
    ]
    if cfg.loads is not None and (cfg.loads.gravity != 0.0 or cfg.loads.forces):
        out.append(
            f"static loads (gravity {cfg.loads.gravity:g} x {cfg.loads.load_factor:g}, {len(cfg.loads.forces)} forces)"
        )
    if cfg.system is not None and cfg.system.units == "SI":
        m_ref, k_ref = reference_scales(cfg)
        out.append(f"SI input, reference mass {m_ref:g} kg and stiffness {k_ref:g} N/m")
    if getattr(cfg, "rotor_model", None) is not None:
        from rubdyn.config.rotor_model import rotor_model_option

        out.append(rotor_model_option(cfg))
    for name, st in cfg.stations.items():
        out.extend(f"{name}: {phrase}" for phrase in contact_law_options(st))
    return out
