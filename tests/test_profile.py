"""The speed profile held once by the model (`rubdyn.model.system.System.profile`), apart from the station rows."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rubdyn
from internals import station
from oracles.common import EXAMPLES
from rubdyn import model
from rubdyn.analysis.event import event_system, normalised_event, resolve
from rubdyn.analysis.ramp import ramp_system
from rubdyn.config.schema import ramp_profile

#: a linear ramp's numbers (normalised), read back from the model's profile
START, STOP, RATE = 2.0, 0.5, 0.01
#: a rotor offset, so that the gap depends on the shaft's phase
OFFSET = (0.3, 0.1)


def test_station_rows_end_at_the_law_block():
    """A station's row is its geometry and its law's block, and a built model's profile is constant speed."""
    for cfg in (rubdyn.Config(), rubdyn.load_config(EXAMPLES / "two_stations.toml")):
        system = model.build(cfg)
        assert system.stations.shape[1] == station.LAW_AT + station.N_LAW == model.N_PAR
        assert system.profile[model.P_PROFILE] == model.PROFILE_CONSTANT
        assert system.arrays.profile is system.profile


def test_a_ramp_sets_the_profile_once_and_leaves_the_rows():
    """`ramp_system` changes the model's profile only: the station rows are those of the built model."""
    cfg = rubdyn.load_config(EXAMPLES / "two_stations.toml")
    built = model.build(cfg)
    ramped = ramp_system(cfg, ramp_profile(kind="linear", start=START, stop=STOP, rate=RATE))
    assert np.array_equal(ramped.stations, built.stations)
    assert ramped.profile[model.P_PROFILE] == model.PROFILE_LINEAR
    assert (ramped.profile[model.P_W0], ramped.profile[model.P_W1]) == (START, STOP)
    assert ramped.profile[model.P_RATE] == -RATE  # towards the stop speed
    assert ramped.arrays.profile is ramped.profile


def test_an_event_sets_a_free_shaft_profile_and_leaves_the_rows():
    """`event_system` puts the free shaft's inertia and release into the profile; the station rows stay the built ones."""
    cfg = rubdyn.load_config(EXAMPLES / "windmilling_event.toml")
    run = normalised_event(cfg, resolve(cfg))
    built = model.build(cfg)
    free = event_system(cfg, run, built)
    assert np.array_equal(free.stations, built.stations)
    assert free.profile[model.P_PROFILE] == model.PROFILE_FREE
    assert free.profile[model.P_INERTIA] == run.inertia
    assert free.profile[model.P_RELEASE] == run.release_time
    assert free.profile[model.P_NODES] == run.torque_speeds.size


def test_the_switching_function_reads_the_phase_of_the_profile_it_is_given():
    """`switch_value` of a station row under a linear ramp: ``|d|^2 - h^2`` (eq. 1) with ``phi = W0 t + rate t^2 / 2``."""
    cfg = rubdyn.Config(rotor=dict(offset=OFFSET))
    system = ramp_system(cfg, ramp_profile(kind="linear", start=START, stop=STOP, rate=RATE))
    row = system.stations[0]
    n = system.n_dof
    rng = np.random.default_rng(5)
    for t in (0.0, 3.7, 41.0):
        y = rng.normal(size=2 * n)
        phi = START * t - 0.5 * RATE * t * t
        eps_r = complex(*OFFSET) * complex(math.cos(phi), math.sin(phi))
        d = complex(y[0], y[1]) + eps_r - complex(y[2], y[3]) - complex(*cfg.stator.offset)
        expected = abs(d) ** 2 - cfg.contact.clearance**2
        assert model.switch_value(t, y, n, 1.0, row, system.profile) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_the_first_row_as_system_par_is_deprecated():
    """``System.par`` still gives the first station's row, with a DeprecationWarning naming what replaces it."""
    system = model.build(rubdyn.Config())
    with pytest.warns(DeprecationWarning, match="System.profile"):
        row = system.par
    assert np.array_equal(row, system.stations[0])
