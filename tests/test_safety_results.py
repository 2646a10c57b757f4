"""Finished work is never lost, and labels say only what is known.

Ctrl-C during a sweep, a point that raises, an undamped resonance, a damaged study store, and the
runaway label. CLI cases run as a user runs them: ``python -m rubdyn ...`` in a subprocess.
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from rubdyn.config.schema import Config

QUICK = {
    "transient_periods": 40,
    "warm_transient_periods": 10,
    "max_transient_periods": 200,
    "record_periods": 16,
    "samples_per_period": 32,
}
QUICK_TOML = "".join(f"{k} = {v}\n" for k, v in QUICK.items())
INTERRUPTED_EXIT = 130
SWEEP_RUNNING_S = 3.0  # after the imports: the sweep is under way
SIGINT_REPEAT_S = 1.0  # long enough for the first Ctrl-C to have stopped the sweep before the next one
STUDY = (
    "[speed]\nstart = 1.0\nstop = 1.4\nstep = 0.2\ndirection = 'both'\n"
    "[[axis]]\nname = 'contact.friction'\nvalues = [0.05, 0.15]\n[config.solver]\n" + QUICK_TOML
)


def rubdyn(*args: str | Path, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rubdyn", *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=timeout
    )


# --- Ctrl-C -------------------------------------------------------------------------------


# The CLI in a child process, its imports done before it says "ready": the first Ctrl-C then
# surely reaches a running sweep, however loaded the machine is.
CLI_AFTER_IMPORTS = (
    "import sys; import rubdyn.cli.app as app; import rubdyn.analysis.sweep, rubdyn.io, rubdyn.plots.style; "
    "print('ready', flush=True); sys.argv = ['rubdyn', *sys.argv[1:]]; app.main()"
)


# both directions (the second sweep chain too) with -m slow; one direction in the default suite
@pytest.mark.parametrize("direction", ["up", pytest.param("both", marks=pytest.mark.slow)])
def test_repeated_ctrl_c_still_writes_the_finished_points(tmp_path: Path, direction: str) -> None:
    """Three Ctrl-C, a second apart: the first asks to finish, the later ones must not discard the finished points."""
    out = tmp_path / "sweep.nc"
    args = ["sweep", "--start", "0.2", "--stop", "2.0", "--step", "0.002", "--direction", direction, "--out", str(out)]
    proc = subprocess.Popen(
        [sys.executable, "-c", CLI_AFTER_IMPORTS, *args],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(SWEEP_RUNNING_S)
    for _ in range(3):
        proc.send_signal(signal.SIGINT)
        time.sleep(SIGINT_REPEAT_S)
    stdout, stderr = proc.communicate(timeout=600)
    # a Ctrl-C that comes after the file is written may end the exiting process by the signal itself
    assert proc.returncode in (INTERRUPTED_EXIT, -signal.SIGINT), stderr
    assert out.is_file(), stderr
    assert "wrote" in stdout and "interrupted: the file holds the points finished so far" in stderr
    ds = xr.open_dataset(out, engine="h5netcdf").load()
    assert ds.attrs["interrupted"] == 1
    done = ds.regime.values != "not-run"
    assert 0 < done.sum() < done.size
    # a finished point is a whole result: a regime and a status; a point not run has neither
    assert np.all(ds.status.values[done] != "")
    assert np.all(ds.status.values[~done] == "")


# --- a point that raises ------------------------------------------------------------------


@pytest.mark.parametrize("direction", ["up", "cold"])
def test_a_point_that_raises_is_labelled_and_the_sweep_goes_on(monkeypatch, direction: str) -> None:
    from rubdyn.analysis import sweep as sweep_module
    from rubdyn.model import system as model

    cfg = Config.model_validate({"formulation": "rotor-stator", "solver": QUICK})
    bad = 1.1
    real = model.initial_state

    def initial_state(cfg, speed, system=None):
        if abs(speed - bad) < 1e-9:
            raise MemoryError("no room for this point")
        return real(cfg, speed, system)

    real_warm = model.warm_state

    def warm_state(cfg, speed, previous, system=None):
        if abs(speed - bad) < 1e-9:
            raise MemoryError("no room for this point")
        return real_warm(cfg, speed, previous, system)

    monkeypatch.setattr(sweep_module.model, "initial_state", initial_state)
    monkeypatch.setattr(sweep_module.model, "warm_state", warm_state)
    ds = sweep_module.sweep(cfg, 1.0, 1.2, 0.1, direction)
    assert list(ds.speed.values) == [1.0, 1.1, 1.2]
    at = ds.sel(speed=bad, direction=direction)
    assert str(at.regime.values) == "failed" and str(at.status.values) == "error"
    assert "MemoryError: no room for this point" in str(at.message.values)
    assert math.isnan(float(at.rotor_max))
    others = ds.sel(direction=direction).drop_sel(speed=bad)
    assert set(others.status.values) == {"ok"} and np.isfinite(others.rotor_max.values).all()
    assert ds.attrs["interrupted"] == 0


def test_a_compiled_run_that_raises_is_labelled_and_the_chain_goes_on(monkeypatch) -> None:
    from rubdyn.analysis import sweep as sweep_module

    cfg = Config.model_validate({"formulation": "rotor-stator", "solver": QUICK})
    real = sweep_module.run_point

    def run_point(omega, *args):
        if abs(omega - 1.1) < 1e-9:
            raise FloatingPointError("overflow")
        return real(omega, *args)

    monkeypatch.setattr(sweep_module, "run_point", run_point)
    ds = sweep_module.sweep(cfg, 1.0, 1.2, 0.1, "both")
    assert list(ds.regime.sel(speed=1.1).values) == ["failed", "failed"]
    assert (ds.status.sel(speed=[1.0, 1.2]).values == "ok").all()
    # every point fails: still a whole dataset, every variable there and empty
    everything = sweep_module.sweep(cfg, speeds=[1.1], direction="up")
    assert str(everything.regime.values[0, 0]) == "failed"
    assert np.isnan(everything.rotor_max.values).all() and np.isnan(everything.contact_fraction.values).all()


# --- undamped resonance -------------------------------------------------------------------


def test_undamped_rotor_at_its_natural_frequency_simulates_and_sweeps(tmp_path: Path) -> None:
    """``rotor.zeta = 0`` (allowed) at Omega = 1: the rotor's linear response has no steady state."""
    config = tmp_path / "undamped.toml"
    config.write_text("formulation = 'rotor-stator'\n[rotor]\nzeta = 0.0\n[solver]\n" + QUICK_TOML)
    out = tmp_path / "sim.nc"
    res = rubdyn("simulate", config, "--speed", "1.0", "--out", out, cwd=tmp_path)
    assert res.returncode in (0, 1), res.stderr
    assert "internal error" not in res.stderr and out.is_file()
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert np.all(ds.state_initial.values == 0.0)  # started from rest
    sweep_out = tmp_path / "sweep.nc"
    res = rubdyn("sweep", config, "--start", "0.9", "--stop", "1.1", "--step", "0.1", "--out", sweep_out, cwd=tmp_path)
    assert "internal error" not in res.stderr and sweep_out.is_file(), res.stderr
    sw = xr.open_dataset(sweep_out, engine="h5netcdf")
    assert not (sw.regime.values == "not-run").any()
    assert np.isclose(sw.speed.values, 1.0).any()


