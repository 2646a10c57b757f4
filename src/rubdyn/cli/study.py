"""`rubdyn study`: a parameter study on Dask into a Zarr store, and the short account of what the store holds."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from rubdyn.cli.common import EXIT_ENDED_EARLY, EXIT_INTERRUPTED, WorkersOpt, err, flag_errors, out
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
    """A short account of what a study store holds, as its task kind gives it (`rubdyn.analysis.study.tasks`)."""
    from rubdyn.analysis.study import open_store
    from rubdyn.analysis.study.tasks import store_account

    for line in store_account(open_store(store), str(store)):
        out.print(line, highlight=False, soft_wrap=True)
