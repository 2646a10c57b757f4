"""Measures of harmonic-balance orbits: max amplitudes, gap, normal force, contact share (docs/theory.md §8, §14).

The same definitions as the time response's (`rubdyn.post.metrics.window_metrics`),
taken from the Fourier coefficients of one orbit: `measures` for the
overall values, `station_measures` per contact station of a general system.
A branch carries them at every point (`rubdyn.hb.branch`).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from rubdyn import model
from rubdyn.hb.aft import gap_coefficients
from rubdyn.hb.basis import series_modulus2
from rubdyn.hb.stability import PeriodicOrbitProblem
from rubdyn.post import stations as _stations


@nb.njit(cache=True)
def max_modulus(cx, cy, n_grid):
    """``(max_theta |x + i y|, theta)`` of two real Fourier series: a grid, then Newton's method on ``d|r|^2/dtheta``."""
    best = -1.0
    th = 0.0
    for j in range(n_grid):
        t = 2.0 * math.pi * j / n_grid
        v = series_modulus2(cx, cy, t)[0]
        if v > best:
            best, th = v, t
    step = 2.0 * math.pi / n_grid
    lo, hi = th - step, th + step
    x = th
    for _ in range(30):
        v, d1, d2 = series_modulus2(cx, cy, x)
        if d2 >= 0.0:
            break
        xn = x - d1 / d2
        if not (lo < xn < hi):
            break
        if abs(xn - x) < 1e-15:
            x = xn
            break
        x = xn
    v = series_modulus2(cx, cy, x)[0]
    if v > best:
        best, th = v, x
    return math.sqrt(best), th % (2.0 * math.pi)


@nb.njit(cache=True)
def max_normal_force(Y, n, cs, sn, omega, par):
    """Largest `rubdyn.model.contact.normal_force` over the states ``Y[j]`` in contact (0 if none is)."""
    best = 0.0
    found = False
    for j in range(Y.shape[0]):
        if model.in_contact_cs(Y[j], n, cs[j], sn[j], omega, par):
            f = model.normal_force(Y[j], n, cs[j], sn[j], omega, par)
            if not found or f > best:
                best = f
                found = True
    return best


def _max_modulus(cx: np.ndarray, cy: np.ndarray | None, harmonics: int) -> tuple[float, float]:
    cx = np.ascontiguousarray(cx, dtype=float)
    cy = np.zeros_like(cx) if cy is None else np.ascontiguousarray(cy, dtype=float)
    return max_modulus(cx, cy, max(256, 16 * harmonics))


MEASURES = ("rotor_max", "stator_max", "wing_max", "gap_max", "normal_force_max", "contact_fraction")
#: what `station_measures` gives per contact station (and a general system's datasets carry on ``station``)
STATION_MEASURES = ("rotor_max", "stator_max", "gap_max", "normal_force_max", "contact_fraction", "contact_arcs")
STATION_MEASURE_NAMES = {
    "rotor_max": "max |rotor node| of the station",
    "stator_max": "max |static node| of the station",
    "gap_max": "max |d| (eq. 1) at the station",
    "normal_force_max": "largest radial normal force at the station",
    "contact_fraction": "share of the period in contact at the station",
    "contact_arcs": "contact arcs per period at the station (0 with permanent contact)",
}
GENERAL = _stations.GENERAL  # the formulation of an assembled system of any number of stations (docs/theory.md §14)


def measures(problem: PeriodicOrbitProblem, Q, omega: float | None = None) -> dict[str, float]:
    """Max amplitudes of rotor, stator, wing, max ``|d|``, normal force and the contact fraction of one orbit.

    Same definitions as the time response (`rubdyn.post.metrics.window_metrics`):
    absolute positions, ``|rotor_x + i rotor_y|`` etc.; the contact fraction is
    the share of the period in contact (from the located switches). The normal
    force is `rubdyn.model.contact.normal_force` on the AFT grid given ``omega``, else
    its elastic part ``k_c pen^e`` at the largest ``|d|``. A general system
    (several stations, docs/theory.md §14) gives, as its time response does
    (`rubdyn.post.stations`), ``rotor_max`` and ``stator_max`` of the rotor
    and static node of the station that rubs hardest (`hardest_station`), the
    largest ``|d|`` and normal force over the stations, no wing, and the
    share of the period in which any station is in contact;
    `station_measures` gives each station's.
    """
    if problem.system.formulation == GENERAL:
        return overall_measures(problem, Q, omega, station_measures(problem, Q, omega))
    Q = problem.shape(Q)
    H = problem.basis.harmonics
    c = problem.cfg.contact
    rotor = _max_modulus(Q[0], Q[1], H)[0]
    stator = _max_modulus(Q[2], Q[3], H)[0]
    wing = _max_modulus(Q[4], None, H)[0] if problem.n_dof > 4 else math.nan
    gx, gy = gap_coefficients(problem, Q)
    gap_max = _max_modulus(gx, gy, H)[0]
    arcs, _ = problem.arcs(Q, omega)
    contact = float(sum(e - a for a, e in arcs) / (2.0 * np.pi))
    force = c.stiffness_ratio * max(gap_max - c.clearance, 0.0) ** c.exponent
    if omega is not None:
        b = problem.basis
        force = max_normal_force(
            problem.states(Q, omega), problem.n_dof, b.cos1, b.sin1, float(omega), problem.system.par
        )
    return {
        "rotor_max": rotor,
        "stator_max": stator,
        "wing_max": wing,
        "gap_max": gap_max,
        "normal_force_max": float(force),
        "contact_fraction": contact,
    }


