"""The rub: the contact law of eq. 1-3 and its options (docs/theory.md §4.1-§4.5), law id 0, the default.

Its block of a station's row (`rubdyn.model.laws.station`, from ``LAW_AT``):
contact stiffness, damping and friction of eq. 2-3, the options of
`rubdyn.config.schema.Contact` (Hertz exponent, no-pull damping, sliding
friction with the rotor radius and the slip regularisation) and ``P_OPTIONS``,
0 where the paper's law holds (`paper_law`), which the hot path of `force`
reads instead of the options' tests. ``c, s`` are ``cos, sin`` of the shaft
phase and ``omega`` its speed.

Which variant holds is read off ``par`` by predicates: `paper_law` (eq. 2-3
as printed, docs/theory.md §4.1), `paper_normal_law` (its normal part) and
`no_pull_damped` (contact ends where the normal force falls to zero,
docs/theory.md §4.3). `bounded_contact_stiffness` says whether the contact
stiffness has a finite limit deep in contact (the step scale of the
stability integrals).
"""

import math

import numba as nb

from rubdyn.model.jit import KERNEL, KERNEL_INLINE
from rubdyn.model.laws.station import LAW_AT, P_ERX, P_ERY, P_H, P_RX, P_RY, P_SX, P_SY, gap_cs, gap_velocity_cs

NAME = "rub"
LAW_ID = 0.0
P_KC, P_CC, P_MU, P_EXP, P_NOPULL, P_SLIDING, P_RADIUS, P_VREG = range(LAW_AT, LAW_AT + 8)
P_OPTIONS = LAW_AT + 8  # 0: the paper's contact law (`paper_law`), 1: an option is on
N_PARAMS = 9


def fill(station, par) -> None:
    """Write a `rubdyn.model.assembly.Station`'s law parameters into its row ``par``."""
    par[P_KC] = station.stiffness
    par[P_CC] = station.damping
    par[P_MU] = station.friction
    par[P_EXP] = station.exponent
    par[P_NOPULL] = 1.0 if station.no_pull else 0.0
    par[P_SLIDING] = 1.0 if station.sliding else 0.0
    par[P_RADIUS] = station.radius
    par[P_VREG] = station.slip_regularisation
    par[P_OPTIONS] = 0.0 if paper_law(par) else 1.0


def static_normal_force(par, gap: float) -> float:
    """The elastic normal force ``k_c pen^e`` at a gap ``|d|`` (zero where ``|d| <= h``)."""
    return par[P_KC] * max(gap - par[P_H], 0.0) ** par[P_EXP]


def friction(par) -> float:
    """The friction coefficient ``mu`` of eq. 3."""
    return par[P_MU]


def radius(par) -> float:
    """The rotor radius ``R`` at which the friction acts (docs/theory.md §4.4)."""
    return par[P_RADIUS]


def damped(par) -> bool:
    """Whether the law has contact damping (``c_c != 0``)."""
    return par[P_CC] != 0.0


@nb.njit(**KERNEL)
def paper_normal_law(par):
    """The normal force of the paper's eq. 2 as printed: linear spring, and damping (if any) of ``d(delta)/dt``."""
    return par[P_EXP] == 1.0 and (par[P_CC] == 0.0 or par[P_NOPULL] == 0.0)


@nb.njit(**KERNEL)
def paper_law(par):
    """The paper's contact law, eq. 2-3 as printed (docs/theory.md §4.1): `paper_normal_law` and friction ``mu``.

    `rubdyn.model.system.build` stores the answer in ``par[P_OPTIONS]``, which
    the hot path of `force` reads instead of these tests.
    """
    return paper_normal_law(par) and par[P_SLIDING] == 0.0


@nb.njit(**KERNEL)
def bounded_contact_stiffness(par):
    """Whether the contact stiffness has a finite limit deep in contact (``|d| >> h``).

    A Hertz exponent (docs/theory.md §4.2) stiffens without bound with the
    penetration, and sliding friction (§4.4) is stiff near zero slip.
    """
    return par[P_EXP] == 1.0 and par[P_SLIDING] == 0.0


@nb.njit(**KERNEL)
def velocity_dependent(par):
    """Whether the contact force depends on the velocities (contact damping or sliding friction)."""
    return par[P_CC] != 0.0 or par[P_SLIDING] != 0.0


