"""``ds.rubdyn``: a result's model, its units both ways, its summary and its figure (an xarray accessor).

Registered when any public function of rubdyn is first used (``rubdyn.simulate``,
``rubdyn.build``, ...; `rubdyn.__getattr__`) or on ``import rubdyn.accessor``.
Every method reads only the dataset: a result file opened with
``xarray.open_dataset`` works the same as a result in memory.
"""

from __future__ import annotations

import functools

import xarray as xr

from rubdyn.config import units


@xr.register_dataset_accessor("rubdyn")
class RubdynAccessor:
    """What rubdyn knows about one of its results (docs/api/index.md)."""

    def __init__(self, ds: xr.Dataset) -> None:
        self._ds = ds

    @functools.cached_property
    def config(self):
        """The config the result was computed with (`rubdyn.config_from_dataset`), parsed once."""
        from rubdyn.io import config_from_dataset

        return config_from_dataset(self._ds)

    @functools.cached_property
    def model(self):
        """The built model of that config (`rubdyn.build`), built once."""
        from rubdyn.model.handle import build

        return build(self.config)

    @property
    def scales(self) -> units.Scales:
        """What one normalised unit of the result is in SI (`rubdyn.config.units.Scales`)."""
        return units.scales_in(self._ds)

    @property
    def is_physical(self) -> bool:
        """Whether the numbers are in the config's physical units (rpm, s, N, mm, ...)."""
        return units.is_physical(self._ds)

    def physical(self) -> xr.Dataset:
        """The result in its config's physical units (itself if it is, or if the config is normalised)."""
        return units.physical(self._ds)

    def normalised(self) -> xr.Dataset:
        """The result in rubdyn's normalised units (docs/theory.md §1)."""
        return units.normalised(self._ds)

    def summary_rows(self) -> list[tuple[str, str]]:
        """The command's one-screen summary as ``(quantity, value)`` rows, values with their units."""
        from rubdyn.analysis.summary import summary_rows

        return summary_rows(self._ds, self.config)

    def summary(self) -> str:
        """The one-screen summary as plain text (what the command prints)."""
        rows = self.summary_rows()
        width = max((len(name) for name, _ in rows), default=0)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)

    def plot(self, **kwargs):
        """The command's own figure of this result (a matplotlib Figure)."""
        from rubdyn.plots.of_result import figure_of

        return figure_of(self._ds, **kwargs)
