"""A ROSS rotor as a block of a general system: reduced, normalised, over speed (docs/theory.md §15).

The rotor file is read by `rubdyn.config.ross_file` (ROSS's own elements and
assembly, the lateral DOFs kept); here it is reduced (`rubdyn.model.reduction`),
normalised by the config's reference mass and stiffness and taken at a shaft
speed, for the assembler (`rubdyn.model.assembly`), the Campbell diagram and
the reduction error.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from rubdyn.config.constants import RPM_TO_RAD_PER_S
from rubdyn.config.ross_file import (  # noqa: F401  (re-exported: the reader's names are the model's too)
    INSTALL_HINT,
    LATERAL,
    NODE_PREFIX,
    FEBearing,
    FERotor,
    from_rotor,
    import_ross,
    load_rotor,
    node_name,
    parse_node,
    read_rotor,
)
from rubdyn.config.rotor_model import MAX_MODES
from rubdyn.errors import ConfigError


@dataclass(frozen=True)
class RotorBlock:
    """A ROSS rotor as a block of a general system: reduced, normalised, with its casing bearings apart.

    ``names`` name the block's coordinates: ``shaft_<k>_x``, ``shaft_<k>_y``
    of every interface node (``interface`` gives their local indices), then
    the fixed-interface modal coordinates ``shaft_mode_<j>`` (or, unreduced,
    every lateral DOF). ``mapped`` lists ``(bearing tag, shaft node, static
    node)`` of the bearings that act on a casing node. Matrices are
    normalised by ``m_ref``, ``k_ref`` (`rubdyn.config.system.reference_scales`;
    lengths and rotations in mm and mrad alike, so the basis is unchanged) and
    taken at the normalised shaft speed ``speed``.
    """

    fe: FERotor
    basis: Any
    names: tuple[str, ...]
    interface: dict[str, tuple[int, int]]
    mapped: tuple[tuple[str, str, str], ...]
    m_ref: float
    k_ref: float
    speed: float = 0.0

    @property
    def omega_ref(self) -> float:
        return float(np.sqrt(self.k_ref / self.m_ref))

    @property
    def size(self) -> int:
        return len(self.names)

    def at(self, speed: float) -> RotorBlock:
        """The same block with its matrices taken at normalised speed ``speed``."""
        return RotorBlock(self.fe, self.basis, self.names, self.interface, self.mapped, self.m_ref, self.k_ref, speed)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reduced, normalised ``M``, ``K(Omega)``, ``C(Omega) + Omega G`` at `speed` (the casing bearings left out)."""
        M, K, C = self.fe.matrices(self.speed * self.omega_ref, without=tuple(tag for tag, _, _ in self.mapped))
        damping = np.sqrt(self.k_ref * self.m_ref)
        p = self.basis.project
        return p(M) / self.m_ref, p(K) / self.k_ref, p(C) / damping

    def bearing(self, tag: str) -> tuple[np.ndarray, np.ndarray]:
        """A casing bearing's normalised ``2 x 2`` stiffness and damping at `speed` (x, y of its node)."""
        kb, cb, _ = self.fe.bearing_by_tag(tag).coefficients(self.speed * self.omega_ref)
        return kb[:2, :2] / self.k_ref, cb[:2, :2] / np.sqrt(self.k_ref * self.m_ref)

    def weight(self) -> np.ndarray:
        """The block's load per unit normalised acceleration along ``-y``: ``-T^T M e_y / m_ref``."""
        ey = np.zeros(self.fe.n_dof)
        ey[1::4] = 1.0
        return -self.basis.T.T @ (self.fe.M @ ey) / self.m_ref


