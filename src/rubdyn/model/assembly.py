"""A general rotor/stator system as plain arrays: what the solvers need from any model (docs/theory.md §14).

An `Assembly` is the linear structure ``M q'' + C q' + K q = Omega^2 (a cos + b sin)``
with its degrees of freedom named, and the contact stations that act on it.
Each `Station` names the two degrees of freedom pairs (x, y) between which
its gap of eq. 1 is measured: a rotor node and a static node. The built-in
``rotor-stator`` and ``coupled`` formulations and every general config are
assembled into one; `rubdyn.model.system.build` turns it into the arrays of
the compiled solvers.

The linear structure is the sum of its elements (`rubdyn.model.elements`):
point masses, wing modes, springs, a ROSS rotor's block and its casing
bearings, and any kind registered there. `SupportSpring` and
`BearingSupport` live in `rubdyn.model.elements` now; this module's names
for them are kept for one release.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from rubdyn.config.schema import Config
from rubdyn.config.system import GROUND, MASSIVE_PARTS, reference_factors, station_stiffness, unbalance_amount
from rubdyn.errors import ConfigError
from rubdyn.model.elements import (
    BearingSupport,
    Element,
    Layout,
    PointMass,
    RotorBlockElement,
    SupportSpring,
    Tables,
    WingMode,
    build_elements,
    register,
)


@dataclass(frozen=True)
class Station:
    """One contact station: its gap (eq. 1) between a rotor and a static node, and its contact law (§4).

    ``rotor_dofs`` and ``static_dofs`` are the indices ``(x, y)`` of the two
    nodes' displacements in ``q``. ``rotor_offset`` turns with the shaft
    (``eps_r``); ``static_offset`` is fixed (``eps_s``, which also carries the
    relative static deflection under steady loads). The law options are those
    of `rubdyn.config.schema.Contact`; ``law`` names the law (`rubdyn.model.laws.LAWS`).
    """

    name: str
    rotor_dofs: tuple[int, int]
    static_dofs: tuple[int, int]
    clearance: float
    stiffness: float
    damping: float = 0.0
    friction: float = 0.0
    exponent: float = 1.0
    no_pull: bool = True
    sliding: bool = False
    radius: float = 100.0
    slip_regularisation: float = 0.01
    rotor_offset: tuple[float, float] = (0.0, 0.0)
    static_offset: tuple[float, float] = (0.0, 0.0)
    law: str = "rub"

    @classmethod
    def of_law(cls, name, rotor_dofs, static_dofs, law, rotor_offset, static_offset) -> Station:
        """The station between two DOF pairs with the contact law of a config's ``[contact]`` table ``law``."""
        return cls(
            name=name,
            rotor_dofs=tuple(rotor_dofs),
            static_dofs=tuple(static_dofs),
            clearance=law.clearance,
            stiffness=law.stiffness_ratio,
            damping=law.damping,
            friction=law.friction,
            exponent=law.exponent,
            no_pull=law.damping_law == "no-pull",
            sliding=law.friction_law == "sliding",
            radius=law.radius,
            slip_regularisation=law.slip_regularisation,
            rotor_offset=tuple(rotor_offset),
            static_offset=tuple(static_offset),
            law=getattr(law, "law", "rub"),
        )


