"""Harmonic balance: the Fourier basis (`basis`), the AFT evaluation (`aft`), the
problem and its Jacobian (`problem`, `assembly`), Newton's method at fixed
speed (`solver`), orbit measures (`orbit_measures`), Floquet/Hill stability
(`stability`) and pseudo-arclength continuation (`continuation`).

The names of `rubdyn.hb.problem` are re-exported here so that code written for
the former single module ``rubdyn.hb`` keeps working for one release.
"""

from rubdyn.hb.problem import *  # noqa: F403  (the former rubdyn.hb namespace)
from rubdyn.hb.problem import harmonic_balance  # noqa: F401
