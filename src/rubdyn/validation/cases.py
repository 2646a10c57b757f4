"""What the paper's validation runs: formulations, damping conventions, the speed range and orbit grid, the
quick run's settings and the anisotropic rotor of the abstract's claim."""

from __future__ import annotations

import numpy as np

FORMULATIONS = ("paper", "coupled", "rotor-stator")
CONVENTIONS = ("paper", "modal")
START, STOP = 0.2, 2.0
ORBIT_SPEEDS = tuple(np.round(np.arange(0.4, 2.0001, 0.1), 10))
QUICK_SOLVER = {
    "transient_periods": 60,
    "warm_transient_periods": 20,
    "max_transient_periods": 400,
    "record_periods": 32,
    "samples_per_period": 32,
}
QUICK_STEP = 0.05
#: the ensemble of a quick run: its own trajectory and two perturbed starts (a check of the pipeline)
QUICK_MEMBERS = 3
# the extra sweeps for the abstract's rotor non-isotropy: the rotor support 20 % softer in x, 20 % stiffer in y
ANISOTROPIC = "anisotropic"
ANISOTROPIC_ROTOR = {"stiffness_xy": (0.8, 1.2)}
ANISOTROPIC_FORMULATIONS = ("coupled", "rotor-stator")
