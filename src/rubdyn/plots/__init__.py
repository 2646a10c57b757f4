"""Figures from result Datasets, one module per figure family.

Nothing here selects a matplotlib backend: the CLI does, a notebook keeps its
own. The names of `rubdyn.plots.figures` are re-exported so that code written
for the former single module ``rubdyn.plots`` keeps working for one release.
"""

from rubdyn.plots.figures import *  # noqa: F403  (the former rubdyn.plots namespace)
from rubdyn.plots.figures import save_figure  # noqa: F401