def test_undamped_resonance_start_is_rest() -> None:
    """The exact undamped resonance, and one a hair away (its linear amplitude beyond the runaway level)."""
    from rubdyn.model import system as model

    cfg = Config.model_validate({"formulation": "rotor-stator", "rotor": {"zeta": 0.0}})
    for speed in (1.0, 1.0 + 1e-12):
        assert np.all(model.initial_state(cfg, speed) == 0.0)
    state, touches = model.linear_steady_state(cfg, 1.0)
    assert touches and np.isnan(state).all()


def test_paper_undamped_rotor_resonance_starts_the_wing_on_its_forced_solution() -> None:
    """Paper formulation, ``rotor.zeta = 0`` at Omega = 1: the whole linear solve is singular, the wing's is not.

    The wing row is gamma_w w'' + kappa_w w = Omega^2 Im(eps_m e^{i Omega t}) (eq. 10/13, no wing damping by
    default): with eps_m = i (Table 1), gamma_w = 3, kappa_w = 1.6, its amplitude at Omega = 1 is
    1 / (1.6 - 3) at t = 0, and rotor and stator sit at rest relative to it.
    """
    from rubdyn.model import system as model

    cfg = Config.model_validate({"formulation": "paper", "rotor": {"zeta": 0.0}})
    state = model.initial_state(cfg, 1.0)
    wing = 1.0 / (1.6 - 3.0)
    n = 5
    np.testing.assert_allclose(state[[1, 3, 4]], wing, rtol=1e-12)
    assert np.all(state[[0, 2]] == 0.0) and np.all(state[n:] == 0.0)


def test_paper_undamped_wing_resonance_says_there_is_no_steady_state() -> None:
    from rubdyn.analysis.simulate import simulate
    from rubdyn.model import system as model

    cfg = Config.model_validate({"formulation": "paper", "wing": {"zeta": 0.0}, "solver": QUICK})
    resonance = math.sqrt(1.6 / 3.0)  # sqrt(kappa_w / gamma_w), Table 1
    ds = simulate(cfg, resonance)
    # from rest the wing grows linearly, still below the runaway amplitude at the end of this short run
    assert ds.attrs["status"] == "ok" and "undamped resonance" in ds.attrs["message"]
    assert "friction" not in ds.attrs["message"]
    off = simulate(cfg, 0.5)
    assert off.attrs["message"] == "ok"
    assert model.paper_wing_response(cfg, resonance) is None


