"""Config validation, TOML round trip and dimensional conversion."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rubdyn
from rubdyn.config.schema import Config, config_from_dict
from rubdyn.errors import ConfigError

RATIO_FIELDS = [  # mass and stiffness ratios: physical bounds [1e-6, 1e6]
    ("stator", "mass_ratio"),
    ("stator", "stiffness_ratio"),
    ("contact", "stiffness_ratio"),
    ("wing", "mass_ratio"),
    ("wing", "stiffness_ratio"),
]
POSITIVE_FIELDS = [
    ("contact", "clearance"),
    ("solver", "runaway_amplitude"),
]
NONNEGATIVE_FIELDS = [
    ("rotor", "zeta"),
    ("stator", "zeta"),
    ("contact", "damping"),
    ("contact", "friction"),
    ("wing", "zeta"),
]

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


def test_empty_config_is_table_1() -> None:
    cfg = config_from_dict({})
    assert cfg == Config()
    assert cfg.rotor.zeta == 0.05 and cfg.stator.zeta == 0.05
    assert cfg.stator.mass_ratio == 0.5 and cfg.stator.stiffness_ratio == 2.0
    assert cfg.contact.stiffness_ratio == 20.0 and cfg.contact.damping == 0.0
    assert cfg.contact.friction == 0.1 and cfg.contact.clearance == 2.0
    assert cfg.rotor.eps_m == 1j and cfg.rotor.eps_r == 0 and cfg.stator.eps_s == 1j
    assert cfg.wing.mass_ratio == 3.0 and cfg.wing.stiffness_ratio == 1.6 and cfg.wing.zeta == 0.0
    assert cfg.stator.damping_convention == "paper"
    assert cfg.solver.rtol == 1e-8 and cfg.solver.atol == 1e-10
    assert cfg.solver.transient_periods == 300 and cfg.solver.record_periods == 100
    assert cfg.solver.samples_per_period == 64


@settings(max_examples=60, deadline=None)
@given(field=st.sampled_from(POSITIVE_FIELDS), value=finite)
def test_positive_fields(field: tuple[str, str], value: float) -> None:
    section, key = field
    data = {section: {key: value}}
    if value > 0:
        assert getattr(getattr(config_from_dict(data), section), key) == value
    else:
        with pytest.raises(ConfigError, match=rf"{section}\.{key}.*must be a finite number > 0"):
            config_from_dict(data)


@settings(max_examples=60, deadline=None)
@given(field=st.sampled_from(RATIO_FIELDS), value=finite)
def test_ratio_fields(field: tuple[str, str], value: float) -> None:
    section, key = field
    data = {section: {key: value}}
    if 1e-6 <= value <= 1e6:
        assert getattr(getattr(config_from_dict(data), section), key) == value
    else:
        with pytest.raises(ConfigError, match=rf"{section}\.{key}.*must be a finite number >= 1e-06 and <= 1e\+06"):
            config_from_dict(data)


@settings(max_examples=60, deadline=None)
@given(field=st.sampled_from(NONNEGATIVE_FIELDS), value=finite)
def test_nonnegative_fields(field: tuple[str, str], value: float) -> None:
    section, key = field
    data = {section: {key: value}}
    if value >= 0:
        assert getattr(getattr(config_from_dict(data), section), key) == value
    else:
        with pytest.raises(ConfigError, match=rf"{section}\.{key}.*must be a finite number >= 0"):
            config_from_dict(data)


@settings(max_examples=30, deadline=None)
@given(
    field=st.sampled_from(RATIO_FIELDS + POSITIVE_FIELDS + NONNEGATIVE_FIELDS),
    value=st.sampled_from([math.nan, math.inf, -math.inf]),
)
def test_non_finite_rejected(field: tuple[str, str], value: float) -> None:
    section, key = field
    with pytest.raises(ConfigError, match=rf"{section}\.{key}"):
        config_from_dict({section: {key: value}})


@settings(max_examples=40, deadline=None)
@given(key=st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12))
def test_unknown_keys_named(key: str) -> None:
    if key in Config.model_fields["rotor"].annotation.model_fields:
        return
    with pytest.raises(ConfigError, match=rf"unknown key 'rotor\.{key}'"):
        config_from_dict({"rotor": {key: 1.0}})


@settings(max_examples=25, deadline=None)
@given(
    form=st.sampled_from(["rotor-stator", "paper", "coupled"]),
    mu=st.floats(0, 1),
    h=st.floats(1e-3, 1e3),
    ex=st.floats(-5, 5),
    ey=st.floats(-5, 5),
    conv=st.sampled_from(["paper", "modal"]),
)
def test_toml_round_trip(form: str, mu: float, h: float, ex: float, ey: float, conv: str) -> None:
    cfg = Config.model_validate(
        {
            "formulation": form,
            "contact": {"friction": mu, "clearance": h},
            "rotor": {"unbalance": [ex, ey]},
            "stator": {"damping_convention": conv},
        }
    )
    again = config_from_dict(tomllib.loads(cfg.to_toml()))
    assert again == cfg


def test_load_config_file_and_override(tmp_path) -> None:
    path = tmp_path / "c.toml"
    path.write_text('formulation = "paper"\n[contact]\nfriction = 0.2\n')
    cfg = rubdyn.load_config(path, formulation="coupled")
    assert cfg.formulation == "coupled" and cfg.contact.friction == 0.2
    assert rubdyn.load_config(None) == Config()


def test_stator_damping_conventions() -> None:
    paper = Config(stator={"zeta": 0.05, "damping_convention": "paper"})
    modal = Config(stator={"zeta": 0.05, "damping_convention": "modal"})
    assert paper.stator.damping == pytest.approx(2 * 0.05 * math.sqrt(2.0))
    assert modal.stator.damping == pytest.approx(2 * 0.05 * math.sqrt(2.0 * 0.5))


def test_dimensional_conversion() -> None:
    m_r, k_r = 250.0, 2.5e7
    m_s, k_s, k_c = 100.0, 4.0e7, 6.0e8
    m_w, k_w = 900.0, 3.0e7
    c_r, c_s, c_w, c_c = 5000.0, 3000.0, 2000.0, 100.0
    dim = {
        "rotor_mass": m_r,
        "rotor_stiffness": k_r,
        "rotor_damping": c_r,
        "stator_mass": m_s,
        "stator_stiffness": k_s,
        "stator_damping": c_s,
        "contact_stiffness": k_c,
        "contact_damping": c_c,
        "wing_mass": m_w,
        "wing_stiffness": k_w,
        "wing_damping": c_w,
        "clearance": 1.5,
        "unbalance": [0.2, 0.3],
        "stator_offset": [0.0, 0.4],
    }
    for conv in ("paper", "modal"):
        cfg = config_from_dict({"dimensional": dim, "stator": {"damping_convention": conv}})
        w_r = math.sqrt(k_r / m_r)
        assert cfg.dimensional.omega_r == pytest.approx(w_r)
        assert cfg.rotor.zeta == pytest.approx(c_r / (2 * math.sqrt(k_r * m_r)))
        assert cfg.stator.mass_ratio == pytest.approx(m_s / m_r)
        assert cfg.stator.stiffness_ratio == pytest.approx(k_s / k_r)
        # the normalised stator damping coefficient c_s/(m_r omega_r) is convention-free
        assert cfg.stator.damping == pytest.approx(c_s / (m_r * w_r))
        assert cfg.contact.stiffness_ratio == pytest.approx(k_c / k_r)
        assert cfg.contact.damping == pytest.approx(c_c / (m_r * w_r))
        assert cfg.wing.mass_ratio == pytest.approx(m_w / m_r)
        assert cfg.wing.stiffness_ratio == pytest.approx(k_w / k_r)
        assert cfg.wing.damping == pytest.approx(c_w / (m_r * w_r))
        assert cfg.contact.clearance == 1.5
        assert cfg.rotor.eps_m == pytest.approx(0.2 + 0.3j)
        assert config_from_dict(tomllib.loads(cfg.to_toml())) == cfg


def test_bad_speed_api() -> None:
    cfg = Config()
    for bad in (0.0, -1.0, math.nan, math.inf, "fast"):
        with pytest.raises(ConfigError, match="speed"):
            rubdyn.simulate(cfg, bad)


def test_bad_initial_state_shape() -> None:
    with pytest.raises(ConfigError, match="state0"):
        rubdyn.simulate(Config(formulation="rotor-stator"), 1.0, state0=np.zeros(10))


def test_collapsing_step_is_reported() -> None:
    cfg = Config(
        formulation="rotor-stator", solver={"transient_periods": 2, "max_transient_periods": 2, "record_periods": 1}
    )
    state0 = np.full(8, np.nan)
    ds = rubdyn.simulate(cfg, 0.9, state0=state0)
    assert ds.attrs["status"] == "step-size collapse"
    assert "speed 0.9" in ds.attrs["message"] and "t = " in ds.attrs["message"]
    assert ds.sizes["time"] == 0


EXAMPLES = sorted((Path(__file__).parents[1] / "examples").glob("*.toml"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_every_example_file_loads(path) -> None:
    """The shipped examples stay valid as the schema grows (study files through the study loader)."""
    from rubdyn.analysis.study import load_study

    if path.name.startswith("study"):
        assert load_study(path).n_tasks > 1
    else:
        rubdyn.load_config(path)
