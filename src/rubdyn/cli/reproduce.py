"""`rubdyn reproduce`: the paper's figures and the verdicts on its statements (`rubdyn.validation`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from rubdyn.cli.common import EXIT_INTERRUPTED, err, flag_errors, keeps_finished_work, out
from rubdyn.cli.common import progress_bar as _progress_bar
from rubdyn.cli.sweep import Bars as _Bars


@keeps_finished_work
@flag_errors
def reproduce(
    out_dir: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="Folder for figures, data and report.md (existing files of the same names are replaced).",
        ),
    ] = Path("reproduction"),
    step: Annotated[
        float | None, typer.Option(help="Speed step (default 0.01; the paper's is 0.001).", show_default=False)
    ] = None,
    quick: Annotated[
        bool, typer.Option("--quick", help="Coarse grid and short windows: a smoke run, not for conclusions.")
    ] = False,
) -> None:
    """Regenerate the paper's figures 3-7 and check its claims, from the built-in Table 1 defaults.

    For the paper, coupled and rotor-stator formulations and both stator damping conventions:
    up/down sweeps over 0.2..2.0 with full spectra and orbit grids at 0.4, 0.5, ..., 2.0. Writes
    PNG and PDF figures, the NetCDF data behind each (data/), and report.md: one verdict per
    statement of the paper (reproduced, differs, contradicted, not testable in the paper's model)
    with the measured numbers and the reason; a maximum next to a runaway band says UNBOUNDED.
    """
    from rubdyn.io import check_output_path
    from rubdyn.validation import reproduce as run

    check_output_path(out_dir, kind="folder")
    check_output_path(out_dir / "data", kind="folder")
    with _progress_bar() as progress:
        bars = _Bars(progress)
        files = run(out_dir, step=step, quick=quick, progress=bars.advance, total=bars.add)
    if files and files[-1].name != "report.md":
        err.print(f"interrupted: wrote the {len(files)} data files finished so far to {out_dir / 'data'}")
        raise typer.Exit(EXIT_INTERRUPTED)
    out.print(f"wrote {len(files)} files to {out_dir}; summary in {out_dir / 'report.md'}")
