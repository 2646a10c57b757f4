"""Summary of one recorded steady window: amplitudes, contact, whirl, spectrum lines, regime.

Used by `rubdyn.simulate` (attributes) and `rubdyn.sweep` (one value per
speed), so both report the same quantities computed the same way.
"""

from __future__ import annotations

import math

import numpy as np

from rubdyn import model
from rubdyn.config.schema import Config
from rubdyn.model.parameters import P_ERX, P_ERY  # noqa: F401  (imported from here by former users)
from rubdyn.model.system import System, build, contact_record
from rubdyn.post import stations as st
from rubdyn.post.regimes import classify
from rubdyn.post.spectrum import full_spectrum_lines

N_LINES = 3


#: the quantity (`rubdyn.config.units.QUANTITIES`) of each window number that has one
METRIC_QUANTITIES = {
    "contact_fraction": "dimensionless",
    "forward_fraction": "dimensionless",
    "section_spread": "dimensionless",
    "spectral_spread": "dimensionless",
    "zero_one": "dimensionless",
    "normal_force_max": "force",
    "station_normal_force_max": "force",
    "station_rub_torque_max": "torque",
    "station_contact_fraction": "dimensionless",
    "whirl_speed": "angular_frequency",
    "lyapunov": "rate",
    "lyapunov_spread": "rate",
}


def metric_quantity(key: str) -> str | None:
    """The quantity of the window number ``key`` (lengths for amplitudes), or ``None`` (a label or a count)."""
    if key in METRIC_QUANTITIES:
        return METRIC_QUANTITIES[key]
    if key.startswith("line") and key.endswith("_frequency"):
        return "frequency"
    if key.endswith(("_max", "_rms", "_amplitude")):
        return "length"
    return None


