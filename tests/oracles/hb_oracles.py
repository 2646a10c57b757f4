"""Closed forms for the harmonic-balance tests, written from docs/theory.md §2.

Complex coordinates, normalised units (m_r = k_r = omega_r = 1). Nothing here
uses rubdyn's matrices or solvers: these are the oracles.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy.optimize import fsolve


def stator_damping(zeta=0.05, gk=2.0, gm=0.5, convention="paper"):
    return 2.0 * zeta * math.sqrt(gk) if convention == "paper" else 2.0 * zeta * math.sqrt(gk * gm)


def jeffcott(speed, zeta=0.05, eps_m=1j):
    """R with r_r = R e^{i Omega t}: r'' + 2 zeta r' + r = Omega^2 eps_m e^{i Omega t}."""
    return speed**2 * eps_m / (1.0 - speed**2 + 2j * zeta * speed)


def real_coefficients(X):
    """Complex amplitude X of q = Re(X e^{i theta}) as (cos, sin) coefficients: Re X, -Im X."""
    return X.real, -X.imag


def coupled_matrices(zr=0.05, gm=0.5, gk=2.0, cs=0.1 * math.sqrt(2.0), gw=3.0, kw=1.6, cw=0.0):
    """M, C, K of the coupled equations (dof x_r, y_r, x_s, y_s, w), by hand from docs/theory.md §2.3.

    m_r r_r'' + c_r (r_r' - i w') + k_r (r_r - i w) = ..., the same for the stator,
    m_w w'' + c_w w' + k_w w = Im[c_r (r_r' - i w') + k_r (r_r - i w) + c_s (...) + k_s (...)].
    """
    cr = 2.0 * zr
    M = np.diag([1.0, 1.0, gm, gm, gw])
    C = np.zeros((5, 5))
    K = np.zeros((5, 5))
    for i, c, k in ((0, cr, 1.0), (2, cs, gk)):
        C[i, i] += c
        K[i, i] += k
        C[i + 1, i + 1] += c
        C[i + 1, 4] -= c
        K[i + 1, i + 1] += k
        K[i + 1, 4] -= k
        C[4, i + 1] -= c
        C[4, 4] += c
        K[4, i + 1] -= k
        K[4, 4] += k
    C[4, 4] += cw
    K[4, 4] += kw
    return M, C, K


def linear_amplitudes(formulation, speed, *, zr=0.05, gm=0.5, gk=2.0, cs=None, gw=3.0, kw=1.6, cw=0.0, eps_m=1j):
    """Complex amplitudes X (q = Re(X e^{i Omega t})) of the no-contact response, per formulation."""
    cs = stator_damping() if cs is None else cs
    if formulation == "rotor-stator":
        R = jeffcott(speed, zr, eps_m)
        return np.array([R, -1j * R, 0.0, 0.0])
    if formulation == "paper":
        # relative to the wing: Jeffcott rotor, stator at rest; wing: gw w'' + cw w' + kw w = Im(Omega^2 eps_m e^{i Omega t})
        R = jeffcott(speed, zr, eps_m)
        W = -1j * speed**2 * eps_m / (kw - gw * speed**2 + 1j * cw * speed)
        return np.array([R, -1j * R + W, 0.0, W, W])
    M, C, K = coupled_matrices(zr, gm, gk, cs, gw, kw, cw)
    force = np.zeros(5, dtype=complex)
    force[0] = speed**2 * eps_m
    force[1] = -1j * speed**2 * eps_m
    return np.linalg.solve(K - speed**2 * M + 1j * speed * C, force)


def linear_matrices(formulation, *, zr=0.05, gm=0.5, gk=2.0, cs=None, gw=3.0, kw=1.6, cw=0.0):
    """M, C, K without contact, by hand (rotor-stator: two Jeffcott oscillators; paper: in u = y - w)."""
    cs = stator_damping() if cs is None else cs
    if formulation == "rotor-stator":
        return np.diag([1.0, 1.0, gm, gm]), np.diag([2 * zr, 2 * zr, cs, cs]), np.diag([1.0, 1.0, gk, gk])
    if formulation == "coupled":
        return coupled_matrices(zr, gm, gk, cs, gw, kw, cw)
    # paper, in the coordinates (x_r, u_r, x_s, u_s, w) with u = y - w: decoupled
    return (
        np.diag([1.0, 1.0, gm, gm, gw]),
        np.diag([2 * zr, 2 * zr, cs, cs, cw]),
        np.diag([1.0, 1.0, gk, gk, kw]),
    )


