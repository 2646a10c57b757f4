"""The error-controlled reduction of a ROSS rotor (docs/theory.md §15): tolerance, full model, error reports.

Two rotors: the example engine and an impeller rotor built here with ROSS
(an overhung impeller whose polar inertia exceeds its diametral one, a
cross-coupled speed-dependent bearing). The reference is the unreduced
finite-element model, itself checked against ROSS's ``run_campbell`` and
``run_unbalance_response``.
"""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path

import numpy as np
import pytest

from internals import assemble_at, import_ross
from oracles.engine import write_config
from rubdyn.analysis.campbell import campbell
from rubdyn.config.schema import load_config
from rubdyn.config.units import rpm_to_speed

ENGINE = Path(__file__).resolve().parents[1] / "examples" / "engine" / "engine.toml"
OMEGA_REF = 100.0  # rad/s: sqrt(reference_stiffness / reference_mass) of `write_config`
IMPELLER_RPM = 9000.0  # the impeller rotor's top speed
UNBALANCE_KGM = 1e-4
ROSS_RTOL = 1e-8  # the unreduced model against ROSS
CAMPBELL_RTOL = 1e-4  # the reduced model's damped frequencies against the full model's
#: the fine grid about each critical speed: this many speeds within this relative band
FINE_POINTS, FINE_BAND = 21, 0.02


def impeller_rotor(rs):
    """A 20-element shaft: an overhung impeller (Ip 2.0 > Id 1.1 kg m^2), a mid disk, a hub, two bearings.

    The front bearing is anisotropic; the rear one is speed-dependent with
    cross-coupled stiffness (``kxy = -kyx`` growing with the speed).
    """
    steel = rs.Material(name="Steel", rho=7810, E=211e9, G_s=81.2e9)
    shaft = [rs.ShaftElement(L=0.05, idl=0.0, odl=0.06, material=steel) for _ in range(20)]
    disks = [
        rs.DiskElement(n=0, m=25.0, Id=1.1, Ip=2.0, tag="impeller"),
        rs.DiskElement(n=10, m=15.0, Id=0.3, Ip=0.5, tag="mid"),
        rs.DiskElement(n=20, m=6.0, Id=0.05, Ip=0.08, tag="hub"),
    ]
    bearings = [
        rs.BearingElement(n=4, kxx=2e7, kyy=3e7, cxx=2e3, cyy=2.5e3, tag="front"),
        rs.BearingElement(
            n=18,
            kxx=[1e7, 2e7, 3e7],
            kyy=[1.2e7, 2.2e7, 3.1e7],
            kxy=[0.0, 4e6, 8e6],
            kyx=[0.0, -4e6, -8e6],
            cxx=[1e3, 1.5e3, 2e3],
            cyy=[1e3, 1.5e3, 2e3],
            frequency=[0.0, 500.0, 1000.0],
            tag="rear",
        ),
    ]
    return rs.Rotor(shaft, disks, bearings)


def _impeller_variant(impeller, name: str, keys: str) -> Path:
    """A copy of the impeller's config and rotor in folder ``name`` beside it, with ``keys`` in its ``[rotor_model]``."""
    _, path = impeller
    folder = path.parent / name
    folder.mkdir()
    (folder / "rotor.toml").write_text((path.parent / "rotor.toml").read_text())
    config = folder / "config.toml"
    config.write_text(path.read_text())
    return _with_rotor_model_keys(config, keys)


def _with_rotor_model_keys(path: Path, keys: str) -> Path:
    """The config at ``path`` with TOML lines ``keys`` added to its ``[rotor_model]`` table."""
    text = path.read_text().replace("[rotor_model]\n", f"[rotor_model]\n{keys}\n", 1)
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def rs():
    return import_ross()


@pytest.fixture(scope="module")
def impeller(rs, tmp_path_factory):
    rotor = impeller_rotor(rs)
    folder = tmp_path_factory.mktemp("impeller")
    path = write_config(folder, rotor, 0, 0, UNBALANCE_KGM, top_rpm=IMPELLER_RPM)
    return rotor, path


