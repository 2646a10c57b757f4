"""The one-screen summaries of results as ``(quantity, value)`` rows, in each result's own units.

The command line prints them as tables (`rubdyn.cli`); Python users get the
same rows from ``ds.rubdyn.summary_rows()`` (`rubdyn.accessor`). Values carry
the units the result is written in (`rubdyn.config.units`): rpm, s, N, mm
for a physical config, none for a normalised one.
"""

from __future__ import annotations

import math

from rubdyn.config.units import DIMENSIONLESS, attribute_units, is_physical

Rows = list[tuple[str, str]]


def fmt(value, digits: int = 5) -> str:
    """A number for a summary; NaN or None as n/a."""
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}g}"


def with_units(ds, key: str, digits: int = 5) -> str:
    """A scalar attribute of a result with its units when it has some (``"677.81 rpm"``)."""
    value = float(ds.attrs[key])
    unit = attribute_units(ds, key)
    text = fmt(value, digits)
    return f"{text} {unit}" if unit and unit != DIMENSIONLESS and value == value else text


def variable_units(ds, name: str) -> str:
    """`` mm``, `` N``, `` rpm``: the units of a variable of a physical result, for a summary; nothing if normalised."""
    unit = ds[name].attrs.get("units", "")
    return f" {unit}" if is_physical(ds) and unit and unit != DIMENSIONLESS else ""


def station_line(ds, k: int, *, extra: tuple[int, ...] = ()) -> str:
    """The numbers of station ``k`` of a general system's time response: gap, contact, normal force, rub torque.

    ``extra`` indexes the dimensions before ``station`` (a sweep's direction and speed).
    """
    at = (*extra, k)
    return (
        f"max |d| {fmt(float(ds.station_gap_max.values[at]))}{variable_units(ds, 'station_gap_max')}, "
        f"contact {fmt(float(ds.station_contact_fraction.values[at]))}, "
        f"max normal force {fmt(float(ds.station_normal_force_max.values[at]))}"
        f"{variable_units(ds, 'station_normal_force_max')}, "
        f"max rub torque {fmt(float(ds.station_rub_torque_max.values[at]))}"
        f"{variable_units(ds, 'station_rub_torque_max')}"
    )


def rest_line(ds) -> str:
    """Every station of a general system at the static equilibrium: its largest gap over a turn against the clearance."""
    parts = []
    for k, station in enumerate(ds.station.values):
        touches = " (touches at rest)" if bool(ds.touches_at_rest.values[k]) else ""
        parts.append(
            f"{station} |d| {fmt(float(ds.rest_gap_max.values[k]))} of h {fmt(float(ds.clearance.values[k]))}{touches}"
        )
    return "; ".join(parts)


def station_verdict(ds) -> str:
    """Which station of a general system's time response rubs hardest (largest max normal force), or none."""
    name = str(ds.attrs.get("hardest_station", ""))
    if not name:
        return "none (no steady window)"
    force = float(ds.station_normal_force_max.sel(station=name))
    if not force > 0.0:
        return f"none (no station touches; the rotor summary is of {name}, the first)"
    unit = variable_units(ds, "station_normal_force_max")
    return f"{name} (max normal force {fmt(force)}{unit}; the regime and whirl are its rotor's)"


def time_response_title(ds) -> str:
    speed = with_units(ds, "speed", 6)
    at = speed if is_physical(ds) else f"Omega/omega_r = {speed}"
    return f"rubdyn simulate: {ds.attrs['formulation']} at {at}"


