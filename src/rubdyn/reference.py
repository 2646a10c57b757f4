"""Plain-numpy reference right-hand side, for tests and benchmarks only.

Written straight from the complex equations of DESIGN.md section 1 (eq. 1-3,
6-7, the `paper` eq. 8-13 made well-posed and the `coupled` system), without
the matrices of `rubdyn.model`, so that comparing the two checks the model.
It uses the same state layout: ``[x_r, y_r, x_s, y_s, (w), velocities]``.
Nothing in the package's solvers calls it.
"""

from __future__ import annotations

import math

import numpy as np

from .params import Config


def reference_rhs(cfg: Config, omega: float):
    """``f(t, q)`` for `scipy.integrate.solve_ivp`, one formulation of DESIGN.md."""
    zr = cfg.rotor.zeta
    eps_m, eps_r, eps_s = cfg.rotor.eps_m, cfg.rotor.eps_r, cfg.stator.eps_s
    gm, gk = cfg.stator.mass_ratio, cfg.stator.stiffness_ratio
    if cfg.stator.damping_convention == "paper":
        c_s = 2.0 * cfg.stator.zeta * math.sqrt(gk)
    else:
        c_s = 2.0 * cfg.stator.zeta * math.sqrt(gk * gm)
    h, gc, cc, mu = (cfg.contact.clearance, cfg.contact.stiffness_ratio, cfg.contact.damping, cfg.contact.friction)
    gw, kw = cfg.wing.mass_ratio, cfg.wing.stiffness_ratio
    c_w = 2.0 * cfg.wing.zeta * math.sqrt(kw * gw)
    form = cfg.formulation

    def contact(t, rr, rs, vr, vs):
        rot = np.exp(1j * omega * t)
        d = rr + eps_r * rot - rs - eps_s
        ad = abs(d)
        if ad <= h:
            return 0.0
        delta = (ad - h) * d / ad
        fn = gc * delta
        if cc:
            dd = vr + 1j * omega * eps_r * rot - vs
            ddelta = (1 - h / ad) * dd + h * d * (d.conjugate() * dd).real / ad**3
            fn = fn + cc * ddelta
        return (1 + 1j * mu) * fn

    def f(t, q):
        if form == "rotor-stator":
            rr, rs = q[0] + 1j * q[1], q[2] + 1j * q[3]
            vr, vs = q[4] + 1j * q[5], q[6] + 1j * q[7]
            fc = contact(t, rr, rs, vr, vs)
            unb = omega**2 * eps_m * np.exp(1j * omega * t)
            ar = -2 * zr * vr - rr - fc + unb
            as_ = (-c_s * vs - gk * rs + fc) / gm
            return np.array([q[4], q[5], q[6], q[7], ar.real, ar.imag, as_.real, as_.imag])
        rr, rs, w = q[0] + 1j * q[1], q[2] + 1j * q[3], q[4]
        vr, vs, vw = q[5] + 1j * q[6], q[7] + 1j * q[8], q[9]
        fc = contact(t, rr, rs, vr, vs)
        unb = omega**2 * eps_m * np.exp(1j * omega * t)
        if form == "paper":
            # u = r - i w obeys eq. 6-7; the wing is driven by Im(unbalance) alone
            aw = (unb.imag - c_w * vw - kw * w) / gw
            ur, us = rr - 1j * w, rs - 1j * w
            vur, vus = vr - 1j * vw, vs - 1j * vw
            aur = -2 * zr * vur - ur - fc + unb
            aus = (-c_s * vus - gk * us + fc) / gm
            ar, as_ = aur + 1j * aw, aus + 1j * aw
        else:
            sup_r = 2 * zr * (vr - 1j * vw) + (rr - 1j * w)
            sup_s = c_s * (vs - 1j * vw) + gk * (rs - 1j * w)
            ar = -sup_r - fc + unb
            as_ = (-sup_s + fc) / gm
            aw = ((sup_r + sup_s).imag - c_w * vw - kw * w) / gw
        return np.array([q[5], q[6], q[7], q[8], q[9], ar.real, ar.imag, as_.real, as_.imag, aw])

    return f