@dataclass(frozen=True)
class Assembly:
    """The assembled linear system, its named degrees of freedom and its contact stations.

    ``dof_names[i]`` names ``q[i]`` (``"<node>_x"``, ``"<node>_y"``, or a wing
    mode's modal coordinate). ``node_dofs`` maps each node with degrees of
    freedom to its ``(x, y)`` indices; ``node_maps`` maps every node (mount
    points included) to the ``2 x n`` matrix giving its ``(x, y)``
    displacement from ``q``. ``static_state`` is the static equilibrium of
    the linear structure under the steady loads (zero without loads).
    ``elements`` are the structural elements (`rubdyn.model.elements`)
    ``M``, ``C`` and ``K`` are the sum of, in assembly order; its supports
    (`supports`) are the load paths of docs/theory.md §17. ``springs`` and
    ``bearings`` are the spring-dampers and casing bearings among them
    (all three empty for an assembly built by hand; an assembly given
    ``springs`` or ``bearings`` alone takes them as its elements).
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    a: np.ndarray
    b: np.ndarray
    stations: tuple[Station, ...]
    dof_names: tuple[str, ...]
    node_dofs: dict[str, tuple[int, int]] = field(default_factory=dict)
    node_maps: dict[str, np.ndarray] = field(default_factory=dict)
    static_state: np.ndarray | None = None
    #: a linear part that changes with the speed (a ROSS rotor, docs/theory.md §15): ``K_table[g]`` and
    #: ``C_table[g]`` (``C(Omega) + Omega G``) at normalised ``speeds[g]``, ascending; ``K``, ``C`` are the first
    speeds: np.ndarray | None = None
    K_table: np.ndarray | None = None
    C_table: np.ndarray | None = None
    springs: tuple[SupportSpring, ...] = ()
    #: the casing bearings of a ROSS rotor (speed-dependent, with cross terms), the other load paths of §17
    bearings: tuple[BearingSupport, ...] = ()
    elements: tuple[Element, ...] = ()

    def __post_init__(self) -> None:
        if not self.elements and (self.springs or self.bearings):
            object.__setattr__(self, "elements", (*self.springs, *self.bearings))

    @property
    def supports(self) -> tuple[Element, ...]:
        """The elements that pass on a load (`rubdyn.model.elements.Element.transmits`), in assembly order."""
        return tuple(e for e in self.elements if e.transmits)


#: the node, dof and station names of the built-in formulations' assemblies (`preset`)
PRESET_ROTOR, PRESET_STATOR, PRESET_MOUNT = "rotor", "stator", "pylon"
PRESET_MODE = "wing_y"
PRESET_STATION = "contact"
#: the names of the built-in formulations' two supports (`Assembly.springs`)
PRESET_ROTOR_SUPPORT, PRESET_STATOR_SUPPORT = "rotor_support", "stator_support"
#: phases (degrees) of a quarter turn: their cosine and sine are taken exactly (0, 1, -1)
QUARTER_TURN = 90.0


class _StationSpec(NamedTuple):
    """A station before the static deflection: its contact law (a `Contact`-like model), nodes, offsets."""

    name: str
    law: Any
    rotor: str
    static: str
    rotor_offset: tuple[float, float]
    static_offset: tuple[float, float]


@dataclass(frozen=True)
class _Structure:
    """A general system in normalised numbers: what `_assemble` turns into an `Assembly`.

    ``nodes`` names every node (mount points included), ``elements`` are the
    structure's elements in assembly order (`rubdyn.model.elements`).
    """

    nodes: tuple[str, ...]
    elements: tuple[Element, ...]
    unbalances: tuple[tuple[str, complex], ...]
    stations: tuple[_StationSpec, ...]
    weight: float = 0.0  # load_factor * gravity (normalised acceleration along -y)
    forces: tuple[tuple[str, tuple[float, float]], ...] = ()


def assemble(cfg: Config) -> Assembly:
    """The `Assembly` of a config: a general system's tables, or the built-in formulation's (`preset`).

    Degrees of freedom: the x, y of every rotor and static node (config
    order), then one modal coordinate per wing mode. A spring between nodes
    ``i`` and ``j`` with stiffness ``k_a`` on axis ``a`` adds
    ``k_a (T_i,a - T_j,a)^T (T_i,a - T_j,a)`` to ``K`` (the ground's map is
    zero), and likewise to ``C``; a mode adds its modal mass, ``m omega^2``
    and ``2 zeta omega m`` on its coordinate. Under static loads the
    dynamics is about the static equilibrium ``q_s`` (`Assembly.static_state`)
    and each station's fixed offset takes the relative static deflection
    (docs/theory.md §14). SI input is normalised here (`rubdyn.config.system.Units`).
    """
    if cfg.formulation != "general":
        return preset(cfg)
    if cfg.rotor_model is not None:
        from rubdyn.model.ross import table_speeds

        return assemble_table(cfg, table_speeds(cfg))
    return _assemble(_general_structure(cfg))


def assemble_table(cfg: Config, speeds, reduce: bool = True) -> Assembly:
    """The `Assembly` of a config with a ROSS rotor, its linear part tabulated at the normalised ``speeds``.

    ``speeds`` are sorted and made unique; ``K``, ``C`` (and the static state,
    whose bearings are taken at the first speed) are those of the first.
    """
    from dataclasses import replace

    grid = np.unique(np.asarray(speeds, dtype=float))
    if grid.size == 0:
        raise ConfigError("assemble_table: no speeds")
    parts = [assemble_at(cfg, float(w), reduce) for w in grid]
    return replace(
        parts[0],
        speeds=grid,
        K_table=np.array([p.K for p in parts]),
        C_table=np.array([p.C for p in parts]),
    )


def _check_held(K: np.ndarray) -> None:
    """A structure with a ROSS rotor must have a static equilibrium: a ConfigError if its stiffness is singular."""
    from rubdyn.config.system import SINGULAR_RTOL

    values = np.linalg.eigvalsh(0.5 * (K + K.T))
    if values.min() <= SINGULAR_RTOL * max(abs(values).max(), 1.0):
        raise ConfigError(
            "the structure with its ROSS rotor has no static equilibrium (its stiffness matrix is singular): "
            "hold every static node by springs to the ground or the wing, and the rotor by its bearings"
        )


def assemble_at(cfg: Config, speed: float, reduce: bool = True) -> Assembly:
    """The `Assembly` with a ROSS rotor's speed-dependent matrices taken at normalised ``speed`` (docs/theory.md §15).

    ``K(Omega)`` and ``C(Omega) + Omega G`` of the rotor and its casing
    bearings at ``speed``; ``reduce=False`` keeps every lateral DOF of the
    rotor (no Craig-Bampton reduction). Without ``[rotor_model]`` it is `assemble`.
    """
    if cfg.formulation != "general" or cfg.rotor_model is None:
        return assemble(cfg)
    out = _assemble(_general_structure(cfg, reduce), speed)
    _check_held(out.K)
    return out


class Supports(NamedTuple):
    """The built-in formulations' stator mass ratio and the (kx, ky, cx, cy) of the rotor's and the stator's supports."""

    stator_mass: float
    rotor: tuple[float, float, float, float]
    stator: tuple[float, float, float, float]