def time_response_rows(ds, cfg) -> Rows:
    """The summary of a time response (`rubdyn.simulate`)."""
    a = ds.attrs
    physical = is_physical(ds)
    rows: Rows = []
    general = "station" in ds.dims
    if general:
        unit = variable_units(ds, "node_max")
        for node, value in zip(ds.node.values, ds.node_max.values):
            rows.append((f"max |{node}|", f"{fmt(float(value))}{unit}"))
        rows.append(("at rest (static loads)", rest_line(ds)))
        rows.append(("hardest-rubbing station", station_verdict(ds)))
        rows += [(f"station {station}", station_line(ds, k)) for k, station in enumerate(ds.station.values)]
    else:
        rows += [(f"max |{part}|", with_units(ds, f"{part}_max")) for part in ("rotor", "stator", "wing")]
        mm = attribute_units(ds, "rotor_max") if physical else None
        rows.append(("clearance h", fmt(cfg.contact.clearance) + (f" {mm}" if mm else "")))
    rows.append(("contact fraction" + (" (any station)" if general else ""), with_units(ds, "contact_fraction")))
    rows.append(("max normal force" + (" (all stations)" if general else ""), with_units(ds, "normal_force_max")))
    rows.append(("status", a["status"]))
    rows.append(("regime", a["regime"]))
    if math.isfinite(a["lyapunov"]):
        rate = (attribute_units(ds, "lyapunov") if physical else None) or "omega_r"
        exponent = f"{a['lyapunov']:+.3g} +- {a['lyapunov_spread']:.2g} {rate} (over {a['lyapunov_periods']} periods)"
        rows.append(("Lyapunov exponent", exponent))
    else:
        why = "not computed (periodic)" if a["steady_converged"] or a["status"] != "ok" else "not computed"
        rows.append(("Lyapunov exponent", why))
    rows += [("model option", option) for option in cfg.options()]
    if a["status"] == "ok":
        if a["steady_converged"]:
            steady = f"periodic, {a['steady_period_multiple']} x T (residual {a['steady_residual']:.1e})"
        else:
            steady = f"NOT converged to a periodic orbit of <= 6 T (residual {a['steady_residual']:.1e})"
        rows.append(("steady state", steady))
    rows.append(("transient", f"{a['transient_periods_used']} periods"))
    rows.append(("steps", f"{a['n_steps']} (+{a['n_rejected']} rejected)"))
    rows.append(("contact switches", str(a["n_events"])))
    rows.append(("f evaluations", str(a["n_rhs"])))
    rows += timing_rows(ds)
    return rows


def timing_rows(ds) -> Rows:
    """The computation's time and, when the command measured them, its total and its compile time apart."""
    a = ds.attrs
    if "command_wall_time_s" not in a:
        return [("wall time", f"{a['wall_time_s']:.3f} s (compiling any kernel on the way included)")]
    return [
        ("command wall time", f"{a['command_wall_time_s']:.3f} s"),
        ("compiling kernels", f"{a['compile_time_s']:.3f} s (0 when every kernel is in the cache)"),
        ("computation", f"{a['computation_time_s']:.3f} s"),
    ]


def event_rows(ds, product_rows: Rows | None = None) -> Rows:
    """The summary of a blade-release event (`rubdyn.event`); ``product_rows`` from `rubdyn.analysis.event.event_products`."""
    a = ds.attrs
    rows: Rows = [("status", a["status"]), ("started from", a["start_from"]), ("verdict", a["verdict"])]
    for key in ("final_speed", "settled_speed", "balance_speed", "rub_energy"):
        rows.append((key.replace("_", " "), with_units(ds, key)))
    for key in ("time_no_contact", "time_partial_rub", "time_full_annular_rub"):
        rows.append((key.replace("_", " "), with_units(ds, key, 4)))
    rows += list(product_rows or [])
    rows.append(("steps", f"{a['n_steps']} (+{a['n_rejected']} rejected), {a['n_events']} contact switches"))
    rows += timing_rows(ds)
    return rows


def summary_rows(ds, cfg) -> Rows:
    """The summary of any result: a time response's or an event's rows, else its analysis, status and timing."""
    analysis = ds.attrs.get("analysis", "")
    if analysis == "time response":
        return time_response_rows(ds, cfg)
    if analysis == "event":
        from rubdyn.analysis.event import event_products

        return event_rows(ds, event_products(cfg, ds)[1])
    rows: Rows = [("analysis", analysis or "unknown"), ("formulation", str(ds.attrs.get("formulation", "")))]
    if "status" in ds.attrs:
        rows.append(("status", str(ds.attrs["status"])))
    if "wall_time_s" in ds.attrs and "wall_time_s" not in ds.variables:
        rows += timing_rows(ds)
    return rows
