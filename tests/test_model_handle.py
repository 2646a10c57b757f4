"""The model a user holds (`rubdyn.build`, `rubdyn.Model`): built once, changed by `replace`, taken by every analysis."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import rubdyn
from rubdyn.analysis.campbell import campbell
from rubdyn.model import system as system_module

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: short windows: the paper case settles in a few dozen periods; the comparisons need equal runs, not long ones
SHORT = {
    "transient_periods": 20,
    "warm_transient_periods": 10,
    "max_transient_periods": 60,
    "record_periods": 4,
    "samples_per_period": 32,
}
SPEED = 1.2
SWEEP_SPEEDS = [0.9, 1.2, 1.5]
#: a sweep's per-point computing time: a clock reading, the one variable two equal runs do not share
TIMING_VARIABLES = {"wall_time_s"}


@pytest.fixture(scope="module")
def paper_config() -> rubdyn.Config:
    return rubdyn.load_config(EXAMPLES / "paper.toml").replace(solver=SHORT)


@pytest.fixture(scope="module")
def paper_model(paper_config) -> rubdyn.Model:
    return rubdyn.build(paper_config)


@pytest.fixture
def no_rebuild(monkeypatch):
    """Any assembly of a system from here on fails the test: a held model's analyses must not build one."""

    def refuse(cfg):
        raise AssertionError("the system was built again")

    monkeypatch.setattr(system_module, "build", refuse)
    monkeypatch.setattr(rubdyn.model, "build", refuse)


def test_build_holds_the_config_its_system_and_unit_scales_when_normalised(paper_config, paper_model):
    assert paper_model.config is paper_config
    assert paper_model.system.formulation == "paper"
    assert paper_model.system.dof_names == ("rotor_x", "rotor_y", "stator_x", "stator_y", "wing_y")
    assert not paper_model.scales.physical and paper_model.scales.omega_r == 1.0


def test_scales_of_a_dimensional_config_are_its_rotor_frequency_and_stiffness():
    dim = tomllib.loads((EXAMPLES / "dimensional.toml").read_text())["dimensional"]
    model = rubdyn.build(rubdyn.load_config(EXAMPLES / "dimensional.toml"))
    assert model.scales.omega_r == pytest.approx(math.sqrt(dim["rotor_stiffness"] / dim["rotor_mass"]), rel=1e-14)
    assert model.scales.rotor_stiffness == dim["rotor_stiffness"]


def test_build_takes_a_dict_of_config_keys():
    model = rubdyn.build({"formulation": "rotor-stator", "contact": {"friction": 0.25}})
    assert model.config.contact.friction == 0.25
    assert model.system.dof_names == ("rotor_x", "rotor_y", "stator_x", "stator_y")


def test_replace_by_dotted_key_changes_the_value_and_keeps_the_original(paper_model):
    changed = paper_model.replace(**{"contact.friction": 0.2})
    assert changed.config.contact.friction == 0.2
    assert paper_model.config.contact.friction == 0.1  # examples/paper.toml
    assert changed.config.contact.clearance == paper_model.config.contact.clearance == 2.0
    assert changed.config.solver.record_periods == SHORT["record_periods"]
    assert changed.system is not paper_model.system
    assert changed.system.stations[0, system_module.P_MU] == 0.2
    assert paper_model.system.stations[0, system_module.P_MU] == 0.1


def test_replace_by_nested_dict_merges_into_the_section(paper_model):
    changed = paper_model.replace(contact={"clearance": 1.5}, formulation="coupled")
    assert changed.config.contact.clearance == 1.5
    assert changed.config.contact.friction == 0.1  # not named: kept
    assert changed.config.formulation == "coupled"
    assert changed.system.formulation == "coupled"


def test_the_model_is_frozen(paper_model):
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper_model.config = None
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper_model.system = None


