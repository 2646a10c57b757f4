"""Size and step-budget limits (`rubdyn.config.limits`): refused up front, in one line, with the number."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import rubdyn
from rubdyn.analysis import simulate as simulate_module
from rubdyn.analysis.study import load_study
from rubdyn.analysis.sweep import check_sweep, speed_grid, sweep
from rubdyn.config.limits import MAX_RECORD_SAMPLES, STABILITY_RADIUS
from rubdyn.config.schema import config_from_dict
from rubdyn.errors import ConfigError
from rubdyn.timeint.tableaux import get_tableau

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
