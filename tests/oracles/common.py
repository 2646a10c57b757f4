"""Small pieces many tests share: settings, the examples folder, reading a response, comparing it.

Nothing here computes an expected value: the closed forms are in `oracles.hb_oracles`,
the independent equations in `oracles.reference`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
FORMULATIONS = ("rotor-stator", "paper", "coupled")

FAR = 1e3  # a clearance the orbit never reaches: the linear system
TIGHT = dict(rtol=1e-10, atol=1e-12)  # integration tolerances for a comparison with a closed form
#: integrate from the given state and record at once: no transient, no search for the steady state
NO_TRANSIENT = dict(transient_periods=0, max_transient_periods=0)
#: a short sweep: enough transient for the default cases to settle, a short recorded window
SHORT = {"transient_periods": 60, "warm_transient_periods": 20, "record_periods": 20}


def rotor(ds):
    """The rotor centre ``x_r + i y_r`` over the recorded window."""
    return ds.rotor_x.values + 1j * ds.rotor_y.values


def stator(ds):
    """The stator centre ``x_s + i y_s`` over the recorded window."""
    return ds.stator_x.values + 1j * ds.stator_y.values


def states(ds):
    """The recorded state vectors, one row per sample, in the order of ``ds.state``."""
    return np.stack([ds[name].values for name in ds.state.values], axis=1)


def rel_err(actual, expected, scale=0.0):
    """Max abs difference over max abs expected value (or ``scale`` if larger: a stator at rest)."""
    return float(np.max(np.abs(actual - expected)) / max(np.max(np.abs(expected)), scale))


def relative_errors(actual, expected):
    """`rel_err` of state histories, for displacements and velocities separately."""
    n = expected.shape[1] // 2
    return rel_err(actual[:, :n], expected[:, :n]), rel_err(actual[:, n:], expected[:, n:])