def station_measures(problem: PeriodicOrbitProblem, Q, omega: float | None = None) -> dict[str, np.ndarray]:
    """`STATION_MEASURES` of every contact station (arrays over the stations), as `measures` defines them.

    ``rotor_max``/``stator_max`` are the largest ``|x + i y|`` of the
    station's rotor and static node; ``contact_arcs`` the number of its
    contact arcs per period (0 with permanent contact).
    """
    Q = problem.shape(Q)
    H = problem.basis.harmonics
    b = problem.basis
    Y = problem.states(Q, omega) if omega is not None else None
    out = {
        key: np.zeros(problem.n_stations, dtype=np.int32 if key == "contact_arcs" else float)
        for key in STATION_MEASURES
    }
    for k, par in enumerate(problem.system.stations):
        rx, ry, sx, sy = model.station_dofs(par)
        out["rotor_max"][k] = _max_modulus(Q[rx], Q[ry], H)[0]
        out["stator_max"][k] = _max_modulus(Q[sx], Q[sy], H)[0]
        gx, gy = gap_coefficients(problem, Q, k)
        gap_max = _max_modulus(gx, gy, H)[0]
        out["gap_max"][k] = gap_max
        arcs, full = problem.arcs(Q, omega, k)
        out["contact_fraction"][k] = float(sum(e - a for a, e in arcs) / (2.0 * np.pi))
        out["contact_arcs"][k] = 0 if full else len(arcs)
        if Y is None:
            out["normal_force_max"][k] = model.static_normal_force(par, gap_max)
        else:
            out["normal_force_max"][k] = max_normal_force(Y, problem.n_dof, b.cos1, b.sin1, float(omega), par)
    return out


def hardest_station(per: dict[str, np.ndarray]) -> int:
    """The station that rubs hardest, from its `station_measures` (`rubdyn.post.stations.hardest_station`)."""
    return _stations.hardest_station(per["normal_force_max"], per["contact_fraction"])


def overall_measures(
    problem: PeriodicOrbitProblem, Q, omega: float | None, per: dict[str, np.ndarray]
) -> dict[str, float]:
    """`measures` of a general system from its `station_measures`."""
    arcs = [problem.arcs(Q, omega, k)[0] for k in range(problem.n_stations)]
    hardest = hardest_station(per)
    return {
        "rotor_max": float(per["rotor_max"][hardest]),
        "stator_max": float(per["stator_max"][hardest]),
        "wing_max": math.nan,
        "gap_max": float(per["gap_max"].max()),
        "normal_force_max": float(per["normal_force_max"].max()),
        "contact_fraction": union_share(arcs),
    }


def union_share(arc_lists) -> float:
    """Share of the period ``[0, 2 pi)`` covered by the union of arcs ``(start, end)`` (``end`` may pass ``2 pi``)."""
    two_pi = 2.0 * np.pi
    pieces = []
    for arcs in arc_lists:
        for a, e in arcs:
            if e - a >= two_pi:
                return 1.0
            a0 = a % two_pi
            e0 = a0 + (e - a)
            if e0 > two_pi:
                pieces.extend([(a0, two_pi), (0.0, e0 - two_pi)])
            else:
                pieces.append((a0, e0))
    total, reach = 0.0, -math.inf
    for a, e in sorted(pieces):
        if e <= reach:
            continue
        total += e - max(a, reach)
        reach = e
    return min(total / two_pi, 1.0)