def _configs(impeller):
    return {"engine": load_config(ENGINE), "impeller": load_config(impeller[1])}


def _critical_speeds(cfg) -> np.ndarray:
    """The full model's critical speeds up to the top speed (normalised), from its Campbell diagram."""
    top = rpm_to_speed(cfg, cfg.rotor_model.top_speed)
    ds = campbell(cfg, np.linspace(0.02 * top, top, 60), n_modes=16, reduce=False)
    return rpm_to_speed(cfg, ds.critical_speed.values)  # the diagram of a physical config is in rpm


def _responses(cfg, speeds, reduce: bool) -> dict[str, np.ndarray]:
    """Every node's linear unbalance response ``(speed, 2)`` (complex), the model reduced or not."""
    out: dict[str, list] = {}
    for w in speeds:
        a = assemble_at(cfg, float(w), reduce=reduce)
        X = np.linalg.solve(a.K - w * w * a.M + 1j * w * a.C, w * w * (a.a - 1j * a.b))
        for name, T in a.node_maps.items():
            out.setdefault(name, []).append(T @ X)
    return {name: np.array(v) for name, v in out.items()}


@pytest.mark.parametrize("rotor", ["engine", "impeller"])
def test_default_reduction_meets_its_tolerance_through_the_critical_speeds(impeller, rotor):
    """At every node and every speed of a fine grid through the critical speeds, within 1e-3 of the full model.

    The error of each node is relative to its peak response over the grid
    (the tolerance's definition, docs/config.md). The old fixed cutoff missed
    it on the impeller rotor by a factor of about 7.
    """
    cfg = _configs(impeller)[rotor]
    top = rpm_to_speed(cfg, cfg.rotor_model.top_speed)
    crit = _critical_speeds(cfg)
    assert crit.size >= 4
    fine = [c * np.linspace(1.0 - FINE_BAND, 1.0 + FINE_BAND, FINE_POINTS) for c in crit]
    speeds = np.unique(np.concatenate([np.linspace(0.05 * top, top, 30), *fine]))
    reduced, full = _responses(cfg, speeds, True), _responses(cfg, speeds, False)
    worst = 0.0
    for name, X in full.items():
        peak = np.linalg.norm(X, axis=1).max()
        if peak > 0.0:
            worst = max(worst, np.linalg.norm(reduced[name] - X, axis=1).max() / peak)
    assert worst <= cfg.rotor_model.tolerance, worst


@pytest.mark.parametrize("rotor", ["engine", "impeller"])
def test_default_reduction_keeps_the_campbell_frequencies(impeller, rotor):
    """The damped frequencies of the reduced model within 1e-4 of the full model's up to the top speed."""
    cfg = _configs(impeller)[rotor]
    top = rpm_to_speed(cfg, cfg.rotor_model.top_speed)
    speeds = np.linspace(0.1 * top, top, 6)
    mine = campbell(cfg, speeds, n_modes=10).damped_frequency.values  # Hz
    full = campbell(cfg, speeds, n_modes=10, reduce=False).damped_frequency.values
    below = full < cfg.rotor_model.top_speed / 60.0  # the modes the shaft speeds can excite (rpm/60 Hz)
    assert below.sum() >= 3 * speeds.size
    assert np.max(np.abs(mine[below] - full[below]) / full[below]) < CAMPBELL_RTOL


