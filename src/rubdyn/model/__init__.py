"""The physics, written once: system matrices, the compiled contact law and modes.

Every solver (time integration, harmonic balance, stability, modal analysis)
evaluates the equations through this layer; see ``docs/theory.md``.
The names of `rubdyn.model.system` are re-exported here so that code written
for the former single module ``rubdyn.model`` keeps working for one release.
"""

from rubdyn.model.system import *  # noqa: F403  (the former rubdyn.model namespace)
from rubdyn.model.system import modes  # noqa: F401
