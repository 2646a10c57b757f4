"""The HB solvers hold BLAS to one thread while they run, and give the caller's setting back.

Each test starts from two BLAS threads set by the caller (so it means the same
whatever ``OPENBLAS_NUM_THREADS`` says), reads the thread counts of the loaded
BLAS libraries from inside the solve (the progress callback of
`rubdyn.continuation`; a wrapped Newton solve for `rubdyn.harmonic_balance`)
and after it.
"""

from __future__ import annotations

import pytest
from threadpoolctl import threadpool_info, threadpool_limits

import rubdyn
from rubdyn.hb import solver as hbp

CALLER_THREADS = 2


def blas_threads() -> set[int]:
    """The thread counts of the BLAS libraries loaded in this process."""
    return {lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}


@pytest.fixture
def caller_two_threads():
    with threadpool_limits(limits=CALLER_THREADS, user_api="blas"):
        if blas_threads() != {CALLER_THREADS}:
            pytest.skip("no BLAS library with a thread setting is loaded")
        yield


def test_continuation_runs_blas_on_one_thread_and_restores(caller_two_threads):
    seen: dict[str, set[int]] = {}

    def progress(stage, done, total, speed, found):
        seen.setdefault(stage, set()).update(blas_threads())

    ds = rubdyn.continuation(rubdyn.Config(formulation="rotor-stator"), 1.7, 2.0, harmonics=3, progress=progress)
    assert ds.attrs["n_points"] >= 2
    assert seen == {"branch": {1}, "stability": {1}}
    assert blas_threads() == {CALLER_THREADS}

    def failing(stage, done, total, speed, found):
        seen["failing"] = blas_threads()
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        rubdyn.continuation(rubdyn.Config(formulation="rotor-stator"), 1.7, 2.0, harmonics=3, progress=failing)
    assert seen["failing"] == {1}
    assert blas_threads() == {CALLER_THREADS}  # given back after an error too


def test_harmonic_balance_runs_blas_on_one_thread(caller_two_threads, monkeypatch):
    seen: set[int] = set()
    newton = hbp.newton

    def watched(*args, **kwargs):
        seen.update(blas_threads())
        return newton(*args, **kwargs)

    monkeypatch.setattr(hbp, "newton", watched)
    ds = rubdyn.harmonic_balance(rubdyn.Config(formulation="rotor-stator"), 1.8, harmonics=3)
    assert ds.attrs["converged"]
    assert seen == {1}
    assert blas_threads() == {CALLER_THREADS}
