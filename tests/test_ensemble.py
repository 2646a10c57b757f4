"""Ensembles of perturbed starts at the points of a sweep that do not settle (docs/theory.md §7.3)."""

from __future__ import annotations

import numpy as np
import pytest

import rubdyn
from rubdyn.analysis.ensemble import ensemble
from rubdyn.analysis.reproduce import QUICK_SOLVER
from rubdyn.analysis.sweep import perturb_state

# the modal-convention rotor-stator case, quick windows: no contact at 0.5, chaotic at 1.25 and 1.7 on the quick grid
CONFIG = {"formulation": "rotor-stator", "stator": {"damping_convention": "modal"}, "solver": QUICK_SOLVER}
SPEEDS = (0.5, 1.25, 1.7)
MEMBERS = 3


@pytest.fixture(scope="module")
def swept():
    cfg = rubdyn.Config.model_validate(CONFIG)
    ds = rubdyn.sweep(cfg, direction="up", speeds=SPEEDS)
    return ds, ensemble(ds, members=MEMBERS, workers=1)


def test_member_zero_is_the_sweep_and_settled_points_are_not_rerun(swept) -> None:
    ds, ens = swept
    assert ens.sizes["member"] == MEMBERS
    for name in ("rotor_max", "stator_max", "contact_fraction", "lyapunov"):
        np.testing.assert_array_equal(ens[name].isel(member=0).values, ds[name].values, err_msg=name)
    np.testing.assert_array_equal(ens.regime.isel(member=0).values, ds.regime.values)
    settled = ds.converged.values == 1
    assert settled.any() and (~settled).any()  # both kinds are in the case
    ran = ens.ensemble_run.values
    assert not ran[:, settled].any()
    for m in range(1, MEMBERS):
        np.testing.assert_array_equal(ens.rotor_max.values[m][settled], ds.rotor_max.values[settled])
        assert ran[m][~settled].all()


def test_the_perturbation_grows_on_an_attractor_that_does_not_settle(swept) -> None:
    """A start moved by 1e-9 gives another window maximum where the response does not settle: the members
    sample the attractor, they do not repeat the sweep."""
    ds, ens = swept
    chaotic = ds.regime.values == "chaotic"
    assert chaotic.any()
    values = ens.rotor_max.values[:, chaotic]
    assert (np.abs(values[1:] - values[0]) > 1e-6 * values[0]).all()


def test_the_ensemble_is_the_same_every_time(swept) -> None:
    ds, ens = swept
    again = ensemble(ds, members=MEMBERS, workers=1)
    np.testing.assert_array_equal(again.rotor_max.values, ens.rotor_max.values)
    np.testing.assert_array_equal(again.regime.values, ens.regime.values)


def test_a_perturbed_start_is_small_and_seeded() -> None:
    state = np.array([1.0, -2.0, 0.0, 0.5])
    a, b = perturb_state(state, 1e-9, (1, 2)), perturb_state(state, 1e-9, (1, 2))
    np.testing.assert_array_equal(a, b)
    assert 0 < np.max(np.abs(a - state)) <= 2e-9  # relative to the largest component, 2
    assert not np.array_equal(a, perturb_state(state, 1e-9, (1, 3)))
    rest = perturb_state(np.zeros(3), 1e-9, (0,))  # at rest: relative to one unit
    assert 0 < np.max(np.abs(rest)) <= 1e-9


def test_a_sweep_without_a_perturbation_is_unchanged(swept) -> None:
    """The private ``_perturbation`` keyword: 0 is the plain sweep; 1e-12 keeps the settled points and says so."""
    ds, _ = swept
    cfg = rubdyn.Config.model_validate(CONFIG)
    moved = rubdyn.sweep(cfg, direction="up", speeds=SPEEDS[:1], _perturbation=1e-12)
    assert moved.attrs["start_perturbation"] == 1e-12 and "start_perturbation" not in ds.attrs
    assert moved.rotor_max.values[0, 0] == pytest.approx(ds.rotor_max.values[0, 0], rel=1e-6)
