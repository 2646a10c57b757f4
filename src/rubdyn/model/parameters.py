"""Layout of the compiled parameter vector ``par`` of one contact station, which every compiled routine of the model takes.

A row is three blocks: the station's geometry (the law id, the DOF indices of
its rotor and static node, the offsets and clearance of eq. 1:
`rubdyn.model.laws.station`), its law's parameters (``N_LAW`` places from
``LAW_AT``, laid out by the law's module: `rubdyn.model.laws.rub`,
`rubdyn.model.laws.deadband`), then the speed profile read by
`rubdyn.model.shaft.shaft_motion` (a table profile appends its nodes after
``P_NODES``). With ``PROFILE_FREE`` the speed is not prescribed but a state
(docs/theory.md §16): the same places then hold the polar inertia, the
release of the blade, and after ``P_NODES`` the driving torque table and the
drag law (`rubdyn.model.shaft.free_torque`). A system with several stations
stacks one such row per station (``stations``, docs/theory.md §14); the
compiled right-hand side reads the profile of the first row.
`rubdyn.model.system.build` fills them.

The rub law's names (``P_KC`` .. ``P_OPTIONS``) live in
`rubdyn.model.laws.rub` now and the geometry's in
`rubdyn.model.laws.station`; they are re-exported here, the old import path,
for one release.
"""

from rubdyn.model.laws.rub import P_CC, P_EXP, P_KC, P_MU, P_NOPULL, P_OPTIONS, P_RADIUS, P_SLIDING, P_VREG
from rubdyn.model.laws.station import LAW_AT, N_LAW, P_ERX, P_ERY, P_ESX, P_ESY, P_H, P_LAW, P_RX, P_RY, P_SX, P_SY

__all__ = [
    "LAW_AT",
    "MAX_STATIONS",
    "N_DRAG",
    "N_LAW",
    "N_PAR",
    "P_CC",
    "P_ERX",
    "P_ERY",
    "P_ESX",
    "P_ESY",
    "P_EXP",
    "P_H",
    "P_INERTIA",
    "P_KC",
    "P_LAW",
    "P_MU",
    "P_NODES",
    "P_NOPULL",
    "P_OPTIONS",
    "P_PROFILE",
    "P_RADIUS",
    "P_RATE",
    "P_RELEASE",
    "P_RELEASE_DURATION",
    "P_RX",
    "P_RY",
    "P_SLIDING",
    "P_SPEED_LIMIT",
    "P_SX",
    "P_SY",
    "P_T1",
    "P_VREG",
    "P_W0",
    "P_W1",
    "PROFILE_CONSTANT",
    "PROFILE_EXPONENTIAL",
    "PROFILE_FREE",
    "PROFILE_LINEAR",
    "PROFILE_TABLE",
]

P_PROFILE = LAW_AT + N_LAW
P_W0, P_W1, P_RATE, P_T1, P_NODES = range(P_PROFILE + 1, P_PROFILE + 6)
N_PAR = P_PROFILE + 6
PROFILE_CONSTANT, PROFILE_LINEAR, PROFILE_EXPONENTIAL, PROFILE_TABLE = 0.0, 1.0, 2.0, 3.0
#: the shaft's phase and speed are the last two components of the state ``[q, q', phi, Omega]`` (docs/theory.md §16)
PROFILE_FREE = 4.0
#: with ``PROFILE_FREE``: polar inertia ``J``, release start and duration (eq. 50); after ``P_NODES`` (the number
#: ``m`` of torque-table nodes) the table's speeds, its torques, then the drag coefficients ``d_0, d_1, d_2`` (eq. 52)
P_INERTIA, P_RELEASE, P_RELEASE_DURATION = P_W0, P_W1, P_RATE
#: with ``PROFILE_FREE``: the highest shaft speed of the model's validity range (0: none); the integrator stops a
#: run whose speed passes it (`rubdyn.timeint.status.Status.SPEED_RANGE`, docs/theory.md §16)
P_SPEED_LIMIT = P_T1
N_DRAG = 3
MAX_STATIONS = 62  # the stations in contact are the bits of one int64 (`rubdyn.model.contact.contact_mask_cs`)
