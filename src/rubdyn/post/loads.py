"""Support and mount loads: the force every spring and damper passes on, along a time history (docs/theory.md §17).

A spring of the assembly (`rubdyn.model.assembly.Assembly.springs`) joins its
ends ``i`` and ``j`` (``j`` may be the ground). Per axis ``a`` it carries

    F_a = k_a (u_i,a - u_j,a) + c_a (v_i,a - v_j,a)        (eq. 60)

where ``u`` is the node's displacement *including* the static deflection
under the steady loads, so ``F`` is the static preload ``k (T_i - T_j) q_s``
plus the dynamic part. ``F`` is the force on the second end ``j``, the one
a mount or the ground receives (the first end feels ``-F``). For a general
config these are its ``[spring.NAME]`` tables; for the built-in
``rotor-stator`` and ``coupled`` formulations the rotor support and the
stator support (in ``coupled`` they end on the pylon, so these are the loads
the pylon passes to the wing). Every support of the assembly
(`rubdyn.model.assembly.Assembly.supports`: these springs, a ROSS rotor's
casing bearings, an element of any kind that passes on a load) gives its
load through the one contract, `rubdyn.model.elements.Element.load`.

Any time-history dataset rubdyn writes works: its ``state`` coordinate names
the recorded state variables ``[q, q']`` and its ``config_toml`` attribute
holds the config (`rubdyn.io.config_from_dataset`). Loads are computed in
normalised units and written in the units of the input, like every result
(`rubdyn.config.units.finish`): newtons for a dimensional config or a general
config in SI units, else normalised (docs/theory.md §1).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from rubdyn.config import units
from rubdyn.config.checks import as_dataset, check_count
from rubdyn.errors import RubdynError
from rubdyn.io import config_from_dataset
from rubdyn.model.assembly import Assembly, assemble
from rubdyn.model.ross import table_speeds
from rubdyn.post.spectrum import full_spectrum_lines, to_db

LOAD_VARIABLES = ("load_x", "load_y", "load_magnitude")
#: equal speed bins of `load_envelope` by default
DEFAULT_SPEED_BINS = 100
#: at most this many speed bins (the envelope holds three numbers per bin and support)
MAX_SPEED_BINS = 1_000_000
#: slack on `load_spectrum`'s max_order, so an order on the bound (in floating point) is kept
ORDER_TOLERANCE = 1e-12


def state_record(ds: xr.Dataset, assembly: Assembly) -> np.ndarray:
    """The ``(n_t, 2 n)`` state history ``[q, q']`` of a time-history dataset, checked against the assembly.

    The first ``n`` states must be the assembly's degrees of freedom and the
    next ``n`` their velocities; states after them (a shaft speed or phase
    integrated with the motion) are not part of the structure and are ignored.
    """
    if "state" not in ds.coords or "time" not in ds.dims:
        raise RubdynError("mount loads need a time history with a 'state' coordinate (simulate, ramp or event)")
    names = [str(name) for name in ds.state.values]
    n = len(assembly.dof_names)
    if len(names) < 2 * n or tuple(names[:n]) != tuple(assembly.dof_names):
        raise RubdynError(
            f"the dataset's states {names[: min(len(names), n)]} do not start with the config's degrees of "
            f"freedom {list(assembly.dof_names)} and their velocities"
        )
    names = names[: 2 * n]
    missing = [name for name in names if name not in ds.data_vars]
    if missing:
        raise RubdynError(f"the dataset has no time history of the state {missing[0]!r}")
    return np.stack([ds[name].transpose("time").values for name in names], axis=1).astype(float)


def support_names(assembly: Assembly) -> list[str]:
    """The supports whose loads `support_loads` gives, in assembly order: the springs, then a ROSS rotor's casing bearings.

    They are the assembly's elements that pass on a load
    (`rubdyn.model.assembly.Assembly.supports`), of whatever kind.
    """
    return [support.name for support in assembly.supports]


def support_ends(assembly: Assembly) -> list[tuple[str, str]]:
    """The two ends of every support of `support_names` (the load acts on the second)."""
    return [support.ends for support in assembly.supports]


def support_loads(assembly: Assembly, record: np.ndarray, speed=0.0, table=None) -> dict[str, np.ndarray]:
    """Eq. 60 for every support of ``assembly`` along ``record``: ``load_x``, ``load_y`` (``time x support``), normalised.

    Also the static preloads ``preload_x``, ``preload_y`` (per support).
    Each support computes its own load (`rubdyn.model.elements.Element.load`):
    a spring per axis; a speed-dependent support such as a ROSS rotor's
    casing bearing (``assembly.bearings``) passes on
    ``k_b(Omega) t q + c_b(Omega) t q'`` with its ``2 x 2`` coefficients at
    the shaft speed ``speed`` (normalised; one number, or one per sample of
    ``record``), as the runs integrate them: exactly at one speed, and over a
    speed history interpolated linearly in the rotor's speed ``table``
    (docs/theory.md §15, eq. 47). Its preload takes the support at rest, as
    the static state does.
    """
    record = np.asarray(record, dtype=float)
    n = len(assembly.dof_names)
    q, v = record[:, :n], record[:, n:]
    q_s = assembly.static_state if assembly.static_state is not None else np.zeros(n)
    supports = assembly.supports
    out = {key: np.zeros((record.shape[0], len(supports))) for key in ("load_x", "load_y")}
    out.update({key: np.zeros(len(supports)) for key in ("preload_x", "preload_y")})
    speeds = np.broadcast_to(np.asarray(speed, dtype=float), (record.shape[0],))
    for k, support in enumerate(supports):
        preload, load = support.load(assembly, q, v, q_s, speeds, table)
        out["preload_x"][k], out["preload_y"][k] = preload
        out["load_x"][:, k] = load[:, 0]
        out["load_y"][:, k] = load[:, 1]
    return out


def _bearing_force(bearing, speeds: np.ndarray, du: np.ndarray, dv: np.ndarray, table) -> np.ndarray:
    """`rubdyn.model.elements.LinearSupport.force`, where it lives now (this name is kept for one release)."""
    return bearing.force(speeds, du, dv, table)


def mount_loads(ds: xr.Dataset) -> xr.Dataset:
    """The load every support spring and damper passes on, along a time history (eq. 60, docs/theory.md §17).

    ``ds`` is a time-history dataset of rubdyn (`rubdyn.simulate`,
    `rubdyn.ramp`, ...) or the path of a result file holding one (opened,
    `rubdyn.config.checks.as_dataset`). Returns a Dataset on ``time`` x ``support`` with
    ``load_x``, ``load_y`` (the force on the support's second end: the mount,
    the pylon, the ground) and ``load_magnitude``, their magnitude; the coordinates
    ``first_end``, ``second_end``, ``preload_x`` and ``preload_y`` (the static
    part, under the config's ``[loads]``); and ``speed`` when ``ds`` has a
    speed history. In the units of the input (N for dimensional and SI
    configs); the attributes keep the config (``config_toml``).
    """
    ds = as_dataset(ds, "ds")
    cfg = config_from_dataset(ds)
    return units.finish(loads_dataset(units.normalised(ds), cfg), units.scales_of(cfg))


def loads_dataset(ds: xr.Dataset, cfg) -> xr.Dataset:
    """`mount_loads` of a time history in normalised units, in normalised units (for the analyses that add them)."""
    assembly = assemble(cfg)
    if not assembly.supports:
        raise RubdynError("the config has no support springs, so there are no mount loads")
    record = state_record(ds, assembly)
    history = "speed" in ds.data_vars and ds.speed.dims == ("time",)
    speed = ds.speed.values if history else float(ds.attrs.get("speed", 0.0))
    table = table_speeds(cfg) if getattr(cfg, "rotor_model", None) is not None else None
    raw = support_loads(assembly, record, speed, table)
    load_x, load_y = raw["load_x"], raw["load_y"]
    along = ("time", "support")
    data = {
        "load_x": (along, load_x, units.tag("force", long_name="support load in x, on the second end (eq. 60)")),
        "load_y": (along, load_y, units.tag("force", long_name="support load in y, on the second end (eq. 60)")),
        "load_magnitude": (along, np.hypot(load_x, load_y), units.tag("force", long_name="support load magnitude")),
    }
    if history:
        data["speed"] = ds.speed.variable.copy()
    coords = {
        "time": ("time", ds.time.values, dict(ds.time.attrs) or units.tag("time")),
        "support": ("support", support_names(assembly), {"long_name": "support spring and damper, or casing bearing"}),
        "first_end": ("support", [ends[0] for ends in support_ends(assembly)]),
        "second_end": (
            "support",
            [ends[1] for ends in support_ends(assembly)],
            {"long_name": "the end the load acts on"},
        ),
        "preload_x": ("support", raw["preload_x"], units.tag("force", long_name="static preload in x")),
        "preload_y": ("support", raw["preload_y"], units.tag("force", long_name="static preload in y")),
    }
    out = xr.Dataset(data, coords=coords)
    out.attrs = {k: v for k, v in ds.attrs.items() if k != "analysis"}
    out.attrs.update(
        {
            "analysis": "mount loads",
            "source_analysis": ds.attrs.get("analysis", ""),
            "load_convention": "force of each spring and damper on its second end: static preload + k du + c dv",
        }
    )
    return out


def _loads_of(ds: xr.Dataset, name: str = "ds") -> xr.Dataset:
    """``ds`` (or the result file at that path) if it is already a loads dataset (`mount_loads`), else its mount loads."""
    ds = as_dataset(ds, name)
    if "support" in ds.dims and all(name in ds.data_vars for name in LOAD_VARIABLES):
        return ds
    return mount_loads(ds)


def load_envelope(ds: xr.Dataset, bins: int | np.ndarray | None = None) -> xr.Dataset:
    """The largest support loads per bin of instantaneous shaft speed (a ramp's or an event's speed history).

    ``ds`` is a time history, its `mount_loads`, or the path of a result
    file holding one. ``bins`` is a number of equal bins over the speeds of
    the record (default `DEFAULT_SPEED_BINS`, at most `MAX_SPEED_BINS`) or
    increasing bin edges. Returns
    ``load_max``, ``load_x_max`` and ``load_y_max`` (largest ``|load_x|``,
    ``|load_y|``) on ``speed_bin`` x ``support`` with the bin centres and
    edges; a bin no sample falls in is NaN.
    """
    if bins is not None and np.ndim(bins) == 0:
        bins = check_count(bins, "bins", 1, MAX_SPEED_BINS, "speed bins")
    loads = units.normalised(_loads_of(ds))
    if "speed" not in loads.data_vars:
        raise RubdynError("a load envelope over speed needs a speed history (a ramp or an event), not a steady run")
    speed = loads.speed.values.astype(float)
    edges = _speed_edges(speed, bins)
    count = edges.size - 1
    index = np.searchsorted(edges, speed, side="right") - 1
    index[speed == edges[-1]] = count - 1
    inside = (index >= 0) & (index < count)
    data = {}
    for name, values in (
        ("load_max", loads["load_magnitude"].values),
        ("load_x_max", np.abs(loads.load_x.values)),
        ("load_y_max", np.abs(loads.load_y.values)),
    ):
        best = np.full((count, values.shape[1]), -np.inf)
        np.maximum.at(best, index[inside], values[inside])
        best[np.isinf(best)] = np.nan
        data[name] = (("speed_bin", "support"), best, units.tag("force"))
    coords = {
        "speed_bin": ("speed_bin", 0.5 * (edges[:-1] + edges[1:]), units.tag("speed", long_name="bin centre")),
        "speed_low": ("speed_bin", edges[:-1], units.tag("speed")),
        "speed_high": ("speed_bin", edges[1:], units.tag("speed")),
        "support": loads.support.values,
    }
    out = xr.Dataset(data, coords=coords)
    out.attrs = {**loads.attrs, "analysis": "mount load envelope", "bins": count}
    return units.finish(out, units.scales_in(loads))


def _speed_edges(speed: np.ndarray, bins) -> np.ndarray:
    """Equal bins over the record's speeds, or the given edges (checked increasing)."""
    if bins is None or isinstance(bins, (int, np.integer)):
        count = DEFAULT_SPEED_BINS if bins is None else int(bins)
        low, high = float(np.nanmin(speed)), float(np.nanmax(speed))
        if high == low:
            high = low + abs(low) * np.finfo(float).eps * count + np.finfo(float).tiny
        return np.linspace(low, high, count + 1)
    edges = np.asarray(bins, dtype=float)
    if edges.ndim != 1 or edges.size < 2 or not np.all(np.isfinite(edges)) or np.any(np.diff(edges) <= 0):
        raise RubdynError("bins given as edges must be at least two finite, strictly increasing speeds")
    return edges


def load_spectrum(ds: xr.Dataset, max_order: float | None = None) -> xr.Dataset:
    """Full spectrum of each support's load vector ``load_x + i load_y`` over a steady window (docs/theory.md §7).

    The window holds whole forcing periods (`rubdyn.simulate`), so every
    harmonic falls on a bin (`rubdyn.post.spectrum.full_spectrum_lines`);
    positive frequencies turn with the shaft. Returns ``amplitude`` and ``db``
    on ``support`` x ``frequency`` (``omega/omega_r``, signed, with its
    ``order`` ``omega/Omega``). The static preload is the line at 0.
    ``ds`` may also be the path of a result file holding the window.
    """
    loads = units.normalised(_loads_of(ds))
    if "samples_per_period" not in loads.attrs or "speed" not in loads.attrs:
        raise RubdynError("a load spectrum needs a steady window of whole periods (rubdyn.simulate's time response)")
    z = (loads.load_x + 1j * loads.load_y).transpose("support", "time").values
    order, coeff = full_spectrum_lines(z, int(loads.attrs["samples_per_period"]))
    amp = np.abs(coeff)
    out = xr.Dataset(
        {"amplitude": (("support", "frequency"), amp, units.tag("force", long_name="line amplitude"))},
        coords={
            "support": loads.support.values,
            "frequency": (
                "frequency",
                order * float(loads.attrs["speed"]),
                units.tag("frequency", long_name="signed frequency (turning with the shaft > 0)"),
            ),
            "order": ("frequency", order, {"long_name": "omega/Omega"}),
        },
    )
    if max_order is not None:
        out = out.isel(frequency=np.abs(order) <= max_order + ORDER_TOLERANCE)
    out.attrs = {**loads.attrs, "analysis": "mount load spectrum"}
    out = units.finish(out, units.scales_in(loads))
    unit = out.amplitude.attrs["units"]
    out["db"] = (("support", "frequency"), to_db(out.amplitude.values), {"units": "dB", "reference": f"1 {unit}"})
    return out