def builtin_supports(cfg: Config) -> Supports:
    """The support coefficients of the built-in formulations (docs/theory.md §2, §3, §12).

    The nominal ``k_r = 1``, ``c_r = 2 zeta_r``, ``k_s``, ``c_s`` (§3) times the
    per-axis factors ``stiffness_xy``, ``damping_xy``; `preset` and
    `rubdyn.model.system.linear_matrices` both read them here, so the two
    give the same numbers.
    """
    zr = 2.0 * cfg.rotor.zeta
    gk, cs = cfg.stator.stiffness_ratio, cfg.stator.damping
    kxr, kyr = cfg.rotor.stiffness_xy
    cxr, cyr = zr * cfg.rotor.damping_xy[0], zr * cfg.rotor.damping_xy[1]
    kxs, kys = gk * cfg.stator.stiffness_xy[0], gk * cfg.stator.stiffness_xy[1]
    cxs, cys = cs * cfg.stator.damping_xy[0], cs * cfg.stator.damping_xy[1]
    return Supports(cfg.stator.mass_ratio, (kxr, kyr, cxr, cyr), (kxs, kys, cxs, cys))


def preset(cfg: Config) -> Assembly:
    """The `Assembly` of the built-in ``rotor-stator`` or ``coupled`` formulation.

    Nodes ``rotor`` and ``stator`` on their supports; in ``coupled`` the
    supports end on a mount ``pylon`` that the one wing mode (coordinate
    ``wing_y``) moves in y with participation 1. The two supports are the
    springs `PRESET_ROTOR_SUPPORT` and `PRESET_STATOR_SUPPORT`
    (`Assembly.springs`). The matrices equal
    `rubdyn.model.system.linear_matrices` and its unbalance load bit for bit
    (the same numbers added in the same order). ``paper`` is not a physical
    assembly (its rows are written for the motion relative to the wing,
    docs/theory.md §2.1): it raises a ConfigError.
    """
    if cfg.formulation == "paper":
        raise ConfigError(
            "formulation 'paper' is not a physical assembly (its rotor and stator rows act on the motion "
            "relative to the wing, docs/theory.md §2.1); it has no preset"
        )
    if cfg.formulation not in ("rotor-stator", "coupled"):
        raise ConfigError(f"formulation {cfg.formulation!r} has no preset; use assemble(cfg)")
    gm, (kxr, kyr, cxr, cyr), (kxs, kys, cxs, cys) = builtin_supports(cfg)
    coupled = cfg.formulation == "coupled"
    support = PRESET_MOUNT if coupled else GROUND
    nodes: tuple[str, ...] = (PRESET_ROTOR, PRESET_STATOR)
    elements: list[Element] = [PointMass(PRESET_ROTOR, 1.0), PointMass(PRESET_STATOR, gm)]
    if coupled:
        nodes += (PRESET_MOUNT,)
        w = cfg.wing
        elements.append(WingMode(PRESET_MODE, w.mass_ratio, w.stiffness_ratio, w.damping, {PRESET_MOUNT: (0.0, 1.0)}))
    elements += [
        SupportSpring(PRESET_ROTOR_SUPPORT, (PRESET_ROTOR, support), (kxr, kyr), (cxr, cyr)),
        SupportSpring(PRESET_STATOR_SUPPORT, (PRESET_STATOR, support), (kxs, kys), (cxs, cys)),
    ]
    ex, ey = cfg.rotor.unbalance
    station = _StationSpec(
        PRESET_STATION, cfg.contact, PRESET_ROTOR, PRESET_STATOR, cfg.rotor.offset, cfg.stator.offset
    )
    return _assemble(_Structure(nodes, tuple(elements), ((PRESET_ROTOR, complex(ex, ey)),), (station,)))


