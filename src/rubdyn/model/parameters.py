"""Layout of the compiled parameter vector ``par`` of one contact station, which every compiled routine of the model takes.

Contact data (clearance, stiffness, damping, friction, offsets of eq. 1-3),
the contact-law options of `rubdyn.config.schema.Contact`, the station's
degrees of freedom (the indices in ``q`` of the x and y displacement of its
rotor node and of its static node, stored as floats), then the speed profile
read by `rubdyn.model.shaft.shaft_motion` (a table profile appends its nodes
after ``P_NODES``). With ``PROFILE_FREE`` the speed is not prescribed but a
state (docs/theory.md §16): the same places then hold the polar inertia, the
release of the blade, and after ``P_NODES`` the driving torque table and the
drag law (`rubdyn.model.shaft.free_torque`). A system with several stations stacks one such row per
station (``stations``, docs/theory.md §14); every row carries the same
profile. `rubdyn.model.system.build` fills them.
"""

P_H, P_KC, P_CC, P_MU, P_ERX, P_ERY, P_ESX, P_ESY = range(8)
P_EXP, P_NOPULL, P_SLIDING, P_RADIUS, P_VREG = range(8, 13)
P_OPTIONS = 13  # 0: the paper's contact law (`rubdyn.model.contact.paper_law`), 1: an option is on
P_RX, P_RY, P_SX, P_SY = range(14, 18)  # indices of the rotor node's x, y and the static node's x, y in q
P_PROFILE, P_W0, P_W1, P_RATE, P_T1, P_NODES = range(18, 24)
N_PAR = 24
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
