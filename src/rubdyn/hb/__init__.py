"""Harmonic balance: Fourier basis and AFT (`problem`), Floquet/Hill stability
(`stability`) and pseudo-arclength continuation (`continuation`).

The names of `rubdyn.hb.problem` are re-exported here so that code written for
the former single module ``rubdyn.hb`` keeps working for one release.
"""

from rubdyn.hb.problem import *  # noqa: F403  (the former rubdyn.hb namespace)
from rubdyn.hb.problem import harmonic_balance  # noqa: F401