def interface_nodes(cfg: Any) -> tuple[int, ...]:
    """The ROSS nodes kept physical: station rotor nodes, unbalance nodes and casing-bearing nodes, in order."""
    fe = read_rotor(cfg.rotor_model.ross)
    picked = set()
    for st in cfg.stations.values():
        k = parse_node(st.rotor)
        if k is not None:
            picked.add(k)
    for unb in (cfg.unbalance or {}).values():
        k = parse_node(unb.node)
        if k is not None:
            picked.add(k)
    for tag in cfg.rotor_model.bearings_to:
        picked.add(fe.bearing_by_tag(tag).node)
    return tuple(sorted(picked))


def reduced_block(
    cfg: Any,
    reduce: bool = True,
    cutoff_hz: float | None = None,
    max_modes: int | None = None,
    assemble: Any = None,
):
    """The `RotorBlock` of a config's ``[rotor_model]``, reduced as its ``reduction`` says (docs/theory.md §15).

    ``"auto"``: the layout `select_reduction` picks to meet the tolerance;
    ``"cutoff"`` (or a ``cutoff_hz``/``max_modes`` given here): the
    fixed-interface modes up to the cutoff on the x, y interface; ``"none"``
    or ``reduce=False``: every lateral DOF. The basis is built from the
    stiffness at the top speed (`RotorModel.top_speed`). ``assemble`` is
    `rubdyn.model.assembly.assemble_at`, which the "auto" check needs (passed
    in: the assembly imports this module).
    """
    model = cfg.rotor_model
    if not reduce or model.method == "none":
        return _block_of_layout(cfg, None)
    if cutoff_hz is not None or max_modes is not None or model.method == "cutoff":
        cutoff = model.cutoff_hz if cutoff_hz is None else cutoff_hz
        return _block_of_layout(cfg, Layout(cutoff, MAX_MODES if max_modes is None else max_modes, (), True))
    return _block_of_layout(cfg, select_reduction(cfg, assemble).layout)


def _block_of_layout(cfg: Any, layout: Layout | None) -> RotorBlock:
    from rubdyn.config.system import reference_scales

    model = cfg.rotor_model
    m_ref, k_ref = reference_scales(cfg)
    mapped = tuple((tag, static) for tag, static in model.bearings_to.items())
    return _block(model.ross, interface_nodes(cfg), mapped, model.top_speed, m_ref, k_ref, layout)


@dataclass(frozen=True)
class Layout:
    """What a reduced rotor keeps: fixed-interface modes up to ``cutoff_hz`` (at most ``max_modes``), and tilts.

    ``extra`` are ROSS nodes whose x, y join the interface nodes' (the
    bearings' nodes: a speed-dependent bearing then acts on physical DOFs);
    ``rotations`` the nodes whose tilts ``alpha``, ``beta`` follow the x, y
    of every interface node; ``strict`` asks for
    at least one mode when the rotor has an interior (a user's cutoff).
    """

    cutoff_hz: float
    max_modes: int
    rotations: tuple[int, ...] = ()
    strict: bool = False
    extra: tuple[int, ...] = ()


def interface_indices(fe: FERotor, nodes: tuple[int, ...], rotations: tuple[int, ...]) -> np.ndarray:
    """The lateral indices kept physical: ``x``, ``y`` of ``nodes``, then ``alpha``, ``beta`` of ``rotations``."""
    xy = [fe.index(k) + j for k in nodes for j in (0, 1)]
    tilt = [fe.index(k) + j for k in rotations for j in (2, 3)]
    return np.array(xy + tilt, dtype=int)


@lru_cache(maxsize=32)
def _block(path, nodes, mapped, top_rpm, m_ref, k_ref, layout: Layout | None) -> RotorBlock:
    with threadpool_limits(limits=CHECK_BLAS_THREADS, user_api="blas"):
        return _build_block(path, nodes, mapped, top_rpm, m_ref, k_ref, layout)


