"""The figure each command draws of its result, chosen by the result's ``analysis`` (``ds.rubdyn.plot()``)."""

from __future__ import annotations

from rubdyn.errors import RubdynError


def figure_of(ds, **kwargs):
    """The command's own figure of ``ds``: orbits, sweep panels, the branch, the event, the Campbell diagram, ..."""
    analysis = ds.attrs.get("analysis", "")
    if analysis == "time response":
        from rubdyn.plots.orbit import orbit_figure

        return orbit_figure(ds, **kwargs)
    if analysis == "speed sweep":
        from rubdyn.plots.sweep import sweep_figure

        return sweep_figure(ds, **kwargs)
    if analysis == "harmonic balance continuation":
        from rubdyn.plots.branch import branch_figure

        return branch_figure(ds, **kwargs)
    if analysis == "event":
        from rubdyn.plots.event import event_figure

        return event_figure(ds, **kwargs)
    if analysis == "campbell":
        from rubdyn.plots.campbell import campbell_figure

        return campbell_figure(ds, **kwargs)
    if analysis == "mount load envelope":
        from rubdyn.plots.event import load_envelope_figure

        return load_envelope_figure(ds, **kwargs)
    if analysis == "waterfall":
        from rubdyn.plots.ramp import waterfall_figure

        return waterfall_figure(ds, **kwargs)
    if analysis == "ramp envelope":
        from rubdyn.plots.ramp import envelope_figure

        return envelope_figure(ds, **kwargs)
    if analysis == "ramp":
        from rubdyn.plots.ramp import waterfall_figure
        from rubdyn.post.waterfall import waterfall

        return waterfall_figure(waterfall(ds), **kwargs)
    if analysis == "parameter study":
        from rubdyn.plots.study import event_study_figure, study_maps_figure

        return event_study_figure(ds, **kwargs) if ds.attrs.get("task") == "event" else study_maps_figure(ds, **kwargs)
    raise RubdynError(f"no figure for a result of analysis {analysis!r}")
