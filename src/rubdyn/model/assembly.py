"""A general rotor/stator system as plain arrays: what the solvers need from any model (docs/theory.md §14).

An `Assembly` is the linear structure ``M q'' + C q' + K q = Omega^2 (a cos + b sin)``
with its degrees of freedom named, and the contact stations that act on it.
Each `Station` names the two degrees of freedom pairs (x, y) between which
its gap of eq. 1 is measured: a rotor node and a static node. The built-in
``rotor-stator`` and ``coupled`` formulations and every general config are
assembled into one; `rubdyn.model.system.build` turns it into the arrays of
the compiled solvers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Station:
    """One contact station: its gap (eq. 1) between a rotor and a static node, and its contact law (§4).

    ``rotor_dofs`` and ``static_dofs`` are the indices ``(x, y)`` of the two
    nodes' displacements in ``q``. ``rotor_offset`` turns with the shaft
    (``eps_r``); ``static_offset`` is fixed (``eps_s``, which also carries the
    relative static deflection under steady loads). The law options are those
    of `rubdyn.config.schema.Contact`.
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


@dataclass(frozen=True)
class Assembly:
    """The assembled linear system, its named degrees of freedom and its contact stations.

    ``dof_names[i]`` names ``q[i]`` (``"<node>_x"``, ``"<node>_y"``, or a wing
    mode's modal coordinate). ``node_dofs`` maps each node with degrees of
    freedom to its ``(x, y)`` indices; ``node_maps`` maps every node (mount
    points included) to the ``2 x n`` matrix giving its ``(x, y)``
    displacement from ``q``. ``static_state`` is the static equilibrium of
    the linear structure under the steady loads (zero without loads).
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
