"""Long commands show progress and honest summaries: hb, study (also when resumed), sweep, modes --help."""

from __future__ import annotations

import numpy as np

import rubdyn
from internals import continuation
from oracles.common import EXAMPLES
from test_study import STUDY

LINEAR = 'formulation = "rotor-stator"\n[contact]\nclearance = 1000.0\n'
FAST = (
    'formulation = "rotor-stator"\n[solver]\ntransient_periods = 40\nwarm_transient_periods = 20\nrecord_periods = 16\n'
)


def test_continuation_reports_progress_and_changes_nothing():
    cfg = rubdyn.Config(formulation="rotor-stator", contact=dict(clearance=1000.0))
    calls = []
    plain = continuation(cfg, 0.5, 1.5, harmonics=3)
    watched = continuation(cfg, 0.5, 1.5, harmonics=3, progress=lambda *a: calls.append(a))
    for name in ("speed", "rotor_max", "multiplier_x", "multiplier_y"):
        np.testing.assert_array_equal(plain[name].values, watched[name].values, err_msg=name)
    branch = [c for c in calls if c[0] == "branch"]
    stability = [c for c in calls if c[0] == "stability"]
    assert [c[0] for c in calls] == ["branch"] * len(branch) + ["stability"] * len(stability)
    # every accepted point once, the landing at the stop speed included
    assert [c[1] for c in branch] == list(range(2, plain.sizes["arc_length"] + 1))
    assert branch[-1][3] == 1.5
    assert [c[1:3] for c in stability] == [
        (i, plain.sizes["arc_length"]) for i in range(1, plain.sizes["arc_length"] + 1)
    ]


def test_hb_shows_a_progress_bar(tmp_path, cli):
    cfg = tmp_path / "linear.toml"
    cfg.write_text(LINEAR)
    res = cli("hb", cfg, "--start", "0.5", "--stop", "1.5", "-H", "3")
    assert res.returncode == 0, res.stderr
    lines = res.stderr.splitlines()
    branch = [ln for ln in lines if ln.startswith("branch")]
    assert branch and "100%" in branch[-1] and "speed 1.5000" in branch[-1] and "0 folds" in branch[-1]
    assert any(ln.startswith("stability") and "100%" in ln for ln in lines)


def test_study_resume_shows_done_of_total_and_a_summary(tmp_path, cli):
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    store = tmp_path / "s.zarr"
    first = cli("study", path, "--out", store, "--scheduler", "serial")
    assert first.returncode == 0, first.stderr
    assert "6/6" in first.stderr and "tasks/s (this run)" in first.stderr
    for needle in ("regimes over 72 points:", "largest bounded max |rotor|:", "runaway (unbounded, dry whip):"):
        assert needle in first.stdout, first.stdout
    assert f"results in {store}" in first.stdout
    again = cli("study", path, "--out", store, "--scheduler", "serial")
    assert again.returncode == 0, again.stderr
    assert "6/6" in again.stderr and "0/6" not in again.stderr
    assert "all done before this run" in again.stderr and "pt/s" not in again.stderr
    # the summary is the store's, the same after the resume
    assert first.stdout.splitlines()[-4:] == again.stdout.splitlines()[-4:]


def test_sweep_without_outputs_says_nothing_was_saved(tmp_path, cli):
    cfg = tmp_path / "fast.toml"
    cfg.write_text(FAST)
    res = cli("sweep", cfg, "--start", "1.0", "--stop", "1.2", "--step", "0.1", "--direction", "up", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "max |rotor| at speed" in res.stdout  # the summary table
    assert "nothing saved" in res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fast.toml"]
    kept = cli(
        "sweep",
        cfg,
        "--start",
        "1.0",
        "--stop",
        "1.1",
        "--step",
        "0.1",
        "--direction",
        "up",
        "--out",
        "s.nc",
        cwd=tmp_path,
    )
    assert kept.returncode == 0 and "nothing saved" not in kept.stderr


#: wide enough that the modes table shows its headers uncut
WIDE = {"COLUMNS": "200"}


def test_modes_help_explains_every_column(cli_process):
    table = cli_process("modes", EXAMPLES / "dimensional.toml", env=WIDE)
    assert table.returncode == 0, table.stderr
    header = next(ln for ln in table.stdout.splitlines() if "w_n/w_r" in ln)
    columns = [c.strip() for c in header.strip().strip("┃").split("┃")]
    assert "mult." in columns and "f_n Hz" in columns
    helptext = cli_process("modes", "--help", env=WIDE).stdout
    # the column list of --help: an indented line per column, its name first
    explained = [ln.strip() for ln in helptext.splitlines() if ln.startswith("    ")]
    for column in columns:
        assert any(ln.startswith(column + " ") and len(ln) > len(column) + 10 for ln in explained), column
