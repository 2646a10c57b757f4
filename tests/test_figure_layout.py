"""Every figure the CLI writes can be read: no legend covers a label, a tick label, a title or the data,
every axis says its unit, and runaway or failed results are shown, never hidden.

The checks use matplotlib's own window extents after a draw (`Artist.get_window_extent`),
so they hold for what is saved, not for what the code meant to do. Sweeps and responses
are tiny real runs; study, branch and ramp Datasets are built by hand.
"""

from __future__ import annotations

import math
import re

import matplotlib
import numpy as np
import pytest
import xarray as xr

import rubdyn
from oracles.common import FORMULATIONS as FORMULATION_NAMES
from oracles.common import SHORT
from rubdyn.analysis.reproduce import fig3_figure
from rubdyn.config import units
from rubdyn.plots.branch import CLUSTER_SPEED_TOL, branch_figure, clusters
from rubdyn.plots.orbit import orbit_figure, orbit_grid_figure
from rubdyn.plots.ramp import envelope_figure, waterfall_figure
from rubdyn.plots.spectrum import spectrum_figure, spectrum_map_figure
from rubdyn.plots.study import study_distribution_figure, study_maps_figure
from rubdyn.plots.style import REGIME_COLOURS
from rubdyn.plots.sweep import sweep_figure
from rubdyn.post.regimes import REGIMES
from rubdyn.post.spectrum import spectrum as full_spectrum
from rubdyn.post.waterfall import envelope, waterfall

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

#: a unit in brackets at the end of an axis label: "[h-units]", "[-]" (dimensionless), "[category]"
UNIT = re.compile(r"\[[^\]]+\]\s*$")
#: a few pixels of anti-aliasing where boxes touch are not an overlap
SLACK_PX = 1.0


def _shrunk(bbox, px: float = SLACK_PX):
    return bbox.expanded(1.0, 1.0).from_extents(bbox.x0 + px, bbox.y0 + px, bbox.x1 - px, bbox.y1 - px)


def _tick_label_boxes(axis, renderer) -> list:
    """Boxes of the tick labels drawn: visible, not empty, at a tick inside the view limits."""
    low, high = sorted(axis.get_view_interval())
    along = 0 if axis.axis_name == "x" else 1
    return [
        t.get_window_extent(renderer)
        for t in axis.get_ticklabels()
        if t.get_visible() and t.get_text().strip() != "" and low <= t.get_position()[along] <= high
    ]


def _legends(fig) -> list:
    found = list(fig.legends)
    for ax in fig.axes:
        if ax.get_legend() is not None:
            found.append(ax.get_legend())
    return found


def _texts(fig, renderer) -> dict[str, object]:
    """Every text a legend must not cover: axis labels, tick labels, titles, the suptitle."""
    boxes = {}
    if fig._suptitle is not None and fig._suptitle.get_text():
        boxes["suptitle"] = fig._suptitle.get_window_extent(renderer)
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible() or not ax.axison:
            continue
        for name, text in (("xlabel", ax.xaxis.label), ("ylabel", ax.yaxis.label), ("title", ax.title)):
            if text.get_visible() and text.get_text():
                boxes[f"axes {k} {name} {text.get_text()!r}"] = text.get_window_extent(renderer)
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            for j, box in enumerate(_tick_label_boxes(axis, renderer)):
                boxes[f"axes {k} {name} tick label {j}"] = box
    return boxes


