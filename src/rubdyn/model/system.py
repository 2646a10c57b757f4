"""The physics: the three formulations as one real system (docs/theory.md §2).

Every formulation is written as

    M q'' + C q' + K q = Omega^2 (a cos(Omega t) + b sin(Omega t)) + B f_c(q, q', t)

with ``q = [rotor x, rotor y, stator x, stator y, (wing y)]`` in normalised
units (``m_r = k_r = omega_r = 1``), real linear matrices ``M, C, K``, the
unbalance load ``a, b`` and the contact force ``f_c = (1 + i mu) f_n`` of
eq. 1-3 entering through ``B`` (minus on the rotor, plus on the stator).
The first-order state is ``[q, q']``. Time integration (`rhs`), harmonic
balance and modal analysis (`linear_matrices`, `modes`) all use these
matrices and the one compiled contact law of `rubdyn.model.contact`; nothing
else in the package writes the equations again. The layout of the compiled
parameter vector is `rubdyn.model.parameters`, the shaft's speed profile
`rubdyn.model.shaft`, the linear modes `rubdyn.model.modal`.

- ``rotor-stator``: eq. 6-7.
- ``paper``: eq. 8-13 as printed, made well-posed: rows 2 and 4 are eq. 6-7 for
  ``u = r - i w`` and the wing is a linear oscillator driven by the vertical
  unbalance force alone (so the relative motion is exactly ``rotor-stator``).
- ``coupled``: the supports move with the wing, which carries their reactions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numba as nb
import numpy as np

from rubdyn.config.schema import Config
from rubdyn.errors import ConfigError
from rubdyn.model.assembly import Assembly, Station, assemble, assemble_table, builtin_supports, preset
from rubdyn.model.contact import (
    contact_force_cs,
    contact_series,
    contact_torque_cs,
    gap_cs,
    gap_series,
    gap_velocity_cs,
)
from rubdyn.model.jit import KERNEL, KERNEL_INLINE
from rubdyn.model.laws import LAWS, law_of
from rubdyn.model.laws.rub import (  # noqa: F401  (the rub's names and predicate, imported from here by former users)
    P_CC,
    P_EXP,
    P_KC,
    P_MU,
    P_NOPULL,
    P_OPTIONS,
    P_RADIUS,
    P_SLIDING,
    P_VREG,
    paper_law,
)
from rubdyn.model.laws.station import offsets, station_dofs
from rubdyn.model.parameters import (
    N_PAR,
    P_ERX,
    P_ERY,
    P_ESX,
    P_ESY,
    P_H,
    P_INERTIA,
    P_LAW,
    P_PROFILE,
    P_RX,
    P_RY,
    P_SX,
    P_SY,
    PROFILE_CONSTANT,
    PROFILE_FREE,
)
from rubdyn.model.shaft import free_torque, release_fraction, shaft_state, speed_at
from rubdyn.model.tables import pack_rows, pack_tables, system_at_speed

#: columns of the compiled drive array ``frc`` (`System.drive`): ``M^-1 [a | b]``, then ``[a | b]`` from ``F_LOAD``,
#: then the same four of the change that a blade release makes (eq. 50) from ``F_RELEASE``
F_LOAD, F_RELEASE, N_DRIVE = 2, 4, 8
ORBIT_SAMPLES = 256  # phases of a period at which a linear orbit is tested for contact
DOF_NAMES = ("rotor_x", "rotor_y", "stator_x", "stator_y", "wing_y")
WING = DOF_NAMES.index("wing_y")
UNBOUNDED_WING = (
    "the wing is at an undamped resonance: it has no bounded steady state and its amplitude grows without "
    "bound (the window shows it so far; the regime is that of the motion relative to the wing)"
)


def planes_of(names) -> tuple[tuple[int, int], ...]:
    """``(x, y)`` index pairs of the DOF ``names`` that are a node's ``<node>_x`` followed by its ``<node>_y``."""
    return tuple(
        (i, i + 1) for i in range(len(names) - 1) if names[i].endswith("_x") and names[i + 1] == names[i][:-2] + "_y"
    )


class SystemArrays(NamedTuple):
    """What the compiled solvers take as ``system`` (a numba named tuple): see `System`."""

    lin: np.ndarray
    cols: np.ndarray
    frc: np.ndarray
    cin: np.ndarray
    stations: np.ndarray
    speeds: np.ndarray