@nb.njit(**KERNEL)
def no_pull_damped(par):
    """Whether contact ends where the normal force falls to zero (``no-pull`` damping, ``c_c > 0``; §4.3, §4.5)."""
    return par[P_NOPULL] != 0.0 and par[P_CC] != 0.0


@nb.njit(**KERNEL)
def _elastic(pen, e):
    """``pen^e`` extended to ``pen < 0`` as ``pen |pen|^(e-1)`` (smooth across ``|d| = h``), and its derivative."""
    if e == 1.0:
        return pen, 1.0
    a = abs(pen)
    return pen * a ** (e - 1.0), e * a ** (e - 1.0)


@nb.njit(inline="always")
def _paper_normal_force(dx, dy, rad, rad3, vx, vy, h, kc, cc):
    """Normal force of eq. 2 as printed, ``k_c delta + c_c delta'`` with ``delta = (1 - h/|d|) d``, as ``(fx, fy)``.

    ``rad = |d|`` and ``rad3 = |d|^3`` as the caller has them; ``(vx, vy) = d'``
    is read only when ``c_c != 0``.
    """
    scale = 1.0 - h / rad
    fnx = kc * scale * dx
    fny = kc * scale * dy
    if cc != 0.0:
        radial = h * (dx * vx + dy * vy) / rad3
        fnx += cc * (scale * vx + radial * dx)
        fny += cc * (scale * vy + radial * dy)
    return fnx, fny


@nb.njit(inline="always")
def _radial_normal_magnitude(dx, dy, rad, vx, vy, par):
    """Radial normal force ``f_r = k_c pen^e + c_c pen'`` (``pen = |d| - h``, docs/theory.md §4.2-§4.3)."""
    return par[P_KC] * _elastic(rad - par[P_H], par[P_EXP])[0] + par[P_CC] * (dx * vx + dy * vy) / rad


@nb.njit(inline="always")
def _with_friction(fnx, fny, mu):
    """``f_c = (1 + i mu) f_n`` (eq. 3) as ``(fx, fy)``."""
    return fnx - mu * fny, fny + mu * fnx


@nb.njit(**KERNEL)
def normal_force(q, n, c, s, omega, par):
    """Radial normal force ``k_c pen^e + c_c pen'`` (``pen = |d| - h``; positive pushes the rotor back)."""
    dx, dy = gap_cs(q, c, s, par)
    rad = math.sqrt(dx * dx + dy * dy)
    if par[P_CC] != 0.0 and rad > 0.0:
        vx, vy = gap_velocity_cs(q, n, c, s, omega, par)
        return _radial_normal_magnitude(dx, dy, rad, vx, vy, par)
    return par[P_KC] * _elastic(rad - par[P_H], par[P_EXP])[0]


@nb.njit(**KERNEL)
def _slip(dx, dy, rad, vx, vy, omega, par):
    """Slip velocity ``R Omega + (d x d')/|d|`` of the contact point, the smooth sign ``s`` and ``ds/dslip``."""
    slip = par[P_RADIUS] * omega + (dx * vy - dy * vx) / rad
    reg = par[P_VREG]
    root = math.sqrt(slip * slip + reg * reg)
    return slip, slip / root, reg * reg / (root * root * root)


@nb.njit(**KERNEL_INLINE)
def force(q, n, c, s, omega, par):
    """Contact force ``f_c`` (eq. 2-3 and the options of `rubdyn.config.schema.Contact`) as ``(fx, fy)``.

    Default (`paper_law`): ``f_c = (1 + i mu)(k_c delta + c_c delta')`` of
    eq. 2-3. Otherwise the normal force is radial,
    ``(k_c pen^e + c_c pen') d/|d|`` (unless `paper_normal_law`), and the
    sliding friction law replaces ``mu`` by ``mu s(v_slip)``.
    Evaluated on the contact branch whatever ``|d|`` is (its smooth extension
    below ``h`` and, for ``no-pull``, below zero normal force): the integrator
    decides which branch holds (`switch_value`), so each step sees a smooth
    right-hand side. ``c, s`` are ``cos, sin(phi)``; ``omega`` the speed.
    """
    dx, dy = gap_cs(q, c, s, par)
    rad = math.sqrt(dx * dx + dy * dy)
    if rad == 0.0:
        return 0.0, 0.0
    h = par[P_H]
    cc = par[P_CC]
    vx, vy = 0.0, 0.0
    if par[P_OPTIONS] == 0.0:
        # the paper's law without the options' tests: it is the hot path of every default run
        if cc != 0.0:
            vx, vy = gap_velocity_cs(q, n, c, s, omega, par)
        fnx, fny = _paper_normal_force(dx, dy, rad, rad * rad * rad, vx, vy, h, par[P_KC], cc)
        return _with_friction(fnx, fny, par[P_MU])
    if velocity_dependent(par):
        vx, vy = gap_velocity_cs(q, n, c, s, omega, par)
    if paper_normal_law(par):
        fnx, fny = _paper_normal_force(dx, dy, rad, rad * rad * rad, vx, vy, h, par[P_KC], cc)
    else:
        fr = _radial_normal_magnitude(dx, dy, rad, vx, vy, par)
        fnx = fr * dx / rad
        fny = fr * dy / rad
    mu = par[P_MU]
    if par[P_SLIDING] != 0.0:
        mu *= _slip(dx, dy, rad, vx, vy, omega, par)[1]
    return _with_friction(fnx, fny, mu)