def assert_readable(fig, legends_outside_data: bool = True) -> None:
    """No legend overlaps a text of `_texts` (nor, with ``legends_outside_data``, any axes' data area);
    every visible axis that shows tick labels has a label ending in a unit in brackets."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    texts = _texts(fig, renderer)
    for legend in _legends(fig):
        box = _shrunk(legend.get_window_extent(renderer))
        covered = [name for name, other in texts.items() if box.overlaps(other)]
        assert covered == [], f"legend {[t.get_text() for t in legend.get_texts()][:3]} covers {covered}"
        if legends_outside_data:
            for k, ax in enumerate(fig.axes):
                if ax.get_visible() and ax.axison and ax.get_label() != "<colorbar>":
                    assert not box.overlaps(ax.get_window_extent(renderer)), f"a legend lies on the data of axes {k}"
    if "suptitle" in texts:
        clash = [n for n, b in texts.items() if n != "suptitle" and _shrunk(texts["suptitle"]).overlaps(b)]
        assert clash == [], f"the figure title covers {clash}"
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible() or not ax.axison:
            continue
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            if _tick_label_boxes(axis, renderer):
                label = axis.label.get_text()
                assert UNIT.search(label), f"axes {k} ({ax.get_title()!r}): {name} label {label!r} has no [unit]"


def _all_text(fig) -> str:
    return "\n".join(t.get_text() for t in fig.findobj(matplotlib.text.Text))


@pytest.fixture(scope="module")
def response():
    cfg = rubdyn.Config(formulation="rotor-stator", solver=dict(transient_periods=60, record_periods=8))
    return rubdyn.simulate(cfg, 1.6)


@pytest.fixture(scope="module")
def small_sweep():
    cfg = rubdyn.Config(formulation="rotor-stator", solver=SHORT)
    return rubdyn.sweep(cfg, 1.1, 1.7, 0.1, "both", keep=("orbits", "spectra"))


def _with_regimes(ds: xr.Dataset, regimes: dict[int, str]) -> xr.Dataset:
    """A copy of a sweep with some points relabelled (runaway, failed) and their amplitudes missing."""
    ds = ds.copy(deep=True)
    labels = ds.regime.values.astype(object)
    for i, name in regimes.items():
        labels[0, i] = name
        ds.rotor_max.values[0, i] = np.nan
    ds["regime"] = (ds.regime.dims, labels.astype(str))
    return ds


def test_orbit_figure(response):
    fig = orbit_figure(response)
    assert_readable(fig)
    plt.close(fig)


def test_spectrum_figure(response):
    fig = spectrum_figure(full_spectrum(response))
    assert_readable(fig, legends_outside_data=False)
    plt.close(fig)


def test_sweep_figure_has_a_full_regime_key_below_the_x_label(small_sweep):
    fig = sweep_figure(_with_regimes(small_sweep, {2: "runaway", 3: "failed"}))
    assert_readable(fig)
    text = _all_text(fig)
    for regime in ("runaway", "failed", "no-contact", "full-annular-rub"):
        assert regime in text
    assert "white" in text  # what an empty cell means
    plt.close(fig)


AMPLITUDE_PANELS = ("max |rotor|", "max |stator|", "contact fraction")


def test_sweep_figure_draws_no_amplitude_at_runaway_speeds(small_sweep):
    ds = _with_regimes(small_sweep, {2: "runaway", 3: "failed"})
    fig = sweep_figure(ds)
    fig.canvas.draw()
    unbounded = ds.speed.values[[2, 3]]
    panels = [ax for ax in fig.axes if ax.get_ylabel().startswith(AMPLITUDE_PANELS)]
    assert len(panels) == len(AMPLITUDE_PANELS)
    for ax in panels:
        for line in ax.get_lines():
            x, y = (np.asarray(v, dtype=float) for v in line.get_data())
            at = np.isin(x, unbounded)
            # a stand-in 0 at a speed with no amplitude reads as no response where it is unbounded
            assert not (at.any() and np.all(y[at] == 0)), line.get_label()
        labels = [p.get_label() for p in ax.patches if p.get_hatch()]
        assert "unbounded (runaway), up" in labels and "failed (no result), up" in labels
        spans = [p for p in ax.patches if p.get_label() == "unbounded (runaway), up"]
        x0, x1 = spans[0].get_x(), spans[0].get_x() + spans[0].get_width()
        assert x0 < unbounded[0] < x1
    assert_readable(fig)
    plt.close(fig)


def test_regime_key_has_one_white_entry_and_distinct_greys(small_sweep):
    from matplotlib.colors import to_rgb

    from rubdyn.plots.style import regime_key_handles

    handles = regime_key_handles(nan_note="no data at this speed")
    white = [h.get_label() for h in handles if to_rgb(h.get_facecolor()) == (1.0, 1.0, 1.0)]
    assert white == ["not-run / no data at this speed (white)"]
    assert len({h.get_label() for h in handles}) == len(handles) == len(REGIME_COLOURS)
    # every pair of regime colours apart by at least a tenth of the RGB cube's diagonal
    rgb = {name: np.array(to_rgb(c)) for name, c in REGIME_COLOURS.items()}
    names = list(rgb)
    close = [
        (a, b)
        for i, a in enumerate(names)
        for b in names[i + 1 :]
        if np.linalg.norm(rgb[a] - rgb[b]) < 0.1 * np.sqrt(3)
    ]
    assert close == []


def test_exponent_panel_draws_only_computed_exponents(small_sweep):
    fig = sweep_figure(small_sweep)
    panels = [ax for ax in fig.axes if ax.get_ylabel().startswith("largest Lyapunov")]
    computed = np.isfinite(small_sweep.lyapunov.values)
    if panels:
        for line in panels[0].get_lines():
            x, y = (np.asarray(v, dtype=float) for v in line.get_data())
            if x.size == small_sweep.speed.size:
                assert np.isfinite(y).sum() <= computed.any(axis=0).sum()
    plt.close(fig)


@pytest.mark.parametrize("what", ["rotor", "stator", "both"])
def test_orbit_grid(small_sweep, what):
    fig = orbit_grid_figure(small_sweep, "up", what)
    assert_readable(fig)
    titles = [ax.get_title() for ax in fig.axes if ax.axison]
    for title, regime in zip(titles, small_sweep.sel(direction="up").regime.values):
        assert str(regime) in title  # the full name, not cut short
    panel = fig.axes[0]
    colours = {matplotlib.colors.to_hex(line.get_color()) for line in panel.get_lines()}
    clearance = float(rubdyn.io.config_from_dataset(small_sweep).contact.clearance)
    radii = [
        np.ptp(line.get_xdata()) / 2 for line in panel.get_lines() if line.get_linestyle() == "--"
    ]  # the dashed circle
    assert radii and math.isclose(radii[0], clearance, rel_tol=1e-3)
    rotor, stator = matplotlib.colors.to_hex("tab:blue"), matplotlib.colors.to_hex("tab:green")
    assert (rotor in colours) == (what in ("rotor", "both"))
    assert (stator in colours) == (what in ("stator", "both"))
    assert "phase 0" in _all_text(fig)
    plt.close(fig)


def test_spectrum_map(small_sweep):
    fig = spectrum_map_figure({"rotor-stator": small_sweep}, "rotor", "up")
    assert_readable(fig)
    plt.close(fig)


def _grid_study() -> xr.Dataset:
    speed = np.linspace(0.5, 1.5, 6)
    friction, clearance = np.array([0.05, 0.15]), np.array([1.5, 2.0, 2.5])
    shape = (friction.size, clearance.size, 1, speed.size)
    regime = np.full(shape, REGIMES.index("no-contact"), dtype=np.int8)
    regime[1, :, 0, 4] = REGIMES.index("runaway")
    regime[0, 0, 0, 5] = REGIMES.index("failed")
    rotor = np.linspace(1, 3, np.prod(shape)).reshape(shape)
    rotor[regime != REGIMES.index("no-contact")] = np.nan
    dims = ("contact_friction", "contact_clearance", "direction", "speed")
    return xr.Dataset(
        {
            "regime": (dims, regime),
            "rotor_max": (dims, rotor),
            "wing_max": (dims, np.full(shape, np.nan)),
            "contact_fraction": (dims, np.zeros(shape)),
            "lyapunov": (dims, np.where(regime == REGIMES.index("no-contact"), -0.05, np.nan)),
        },
        coords={"contact_friction": friction, "contact_clearance": clearance, "direction": ["up"], "speed": speed},
        attrs={"parameters": "contact.friction contact.clearance", "formulation": "coupled"},
    )


def test_study_maps_key_names_runaway_failed_and_empty_cells():
    fig = study_maps_figure(_grid_study(), "up")
    assert_readable(fig)
    text = _all_text(fig)
    for regime in REGIME_COLOURS:
        assert regime in text, regime
    assert "white" in text
    assert "largest Lyapunov exponent [omega_r]" in text  # its map, with the unit on the colour bar
    plt.close(fig)


N_SAMPLES, N_RUNAWAY = 32, 14


def _sampled_study(n_runaway: int = N_RUNAWAY) -> xr.Dataset:
    """32 samples; the first ``n_runaway`` run away at the last speed (their last bounded point is 10)."""
    speed = np.linspace(0.5, 1.5, 11)
    shape = (N_SAMPLES, 1, speed.size)
    rng = np.random.default_rng(3)
    rotor = 1.0 + rng.random(shape)
    regime = np.full(shape, REGIMES.index("periodic-partial-rub"), dtype=np.int8)
    regime[:n_runaway, 0, -1] = REGIMES.index("runaway")
    rotor[:n_runaway, 0, -2] = 10.0  # the amplitude where the integration gave up: not a peak
    rotor[:n_runaway, 0, -1] = np.nan
    dims = ("sample", "direction", "speed")
    return xr.Dataset(
        {
            "regime": (dims, regime),
            "rotor_max": (dims, rotor),
            "wing_max": (dims, 0.5 * rotor),
            "contact_fraction": (dims, np.full(shape, 0.3)),
            "task_status": (("sample",), np.ones(N_SAMPLES, dtype=np.int8)),
        },
        coords={"direction": ["up"], "speed": speed},
        attrs={"parameters": "contact.friction contact.clearance", "formulation": "coupled"},
    )


@pytest.mark.parametrize("threshold", [None, 1.5])
def test_study_distribution_counts_runaway_samples_as_unbounded(threshold):
    fig = study_distribution_figure(_sampled_study(), threshold, "up")
    assert_readable(fig)
    text = _all_text(fig)
    assert f"runaway (unbounded): {N_RUNAWAY} of {N_SAMPLES} samples" in text
    hist = fig.axes[0]
    bounded = [p for p in hist.patches if not p.get_hatch()]
    runaway = [p for p in hist.patches if p.get_hatch()]
    # the bounded histogram holds the other samples only: none of them at the runaway samples' last value 10
    assert sum(p.get_height() for p in bounded) == N_SAMPLES - N_RUNAWAY
    assert max(p.get_x() + p.get_width() for p in bounded) < 10.0
    assert len(runaway) == 1 and runaway[0].get_height() == N_RUNAWAY
    assert runaway[0].get_x() >= max(p.get_x() + p.get_width() for p in bounded)  # beyond every bounded value
    plt.close(fig)


def _branch() -> xr.Dataset:
    speed = np.linspace(0.3, 1.0, 200)
    rotor = 1.0 + np.sin(3 * speed)
    stability = np.where((speed > 0.53) & (speed < 0.58), "unstable", "stable").astype(object)
    # 300 bifurcations piled up in 0.53..0.58 and one alone at 0.9
    rng = np.random.default_rng(0)
    bif_speed = np.concatenate([0.53 + 0.05 * rng.random(300), [0.9]])
    n = bif_speed.size
    return xr.Dataset(
        {
            "speed": (("arc_length",), speed),
            "rotor_max": (("arc_length",), rotor),
            "stator_max": (("arc_length",), 0.2 * rotor),
            "wing_max": (("arc_length",), np.full(speed.size, np.nan)),
            "stability": (("arc_length",), stability),
            "bifurcation_type": (("bifurcation",), np.array(["fold"] * (n - 1) + ["period-doubling"], dtype=object)),
            "bifurcation_speed": (("bifurcation",), bif_speed),
            "bifurcation_rotor_max": (("bifurcation",), 1.0 + np.sin(3 * bif_speed)),
            "bifurcation_stator_max": (("bifurcation",), 0.2 * (1.0 + np.sin(3 * bif_speed))),
            "bifurcation_wing_max": (("bifurcation",), np.full(n, np.nan)),
        },
        attrs={"formulation": "coupled", "harmonics": 20, "stability_method": "floquet"},
    )


def _overlay() -> xr.Dataset:
    speed = np.linspace(0.3, 1.0, 50)
    rotor = np.stack([1.0 + np.sin(3 * speed)] * 2)
    return xr.Dataset(
        {"rotor_max": (("direction", "speed"), rotor), "stator_max": (("direction", "speed"), 0.2 * rotor)},
        coords={"direction": ["up", "down"], "speed": speed},
    )


def test_clusters_group_by_speed_gaps():
    groups = clusters(np.array([0.5, 0.9, 0.5 + CLUSTER_SPEED_TOL / 2, 0.5 + CLUSTER_SPEED_TOL, 0.7]))
    assert sorted(sorted(g.tolist()) for g in groups) == [[0, 2, 3], [1], [4]]


def test_branch_thins_markers_and_draws_the_overlay_beneath():
    fig = branch_figure(_branch(), overlay=_overlay())
    assert_readable(fig)
    ax = fig.axes[0]
    lines = ax.get_lines()
    markers = [ln for ln in lines if ln.get_marker() == "o" and ln.get_linestyle() == "None"]
    assert len(markers) == 1 and len(markers[0].get_xdata()) <= math.ceil(0.05 / CLUSTER_SPEED_TOL) + 1
    assert any("300" in t.get_text() for t in ax.texts) or "300" in _all_text(fig)  # how many they stand for
    overlay = [ln for ln in lines if ln.get_marker() in (">", "<")]
    branch = [ln for ln in lines if ln.get_linestyle() in ("-", "--")]
    assert overlay and branch
    assert max(ln.get_zorder() for ln in overlay) < min(ln.get_zorder() for ln in branch)
    assert {ln.get_linestyle() for ln in branch} == {"-", "--"}  # stable and unstable both drawn
    plt.close(fig)


def _chirp_ramp() -> xr.Dataset:
    dt, duration = 0.05, 3000.0
    time = np.arange(0.0, duration, dt)
    speed = 0.5 + 1.5 * time / duration
    phase = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(time))])
    rotor = (1.0 + (speed - 1.2) ** 2) * np.exp(1j * phase)
    units = {"units": "h-units"}
    return xr.Dataset(
        {
            "rotor_x": ("time", rotor.real, units),
            "rotor_y": ("time", rotor.imag, units),
            "stator_x": ("time", 0.1 * rotor.real, units),
            "stator_y": ("time", 0.1 * rotor.imag, units),
            "speed": ("time", speed, {"units": "omega_r"}),
            "phase": ("time", phase, {"units": "rad"}),
        },
        coords={"time": ("time", time, {"units": "1/omega_r"})},
        attrs={"formulation": "coupled", "profile": "linear 0.5 -> 2.0", "analysis": "speed ramp"},
    )


def test_ramp_waterfall():
    fig = waterfall_figure(waterfall(_chirp_ramp(), max_frequency=3.0))
    assert_readable(fig)
    plt.close(fig)


def test_envelope_legend_is_off_the_data(small_sweep):
    fig = envelope_figure(envelope(_chirp_ramp()), sweep=small_sweep)
    assert_readable(fig)
    plt.close(fig)


def test_reproduce_fig3(small_sweep):
    """Fig. 3 of `rubdyn reproduce`: legends beside the axes, a unit on every axis."""
    with_wing = small_sweep.copy(deep=True)
    with_wing["wing_max"] = with_wing["rotor_max"] / 2
    runs = {(f, "paper"): (with_wing if f != "rotor-stator" else small_sweep, None) for f in FORMULATION_NAMES}
    fig = fig3_figure(runs, "paper")
    assert_readable(fig)
    plt.close(fig)


#: the scales of the hand-made event: 3019.75 rpm and 25 kN per normalised unit (k_r = 2.5e7 N/m)
EVENT_SCALES = units.Scales(True, 3019.75 * units.RPM_TO_RAD_PER_S, 2.5e7, 1e-3)


def _event_dataset() -> xr.Dataset:
    """A hand-made physical event: release at t = 1, a rub burst after it, the speed decaying through 0.6."""
    time = np.linspace(0.0, 400.0, 8001)
    speed = 0.2 + 1.0 * np.exp(-time / 60.0)
    burst = (time > 1.0) & (time < 30.0)
    normal = np.where(burst, 20.0 * np.abs(np.sin(3.0 * time)), 0.0)
    loads = 1e5 / EVENT_SCALES.force * np.stack([np.exp(-time / 80.0), 0.5 * np.exp(-time / 80.0)], axis=1)
    return xr.Dataset(
        {
            "speed": (("time",), speed),
            "air_torque": (("time",), -speed),
            "rub_torque": (("time",), -normal * 0.1),
            "unbalance_torque": (("time",), 0.01 * np.sin(time)),
            "normal_force": (("time",), normal),
            "load_magnitude": (("time", "support"), loads),
        },
        coords={"time": time, "support": ["rotor_support", "stator_support"]},
        attrs={
            "formulation": "coupled",
            "verdict": "settled at 603.95 rpm, where the air and drag torques balance",
            "release_time": 1.0,
            "release_speed": 1.2,
            "settled_speed": 0.2,
            "natural_speeds": np.array([0.6, 3.0]),
            # normalised numbers of a config whose unit speed is 3019.75 rpm and unit force 25 kN
            units.SCALES_ATTR: EVENT_SCALES.to_json(),
            units.SYSTEM_ATTR: units.NORMALISED,
        },
    )


def test_event_figure_zooms_on_the_release_and_the_passages_in_units_of_the_trade():
    from rubdyn.plots.event import event_figure

    ds = _event_dataset()
    fig = event_figure(ds)
    assert_readable(fig)
    titles = [ax.get_title() for ax in fig.axes]
    assert sum(t.startswith("zoom: the release") for t in titles) == 1
    passages = [t for t in titles if t.startswith("zoom: passage")]
    assert len(passages) == 1 and "1811.8 rpm" in passages[0].replace("\n", " ")  # 0.6 x 3019.75 rpm
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert "support load [kN]" in labels  # 1e5 N peaks
    assert "normal force [kN]" in labels  # 20 x 25 kN = 500 kN
    assert "shaft speed [rpm]" in labels and "torque on the shaft [N m]" in labels
    assert fig.axes[0].get_title().count("rpm") == 1
    # the release zoom covers the rub burst that the release starts
    zoom = next(ax for ax in fig.axes if ax.get_title().startswith("zoom: the release"))
    lo, hi = zoom.get_xlim()
    assert lo < 1.0 * EVENT_SCALES.time and hi >= 30.0 * EVENT_SCALES.time
    plt.close(fig)


def test_load_envelope_marks_criticals_the_limit_and_the_sense_of_time():
    from rubdyn.plots.event import load_envelope_figure

    edges = np.linspace(0.2, 1.2, 11) * 3000.0  # rpm
    env = xr.Dataset(
        {"load_max": (("speed_bin", "support"), np.linspace(1e3, 1e5, 20).reshape(10, 2), {"units": "N"})},
        coords={
            "speed_bin": ("speed_bin", 0.5 * (edges[:-1] + edges[1:]), {"units": "rpm"}),
            "speed_low": ("speed_bin", edges[:-1]),
            "speed_high": ("speed_bin", edges[1:]),
            "support": ["rotor_support", "stator_support"],
        },
    )
    env.attrs[units.SYSTEM_ATTR] = units.PHYSICAL
    fig = load_envelope_figure(env, critical_speeds=[1500.0, 9000.0], limit=5e4, run_down=True)
    assert_readable(fig)
    ax = fig.axes[0]
    vertical = [line.get_xdata()[0] for line in ax.get_lines() if line.get_label().startswith("natural")]
    assert vertical == [pytest.approx(1500.0)]  # 9000 rpm lies outside the speeds of the run
    assert any(line.get_label().startswith("limit load 5e+04 N") for line in ax.get_lines())
    assert "run-down" in ax.get_title() and any(
        a.arrow_patch is not None for a in ax.texts if hasattr(a, "arrow_patch")
    )
    plt.close(fig)


def test_campbell_names_the_structure_modes_at_its_right_edge():
    from rubdyn.plots.campbell import campbell_figure

    speeds = np.linspace(0.0, 1000.0, 5)
    frequency = np.array([[2.0, 10.0, 30.0]] * 5)
    ds = xr.Dataset(
        {
            "damped_frequency": (("speed", "mode"), frequency, {"units": "Hz"}),
            "whirl": (("speed", "mode"), np.array([["planar", "forward", "planar"]] * 5)),
            "mode_part": (("speed", "mode"), np.array([["structure mode bending", "rotor", "casing"]] * 5)),
            "critical_speed": ("critical", np.array([600.0])),
            "critical_whirl": ("critical", np.array(["forward"])),
        },
        coords={"speed": ("speed", speeds, {"units": "rpm"})},
        attrs={units.SYSTEM_ATTR: units.PHYSICAL},
    )
    fig = campbell_figure(ds)
    assert_readable(fig)
    names = {text.get_text() for text in fig.axes[0].texts}
    assert names == {"structure mode bending", "casing"}  # the rotor's modes are not named
    plt.close(fig)


def test_campbell_tells_forward_from_backward_crossings():
    from rubdyn.plots.campbell import CROSSING_STYLE, campbell_figure

    speed = np.linspace(0.1, 2.0, 20)
    forward = 1.0 + 0.2 * speed
    backward = 1.0 - 0.2 * speed
    ds = xr.Dataset(
        {
            "damped_frequency": (("speed", "mode"), np.stack([backward, forward], axis=1)),
            "whirl": (("speed", "mode"), np.array([["backward", "forward"]] * speed.size)),
            "critical_speed": (("critical",), np.array([1.0 / 1.2, 1.0 / 0.8])),
            "critical_whirl": (("critical",), np.array(["backward", "forward"])),
        },
        coords={"speed": speed},
    )
    fig = campbell_figure(ds)
    assert_readable(fig)
    marks = {line.get_label(): line.get_marker() for line in fig.axes[0].get_lines() if line.get_marker() != "None"}
    assert marks["critical speed, forward whirl"] != marks["critical speed, backward whirl"]
    assert set(marks) >= {CROSSING_STYLE["forward"]["label"], CROSSING_STYLE["backward"]["label"]}
    plt.close(fig)
