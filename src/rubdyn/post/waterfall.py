"""Post-processing of a speed ramp (docs/theory.md §11): short-time full spectrum and speed envelope.

A ramp record (run-down or run-up, ``Omega(t)`` a function of time) is a
`xarray.Dataset` on a uniformly sampled ``time`` with ``rotor_x, rotor_y,
stator_x, stator_y`` (and ``wing_y`` for the wing formulations), the
instantaneous ``speed`` ``Omega/omega_r`` and the shaft ``phase``. Its response
is not periodic, so the whole-period windows of `rubdyn.post.spectrum` do not
apply; instead:

- `waterfall` cuts the record into overlapping windows of fixed duration,
  applies a Hann window and transforms each as one complex signal
  ``z = x + i y`` (positive frequency = forward whirl, negative = backward),
  giving a map over (window, signed frequency) whose rows are labelled by the
  speed at the window centre — the ramp counterpart of the paper's Figs. 6-7;
- `envelope` takes the largest amplitudes over the samples whose
  instantaneous speed falls in each speed bin — the ramp counterpart of a
  sweep's ``rotor_max`` / ``stator_max`` / ``wing_max``.

``ramp_waterfall`` and ``ramp_envelope`` are the names under which the
package exports them (``rubdyn.post.waterfall`` is this module).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import xarray as xr

from rubdyn.config import units
from rubdyn.config.checks import as_dataset
from rubdyn.errors import ConfigError, shown
from rubdyn.post.spectrum import to_db

PARTS = ("rotor", "stator", "wing")
DEFAULT_PERIODS = 20
MIN_WINDOWS = 4
MIN_SAMPLES = 16
DEFAULT_BINS = 200
UNIFORM_RTOL = 1e-6
CHUNK_VALUES = 1 << 22
from rubdyn.post.spectrum import DB_ATTRS  # noqa: E402


def _is_node(ds: xr.Dataset, part: str) -> bool:
    """Whether ``part`` is a named node of a general system's ramp (a ``node`` dimension, docs/theory.md §14)."""
    return "node" in ds.dims and part in [str(v) for v in ds.node.values]


def _part_variables(part: str, ds: xr.Dataset | None = None) -> tuple[str, ...]:
    """The variables of ``part``: none of its own for a named node (``displacement_x/y`` on ``node``)."""
    if ds is not None and "node" in ds.dims:
        if _is_node(ds, part):
            return ("displacement_x", "displacement_y")
        nodes = ", ".join(map(str, ds.node.values))
        raise ConfigError(f"part must be one of the nodes {nodes} of this general system, got {shown(part)}")
    if part not in PARTS:
        raise ConfigError(f"part must be one of {', '.join(PARTS)}, got {shown(part)}")
    return ("wing_y",) if part == "wing" else (f"{part}_x", f"{part}_y")


def _require(ds: xr.Dataset, names: Sequence[str], what: str, along: tuple[str, ...] = ()) -> None:
    """Raise a one-line error naming every variable of ``names`` that ``ds`` lacks.

    Each must be on ``time`` alone, or on ``time`` and one of ``along`` (a general system's ``node``, ``station``).
    """
    if "time" not in ds.dims:
        raise ConfigError(f"{what} needs a ramp Dataset with a 'time' dimension; got dimensions {tuple(ds.dims)}")
    missing = [name for name in names if name not in ds.variables]
    if missing:
        raise ConfigError(
            f"{what} needs the variable(s) {', '.join(missing)}, missing from the Dataset (has {', '.join(map(str, ds.data_vars))})"
        )
    for name in names:
        dims = ds[name].dims
        if dims != ("time",) and not (len(dims) == 2 and dims[0] == "time" and dims[1] in along):
            raise ConfigError(f"{what}: variable {name!r} must be on the single dimension 'time', got {dims}")


def _uniform_step(time: np.ndarray) -> float:
    """The sample step of a uniformly sampled, increasing ``time``; a clear error otherwise."""
    if time.size < 2:
        raise ConfigError(f"the record has {time.size} sample(s); a waterfall needs a sampled time history")
    if not np.isfinite(time).all():
        raise ConfigError("the 'time' coordinate has non-finite values")
    dt = (time[-1] - time[0]) / (time.size - 1)
    if not dt > 0:
        raise ConfigError("the 'time' coordinate must increase")
    deviation = float(np.max(np.abs(np.diff(time) - dt)))
    if deviation > UNIFORM_RTOL * dt:
        raise ConfigError(
            f"the 'time' coordinate is not uniformly sampled (steps deviate by up to {deviation:.3g} from the mean step {dt:.6g}); "
            "resample the ramp on a uniform grid first"
        )
    return float(dt)


