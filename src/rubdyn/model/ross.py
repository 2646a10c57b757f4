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
from typing import Any

import numpy as np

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
        if basis.n_modes == 0 and basis.T.shape[0] > interface.size:
            raise ConfigError(
                f"rotor_model.cutoff: {cutoff:g} Hz keeps no fixed-interface mode (the lowest is "
                f"{basis.dropped:.4g} Hz); give a cutoff above it"
            )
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


#: the default speed table of a ROSS rotor's linear part: this many speeds from rest to
#: `TABLE_SPAN` times the top speed (linear interpolation in between, docs/theory.md §15)
TABLE_NODES = 65
TABLE_SPAN = 1.5


def table_speeds(cfg: Any) -> np.ndarray:
    """The default normalised speeds at which a ROSS rotor's ``K(Omega)``, ``C(Omega) + Omega G`` are tabulated."""
    from rubdyn.config.units import rpm_to_speed

    return np.linspace(0.0, TABLE_SPAN * rpm_to_speed(cfg, cfg.rotor_model.top_speed), TABLE_NODES)