@nb.njit(**KERNEL_INLINE)
def torque(q, c, s, fx, fy, par):
    """Torque on the shaft of the contact force ``f_c = (fx, fy)`` (eq. 55): its friction at the radius, and at the turning offset.

    The rotor feels ``-f_c`` at its surface point ``R d/|d|``, which the spin
    moves along ``i d/|d|``, and through the gap at the turning offset
    ``eps_r e^{i phi}``; the torque is the work of ``-f_c`` per radian of
    ``phi``, so that the rub dissipates ``f_c`` times the slip velocity and no
    more (docs/theory.md §16). Positive drives the shaft.
    """
    dx, dy = gap_cs(q, c, s, par)
    rad = math.sqrt(dx * dx + dy * dy)
    torque = 0.0
    if rad > 0.0:
        torque -= par[P_RADIUS] * (dx * fy - dy * fx) / rad
    erx, ery = par[P_ERX], par[P_ERY]
    torque -= fx * -(erx * s + ery * c) + fy * (erx * c - ery * s)
    return torque


@nb.njit(**KERNEL_INLINE)
def heat(q, n, c, s, omega, fx, fy, par):
    """The heat rate of the rub: the friction force ``f_t`` (along ``i d/|d|``) times the slip velocity (§4.4, §16)."""
    dx, dy = gap_cs(q, c, s, par)
    vx, vy = gap_velocity_cs(q, n, c, s, omega, par)
    rad = math.sqrt(dx * dx + dy * dy)
    hj = 0.0
    if rad > 0.0:
        ft = (dx * fy - dy * fx) / rad
        hj = ft * (par[P_RADIUS] * omega + (dx * vy - dy * vx) / rad)
    return hj


@nb.njit(**KERNEL_INLINE)
def in_contact(y, n, c, s, omega, par):
    """Whether the contact branch holds in state ``y`` at phase ``(c, s)`` (the sign of `switch_value`)."""
    dx, dy = gap_cs(y, c, s, par)
    if not dx * dx + dy * dy > par[P_H] * par[P_H]:
        return False
    if no_pull_damped(par):
        return normal_force(y, n, c, s, omega, par) > 0.0
    return True