def _build_block(path, nodes, mapped, top_rpm, m_ref, k_ref, layout: Layout | None) -> RotorBlock:
    """`_block` on one BLAS thread: the basis (a symmetric eigenproblem) is the same to the last bit every run."""
    from rubdyn.model.reduction import Basis, craig_bampton

    fe = read_rotor(path)
    tags = tuple(tag for tag, _ in mapped)
    if layout is not None:
        nodes = tuple(sorted(set(nodes) | set(layout.extra)))
        interface = interface_indices(fe, nodes, layout.rotations)
        M, K, _ = fe.matrices(top_rpm * RPM_TO_RAD_PER_S, without=tags)
        basis = craig_bampton(M, K, interface, layout.cutoff_hz, layout.max_modes)
        if layout.strict and basis.n_modes == 0 and basis.T.shape[0] > interface.size:
            raise ConfigError(
                f"rotor_model.cutoff: {layout.cutoff_hz:g} Hz keeps no fixed-interface mode (the lowest is "
                f"{basis.dropped:.4g} Hz); give a cutoff above it"
            )
        names = tuple(f"{node_name(k)}_{a}" for k in nodes for a in "xy")
        names += tuple(f"{node_name(k)}_{a}" for k in layout.rotations for a in LATERAL[2:])
        names += tuple(f"{NODE_PREFIX}mode_{j + 1}" for j in range(basis.n_modes))
        local = {node_name(k): (2 * i, 2 * i + 1) for i, k in enumerate(nodes)}
    else:
        n = fe.n_dof
        basis = Basis(np.eye(n), np.arange(n), np.zeros(0), np.inf)
        names = fe.dof_names
        local = {node_name(k): (fe.index(k), fe.index(k) + 1) for k in nodes}
    shaft = {tag: node_name(fe.bearing_by_tag(tag).node) for tag in tags}
    return RotorBlock(fe, basis, names, local, tuple((tag, shaft[tag], static) for tag, static in mapped), m_ref, k_ref)


#: the default speed table of a ROSS rotor's linear part: this many speeds from rest to
#: `TABLE_SPAN` times the top speed (linear interpolation in between, docs/theory.md §15)
TABLE_NODES = 65
TABLE_SPAN = 1.5


def table_speeds(cfg: Any) -> np.ndarray:
    """The default normalised speeds at which a ROSS rotor's ``K(Omega)``, ``C(Omega) + Omega G`` are tabulated."""
    from rubdyn.config.units import rpm_to_speed

    return np.linspace(0.0, TABLE_SPAN * rpm_to_speed(cfg, cfg.rotor_model.top_speed), TABLE_NODES)


#: the check of a reduction: this many speeds from rest to the top speed, besides those about the critical speeds
CHECK_SPEEDS = 24
#: the speeds checked about a critical speed ``Omega_c``: ``Omega_c (1 + k h)``, ``h`` half its damping ratio
#: (within `CHECK_ZETA`), so that the resonance peak of the full and of the reduced model are both sampled
CRITICAL_STEPS = (-2, -1, 0, 1, 2)
CHECK_ZETA = (1e-3, 0.05)
#: an "auto" reduction meets this fraction of the tolerance at the check speeds, so that the speeds between
#: them (where the error is not computed) stay within the tolerance itself
CHECK_MARGIN = 0.5
#: every this many speeds of the check grid, the damped frequencies below the top speed are checked too,
#: to `FREQUENCY_SHARE` of the tolerance (a Campbell diagram's frequencies, which resonance does not amplify)
MODAL_CHECK = 6
FREQUENCY_SHARE = 0.1
#: BLAS threads while a reduction is checked: one (many small dense problems; the same numbers every run)
CHECK_BLAS_THREADS = 1