def free_multipliers(formulation, speed, **kw):
    """Floquet multipliers exp(lambda T) of the linear system, sorted by modulus (largest first)."""
    M, C, K = linear_matrices(formulation, **kw)
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    mult = np.exp(np.linalg.eigvals(A) * 2 * math.pi / speed)
    return mult[np.argsort(-np.abs(mult), kind="stable")]


# ----------------------------------------------------------------------------
# synchronous full annular rub, rotor-stator with eps_s = eps_r = 0
# ----------------------------------------------------------------------------


def annular_rub(
    speed, guess, *, zr=0.05, gm=0.5, gk=2.0, zs=0.05, h=2.0, gc=20.0, mu=0.1, eps_m=1j, residual_tol=1e-11
):
    """Circular synchronous orbits r = R e^{i Omega t} in permanent contact: two complex algebraic equations.

    Asserts that the root found leaves a residual below ``residual_tol``.
    """
    cs = 2.0 * zs * math.sqrt(gk)
    a_r = 1.0 - speed**2 + 2j * zr * speed
    a_s = gk - gm * speed**2 + 1j * speed * cs

    def residual(v):
        Rr, Rs = v[0] + 1j * v[1], v[2] + 1j * v[3]
        D = Rr - Rs
        fc = (1.0 + 1j * mu) * gc * (1.0 - h / abs(D)) * D
        e1 = a_r * Rr + fc - speed**2 * eps_m
        e2 = a_s * Rs - fc
        return [e1.real, e1.imag, e2.real, e2.imag]

    with warnings.catch_warnings():  # fsolve complains when xtol is below what it can reach
        warnings.simplefilter("ignore", RuntimeWarning)
        v = fsolve(residual, [guess[0].real, guess[0].imag, guess[1].real, guess[1].imag], xtol=1e-14)
    assert np.max(np.abs(residual(v))) < residual_tol
    return v[0] + 1j * v[1], v[2] + 1j * v[3]


def rotating_frame_multipliers(speed, Rr, Rs, *, zr=0.05, gm=0.5, gk=2.0, zs=0.05, h=2.0, gc=20.0, mu=0.1):
    """Floquet multipliers of the annular-rub orbit from its linearisation in the rotating frame.

    With r = z e^{i Omega t} the system is autonomous and the orbit a fixed point;
    the multipliers of the periodic orbit are exp(lambda T) of that fixed point's
    eigenvalues (the change of frame is T-periodic). Jacobian by central differences
    of the rotating-frame equations written here (fourth order).
    """
    cs = 2.0 * zs * math.sqrt(gk)
    w = speed

    def f(y):
        zr_, zs_ = y[0] + 1j * y[1], y[2] + 1j * y[3]
        vr, vs = y[4] + 1j * y[5], y[6] + 1j * y[7]
        D = zr_ - zs_
        fc = (1.0 + 1j * mu) * gc * (1.0 - h / abs(D)) * D
        ar = -2j * w * vr + w * w * zr_ - 2 * zr * (vr + 1j * w * zr_) - zr_ - fc + w * w * 1j
        as_ = (-gm * (2j * w * vs - w * w * zs_) - cs * (vs + 1j * w * zs_) - gk * zs_ + fc) / gm
        return np.array([vr.real, vr.imag, vs.real, vs.imag, ar.real, ar.imag, as_.real, as_.imag])

    y0 = np.array([Rr.real, Rr.imag, Rs.real, Rs.imag, 0, 0, 0, 0], dtype=float)
    assert np.abs(f(y0)).max() < 1e-9
    J = np.zeros((8, 8))
    for j in range(8):  # fourth-order central differences
        e = np.zeros(8)
        e[j] = 1e-3
        J[:, j] = (8 * (f(y0 + e) - f(y0 - e)) - (f(y0 + 2 * e) - f(y0 - 2 * e))) / 12e-3
    mult = np.exp(np.linalg.eigvals(J) * 2 * math.pi / w)
    return mult[np.argsort(-np.abs(mult), kind="stable")]


def match_sets(a, b):
    """Largest distance from a member of ``a`` to the nearest member of ``b`` (and back), relative to 1."""
    a, b = np.asarray(a), np.asarray(b)
    d1 = max(np.min(np.abs(b - x)) for x in a)
    d2 = max(np.min(np.abs(a - x)) for x in b)
    return max(d1, d2)