def _signal(ds: xr.Dataset, part: str) -> tuple[np.ndarray, str]:
    """The signal of ``part`` (complex ``x + i y``, or the real ``wing_y``) and its units."""
    if _is_node(ds, part):
        node = ds.sel(node=part)
        return node.displacement_x.values + 1j * node.displacement_y.values, ds.displacement_x.attrs.get("units", "")
    names = _part_variables(part)
    if part == "wing":
        return ds.wing_y.values.astype(complex), ds.wing_y.attrs.get("units", "")
    return ds[names[0]].values + 1j * ds[names[1]].values, ds[names[0]].attrs.get("units", "")


def default_window(ds: xr.Dataset) -> float:
    """Default window duration of `waterfall`: 20 periods of the mean speed, at most a quarter of the record.

    Twenty shaft periods at the mean speed resolve lines ``Omega_mean/20``
    apart; the cap keeps at least `MIN_WINDOWS` disjoint windows along the
    ramp, so a short record still gives a map rather than one spectrum.
    """
    _require(ds, ("speed",), "waterfall")
    time = ds.time.values.astype(float)
    mean_speed = float(np.nanmean(np.abs(ds.speed.values)))
    if not mean_speed > 0:
        raise ConfigError("the mean of |speed| is zero or undefined: give the window duration explicitly")
    record = float(time[-1] - time[0]) if time.size > 1 else 0.0
    return min(DEFAULT_PERIODS * 2.0 * math.pi / mean_speed, record / MIN_WINDOWS)


def _hann(n: int) -> np.ndarray:
    """Periodic (DFT-even) Hann window: a line on a bin leaks only into its two neighbours."""
    return 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)


def window_samples(window: float, dt: float, n: int) -> int:
    """The samples of a `waterfall` window of ``window`` time units on a record of ``n`` samples ``dt`` apart.

    A ConfigError (its message starts with "window") unless the window is a
    positive duration of at least `MIN_SAMPLES` samples that fits in the
    record; the ramp command checks its ``--window`` so before the run.
    """
    if not (isinstance(window, (int, float, np.floating, np.integer)) and math.isfinite(window) and window > 0):
        raise ConfigError(f"window must be a positive duration in time units (1/omega_r), got {shown(window)}")
    record = (n - 1) * dt
    ratio = window / dt
    if not ratio <= n + 1:  # far longer than the record (or more samples than a float counts): no rounding
        raise ConfigError(
            f"window ({window:.6g} time units) is longer than the record ({record:.6g} time units, {n} samples)"
        )
    length = int(round(ratio))
    if length > n:
        raise ConfigError(
            f"window ({window:.6g} time units, {length} samples) is longer than the record ({record:.6g} time units, {n} samples)"
        )
    if length < MIN_SAMPLES:
        raise ConfigError(
            f"window ({window:.6g} time units) holds {length} samples at dt = {dt:.6g}; at least {MIN_SAMPLES} are needed"
        )
    return length


