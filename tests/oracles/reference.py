"""Plain-numpy reference right-hand side, for tests and benchmarks only.

Written straight from the complex equations of docs/theory.md §2 and §4 (eq. 1-3,
6-7, the `paper` eq. 8-13 made well-posed and the `coupled` system), without
the matrices of `rubdyn.model.system`, so that comparing the two checks the model.
It uses the same state layout: ``[x_r, y_r, x_s, y_s, (w), velocities]``.
Nothing in the package's solvers calls it.
"""

from __future__ import annotations

import cmath
import math

import numpy as np

from rubdyn.config.schema import Config


def reference_contact(cfg: Config):
    """``f_c(phi, Omega, r_r, r_s, v_r, v_s)``: the contact force of eq. 1-3 and its options, complex.

    Zero out of contact (``|d| <= h``, or a normal force that would pull under
    ``no-pull``); acts with ``-`` on the rotor and ``+`` on the stator.
    """
    eps_r, eps_s = cfg.rotor.eps_r, cfg.stator.eps_s
    c = cfg.contact
    h, gc, cc, mu, e = c.clearance, c.stiffness_ratio, c.damping, c.friction, c.exponent
    literal = e == 1.0 and (cc == 0.0 or c.damping_law == "paper")
    paper_case = e == 1.0 and cc == 0.0 and c.friction_law == "paper"

    def contact(phi, omega, rr, rs, vr, vs):
        rot = cmath.exp(1j * phi)
        d = rr + eps_r * rot - rs - eps_s
        dd = vr + 1j * omega * eps_r * rot - vs
        ad = abs(d)
        if ad <= h:
            return 0.0
        u = d / ad
        pen = ad - h
        if paper_case:
            return (1 + 1j * mu) * gc * pen * u  # eq. 2-3 without contact damping
        pen_rate = (u.conjugate() * dd).real
        if literal:
            # eq. 2: f_n = k_c delta + c_c delta', delta = pen u, u' = (d' - pen' u)/|d|
            fn = gc * pen * u + cc * (pen_rate * u + pen * (dd - pen_rate * u) / ad)
        else:
            fr = gc * pen**e + cc * pen_rate
            if fr <= 0.0:
                return 0.0
            fn = fr * u
        if c.friction_law == "sliding":
            slip = c.radius * omega + (u.conjugate() * dd).imag
            return (1 + 1j * mu * slip / math.hypot(slip, c.slip_regularisation)) * fn
        return (1 + 1j * mu) * fn

    return contact


def reference_rhs(cfg: Config, omega):
    """``f(t, q)`` for `scipy.integrate.solve_ivp`, one formulation of docs/theory.md §2.

    ``omega`` is the constant speed, or a callable ``t -> (phi, Omega, Omega')``
    for a speed ramp; the unbalance load is then ``eps_m (Omega^2 - i Omega') e^{i phi}``,
    minus the second derivative of the unbalance's position ``eps_m e^{i phi}``.
    """
    zr = cfg.rotor.zeta
    eps_m = cfg.rotor.eps_m
    gm, gk = cfg.stator.mass_ratio, cfg.stator.stiffness_ratio
    if cfg.stator.damping_convention == "paper":
        c_s = 2.0 * cfg.stator.zeta * math.sqrt(gk)
    else:
        c_s = 2.0 * cfg.stator.zeta * math.sqrt(gk * gm)
    gw, kw = cfg.wing.mass_ratio, cfg.wing.stiffness_ratio
    c_w = 2.0 * cfg.wing.zeta * math.sqrt(kw * gw)
    form = cfg.formulation
    contact = reference_contact(cfg)
    profile = omega if callable(omega) else (lambda t: (omega * t, omega, 0.0))
    (kxr, kyr), (cxr, cyr) = cfg.rotor.stiffness_xy, cfg.rotor.damping_xy
    (kxs, kys), (cxs, cys) = cfg.stator.stiffness_xy, cfg.stator.damping_xy

    isotropic = (kxr, kyr, cxr, cyr, kxs, kys, cxs, cys) == (1.0,) * 8

    def support(k, kx, ky, c, cx, cy, u, du):
        """Support reaction on a part whose support deflection is ``u`` (rate ``du``): per axis."""
        if isotropic:
            return k * u + c * du
        return k * (kx * u.real + 1j * ky * u.imag) + c * (cx * du.real + 1j * cy * du.imag)

    def f(t, q):
        if form == "rotor-stator":
            rr, rs = q[0] + 1j * q[1], q[2] + 1j * q[3]
            vr, vs = q[4] + 1j * q[5], q[6] + 1j * q[7]
            phi, spd, dspd = profile(t)
            fc = contact(phi, spd, rr, rs, vr, vs)
            unb = eps_m * (spd * spd - 1j * dspd) * cmath.exp(1j * phi)
            ar = -support(1.0, kxr, kyr, 2 * zr, cxr, cyr, rr, vr) - fc + unb
            as_ = (-support(gk, kxs, kys, c_s, cxs, cys, rs, vs) + fc) / gm
            return np.array([q[4], q[5], q[6], q[7], ar.real, ar.imag, as_.real, as_.imag])
        rr, rs, w = q[0] + 1j * q[1], q[2] + 1j * q[3], q[4]
        vr, vs, vw = q[5] + 1j * q[6], q[7] + 1j * q[8], q[9]
        phi, spd, dspd = profile(t)
        fc = contact(phi, spd, rr, rs, vr, vs)
        unb = eps_m * (spd * spd - 1j * dspd) * cmath.exp(1j * phi)
        if form == "paper":
            # u = r - i w obeys eq. 6-7; the wing is driven by Im(unbalance) alone
            aw = (unb.imag - c_w * vw - kw * w) / gw
            ur, us = rr - 1j * w, rs - 1j * w
            vur, vus = vr - 1j * vw, vs - 1j * vw
            aur = -support(1.0, kxr, kyr, 2 * zr, cxr, cyr, ur, vur) - fc + unb
            aus = (-support(gk, kxs, kys, c_s, cxs, cys, us, vus) + fc) / gm
            ar, as_ = aur + 1j * aw, aus + 1j * aw
        else:
            sup_r = support(1.0, kxr, kyr, 2 * zr, cxr, cyr, rr - 1j * w, vr - 1j * vw)
            sup_s = support(gk, kxs, kys, c_s, cxs, cys, rs - 1j * w, vs - 1j * vw)
            ar = -sup_r - fc + unb
            as_ = (-sup_s + fc) / gm
            aw = ((sup_r + sup_s).imag - c_w * vw - kw * w) / gw
        return np.array([q[5], q[6], q[7], q[8], q[9], ar.real, ar.imag, as_.real, as_.imag, aw])

    return f


def reference_linear_profile(w0: float, w1: float, rate: float):
    """``t -> (phi, Omega, Omega')`` of a linear ramp from ``w0`` to ``w1`` at ``|Omega'| = rate``, then constant.

    Written from the definition, independently of `rubdyn.model.system.shaft_motion`, for
    `reference_rhs` in tests and benchmarks.
    """
    a = math.copysign(rate, w1 - w0)
    t1 = abs(w1 - w0) / rate

    def profile(t):
        if t < t1:
            return w0 * t + 0.5 * a * t * t, w0 + a * t, a
        return w0 * t1 + 0.5 * a * t1 * t1 + w1 * (t - t1), w1, 0.0

    return profile