@dataclass(frozen=True)
class Reduction:
    """A reduced ROSS rotor and its error against the full model (docs/theory.md §15).

    ``error`` is the largest relative error of the linear unbalance response
    over the check speeds (``speeds``: the config's range up to the top speed
    and about the full model's critical speeds ``criticals``), at every node
    of the assembly (stations, unbalances, casing, mounts), each relative to
    its own peak; ``worst`` names the node; ``at_criticals`` the error at each
    critical speed. ``layout`` is what was kept (None: the full model).
    """

    method: str
    tolerance: float
    layout: Layout | None
    size: int
    full_size: int
    interface: int
    modes: int
    rotations: tuple[str, ...]
    error: float
    worst: str
    speeds: np.ndarray
    criticals: np.ndarray
    at_criticals: np.ndarray
    max_size: int

    @property
    def met(self) -> bool:
        return self.error <= self.tolerance

    def summary(self) -> str:
        """One line: the sizes and the error (the summaries of every analysis on a reduced rotor print it)."""
        if self.layout is None:
            return f'rotor model: {self.full_size} lateral DOFs, unreduced (reduction = "none")'
        tilts = f", tilts of {', '.join(self.rotations)}" if self.rotations else ""
        return (
            f"rotor model: {self.full_size} lateral DOFs reduced to {self.size} ({self.interface} interface{tilts}, "
            f'{self.modes} fixed-interface modes; reduction = "{self.method}"); linear response error '
            f"{self.error:.2g} at {self.worst} (tolerance {self.tolerance:g})"
        )

    def warning(self) -> str | None:
        """One line when the error exceeds the tolerance (None otherwise)."""
        if self.met:
            return None
        auto = self.method == "auto"
        limit = f" within the size limit {self.max_size} (rotor_model.max_size)" if auto else ""
        key = "rotor_model.max_size" if auto else "rotor_model.cutoff"
        return (
            f"warning: the rotor model's reduction error {self.error:.2g} exceeds the tolerance {self.tolerance:g}"
            f'{limit}; raise {key} or give reduction = "none"'
        )

    def attrs(self) -> dict[str, Any]:
        """Attributes for a result file: the method, sizes, error and tolerance, the summary line."""
        return {
            "rotor_reduction_summary": self.summary(),
            "rotor_reduction_warning": self.warning() or "",
            "rotor_reduction": self.method,
            "rotor_reduced_size": self.size,
            "rotor_full_size": self.full_size,
            "rotor_reduction_error": self.error,
            "rotor_reduction_tolerance": self.tolerance,
        }


def rotor_provenance(cfg: Any, assemble: Any) -> dict[str, Any]:
    """A result file's record of a ROSS rotor: the reduction (`Reduction.attrs`), the rotor file and its SHA-256."""
    import hashlib

    path = Path(cfg.rotor_model.ross)
    return {
        **reduction_of(cfg, assemble).attrs(),
        "rotor_model_file": cfg.rotor_model.file_as_written,
        "rotor_model_sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
    }


def unreduced(cfg: Any) -> Any:
    """The config with ``rotor_model.reduction = "none"``: the full finite-element rotor."""
    return _with_method(cfg, "none")


def _with_method(cfg: Any, method: str) -> Any:
    return cfg.model_copy(update={"rotor_model": cfg.rotor_model.model_copy(update={"reduction": method})})


#: the config tables a rotor's reduction depends on (its cache key)
_KEY_TABLES = {"formulation", "node", "spring", "mode", "unbalance", "system", "rotor_model", "contact"}
_REDUCTIONS: dict[tuple[str, int, str], Reduction] = {}
_CHECKS: dict[tuple[str, int, str], tuple[Any, Any]] = {}


def _key(cfg: Any) -> tuple[str, int, str]:
    p = Path(cfg.rotor_model.ross).resolve()
    return str(p), p.stat().st_mtime_ns, cfg.model_dump_json(include=_KEY_TABLES)


def reduction_of(cfg: Any, assemble: Any) -> Reduction:
    """The `Reduction` a config's rotor is run with (its error estimated against the full model), cached."""
    if assemble is None and cfg.rotor_model.method != "none":
        raise ValueError("reduction_of: the reduction's check needs assemble (rubdyn.model.assembly.assemble_at)")
    key = _key(cfg)
    if key not in _REDUCTIONS:
        with threadpool_limits(limits=CHECK_BLAS_THREADS, user_api="blas"):
            _REDUCTIONS[key] = _reduce(cfg, key, assemble)
    return _REDUCTIONS[key]


