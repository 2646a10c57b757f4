"""The input of general systems (``formulation = "general"``): tables, cross-checks, round trip, study axes.

Every bad input must be one line naming the input (a ConfigError; exit 2
from the CLI); a valid one must reload from its own TOML to an equal Config.
"""

from __future__ import annotations

import copy
import math
import subprocess
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rubdyn.analysis.study import load_study
from rubdyn.config.schema import FORMULATIONS, Config, config_from_dict, load_config
from rubdyn.errors import ConfigError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "two_stations.toml"
SETTINGS = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
LONGEST_LINE = 400

BASE = {
    "formulation": "general",
    "node": {
        "fan": {"part": "rotor", "mass": 1.0},
        "casing": {"part": "static", "mass": 0.5},
        "pylon": {"part": "mount"},
    },
    "spring": {
        "fan_bearing": {"nodes": ["fan", "pylon"], "stiffness": [1.0, 1.0], "damping": [0.1, 0.1]},
        "casing_mount": {"nodes": ["casing", "pylon"], "stiffness": [2.0, 2.0], "damping": [0.1, 0.1]},
    },
    "mode": {"bending": {"frequency": 0.73, "damping_ratio": 0.0, "mass": 3.0, "participation": {"pylon": [0.2, 1.0]}}},
    "contact": {
        "fan_tip": {
            "rotor": "fan",
            "static": "casing",
            "clearance": 2.0,
            "stiffness_ratio": 20.0,
            "rotor_offset": [0.0, 0.0],
            "static_offset": [0.0, 1.0],
        }
    },
    "unbalance": {"fan": {"node": "fan", "amount": 1.0, "phase": 90.0}},
    "loads": {"gravity": 0.0, "load_factor": 1.0, "forces": {"casing": [0.0, 0.5]}},
}


def base() -> dict:
    return copy.deepcopy(BASE)


def test_the_base_and_the_example_validate():
    cfg = config_from_dict(base())
    assert cfg.formulation == "general" and "general" in FORMULATIONS
    assert set(cfg.stations) == {"fan_tip"} and cfg.stations["fan_tip"].static_offset == (0.0, 1.0)
    assert cfg.node["pylon"].mass is None and cfg.unbalance["fan"].eps == pytest.approx(1j)
    assert cfg.has_wing and cfg.options()[0].startswith("general system: 1 rotor, 1 static, 1 mount nodes")
    example = load_config(EXAMPLE)
    assert set(example.stations) == {"fan_tip", "seal"}
    assert [n for n, node in example.node.items() if node.part == "rotor"] == ["fan", "core"]
    assert set(example.mode) == {"bending", "torsion"}
    assert example.options()  # a general config's options do not need the built-in sections


@pytest.mark.parametrize(
    "data",
    [
        base(),
        {**base(), "system": {"units": "SI", "reference_mass": 2.0, "reference_stiffness": 3.0e5}},
        {**base(), "loads": {"gravity": 9.81, "load_factor": 2.5}, "system": {"units": "SI"}},
        {**base(), "solver": {"rtol": 1e-6, "record_periods": 20}},
        {
            **base(),
            "system": {"units": "SI", "reference_mass": 2.0, "reference_stiffness": 3.0e5},
            "contact": {
                "fan_tip": {
                    **{k: v for k, v in base()["contact"]["fan_tip"].items() if k != "stiffness_ratio"},
                    "stiffness": 6.0e6,
                }
            },
        },
    ],
    ids=["normalised", "SI with references", "SI gravity", "solver", "SI station stiffness"],
)
def test_round_trip_through_toml(data, tmp_path):
    cfg = config_from_dict(data)
    path = tmp_path / "general.toml"
    path.write_text(cfg.to_toml(), encoding="utf-8")
    again = load_config(path)
    assert again == cfg
    assert again.to_dict() == cfg.to_dict()
    assert "rotor" not in cfg.to_dict() and "wing" not in cfg.to_dict()
    assert cfg.replace(solver={"rtol": 1e-7}).solver.rtol == 1e-7


def test_example_round_trips():
    cfg = load_config(EXAMPLE)
    assert config_from_dict(cfg.to_dict()) == cfg


def _set(data: dict, path: str, value):
    *head, last = path.split(".")
    node = data
    for part in head:
        node = node[part]
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return data


DELETE = object()

