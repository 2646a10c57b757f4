"""rubdyn never destroys a file it did not write, and refuses an output it cannot write before computing.

Run as a user runs it: ``python -m rubdyn ...`` in a subprocess, where exit codes, file modes,
the umask and the file system matter.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

QUICK_SOLVER = (
    "[solver]\ntransient_periods = 40\nwarm_transient_periods = 10\nmax_transient_periods = 200\n"
    "record_periods = 16\nsamples_per_period = 32\n"
)
STUDY = "[speed]\nstart = 1.0\nstop = 1.1\nstep = 0.1\ndirection = 'up'\n[[axis]]\nname = 'contact.friction'\nvalues = [0.1]\n"
COMMANDS = ("simulate", "modes", "sweep", "hb", "ramp", "reproduce", "study", "plot-study")
ERROR_EXIT = 2


def rubdyn(*args: str | Path, cwd: Path, umask: int | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run the CLI in a subprocess (optionally under ``umask``)."""

    def set_umask() -> None:
        if umask is not None:
            os.umask(umask)

    return subprocess.run(
        [sys.executable, "-m", "rubdyn", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=set_umask,
    )


def one_error_line(res: subprocess.CompletedProcess) -> str:
    """The run failed with exit 2 and a single ``error:`` line (no traceback)."""
    assert res.returncode == ERROR_EXIT, (res.stdout, res.stderr)
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    return lines[0]


@pytest.fixture()
def project(tmp_path: Path) -> Path:
    """A user's folder with files rubdyn did not write."""
    folder = tmp_path / "project"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep me")
    (folder / "sub").mkdir()
    (folder / "sub" / "data.csv").write_text("1,2")
    return folder


# with --overwrite: -m slow here; tests/test_signals.py checks --overwrite on foreign files in the default suite
@pytest.mark.parametrize("overwrite", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_study_never_deletes_a_folder_it_did_not_write(tmp_path: Path, project: Path, overwrite: bool) -> None:
    study = tmp_path / "study.toml"
    study.write_text(STUDY)
    extra = ["--overwrite"] if overwrite else []
    line = one_error_line(rubdyn("study", study, "--out", project, "--scheduler", "serial", *extra, cwd=tmp_path))
    assert "not a study store written by rubdyn" in line and "--overwrite" not in line
    assert (project / "notes.txt").read_text() == "keep me" and (project / "sub" / "data.csv").exists()
    # the current folder itself
    line = one_error_line(rubdyn("study", study, "--out", ".", "--scheduler", "serial", *extra, cwd=project))
    assert "--overwrite" not in line and (project / "notes.txt").exists()
    if overwrite:  # a store rubdyn wrote is still replaced
        study.write_text(STUDY + "[config]\n" + QUICK_SOLVER.replace("[solver]", "[config.solver]"))
        store = tmp_path / "s.zarr"
        first = rubdyn("study", study, "--out", store, "--scheduler", "serial", cwd=tmp_path)
        assert first.returncode == 0, first.stderr
        again = rubdyn("study", study, "--out", store, "--scheduler", "serial", "--overwrite", cwd=tmp_path)
        assert again.returncode == 0, again.stderr
        assert "0 already done" in again.stdout and "1 run" in again.stdout


NULL_DEVICE = os.makedev(1, 3)  # the character device /dev/null is on Linux


@pytest.mark.parametrize("kind", ["device", "fifo"])
def test_out_onto_a_special_file_is_refused_before_computing(tmp_path: Path, kind: str) -> None:
    # never the system's own /dev/null: code without this check would replace it with a regular file
    target = tmp_path / ("null.nc" if kind == "device" else "pipe.nc")
    if kind == "device":
        try:
            os.mknod(target, stat.S_IFCHR | 0o666, NULL_DEVICE)
        except (PermissionError, AttributeError):
            pytest.skip("cannot create a device node here (needs CAP_MKNOD)")
    else:
        os.mkfifo(target)
    line = one_error_line(rubdyn("simulate", "--speed", "1.0", "--out", target, cwd=tmp_path))
    assert str(target) in line and "not a regular file" in line
    mode = target.stat().st_mode
    assert stat.S_ISCHR(mode) if kind == "device" else stat.S_ISFIFO(mode)


def test_replaced_file_keeps_its_mode_and_new_file_follows_the_umask(tmp_path: Path) -> None:
    existing = tmp_path / "old.nc"
    existing.write_text("old")
    existing.chmod(0o640)
    res = rubdyn("modes", "--out", existing, cwd=tmp_path, umask=0o077)
    assert res.returncode == 0, res.stderr
    assert stat.S_IMODE(existing.stat().st_mode) == 0o640 and existing.read_bytes()[:4] == b"\x89HDF"
    new = tmp_path / "new.nc"
    res = rubdyn("modes", "--out", new, cwd=tmp_path, umask=0o022)
    assert res.returncode == 0, res.stderr
    assert stat.S_IMODE(new.stat().st_mode) == 0o644


def test_stale_temporaries_of_the_same_target_are_removed_and_nothing_else(tmp_path: Path) -> None:
    target = tmp_path / "modes.nc"
    stale = [tmp_path / ".modes.nc.a1b2c3d4.tmp", tmp_path / ".modes.nc.zz_9x8y7.tmp"]
    kept = [
        tmp_path / ".modes.nc.notours.tmp",  # not the 8-character random part
        tmp_path / ".other.nc.a1b2c3d4.tmp",  # another target's
        tmp_path / "modes.nc.a1b2c3d4.tmp",  # not hidden
        tmp_path / ".modes.nc.a1b2c3d4.tmp.bak",
    ]
    for path in stale + kept:
        path.write_text("partial")
    res = rubdyn("modes", "--out", target, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert target.is_file()
    assert not any(p.exists() for p in stale)
    assert all(p.read_text() == "partial" for p in kept)


def test_figure_write_is_atomic_and_cleans_its_stale_temporaries(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rubdyn.plots.style import save_figure

    target = tmp_path / "orbit.png"
    target.write_bytes(b"the user's figure")
    stale = tmp_path / ".orbit.png.q1w2e3r4.tmp"
    stale.write_bytes(b"left by kill -9")
    fig = plt.figure()

    def broken_savefig(fname, **kwargs):  # a writer that dies half-way
        Path(fname).write_bytes(b"half")
        raise OSError("disk full")

    fig.savefig = broken_savefig
    with pytest.raises(OSError, match="disk full"):
        save_figure(fig, target)
    assert target.read_bytes() == b"the user's figure"
    assert [p.name for p in tmp_path.iterdir()] == ["orbit.png"]
    plt.close(fig)


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (("sweep", "--start", "1.0", "--stop", "1.1", "--step", "0.1", "--out", "/proc/x.nc"), "cannot create files"),
        (("simulate", "--speed", "1.0", "--out", "."), "is a folder"),
        (("modes", "--out", "."), "is a folder"),
        (("simulate", "--speed", "1.0", "--plot", "x.xyz"), "unknown figure format"),
        (("simulate", "--speed", "1.0", "--plot", "."), "is a folder"),
        (("simulate", "--speed", "1.0", "--spectrum-plot", "noext"), "unknown figure format"),
        (("sweep", "--start", "1.0", "--stop", "1.1", "--step", "0.1", "--plot", "a.xyz"), "unknown figure format"),
        (("hb", "--start", "1.5", "--stop", "1.6", "--out", "/proc/x.nc"), "cannot create files"),
        (("ramp", "--start", "2", "--stop", "1.9", "--rate", "0.1", "--envelope-plot", "e.xyz"), "unknown figure"),
        (("reproduce", "--quick", "--out", "/proc/reproduction"), "cannot create files"),
    ],
)
def test_unwritable_outputs_are_refused_before_computing(tmp_path: Path, args: tuple, expected: str) -> None:
    res = rubdyn(*args, cwd=tmp_path, timeout=120)
    line = one_error_line(res)
    assert expected in line
    assert res.stdout == ""  # nothing was computed (no summary)


def test_plot_study_out_naming_a_file_is_refused(tmp_path: Path) -> None:
    study = tmp_path / "study.toml"
    study.write_text(STUDY + "[config]\n" + QUICK_SOLVER.replace("[solver]", "[config.solver]"))
    store = tmp_path / "s.zarr"
    assert rubdyn("study", study, "--out", store, "--scheduler", "serial", cwd=tmp_path).returncode == 0
    not_a_folder = tmp_path / "figures"
    not_a_folder.write_text("a file")
    line = one_error_line(rubdyn("plot-study", store, "--out", not_a_folder, cwd=tmp_path))
    assert "is not a folder" in line and not_a_folder.read_text() == "a file"
    res = rubdyn("plot-study", store, "--out", tmp_path / "maps", cwd=tmp_path)
    assert res.returncode == 0 and (tmp_path / "maps" / "study_maps_up.png").is_file()


@pytest.mark.parametrize("command", COMMANDS)
def test_help_says_an_existing_file_is_replaced(tmp_path: Path, command: str) -> None:
    res = rubdyn(command, "--help", cwd=tmp_path)
    text = " ".join(res.stdout.split())
    assert res.returncode == 0
    assert "replaced" in text