# --- runaway labels -----------------------------------------------------------------------


def test_runaway_without_friction_names_no_friction_cause(tmp_path: Path) -> None:
    config = tmp_path / "big.toml"
    config.write_text("[rotor]\nunbalance = [0.0, 3000.0]\n[contact]\nfriction = 0.0\n")
    res = rubdyn("simulate", config, "--speed", "2.0", "--spectrum-plot", "spectrum.png", cwd=tmp_path)
    assert res.returncode == 1, res.stderr  # finished, but the physics ended the run early
    assert "runaway" in res.stdout
    text = " ".join((res.stdout + res.stderr).split())
    assert "friction" not in text and "dry whip" not in text
    # the spectrum figure is not drawn, and the user is told
    assert not (tmp_path / "spectrum.png").exists()
    assert "--spectrum-plot: not written" in text


def test_friction_driven_runaway_is_named() -> None:
    """Started on the deep linear orbit, the rotor-stator case rolls backward into dry whip at Omega = 1."""
    from rubdyn.analysis.simulate import simulate

    cfg = Config.model_validate({"formulation": "rotor-stator", "solver": {"initial": "linear"}})
    ds = simulate(cfg, 1.0)
    assert ds.attrs["status"] == "runaway"
    assert "friction-driven backward whirl" in ds.attrs["message"]
    frictionless = Config.model_validate({"formulation": "rotor-stator", "contact": {"friction": 0.0}})
    from rubdyn.model import system as model

    system = model.build(frictionless)
    assert model.runaway_cause(frictionless, system, 1.0, 0.0, np.zeros(system.n_state)) is None


# --- study resume checks the data ---------------------------------------------------------


def _values(store: Path) -> dict[str, np.ndarray]:
    ds = xr.open_zarr(store, zarr_format=2).load()
    return {name: ds[name].values for name in ("rotor_max", "regime", "contact_fraction", "task_status")}


@pytest.mark.slow  # three serial studies through the CLI (about 12 s)
def test_study_resume_repairs_damaged_chunks(tmp_path: Path) -> None:
    study = tmp_path / "study.toml"
    study.write_text(STUDY)
    store = tmp_path / "s.zarr"
    run = ("study", study, "--out", store, "--scheduler", "serial")
    first = rubdyn(*run, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    good = _values(store)
    assert (good["task_status"] == 1).all()

    (store / "rotor_max" / "1.0.0").unlink()  # task 1's amplitudes deleted
    chunk = store / "regime" / "0.0.0"  # task 0's regimes truncated
    chunk.write_bytes(chunk.read_bytes()[:10])
    res = rubdyn(*run, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "2 repaired" in res.stdout and "0 already done" in res.stdout
    repaired = _values(store)
    for name, values in good.items():
        np.testing.assert_array_equal(repaired[name], values, err_msg=name)

    status = store / "task_status" / "1"  # a truncated status chunk: rerun that task, not an internal error
    status.write_bytes(status.read_bytes()[:3])
    res = rubdyn(*run, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "1 already done, 1 repaired" in res.stdout
    for name, values in good.items():
        np.testing.assert_array_equal(_values(store)[name], values, err_msg=name)

    res = rubdyn(*run, cwd=tmp_path)  # nothing left to repair
    assert "2 already done, 0 repaired" in res.stdout
    plots = rubdyn("plot-study", store, "--out", tmp_path / "maps", cwd=tmp_path)
    assert plots.returncode == 0, plots.stderr


def test_plot_study_on_a_damaged_store_is_one_line(tmp_path: Path) -> None:
    study = tmp_path / "study.toml"
    study.write_text(STUDY)
    store = tmp_path / "s.zarr"
    assert rubdyn("study", study, "--out", store, "--scheduler", "serial", cwd=tmp_path).returncode == 0
    chunk = store / "rotor_max" / "0.0.0"
    chunk.write_bytes(chunk.read_bytes()[:10])
    res = rubdyn("plot-study", store, "--out", tmp_path / "maps", cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "damaged" in lines[0] and "repair" in lines[0]


def test_hb_at_an_undamped_resonance_is_a_result_not_a_crash(tmp_path: Path, cli) -> None:
    """The linear guess of harmonic balance is singular at an undamped natural frequency: the branch
    starts from the zero guess and says why it found no solution (exit 1), never an internal error."""
    config = tmp_path / "undamped.toml"
    config.write_text("[rotor]\nzeta = 0.0\n")
    res = cli("hb", config, "--formulation", "rotor-stator", "--start", "1.0", "--stop", "1.2", "--harmonics", "5")
    assert "internal error" not in res.stderr and "LinAlgError" not in res.stderr + res.stdout
    assert res.returncode == 1, res.stderr
    assert "no periodic solution found at the start speed 1" in " ".join(res.stdout.split())
