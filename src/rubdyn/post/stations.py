"""Outputs of a general system per contact station and per named node (docs/theory.md §14).

A general system (``formulation = "general"``) has named nodes and any number
of contact stations; its results carry a ``station`` dimension (gap, contact,
normal and contact force, rub torque) and a ``node`` dimension (displacement
and velocity of every node, mount points included). The built-in
formulations keep their fixed variables (``rotor_x`` .. ``normal_force``) and
never get these dimensions.

Which station the scalar summaries describe: the one that rubs hardest, i.e.
with the largest maximum normal force over the window; between equal forces
(none touching at all among them) the one in contact longest, then the first
in the config. The regime, the whirl, the spectral lines and the ``rotor_*`` /
``stator_*`` amplitudes of a general system are those of this station's rotor
and static node (`hardest_station`); if no station touches it is the first
station.
"""

from __future__ import annotations

import numpy as np

from rubdyn import model
from rubdyn.model.assembly import rest_gap
from rubdyn.model.parameters import (  # noqa: F401  (imported from here by former users)
    P_ERX,
    P_ERY,
    P_ESX,
    P_ESY,
    P_H,
    P_RADIUS,
    P_RX,
    P_RY,
    P_SX,
    P_SY,
)
from rubdyn.model.system import System

GENERAL = "general"
#: per-station numbers of a window (`station_metrics`), each an array over the stations
STATION_METRICS = (
    "station_gap_max",
    "station_gap_rms",
    "station_contact_fraction",
    "station_normal_force_max",
    "station_rub_torque_max",
)
#: per-node numbers of a window (`node_amplitudes`), each an array over the nodes
NODE_METRICS = ("node_max", "node_rms")
TITLES = {
    "station_gap_max": "max |d| (eq. 1) at the station",
    "station_gap_rms": "rms |d| (eq. 1) at the station",
    "station_contact_fraction": "share of the window in contact at the station",
    "station_normal_force_max": "largest radial normal force at the station",
    "station_rub_torque_max": "largest |rub torque| R f_t at the station",
    "node_max": "max |x + i y| of the node",
    "node_rms": "rms |x + i y| of the node",
}


def is_general(system: System) -> bool:
    """Whether ``system`` is a general system, whose outputs are per station and per node."""
    return system.formulation == GENERAL


def node_maps(system: System) -> dict[str, np.ndarray]:
    """Node name -> ``2 x n`` matrix giving the node's ``(x, y)`` displacement from ``q``.

    The system's own maps (`rubdyn.model.assembly.Assembly.node_maps`, mount
    points included) if it has them; otherwise one node per pair of DOF names
    ``<node>_x``, ``<node>_y``, in the order of the DOFs.
    """
    if system.node_maps:
        return {name: np.asarray(m, dtype=float).reshape(2, system.n_dof) for name, m in system.node_maps.items()}
    names = system.dof_names
    index = {name: i for i, name in enumerate(names)}
    maps: dict[str, np.ndarray] = {}
    for name in names:
        if not name.endswith("_x") or f"{name[:-2]}_y" not in index:
            continue
        m = np.zeros((2, system.n_dof))
        m[0, index[name]] = 1.0
        m[1, index[f"{name[:-2]}_y"]] = 1.0
        maps[name[:-2]] = m
    return maps


def node_motion(system: System, record: np.ndarray) -> dict[str, np.ndarray]:
    """Displacement and velocity ``x, y`` of every node along ``record`` (``time x node`` arrays)."""
    maps = node_maps(system)
    n = system.n_dof
    stack = np.array(list(maps.values())).reshape(len(maps), 2, n)
    pos = np.einsum("kan,tn->atk", stack, record[:, :n]) if len(maps) else np.zeros((2, record.shape[0], 0))
    vel = np.einsum("kan,tn->atk", stack, record[:, n : 2 * n]) if len(maps) else np.zeros((2, record.shape[0], 0))
    return {
        "names": np.array(list(maps), dtype=object),
        "displacement_x": pos[0],
        "displacement_y": pos[1],
        "velocity_x": vel[0],
        "velocity_y": vel[1],
    }


def rub_torque(system: System, rec: dict[str, np.ndarray]) -> np.ndarray:
    """Friction torque on the rotor at each station, ``R f_t`` (``time x station``; positive: braking).

    ``f_t = Im(conj(d) f_c)/|d|`` is the component of the contact force
    ``f_c`` (eq. 3, eq. 20) along the forward tangent ``i d/|d|``: the friction
    force, which the rotor feels as ``-f_t`` at its surface of radius
    ``R = contact.radius`` (docs/theory.md §4.4). Zero out of contact.
    """
    dx, dy = rec["gap_x"], rec["gap_y"]
    fx, fy = rec["force_x"], rec["force_y"]
    size = np.hypot(dx, dy)
    with np.errstate(invalid="ignore", divide="ignore"):
        tangential = np.where(size > 0.0, (dx * fy - dy * fx) / size, 0.0)
    return tangential * model.friction_radius(system.stations)[None, :]


