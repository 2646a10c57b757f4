"""The physics, written once: system matrices, the compiled contact law and modes.

Every solver (time integration, harmonic balance, stability, modal analysis)
evaluates the equations through this layer; see ``docs/theory.md``.

- `rubdyn.model.parameters`: layout of the compiled parameter vector (``P_*``, ``N_PAR``);
- `rubdyn.model.shaft`: the shaft's phase and speed (constant or a ramp profile);
- `rubdyn.model.contact`: a station's contact (force, Jacobian, switching function), dispatched to its law;
- `rubdyn.model.laws`: the contact laws, one module each (the rub of eq. 1-3, the deadband of §4.6);
- `rubdyn.model.system`: `System`, the linear matrices, `build`, `rhs`, initial states, records;
- `rubdyn.model.modal`: linear modes and their whirl.

Their names are re-exported here, so that ``rubdyn.model.X`` (and code written
for the former single module ``rubdyn.model``) keeps working.
"""

from rubdyn.model.contact import *  # noqa: F403
from rubdyn.model.modal import *  # noqa: F403
from rubdyn.model.parameters import *  # noqa: F403
from rubdyn.model.shaft import *  # noqa: F403
from rubdyn.model.system import *  # noqa: F403