def _eps(amount: float, phase_deg: float) -> complex:
    """``amount e^{i phase}``; quarter turns exactly (``phase = 90`` is ``i amount``, not ``6e-17 + i``)."""
    turns = phase_deg / QUARTER_TURN
    if turns == round(turns):
        c, s = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[int(round(turns)) % 4]
    else:
        c, s = math.cos(math.radians(phase_deg)), math.sin(math.radians(phase_deg))
    return complex(amount * c, amount * s)


def _general_structure(cfg: Config, reduce: bool = True) -> _Structure:
    """The tables of a general config as a normalised `_Structure` (SI input scaled by `reference_factors`).

    Its elements are those of every registered kind (`rubdyn.model.elements.register`):
    the node masses, the wing modes, the springs, a ROSS rotor's block and
    casing bearings (reduced unless ``reduce=False``), then any kind
    registered later.
    """
    f = reference_factors(cfg)
    unbalances = tuple(
        (u.node, _eps(unbalance_amount(cfg, u) * f["length"], u.phase)) for u in (cfg.unbalance or {}).values()
    )
    stations = []
    for name, st in cfg.stations.items():
        law = st.model_copy(
            update={
                "clearance": st.clearance * f["length"],
                "damping": st.damping * f["damping"],
                "radius": st.radius * f["length"],
                "stiffness_ratio": station_stiffness(cfg, st),
            }
        )
        stations.append(_StationSpec(name, law, st.rotor, st.static, st.rotor_offset, st.static_offset))
    loads = cfg.loads
    weight = 0.0 if loads is None else loads.load_factor * loads.gravity * f["acceleration"]
    forces = (
        ()
        if loads is None
        else tuple((node, (fx * f["force"], fy * f["force"])) for node, (fx, fy) in loads.forces.items())
    )
    elements = build_elements(Tables(cfg, f, reduce))
    return _Structure(tuple(cfg.node or {}), elements, unbalances, tuple(stations), weight, forces)


@register("node")
def _node_masses(tables: Tables) -> tuple[PointMass, ...]:
    """A `PointMass` per rotor and static node (mount points carry no mass and add no coordinates)."""
    f = tables.factors
    return tuple(
        PointMass(name, (node.mass or 0.0) * f["mass"])
        for name, node in (tables.cfg.node or {}).items()
        if node.part in MASSIVE_PARTS
    )