def station_metrics(system: System, rec: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per-station numbers of a window from its `rubdyn.model.system.contact_record` (``time x station``)."""
    gap = np.hypot(rec["gap_x"], rec["gap_y"])
    torque = np.abs(rub_torque(system, rec))
    return {
        "station_gap_max": gap.max(axis=0),
        "station_gap_rms": np.sqrt(np.mean(gap * gap, axis=0)),
        "station_contact_fraction": rec["contact"].mean(axis=0).astype(float),
        "station_normal_force_max": rec["normal_force"].max(axis=0),
        "station_rub_torque_max": torque.max(axis=0),
    }


def node_amplitudes(system: System, record: np.ndarray) -> dict[str, np.ndarray]:
    """``max`` and ``rms`` of ``|x + i y|`` of every node over a window."""
    motion = node_motion(system, record)
    a = np.hypot(motion["displacement_x"], motion["displacement_y"])
    return {"node_max": a.max(axis=0), "node_rms": np.sqrt(np.mean(a * a, axis=0))}


def empty_metrics(system: System) -> dict[str, np.ndarray]:
    """The per-station and per-node numbers of a window that has none (a run that failed): NaN."""
    n_nodes = len(node_maps(system))
    out = {key: np.full(system.n_stations, np.nan) for key in STATION_METRICS}
    out.update({key: np.full(n_nodes, np.nan) for key in NODE_METRICS})
    return out


def hardest_station(normal_force_max: np.ndarray, contact_fraction: np.ndarray) -> int:
    """The station that rubs hardest: largest max normal force, then longest in contact, then the first."""
    force = np.nan_to_num(np.asarray(normal_force_max, dtype=float), nan=-np.inf)
    share = np.nan_to_num(np.asarray(contact_fraction, dtype=float), nan=-np.inf)
    # lexsort sorts by the last key first; stable, so the first station wins a full tie
    order = np.lexsort((np.arange(force.size), -share, -force))
    return int(order[0]) if force.size else 0


def station_dofs(system: System, k: int) -> tuple[int, int, int, int]:
    """The indices in ``q`` of station ``k``'s rotor node ``x, y`` and static node ``x, y``."""
    return model.station_dofs(system.stations[k])


def _node_at(maps: dict[str, np.ndarray], x: int, y: int) -> str:
    """The node whose displacement is exactly ``(q[x], q[y])``: the node of a station's DOF pair."""
    for name, m in maps.items():
        if m[0, x] == 1.0 and m[1, y] == 1.0 and np.count_nonzero(m) == 2:
            return name
    return ""


def station_coords(system: System) -> dict[str, tuple]:
    """The ``station`` coordinate of a general system with each station's nodes, clearance and radius."""
    maps = node_maps(system)
    dofs = [station_dofs(system, k) for k in range(system.n_stations)]
    return {
        "station": ("station", list(system.station_names), {"long_name": "contact station"}),
        "rotor_node": ("station", [_node_at(maps, rx, ry) for rx, ry, _, _ in dofs]),
        "static_node": ("station", [_node_at(maps, sx, sy) for _, _, sx, sy in dofs]),
        "clearance": ("station", model.clearance(system.stations).copy(), {"long_name": "clearance h"}),
        "radius": ("station", model.friction_radius(system.stations), {"long_name": "rotor radius R"}),
        **rest_coords(system),
    }


def rest_coords(system: System) -> dict[str, tuple]:
    """Each station at the static equilibrium (docs/theory.md §14, eq. 38): its gap at shaft angle 0 and over a turn.

    At rest ``q = 0`` (``q`` is measured from the static equilibrium), so the
    gap of eq. 1 is ``eps_r e^{i phi} - eps_s_eff``, whose largest modulus
    over a turn is ``|eps_r| + |eps_s_eff|``; a station touches at rest where
    that reaches the clearance.
    """
    rows = system.stations
    eps_r, eps_s = model.offsets(rows)
    rest, largest = rest_gap(eps_r, eps_s)
    return {
        "rest_gap_x": ("station", rest.real, {"long_name": "gap d (eq. 1) at the static equilibrium, shaft angle 0"}),
        "rest_gap_y": ("station", rest.imag),
        "rest_gap_max": ("station", largest, {"long_name": "largest |d| at the static equilibrium over a turn"}),
        "touches_at_rest": ("station", largest >= model.clearance(rows), {"long_name": "the station touches at rest"}),
    }


def static_displacements(system: System) -> dict[str, tuple]:
    """The ``node`` coordinates of every node's static displacement under the steady loads (eq. 38)."""
    maps = node_maps(system)
    q0 = system.static_state if system.static_state is not None else np.zeros(system.n_dof)
    values = np.array([maps[name] @ q0 for name in maps]).reshape(len(maps), 2)
    return {
        "static_x": ("node", values[:, 0], {"long_name": "static displacement under the steady loads"}),
        "static_y": ("node", values[:, 1]),
    }