@nb.njit(**KERNEL)
def jacobian(q, n, c, s, omega, par, out):
    """Exact Jacobian of `force` with respect to the state, written into ``out[2, 2n]``.

    Row ``a`` is ``d f_a / d q`` (``a = 0, 1`` for ``fx, fy``). With
    ``r = |d|``, ``u = d/r``, ``scale = 1 - h/r``, ``v = d'`` and
    ``R_mu = I + mu J`` (``J`` the rotation by 90 degrees), the paper's law of eq. 2 (`paper_normal_law`) gives

        df/dd = R_mu [k_c (scale I + h d d^T / r^3)
                      + c_c (h / r^3)(v d^T + d v^T + (d.v) I - 3 (d.v) d d^T / r^2)]
        df/dv = R_mu c_c (scale I + h d d^T / r^3)

    and the radial law ``f_n = f_r u`` with ``f_r = k_c pen^e + c_c u.v``

        df_n/dd = u (k_c e pen^(e-1) u + c_c (v - (u.v) u)/r)^T + f_r (I - u u^T)/r,   df_n/dv = c_c u u^T.

    The sliding law adds ``J f_n (d mu s/d slip)(d slip/d(d, v))``. ``d`` (``v``)
    is rotor minus stator position (velocity), so the rotor columns get ``+``
    and the stator columns ``-``. Same branch convention as
    `force`; zero at ``d = 0``.

    Returns ``df/dOmega`` at fixed phase when every velocity scales with
    ``Omega`` (the harmonic-balance derivative, `rubdyn.hb.problem`): ``(df/dv) v/Omega``
    plus the slip's ``R`` term.
    """
    m = 2 * n
    for a in range(2):
        for j in range(m):
            out[a, j] = 0.0
    dx, dy = gap_cs(q, c, s, par)
    r2 = dx * dx + dy * dy
    if r2 == 0.0:
        return 0.0, 0.0
    rad = math.sqrt(r2)
    h = par[P_H]
    kc = par[P_KC]
    cc = par[P_CC]
    mu = par[P_MU]
    moving = velocity_dependent(par)
    vx, vy = 0.0, 0.0
    if moving:
        vx, vy = gap_velocity_cs(q, n, c, s, omega, par)
    vxx = 0.0
    vxy = 0.0
    vyx = 0.0
    vyy = 0.0
    if paper_normal_law(par):
        scale = 1.0 - h / rad
        hr3 = h / (rad * r2)
        # d fn / d d (2 x 2), elastic part
        gxx = kc * (scale + hr3 * dx * dx)
        gxy = kc * hr3 * dx * dy
        gyx = gxy
        gyy = kc * (scale + hr3 * dy * dy)
        fnx, fny = _paper_normal_force(dx, dy, rad, rad * r2, vx, vy, h, kc, cc)
        if cc != 0.0:
            dv = dx * vx + dy * vy
            k3 = 3.0 * dv / r2
            gxx += cc * hr3 * (2.0 * vx * dx + dv - k3 * dx * dx)
            gxy += cc * hr3 * (vx * dy + dx * vy - k3 * dx * dy)
            gyx += cc * hr3 * (vy * dx + dy * vx - k3 * dy * dx)
            gyy += cc * hr3 * (2.0 * vy * dy + dv - k3 * dy * dy)
            vxx = cc * (scale + hr3 * dx * dx)
            vxy = cc * hr3 * dx * dy
            vyx = vxy
            vyy = cc * (scale + hr3 * dy * dy)
    else:
        ux, uy = dx / rad, dy / rad
        el, del_ = _elastic(rad - h, par[P_EXP])
        rdot = ux * vx + uy * vy
        fr = kc * el + cc * rdot
        frx = kc * del_ * ux + cc * (vx - rdot * ux) / rad
        fry = kc * del_ * uy + cc * (vy - rdot * uy) / rad
        fr_r = fr / rad
        gxx = ux * frx + fr_r * (1.0 - ux * ux)
        gxy = ux * fry - fr_r * ux * uy
        gyx = uy * frx - fr_r * uy * ux
        gyy = uy * fry + fr_r * (1.0 - uy * uy)
        vxx = cc * ux * ux
        vxy = cc * ux * uy
        vyx = vxy
        vyy = cc * uy * uy
        fnx = fr * ux
        fny = fr * uy
    sliding = par[P_SLIDING] != 0.0
    dmu = 0.0
    slip = 0.0
    if sliding:
        slip, sign, dsign = _slip(dx, dy, rad, vx, vy, omega, par)
        dmu = mu * dsign
        mu *= sign
    # f = R_mu fn
    jxx = gxx - mu * gyx
    jxy = gxy - mu * gyy
    jyx = gyx + mu * gxx
    jyy = gyy + mu * gxy
    wxx = vxx - mu * vyx
    wxy = vxy - mu * vyy
    wyx = vyx + mu * vxx
    wyy = vyy + mu * vxy
    if sliding:
        # J fn times the gradient of mu s(slip), slip = R Omega + (dx vy - dy vx)/r
        cross = (dx * vy - dy * vx) / r2
        sdx = (vy - cross * dx) / rad
        sdy = (-vx - cross * dy) / rad
        svx = -dy / rad
        svy = dx / rad
        tx, ty = -fny * dmu, fnx * dmu
        jxx += tx * sdx
        jxy += tx * sdy
        jyx += ty * sdx
        jyy += ty * sdy
        wxx += tx * svx
        wxy += tx * svy
        wyx += ty * svx
        wyy += ty * svy
    rx, ry, sx, sy = int(par[P_RX]), int(par[P_RY]), int(par[P_SX]), int(par[P_SY])
    out[0, rx] = jxx
    out[0, ry] = jxy
    out[0, sx] = -jxx
    out[0, sy] = -jxy
    out[1, rx] = jyx
    out[1, ry] = jyy
    out[1, sx] = -jyx
    out[1, sy] = -jyy
    if not moving:
        return 0.0, 0.0
    out[0, n + rx] = wxx
    out[0, n + ry] = wxy
    out[0, n + sx] = -wxx
    out[0, n + sy] = -wxy
    out[1, n + rx] = wyx
    out[1, n + ry] = wyy
    out[1, n + sx] = -wyx
    out[1, n + sy] = -wyy
    dfx = (wxx * vx + wxy * vy) / omega
    dfy = (wyx * vx + wyy * vy) / omega
    if sliding:
        dfx += -fny * dmu * par[P_RADIUS]
        dfy += fnx * dmu * par[P_RADIUS]
    return dfx, dfy


