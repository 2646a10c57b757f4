"""Speed ramps (docs/theory.md §11): profiles, the tangential unbalance term, fast ramps through a resonance, slow ramps
against the quasi-static sweep, and the `rubdyn ramp` command as a user runs it."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

import rubdyn
from oracles.common import EXAMPLES, FAR
from oracles.reference import reference_linear_profile, reference_rhs
from rubdyn.analysis.ramp import ramp, ramp_system, speed_history
from rubdyn.config.schema import ramp_profile
from rubdyn.errors import ConfigError
from rubdyn.post.waterfall import envelope

NO_CONTACT = dict(formulation="rotor-stator", contact=dict(clearance=FAR))


@pytest.mark.parametrize(
    "fields, omega",
    [
        (dict(kind="linear", start=2.0, stop=0.5, rate=0.01), lambda t: max(2.0 - 0.01 * t, 0.5)),
        (dict(kind="exponential", start=2.0, stop=0.3, tau=40.0), lambda t: 0.3 + 1.7 * math.exp(-t / 40.0)),
        (
            dict(kind="table", table=((5.0, 1.0), (25.0, 1.8), (45.0, 0.6), (60.0, 0.6))),
            lambda t: float(np.interp(t + 5.0, [5, 25, 45, 60], [1.0, 1.8, 0.6, 0.6])),
        ),
    ],
)
def test_phase_is_the_integral_of_the_speed(fields, omega):
    prof = ramp_profile(**fields)
    sys_ = ramp_system(rubdyn.Config(), prof)
    t = np.linspace(0.0, prof.length, 37)
    speed, accel, phase = speed_history(sys_, t)
    assert np.allclose(speed, [omega(x) for x in t], rtol=1e-12, atol=1e-12)
    expected = np.array(
        [quad(omega, 0.0, x, limit=200, points=[20.0, 40.0] if fields["kind"] == "table" else None)[0] for x in t]
    )
    assert np.abs(phase - expected).max() < 1e-9 * max(1.0, expected.max())
    inner = (t > 0.5) & (t < prof.length - 0.5) & ~np.isin(np.round(t, 6), [20.0, 40.0])
    fd = np.array([(omega(x + 1e-5) - omega(x - 1e-5)) / 2e-5 for x in t])
    assert np.allclose(accel[inner], fd[inner], atol=1e-7)


def _run_vs_scipy(cfg, prof, scipy_profile, t_max=None):
    ds = ramp(cfg, prof, settle=False)
    X = np.stack([ds[v].values for v in ds.state.values], axis=1)
    t = ds.time.values
    if t_max is not None:
        keep = t <= t_max
        X, t = X[keep], t[keep]
    sol = solve_ivp(
        reference_rhs(cfg, scipy_profile), (0.0, t[-1]), X[0], method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t
    )
    assert sol.success
    return ds, X, sol.y.T


@pytest.mark.parametrize("w0, w1", [(0.5, 1.5), (1.5, 0.5)])
def test_fast_ramp_through_the_resonance_matches_scipy_and_linear_theory(w0, w1):
    """A fast linear ramp of the Jeffcott rotor (no contact) through its critical speed.

    Against scipy on the reference equations (with their own profile and their own
    ``eps (Omega^2 - i Omega') e^{i phi}``); leaving the tangential term out of the reference
    is visible. Linear theory (Lewis 1932): the peak is lower than the steady resonance peak and
    is passed late, above the critical speed on a run-up and below it on a run-down.
    """
    rate = 0.01
    cfg = rubdyn.Config(**NO_CONTACT, solver=dict(rtol=1e-11, atol=1e-13, initial="linear"))
    prof = ramp_profile(kind="linear", start=w0, stop=w1, rate=rate)
    ds, X, ref = _run_vs_scipy(cfg, prof, reference_linear_profile(w0, w1, rate))
    amp = np.abs(X[:, 0] + 1j * X[:, 1])
    assert np.abs(ref - X)[:, :4].max() < 1e-7 * amp.max()
    # without the i Omega' term the reference is a different problem
    no_tangential = solve_ivp(
        reference_rhs(cfg, lambda t: reference_linear_profile(w0, w1, rate)(t)[:2] + (0.0,)),
        (0.0, ds.time.values[-1]),
        X[0],
        method="DOP853",
        rtol=1e-10,
        atol=1e-12,
        t_eval=ds.time.values,
    ).y.T
    assert np.abs(no_tangential - X)[:, :4].max() > 1e3 * np.abs(ref - X)[:, :4].max()
    speeds = np.linspace(0.5, 1.5, 20001)
    steady = np.abs(np.array([rubdyn.model.system.linear_response(cfg, w)[0] for w in speeds]))
    peak_speed = ds.speed.values[np.argmax(amp)]
    w_crit = speeds[np.argmax(steady)]
    assert amp.max() < 0.9 * steady.max()
    if w1 > w0:
        assert peak_speed > w_crit + 0.02
    else:
        assert peak_speed < w_crit - 0.02


def test_rub_ramp_matches_scipy():
    """A run-down with a partial rub and the tangential term, from the settled state at the start speed."""
    cfg = rubdyn.Config(formulation="rotor-stator", rotor=dict(offset=(0.2, 0.0)), solver=dict(rtol=1e-11, atol=1e-13))
    prof = ramp_profile(kind="linear", start=2.0, stop=1.7, rate=0.004)
    ds = ramp(cfg, prof)
    assert ds.attrs["start_from"].startswith("steady state")
    assert 0.0 < ds.contact.mean() < 1.0
    X = np.stack([ds[v].values for v in ds.state.values], axis=1)
    t = ds.time.values
    sol = solve_ivp(
        reference_rhs(cfg, reference_linear_profile(2.0, 1.7, 0.004)),
        (0.0, t[-1]),
        X[0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        t_eval=t,
    )
    assert np.abs(sol.y.T - X)[:, :4].max() < 1e-6 * np.abs(X[:, :4]).max()


def test_slow_ramp_tends_to_the_steady_response_without_contact():
    """The envelope of a slow run-down approaches the steady unbalance response, the more so the slower it is."""
    cfg = rubdyn.Config(**NO_CONTACT, solver=dict(initial="linear"))
    centres = np.round(np.arange(0.6, 1.41, 0.05), 3)
    edges = np.column_stack([centres - 0.002, centres + 0.002]).ravel()
    errors = []
    for rate in (1e-3, 2.5e-4, 6.25e-5):
        env = envelope(ramp(cfg, ramp_profile(kind="linear", start=1.45, stop=0.55, rate=rate)), bins=edges)
        got = env.rotor_max.values[::2]
        # steady amplitude: the largest |X| over each bin
        grid = np.linspace(-0.002, 0.002, 41)
        want = np.array([max(abs(rubdyn.model.system.linear_response(cfg, c + g)[0]) for g in grid) for c in centres])
        errors.append(float(np.max(np.abs(got - want) / want)))
    # the error (largest just past the resonance, where a run-down carries its resonant motion along)
    # falls about in proportion to the rate
    assert errors[-1] < 0.03
    assert errors[0] > 2.5 * errors[1] > 6.0 * errors[2]


def test_slow_ramp_follows_the_quasi_static_sweep_with_rub():
    """A slow run-down and run-up through the rub range against the down/up sweeps (rotor-stator)."""
    cfg = rubdyn.Config(formulation="rotor-stator")
    speeds = np.round(np.arange(0.5, 1.81, 0.05), 3)
    sw = rubdyn.sweep(cfg, speeds=speeds, direction="both")
    edges = np.column_stack([speeds - 0.001, speeds + 0.001]).ravel()
    for start, stop, direction in ((1.85, 0.45, "down"), (0.45, 1.85, "up")):
        ds = ramp(cfg, ramp_profile(kind="linear", start=start, stop=stop, rate=1e-4))
        assert ds.attrs["status"] == "ok"
        got = envelope(ds, bins=edges).rotor_max.values[::2]
        want = sw.rotor_max.sel(direction=direction).values
        rel = np.abs(got - want) / want
        # away from the jump near 1.4, where the ramp lags the sweep's jump, within the bin widths
        assert np.median(rel) < 0.01
        assert np.quantile(rel, 0.9) < 0.05


def test_exponential_run_down_to_windmilling():
    cfg = rubdyn.Config(formulation="coupled", solver=dict(transient_periods=100))
    prof = ramp_profile(kind="exponential", start=1.6, stop=0.4, tau=60.0, duration=300.0)
    ds = ramp(cfg, prof)
    assert ds.attrs["status"] == "ok"
    assert ds.speed.values[-1] == pytest.approx(0.4 + 1.2 * math.exp(-300.0 / 60.0), rel=1e-3)
    assert "wing_y" in ds and ds.speed.attrs["units"] == "1" and ds.speed.attrs["quantity"] == "speed"
    assert rubdyn.config_from_dataset(ds) == cfg


def test_cli_ramp_table_profile(cli, tmp_path):
    table = tmp_path / "rundown.csv"
    table.write_text("time, speed\n0, 1.9\n150, 1.2\n300, 1.0\n")
    res = cli(
        "ramp",
        "--formulation",
        "rotor-stator",
        "--profile",
        "table",
        "--table",
        table,
        "--decimate",
        "2",
        "--out",
        "ramp.nc",
        "--plot",
        "wf.png",
        "--envelope-plot",
        "env.png",
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    assert "max |rotor|" in res.stdout
    ds = xr.open_dataset(tmp_path / "ramp.nc", engine="h5netcdf")
    assert ds.attrs["analysis"] == "ramp" and ds.attrs["decimate"] == 2
    assert np.allclose(ds.speed.values, np.interp(ds.time.values, [0, 150, 300], [1.9, 1.2, 1.0]), atol=1e-12)
    wf = xr.open_dataset(tmp_path / "ramp.nc", engine="h5netcdf", group="waterfall")
    env = xr.open_dataset(tmp_path / "ramp.nc", engine="h5netcdf", group="envelope")
    assert wf.level_db.dims == ("window", "frequency") and "rotor_max" in env
    assert (tmp_path / "wf.png").stat().st_size > 10_000 and (tmp_path / "env.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    "args, message",
    [
        (("--profile", "linear", "--start", "2", "--stop", "0.2"), "needs 'rate'"),
        (("--profile", "linear", "--start", "2", "--stop", "0.2", "--rate", "-1"), "rate"),
        (
            ("--profile", "exponential", "--start", "2", "--stop", "0.2", "--tau", "5", "--rate", "1"),
            "'rate' does not apply",
        ),
        (("--profile", "table"), "--table"),
    ],
)
def test_cli_ramp_bad_input_is_one_line(cli, tmp_path, args, message):
    res = cli("ramp", *args, cwd=tmp_path)
    assert res.returncode == 2
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr


def test_cli_ramp_table_rows_must_increase(cli, tmp_path):
    table = tmp_path / "bad.csv"
    table.write_text("0, 1.0\n10, 1.2\n5, 1.1\n")
    res = cli("ramp", "--profile", "table", "--table", table, cwd=tmp_path)
    assert res.returncode == 2 and "row 3" in res.stderr


def test_runaway_during_a_ramp_is_reported_and_ends_the_record():
    cfg = rubdyn.Config(
        formulation="rotor-stator", contact=dict(friction=0.3, clearance=0.5), solver=dict(initial="linear")
    )
    ds = ramp(cfg, ramp_profile(kind="linear", start=1.2, stop=0.9, rate=1e-3), settle=False)
    assert ds.attrs["status"] == "runaway"
    assert "dry whip" in ds.attrs["message"]
    assert ds.time.values[-1] <= ds.attrs["runaway_time"] < 300.0
    assert np.all(np.isfinite(ds.rotor_x.values))


def test_cli_ramp_in_rpm_with_a_dimensional_config(cli, tmp_path):
    cfg = tmp_path / "dim.toml"
    cfg.write_text('formulation = "rotor-stator"\n[dimensional]\nrotor_mass = 250.0\nrotor_stiffness = 2.5e7\n')
    omega_r = math.sqrt(2.5e7 / 250.0)
    # the config's own units, rpm, rpm/s and s, with or without --rpm (which is said to be not needed)
    res = cli("ramp", cfg, "--start", "4000", "--stop", "3000", "--rate", "100", "--out", "r.nc", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "rpm" in res.stdout and " s" in res.stdout
    ds = xr.open_dataset(tmp_path / "r.nc", engine="h5netcdf")
    assert ds.speed.attrs["units"] == "rpm" and ds.time.attrs["units"] == "s"
    rpm, seconds = ds.speed.values, ds.time.values
    assert rpm[0] == pytest.approx(4000.0, rel=1e-12)
    assert np.allclose(rpm, 4000.0 - 100.0 * seconds, rtol=1e-12)
    assert seconds[-1] == pytest.approx(10.0, abs=2 * float(ds.attrs["sample_step"]))
    # the file's numbers are the normalised run's times the scales of the config's kg and N/m
    back = rubdyn.config_from_dataset(ds)
    assert back.dimensional.omega_r == pytest.approx(omega_r, rel=1e-15)
    old = cli("ramp", cfg, "--rpm", "--start", "4000", "--stop", "3000", "--rate", "100", "--out", "o.nc", cwd=tmp_path)
    assert old.returncode == 0 and "--rpm is not needed" in old.stderr
    again = xr.open_dataset(tmp_path / "o.nc", engine="h5netcdf")
    np.testing.assert_array_equal(again.speed.values, ds.speed.values)
    bad = cli("ramp", "--rpm", "--start", "4000", "--stop", "3000", "--rate", "100", cwd=tmp_path)
    assert bad.returncode == 2 and "[dimensional]" in bad.stderr


@settings(max_examples=80, deadline=None)
@given(
    kind=st.sampled_from(["linear", "exponential", "table"]),
    start=st.one_of(st.none(), st.floats(-1, 3)),
    stop=st.one_of(st.none(), st.floats(-1, 3)),
    rate=st.one_of(st.none(), st.floats(-1, 1), st.just(math.nan)),
    tau=st.one_of(st.none(), st.floats(-10, 100)),
    rows=st.one_of(st.none(), st.lists(st.tuples(st.floats(-10, 100), st.floats(-1, 3)), max_size=5)),
)
def test_ramp_profile_input_is_valid_or_one_clear_line(kind, start, stop, rate, tau, rows):
    """Any combination of fields gives a usable profile or a ConfigError of one line naming a field."""
    fields = dict(kind=kind, start=start, stop=stop, rate=rate, tau=tau, table=None if rows is None else tuple(rows))
    try:
        prof = ramp_profile(**fields)
    except ConfigError as exc:
        text = str(exc)
        assert "\n" not in text and text.startswith("ramp: ")
        assert any(word in text for word in ("start", "stop", "rate", "tau", "table", "row", "duration"))
        return
    low, high = prof.speeds
    assert 0 < low <= high and prof.length > 0 and math.isfinite(prof.length)
    sys_ = ramp_system(rubdyn.Config(), prof)
    speed, _, phase = speed_history(sys_, np.linspace(0.0, prof.length, 11))
    assert np.all(speed >= low * (1 - 1e-12)) and np.all(speed <= high * (1 + 1e-12)) and np.all(np.diff(phase) > 0)


def test_example_rundown_table_reads_after_comments():
    from rubdyn.analysis.ramp import read_profile_csv

    prof = read_profile_csv(EXAMPLES / "rundown.csv")
    assert prof.kind == "table" and prof.table[0] == (0.0, 1.9) and prof.table[-1] == (2000.0, 0.5)


def test_cli_short_ramp_keeps_its_record_without_a_waterfall(cli, tmp_path):
    """A ramp too short for the default waterfall window still writes its record and envelope, and says why."""
    short = ("ramp", "--formulation", "rotor-stator", "--start", "1.0", "--stop", "0.9", "--rate", "0.01")
    res = cli(*short, "--out", "short.nc", "--plot", "wf.png", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "no waterfall" in res.stdout and not (tmp_path / "wf.png").exists()
    assert "rotor_max" in xr.open_dataset(tmp_path / "short.nc", engine="h5netcdf", group="envelope")
    bad = cli(*short, "--window", "1.0", cwd=tmp_path)
    assert bad.returncode == 2 and "waterfall" in bad.stderr
