"""Size and step-budget limits (`rubdyn.config.limits`): refused up front, in one line, with the number."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import rubdyn
from internals import get_tableau
from rubdyn.analysis import simulate as simulate_module
from rubdyn.analysis.study import load_study
from rubdyn.analysis.sweep import check_sweep, speed_grid, sweep
from rubdyn.config.limits import MAX_RECORD_SAMPLES, STABILITY_RADIUS
from rubdyn.config.schema import config_from_dict
from rubdyn.errors import ConfigError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rubdyn", *args], capture_output=True, text=True, timeout=120)


def _one_error_line(res: subprocess.CompletedProcess) -> str:
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    return lines[0]


@pytest.mark.parametrize("method", sorted(STABILITY_RADIUS))
def test_stability_radius_bounds_the_region(method) -> None:
    """No point of {z : |R(z)| <= 1} lies farther out than the constant (scanned from the tableau)."""
    tab = get_tableau(method)
    s = tab.n_stages
    a, b = tab.a[:s, :s], tab.b

    def amplification(z: complex) -> float:
        return abs(1 + z * b @ np.linalg.solve(np.eye(s) - z * a, np.ones(s)))

    radii = np.linspace(0.01, 2 * STABILITY_RADIUS[method], 500)
    farthest = 0.0
    for angle in np.linspace(0.0, 2 * np.pi, 121):
        stable = [r for r in radii if amplification(r * np.exp(1j * angle)) <= 1.0]
        farthest = max(farthest, max(stable, default=0.0))
    assert 0.9 * STABILITY_RADIUS[method] < farthest <= STABILITY_RADIUS[method]


def test_a_hopeless_run_is_refused_at_once() -> None:
    """--speed 1e-6: 400 periods of 6.3e6 time units; it ran 8 minutes into the step limit."""
    start = time.perf_counter()
    line = _one_error_line(run_cli("simulate", "--speed", "1e-6"))
    assert time.perf_counter() - start < 30
    assert "max_steps = 50000000" in line and "speed 1e-06" in line


@pytest.mark.slow  # some 45 s; the refusal itself is checked in the default suite by the cases above
def test_a_refused_run_would_have_hit_the_step_limit(monkeypatch) -> None:
    """Just below the refusal threshold, the run (check switched off) indeed stops at the step limit."""
    cfg = rubdyn.Config(formulation="coupled", solver={"max_steps": 20_000})
    with pytest.raises(ConfigError, match=r"use a speed >= ([0-9.e+-]+)") as info:
        rubdyn.simulate(cfg, 1e-4)
    threshold = float(str(info.value).split("use a speed >= ")[1].split(",")[0])
    monkeypatch.setattr(simulate_module, "check_step_budget", lambda *args, **kwargs: None)
    ds = rubdyn.simulate(cfg, 0.99 * threshold)
    assert ds.attrs["status"] == "step limit reached"


@pytest.mark.parametrize("formulation", ["coupled", "rotor-stator", "paper"])
def test_default_sweeps_and_examples_pass_the_checks(formulation) -> None:
    grid = speed_grid(0.2, 2.0, 0.01)
    check_sweep(rubdyn.Config(formulation=formulation), grid, "both")
    check_sweep(rubdyn.Config(formulation=formulation), speed_grid(0.2, 2.0, 0.001), "cold", workers=2)
    for path in sorted(EXAMPLES.glob("*.toml")):
        if path.name.startswith("study") or rubdyn.load_config(path).formulation == "general":
            continue  # a study file, or a general system (a built-in formulation does not apply to it)
        check_sweep(rubdyn.load_config(path, formulation=formulation), grid, "both")


def test_sweep_too_large_for_memory_is_refused() -> None:
    """--step 2e-6 over 0.2..2.0: 900001 speeds x 2 directions of 100 strobe periods (7.7 GiB)."""
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"900001 speeds x 2 direction.*GiB"):
        sweep(rubdyn.Config(), 0.2, 2.0, 2e-6)
    assert time.perf_counter() - start < 10
    assert "900001 speeds" in _one_error_line(run_cli("sweep", "--step", "2e-6"))


def test_a_step_too_small_to_count_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="1e-300 gives .* speeds; at most"):
        speed_grid(0.2, 2.0, 1e-300)


def test_record_window_is_bounded() -> None:
    config_from_dict({"solver": {"record_periods": 20_000}})  # 1.28 M samples: fine
    with pytest.raises(ConfigError, match=rf"100000 x 64 = 6400000 samples per run; at most {MAX_RECORD_SAMPLES}"):
        config_from_dict({"solver": {"record_periods": 100_000}})


STUDY_GRID = """
[[axis]]
name = "contact.friction"
start = 0.0
stop = 0.3
num = 100000
[[axis]]
name = "contact.clearance"
start = 1.0
stop = 3.0
num = 100000
"""

STUDY_SAMPLED = """
[sampling]
samples = {samples}
[[sampling.parameter]]
name = "contact.clearance"
low = 1.5
high = 2.5
"""


def test_study_with_too_many_tasks_is_refused(tmp_path) -> None:
    path = tmp_path / "grid.toml"
    path.write_text(STUDY_GRID)
    with pytest.raises(ConfigError, match="10000000000 tasks"):
        load_study(path)


@pytest.mark.parametrize("samples, needle", [(10_000_000, "less than or equal to 1000000"), (1_000_000, "GiB")])
def test_sampled_study_too_large_is_refused(tmp_path, samples, needle) -> None:
    path = tmp_path / "sampled.toml"
    path.write_text(STUDY_SAMPLED.format(samples=samples))
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=needle):
        load_study(path)
    assert time.perf_counter() - start < 10


# --------------------------------------------------------------------------
# physical bounds of general systems, engines, events and fatigue curves
# --------------------------------------------------------------------------

TWO_STATIONS = EXAMPLES / "two_stations.toml"
EVENT_EXAMPLE = EXAMPLES / "windmilling_event.toml"


def _toml(path: Path, **changes) -> dict:
    """The example at ``path`` as a dict, with dotted keys replaced (``{"node.fan.mass": 1e300}``)."""
    import tomllib

    data = tomllib.loads(path.read_text())
    for dotted, value in changes.items():
        *head, last = dotted.split(".")
        node = data
        for part in head:
            node = node.setdefault(part, {})
        node[last] = value
    return data


def _refused(data: dict, *needles: str) -> str:
    with pytest.raises(ConfigError) as info:
        config_from_dict(data, "bad.toml")
    line = str(info.value)
    assert "\n" not in line and line.startswith("bad.toml: "), line
    for needle in needles:
        assert needle in line, line
    return line


RANGE = "within [1e-06, 1e+06]"
GENERAL_BOUNDS = {
    "huge node mass": ("node.fan.mass", 1e300, ("node.fan.mass = 1e+300", "reference mass", RANGE)),
    "tiny node mass": ("node.fan.mass", 1e-300, ("node.fan.mass = 1e-300", "reference mass", RANGE)),
    "huge spring stiffness": ("spring.shaft.stiffness", [4.0, 1e7], ("spring.shaft.stiffness", "0 or a ratio", RANGE)),
    "tiny spring stiffness": ("spring.shaft.stiffness", [1e-300, 4.0], ("spring.shaft.stiffness", RANGE)),
    "huge spring damping": ("spring.shaft.damping", [1e7, 0.0], ("spring.shaft.damping", "within [0, 1e+06]")),
    "huge mode frequency": ("mode.bending.frequency", 1e300, ("mode.bending.frequency = 1e+300", RANGE)),
    "tiny mode frequency": ("mode.bending.frequency", 1e-300, ("mode.bending.frequency = 1e-300", RANGE)),
    "huge modal mass": ("mode.bending.mass", 1e300, ("mode.bending.mass = 1e+300", RANGE)),
    "modal stiffness": ("mode.bending.frequency", 1e-5, ("mode.bending: its modal stiffness", RANGE)),
    "huge damping ratio": ("mode.bending.damping_ratio", 1e300, ("mode.bending.damping_ratio", "within [0, 100]")),
    "huge participation": (
        "mode.bending.participation",
        {"pylon_front": [0.0, 1e4], "pylon_rear": [0.0, 0.9]},
        ("mode.bending.participation.pylon_front", "within [-1000, 1000]"),
    ),
    "huge clearance": ("contact.fan_tip.clearance", 1e300, ("contact.fan_tip.clearance = 1e+300", RANGE)),
    "tiny clearance": ("contact.fan_tip.clearance", 1e-300, ("contact.fan_tip.clearance = 1e-300", RANGE)),
    "tiny radius": ("contact.fan_tip.radius", 1e-300, ("contact.fan_tip.radius", RANGE)),
    "huge offset": (
        "contact.fan_tip.static_offset",
        [0.0, 1e300],
        ("contact.fan_tip.static_offset", "[-1e+06, 1e+06]"),
    ),
    "huge contact damping": ("contact.seal.damping", 1e300, ("contact.seal.damping", "within [0, 1e+06]")),
    "huge friction": ("contact.seal.friction", 1e300, ("contact.seal.friction", "within [0, 10]")),
    "huge unbalance": ("unbalance.fan.amount", 1e300, ("unbalance.fan.amount = 1e+300", "within [0, 1e+06]")),
    "huge gravity": ("loads.gravity", -1e300, ("loads.gravity = -1e+300", "[-1e+06, 1e+06]")),
    "huge load factor": ("loads.load_factor", 1e300, ("loads.load_factor", "[-1000, 1000]")),
    "huge force": ("loads.forces", {"casing": [1e300, 0.0]}, ("loads.forces.casing", "[-1e+06, 1e+06]")),
}


@pytest.mark.parametrize("case", list(GENERAL_BOUNDS), ids=list(GENERAL_BOUNDS))
def test_a_general_value_beyond_its_bounds_is_one_line_naming_it(case) -> None:
    """Each was accepted before, and gave garbage modes, nan shares, overflow or an internal error."""
    key, value, needles = GENERAL_BOUNDS[case]
    _refused(_toml(TWO_STATIONS, **{key: value}), *needles)


def test_values_at_the_bounds_are_accepted() -> None:
    data = _toml(
        TWO_STATIONS,
        **{
            "node.seal.mass": 1e-6,
            "spring.shaft.stiffness": [1e6, 1e6],
            "spring.shaft.damping": [0.0, 1e6],
            "mode.bending.damping_ratio": 100.0,
            "unbalance.core.amount": 0.0,
        },
    )
    cfg = config_from_dict(data)
    assert cfg.node["seal"].mass == 1e-6 and cfg.mode["bending"].damping_ratio == 100.0


def test_huge_or_tiny_masses_were_meaningless_modes_and_now_exit_2(cli, tmp_path) -> None:
    """``node.fan.mass = 1e300`` gave zeta = -1; ``1e-300`` numpy warnings on stderr; both are one line now."""
    for value in ("1e300", "1e-300"):
        text = TWO_STATIONS.read_text().replace(
            '[node.fan]\npart = "rotor"\nmass = 1.0', f'[node.fan]\npart = "rotor"\nmass = {value}'
        )
        assert f"mass = {value}" in text
        (tmp_path / "bad.toml").write_text(text)
        res = cli("modes", "bad.toml", cwd=tmp_path)
        line = _one_error_line(res)
        assert "node.fan.mass" in line and RANGE in line and "Warning" not in res.stderr


def test_a_huge_mode_frequency_is_no_internal_error(cli, tmp_path) -> None:
    text = TWO_STATIONS.read_text().replace("frequency = 0.73", "frequency = 1e300")
    (tmp_path / "bad.toml").write_text(text)
    line = _one_error_line(cli("modes", "bad.toml", cwd=tmp_path))
    assert "mode.bending.frequency = 1e+300" in line and "internal error" not in line


SI = {"system": {"units": "SI"}}


def test_si_values_are_bounded_in_their_units_and_relative_to_the_references() -> None:
    base = {**_toml(TWO_STATIONS), **SI}
    # the fan's mass is the reference's share: named in kg before it becomes the reference
    _refused({**base, "node": {**base["node"], "fan": {"part": "rotor", "mass": 1e300}}}, "node.fan.mass", "kg")
    # within the kg bounds, but 1e-7 of the reference (the rotor nodes' 1.6 kg)
    line = _refused(
        {**base, "node": {**base["node"], "seal": {"part": "static", "mass": 1.6e-7}}},
        "node.seal.mass = 1.6e-07 kg",
        "reference mass (1.6 kg)",
        RANGE,
    )
    assert "of 1e-07" in line
    # a wing mode's frequency in Hz, relative to omega_ref
    mode = {**base["mode"]["bending"], "frequency": 1e7}
    _refused({**base, "mode": {**base["mode"], "bending": mode}}, "mode.bending.frequency = 10000000.0 Hz", RANGE)
    # a derived reference out of the SI bounds is named as the system's
    nodes = {name: ({**n, "mass": 9e11} if n.get("part") == "rotor" else n) for name, n in base["node"].items()}
    _refused({**base, "node": nodes}, "system: the reference mass", "[1e-09, 1e+12]")


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_an_engine_top_speed_and_cutoff_are_bounded_relative_to_omega_ref() -> None:
    pytest.importorskip("ross")
    engine = EXAMPLES / "engine" / "engine.toml"
    data = rubdyn.config.schema.resolve_paths(_toml(engine), engine)
    _refused({**data, "rotor_model": {**data["rotor_model"], "cutoff": 1e300}}, "rotor_model.cutoff = 1e+300 Hz", RANGE)
    _refused(
        {**data, "rotor_model": {**data["rotor_model"], "top_speed": 1e-300}}, "rotor_model.top_speed", "rpm", RANGE
    )


EVENT_BOUNDS = {
    "blade_off": (1e300, ("event.blade_off = 1e+300", "<= 1e+06")),
    "release_speed": (1e300, ("event.release_speed = 1e+300 rpm", RANGE)),
    "inertia": (1e300, ("event.inertia = 1e+300 kg m^2", "within [1e-18, 1e+18]")),
    "torque_scale": (1e300, ("event.torque_scale", "<= 1e+06")),
    "drag": ([0.0, 1e300, 0.0], ("event.drag[1] = 1e+300 N m s", "within [0, 1e+18]")),
    "duration": (1e300, ("event.duration = 1e+300 s", "within [0, 1e+12]")),
    "release_duration": (30.0, ("event.release_duration = 30.0", "within [0, 20]")),
    "windmill": ({"stall_torque": 1e300, "free_speed": 3000.0}, ("event.windmill.stall_torque = 1e+300 N m",)),
}


@pytest.mark.parametrize("key", list(EVENT_BOUNDS), ids=list(EVENT_BOUNDS))
def test_an_event_value_beyond_its_bounds_is_one_line_naming_it(key) -> None:
    value, needles = EVENT_BOUNDS[key]
    data = _toml(EVENT_EXAMPLE, **{f"event.{key}": value})
    if key == "windmill":
        del data["event"]["torque"]
    _refused(data, *needles)


def test_drag_of_two_coefficients_says_it_takes_three() -> None:
    line = _refused(_toml(EVENT_EXAMPLE, **{"event.drag": [20.0, 0.5]}), "event.drag = [20.0, 0.5]")
    assert "three coefficients [d0, d1, d2]" in line and "pair" not in line


def test_blade_off_on_the_command_line_is_one_line_naming_it(cli, tmp_path) -> None:
    """``--blade-off 1e300`` printed numpy overflow warnings and "...unbalance's own inertia nan"."""
    for name in ("windmilling_event.toml", "windmilling_torque.csv"):
        (tmp_path / name).write_text((EXAMPLES / name).read_text())
    res = cli("event", "windmilling_event.toml", "--blade-off", "1e300", cwd=tmp_path)
    line = _one_error_line(res)
    assert "blade_off = 1e+300" in line and "<= 1e+06" in line and "nan" not in line, res.stderr
    assert "Warning" not in res.stderr


FATIGUE_BOUNDS = {
    "slope": (1e300, ("fatigue.slope = 1e+300", "(0, 100]")),
    "reference_cycles": (0.5, ("fatigue.reference_cycles = 0.5", "[1, 1e+30]")),
    "diversion_minutes": (1e300, ("fatigue.diversion_minutes", "(0, 10000]")),
    "reference_load": (1e300, ("fatigue.reference_load = 1e+300 N", "within [1e-12, 1e+12]")),
    "endurance_limit": (1e300, ("fatigue.endurance_limit = 1e+300 N", "within [0, 1e+12]")),
}


@pytest.mark.parametrize("key", list(FATIGUE_BOUNDS), ids=list(FATIGUE_BOUNDS))
def test_a_fatigue_value_beyond_its_bounds_is_one_line_naming_it(key) -> None:
    value, needles = FATIGUE_BOUNDS[key]
    _refused(_toml(EVENT_EXAMPLE, **{f"fatigue.{key}": value}), *needles)


def test_a_diversion_argument_beyond_a_week_is_refused() -> None:
    from conftest import synthetic_loads

    t = np.linspace(0.0, 1.0, 65)
    loads = synthetic_loads(t, np.sin(2 * np.pi * t), seconds_per_time_unit=1.0)
    curve = {"slope": 4.0, "reference_load": 1.0, "reference_cycles": 1e6}
    with pytest.raises(ConfigError, match=r"duration = 1e\+300: a diversion must last a time within \(0, 10000\]"):
        rubdyn.fatigue(loads, curve, duration=1e300)


def test_a_cycle_far_above_the_reference_is_infinite_damage_without_a_warning() -> None:
    curve = config_from_dict({"fatigue": {"slope": 100.0, "reference_load": 1e-6, "reference_cycles": 1.0}}).fatigue
    with np.errstate(all="raise"):
        damage = curve.damage_per_cycle(np.array([1e6, 1e-6]))
    assert damage[0] == np.inf and damage[1] == 1.0


def test_every_example_loads() -> None:
    """The bounds leave every shipped config valid (their results are those of the previous release)."""
    for path in sorted(EXAMPLES.glob("**/*.toml")):
        if path.name.startswith("study") or path.name == "fan_rotor.toml":
            continue
        if "engine" in path.parts and importlib.util.find_spec("ross") is None:
            continue
        assert rubdyn.load_config(path) is not None


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--speed", "1e300"],
        ["simulate", "--speed", "1e200"],
        ["sweep", "--start", "1e300", "--stop", "1e300"],
        ["simulate", str(EXAMPLES / "dimensional.toml"), "--rpm", "--speed", "1e300"],
        ["sweep", "--start", "1e-300"],
        ["simulate", "--speed", "1e-300"],
    ],
)
def test_a_speed_beyond_every_frequency_bound_is_one_line(cli, argv) -> None:
    """``simulate --speed 1e300`` printed a summary with exit 0 (amplitudes 0 at an infinite speed, numpy warnings);
    ``sweep --start 1e-300`` was an internal ZeroDivisionError."""
    line = _one_error_line(cli(*argv))
    assert "[1e-06, 1e+06]" in line or "(1e-06 to 1e+06 times omega_r)" in line