def waterfall(
    ds: xr.Dataset,
    part: str = "rotor",
    window: float | None = None,
    overlap: float = 0.5,
    max_frequency: float | None = None,
) -> xr.Dataset:
    """Short-time full spectrum of one part over a speed ramp.

    ``part`` is ``rotor`` or ``stator`` (complex signal ``x + i y``, so
    positive frequencies are forward whirl and negative ones backward) or
    ``wing`` (the real ``wing_y``, whose spectrum is symmetric); for a general
    system's ramp, a named node (its ``displacement_x + i displacement_y``). ``window`` is
    the window duration in the record's time units (s for a physical config, else
    ``1/omega_r``), rounded to a whole
    number of samples; by default `default_window` (20 periods of the mean
    speed, at most a quarter of the record). Consecutive windows overlap by
    the fraction ``overlap`` (0 <= overlap < 1). ``max_frequency`` (in the
    record's frequency units: Hz, or ``omega/omega_r``) keeps
    ``|omega| <= max_frequency``; by default the whole band up to the Nyquist
    frequency. The result is in the record's units.

    Each window is multiplied by a periodic Hann window and transformed with
    ``numpy.fft``; the coefficients are divided by the sum of the window (the
    coherent gain), so a circular orbit ``A e^{i w t}`` whose frequency falls
    on a bin gives one line of amplitude ``A`` at ``+w`` (``-w`` if backward),
    and an ellipse ``a cos wt + i b sin wt`` gives ``(a+b)/2`` at ``+w`` and
    ``(a-b)/2`` at ``-w`` — the convention of `rubdyn.post.spectrum`. A line between
    two bins reads up to 15 % (1.4 dB) low, and one whose frequency moves
    during the window (a harmonic ``k Omega`` while ``Omega`` changes) is
    spread over the bins it crosses; the largest speed change inside a window
    is reported in ``attrs["max_speed_change_in_window"]`` so the smearing
    can be judged against ``attrs["frequency_resolution"]``. The mean is kept
    (a static offset is the line at frequency 0). A window that contains a
    non-finite sample is NaN throughout.

    Returns a Dataset on (``window``, ``frequency``): coordinates ``time``
    (window centre) and ``speed`` (``Omega/omega_r`` at the window centre,
    interpolated from the record's ``speed``) along ``window``, and
    ``frequency`` (``omega/omega_r``, signed); variables ``amplitude`` (line
    amplitude, the units of the input) and ``level_db`` (``20 log10``
    amplitude, `rubdyn.post.spectrum.to_db`). The input's attributes are carried
    (provenance), with ``analysis = "waterfall"`` and the window settings.
    """
    source = as_dataset(ds, "ds")
    ds = units.normalised(source)
    window = units.normalised_value(source, "time", window)
    max_frequency = units.normalised_value(source, "frequency", max_frequency)
    names = _part_variables(part, ds)
    _require(ds, ("speed",) if _is_node(ds, part) else (*names, "speed"), "waterfall")
    time = ds.time.values.astype(float)
    dt = _uniform_step(time)
    n = time.size
    if window is None:
        window = default_window(ds)
    length = window_samples(window, dt, n)
    if not (isinstance(overlap, (int, float, np.floating, np.integer)) and 0.0 <= overlap < 1.0):
        raise ConfigError(f"overlap must be a fraction in [0, 1), got {shown(overlap)}")
    if max_frequency is not None and not (math.isfinite(max_frequency) and max_frequency > 0):
        raise ConfigError(f"max_frequency must be positive (omega/omega_r), got {shown(max_frequency)}")
    hop = max(1, int(round(length * (1.0 - overlap))))
    starts = np.arange(0, n - length + 1, hop)

    frequency = np.fft.fftshift(np.fft.fftfreq(length, d=dt)) * 2.0 * math.pi
    keep = np.ones(length, bool) if max_frequency is None else np.abs(frequency) <= max_frequency * (1.0 + 1e-12)
    taper = _hann(length)
    gain = taper.sum()
    z, _ = _signal(ds, part)
    frames = np.lib.stride_tricks.sliding_window_view(z, length)[::hop]
    amplitude = np.empty((starts.size, int(keep.sum())))
    per_chunk = max(1, CHUNK_VALUES // length)
    for lo in range(0, starts.size, per_chunk):
        coeff = np.fft.fft(frames[lo : lo + per_chunk] * taper, axis=-1) / gain
        amplitude[lo : lo + per_chunk] = np.abs(np.fft.fftshift(coeff, axes=-1)[:, keep])

    speed = ds.speed.values.astype(float)
    centre = time[starts] + 0.5 * (length - 1) * dt
    centre_speed = np.interp(centre, time, speed)
    ends = starts + length - 1
    change = np.abs(speed[ends] - speed[starts])
    out = xr.Dataset(
        {
            "amplitude": (
                ("window", "frequency"),
                amplitude,
                units.tag("length", long_name=f"{part} full-spectrum line amplitude (Hann, coherent-gain corrected)"),
            ),
            "level_db": (
                ("window", "frequency"),
                to_db(amplitude),
                {**DB_ATTRS, "long_name": f"{part} full-spectrum level"},
            ),
        },
        coords={
            "window": ("window", np.arange(starts.size)),
            "time": (
                "window",
                centre,
                units.tag("time", long_name="time at the window centre"),
            ),
            "speed": ("window", centre_speed, units.tag("speed", long_name="shaft speed at the window centre")),
            "frequency": (
                "frequency",
                frequency[keep],
                units.tag("frequency", long_name="signed whirl frequency (forward > 0)"),
            ),
        },
    )
    attrs = {k: v for k, v in ds.attrs.items() if k != "analysis"}
    if "analysis" in ds.attrs:
        attrs["source_analysis"] = ds.attrs["analysis"]
    attrs.update(
        {
            "analysis": "waterfall",
            "part": part,
            "window_length": length * dt,
            "window_samples": length,
            "window_function": "hann (periodic), amplitudes divided by the window sum",
            "overlap": float(overlap),
            "hop_samples": hop,
            "sample_step": dt,
            "frequency_resolution": 2.0 * math.pi / (length * dt),
            "max_speed_change_in_window": float(np.nanmax(change)) if change.size else 0.0,
        }
    )
    out.attrs = attrs
    return units.finish_like(
        out,
        source,
        {
            "window_length": "time",
            "sample_step": "time",
            "frequency_resolution": "frequency",
            "max_speed_change_in_window": "speed",
        },
    )


def _edges(speed: np.ndarray, bins: int | Sequence[float] | np.ndarray | None) -> np.ndarray:
    """Bin edges: ``bins`` equal bins over the swept range, or the given increasing edges."""
    if bins is None or isinstance(bins, (int, np.integer)):
        count = DEFAULT_BINS if bins is None else int(bins)
        if count < 1:
            raise ConfigError(f"bins must be a positive number of speed bins or a sequence of edges, got {shown(bins)}")
        finite = speed[np.isfinite(speed)]
        if finite.size == 0:
            raise ConfigError("the 'speed' variable has no finite values")
        lo, hi = float(finite.min()), float(finite.max())
        if not hi > lo:
            raise ConfigError(
                f"the speed does not vary over the record (constant {lo:g}): an envelope over speed needs a ramp"
            )
        return np.linspace(lo, hi, count + 1)
    edges = np.asarray(bins, dtype=float)
    if edges.ndim != 1 or edges.size < 2 or not np.isfinite(edges).all() or not (np.diff(edges) > 0).all():
        raise ConfigError("bins given as edges must be at least two finite, strictly increasing speeds")
    return edges


def _bin_max(index: np.ndarray, values: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Per bin, the largest finite value and the sample where it occurs (NaN / -1 for an empty bin)."""
    ok = (index >= 0) & np.isfinite(values)
    samples = np.flatnonzero(ok)
    order = samples[np.lexsort((values[samples], index[samples]))]
    best = np.full(count, np.nan)
    where = np.full(count, -1, dtype=np.int64)
    if order.size:
        sorted_bins = index[order]
        last = np.flatnonzero(np.r_[sorted_bins[1:] != sorted_bins[:-1], True])
        best[sorted_bins[last]] = values[order[last]]
        where[sorted_bins[last]] = order[last]
    return best, where


def _direction(speed: np.ndarray) -> str:
    step = np.diff(speed[np.isfinite(speed)])
    if step.size and (step >= 0).all():
        return "up"
    if step.size and (step <= 0).all():
        return "down"
    return "mixed"


def envelope(ds: xr.Dataset, bins: int | Sequence[float] | np.ndarray | None = None) -> xr.Dataset:
    """Largest amplitudes over a ramp in bins of instantaneous speed.

    Every sample is assigned to the bin of its instantaneous ``speed``
    (``Omega/omega_r``); per bin the envelope is the largest ``|r_r|``
    (``rotor_max``), ``|r_s|`` (``stator_max``) and, when the record has a
    wing, ``|w|`` (``wing_max``) and the motions relative to the wing
    ``|r - i w|`` (``rotor_rel_max``, ``stator_rel_max``) — the same
    quantities, under the same names, as a sweep's (`rubdyn.sweep`), so the
    two can be compared directly. ``time_at_max`` is the time of the rotor's
    largest amplitude in the bin and ``samples`` the number of samples in it.

    ``bins`` is a number of equal bins over the swept range (default 200) or
    a sequence of increasing bin edges in the record's speed units (samples
    outside them are ignored). The result is in the record's units.
    The last bin includes its upper edge. An empty bin, or one whose samples
    are all non-finite, is NaN. A profile that passes a speed twice (up then
    down) pools both passes in that bin; ``attrs["ramp_direction"]`` says
    whether the record's speed only rises (``up``), only falls (``down``) or
    both (``mixed``). The time step need not be uniform here.

    A general system's ramp (docs/theory.md §14) gives instead, per bin, the
    largest amplitude of every node (``node_max``, on ``speed x node``) and
    the largest gap and normal force of every station (``station_gap_max``,
    ``station_normal_force_max``, on ``speed x station``), under the names of
    its sweep's variables.
    """
    source = as_dataset(ds, "ds")
    ds = units.normalised(source)
    if bins is not None and np.ndim(bins):
        bins = units.normalised_value(source, "speed", bins)
    if "node" in ds.dims:
        return units.finish_like(_general_envelope(ds, bins), source)
    has_wing = "wing_y" in ds.variables
    names = ("rotor_x", "rotor_y", "stator_x", "stator_y", "speed", *(("wing_y",) if has_wing else ()))
    _require(ds, names, "envelope")
    edges, index, count = _bins(ds, bins)

    rr = ds.rotor_x.values + 1j * ds.rotor_y.values
    rs = ds.stator_x.values + 1j * ds.stator_y.values
    quantities = {
        "rotor_max": (np.abs(rr), "max |r_r| (rotor centre)"),
        "stator_max": (np.abs(rs), "max |r_s| (stator centre)"),
    }
    if has_wing:
        w = ds.wing_y.values.astype(float)
        quantities["wing_max"] = (np.abs(w), "max |w| (wing, vertical)")
        quantities["rotor_rel_max"] = (np.abs(rr - 1j * w), "max |r_r - i w| (rotor relative to the wing)")
        quantities["stator_rel_max"] = (np.abs(rs - 1j * w), "max |r_s - i w| (stator relative to the wing)")
    data = {}
    time = ds.time.values.astype(float)
    for name, (values, long_name) in quantities.items():
        best, where = _bin_max(index, values, count)
        data[name] = ("speed", best, units.tag("length", long_name=long_name))
        if name == "rotor_max":
            data["time_at_max"] = (
                "speed",
                np.where(where >= 0, time[np.maximum(where, 0)], np.nan),
                {
                    "quantity": "time",
                    "long_name": "time of the rotor's largest amplitude in the bin",
                },
            )
    data["samples"] = (
        "speed",
        np.bincount(index[index >= 0], minlength=count),
        {"long_name": "number of samples in the bin"},
    )
    return units.finish_like(_envelope_dataset(ds, data, {}, edges), source)


def _bins(ds: xr.Dataset, bins) -> tuple[np.ndarray, np.ndarray, int]:
    """The bin edges over the record's speed, each sample's bin (-1 outside them) and the number of bins."""
    speed = ds.speed.values.astype(float)
    edges = _edges(speed, bins)
    count = edges.size - 1
    index = np.searchsorted(edges, speed, side="right") - 1
    index[speed == edges[-1]] = count - 1
    index[~np.isfinite(speed) | (index < 0) | (index >= count)] = -1
    return edges, index, count


def _envelope_dataset(ds: xr.Dataset, data: dict, coords: dict, edges: np.ndarray) -> xr.Dataset:
    """The envelope's Dataset: ``data`` on the speed bins (``coords`` besides), with the ramp's attributes."""
    out = xr.Dataset(
        data,
        coords={
            **coords,
            "speed": (
                "speed",
                0.5 * (edges[1:] + edges[:-1]),
                units.tag("speed", long_name="shaft speed (bin centre)"),
            ),
            "speed_lower": ("speed", edges[:-1], units.tag("speed", long_name="lower bin edge")),
            "speed_upper": ("speed", edges[1:], units.tag("speed", long_name="upper bin edge")),
        },
    )
    attrs = {k: v for k, v in ds.attrs.items() if k != "analysis"}
    if "analysis" in ds.attrs:
        attrs["source_analysis"] = ds.attrs["analysis"]
    attrs.update({"analysis": "ramp envelope", "bins": edges.size - 1, "ramp_direction": _direction(ds.speed.values)})
    out.attrs = attrs
    return out


def _general_envelope(ds: xr.Dataset, bins) -> xr.Dataset:
    """`envelope` of a general system: every node's amplitude and every station's gap and normal force per bin."""
    names = ("displacement_x", "displacement_y", "gap_x", "gap_y", "normal_force", "speed")
    _require(ds, names, "envelope", along=("node", "station"))
    edges, index, count = _bins(ds, bins)

    def per(values: np.ndarray) -> np.ndarray:
        return np.array([_bin_max(index, values[:, k], count)[0] for k in range(values.shape[1])]).T

    nodes = np.abs(
        ds.displacement_x.transpose("time", "node").values + 1j * ds.displacement_y.transpose("time", "node").values
    )
    gaps = np.abs(ds.gap_x.transpose("time", "station").values + 1j * ds.gap_y.transpose("time", "station").values)
    force = ds.normal_force.transpose("time", "station").values
    samples = np.bincount(index[index >= 0], minlength=count)
    data = {
        "node_max": (("speed", "node"), per(nodes), units.tag("length", long_name="max |x + i y| of the node")),
        "station_gap_max": (
            ("speed", "station"),
            per(gaps),
            units.tag("length", long_name="max |d| (eq. 1)"),
        ),
        "station_normal_force_max": (
            ("speed", "station"),
            per(force),
            units.tag("force", long_name="largest radial normal force"),
        ),
        "samples": ("speed", samples, {"long_name": "number of samples in the bin"}),
    }
    coords = {"node": ds.node.values, "station": ds.station.values}
    return _envelope_dataset(ds, data, coords, edges)


ramp_waterfall = waterfall
ramp_envelope = envelope
