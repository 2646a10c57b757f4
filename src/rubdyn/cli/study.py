"""`rubdyn study`: a parameter study on Dask into a Zarr store, and the short account of what the store holds."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from rubdyn.cli.common import EXIT_ENDED_EARLY, EXIT_INTERRUPTED, WorkersOpt, err, flag_errors, out
from rubdyn.cli.common import fmt as _fmt
from rubdyn.cli.common import progress_bar as _progress_bar


@flag_errors
def study(
    study_file: Annotated[
        Path, typer.Argument(help="Study TOML: base config, [speed] axis, [[axis]] grid or [sampling] plan.")
    ],
    out_path: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="Zarr store for the results (resumed if it exists; only a store rubdyn wrote is reused or replaced).",
        ),
    ] = Path("study.zarr"),
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="Dask scheduler address (tcp://HOST:8786); 'serial' runs in this process; default: a local cluster of processes.",
            show_default=False,
        ),
    ] = None,
    workers: WorkersOpt = None,
    overwrite: Annotated[
        bool,
        typer.Option(
            "--overwrite",
            help="Start afresh: delete an existing store (only one written by rubdyn study, at its own path, "
            "holding nothing else).",
        ),
    ] = False,
) -> None:
    """Run a parameter study: one speed sweep per parameter set, on Dask, streamed into a Zarr store.

    Kill it (Ctrl-C, SIGTERM, a lost worker) and run the same command again: finished tasks are
    skipped and the final store equals an uninterrupted run. A task that fails is recorded with
    its message (task_status = 2), the study completes and the exit code is 1.
    """
    from rubdyn.analysis.study import check_run_options, check_scheduler, check_store, load_study, run_study
    from rubdyn.io import check_output_path

    check_output_path(out_path, kind="store")
    spec = load_study(study_file)
    check_run_options(scheduler, workers)
    if not overwrite:
        check_store(spec, out_path)  # a store of another study is refused before the progress display
    check_scheduler(scheduler)
    with _progress_bar() as progress:
        task = progress.add_task("tasks", total=spec.n_tasks, rate="")
        first_done: list[int] = []  # tasks done before this run (known at the first report)

        def report(done: int, total: int) -> None:
            if not first_done:
                first_done.append(done - 1)
            progress.update(task, completed=done)
            elapsed = progress.tasks[task].elapsed
            if elapsed:
                progress.update(task, rate=f"{(done - first_done[0]) / elapsed:.2f} tasks/s (this run)")

        summary = run_study(spec, out_path, scheduler=scheduler, workers=workers, overwrite=overwrite, progress=report)
        done = summary["skipped"] + summary["run"]
        progress.update(task, completed=done)
        if not summary["run"] and not summary["interrupted"]:
            progress.update(task, rate="all done before this run")
    out.print(
        f"study: {summary['tasks']} tasks, {summary['skipped']} already done, {summary['repaired']} repaired "
        f"(marked done, data damaged), {summary['run']} run "
        f"({summary['failed']} failed) in {summary['wall_s']:.1f} s; {summary['compute_s']:.1f} s of compute; store {out_path}",
        soft_wrap=True,
    )
    _study_results(out_path)
    if summary["interrupted"]:
        err.print("interrupted: run the same command again to resume")
        raise typer.Exit(EXIT_INTERRUPTED)
    if summary["failed"]:
        err.print(f"{summary['failed']} task(s) failed; their messages are in the store's task_message")
        raise typer.Exit(EXIT_ENDED_EARLY)


def _study_results(store: Path) -> None:
    """A short account of what a study store holds: regimes, the largest amplitude, runaway and failed tasks."""
    import numpy as np

    from rubdyn.analysis.study import FAILED, NOT_DONE, open_store
    from rubdyn.post.regimes import REGIMES

    ds = open_store(store)
    if ds.attrs.get("task") == "event":
        _event_study_results(ds, store)
        return
    regime = ds.regime.values
    codes, counts = np.unique(regime, return_counts=True)
    points = ", ".join(f"{REGIMES[int(c)]} {n}" for c, n in zip(codes, counts))
    out.print(f"regimes over {regime.size} points: {points}", highlight=False, soft_wrap=True)
    rotor = ds.rotor_max.values
    if np.isfinite(rotor).any():
        flat = int(np.nanargmax(rotor))
        where = np.unravel_index(flat, rotor.shape)
        at = ", ".join(
            f"{dim} = {_fmt(ds[dim].values[i]) if ds[dim].dtype.kind == 'f' else ds[dim].values[i]}"
            for dim, i in zip(ds.rotor_max.dims, where)
            if dim in ds.coords
        )
        out.print(
            f"largest bounded max |rotor|: {_fmt(float(rotor.flat[flat]))} ({at})", highlight=False, soft_wrap=True
        )
    status = ds.task_status.values
    runaway_tasks = (regime == REGIMES.index("runaway")).reshape(status.size, -1).any(axis=1)
    out.print(
        f"runaway (unbounded, dry whip): {int(runaway_tasks.sum())} of {status.size} tasks; "
        f"failed tasks: {int((status == FAILED).sum())}; not run: {int((status == NOT_DONE).sum())}",
        highlight=False,
        soft_wrap=True,
    )
    out.print(f"results in {store} (draw them with: rubdyn plot-study {store})", highlight=False, soft_wrap=True)


def _event_study_results(ds, store: Path) -> None:
    """A short account of an event study: the range of settled speeds, the captured tasks, the largest damage."""
    import numpy as np

    from rubdyn.analysis.study import FAILED, NOT_DONE
    from rubdyn.config.units import is_physical

    status = ds.task_status.values
    settled = ds.settled_speed.values
    captured = np.isfinite(ds.captured_near.values)
    if np.isfinite(settled).any():
        out.print(
            f"settled speed: {_fmt(float(np.nanmin(settled)))} to {_fmt(float(np.nanmax(settled)))} "
            f"({ds.settled_speed.attrs['units'] if is_physical(ds) else 'Omega/omega_r'}) "
            f"in {int(np.isfinite(settled).sum())} of {status.size} tasks; captured at a resonance: {int(captured.sum())}",
            highlight=False,
            soft_wrap=True,
        )
    else:
        out.print(f"settled speed: no task settled ({status.size} tasks)", highlight=False, soft_wrap=True)
    for name in ("peak_load", "diversion_damage"):
        values = ds[name].values
        if np.isfinite(values).any():
            flat = int(np.nanargmax(values))
            where = np.unravel_index(flat, values.shape)
            at = ", ".join(
                f"{dim} = {_fmt(ds[dim].values[i]) if ds[dim].dtype.kind == 'f' else ds[dim].values[i]}"
                for dim, i in zip(ds[name].dims, where)
                if dim in ds.coords
            )
            out.print(
                f"largest {name.replace('_', ' ')}: {_fmt(float(values.flat[flat]))} ({at})",
                highlight=False,
                soft_wrap=True,
            )
    out.print(
        f"failed tasks: {int((status == FAILED).sum())}; not run: {int((status == NOT_DONE).sum())}; results in {store}",
        highlight=False,
        soft_wrap=True,
    )