# (what is changed, its new value, what the line must name)
BAD = {
    "unknown node in a spring": (
        "spring.fan_bearing.nodes",
        ["fan", "pylonn"],
        ("spring.fan_bearing.nodes", "'pylonn'", "unknown node"),
    ),
    "unknown rotor of a station": ("contact.fan_tip.rotor", "fann", ("contact.fan_tip.rotor", "unknown node 'fann'")),
    "unknown static of a station": ("contact.fan_tip.static", "cas", ("contact.fan_tip.static", "unknown node 'cas'")),
    "unknown unbalance node": ("unbalance.fan.node", "fam", ("unbalance.fan.node", "unknown node 'fam'")),
    "unknown participation node": (
        "mode.bending.participation",
        {"pylom": [0.0, 1.0]},
        ("mode.bending.participation", "unknown node 'pylom'"),
    ),
    "unknown force node": ("loads.forces", {"casin": [0.0, 1.0]}, ("loads.forces", "unknown node 'casin'")),
    "station rotor is static": (
        "contact.fan_tip.rotor",
        "casing",
        ("contact.fan_tip.rotor", "static node", "must be a rotor node"),
    ),
    "station static is a rotor": (
        "contact.fan_tip.static",
        "fan",
        ("contact.fan_tip.static", "rotor node", "must be a static node"),
    ),
    "station static is a mount": (
        "contact.fan_tip.static",
        "pylon",
        ("contact.fan_tip.static", "mount node", "must be a static node"),
    ),
    "unbalance on a static node": ("unbalance.fan.node", "casing", ("unbalance.fan.node", "must be a rotor node")),
    "rotor node without mass": ("node.fan.mass", 0.0, ("node.fan", "a rotor node needs a mass > 0")),
    "static node without mass": ("node.casing.mass", DELETE, ("node.casing", "a static node needs a mass > 0", "none")),
    "mount with a mass": ("node.pylon.mass", 1.0, ("node.pylon.mass", "massless")),
    "participation at a static node": (
        "mode.bending.participation",
        {"casing": [0.0, 1.0]},
        ("mode.bending.participation", "casing", "must be a mount node"),
    ),
    "mount no mode moves": ("mode.bending.participation", {"pylon": [0.0, 0.0]}, ("node.pylon", "would be the ground")),
    "no station": ("contact", DELETE, ("at least one contact station", "[contact.NAME]")),
    "no nodes": ("node", DELETE, ("[node.NAME]",)),
    "built-in rotor section": ("rotor", {"zeta": 0.05}, ("[rotor] does not apply", "general", "[node.NAME]")),
    "built-in stator section": ("stator", {"mass_ratio": 0.5}, ("[stator] does not apply", "[spring.NAME]")),
    "built-in wing section": ("wing", {"zeta": 0.0}, ("[wing] does not apply", "[mode.NAME]")),
    "dimensional table": (
        "dimensional",
        {"rotor_mass": 1.0, "rotor_stiffness": 1.0},
        ("[dimensional] does not apply", "SI"),
    ),
    "built-in formulation with nodes": (
        "formulation",
        "coupled",
        ('[node] tables apply to formulation = "general" only', "'coupled'"),
    ),
    "casing held by no spring": ("spring.casing_mount", DELETE, ("node.casing", "no spring holds it", "singular")),
    "fan free in x": ("spring.fan_bearing.stiffness", [0.0, 1.0], ("node.fan", "holds it in x")),
    "spring to itself": (
        "spring.fan_bearing.nodes",
        ["fan", "fan"],
        ("spring.fan_bearing.nodes", "two different nodes"),
    ),
    "ground first": (
        "spring.fan_bearing.nodes",
        ["ground", "fan"],
        ("spring.fan_bearing.nodes", "two different nodes"),
    ),
    "a spring of three nodes": ("spring.fan_bearing.nodes", ["fan", "pylon", "casing"], ("spring.fan_bearing.nodes",)),
    "mode named as a displacement": ("mode.fan_y", {"frequency": 1.0, "mass": 1.0}, ("mode.fan_y", "rename the mode")),
    "node called ground": ("node.ground", {"part": "static", "mass": 1.0}, ("node.ground", "fixed ground")),
    "negative stiffness": ("spring.fan_bearing.stiffness", [1.0, -1.0], ("spring.fan_bearing.stiffness", ">= 0")),
    "negative damping": ("spring.casing_mount.damping", [-0.1, 0.1], ("spring.casing_mount.damping", ">= 0")),
    "zero mode frequency": ("mode.bending.frequency", 0.0, ("mode.bending.frequency = 0.0", "> 0")),
    "zero modal mass": ("mode.bending.mass", 0.0, ("mode.bending.mass = 0.0", "> 0")),
    "bad part": ("node.fan.part", "shaft", ("node.fan.part", "'rotor', 'static' or 'mount'")),
    "negative clearance": ("contact.fan_tip.clearance", -1.0, ("contact.fan_tip.clearance = -1.0", "> 0")),
    "unknown station key": ("contact.fan_tip.clearence", 1.0, ("unknown key 'contact.fan_tip.clearence'", "clearance")),
    "unknown node key": ("node.fan.weight", 1.0, ("unknown key 'node.fan.weight'", "mass")),
    "station offset not a pair": ("contact.fan_tip.static_offset", [1.0], ("contact.fan_tip.static_offset", "pair")),
    "loose key in [contact]": ("contact.clearance", 2.0, ("contact.clearance", "named stations")),
    "reference without SI": ("system", {"reference_mass": 1.0}, ("system.reference_mass", "SI")),
    "unknown units": ("system", {"units": "imperial"}, ("system.units", "'normalised' or 'SI'")),
    "station stiffness in normalised input": (
        "contact.fan_tip.stiffness",
        1.0e6,
        ("contact.fan_tip.stiffness", "SI", "stiffness_ratio"),
    ),
    "negative unbalance": ("unbalance.fan.amount", -1.0, ("unbalance.fan.amount = -1.0", ">= 0")),
    "infinite gravity": ("loads.gravity", math.inf, ("loads.gravity",)),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_input_is_one_line_naming_it(case):
    path, value, needles = BAD[case]
    with pytest.raises(ConfigError) as info:
        config_from_dict(_set(base(), path, value), "bad.toml")
    line = str(info.value)
    assert "\n" not in line and len(line) < LONGEST_LINE, line
    assert line.startswith("bad.toml: "), line
    for needle in needles:
        assert needle in line, line


def test_si_station_stiffness_checks():
    data = {**base(), "system": {"units": "SI"}}
    data["contact"]["fan_tip"]["stiffness"] = 2.0e7
    with pytest.raises(ConfigError, match=r"contact\.fan_tip: give either stiffness .* or stiffness_ratio, not both"):
        config_from_dict(data)
    del data["contact"]["fan_tip"]["stiffness_ratio"]
    # k_ref = 1 N/m (the fan bearing's y stiffness in SI): 2e7 N/m is a ratio of 2e7, beyond the bounds
    with pytest.raises(
        ConfigError,
        match=r"contact\.fan_tip\.stiffness: 20000000.0 N/m\^1 gives stiffness_ratio = 20000000.0 .* within \[1e-06, 1e\+06\]",
    ):
        config_from_dict(data)
    data["contact"]["fan_tip"]["stiffness"] = 20.0
    assert config_from_dict(data).stations["fan_tip"].stiffness == 20.0


def test_a_station_between_two_static_nodes():
    data = base()
    data["node"]["ring"] = {"part": "static", "mass": 0.2}
    data["spring"]["ring"] = {"nodes": ["ring"], "stiffness": [1.0, 1.0]}
    data["contact"]["fan_tip"].update(rotor="ring", static="casing")
    with pytest.raises(ConfigError, match=r"contact\.fan_tip\.rotor: node 'ring' is a static node; it must be a rotor"):
        config_from_dict(data)


def test_a_rotor_held_only_by_its_shaft_has_no_equilibrium():
    """Two rotor nodes joined by a shaft, neither on a bearing: a free rigid body, named by one of its nodes."""
    data = base()
    data["node"]["core"] = {"part": "rotor", "mass": 0.6}
    data["spring"]["shaft"] = {"nodes": ["core", "fan"], "stiffness": [5.0, 5.0]}
    data["spring"]["fan_bearing"]["stiffness"] = [1.0, 0.0]
    with pytest.raises(ConfigError, match=r"node\.(fan|core): no spring holds it in y"):
        config_from_dict(data)
    data["spring"]["core_bearing"] = {"nodes": ["core", "casing"], "stiffness": [1e-6, 1e-6]}
    assert config_from_dict(data).node["core"].mass == 0.6  # a soft bearing is a bearing


def test_named_stations_in_a_built_in_formulation():
    data = {"formulation": "coupled", "contact": {"fan_tip": {"clearance": 1.0}}}
    with pytest.raises(ConfigError, match=r"contact\.fan_tip: named contact stations apply to formulation"):
        config_from_dict(data)


def test_the_cli_exits_2_with_one_line(tmp_path, cli_process):
    """As a user runs it: a station on an unknown node, and a table given twice (TOML rejects it)."""
    bad = _set(base(), "contact.fan_tip.static", "shroud")
    (tmp_path / "bad.toml").write_text(tomli_w.dumps(bad), encoding="utf-8")
    twice = tomli_w.dumps(base()) + '\n[node.fan]\npart = "rotor"\nmass = 2.0\n'
    (tmp_path / "twice.toml").write_text(twice, encoding="utf-8")
    for name, needles in (
        ("bad.toml", ("contact.fan_tip.static", "unknown node 'shroud'")),
        ("twice.toml", ("twice.toml", "invalid TOML", "table [node.fan] is given twice", "each name may appear once")),
    ):
        proc = subprocess.run(
            cli_process.command("simulate", name, "--speed", "1.0"),
            cwd=tmp_path,
            env=cli_process.env(),
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 2, proc.stderr
        line = proc.stderr.strip()
        assert line.startswith("error: ") and "\n" not in line and "Traceback" not in line, proc.stderr
        for needle in needles:
            assert needle in line, line


@pytest.mark.parametrize("case", ["mount no mode moves", "built-in rotor section", "casing held by no spring"])
def test_cli_in_process_exit_2(case, tmp_path, cli):
    path, value, needles = BAD[case]
    (tmp_path / "bad.toml").write_text(tomli_w.dumps(_set(base(), path, value)), encoding="utf-8")
    proc = cli("simulate", "bad.toml", "--speed", "1.0", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    line = proc.stderr.strip()
    assert line.startswith("error: ") and "\n" not in line, proc.stderr
    for needle in needles:
        assert needle in line, line


def _study(tmp_path: Path, axes: str) -> Path:
    (tmp_path / "general.toml").write_text(tomli_w.dumps(base()), encoding="utf-8")
    text = 'base = "general.toml"\n[speed]\nstart = 0.8\nstop = 1.2\nstep = 0.2\n' + axes
    path = tmp_path / "study.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_study_axes_on_named_tables(tmp_path):
    axes = (
        '[[axis]]\nname = "contact.fan_tip.clearance"\nvalues = [1.0, 3.0]\n'
        '[[axis]]\nname = "unbalance.fan.amount"\nvalues = [0.5, 2.0]\n'
    )
    study = load_study(_study(tmp_path, axes))
    got = [(c.stations["fan_tip"].clearance, c.unbalance["fan"].amount) for c in map(study.config, range(4))]
    assert got == [(1.0, 0.5), (1.0, 2.0), (3.0, 0.5), (3.0, 2.0)]
    assert all(study.config(k).stations["fan_tip"].rotor == "fan" for k in range(4))


def test_study_axis_on_a_misspelt_station(tmp_path):
    axes = '[[axis]]\nname = "contact.fan_top.clearance"\nvalues = [1.0, 3.0]\n'
    with pytest.raises(
        ConfigError, match=r"'contact.fan_top.clearance': the config has no \[contact.fan_top\] \(contact: fan_tip\)"
    ):
        load_study(_study(tmp_path, axes))


def _leaves(data, prefix=()):
    for key, value in data.items():
        if isinstance(value, dict):
            yield from _leaves(value, (*prefix, key))
        yield (*prefix, key)


LEAVES = [".".join(p) for p in _leaves(BASE)]
hostile = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**30), 10**30),
    st.text(max_size=30),
    st.booleans(),
    st.lists(st.floats(-5, 5), max_size=4),
    st.lists(st.text(max_size=8), max_size=3),
    st.dictionaries(st.text(max_size=8), st.floats(-5, 5), max_size=3),
    st.just(DELETE),
)


@SETTINGS
@given(changes=st.lists(st.tuples(st.sampled_from(LEAVES), hostile), min_size=1, max_size=3))
def test_hostile_values_give_a_config_or_one_line(changes):
    data = base()
    for path, value in changes:
        try:
            _set(data, path, value)
        except (KeyError, TypeError):
            continue  # an earlier change removed or replaced the table
    try:
        cfg = config_from_dict(data, "fuzz.toml")
    except ConfigError as exc:
        line = str(exc)
        assert "\n" not in line and line.startswith("fuzz.toml: "), line
        return
    assert isinstance(cfg, Config)
    if cfg.formulation == "general":
        assert config_from_dict(cfg.to_dict()) == cfg