@dataclass(frozen=True)
class System:
    """The linear matrices and contact data of one config, ready for the solvers.

    ``lin = -M^-1 [K | C]``, ``frc = M^-1 [a | b]``, ``cin = M^-1 B`` are what
    the compiled right-hand side multiplies; it takes ``lin`` packed by rows
    (`pack_rows`: ``lin_values``, ``lin_cols``), so that its cost grows with
    the couplings a DOF has, not with the size of the system. ``stations`` holds one parameter
    row (`rubdyn.model.parameters`) per contact station; station ``k``'s force
    enters through columns ``2k, 2k + 1`` of ``B`` (minus at its rotor node,
    plus at its static node, docs/theory.md §14). ``par`` is the first row,
    which also carries the speed profile every row shares.
    """

    formulation: str
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    B: np.ndarray
    a: np.ndarray
    b: np.ndarray
    lin: np.ndarray
    frc: np.ndarray
    cin: np.ndarray
    stations: np.ndarray
    steady_projection: np.ndarray
    lin_values: np.ndarray
    lin_cols: np.ndarray
    names: tuple[str, ...] = DOF_NAMES
    station_names: tuple[str, ...] = ("contact",)
    #: node name -> ``2 x n`` matrix of its ``(x, y)`` displacement from ``q`` (`rubdyn.model.assembly.Assembly`);
    #: empty: the nodes are read from the DOF names (`rubdyn.post.stations.node_maps`)
    node_maps: dict[str, np.ndarray] = field(default_factory=dict)
    #: static equilibrium ``q_0`` of the linear structure under the steady loads (eq. 38); ``q`` is measured from it
    static_state: np.ndarray | None = None
    #: the speeds at which ``lin_values`` is tabulated (one: the linear part does not change with the speed, eq. 47)
    speeds: np.ndarray = field(default_factory=lambda: np.zeros(1))
    #: what the compiled right-hand side takes as ``frc`` (`F_LOAD`, `F_RELEASE`): ``frc``, ``[a | b]``, and the
    #: change of both at a blade release (zero unless an event sets it, `rubdyn.analysis.event`)
    drive: np.ndarray | None = None

    @property
    def par(self) -> np.ndarray:
        """The first station's parameter row (with the speed profile that every row carries)."""
        return self.stations[0]

    @property
    def n_stations(self) -> int:
        return self.stations.shape[0]

    @property
    def arrays(self) -> SystemArrays:
        """``(lin, cols, frc, cin, stations, speeds)``: what the compiled solvers take as ``system`` (``lin`` packed)."""
        drive = self.drive if self.drive is not None else drive_columns(self.frc, self.a, self.b)
        return SystemArrays(self.lin_values, self.lin_cols, drive, self.cin, self.stations, self.speeds)

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def n_state(self) -> int:
        return 2 * self.M.shape[0]

    @property
    def dof_names(self) -> tuple[str, ...]:
        return self.names[: self.n_dof]

    @property
    def planes(self) -> tuple[tuple[int, int], ...]:
        """``(x, y)`` DOF index pairs of every node with both (``<node>_x``, ``<node>_y``): the planes whose whirl is classified."""
        return planes_of(self.dof_names)

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of ``[q, q']``: a velocity is its DOF's name with ``v`` before the axis (``rotor_vx``), or ``_v`` after a modal coordinate."""
        return self.dof_names + tuple(velocity_name(name) for name in self.dof_names)


def velocity_name(dof: str) -> str:
    """The state name of a DOF's velocity: ``fan_tip_x`` -> ``fan_tip_vx``, ``bending`` -> ``bending_v``."""
    node, sep, axis = dof.rpartition("_")
    if sep and axis in ("x", "y"):
        return f"{node}_v{axis}"
    return f"{dof}_v"


def linear_matrices(cfg: Config) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``M, C, K`` of the formulation without contact (normalised).

    The support stiffness and damping of rotor and stator are the nominal
    ``k_r = 1``, ``c_r``, ``k_s``, ``c_s`` times the per-axis factors
    ``stiffness_xy``, ``damping_xy``; the support terms that couple with the
    (vertical) wing are y terms and take the y factors.
    """
    gm, (kxr, kyr, cxr, cyr), (kxs, kys, cxs, cys) = builtin_supports(cfg)
    if cfg.formulation == "rotor-stator":
        return (
            np.diag([1.0, 1.0, gm, gm]),
            np.diag([cxr, cyr, cxs, cys]),
            np.diag([kxr, kyr, kxs, kys]),
        )
    gw, kw, cw = cfg.wing.mass_ratio, cfg.wing.stiffness_ratio, cfg.wing.damping
    if cfg.formulation == "paper":
        # rows 1 and 3 act on u_y = y - w (eq. 8-9 for u = r - i w)
        M = np.array(
            [
                [1.0, 0, 0, 0, 0],
                [0, 1.0, 0, 0, -1.0],
                [0, 0, gm, 0, 0],
                [0, 0, 0, gm, -gm],
                [0, 0, 0, 0, gw],
            ]
        )
        C = np.array(
            [
                [cxr, 0, 0, 0, 0],
                [0, cyr, 0, 0, -cyr],
                [0, 0, cxs, 0, 0],
                [0, 0, 0, cys, -cys],
                [0, 0, 0, 0, cw],
            ]
        )
        K = np.array(
            [
                [kxr, 0, 0, 0, 0],
                [0, kyr, 0, 0, -kyr],
                [0, 0, kxs, 0, 0],
                [0, 0, 0, kys, -kys],
                [0, 0, 0, 0, kw],
            ]
        )
        return M, C, K
    M = np.diag([1.0, 1.0, gm, gm, gw])
    C = np.array(
        [
            [cxr, 0, 0, 0, 0],
            [0, cyr, 0, 0, -cyr],
            [0, 0, cxs, 0, 0],
            [0, 0, 0, cys, -cys],
            [0, -cyr, 0, -cys, cw + cyr + cys],
        ]
    )
    K = np.array(
        [
            [kxr, 0, 0, 0, 0],
            [0, kyr, 0, 0, -kyr],
            [0, 0, kxs, 0, 0],
            [0, 0, 0, kys, -kys],
            [0, -kyr, 0, -kys, kw + kyr + kys],
        ]
    )
    return M, C, K


def _unbalance_load(cfg: Config, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``a, b`` with ``Omega^2 (a cos + b sin)`` the unbalance load ``Omega^2 eps_m e^{i Omega t}``."""
    ex, ey = cfg.rotor.unbalance
    a = np.zeros(n)
    b = np.zeros(n)
    a[0], b[0] = ex, -ey
    a[1], b[1] = ey, ex
    if cfg.formulation == "paper":
        # eq. 10/13 made well-posed: the wing feels Im(Omega^2 eps_m e^{i Omega t})
        a[4], b[4] = ey, ex
    return a, b


def _steady_projection(cfg: Config, n: int) -> np.ndarray:
    """What must settle for a steady state: the whole state, except in ``paper``.

    There the undamped wing is an independent linear oscillator whose free
    part never decays (docs/theory.md §2.1), so the check uses the motion relative to
    the wing, ``u = r - i w`` (eq. 8-9), and the wing is started on its
    forced solution instead (`initial_state`, `warm_state`).
    """
    if cfg.formulation != "paper":
        return np.eye(2 * n)
    P = np.zeros((8, 2 * n))
    for _k, (row, col) in enumerate(((0, 0), (1, 1), (2, 2), (3, 3))):
        P[row, col] = 1.0
        P[4 + row, n + col] = 1.0
    for row in (1, 3):
        P[row, 4] = -1.0
        P[4 + row, n + 4] = -1.0
    return P


def warm_state(cfg: Config, speed: float, previous: np.ndarray, system: System | None = None) -> np.ndarray:
    """Initial state at ``speed`` from the steady end state at a neighbouring speed (a sweep's warm start).

    The state is reused as it is, except that the ``paper`` wing, which is
    independent of the rub, is put on its exact forced solution at the new
    speed while rotor and stator keep their motion relative to it.
    """
    state = np.array(previous, dtype=float)
    if cfg.formulation != "paper":
        return state
    sys = system if system is not None else build(cfg)
    n = sys.n_dof
    X = linear_response(cfg, speed, sys, finite=True)
    Xw = X[4] if X is not None and _usable_start(cfg, X) else paper_wing_response(cfg, speed, sys)
    if Xw is None:  # at or next to an undamped wing resonance: leave the wing as it is
        return state
    w_new, vw_new = Xw.real, (1j * speed * Xw).real
    dw, dvw = w_new - state[4], vw_new - state[n + 4]
    state[[1, 3, 4]] += dw
    state[[n + 1, n + 3, n + 4]] += dvw
    return state


def station_row(station: Station) -> np.ndarray:
    """The compiled parameter row (`rubdyn.model.parameters`) of one contact station, constant speed.

    The geometry block here, the law's block by its module (`rubdyn.model.laws.LAWS`).
    """
    law = LAWS[station.law]
    par = np.zeros(N_PAR)
    par[P_LAW] = law.LAW_ID
    par[P_H] = station.clearance
    par[P_ERX], par[P_ERY] = station.rotor_offset
    par[P_ESX], par[P_ESY] = station.static_offset
    par[P_RX], par[P_RY] = station.rotor_dofs
    par[P_SX], par[P_SY] = station.static_dofs
    par[P_PROFILE] = PROFILE_CONSTANT
    law.fill(station, par)
    return par


def _builtin_station(cfg: Config) -> Station:
    """The one contact station of the built-in formulations: rotor DOFs 0, 1 against stator DOFs 2, 3."""
    return Station.of_law("contact", (0, 1), (2, 3), cfg.contact, cfg.rotor.offset, cfg.stator.offset)


def incidence(stations: tuple[Station, ...], n: int) -> np.ndarray:
    """``B`` (``n x 2 N``): station ``k``'s force ``(fx, fy)`` acts with minus on its rotor node, plus on its static node."""
    B = np.zeros((n, 2 * len(stations)))
    for k, st in enumerate(stations):
        for axis in range(2):
            B[st.rotor_dofs[axis], 2 * k + axis] = -1.0
            B[st.static_dofs[axis], 2 * k + axis] = 1.0
    return B


def drive_columns(frc: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The compiled drive array (`F_LOAD`, `F_RELEASE`) of a system without a blade release."""
    drive = np.zeros((frc.shape[0], N_DRIVE))
    drive[:, :F_LOAD] = frc
    drive[:, F_LOAD] = a
    drive[:, F_LOAD + 1] = b
    return drive


def from_assembly(formulation: str, assembly: Assembly, steady_projection: np.ndarray | None = None) -> System:
    """The `System` of an assembled structure and its stations (docs/theory.md §14).

    An assembly tabulated over speed (``assembly.speeds``, ``K_table``,
    ``C_table``: gyroscopic and bearing terms, eq. 47) gives one packed
    ``-M^-1 [K | C]`` per speed, on one pattern; ``lin`` is then the first.
    A structure without a station (a ROSS rotor alone) has no rub to solve: a ConfigError.
    """
    if not assembly.stations:
        raise ConfigError(
            "this analysis needs at least one contact station [contact.NAME]; a ROSS rotor without one "
            "runs `rubdyn campbell` and `rubdyn modes` only"
        )
    M, C, K, a, b = assembly.M, assembly.C, assembly.K, assembly.a, assembly.b
    n = M.shape[0]
    B = incidence(assembly.stations, n)
    Minv = np.linalg.inv(M)
    lin = -Minv @ np.hstack([K, C])
    speeds = getattr(assembly, "speeds", None)
    if speeds is None:
        speeds = np.zeros(1)
        lin_values, lin_cols = pack_rows(lin)
        lin_values = lin_values[None]
    else:
        speeds = np.asarray(speeds, dtype=float)
        tables = np.array([-Minv @ np.hstack([Kg, Cg]) for Kg, Cg in zip(assembly.K_table, assembly.C_table)])
        lin_values, lin_cols = pack_tables(tables)
        lin = tables[0]
    rows = np.array([station_row(st) for st in assembly.stations]).reshape(len(assembly.stations), N_PAR)
    return System(
        steady_projection=np.eye(2 * n) if steady_projection is None else steady_projection,
        formulation=formulation,
        M=M,
        C=C,
        K=K,
        B=B,
        a=a,
        b=b,
        lin=np.ascontiguousarray(lin),
        lin_values=lin_values,
        lin_cols=lin_cols,
        frc=np.ascontiguousarray(Minv @ np.column_stack([a, b])),
        cin=np.ascontiguousarray(Minv @ B),
        stations=np.ascontiguousarray(rows),
        names=tuple(assembly.dof_names),
        station_names=tuple(st.name for st in assembly.stations),
        node_maps=dict(assembly.node_maps),
        static_state=assembly.static_state,
        speeds=speeds,
    )


def build(cfg: Config) -> System:
    """Assemble the `System` of a config (speed-independent, docs/theory.md §14).

    A ``general`` config and the built-in ``rotor-stator`` and ``coupled``
    formulations go through the one assembler (`rubdyn.model.assembly`; the
    built-in ones as its presets). The ``paper`` formulation is not the
    assembly of a structure (§2.1) and keeps its own matrices.
    """
    if cfg.formulation == "general":
        return from_assembly("general", assemble(cfg))
    if cfg.formulation != "paper":
        assembly = preset(cfg)
        return from_assembly(cfg.formulation, assembly, _steady_projection(cfg, assembly.M.shape[0]))
    M, C, K = linear_matrices(cfg)
    n = M.shape[0]
    a, b = _unbalance_load(cfg, n)
    assembly = Assembly(M=M, C=C, K=K, a=a, b=b, stations=(_builtin_station(cfg),), dof_names=DOF_NAMES[:n])
    return from_assembly(cfg.formulation, assembly, _steady_projection(cfg, n))


def speed_dependent(cfg: Config) -> bool:
    """Whether the linear part of ``cfg`` changes with the speed (a ROSS rotor's bearings and gyroscopics, §15)."""
    return cfg.formulation == "general" and cfg.rotor_model is not None


def system_for(cfg, speeds):
    """`rubdyn.model.system.build`, a ROSS rotor's linear part tabulated at exactly ``speeds``.

    A sweep evaluates the bearings and gyroscopic terms at each of its
    speeds (the table's nodes, where the interpolation is exact), a
    fixed-speed run at its one speed. Without ``[rotor_model]`` it is ``build(cfg)``.
    """
    if not speed_dependent(cfg):
        return build(cfg)
    return from_assembly("general", assemble_table(cfg, np.atleast_1d(np.asarray(speeds, dtype=float))))


@nb.njit(**KERNEL)
def rhs(t, q, contact, omega, lin, cols, frc, cin, stations, speeds, out):
    """First-order right-hand side ``out = f(t, q)`` of eq. 37; bit ``k`` of ``contact`` selects station ``k``'s branch of eq. 2.

    ``lin``, ``cols`` are ``-M^-1 [K | C]`` packed by rows (`pack_rows`), one
    table per speed of ``speeds`` (one table: the linear part does not change
    with the speed; several: linear interpolation in the speed, eq. 47).
    `rhs_inlined` is the same function compiled inline, for the integrator's
    stage loop, where the call itself (the arrays passed as arguments) cost
    some 5 % of a run.
    The unbalance load is ``m eps_m (Omega^2 - i Omega') e^{i phi}``, the
    second derivative of the unbalance position; at constant speed the
    ``i Omega'`` (tangential) term is zero. The speed profile is read from
    the first station's row. A free shaft (docs/theory.md §16) has its phase
    and speed in the state ``[q, q', phi, Omega]`` and its acceleration from
    the torque balance (eq. 53), solved with the lateral accelerations it
    drives (`free_shaft`).
    """
    n = cols.shape[0]
    par = stations[0]
    kind = par[P_PROFILE]
    free = kind == PROFILE_FREE
    release = 0.0
    if kind == PROFILE_CONSTANT:
        wt = omega * t
        c, s, w, dw = math.cos(wt), math.sin(wt), omega, 0.0
    elif free:
        c, s, w, dw = shaft_state(t, q, omega, par)
        release = release_fraction(t, par)
    else:
        c, s, w, dw = speed_at(t, omega, par)
    w2c = w * w * c
    w2s = w * w * s
    if dw != 0.0:
        # -i Omega' e^{i phi} = Omega' (sin phi - i cos phi)
        w2c += dw * s
        w2s -= dw * c
    for i in range(n):
        out[i] = q[n + i]
    j, theta = speed_node(w, speeds)
    width = cols.shape[1]
    for i in range(n):
        acc = frc[i, 0] * w2c + frc[i, 1] * w2s
        if release != 0.0:
            acc += release * (frc[i, F_RELEASE] * w2c + frc[i, F_RELEASE + 1] * w2s)
        for k in range(width):
            acc += lin[j, i, k] * q[cols[i, k]]
        if theta != 0.0:
            step = 0.0
            for k in range(width):
                step += (lin[j + 1, i, k] - lin[j, i, k]) * q[cols[i, k]]
            acc += theta * step
        out[n + i] = acc
    torque = 0.0
    if contact:
        if stations.shape[0] == 1:
            # one station (every built-in formulation): no loop over the bits
            fx, fy = contact_force_cs(q, n, c, s, w, par)
            for i in range(n):
                out[n + i] += cin[i, 0] * fx + cin[i, 1] * fy
            if free:
                torque += contact_torque_cs(q, c, s, fx, fy, par)
        else:
            for k in range(stations.shape[0]):
                if (contact >> k) & 1:
                    fx, fy = contact_force_cs(q, n, c, s, w, stations[k])
                    for i in range(n):
                        out[n + i] += cin[i, 2 * k] * fx + cin[i, 2 * k + 1] * fy
                    if free:
                        torque += contact_torque_cs(q, c, s, fx, fy, stations[k])
    if free:
        free_shaft(q, out, n, c, s, w, torque + free_torque(w, par), release, frc, par)


@nb.njit(**KERNEL_INLINE)
def speed_node(w, speeds):
    """The table ``j`` and weight ``theta`` of speed ``w`` in ``speeds`` (eq. 47): ``lin(w) = lin_j + theta (lin_j+1 - lin_j)``.

    One table: ``(0, 0)``. Beyond the ends the end interval is extrapolated
    (exact for the gyroscopic term, which is linear in the speed).
    """
    g = speeds.shape[0]
    if g == 1:
        return 0, 0.0
    lo, hi = 0, g - 1
    if w <= speeds[0]:
        hi = 1
    elif w >= speeds[g - 1]:
        lo = g - 2
    else:
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if speeds[mid] <= w:
                lo = mid
            else:
                hi = mid
    return lo, (w - speeds[lo]) / (speeds[hi] - speeds[lo])


@nb.njit(**KERNEL_INLINE)
def unbalance_lever(frc, i, first, c, s, release):
    """Entry ``i`` of ``a sin phi - b cos phi`` from columns ``first``, ``first + 1`` of ``frc``, with the release's share.

    ``first = F_LOAD``: ``v`` of eq. 51, the unbalance's lever on the shaft;
    ``first = 0``: ``M^-1 v``, the lateral accelerations per unit ``Omega'``.
    """
    return (frc[i, first] + release * frc[i, F_RELEASE + first]) * s - (
        frc[i, first + 1] + release * frc[i, F_RELEASE + first + 1]
    ) * c


@nb.njit(**KERNEL_INLINE)
def free_shaft(q, out, n, c, s, w, torque, release, frc, par):
    """Complete ``out`` for a free shaft (eq. 53): ``phi' = Omega`` and ``Omega'`` with the lateral accelerations it drives.

    On entry ``out[n:2n]`` holds the lateral accelerations ``a_0`` at
    ``Omega' = 0``; the unbalance adds ``Omega' M^-1 v`` to them, with
    ``v = a sin phi - b cos phi`` (the columns of ``frc``), and the shaft
    feels ``v . q''`` back. Solving the two together,
    ``Omega' = (T + v . a_0) / (J - v . M^-1 v)``: the coupling that conserves
    the energy of the lateral and rotational motion exactly (eq. 54).
    """
    va = 0.0
    vu = 0.0
    for i in range(n):
        vi = unbalance_lever(frc, i, F_LOAD, c, s, release)
        va += vi * out[n + i]
        vu += vi * unbalance_lever(frc, i, 0, c, s, release)
    dw = (torque + va) / (par[P_INERTIA] - vu)
    for i in range(n):
        out[n + i] += unbalance_lever(frc, i, 0, c, s, release) * dw
    m = q.shape[0]
    out[m - 2] = w
    out[m - 1] = dw


#: `rhs` compiled inline into its caller (the integrator's stages): the same equations, without the call.
#: Not cached itself (its code lives in the caller's cache, and a second cache entry of the same
#: function would share `rhs`'s index).
rhs_inlined = nb.njit(**{**KERNEL_INLINE, "cache": False})(rhs.py_func)


def contact_record(system: System, omega: float, time: np.ndarray, states: np.ndarray) -> dict[str, np.ndarray]:
    """Gap ``d`` (eq. 1), contact force, radial normal force and contact flag of every station along a trajectory.

    ``states[k]`` is the state at ``time[k]``; every array has one column per
    station (``time x station``). For a ramp, ``system.par`` carries the speed
    profile and ``omega`` is ignored.
    """
    time = np.ascontiguousarray(time, dtype=float)
    states = np.ascontiguousarray(states, dtype=float)
    n_st = system.n_stations
    out = np.zeros((n_st, time.shape[0], 4))
    gaps = np.zeros((n_st, time.shape[0], 2))
    if time.shape[0]:
        for k in range(n_st):
            contact_series(time, states, float(omega), system.stations[k], out[k])
            gap_series(time, states, float(omega), system.stations[k], gaps[k])
    return {
        "gap_x": gaps[:, :, 0].T,
        "gap_y": gaps[:, :, 1].T,
        "force_x": out[:, :, 0].T,
        "force_y": out[:, :, 1].T,
        "normal_force": out[:, :, 2].T,
        "contact": out[:, :, 3].T > 0.5,
    }


def station_records(system: System, rec: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """`contact_record` as the built-in formulations report it: their one station's column."""
    if system.formulation == "general":
        return rec
    return {key: value[:, 0] for key, value in rec.items()}


def linear_response(cfg: Config, speed: float, system: System | None = None, *, finite: bool = False):
    """Complex amplitudes ``X`` of the no-contact steady state ``q = Re(X e^{i Omega t})``.

    At an undamped natural frequency (``rotor.zeta = 0`` at ``Omega = 1``, an
    undamped wing at its own) there is no steady state: the dynamic stiffness
    is singular. Then ``finite=True`` returns ``None`` (as for a solution that
    is not finite) instead of raising ``numpy.linalg.LinAlgError``.
    """
    sys = system if system is not None else build(cfg)
    w = float(speed)
    if sys.speeds.size > 1:
        # a linear part tabulated over speed (docs/theory.md §15): its K and C at this speed, as the runs integrate them
        sys = system_at_speed(sys, w)
    dyn = sys.K - w * w * sys.M + 1j * w * sys.C
    if not finite:
        return np.linalg.solve(dyn, w * w * (sys.a - 1j * sys.b))
    try:
        X = np.linalg.solve(dyn, w * w * (sys.a - 1j * sys.b))
    except np.linalg.LinAlgError:
        return None
    return X if np.all(np.isfinite(X)) else None


def initial_state(cfg: Config, speed: float, system: System | None = None) -> np.ndarray:
    """State at ``t = 0`` chosen by ``solver.initial``.

    ``"linear"``: the linear (no contact) steady response. ``"rest"``: zero.
    ``"auto"``: the linear response if its orbit never touches (``|d| <= h``
    over a period), since it is then the steady state; otherwise rest -- a
    linear orbit deep inside the stator would start the rotor in the
    friction-driven dry-whip basin (docs/theory.md §6). In the ``paper`` formulation
    the wing is linear and independent of the rub, so ``"auto"`` and
    ``"rest"`` put it on its exact forced solution with rotor and stator at
    rest relative to it (an undamped wing never settles from rest).
    At an undamped resonance there is no linear steady state (`linear_response`),
    and next to one it is beyond ``solver.runaway_amplitude``: every choice then
    starts from rest (the ``paper`` wing on its forced solution if that one
    exists, `paper_wing_response`).
    """
    sys = system if system is not None else build(cfg)
    kind = cfg.solver.initial
    linear, touches = linear_steady_state(cfg, speed, sys)
    q0 = np.zeros(sys.n_state)
    usable = _usable_start(cfg, linear)
    if usable and (kind == "linear" or (kind == "auto" and not touches)):
        return linear
    if cfg.formulation == "paper":
        n = sys.n_dof
        if usable:
            w, vw = linear[4], linear[n + 4]
        else:
            Xw = paper_wing_response(cfg, speed, sys)
            if Xw is None:
                return q0
            w, vw = Xw.real, (1j * speed * Xw).real
        q0[[1, 3, 4]] = w
        q0[[n + 1, n + 3, n + 4]] = vw
    return q0


def paper_wing_response(cfg: Config, speed: float, system: System | None = None) -> complex | None:
    """Complex amplitude of the ``paper`` wing's forced response, or ``None`` if it has none within bounds.

    In the ``paper`` formulation the wing's equation does not involve rotor or
    stator (its row of M, C, K has the wing entry only), so its forced
    response exists whatever the rest does. ``None`` at (or next to) an
    undamped wing resonance, where the wing's amplitude grows without bound
    (beyond ``solver.runaway_amplitude``).
    """
    if cfg.formulation != "paper":
        raise ValueError("paper_wing_response applies to the paper formulation only")
    sys = system if system is not None else build(cfg)
    w = float(speed)
    k = WING
    dyn = sys.K[k, k] - w * w * sys.M[k, k] + 1j * w * sys.C[k, k]
    load = w * w * (sys.a[k] - 1j * sys.b[k])
    if dyn == 0.0:
        return None
    Xw = complex(load / dyn)
    return Xw if _usable_start(cfg, np.array([Xw, 1j * w * Xw])) else None


def _usable_start(cfg: Config, values: np.ndarray) -> bool:
    """Whether a linear steady state can start a run: finite and within ``solver.runaway_amplitude``."""
    values = np.asarray(values)
    return bool(np.all(np.isfinite(values)) and np.abs(values).max(initial=0.0) <= cfg.solver.runaway_amplitude)


def linear_steady_state(cfg: Config, speed: float, system: System | None = None) -> tuple[np.ndarray, bool]:
    """State at ``t = 0`` of the linear (no contact) steady response, and whether its orbit touches.

    At an undamped resonance (no linear steady state) the state is NaN and the orbit counts as touching.
    """
    sys = system if system is not None else build(cfg)
    X = linear_response(cfg, speed, sys, finite=True)
    if X is None:
        return np.full(sys.n_state, np.nan), True
    return np.concatenate([X.real, (1j * speed * X).real]), _linear_orbit_touches(sys, speed, X)


FRICTION_WHIRL_CAUSE = "friction-driven backward whirl, dry whip"


def runaway_cause(cfg: Config, system: System, omega: float, t: float, state: np.ndarray) -> str | None:
    """The cause of a runaway when it is recognisable from the state where it ran away, else ``None``.

    Friction-driven whirl (dry whip): the rotor in contact at a station
    (``|d| > h``) with friction ``mu > 0`` there, and the gap ``d`` turning
    backward, ``Im(conj(d) d') < 0`` (see docs/theory.md §4.4). Any other
    runaway (no friction, an unbounded undamped resonance, forward whirl) has
    no cause named here.
    """
    y = np.asarray(state, dtype=float)
    if not np.all(np.isfinite(y)):
        return None
    for par in system.stations:
        if law_of(par).friction(par) <= 0.0:
            continue
        c, s, w, _ = shaft_state(float(t), y, float(omega), par)
        dx, dy = gap_cs(y, c, s, par)
        vx, vy = gap_velocity_cs(y, system.n_dof, c, s, w, par)
        in_contact = math.hypot(dx, dy) > par[P_H]
        backward = dx * vy - dy * vx < 0.0
        if in_contact and backward:
            return FRICTION_WHIRL_CAUSE
    return None


def _linear_orbit_touches(system: System, speed: float, X: np.ndarray) -> bool:
    """Whether the linear orbit ``Re(X e^{i Omega t})`` reaches ``|d| > h`` at some station over a period."""
    phase = np.exp(1j * np.linspace(0.0, 2.0 * np.pi, ORBIT_SAMPLES, endpoint=False))
    q = (X[:, None] * phase[None, :]).real
    for par in system.stations:
        rx, ry, sx, sy = station_dofs(par)
        eps_r, eps_s = offsets(par)
        d = q[rx] + 1j * q[ry] + eps_r * phase - q[sx] - 1j * q[sy] - eps_s
        if np.abs(d).max() > par[P_H]:
            return True
    return False


def state_matrix(cfg: Config) -> np.ndarray:
    """First-order matrix ``A`` of the linear (no contact) system, ``x' = A x``."""
    return system_state_matrix(build(cfg))


class LinearPart(Protocol):
    """What a state matrix is made of: the mass, damping and stiffness matrices (a `System`, a rotor alone)."""

    @property
    def M(self) -> np.ndarray: ...

    @property
    def C(self) -> np.ndarray: ...

    @property
    def K(self) -> np.ndarray: ...


def system_state_matrix(system: LinearPart) -> np.ndarray:
    """`state_matrix` of an assembled `System` (or of any `LinearPart`)."""
    M, C, K = system.M, system.C, system.K
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -Minv @ K
    A[n:, n:] = -Minv @ C
    return A