def select_reduction(cfg: Any, assemble: Any) -> Reduction:
    """The smallest layout meeting ``rotor_model.tolerance`` (``reduction = "auto"``), with its error.

    Two interfaces are tried: the x, y of the interface nodes, and those plus
    the tilts of every node that carries a disk or is on the interface (a disk
    with a large polar inertia tilts under its gyroscopic moment, which modes
    of the interior with the interface fixed render poorly). For each, the
    fewest fixed-interface modes (at least those below a given ``cutoff``)
    whose error meets `CHECK_MARGIN` times the tolerance is found by doubling then bisection; the
    smaller size wins, the x, y interface on a tie. Within no size up to
    ``max_size`` the tolerance met: the most accurate of that size, its error
    reported (`Reduction.warning`).
    """
    return reduction_of(_with_method(cfg, "auto") if cfg.rotor_model.method != "auto" else cfg, assemble)


def _check(cfg: Any, key, assemble_at) -> tuple[Any, Any]:
    """The full model's `ResponseCheck` and critical speeds ``(speed, zeta)`` over the config's speed range."""
    if key in _CHECKS:
        return _CHECKS[key]
    from rubdyn.config.units import rpm_to_speed
    from rubdyn.model.reduction import ResponseCheck, oscillating_eigenvalues, synchronous_crossings

    full = _with_method(cfg, "none")
    top = rpm_to_speed(cfg, cfg.rotor_model.top_speed)
    grid = np.linspace(0.0, top, CHECK_SPEEDS + 1)[1:]
    parts = {float(w): assemble_at(full, float(w)) for w in grid}
    crossings = synchronous_crossings(grid, [oscillating_eigenvalues(a.M, a.K, a.C) for a in parts.values()])
    lo, hi = CHECK_ZETA
    for wc, zeta in crossings:
        h = 0.5 * min(max(abs(zeta), lo), hi)
        for k in CRITICAL_STEPS:
            w = float(wc * (1.0 + k * h))
            if 0.0 < w <= top and w not in parts:
                parts[w] = assemble_at(full, w)
    speeds = np.array(sorted(parts))
    modal = [parts[float(w)] for w in grid[MODAL_CHECK - 1 :: MODAL_CHECK]]
    check = ResponseCheck.of(speeds, [parts[float(w)] for w in speeds], modal, top)
    _CHECKS[key] = (check, np.array([wc for wc, _ in crossings]))
    return _CHECKS[key]


def _interfaces(fe: FERotor, nodes: tuple[int, ...]) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
    """The interfaces an "auto" reduction tries, as ``(extra x, y nodes, tilted nodes)``, smallest first.

    The x, y of the interface nodes alone; with the x, y of the bearings'
    nodes (a bearing whose coefficients change with the speed then acts on
    physical DOFs, not on modes computed with its top-speed stiffness); with
    the tilts of every disk node and interface node (a disk with a large
    polar inertia tilts under its gyroscopic moment); and with the bearing
    nodes' tilts too.
    """
    disks = {int(d.n) for d in getattr(fe.rotor, "disk_elements", ())}
    bearings = tuple(sorted({b.node for b in fe.bearings if b.linked is None} - set(nodes)))
    tilted = tuple(sorted(disks | set(nodes)))
    return [
        ((), ()),
        (bearings, ()),
        (bearings, tilted),
        (bearings, tuple(sorted(set(tilted) | set(bearings)))),
    ]