@register("mode")
def _wing_modes(tables: Tables) -> tuple[WingMode, ...]:
    """A `WingMode` per ``[mode.NAME]``: modal mass, ``m omega^2`` and ``2 zeta omega m``, normalised."""
    f = tables.factors
    modes = []
    for name, m in (tables.cfg.mode or {}).items():
        omega = m.frequency * f["frequency"]
        mass = m.mass * f["mass"]
        modes.append(WingMode(name, mass, mass * omega**2, 2.0 * m.damping_ratio * omega * mass, dict(m.participation)))
    return tuple(modes)


@register("spring")
def _springs(tables: Tables) -> tuple[SupportSpring, ...]:
    """A `SupportSpring` per ``[spring.NAME]``, normalised."""
    f = tables.factors
    return tuple(
        SupportSpring(
            name,
            s.ends,
            (s.stiffness[0] * f["stiffness"], s.stiffness[1] * f["stiffness"]),
            (s.damping[0] * f["damping"], s.damping[1] * f["damping"]),
        )
        for name, s in (tables.cfg.spring or {}).items()
    )


#: the name of a ROSS rotor's block among the elements
ROTOR_BLOCK = "rotor_model"


@register("rotor_model")
def _rotor_model(tables: Tables) -> tuple[Element, ...]:
    """A ROSS rotor's block and its casing bearings (`BearingSupport`, ``bearings_to``), docs/theory.md §15."""
    if getattr(tables.cfg, "rotor_model", None) is None:
        return ()
    from rubdyn.model.ross import reduced_block

    block = (
        reduced_block(tables.cfg, assemble=assemble_at) if tables.reduce else reduced_block(tables.cfg, reduce=False)
    )
    bearings = tuple(BearingSupport(tag, (shaft, static), block) for tag, shaft, static in block.mapped)
    return (RotorBlockElement(ROTOR_BLOCK, block), *bearings)


def _layout(nodes: tuple[str, ...], elements: tuple[Element, ...]) -> tuple[Layout, list[int]]:
    """The coordinates the elements bring, in their order, and every node's map; each element's first coordinate.

    A node's map picks its own (x, y) if an element gives it coordinates
    (a point mass, a ROSS rotor's interface node), else it is zero (a mount
    point, the ground) until a wing mode moves it (`Element.moves`).
    """
    names: list[str] = []
    firsts = []
    for element in elements:
        firsts.append(len(names))
        names.extend(element.coordinates)
    n = len(names)
    node_dofs: dict[str, tuple[int, int]] = {}
    for element, first in zip(elements, firsts):
        node_dofs.update(element.node_dofs(first))
    maps: dict[str, np.ndarray] = {}
    for name in (*nodes, *node_dofs):
        T = np.zeros((2, n))
        if name in node_dofs:
            ix, iy = node_dofs[name]
            T[0, ix] = T[1, iy] = 1.0
        maps[name] = T
    for element, first in zip(elements, firsts):
        for node, column, (px, py) in element.moves(first):
            maps[node][0, column] = px
            maps[node][1, column] = py
    return Layout(tuple(names), node_dofs, maps), firsts


