"""`rubdyn plot-study`: the figures of a study store (regime and amplitude maps, distributions, events)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from rubdyn.cli.common import flag_errors, out
from rubdyn.errors import ConfigError


@flag_errors
def plot_study(
    store: Annotated[Path, typer.Argument(help="Zarr store written by 'rubdyn study'.")],
    out_dir: Annotated[
        Path,
        typer.Option("--out", "-o", help="Folder for the figures (existing figures of the same names are replaced)."),
    ] = Path("study-plots"),
    threshold: Annotated[
        float | None,
        typer.Option(help="Amplitude threshold for the exceedance probability (sampled studies).", show_default=False),
    ] = None,
) -> None:
    """Regime and amplitude maps (grid studies) or distributions and probabilities over speed (sampled studies)."""
    import numpy as np

    from rubdyn.analysis.study import open_store
    from rubdyn.analysis.study.tasks import store_figure
    from rubdyn.io import check_output_path, is_study_store
    from rubdyn.plots.study import study_distribution_figure, study_maps_figure
    from rubdyn.plots.style import save_figure
    from rubdyn.post.regimes import REGIMES

    check_output_path(out_dir, kind="folder")
    if not store.exists():
        raise ConfigError(f"{store}: study store not found")
    if not store.is_dir():
        raise ConfigError(f"{store}: is a file, not a study store (the Zarr folder written by 'rubdyn study')")
    if not is_study_store(store):
        raise ConfigError(f"{store}: not a study store (the Zarr folder written by 'rubdyn study')")
    repair = "run the same 'rubdyn study' command again to repair it"
    try:
        ds = open_store(store).load()
    except Exception as exc:  # noqa: BLE001 - zarr and its codecs raise many kinds for a damaged chunk
        raise ConfigError(f"{store}: the store is damaged ({type(exc).__name__}: {exc}); {repair}") from None
    whole = store_figure(ds)
    if whole is not None:
        from rubdyn.plots import study as study_figures

        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / f"study_{ds.attrs['task']}s.png"
        save_figure(getattr(study_figures, whole)(ds), path)
        out.print(f"wrote {path}")
        return
    if not np.isin(ds.regime.values, np.arange(len(REGIMES))).all():
        raise ConfigError(f"{store}: the store is damaged (regime codes out of range); {repair}")
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for direction in ds.direction.values:
        if "sample" in ds.dims:
            path = out_dir / f"study_distribution_{direction}.png"
            save_figure(study_distribution_figure(ds, threshold, str(direction)), path)
        else:
            path = out_dir / f"study_maps_{direction}.png"
            save_figure(study_maps_figure(ds, str(direction)), path)
        written.append(path)
    out.print("wrote " + ", ".join(str(p) for p in written))