@pytest.mark.parametrize(
    ("changes", "named"),
    [
        ({"contact.friction": -1.0}, "contact.friction = -1"),
        ({"contact.bogus": 1.0}, "unknown key 'contact.bogus'"),
        ({"contact": {"clearance": "wide"}}, "contact.clearance = 'wide'"),
        ({"nosuch.key": 1.0}, "unknown key 'nosuch'"),
    ],
)
def test_a_bad_replace_is_the_config_error_naming_the_key(paper_model, changes, named):
    with pytest.raises(rubdyn.ConfigError, match="Model.replace") as info:
        paper_model.replace(**changes)
    assert named in str(info.value)


def test_replace_refuses_a_derived_key_of_a_dimensional_config():
    model = rubdyn.build(rubdyn.load_config(EXAMPLES / "dimensional.toml"))
    with pytest.raises(rubdyn.ConfigError, match=r"contact\.clearance is set by the \[dimensional\] table"):
        model.replace(**{"contact.clearance": 1.0})


def test_simulate_of_a_model_is_bit_identical_to_the_config_and_builds_nothing(paper_config, paper_model, request):
    from_config = rubdyn.simulate(paper_config, SPEED)
    request.getfixturevalue("no_rebuild")
    from_model = rubdyn.simulate(paper_model, SPEED)
    assert from_config.attrs["status"] == "ok"
    assert set(from_model.data_vars) == set(from_config.data_vars)
    for name in from_config.data_vars:
        assert np.array_equal(from_model[name].values, from_config[name].values, equal_nan=True), name


def test_sweep_of_a_model_is_bit_identical_to_the_config_and_builds_nothing(paper_config, paper_model, request):
    kwargs = {"speeds": SWEEP_SPEEDS, "direction": "up", "workers": 1}
    from_config = rubdyn.sweep(paper_config, **kwargs)
    request.getfixturevalue("no_rebuild")
    from_model = rubdyn.sweep(paper_model, **kwargs)
    assert from_config.sizes["speed"] == len(SWEEP_SPEEDS)
    assert (from_config.status.values == "ok").all()
    assert set(from_model.data_vars) == set(from_config.data_vars)
    assert TIMING_VARIABLES <= set(from_config.data_vars)
    for name in set(from_config.data_vars) - TIMING_VARIABLES:
        values = from_config[name].values
        same = np.array_equal(from_model[name].values, values, equal_nan=values.dtype.kind == "f")
        assert same, name


def test_modes_of_a_model_equal_those_of_its_config(paper_config, paper_model, request):
    from_config = rubdyn.modes(paper_config)
    request.getfixturevalue("no_rebuild")
    from_model = rubdyn.modes(paper_model)
    assert np.array_equal(from_model.natural_frequency.values, from_config.natural_frequency.values)


def test_campbell_takes_a_model(paper_model):
    speeds = np.array([0.5, 1.0])
    coupled = paper_model.replace(formulation="coupled")  # a Campbell diagram needs a physical assembly
    from_model = campbell(coupled, speeds, n_modes=4)
    from_config = campbell(coupled.config, speeds, n_modes=4)
    assert np.array_equal(from_model.damped_frequency.values, from_config.damped_frequency.values)


@pytest.mark.parametrize(
    "call",
    [
        lambda x: rubdyn.simulate(x, SPEED),
        lambda x: rubdyn.simulate_batch(x, [SPEED]),
        lambda x: rubdyn.sweep(x, speeds=[SPEED]),
        lambda x: rubdyn.ramp(x, rubdyn.ramp_profile(start=1.0, stop=1.2, rate=0.01)),
        lambda x: rubdyn.event(x),
        lambda x: rubdyn.harmonic_balance(x, SPEED),
        lambda x: rubdyn.continuation(x, 1.0, 1.2),
        lambda x: rubdyn.modes(x),
        lambda x: campbell(x, np.array([1.0])),
        lambda x: rubdyn.build(x),
    ],
    ids=["simulate", "simulate_batch", "sweep", "ramp", "event", "hb", "continuation", "modes", "campbell", "build"],
)
def test_a_wrong_type_is_one_config_error_naming_the_argument(call):
    with pytest.raises(rubdyn.ConfigError) as info:
        call("examples/paper.toml")
    assert str(info.value) == (
        "cfg must be a rubdyn Model (rubdyn.build), a Config or a dict of its keys, got str 'examples/paper.toml'"
    )