def _assemble(s: _Structure, speed: float = 0.0) -> Assembly:
    """``M, C, K, a, b``, the stations and the static state of a `_Structure` at normalised ``speed`` (see `assemble`).

    ``M``, ``C`` and ``K`` are the sums of the elements' contributions
    (`rubdyn.model.elements.Element.add_to`), added to zero matrices in the
    elements' order (masses, modes, springs, a ROSS rotor, its bearings), so
    a built-in formulation gives exactly the numbers of
    `rubdyn.model.system.linear_matrices`.
    """
    layout, firsts = _layout(s.nodes, s.elements)
    names, node_dofs, maps = layout
    n = len(names)
    M = np.zeros((n, n))
    C = np.zeros((n, n))
    K = np.zeros((n, n))
    for element, first in zip(s.elements, firsts):
        element.add_to(M, C, K, layout, first, speed)
    a = np.zeros(n)
    b = np.zeros(n)
    for node, eps in s.unbalances:
        ix, iy = node_dofs[node]
        a[ix] += eps.real
        b[ix] -= eps.imag
        a[iy] += eps.imag
        b[iy] += eps.real
    q_s = _static_state(s, K, maps, firsts)
    stations = []
    for name, law, rotor, static, rotor_offset, static_offset in s.stations:
        if q_s is not None:
            rel = (maps[rotor] - maps[static]) @ q_s
            static_offset = (static_offset[0] - rel[0], static_offset[1] - rel[1])
        stations.append(Station.of_law(name, node_dofs[rotor], node_dofs[static], law, rotor_offset, static_offset))
    return Assembly(
        M=M,
        C=C,
        K=K,
        a=a,
        b=b,
        stations=tuple(stations),
        dof_names=names,
        node_dofs=node_dofs,
        node_maps=maps,
        static_state=q_s if q_s is not None else np.zeros(n),
        springs=tuple(e for e in s.elements if isinstance(e, SupportSpring)),
        bearings=tuple(e for e in s.elements if isinstance(e, BearingSupport)),
        elements=s.elements,
    )


def _static_state(s: _Structure, K: np.ndarray, maps: dict[str, np.ndarray], firsts: list[int]) -> np.ndarray | None:
    """``q_s`` with ``K q_s = f_0`` (the elements' weights along -y and the constant forces), or None without loads."""
    if s.weight == 0.0 and not s.forces:
        return None
    f0 = np.zeros(K.shape[0])
    if s.weight != 0.0:
        for element, first in zip(s.elements, firsts):
            weight = element.weight(first)
            if weight is not None:
                index, load = weight
                f0[index] += s.weight * load
    for node, force in s.forces:
        f0 += maps[node].T @ np.asarray(force, dtype=float)
    return np.linalg.solve(K, f0)


class StaticGap(NamedTuple):
    """A station at rest under the static loads: its gap, the largest gap over a turn, whether it touches."""

    name: str
    gap: tuple[float, float]
    largest: float
    clearance: float
    touches: bool


def static_gaps(assembly: Assembly) -> tuple[StaticGap, ...]:
    """Each station's gap ``d`` of eq. 1 at the static equilibrium (``q = 0``, no unbalance response).

    The static deflection is already in each station's ``static_offset``
    (`assemble`), so ``d = eps_r e^{i phi} - eps_s_eff``; ``gap`` is its value
    at shaft angle 0. The rotor offset turns with the shaft, so the largest
    ``|d|`` over a turn is ``|eps_r| + |eps_s_eff|``; ``touches`` says it
    reaches the clearance: the station is in contact at rest at some angle.
    """
    out = []
    for st in assembly.stations:
        gap, largest = rest_gap(complex(*st.rotor_offset), complex(*st.static_offset))
        out.append(StaticGap(st.name, (gap.real, gap.imag), largest, st.clearance, largest >= st.clearance))
    return tuple(out)


def rest_gap(eps_r, eps_s):
    """The gap of eq. 1 at rest (``q = 0``), ``eps_r - eps_s``, and its largest modulus over a turn, ``|eps_r| + |eps_s|``.

    Works on numbers and on numpy arrays alike (one entry per station).
    """
    return eps_r - eps_s, abs(eps_r) + abs(eps_s)


def node_histories(
    assembly: Assembly, record: np.ndarray, static: bool = False
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every node's displacement and velocity, each ``(n_t, 2)`` (x, y), from a state history.

    ``record`` is ``(n_t, 2 n)``: ``[q, q']`` per sample, as the solvers
    record it. ``q`` is measured from the static equilibrium; ``static=True``
    adds it (``T q_s``) to the displacements.
    """
    record = np.asarray(record, dtype=float)
    n = len(assembly.dof_names)
    if record.ndim != 2 or record.shape[1] != 2 * n:
        raise ValueError(f"record: expected shape (n_t, {2 * n}), got {record.shape}")
    q, v = record[:, :n], record[:, n:]
    out = {}
    for name, T in assembly.node_maps.items():
        disp = q @ T.T
        if static and assembly.static_state is not None:
            disp = disp + T @ assembly.static_state
        out[name] = (disp, v @ T.T)
    return out