def _reduce(cfg: Any, key, assemble) -> Reduction:
    from rubdyn.config.system import reference_scales
    from rubdyn.model.reduction import craig_bampton

    model = cfg.rotor_model
    fe = read_rotor(model.ross)
    method = model.method
    nodes = interface_nodes(cfg)
    if method == "none":
        empty = np.zeros(0)
        return Reduction(
            method,
            model.tolerance,
            None,
            fe.n_dof,
            fe.n_dof,
            fe.n_dof,
            0,
            (),
            0.0,
            "",
            empty,
            empty,
            empty,
            model.max_size,
        )
    check, criticals = _check(cfg, key, assemble)
    first = check.D.shape[1] - fe.n_dof
    tags = tuple(model.bearings_to)
    M, K, _ = fe.matrices(model.top_speed * RPM_TO_RAD_PER_S, without=tags)

    def embed(T: np.ndarray) -> np.ndarray:
        Ta = np.zeros((first + T.shape[0], first + T.shape[1]))
        Ta[:first, :first] = np.eye(first)
        Ta[first:, first:] = T
        return Ta

    def verdict(layout: Layout, err: np.ndarray) -> Reduction:
        per_node = err.max(axis=0)
        worst = int(np.argmax(per_node))
        at = np.array([err[np.argmin(np.abs(check.speeds - wc))].max() for wc in criticals])
        block = _block(
            model.ross, nodes, tuple(model.bearings_to.items()), model.top_speed, *reference_scales(cfg), layout
        )
        return Reduction(
            method,
            model.tolerance,
            layout,
            block.size,
            fe.n_dof,
            block.basis.interface.size,
            block.basis.n_modes,
            tuple(node_name(k) for k in layout.rotations),
            float(per_node[worst]),
            check.names[worst],
            check.speeds,
            criticals,
            at,
            model.max_size,
        )

    if method == "cutoff":
        layout = Layout(model.cutoff_hz, MAX_MODES, (), True)
        Ta = embed(_block_of_layout(cfg, layout).basis.T)
        return verdict(layout, check.on(Ta).errors(Ta.shape[1]))
    least = 0
    if model.cutoff is not None:
        least = craig_bampton(M, K, interface_indices(fe, nodes, ()), model.cutoff, None).n_modes
    best = None
    for extra, rotations in _interfaces(fe, nodes):
        xy = tuple(sorted(set(nodes) | set(extra)))
        basis = craig_bampton(M, K, interface_indices(fe, xy, rotations), np.inf, None)
        most = min(basis.n_modes, model.max_size - basis.interface.size)
        if most < 0:
            continue
        projected = check.on(embed(basis.T))
        target = CHECK_MARGIN * model.tolerance
        m, err = _fewest_modes(projected, first + basis.interface.size, min(least, most), most, target)
        size, e = basis.interface.size + m, float(err.max())
        met = e <= target and projected.frequency_error(first + basis.interface.size + m) <= FREQUENCY_SHARE * target
        rank = (not met, size if met else e)
        if best is None or rank < best[0]:
            best = (rank, Layout(np.inf, m, rotations, extra=extra), err)
    if best is None:
        raise ConfigError(f"rotor_model.max_size: {model.max_size} is smaller than the interface; give more")
    _, layout, err = best
    return verdict(layout, err)


def _fewest_modes(projected, first: int, least: int, most: int, tolerance: float) -> tuple[int, np.ndarray]:
    """The fewest modes ``m`` in ``[least, most]`` whose error meets ``tolerance`` (doubling, then bisection).

    ``first`` counts the coordinates before the modes; without one that
    meets it, ``most`` and its error.
    """
    cache: dict[int, np.ndarray] = {}

    def err(m: int) -> np.ndarray:
        if m not in cache:
            cache[m] = projected.errors(first + m)
        return cache[m]

    def meets(m: int) -> bool:
        return err(m).max() <= tolerance and projected.frequency_error(first + m) <= FREQUENCY_SHARE * tolerance

    below, m, step = None, least, 1
    while not meets(m) and m < most:
        below, m, step = m, min(m + step, most), 2 * step
    if meets(m) and below is not None:
        while m - below > 1:
            mid = (below + m) // 2
            below, m = (below, mid) if meets(mid) else (mid, m)
    return m, err(m)
