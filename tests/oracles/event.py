"""Plain-numpy free shaft, for tests and benchmarks only: `reference_rhs` with the shaft speed as a state.

The lateral accelerations come from `oracles.reference.reference_rhs` (written
from the complex equations of docs/theory.md §2 and §4), which is affine in
the prescribed ``Omega'``; the torque balance of docs/theory.md §16 is written
here from the same complex quantities: the air torque and the drag, the
torque of the contact force ``f_c`` at the rotor radius and at the turning
offset, and the unbalance's reaction ``-Re(conj(i eps e^{i phi}) r_r'')``.
The state is ``[q, q', phi, Omega]``. Nothing in the package calls it.
"""

from __future__ import annotations

import cmath

import numpy as np

from oracles.reference import reference_contact, reference_rhs


def free_shaft_rhs(cfg, inertia, air_torque, *, blade=None):
    """``f(t, y)`` for `scipy.integrate.solve_ivp` on ``[q, q', phi, Omega]`` of a built-in formulation.

    ``air_torque(Omega)``: the driving torque minus the drag. ``blade``:
    ``(t0, duration, eps_blade_off)``: the unbalance goes linearly from the
    config's to ``eps_blade_off`` over ``[t0, t0 + duration]``.
    """
    contact = reference_contact(cfg)
    eps_r, eps_s = cfg.rotor.eps_r, cfg.stator.eps_s
    radius = cfg.contact.radius
    eps_res = cfg.rotor.eps_m
    n2 = 8 if cfg.formulation == "rotor-stator" else 10
    n = n2 // 2

    shaft = [0.0, 0.0, 0.0]  # the (phi, Omega, Omega') that reference_rhs reads
    residual = reference_rhs(cfg, lambda _t: tuple(shaft))
    released = residual
    if blade is not None:
        t0, dur, eps_bo = blade
        after = cfg.model_copy(update={"rotor": cfg.rotor.model_copy(update={"unbalance": (eps_bo.real, eps_bo.imag)})})
        released = reference_rhs(after, lambda _t: tuple(shaft))

    def fraction(t):
        if blade is None or t < blade[0]:
            return 0.0
        return 1.0 if (blade[1] <= 0 or t >= blade[0] + blade[1]) else (t - blade[0]) / blade[1]

    def lateral(t, q, phi, w, dw, frac):
        shaft[:] = [phi, w, dw]
        f_res = residual(t, q)
        return f_res if frac == 0.0 else f_res + frac * (released(t, q) - f_res)

    def f(t, y):
        q = y[:n2]
        phi, w = y[n2], y[n2 + 1]
        frac = fraction(t)
        eps = eps_res + frac * ((blade[2] if blade else eps_res) - eps_res)
        f0 = lateral(t, q, phi, w, 0.0, frac)
        du = lateral(t, q, phi, w, 1.0, frac) - f0
        rr = q[0] + 1j * q[1]
        rs = q[2] + 1j * q[3]
        vr = q[n] + 1j * q[n + 1]
        vs = q[n + 2] + 1j * q[n + 3]
        fc = contact(phi, w, rr, rs, vr, vs)
        rot = cmath.exp(1j * phi)
        torque = air_torque(w)
        if fc != 0.0:
            d = rr + eps_r * rot - rs - eps_s
            u = d / abs(d)
            torque -= (fc.conjugate() * (radius * 1j * u + 1j * eps_r * rot)).real
        lever = 1j * eps * rot  # d(unbalance position)/d(phi)
        a0 = f0[n] + 1j * f0[n + 1]
        a1 = du[n] + 1j * du[n + 1]
        dw = (torque - (lever.conjugate() * a0).real) / (inertia + (lever.conjugate() * a1).real)
        out = np.empty(n2 + 2)
        out[:n2] = f0 + dw * du
        out[n2] = w
        out[n2 + 1] = dw
        return out

    return f
