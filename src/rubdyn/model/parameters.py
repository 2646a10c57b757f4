"""Layout of the compiled parameter vector ``par`` that every compiled routine of the model takes.

Contact data (clearance, stiffness, damping, friction, offsets of eq. 1-3),
the contact-law options of `rubdyn.config.schema.Contact`, then the speed
profile read by `rubdyn.model.shaft.shaft_motion` (a table profile appends
its nodes after ``P_NODES``). `rubdyn.model.system.build` fills it.
"""

P_H, P_KC, P_CC, P_MU, P_ERX, P_ERY, P_ESX, P_ESY = range(8)
P_EXP, P_NOPULL, P_SLIDING, P_RADIUS, P_VREG = range(8, 13)
P_OPTIONS = 13  # 0: the paper's contact law (`rubdyn.model.contact.paper_law`), 1: an option is on
P_PROFILE, P_W0, P_W1, P_RATE, P_T1, P_NODES = range(14, 20)
N_PAR = 20
PROFILE_CONSTANT, PROFILE_LINEAR, PROFILE_EXPONENTIAL, PROFILE_TABLE = 0.0, 1.0, 2.0, 3.0