def test_unreduced_model_matches_ross(impeller):
    """``reduction = "none"``: Campbell and unbalance response equal ROSS's own (1e-8) on the impeller rotor.

    ROSS lists the modes of all six DOFs per node; every lateral frequency of
    rubdyn below ROSS's highest is one of ROSS's, and its ``whirl_ross`` label
    is ROSS's (forward, backward or mixed: the sense of every node's orbit).
    """
    rotor, path = impeller
    folder = path.parent / "none"
    folder.mkdir()
    cfg = load_config(
        _with_rotor_model_keys(
            write_config(folder, rotor, 0, 0, UNBALANCE_KGM, top_rpm=IMPELLER_RPM), 'reduction = "none"'
        )
    )
    w = 600.0  # rad/s
    ds = campbell(cfg, np.array([w / OMEGA_REF]), n_modes=12)
    assert ds.attrs["reduced_size"] == ds.attrs["full_size"] == 4 * len(rotor.nodes)
    mine = ds.damped_frequency.values[0] * 2.0 * math.pi  # Hz -> rad/s
    ross = rotor.run_campbell(np.array([w]), frequencies=16)
    theirs = ross.wd[0]
    kinds = {0.0: "forward", 0.5: "mixed", 1.0: "backward"}
    labels = set()
    for f, whirl in zip(mine, ds.whirl_ross.values[0]):
        if f > theirs.max():
            continue
        k = int(np.argmin(np.abs(theirs - f)))
        assert abs(theirs[k] - f) / f < ROSS_RTOL, f
        assert whirl == kinds[float(ross.whirl_values[0][k])], (f, whirl)  # ROSS's label of the same mode
        labels.add(whirl)
    assert labels == {"forward", "mixed", "backward"}
    speeds = np.array([250.0, 600.0, 900.0])
    resp = rotor.run_unbalance_response(0, UNBALANCE_KGM, 0.0, frequency=speeds)
    for j, w in enumerate(speeds):
        a = assemble_at(cfg, w / OMEGA_REF)
        wn = w / OMEGA_REF
        X = np.linalg.solve(a.K - wn * wn * a.M + 1j * wn * a.C, wn * wn * (a.a - 1j * a.b))
        scale = np.abs(resp.forced_resp[:, j]).max() * 1e3
        for k in range(len(rotor.nodes)):
            for axis, local in (("x", 0), ("y", 1)):
                got = X[a.dof_names.index(f"shaft_{k}_{axis}")]
                assert abs(got - resp.forced_resp[6 * k + local, j] * 1e3) / scale < ROSS_RTOL


def test_unmet_tolerance_is_one_warning_line_with_the_error(cli, impeller):
    """A size limit too small for the tolerance: the run goes on, stderr says so in one line with the error."""
    small = _impeller_variant(impeller, "small", "max_size = 4")
    res = cli("campbell", small, "--start", "1", "--stop", "5", "--step", "1")
    assert res.returncode == 0, res.stderr
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("warning: "), res.stderr
    assert "exceeds the tolerance 0.001" in lines[0] and "max_size" in lines[0]
    assert "reduced to 4 " in res.stdout.replace("\n", " ")


def test_result_file_records_the_reduction_and_the_rotor_file(cli, tmp_path):
    """The Campbell file of the engine: the reduction's error, tolerance and sizes; the rotor file's SHA-256."""
    import xarray as xr

    out = tmp_path / "c.nc"
    res = cli("campbell", ENGINE, "--rpm", "--start", "1000", "--stop", "2000", "--step", "500", "-o", out)
    assert res.returncode == 0, res.stderr
    assert "linear response error" in res.stdout.replace("\n", " ")
    attrs = xr.open_dataset(out).attrs
    assert attrs["rotor_reduction"] == "auto"
    assert 0.0 < attrs["rotor_reduction_error"] <= attrs["rotor_reduction_tolerance"] == 1e-3
    assert attrs["rotor_reduced_size"] < attrs["rotor_full_size"] == 48
    rotor_file = ENGINE.parent / "fan_rotor.toml"
    assert attrs["rotor_model_file"] == rotor_file.name
    assert attrs["rotor_model_sha256"] == hashlib.sha256(rotor_file.read_bytes()).hexdigest()


def test_modes_summary_reports_the_reduction(cli):
    res = cli("modes", ENGINE, "--rpm", "--speed", "3000")
    assert res.returncode == 0, res.stderr
    assert 'reduction = "auto"' in res.stdout.replace("\n", " ")


def test_unknown_reduction_is_one_line_exit_2(cli, impeller):
    bad = _impeller_variant(impeller, "bad", 'reduction = "guess"')
    res = cli("campbell", bad)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "rotor_model.reduction" in lines[0], res.stderr


