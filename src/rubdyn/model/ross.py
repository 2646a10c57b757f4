"""A ROSS finite-element rotor as rubdyn's linear matrices (docs/theory.md §15).

ROSS (``ross-rotordynamics``, the optional extra ``rubdyn[ross]``) builds the
shaft, disk and bearing elements and assembles them; this module only reads
its assembled matrices. ROSS 2.x carries six degrees of freedom per node,
``(x, y, z, alpha, beta, theta)``; its linear shaft, disk and bearing
elements do not couple the axial ``z`` and torsional ``theta`` motion to the
lateral one (`FERotor.uncoupled` measures it), so rubdyn keeps the lateral
four, ``(x, y, alpha, beta)`` per node, in node order.

The matrices stay in SI (kg, N/m, N s/m, m, rad); `FERotor.matrices` gives
``K(Omega)`` and ``C(Omega) + Omega G`` at a shaft speed in rad/s, the
bearings' coefficients taken at that speed as ROSS interpolates them.
Bearings that a config mounts on a casing node are left out of these
matrices and read one by one (`FERotor.bearing`).
"""

from __future__ import annotations

import contextlib
import importlib
import os
import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from rubdyn.errors import ConfigError

#: the lateral degrees of freedom of a ROSS node kept by rubdyn, in this order
LATERAL = ("x", "y", "alpha", "beta")
#: the degrees of freedom of a ROSS 2.x node (`Rotor.number_dof`)
ROSS_DOFS = ("x", "y", "z", "alpha", "beta", "theta")
INSTALL_HINT = "pip install 'rubdyn[ross]'"
#: the name of ROSS node ``k`` in a config (contact stations, unbalances)
NODE_PREFIX = "shaft_"


def import_ross() -> Any:
    """The ``ross`` package, imported quietly; a ConfigError with the install line if it is missing.

    Its dependency ccp prints a notice about the optional REFPROP library on
    the process's standard output and error streams and warns about it; both
    are silenced here (file descriptors 1 and 2 redirected for the import).
    """
    try:
        with warnings.catch_warnings(), _quiet_descriptors():
            warnings.simplefilter("ignore")
            return importlib.import_module("ross")
    except ImportError as exc:
        raise ConfigError(
            f"a [rotor_model] needs the ROSS package ({exc.name or 'ross'} is not installed): {INSTALL_HINT}"
        ) from None


@contextlib.contextmanager
def _quiet_descriptors():
    """Redirect the process's file descriptors 1 and 2 to the null device for the duration."""
    saved = []
    with open(os.devnull, "w") as null:
        try:
            for fd in (1, 2):
                try:
                    saved.append((fd, os.dup(fd)))
                    os.dup2(null.fileno(), fd)
                except OSError:
                    continue
            yield
        finally:
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)


def node_name(node: int) -> str:
    """The config name of ROSS node ``node``: ``shaft_<node>``."""
    return f"{NODE_PREFIX}{node}"


def parse_node(name: str) -> int | None:
    """The ROSS node number of a name ``shaft_<k>``, or ``None`` if the name has not that form."""
    if not name.startswith(NODE_PREFIX):
        return None
    tail = name[len(NODE_PREFIX) :]
    return int(tail) if tail.isdigit() else None


