"""Speed sweeps: closed-form no-contact curve, hysteresis, warm starts, failures, interruption, CLI."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import xarray as xr

import rubdyn
from oracles.common import FAR, SHORT
from oracles.hb_oracles import jeffcott
from rubdyn.analysis.sweep import speed_grid, sweep
from rubdyn.errors import ConfigError

#: how long a chain held at the making of a metric's array waits for the other one
WAIT_FOR_THE_OTHER_CHAIN_S = 2.0
#: how long the chain let go second waits: the first writes its value in the meantime
LET_THE_OTHER_GO_FIRST_S = 0.2


def test_no_contact_sweep_matches_closed_form() -> None:
    cfg = rubdyn.Config(formulation="rotor-stator", contact={"clearance": FAR}, solver=SHORT)
    ds = sweep(cfg, 0.2, 2.0, 0.1, "both")
    expected = np.abs(jeffcott(ds.speed.values))
    for direction in ("up", "down"):
        got = ds.sel(direction=direction).rotor_max.values
        np.testing.assert_allclose(got, expected, rtol=1e-6)
    assert set(np.ravel(ds.regime.values)) == {"no-contact"}
    assert ds.rotor_max.attrs["units"] == "1" and "clearance" in ds.rotor_max.attrs["normalisation"]


def test_hysteresis_range_of_the_default_rotor_stator_case() -> None:
    """Up and down agree where the response is unique (1.50-1.53, 1.62-1.64) and differ in 1.56-1.61.

    Found with `rubdyn sweep` at step 0.01: going up, the orbit of period 4 and then 2 persists
    above 1.56; coming down, the period-1 orbit persists down to 1.56.
    """
    cfg = rubdyn.Config(formulation="rotor-stator")
    ds = sweep(cfg, 1.50, 1.64, 0.01, "both")
    up, down = ds.sel(direction="up"), ds.sel(direction="down")
    speeds = np.round(ds.speed.values, 6)
    unique = np.isin(speeds, [1.50, 1.51, 1.52, 1.53, 1.62, 1.63, 1.64])
    np.testing.assert_allclose(up.rotor_max.values[unique], down.rotor_max.values[unique], rtol=1e-5)
    assert (up.converged.values[unique] == 1).all() and (down.converged.values[unique] == 1).all()
    hyst = (speeds >= 1.56) & (speeds <= 1.61)
    assert (up.period_multiple.values[hyst] >= 2).all()
    assert (down.period_multiple.values[hyst] == 1).all()
    rel = np.abs(up.rotor_max.values[hyst] - down.rotor_max.values[hyst]) / down.rotor_max.values[hyst]
    assert (rel > 0.01).all()


def test_cold_points_equal_simulate() -> None:
    cfg = rubdyn.Config(formulation="coupled", solver=SHORT)
    ds = sweep(cfg, speeds=[0.5, 1.0, 2.0], direction="cold")
    for speed in (0.5, 1.0, 2.0):
        one = rubdyn.simulate(cfg, speed)
        point = ds.sel(direction="cold", speed=speed)
        assert float(point.rotor_max) == one.attrs["rotor_max"]
        assert float(point.contact_fraction) == one.attrs["contact_fraction"]
        assert str(point.regime.values) == one.attrs["regime"]


def test_warm_start_keeps_the_branch_and_is_cheaper() -> None:
    cfg = rubdyn.Config(formulation="rotor-stator", contact={"clearance": 1e3})
    ds = sweep(cfg, speeds=[0.5, 0.51, 0.52], direction="up")
    used = ds.sel(direction="up").transient_periods_used.values
    assert used[0] >= cfg.solver.transient_periods
    assert (used[1:] < cfg.solver.transient_periods).all()


def test_paper_wing_follows_its_forced_solution_in_a_sweep() -> None:
    """The undamped paper wing never settles: warm starts put it on its forced solution."""
    cfg = rubdyn.Config(formulation="paper", solver=SHORT)
    ds = sweep(cfg, 0.6, 0.9, 0.05, "up")
    speeds = ds.speed.values
    expected = speeds**2 / np.abs(1.6 - 3.0 * speeds**2)
    np.testing.assert_allclose(ds.sel(direction="up").wing_max.values, expected, rtol=1e-5)


def test_failed_points_are_recorded_and_the_sweep_goes_on() -> None:
    # a step limit that the slow low speeds exceed and the fast high speeds do not
    cfg = rubdyn.Config(formulation="rotor-stator", solver={**SHORT, "max_steps": 2500})
    ds = sweep(cfg, 0.2, 2.0, 0.3, "up")
    regimes = ds.sel(direction="up").regime.values
    failed = regimes == "failed"
    assert failed.any() and not failed.all()
    assert all("step limit" in m for m in ds.sel(direction="up").message.values[failed])
    assert np.isnan(ds.sel(direction="up").rotor_max.values[failed]).all()
    assert np.isfinite(ds.sel(direction="up").rotor_max.values[~failed]).all()


def test_keep_spectra_and_orbits() -> None:
    cfg = rubdyn.Config(formulation="coupled", solver=SHORT)
    ds = sweep(cfg, speeds=[0.5, 1.6], direction="up", keep=("spectra", "orbits"))
    spp, periods = cfg.solver.samples_per_period, cfg.solver.record_periods
    assert ds.orbit.shape == (1, 2, spp * periods, 5)
    assert ds.rotor_spectrum.shape[-1] == ds.order.size
    assert float(abs(ds.order).max()) == pytest.approx(5.0)
    assert ds.strobe_rotor_x.shape == (1, 2, periods)
    # the strobe points are the orbit samples at phase 0
    np.testing.assert_allclose(
        ds.orbit.values[0, 1, ::spp, 0], ds.strobe_rotor_x.values[0, 1], rtol=1e-6
    )  # orbits are float32


def test_progress_and_interrupt() -> None:
    cfg = rubdyn.Config(formulation="rotor-stator", solver=SHORT)
    seen = []

    def progress(direction: str, n: int) -> None:
        seen.append(direction)
        if len(seen) == 3:
            raise KeyboardInterrupt

    ds = sweep(cfg, 0.2, 1.0, 0.1, "up", workers=1, progress=progress)
    assert ds.attrs["interrupted"] == 1
    regimes = ds.sel(direction="up").regime.values
    assert (regimes[:3] != "not-run").all() and (regimes[3:] == "not-run").all()


def test_bad_sweep_arguments() -> None:
    cfg = rubdyn.Config()
    with pytest.raises(ConfigError, match="^step "):
        speed_grid(0.2, 2.0, 0.0)
    with pytest.raises(ConfigError, match="^stop "):
        speed_grid(2.0, 0.2, 0.1)
    with pytest.raises(ConfigError, match="^start "):
        speed_grid(-1.0, 2.0, 0.1)
    with pytest.raises(ConfigError, match="^direction "):
        sweep(cfg, 0.2, 0.3, 0.1, "sideways")
    with pytest.raises(ConfigError, match="^keep "):
        sweep(cfg, 0.2, 0.3, 0.1, "up", keep=("everything",))
    assert speed_grid(0.2, 2.0, 0.001).size == 1801


def test_sweep_cli(cli, tmp_path) -> None:
    out, png, spec = tmp_path / "s.nc", tmp_path / "s.png", tmp_path / "map.png"
    cfg = tmp_path / "c.toml"
    cfg.write_text("[solver]\ntransient_periods = 60\nwarm_transient_periods = 20\nrecord_periods = 20\n")
    res = cli(
        "sweep",
        cfg,
        "--start",
        "0.4",
        "--stop",
        "1.8",
        "--step",
        "0.2",
        "--direction",
        "both",
        "--out",
        out,
        "--plot",
        png,
        "--spectrum-plot",
        spec,
    )
    assert res.returncode == 0, res.stderr
    assert "regimes" in res.stdout
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert list(ds.direction.values) == ["up", "down"]
    assert ds.sizes["speed"] == 8
    assert rubdyn.config_from_dataset(ds).solver.record_periods == 20
    assert png.stat().st_size > 10_000 and spec.stat().st_size > 10_000
    bad = cli("sweep", "--step", "-1")
    assert bad.returncode == 2 and "--step" in bad.stderr and "Traceback" not in bad.stderr


def test_both_chains_making_a_metric_column_at_once_lose_no_value(monkeypatch) -> None:
    """The up and down chains of a ``both`` sweep on two threads finish their first points together.

    Each point's metrics go into per-metric arrays made at the first value. The two chains are held
    at the making of the first one until both are there, and one is let go first: had each made its
    own array, the second would replace the first and the first chain's value would be lost (NaN).
    """
    import threading
    import time

    import rubdyn.analysis.sweep as sweep_module

    cfg = rubdyn.Config(formulation="rotor-stator", solver=SHORT)
    speeds = [0.8, 1.0, 1.2]
    alone = sweep(cfg, speeds=speeds, direction="both", workers=1)
    real_full = np.full
    both_there = threading.Barrier(2, timeout=WAIT_FOR_THE_OTHER_CHAIN_S)
    held: set[int] = set()

    def full(shape, value, *args, **kwargs):
        # the store making a metric's array (in `_Store.column`, or in `put` itself as it did before)
        making = sys._getframe(1).f_code.co_name in ("column", "put")
        if making and threading.get_ident() not in held:
            held.add(threading.get_ident())  # each chain held at the first array it makes
            try:
                if both_there.wait() == 0:
                    time.sleep(LET_THE_OTHER_GO_FIRST_S)
            except threading.BrokenBarrierError:  # the other chain waits for this one (as it should)
                pass
        return real_full(shape, value, *args, **kwargs)

    monkeypatch.setattr(sweep_module.np, "full", full)
    together = sweep(cfg, speeds=speeds, direction="both", workers=2)
    assert held
    for name in alone.data_vars:
        if name not in ("wall_time_s", "status_time"):
            np.testing.assert_array_equal(together[name].values, alone[name].values, err_msg=name)