def test_reference_scales_read_the_bearings_once(impeller, monkeypatch):
    """The reference mass and stiffness, read many times a run, evaluate the bearing coefficients once."""
    from rubdyn.config.system import reference_scales

    cfg = load_config(impeller[1])
    first = reference_scales(cfg)
    calls = []
    kind = type(impeller[0].bearing_elements[0])
    original = kind.K

    def counted(self, *args, **kwargs):
        calls.append(self.tag)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(kind, "K", counted)
    again = [reference_scales(cfg) for _ in range(3)]
    assert all(r == first for r in again)
    assert calls == []


#: two hash seeds under which ROSS's own sums of the element matrices (over a set, ordered by the hash
#: of the element tags) differ in the last bits
HASH_SEEDS = ("0", "5")


def test_campbell_is_bit_identical_in_separate_processes(cli, cli_process, tmp_path):
    """This process and a fresh one whose string hashes are seeded apart give the same diagram to the last bit.

    rubdyn sums the element matrices in the rotor's own order (ROSS's order
    follows the per-process string hash) and solves the eigenproblems on one
    BLAS thread.
    """
    import xarray as xr

    args = ["campbell", ENGINE, "--rpm", "--start", "300", "--stop", "1500", "--step", "100", "-o"]
    other = HASH_SEEDS[1] if os.environ.get("PYTHONHASHSEED") == HASH_SEEDS[0] else HASH_SEEDS[0]
    here, there = tmp_path / "here.nc", tmp_path / "there.nc"
    res = cli(*args, here)
    assert res.returncode == 0, res.stderr
    res = cli_process(*args, there, env={"PYTHONHASHSEED": other})
    assert res.returncode == 0, res.stderr
    runs = [xr.open_dataset(here), xr.open_dataset(there)]
    for name in ("damped_frequency", "natural_frequency", "damping_ratio", "forward_fraction", "critical_speed"):
        assert np.array_equal(runs[0][name].values, runs[1][name].values, equal_nan=True), name


def test_full_model_switch_runs_the_unreduced_rotor(cli):
    """``rubdyn campbell --full-model``: every lateral DOF, said in the summary; ROSS's whirl labels beside rubdyn's."""
    res = cli("campbell", ENGINE, "--full-model", "--rpm", "--start", "1000", "--stop", "2000", "--step", "500")
    assert res.returncode == 0, res.stderr
    text = res.stdout.replace("\n", " ")
    assert "48 lateral DOFs, unreduced" in text and "ROSS" in text
    res = cli("campbell", ENGINE.parents[1] / "two_stations.toml", "--full-model")
    assert res.returncode == 2 and "--full-model" in res.stderr


BARE_ROTOR = """formulation = "general"
[system]
units = "SI"
[rotor_model]
ross = "fan_rotor.toml"
top_speed = 5200
[unbalance.fan]
node = "shaft_0"
amount = 0.15
"""


def test_a_rotor_alone_runs_campbell_and_modes_without_casing_or_station(cli, tmp_path):
    """A config of the ROSS rotor and an unbalance only: its Campbell diagram and modes; a rub analysis says what it lacks."""
    (tmp_path / "fan_rotor.toml").write_text((ENGINE.parent / "fan_rotor.toml").read_text())
    path = tmp_path / "rotor.toml"
    path.write_text(BARE_ROTOR)
    res = cli("campbell", path, "--rpm", "--start", "300", "--stop", "5200", "--step", "100")
    assert res.returncode == 0, res.stderr
    assert "critical speeds" in res.stdout and "reduced to" in res.stdout.replace("\n", " ")
    res = cli("modes", path, "--rpm", "--speed", "3000")
    assert res.returncode == 0, res.stderr
    assert "forwa" in res.stdout and "backw" in res.stdout  # the whirl column (its words cut by the width)
    res = cli("simulate", path, "--speed", "0.3")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "contact station" in lines[0], res.stderr


