"""The figure each command draws of its result, chosen by the result's ``analysis`` (``ds.rubdyn.plot()``)."""

from __future__ import annotations

from importlib import import_module

from rubdyn.errors import RubdynError

#: analysis -> (module of `rubdyn.plots`, figure function); a study's figure depends on its task (`figure_of`)
FIGURES = {
    "time response": ("orbit", "orbit_figure"),
    "speed sweep": ("sweep", "sweep_figure"),
    "harmonic balance continuation": ("branch", "branch_figure"),
    "event": ("event", "event_figure"),
    "campbell": ("campbell", "campbell_figure"),
    "mount load envelope": ("event", "load_envelope_figure"),
    "waterfall": ("ramp", "waterfall_figure"),
    "ramp envelope": ("ramp", "envelope_figure"),
    "parameter study": ("study", "study_maps_figure"),
}


def figure_of(ds, **kwargs):
    """The command's own figure of ``ds``: orbits, sweep panels, the branch, the event, the Campbell diagram, ...

    A ramp's figure is the waterfall of its record (`rubdyn.post.waterfall.waterfall`).
    """
    from rubdyn.analysis.study.tasks import store_figure

    analysis = ds.attrs.get("analysis", "")
    if analysis == "ramp":
        from rubdyn.post.waterfall import waterfall

        ds, analysis = waterfall(ds), "waterfall"
    if analysis == "parameter study" and (whole := store_figure(ds)) is not None:
        module, name = "study", whole
    elif analysis in FIGURES:
        module, name = FIGURES[analysis]
    else:
        raise RubdynError(f"no figure for a result of analysis {analysis!r}")
    return getattr(import_module(f"rubdyn.plots.{module}"), name)(ds, **kwargs)