@nb.njit(**KERNEL)
def aft(Y, n, cs, sn, omega, par, F, JF, dF):
    """Piecewise contact force at the samples: ``F[j] = f_c`` where contact holds, else 0.

    ``Y[j]`` is the state at phase ``j`` (``cs, sn`` its cos/sin); contact
    holds where `in_contact` says so (``|d| > h``, and a
    pushing normal force for ``no-pull`` damping). ``JF[j]`` receives the
    state Jacobian (`jacobian`, zero outside contact)
    and ``dF[j]`` the derivative with respect to ``Omega`` at fixed phase
    (every velocity scales with ``Omega``). Returns the number of samples in contact.
    """
    count = 0
    for j in range(Y.shape[0]):
        y = Y[j]
        if in_contact(y, n, cs[j], sn[j], omega, par):
            count += 1
            fx, fy = force(y, n, cs[j], sn[j], omega, par)
            F[j, 0] = fx
            F[j, 1] = fy
            dfx, dfy = jacobian(y, n, cs[j], sn[j], omega, par, JF[j])
            dF[j, 0] = dfx
            dF[j, 1] = dfy
        else:
            F[j, 0] = 0.0
            F[j, 1] = 0.0
            dF[j, 0] = 0.0
            dF[j, 1] = 0.0
            for a in range(2):
                for m in range(y.shape[0]):
                    JF[j, a, m] = 0.0
    return count


@nb.njit(**KERNEL_INLINE)
def switch(y, n, c, s, omega, par):
    """The switching function (docs/theory.md §4.5) at phase ``(c, s)``: ``|d|^2 - h^2``, or with ``no-pull``
    contact damping ``min(|d|^2 - h^2, f_n)``, since contact then ends where ``f_n = 0``, before ``|d| = h``."""
    dx, dy = gap_cs(y, c, s, par)
    h = par[P_H]
    g = dx * dx + dy * dy - h * h
    if no_pull_damped(par):
        g = min(g, normal_force(y, n, c, s, omega, par))
    return g


@nb.njit(**KERNEL_INLINE)
def switch_slope(y, f, n, c, s, w, dw, par):
    """`switch` and its time derivative along ``y' = f``; ``w, dw`` the shaft's speed and acceleration."""
    dx, dy = gap_cs(y, c, s, par)
    vx, vy = gap_velocity_cs(y, n, c, s, w, par)
    h = par[P_H]
    g = dx * dx + dy * dy - h * h
    dg = 2.0 * (dx * vx + dy * vy)
    if no_pull_damped(par):
        fr = normal_force(y, n, c, s, w, par)
        if fr < g:
            g = fr
            rad = math.sqrt(dx * dx + dy * dy)
            if rad == 0.0:
                # the centres coincide: |d| has no derivative there, and contact is far (g < 0)
                return g, 0.0
            # f_n' = k_c (pen^e)' pen' + c_c pen'', with d'' the station's rotor minus static node
            # acceleration plus the turning offset's
            erx, ery = par[P_ERX], par[P_ERY]
            ox, oy = erx * c - ery * s, erx * s + ery * c
            ax = f[n + int(par[P_RX])] - f[n + int(par[P_SX])] - w * w * ox - dw * oy
            ay = f[n + int(par[P_RY])] - f[n + int(par[P_SY])] - w * w * oy + dw * ox
            rdot = (dx * vx + dy * vy) / rad
            rddot = (vx * vx + vy * vy + dx * ax + dy * ay) / rad - rdot * rdot / rad
            dg = par[P_KC] * _elastic(rad - h, par[P_EXP])[1] * rdot + par[P_CC] * rddot
    return g, dg