def window_metrics(
    cfg: Config,
    speed: float,
    t0: float,
    record: np.ndarray,
    status: str,
    converged: bool,
    contact: dict[str, np.ndarray] | None = None,
    system: System | None = None,
    lyapunov: tuple[float, float, np.ndarray | None] | None = None,
) -> dict[str, float | str | np.ndarray]:
    """Scalars of a window ``record`` (rows: states at ``t0 + k T/S``); NaN when empty.

    Amplitudes are ``max`` and ``rms`` of ``|r_r|``, ``|r_s|``, ``|w|`` and of
    the motion relative to the wing ``|r - i w|`` (equal to the absolute one
    without a wing). ``whirl_speed`` is the mean angular velocity of the rotor
    about its mean position, ``mean(Im(conj(z) z'))/mean(|z|^2)`` (forward > 0);
    ``forward_fraction`` the share of the rotor's spectral energy (without the
    mean) at positive frequencies. ``line_k_frequency`` / ``line_k_amplitude``
    are the strongest lines of the rotor's full spectrum (signed ``omega/omega_r``). The regime
    (`rubdyn.post.regimes.classify`) is judged on the rotor motion relative to the wing.
    ``contact`` is `rubdyn.model.system.contact_record` of the window, if already computed;
    ``system`` the built model of ``cfg``, if at hand. ``lyapunov`` is the
    largest Lyapunov exponent of the window, its uncertainty and the
    stroboscopic section it was averaged over (`rubdyn.timeint.lyapunov.Exponent`),
    if computed; ``lyapunov``, ``lyapunov_spread`` and the 0-1 test's
    ``zero_one`` are NaN otherwise.
    """
    n_state = record.shape[1]
    n = n_state // 2
    spp = cfg.solver.samples_per_period
    out: dict[str, float | str | np.ndarray] = {}
    keys = [
        "rotor_max",
        "rotor_rms",
        "stator_max",
        "stator_rms",
        "wing_max",
        "wing_rms",
        "rotor_rel_max",
        "rotor_rel_rms",
        "stator_rel_max",
        "stator_rel_rms",
        "contact_fraction",
        "normal_force_max",
        "whirl_speed",
        "forward_fraction",
        "section_spread",
        "spectral_spread",
        "lyapunov",
        "lyapunov_spread",
        "zero_one",
    ]
    keys += [f"line{k + 1}_{what}" for k in range(N_LINES) for what in ("frequency", "amplitude")]
    system = system if system is not None else build(cfg)
    general = st.is_general(system)
    if status != "ok" or record.shape[0] == 0:
        out.update({k: math.nan for k in keys})
        if general:
            out.update(st.empty_metrics(system))
            out["hardest_station"] = ""
        out["regime"] = classify(status, False, math.nan).regime
        return out
    time = t0 + np.arange(record.shape[0]) * (2.0 * math.pi / speed) / spp
    if contact is None:
        contact = contact_record(system, speed, time, record)
    rx, ry, sx, sy = 0, 1, 2, 3
    if general:
        per_station = st.station_metrics(system, contact)
        hardest = st.hardest_station(per_station["station_normal_force_max"], per_station["station_contact_fraction"])
        rx, ry, sx, sy = st.station_dofs(system, hardest)
        out.update(per_station)
        out.update(st.node_amplitudes(system, record))
        out["hardest_station"] = system.station_names[hardest]
    rr = record[:, rx] + 1j * record[:, ry]
    rs = record[:, sx] + 1j * record[:, sy]
    vr = record[:, n + rx] + 1j * record[:, n + ry]
    w = record[:, 4] if n > 4 and not general else np.zeros(record.shape[0])

    def amp(z: np.ndarray, name: str) -> None:
        a = np.abs(z)
        out[f"{name}_max"] = float(a.max())
        out[f"{name}_rms"] = float(np.sqrt(np.mean(a * a)))

    amp(rr, "rotor")
    amp(rs, "stator")
    amp(w, "wing")
    if n <= 4 or general:
        out["wing_max"] = out["wing_rms"] = math.nan
    amp(rr - 1j * w, "rotor_rel")
    amp(rs - 1j * w, "stator_rel")
    out["contact_fraction"] = float(contact["contact"].reshape(record.shape[0], -1).any(axis=1).mean())
    out["normal_force_max"] = float(contact["normal_force"].max())
    z = rr - rr.mean()
    zz = float(np.mean(np.abs(z) ** 2))
    out["whirl_speed"] = float(np.mean((np.conj(z) * vr).imag) / zz) if zz > 0 else 0.0
    order, coeff = full_spectrum_lines(rr, spp)
    power = np.abs(coeff) ** 2
    power[order == 0] = 0.0
    total = power.sum()
    out["forward_fraction"] = float(power[order > 0].sum() / total) if total > 0 else math.nan
    strongest = np.argsort(power)[::-1][:N_LINES]
    for k, idx in enumerate(strongest):
        out[f"line{k + 1}_frequency"] = float(order[idx] * speed)
        out[f"line{k + 1}_amplitude"] = float(np.abs(coeff[idx]))
    strobe = record[::spp]
    lam, lam_spread, section = lyapunov if lyapunov is not None else (math.nan, math.nan, None)
    if section is not None and section.shape[0]:
        wing = section[:, 4] if n > 4 and not general else 0.0
        section = np.column_stack([section[:, rx], section[:, ry] - wing])  # rotor relative to the wing
    if general:
        # the regime of the hardest-rubbing station; an unbalance or a turning offset at any station forces
        touching = float(out["station_contact_fraction"][hardest])
        forced = bool(np.any(system.frc)) or bool(np.any(model.rotor_offsets(system.stations)))
    else:
        touching = out["contact_fraction"]
        forced = bool(np.any(system.frc)) or cfg.rotor.eps_r != 0  # an unbalance, or an offset that turns
    verdict = classify(status, converged, touching, strobe, rr - 1j * w, lam, lam_spread, section, forced=forced)
    out["regime"] = verdict.regime
    out["section_spread"] = verdict.section_spread
    out["spectral_spread"] = verdict.spectral_spread
    out["lyapunov"] = lam
    out["lyapunov_spread"] = lam_spread
    out["zero_one"] = verdict.zero_one
    return out
