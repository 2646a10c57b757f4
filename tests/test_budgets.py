"""Runs refused before they start when they cannot fit, runs stopped when they leave the model, and API arguments.

An event whose record does not fit in memory, or whose steps cannot fit
``solver.max_steps``, is one line and exit 2 before anything runs; a shaft
that speeds past the model's validity range stops with the status ``speed
out of range`` and keeps its history. ``rubdyn modes`` refuses a system too
large for its dense eigenproblem, and a large general system loads and
assembles in seconds. Every public function names a wrongly typed argument
in one `ConfigError` line.
"""

from __future__ import annotations

import math
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import rubdyn
from conftest import synthetic_loads
from rubdyn.analysis.event import event, event_system, normalised_event, resolve
from rubdyn.config.schema import config_from_dict, load_config
from rubdyn.errors import ConfigError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FAR = 1000.0  # a clearance the orbit never reaches: no rub


def one_line(result, *needles):
    """Exit 2 and one ``error:`` line on stderr that holds every needle."""
    assert result.returncode == 2, result.stderr
    line = result.stderr.strip()
    assert line.startswith("error: ") and "\n" not in line and "Traceback" not in line, result.stderr
    for needle in needles:
        assert needle in line, line
    return line


@pytest.fixture
def example(tmp_path):
    """The windmilling example and its torque curve, in a folder of the test's own."""
    for name in ("windmilling_event.toml", "windmilling_torque.csv"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    return tmp_path / "windmilling_event.toml"


def flat_torque_event(torque, *, release_speed=0.5, duration=50.0, max_steps=None):
    """A rotor-stator event without rub whose air torque is ``torque`` at every speed (a flat table to speed 1)."""
    data = {
        "formulation": "rotor-stator",
        "contact": {"clearance": FAR},
        "event": {
            "inertia": 20.0,
            "release_speed": release_speed,
            "torque_table": [[0.0, torque], [1.0, torque]],
            "duration": duration,
        },
    }
    if max_steps is not None:
        data["solver"] = {"max_steps": max_steps}
    return config_from_dict(data, "test")


# --- events: memory and step budgets, checked before the run ---


def test_an_event_record_larger_than_memory_is_one_line_before_the_run(cli, example, tmp_path):
    """1e6 s at 3500 rpm is 1.9e9 samples (the old code: an internal MemoryError); 1e12 s is past the duration bound."""
    start = time.perf_counter()
    result = cli("event", example, "--rpm", "--duration", "1e6", cwd=tmp_path)
    line = one_line(result, "event.duration = 1e+06 s", "GiB", "at most 2 GiB", "use a duration <=")
    far = one_line(
        cli("event", example, "--rpm", "--duration", "1e12", cwd=tmp_path), "event.duration = 1000000000000.0 s"
    )
    assert "within [0, 1e+12]" in far
    assert time.perf_counter() - start < 60.0
    # the longest duration it offers: 32 samples per period of 3500 rpm, 2 GiB at the bytes of each sample
    longest = float(re.search(r"duration <= ([0-9.e+]+) s", line)[1])
    assert 100.0 < longest < 1e5
    spec = resolve(load_config(example), None, duration=longest)
    cfg = load_config(example)
    event_system(cfg, normalised_event(cfg, spec))  # that duration is accepted
    with pytest.raises(ConfigError, match="GiB"):
        spec = resolve(cfg, None, duration=1.01 * longest)
        event_system(cfg, normalised_event(cfg, spec))


def test_an_event_that_needs_more_steps_than_max_steps_is_refused_with_the_longest_duration():
    """A step spans at most 1/8 of a period at the release speed: 6000 time units at 0.5 need >= 3820 steps."""
    cfg = flat_torque_event(0.0, duration=6000.0, max_steps=1000)
    with pytest.raises(ConfigError, match="solver.max_steps = 1000") as err:
        event(cfg)
    need = 6000.0 * 8.0 * 0.5 / (2.0 * math.pi)
    text = str(err.value)
    assert f"{need:.4g}" in text
    assert f"duration <= {6000.0 * 1000 / need:.4g} (1/omega_r)" in text
    fits = flat_torque_event(0.0, duration=0.99 * 6000.0 * 1000 / need, max_steps=1000)
    event_system(fits, normalised_event(fits, resolve(fits)))  # within the budget: accepted


# --- events: the speed's validity range, checked as the run goes ---


def test_a_shaft_driven_past_the_validity_range_stops_with_a_labelled_status_and_keeps_its_history():
    """A torque of 1e6 on J = 20 (no drag: no balance) passes 2 x max(release 0.5, table end 1.0) = 2.0 at once.

    The old code integrated on (its steps shrinking with the speed) until the step limit.
    """
    cfg = flat_torque_event(1e6, max_steps=100_000)
    ds = event(cfg)
    assert ds.attrs["status"] == "speed out of range"
    assert ds.attrs["speed_limit"] == 2.0
    assert ds.attrs["n_steps"] < 1000
    assert "Omega = 2" in ds.attrs["message"] and "validity range" in ds.attrs["message"]
    assert "validity range" in ds.attrs["verdict"]
    assert ds.sizes["time"] >= 1 and np.all(ds.speed.values <= 2.0)
    assert ds.speed.values[0] == 0.5


def test_a_run_inside_the_range_is_not_stopped():
    """A small flat torque from 0.5: the shaft speeds up (at most 0.01 / J per time unit) and stays below 2.0."""
    ds = event(flat_torque_event(0.01, duration=100.0))
    assert ds.attrs["status"] == "ok"
    assert ds.attrs["speed_limit"] == 2.0
    assert 0.5 < float(ds.speed[-1]) <= 0.5 + 0.01 / 20.0 * 100.0


def test_cli_event_past_the_range_exits_1_and_writes_the_history(cli_process, example, tmp_path):
    """The reported case: a torque table of 1e12 N m to 4000 rpm stops at 8000 rpm, exit 1, the file written."""
    (tmp_path / "huge.csv").write_text("speed, torque\n0, 1e12\n4000, 1e12\n")
    result = cli_process(
        "event", example, "--torque", "huge.csv", "--duration", "1", "--out", "e.nc", cwd=tmp_path, timeout=300
    )
    assert result.returncode == 1, result.stderr
    assert "validity range" in result.stdout
    ds = xr.load_dataset(tmp_path / "e.nc")
    assert ds.attrs["status"] == "speed out of range"
    assert ds.attrs["speed_limit"] == pytest.approx(8000.0)  # rpm, the config's own units
    assert ds.sizes["time"] >= 1


# --- modes: a size checked up front, and assembly in the springs' own DOFs ---


def test_modes_refuse_a_system_above_the_size_limit(cli, monkeypatch):
    """The limit is `MAX_MODE_DOFS` (lowered here, so that a small system passes it): one line, exit 2."""
    import rubdyn.model.modal

    monkeypatch.setattr(rubdyn.model.modal, "MAX_MODE_DOFS", 4)
    with pytest.raises(ConfigError, match="has 10 degrees of freedom; the modes are computed for at most 4"):
        rubdyn.modes(load_config(EXAMPLES / "two_stations.toml"))
    one_line(cli("modes", EXAMPLES / "two_stations.toml"), "at most 4")


def chain_config(n: int) -> str:
    """A general config: ``n`` rotor nodes joined by springs, on a casing, with one station."""
    lines = ['formulation = "general"']
    for i in range(n):
        lines += [f"[node.r{i}]", 'part = "rotor"', f"mass = {1.0 + 0.01 * (i % 7)}"]
    lines += ["[node.casing]", 'part = "static"', "mass = 2.0"]
    for i in range(n - 1):
        lines += [f"[spring.s{i}]", f'nodes = ["r{i}", "r{i + 1}"]', "stiffness = [4.0, 4.1]", "damping = [0.02, 0.03]"]
    lines += ["[spring.b0]", 'nodes = ["r0", "casing"]', "stiffness = [1.0, 1.2]", "damping = [0.1, 0.1]"]
    lines += ["[spring.c]", 'nodes = ["casing"]', "stiffness = [5.0, 5.0]", "damping = [0.1, 0.1]"]
    lines += ["[contact.tip]", 'rotor = "r0"', 'static = "casing"', "clearance = 2.0", "stiffness_ratio = 20.0"]
    lines += ["[unbalance.u]", 'node = "r0"', "amount = 1.0", "phase = 0.0"]
    return "\n".join(lines) + "\n"


def test_spring_matrices_are_the_dense_sums_of_their_outer_products():
    """K = sum k_a d_a d_a^T (the same for C) over the springs, bit for bit, as the dense sum in table order gives it."""
    import tomllib

    from internals import assemble
    from rubdyn.config.system import GROUND

    cfg = config_from_dict(tomllib.loads(chain_config(30)), "chain")
    asm = assemble(cfg)
    n = len(asm.dof_names)
    K, C, zero = np.zeros((n, n)), np.zeros((n, n)), np.zeros((2, n))
    for spring in cfg.spring.values():
        a, b = spring.ends
        Ta, Tb = asm.node_maps[a], asm.node_maps[b] if b != GROUND else zero
        for axis in range(2):
            d = Ta[axis] - Tb[axis]
            K += spring.stiffness[axis] * np.outer(d, d)
            C += spring.damping[axis] * np.outer(d, d)
    assert np.array_equal(asm.K, K) and np.array_equal(asm.C, C)


def test_each_spring_updates_only_the_dofs_it_moves(tmp_path, monkeypatch):
    """Loading and assembling take per spring an outer product of its own DOFs (2 here), not of all of them.

    The dense update of the whole matrices per spring made a 1,500-node system take minutes to load and
    assemble (O(n^2) per spring); the outer products are recorded here as numpy computes them.
    """
    sizes = []
    outer = np.outer

    def recorded(a, b, *args, **kwargs):
        sizes.append(max(np.size(a), np.size(b)))
        return outer(a, b, *args, **kwargs)

    path = tmp_path / "chain.toml"
    path.write_text(chain_config(200))
    monkeypatch.setattr(np, "outer", recorded)
    system = rubdyn.model.build(load_config(path))
    assert system.n_dof == 402
    assert sizes and max(sizes) <= 2


# --- the public functions: one ConfigError line naming a wrongly typed argument ---


@pytest.fixture(scope="module")
def steady(tmp_path_factory):
    """A short steady run of the rotor-stator formulation, and the result file it is written to."""
    cfg = load_config(
        None,
        formulation="rotor-stator",
        solver={"transient_periods": 20, "max_transient_periods": 40, "record_periods": 4, "samples_per_period": 16},
    )
    ds = rubdyn.simulate(cfg, 0.5)
    path = tmp_path_factory.mktemp("steady") / "run.nc"
    rubdyn.write_netcdf(ds, path)
    return cfg, ds, path


@pytest.mark.parametrize("value", [None, {}, "missing.nc", 1.5])
def test_mount_loads_of_a_non_dataset_names_the_argument(value, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match=r"^ds (must be an xarray Dataset|= 'missing.nc': no such result file)"):
        rubdyn.mount_loads(value)


def test_a_result_file_path_is_opened(steady):
    _, ds, path = steady
    from_file, from_memory = rubdyn.mount_loads(path), rubdyn.mount_loads(ds)
    assert np.array_equal(from_file.load_x.values, from_memory.load_x.values)
    assert rubdyn.config_from_dataset(str(path)).formulation == "rotor-stator"


def test_a_file_that_is_not_a_result_is_one_line(tmp_path):
    (tmp_path / "notes.nc").write_text("not a netCDF file\n")
    with pytest.raises(ConfigError, match="not a result file rubdyn can read"):
        rubdyn.mount_loads(tmp_path / "notes.nc")


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"closed": "yes"}, "closed = 'yes': must be True or False"),
        ({"range_bins": 10**9}, "range_bins = 1000000000: must be a whole number of bins from 1 to 1000"),
        ({"mean_bins": 0}, "mean_bins = 0"),
        ({"range_bins": 2.5}, "range_bins = 2.5"),
    ],
)
def test_fatigue_keywords_are_checked(kwargs, needle):
    loads = synthetic_loads(np.linspace(0.0, 1.0, 11), np.sin(np.linspace(0.0, 6.0, 11)), seconds_per_time_unit=1.0)
    curve = {"slope": 5.0, "reference_load": 1.0, "reference_cycles": 1e6}
    with pytest.raises(ConfigError, match=re.escape(needle)):
        rubdyn.fatigue(loads, curve, **kwargs)