def test_unbalance_in_kg_m_is_ross_unbalance(impeller):
    """``mass_eccentricity`` (kg m, as ROSS takes it): the response equals ROSS's run_unbalance_response (1e-8)."""
    rotor, path = impeller
    folder = path.parent / "kgm"
    folder.mkdir()
    written = write_config(folder, rotor, 0, 0, UNBALANCE_KGM, top_rpm=IMPELLER_RPM)
    text = written.read_text()
    amount_line = next(line for line in text.splitlines() if line.startswith("amount = "))
    written.write_text(text.replace(amount_line, f"mass_eccentricity = {UNBALANCE_KGM!r}"))
    cfg = load_config(_with_rotor_model_keys(written, 'reduction = "none"'))
    assert cfg.unbalance["u"].amount is None
    speeds = np.array([300.0, 700.0])
    resp = rotor.run_unbalance_response(0, UNBALANCE_KGM, 0.0, frequency=speeds)
    for j, w in enumerate(speeds):
        a = assemble_at(cfg, w / OMEGA_REF)
        wn = w / OMEGA_REF
        X = np.linalg.solve(a.K - wn * wn * a.M + 1j * wn * a.C, wn * wn * (a.a - 1j * a.b))
        got = X[a.dof_names.index("shaft_0_x")]
        assert abs(got - resp.forced_resp[0, j] * 1e3) / abs(resp.forced_resp[0, j] * 1e3) < ROSS_RTOL


@pytest.mark.parametrize(
    ("keys", "expected"),
    [
        ("amount = 0.1\nmass_eccentricity = 1e-4", "exactly one of amount"),
        ("", "exactly one of amount"),
    ],
    ids=["both", "neither"],
)
def test_unbalance_amount_forms_are_exclusive(cli, tmp_path, keys, expected):
    (tmp_path / "fan_rotor.toml").write_text((ENGINE.parent / "fan_rotor.toml").read_text())
    path = tmp_path / "rotor.toml"
    path.write_text(BARE_ROTOR.replace("amount = 0.15", keys))
    res = cli("campbell", path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0] and "unbalance.fan" in lines[0], res.stderr


def test_simulate_summary_and_file_report_the_reduction(cli, tmp_path):
    """``rubdyn simulate`` on the engine: the reduction's line in the summary, its error in the result file."""
    import xarray as xr

    (tmp_path / "fan_rotor.toml").write_text((ENGINE.parent / "fan_rotor.toml").read_text())
    text = ENGINE.read_text().replace("transient_periods = 100", "transient_periods = 10")
    path = tmp_path / "engine.toml"
    path.write_text(text.replace("record_periods = 30", "record_periods = 2"))
    out = tmp_path / "s.nc"
    res = cli("simulate", path, "--rpm", "--speed", "880", "-o", out)
    assert res.returncode in (0, 1), res.stderr
    assert "linear response error" in res.stdout.replace("\n", " ")
    attrs = xr.open_dataset(out).attrs
    assert 0.0 < attrs["rotor_reduction_error"] <= attrs["rotor_reduction_tolerance"]


def test_result_file_records_the_rotor_file_relative_to_its_config(cli, tmp_path):
    """A rotor in a folder beside the config is recorded as the config names it, from any working directory."""
    import shutil

    import xarray as xr

    (tmp_path / "rotors").mkdir()
    shutil.copy(ENGINE.parent / "fan_rotor.toml", tmp_path / "rotors" / "fan_rotor.toml")
    text = ENGINE.read_text().replace('ross = "fan_rotor.toml"', 'ross = "rotors/fan_rotor.toml"')
    assert 'ross = "rotors/fan_rotor.toml"' in text
    (tmp_path / "cfg").mkdir()
    config = tmp_path / "cfg" / "engine.toml"
    config.write_text(text.replace('ross = "rotors/', 'ross = "../rotors/'))
    out = tmp_path / "c.nc"
    res = cli(
        "campbell",
        "cfg/engine.toml",
        "--rpm",
        "--start",
        "1000",
        "--stop",
        "2000",
        "--step",
        "500",
        "-o",
        out,
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    attrs = xr.open_dataset(out).attrs
    assert attrs["rotor_model_file"] == "../rotors/fan_rotor.toml"
