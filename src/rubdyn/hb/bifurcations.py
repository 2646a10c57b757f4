"""Folds and bifurcations along a branch: located from the speed tangent and the Floquet multipliers (docs/theory.md §9-§10).

A fold is a sign change of the speed component of the unit tangent, placed
where the cubic Hermite interpolant of the speed between the two points is
stationary; a multiplier crossing the unit circle between two points
(`rubdyn.hb.stability.crossings`) is a fold (``+1`` within one step of a
fold of the tangent), a branch point (``+1`` elsewhere), a period doubling
(``-1``) or a Neimark-Sacker point (a complex pair).
"""

from __future__ import annotations

import math

import numpy as np

from rubdyn.hb import stability as _stab

BIFURCATION_KINDS = (_stab.FOLD, _stab.BRANCH_POINT, _stab.PERIOD_DOUBLING, _stab.NEIMARK_SACKER)


def _hermite_fold(w0: float, w1: float, dw0: float, dw1: float, length: float) -> float:
    """Fraction ``u`` in ``[0, 1]`` where the cubic Hermite ``Omega(u)`` between two points is stationary."""
    m0, m1 = dw0 * length, dw1 * length
    # Omega(u) = a u^3 + b u^2 + m0 u + w0
    a = 2 * w0 + m0 - 2 * w1 + m1
    b = -3 * w0 - 2 * m0 + 3 * w1 - m1
    roots = np.roots([3 * a, 2 * b, m0]) if abs(a) + abs(b) > 0 else np.array([])
    roots = [r.real for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12 and 0.0 <= r.real <= 1.0]
    if roots:
        return float(min(roots, key=lambda r: abs(r - 0.5)))
    return float(np.clip(m0 / (m0 - m1), 0.0, 1.0)) if m0 != m1 else 0.5


def _hermite_value(w0: float, w1: float, dw0: float, dw1: float, length: float, u: float) -> float:
    m0, m1 = dw0 * length, dw1 * length
    h00 = 2 * u**3 - 3 * u**2 + 1
    h10 = u**3 - 2 * u**2 + u
    h01 = -2 * u**3 + 3 * u**2
    h11 = u**3 - u**2
    return h00 * w0 + h10 * m0 + h01 * w1 + h11 * m1


def _folds(br) -> int:
    """Sign changes of the speed component of the tangent along a `rubdyn.hb.continuation.Branch` so far (folds, for progress)."""
    signs = np.sign([t[-1] for t in br.tangents])
    signs = signs[signs != 0]
    return int(np.count_nonzero(signs[1:] != signs[:-1]))


def _bifurcations(speeds, arc, tan_w, mult, meas, multipliers: bool, contact) -> list[dict]:
    """Folds from the speed-tangent sign, and the multiplier crossings, merged and located.

    A multiplier crossing ``+1`` within one step of a fold of the tangent is
    that fold; elsewhere it is a branch point. ``grazing`` marks events across
    which the contact arcs change (discontinuity-induced rather than smooth):
    ``contact[i]`` is point ``i``'s number of contact arcs and permanent-contact
    flag (of every station). Without ``multipliers`` (no stability method) the folds alone.
    """
    events: list[dict] = []
    n = speeds.size

    def event(i: int, u: float, speed: float, kind: str, mu: complex) -> dict:
        vals = {k: float((1 - u) * meas[k][i] + u * meas[k][i + 1]) for k in ("rotor_max", "stator_max", "wing_max")}
        freq = abs(math.atan2(mu.imag, mu.real)) * speed / (2 * math.pi)
        grazing = bool(np.any(contact[i] != contact[i + 1]))
        return {
            "type": kind,
            "speed": float(speed),
            "arc_length": float((1 - u) * arc[i] + u * arc[i + 1]),
            "multiplier": mu,
            "frequency": freq,
            "grazing": grazing,
            "after": i,
            **vals,
        }

    folds: dict[int, dict] = {}
    for i in range(n - 1):
        if tan_w[i] * tan_w[i + 1] < 0.0:
            length = arc[i + 1] - arc[i]
            u = _hermite_fold(speeds[i], speeds[i + 1], tan_w[i], tan_w[i + 1], length)
            w = _hermite_value(speeds[i], speeds[i + 1], tan_w[i], tan_w[i + 1], length, u)
            folds[i] = event(i, u, w, _stab.FOLD, complex(1.0, 0.0))
    events.extend(folds.values())
    if multipliers:
        for i in range(n - 1):
            if not (np.all(np.isfinite(mult[i])) and np.all(np.isfinite(mult[i + 1]))):
                continue
            for c in _stab.crossings(mult[i], mult[i + 1]):
                kind = c.kind
                if kind == _stab.FOLD:
                    near = [j for j in (i, i - 1, i + 1) if j in folds]
                    if near:
                        folds[near[0]]["multiplier"] = c.multiplier
                        continue
                    kind = _stab.BRANCH_POINT
                w = (1 - c.fraction) * speeds[i] + c.fraction * speeds[i + 1]
                events.append(event(i, c.fraction, w, kind, c.multiplier))
    events.sort(key=lambda e: e["arc_length"])
    return events