def test_fatigue_of_none_names_the_argument():
    with pytest.raises(ConfigError, match="^ds_or_loads must be an xarray Dataset"):
        rubdyn.fatigue(None, {"slope": 5.0, "reference_load": 1.0, "reference_cycles": 1e6})


def test_event_spec_and_start_state_are_checked():
    cfg = flat_torque_event(0.0)
    with pytest.raises(ConfigError, match=r"^spec must be a rubdyn.config.event.Event .* got str 'x'"):
        rubdyn.event(cfg, "x")
    with pytest.raises(ConfigError, match=r"^state0 must have 8 entries for 'rotor-stator'"):
        rubdyn.event(cfg, state0="x")
    with pytest.raises(ConfigError, match="^progress must be a function or None"):
        rubdyn.event(cfg, progress=3)


@pytest.mark.parametrize(
    ("call", "needle"),
    [
        (lambda cfg, p: rubdyn.simulate(cfg, 0.5, state0="x"), "state0 must have 8 entries"),
        (lambda cfg, p: rubdyn.simulate_batch(cfg, [0.5], states0="x"), "states0 must have one state per speed"),
        (lambda cfg, p: rubdyn.sweep(cfg, keep=3), "keep must be a list among"),
        (lambda cfg, p: rubdyn.sweep(cfg, 0.5, 0.6, 0.1, progress=3), "progress must be a function or None"),
        (lambda cfg, p: rubdyn.ramp(cfg, _profile(), settle="yes"), "settle = 'yes': must be True or False"),
        (lambda cfg, p: rubdyn.ramp(cfg, _profile(), dt="x"), "dt must be a finite number > 0"),
        (lambda cfg, p: rubdyn.ramp_waterfall(None), "ds must be an xarray Dataset"),
        (lambda cfg, p: rubdyn.ramp_envelope({}), "ds must be an xarray Dataset"),
        (lambda cfg, p: rubdyn.load_envelope(None), "ds must be an xarray Dataset"),
        (lambda cfg, p: rubdyn.load_envelope(p, bins=10**9), "bins = 1000000000: must be a whole number"),
        (lambda cfg, p: rubdyn.load_spectrum([]), "ds must be an xarray Dataset"),
        (lambda cfg, p: rubdyn.config_from_dataset({}), "ds must be an xarray Dataset"),
        (lambda cfg, p: rubdyn.write_netcdf(None, "x.nc"), "ds must be an xarray Dataset"),
        (lambda cfg, p: rubdyn.write_netcdf(xr.Dataset(), 3), "path must be a path"),
        (lambda cfg, p: rubdyn.modes(cfg, speed="x"), "speed must be a speed >= 0"),
        (lambda cfg, p: rubdyn.load_config(3), "path must be a path"),
        (lambda cfg, p: rubdyn.load_study(None), "path must be a path"),
        (lambda cfg, p: rubdyn.run_study(None, "store"), "study must be a rubdyn study"),
    ],
)
def test_public_functions_name_a_wrongly_typed_argument(call, needle, steady, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg, _, path = steady
    with pytest.raises(ConfigError, match="^" + re.escape(needle)):
        call(cfg, path)


def _profile():
    return rubdyn.ramp_profile(kind="linear", start=0.6, stop=0.5, rate=0.01)
