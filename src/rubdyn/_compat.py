"""Old flat module paths (``rubdyn.params``, ``rubdyn.sweeps``, ...) as aliases
of their new homes in the layer subpackages, kept for one release.

``import rubdyn.sweeps`` gives the very module `rubdyn.analysis.sweep` (not a
copy), with a `DeprecationWarning` that names the new path.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings

#: former module -> its home since the layer subpackages
MOVED = {
    "rubdyn.params": "rubdyn.config.schema",
    "rubdyn.tableaux": "rubdyn.timeint.tableaux",
    "rubdyn.integrate": "rubdyn.timeint.integrate",
    "rubdyn.steady": "rubdyn.timeint.steady",
    "rubdyn.stability": "rubdyn.hb.stability",
    "rubdyn.arclength": "rubdyn.hb.continuation",
    "rubdyn.response": "rubdyn.analysis.simulate",
    "rubdyn.sweeps": "rubdyn.analysis.sweep",
    "rubdyn.ramps": "rubdyn.analysis.ramp",
    "rubdyn.study": "rubdyn.analysis.study",
    "rubdyn.reproduce": "rubdyn.analysis.reproduce",
    "rubdyn.metrics": "rubdyn.post.metrics",
    "rubdyn.regimes": "rubdyn.post.regimes",
    "rubdyn.spectrum": "rubdyn.post.spectrum",
    "rubdyn.waterfall": "rubdyn.post.waterfall",
    "rubdyn.results": "rubdyn.io",
    "rubdyn.plots_branch": "rubdyn.plots.branch",
    "rubdyn.plots_ramp": "rubdyn.plots.ramp",
    "rubdyn.cli_common": "rubdyn.cli.common",
    "rubdyn.cli_hb": "rubdyn.cli.hb",
    "rubdyn.cli_ramp": "rubdyn.cli.ramp",
}


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, target: str) -> None:
        self.target = target

    def create_module(self, spec):
        warnings.warn(
            f"{spec.name} is deprecated; import {self.target} instead",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.import_module(self.target)

    def exec_module(self, module) -> None:
        """The target module is already executed."""


class _AliasFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        if fullname in MOVED:
            return importlib.machinery.ModuleSpec(fullname, _AliasLoader(MOVED[fullname]))
        return None


def install() -> None:
    """Put the alias finder on `sys.meta_path` once."""
    if not any(isinstance(f, _AliasFinder) for f in sys.meta_path):
        sys.meta_path.append(_AliasFinder())
