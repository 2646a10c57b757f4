"""The compiled integrator's entry for compiled callers, `advance_span`, with its stretch as a `Span` record.

A caller compiled with numba builds the `Span` itself; the reference is
`oracles.general` (the equations written again in plain numpy, integrated by
scipy's DOP853 with every switch located as an event), and the Python entry
`advance` must give the same run to the bit.
"""

from __future__ import annotations

import math
from pathlib import Path

import numba as nb
import numpy as np

from internals import (
    N_INFO,
    OK,
    S_EVENTS,
    Control,
    Span,
    advance,
    advance_span,
    assemble,
    contact_mask_cs,
    method_args,
    new_stats,
)
from oracles.general import GeneralOracle
from rubdyn import model
from rubdyn.config.schema import load_config

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "two_stations.toml"
SPEED = 1.0  # both stations rub, many times each
PERIODS = 20
SAMPLES = 16  # per forcing period
RTOL, ATOL = 1e-10, 1e-12  # both integrators
RUNAWAY = 1e3
MAX_STEPS = 50_000_000
AGREEMENT = 1e-6  # largest state difference, relative to the reference's largest displacement
MIN_SWITCHES = 20  # per station


@nb.njit
def compiled_run(y, contact, t_end, dt, out, omega, system, method, control, stats, info):
    """A compiled caller: the stretch ``[0, t_end]`` sampled every ``dt`` as a `Span` built here."""
    return advance_span(0.0, y, contact, -1.0, Span(t_end, 0.0, dt, out), omega, system, method, control, stats, info)


def test_a_compiled_caller_matches_the_reference_and_the_python_entry():
    system = model.build(load_config(EXAMPLE))
    period = 2.0 * math.pi / SPEED
    n_out = PERIODS * SAMPLES + 1
    args = (system.arrays, method_args("dop853"), Control(RTOL, ATOL, RUNAWAY, MAX_STEPS))
    y0 = np.zeros(system.n_state)
    contact = int(contact_mask_cs(y0, system.n_dof, 1.0, 0.0, SPEED, system.stations))
    runs = []
    for entry in ("compiled", "python"):
        y, out, stats = y0.copy(), np.zeros((n_out, system.n_state)), new_stats()
        if entry == "compiled":
            status, t, _, _ = compiled_run(
                y, contact, PERIODS * period, period / SAMPLES, out, SPEED, *args, stats, np.zeros(N_INFO)
            )
        else:
            status, t, _, _ = advance(
                0.0,
                y,
                contact,
                -1.0,
                PERIODS * period,
                0.0,
                period / SAMPLES,
                out,
                SPEED,
                *args,
                stats,
                np.zeros(N_INFO),
            )
        assert status == OK and t == PERIODS * period
        runs.append((out, y, stats))
    (out, y, stats), (out_py, y_py, stats_py) = runs
    np.testing.assert_array_equal(out, out_py)
    np.testing.assert_array_equal(y, y_py)
    np.testing.assert_array_equal(stats, stats_py)
    ref, switches = GeneralOracle(assemble(load_config(EXAMPLE)), SPEED).integrate(
        y0, np.arange(n_out) * period / SAMPLES, rtol=RTOL, atol=ATOL
    )
    assert switches.min() > MIN_SWITCHES, switches
    assert stats[S_EVENTS] == switches.sum()
    assert np.abs(out - ref).max() < AGREEMENT * np.abs(ref[:, : system.n_dof]).max()
