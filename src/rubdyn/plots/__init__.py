"""Figures from result Datasets, one module per figure family.

`style` holds the colours and `save_figure`; `orbit`, `sweep`, `spectrum`,
`study`, `branch` and `ramp` one family of figures each. The figures of the
former single module ``rubdyn.plots`` stay importable from here. Nothing in
this package selects a matplotlib backend: the CLI does, a notebook keeps its own.
"""

from rubdyn.plots.orbit import orbit_figure, orbit_grid_figure
from rubdyn.plots.spectrum import spectrum_figure, spectrum_map_axes, spectrum_map_figure
from rubdyn.plots.study import study_distribution_figure, study_maps_figure
from rubdyn.plots.style import DIRECTION_STYLE, PHASE0, REGIME_COLOURS, ROTOR, STATOR, WING, save_figure
from rubdyn.plots.sweep import sweep_figure

__all__ = [
    "DIRECTION_STYLE",
    "PHASE0",
    "REGIME_COLOURS",
    "ROTOR",
    "STATOR",
    "WING",
    "orbit_figure",
    "orbit_grid_figure",
    "save_figure",
    "spectrum_figure",
    "spectrum_map_axes",
    "spectrum_map_figure",
    "study_distribution_figure",
    "study_maps_figure",
    "sweep_figure",
]