@dataclass(frozen=True)
class FEBearing:
    """A ROSS bearing element: its tag, node, the lateral indices it acts on, and the element itself."""

    tag: str
    node: int
    linked: int | None
    rows: np.ndarray  # local rows of the element's matrices kept (lateral)
    dofs: np.ndarray  # their indices in the lateral model
    element: Any

    def coefficients(self, speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The element's lateral ``K``, ``C`` and ``M`` at ``speed`` (rad/s), as ROSS interpolates them."""
        r = np.ix_(self.rows, self.rows)
        return (
            np.asarray(self.element.K(speed), dtype=float)[r],
            np.asarray(self.element.C(speed), dtype=float)[r],
            np.asarray(self.element.M(speed), dtype=float)[r],
        )


@dataclass(frozen=True)
class FERotor:
    """The lateral matrices of a ROSS rotor, in SI, with its bearings kept apart.

    ``M``, ``K0``, ``C0`` and ``G`` are the speed-independent parts
    (shaft and disk elements, plus bearing masses taken at speed 0); each
    bearing adds its ``K(Omega)``, ``C(Omega)``. ``nodes`` are the ROSS node
    numbers and ``positions`` their axial coordinates (m); DOF ``4 k + j``
    is `LATERAL` ``[j]`` of ``nodes[k]``.
    """

    rotor: Any
    nodes: tuple[int, ...]
    positions: np.ndarray
    M: np.ndarray
    K0: np.ndarray
    C0: np.ndarray
    G: np.ndarray
    bearings: tuple[FEBearing, ...]
    keep: np.ndarray  # the ROSS global DOF index of each lateral DOF
    uncoupled: float  # the largest |entry| coupling lateral to axial/torsional DOFs, relative to each matrix's largest

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def dof_names(self) -> tuple[str, ...]:
        return tuple(f"{node_name(n)}_{d}" for n in self.nodes for d in LATERAL)

    def index(self, node: int) -> int:
        """The lateral index of ``x`` of ROSS node ``node`` (``y``, ``alpha``, ``beta`` follow)."""
        return 4 * self.nodes.index(node)

    def bearing_by_tag(self, tag: str) -> FEBearing:
        for b in self.bearings:
            if b.tag == tag:
                return b
        raise KeyError(tag)

    def matrices(self, speed: float, without: tuple[str, ...] = ()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``M``, ``K(Omega)``, ``C(Omega) + Omega G`` at ``speed`` (rad/s), the bearings tagged ``without`` left out."""
        M, K, C = self.M.copy(), self.K0.copy(), self.C0 + speed * self.G
        for b in self.bearings:
            if b.tag in without:
                continue
            kb, cb, mb = b.coefficients(speed)
            ix = np.ix_(b.dofs, b.dofs)
            K[ix] += kb
            C[ix] += cb
            M[ix] += mb - b.coefficients(0.0)[2]
        return M, K, C


def _lateral_index(rotor: Any) -> np.ndarray:
    per = int(rotor.number_dof)
    if per != len(ROSS_DOFS):
        raise ConfigError(
            f"ROSS rotor: {per} degrees of freedom per node; rubdyn reads ROSS 2.x rotors with "
            f"{len(ROSS_DOFS)} ({', '.join(ROSS_DOFS)})"
        )
    local = [ROSS_DOFS.index(d) for d in LATERAL]
    n_nodes = int(rotor.ndof) // per
    return np.array([per * k + j for k in range(n_nodes) for j in local])


def from_rotor(rotor: Any) -> FERotor:
    """The `FERotor` of a ``ross.Rotor`` (its elements and assembly are ROSS's own)."""
    keep = _lateral_index(rotor)
    n_nodes = int(rotor.ndof) // int(rotor.number_dof)
    drop = np.setdiff1d(np.arange(int(rotor.ndof)), keep)
    position = {int(n): float(p) for n, p in zip(rotor.nodes, rotor.nodes_pos)}
    nodes = tuple(range(n_nodes))
    positions = np.array([position.get(n, np.nan) for n in nodes])
    lateral = {int(g): i for i, g in enumerate(keep)}
    bearings = []
    M0 = np.asarray(rotor.M0, dtype=float).copy()
    for elm in rotor.bearing_elements:
        idx = list(elm.dof_global_index.values())
        rows = np.array([i for i, g in enumerate(idx) if int(g) in lateral])
        dofs = np.array([lateral[int(idx[i])] for i in rows])
        b = FEBearing(str(elm.tag), int(elm.n), getattr(elm, "n_link", None), rows, dofs, elm)
        M0[np.ix_(idx, idx)] += np.asarray(elm.M(0.0), dtype=float)
        bearings.append(b)
    full = {
        "M": M0,
        "K": np.asarray(rotor.K0, float),
        "C": np.asarray(rotor.C0, float),
        "G": np.asarray(rotor.G0, float),
    }
    coupling = 0.0
    for A in full.values():
        scale = float(np.max(np.abs(A))) or 1.0
        if drop.size:
            coupling = max(coupling, float(np.max(np.abs(A[np.ix_(keep, drop)]))) / scale)
    for elm in rotor.bearing_elements:
        idx = np.array(list(elm.dof_global_index.values()))
        for fn in (elm.K, elm.C):
            A = np.asarray(fn(0.0), dtype=float)
            lat = np.isin(idx, keep)
            if (~lat).any() and lat.any():
                scale = float(np.max(np.abs(A))) or 1.0
                coupling = max(coupling, float(np.max(np.abs(A[np.ix_(lat, ~lat)]))) / scale)
    sub = np.ix_(keep, keep)
    return FERotor(
        rotor=rotor,
        nodes=nodes,
        positions=positions,
        M=full["M"][sub],
        K0=full["K"][sub],
        C0=full["C"][sub],
        G=full["G"][sub],
        bearings=tuple(bearings),
        keep=keep,
        uncoupled=coupling,
    )


def load_rotor(path: str | Path) -> Any:
    """A ``ross.Rotor`` from a file ROSS saved (``Rotor.save``); a ConfigError naming the file if it does not load."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"rotor_model.ross: {p}: file not found")
    rs = import_ross()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rotor = rs.Rotor.load(str(p))
    except Exception as exc:  # ROSS raises what its TOML reader and element constructors raise
        raise ConfigError(
            f"rotor_model.ross: {p}: not a rotor ROSS can load ({type(exc).__name__}: {str(exc)[:120]})"
        ) from None
    if not hasattr(rotor, "shaft_elements") or not rotor.shaft_elements:
        raise ConfigError(f"rotor_model.ross: {p}: ROSS loaded no shaft elements")
    return rotor


@lru_cache(maxsize=8)
def _cached(path: str, mtime_ns: int) -> FERotor:
    return from_rotor(load_rotor(path))


def read_rotor(path: str | Path) -> FERotor:
    """The `FERotor` of a ROSS rotor file, cached by path and modification time (the same file is read once)."""
    p = Path(path).resolve()
    if not p.is_file():
        raise ConfigError(f"rotor_model.ross: {p}: file not found")
    return _cached(str(p), p.stat().st_mtime_ns)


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

    def full_index(self, name: str) -> tuple[int, int]:
        """The full lateral indices of ``x``, ``y`` of shaft node ``name``."""
        i = self.fe.index(parse_node(name))
        return i, i + 1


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


def reduced_block(cfg: Any, reduce: bool = True, cutoff_hz: float | None = None, max_modes: int | None = None):
    """The `RotorBlock` of a config's ``[rotor_model]`` (Craig-Bampton reduced unless ``reduce=False``).

    The basis is built from the stiffness at the top speed (`RotorModel.top_speed`).
    """
    from rubdyn.config.system import reference_scales

    model = cfg.rotor_model
    m_ref, k_ref = reference_scales(cfg)
    cutoff = model.cutoff_hz if cutoff_hz is None else cutoff_hz
    mapped = tuple((tag, static) for tag, static in model.bearings_to.items())
    return _block(model.ross, interface_nodes(cfg), mapped, cutoff, model.top_speed, m_ref, k_ref, reduce, max_modes)


RPM_TO_RAD_PER_S = 2.0 * np.pi / 60.0


@lru_cache(maxsize=32)
def _block(path, nodes, mapped, cutoff, top_rpm, m_ref, k_ref, reduce, max_modes) -> RotorBlock:
    from rubdyn.config.rotor_model import MAX_MODES
    from rubdyn.model.reduction import Basis, craig_bampton

    fe = read_rotor(path)
    interface = np.array([fe.index(k) + j for k in nodes for j in (0, 1)], dtype=int)
    tags = tuple(tag for tag, _ in mapped)
    if reduce:
        M, K, _ = fe.matrices(top_rpm * RPM_TO_RAD_PER_S, without=tags)
        basis = craig_bampton(M, K, interface, cutoff, MAX_MODES if max_modes is None else max_modes)
        names = tuple(f"{node_name(k)}_{a}" for k in nodes for a in "xy")
        names += tuple(f"{NODE_PREFIX}mode_{j + 1}" for j in range(basis.n_modes))
        local = {node_name(k): (2 * i, 2 * i + 1) for i, k in enumerate(nodes)}
    else:
        n = fe.n_dof
        basis = Basis(np.eye(n), np.arange(n), np.zeros(0), np.inf)
        names = fe.dof_names
        local = {node_name(k): (fe.index(k), fe.index(k) + 1) for k in nodes}
    shaft = {tag: node_name(fe.bearing_by_tag(tag).node) for tag in tags}
    return RotorBlock(fe, basis, names, local, tuple((tag, shaft[tag], static) for tag, static in mapped), m_ref, k_ref)


def unbalance_responses(cfg: Any, speeds: np.ndarray, reduce: bool = True) -> np.ndarray:
    """The linear (no contact) unbalance response ``X`` of every station's rotor node, ``(speed, station, 2)``.

    ``X`` is the complex amplitude of ``(x, y)`` (normalised, mm) with the rotor
    at each speed (``K(Omega)``, ``C(Omega) + Omega G``), reduced or not.
    """
    from rubdyn.model.assembly import assemble_at

    out = np.zeros((len(speeds), len(cfg.stations), 2), dtype=complex)
    for j, w in enumerate(speeds):
        a = assemble_at(cfg, float(w), reduce=reduce)
        X = np.linalg.solve(a.K - w * w * a.M + 1j * w * a.C, w * w * (a.a - 1j * a.b))
        for k, st in enumerate(cfg.stations.values()):
            out[j, k] = a.node_maps[st.rotor] @ X
    return out


def reduction_error(cfg: Any, speeds: np.ndarray) -> dict[str, float]:
    """Per station: the largest ``|X_reduced - X_full|`` over ``speeds``, relative to the largest ``|X_full|``.

    The unbalance response of the station's rotor node with the Craig-Bampton
    basis against every lateral DOF kept (`unbalance_responses`).
    """
    red = unbalance_responses(cfg, speeds, reduce=True)
    full = unbalance_responses(cfg, speeds, reduce=False)
    out = {}
    for k, name in enumerate(cfg.stations):
        scale = float(np.abs(full[:, k]).max())
        out[name] = float(np.abs(red[:, k] - full[:, k]).max() / scale) if scale > 0 else 0.0
    return out


#: the default speed table of a ROSS rotor's linear part: this many speeds from rest to
#: `TABLE_SPAN` times the top speed (linear interpolation in between, docs/theory.md §15)
TABLE_NODES = 65
TABLE_SPAN = 1.5


def table_speeds(cfg: Any) -> np.ndarray:
    """The default normalised speeds at which a ROSS rotor's ``K(Omega)``, ``C(Omega) + Omega G`` are tabulated."""
    from rubdyn.config.units import rpm_to_speed

    return np.linspace(0.0, TABLE_SPAN * rpm_to_speed(cfg, cfg.rotor_model.top_speed), TABLE_NODES)


def system_for(cfg: Any, speeds) -> Any:
    """`rubdyn.model.system.build`, a ROSS rotor's linear part tabulated at exactly ``speeds``.

    A sweep evaluates the bearings and gyroscopic terms at each of its
    speeds (the table's nodes, where the interpolation is exact), a
    fixed-speed run at its one speed. Without ``[rotor_model]`` it is ``build(cfg)``.
    """
    from rubdyn.model import system as model

    if cfg.formulation != "general" or cfg.rotor_model is None:
        return model.build(cfg)
    from rubdyn.model.assembly import assemble_table

    return model.from_assembly("general", assemble_table(cfg, np.atleast_1d(np.asarray(speeds, dtype=float))))
