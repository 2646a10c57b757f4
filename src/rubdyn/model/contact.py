"""The contact law of the rub, compiled: gap, force, exact Jacobian, switching function (docs/theory.md §4).

The law is written once here and every solver evaluates it through these
functions: time integration (`rubdyn.model.system.rhs`), harmonic balance
(`aft_contact`), stability (`contact_jacobian_cs`, `switch_gradient_cs`) and
the records (`contact_series`). ``par`` is the parameter vector of
`rubdyn.model.parameters`; ``c, s`` are ``cos, sin`` of the shaft phase
(`rubdyn.model.shaft.shaft_state`) and ``omega`` its speed.

Which law holds is read off ``par`` by three predicates: `paper_law` (eq. 2-3
as printed, docs/theory.md §4.1), `paper_normal_law` (its normal part) and
`no_pull_damped` (contact ends where the normal force falls to zero,
docs/theory.md §4.3). `bounded_contact_stiffness` says whether the contact
stiffness has a finite limit deep in contact (the step scale of the
stability integrals).
"""

import math

import numba as nb

from rubdyn.model.jit import KERNEL, KERNEL_INLINE
from rubdyn.model.parameters import (
    P_CC,
    P_ERX,
    P_ERY,
    P_ESX,
    P_ESY,
    P_EXP,
    P_H,
    P_KC,
    P_MU,
    P_NOPULL,
    P_OPTIONS,
    P_PROFILE,
    P_RADIUS,
    P_RX,
    P_RY,
    P_SLIDING,
    P_SX,
    P_SY,
    P_VREG,
    PROFILE_FREE,
)
from rubdyn.model.shaft import free_dofs, shaft_state

# --------------------------------------------------------------------------
# gap (eq. 1)
# --------------------------------------------------------------------------


@nb.njit(**KERNEL)
def gap_cs(q, c, s, par):
    """``d = r_r + eps_r e^{i phi} - r_s - eps_s`` (eq. 1) as ``(dx, dy)``, given ``cos, sin(phi)``.

    ``r_r`` and ``r_s`` are the displacements of the station's rotor and
    static node (``q`` at the indices ``par[P_RX] ..``, docs/theory.md §14).
    """
    dx = q[int(par[P_RX])] + par[P_ERX] * c - par[P_ERY] * s - q[int(par[P_SX])] - par[P_ESX]
    dy = q[int(par[P_RY])] + par[P_ERX] * s + par[P_ERY] * c - q[int(par[P_SY])] - par[P_ESY]
    return dx, dy


@nb.njit(**KERNEL)
def gap(t, q, omega, par):
    """The gap vector ``d`` of eq. 1 at time ``t``."""
    c, s, _, _ = shaft_state(t, q, omega, par)
    return gap_cs(q, c, s, par)


@nb.njit(**KERNEL)
def gap_velocity_cs(q, n, c, s, omega, par):
    """``d'``: rotor minus stator velocity plus the turning offset's ``i Omega eps_r e^{i phi}``."""
    erx, ery = par[P_ERX], par[P_ERY]
    vx = q[n + int(par[P_RX])] - omega * (erx * s + ery * c) - q[n + int(par[P_SX])]
    vy = q[n + int(par[P_RY])] + omega * (erx * c - ery * s) - q[n + int(par[P_SY])]
    return vx, vy


# --------------------------------------------------------------------------
# which law: the predicates
# --------------------------------------------------------------------------


@nb.njit(**KERNEL)
def paper_normal_law(par):
    """The normal force of the paper's eq. 2 as printed: linear spring, and damping (if any) of ``d(delta)/dt``."""
    return par[P_EXP] == 1.0 and (par[P_CC] == 0.0 or par[P_NOPULL] == 0.0)


@nb.njit(**KERNEL)
def paper_law(par):
    """The paper's contact law, eq. 2-3 as printed (docs/theory.md §4.1): `paper_normal_law` and friction ``mu``.

    `rubdyn.model.system.build` stores the answer in ``par[P_OPTIONS]``, which
    the hot path of `contact_force_cs` reads instead of these tests.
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


# --------------------------------------------------------------------------
# the force (eq. 2-3 and the options of `rubdyn.config.schema.Contact`)
# --------------------------------------------------------------------------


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


@nb.njit(**KERNEL)
def contact_force_cs(q, n, c, s, omega, par):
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


@nb.njit(**KERNEL)
def contact_torque_cs(q, c, s, fx, fy, par):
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


@nb.njit(**KERNEL)
def contact_force(t, q, n, omega, par):
    """The contact force at time ``t`` (contact branch)."""
    c, s, w, _ = shaft_state(t, q, omega, par)
    return contact_force_cs(q, n, c, s, w, par)


# --------------------------------------------------------------------------
# the switching function (docs/theory.md §4.5)
# --------------------------------------------------------------------------


@nb.njit(**KERNEL)
def in_contact_cs(y, n, c, s, omega, par):
    """Whether the contact branch holds in state ``y`` at phase ``(c, s)`` (the sign of `switch_value`)."""
    dx, dy = gap_cs(y, c, s, par)
    if not dx * dx + dy * dy > par[P_H] * par[P_H]:
        return False
    if no_pull_damped(par):
        return normal_force(y, n, c, s, omega, par) > 0.0
    return True


@nb.njit(**KERNEL)
def contact_mask_cs(y, n, c, s, omega, stations):
    """The stations where the contact branch holds in state ``y`` (`in_contact_cs`), as the bits of an integer.

    Bit ``k`` is station ``k`` (row ``stations[k]``): the integrator and the
    right-hand side carry this one number as the branch of every station.
    """
    mask = 0
    for k in range(stations.shape[0]):
        if in_contact_cs(y, n, c, s, omega, stations[k]):
            mask |= 1 << k
    return mask


@nb.njit(**KERNEL)
def switch_width(n, stations):
    """The leading state components that the switching functions of all stations read (`switch_components`)."""
    width = 0
    for k in range(stations.shape[0]):
        width = max(width, switch_components(n, stations[k]))
    return width


@nb.njit(**KERNEL)
def switch_value(t, y, n, omega, par):
    """Contact switching function: contact holds where it is positive (eq. 2 and ``no-pull``).

    ``|d|^2 - h^2``; with ``no-pull`` contact damping also the normal force,
    ``min(|d|^2 - h^2, f_n)``, since contact then ends where ``f_n = 0``,
    before ``|d| = h``. Continuous, so its roots can be bracketed.
    """
    c, s, w, _ = shaft_state(t, y, omega, par)
    dx, dy = gap_cs(y, c, s, par)
    h = par[P_H]
    g = dx * dx + dy * dy - h * h
    if no_pull_damped(par):
        g = min(g, normal_force(y, n, c, s, w, par))
    return g


@nb.njit(**KERNEL)
def switch_components(n, par):
    """How many leading components of the state ``[q, q']`` `switch_value` reads (``n`` degrees of freedom).

    The gap reads the positions of the station's two nodes (``q`` up to the
    highest of its indices); with ``no-pull`` contact damping the normal force
    also reads their velocities, which come after all ``n`` positions. The
    integrator interpolates only these when it locates a switch. A free
    shaft's phase and speed are the state's last two components, so then it
    reads the whole state.
    """
    if par[P_PROFILE] == PROFILE_FREE:
        return 2 * n + 2
    top = max(max(par[P_RX], par[P_RY]), max(par[P_SX], par[P_SY]))
    if no_pull_damped(par):
        return n + int(top) + 1
    return int(top) + 1


@nb.njit(**KERNEL)
def switch_slope(t, y, f, n, omega, par):
    """`switch_value` and its time derivative along ``y' = f``."""
    c, s, w, dw = shaft_state(t, y, omega, par)
    if par[P_PROFILE] == PROFILE_FREE:
        dw = f[f.shape[0] - 1]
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


@nb.njit(**KERNEL)
def switch_gradient_cs(y, n, c, s, omega, par, grad):
    """Gradient of the geometric switching function ``g = |d|^2 - h^2`` (docs/theory.md §4.5).

    Writes ``dg/dy`` into ``grad`` (length ``2 n``) and returns the explicit
    rate ``dg/dt`` at fixed state, that of the turning rotor offset, so that
    along ``y' = f`` the rate is ``grad . f`` plus the return value (the
    saltation matrices of `rubdyn.hb.stability`). `switch_slope` gives the same
    rate as ``2 d . d'``.
    """
    dx, dy = gap_cs(y, c, s, par)
    for i in range(grad.shape[0]):
        grad[i] = 0.0
    grad[int(par[P_RX])] = 2.0 * dx
    grad[int(par[P_RY])] = 2.0 * dy
    grad[int(par[P_SX])] = -2.0 * dx
    grad[int(par[P_SY])] = -2.0 * dy
    erx, ery = par[P_ERX], par[P_ERY]
    return 2.0 * omega * (dx * -(erx * s + ery * c) + dy * (erx * c - ery * s))


@nb.njit(**KERNEL_INLINE)
def gap_radius(t, y, g, omega, par):
    """``|d|`` at ``(t, y)`` given its switching value ``g``: read off ``g = |d|^2 - h^2`` unless `no_pull_damped`."""
    if no_pull_damped(par):
        dx, dy = gap(t, y, omega, par)
        return math.sqrt(dx * dx + dy * dy)
    return math.sqrt(max(g + par[P_H] * par[P_H], 0.0))


# --------------------------------------------------------------------------
# Jacobian and evaluation along orbits and trajectories
# --------------------------------------------------------------------------


@nb.njit(**KERNEL)
def contact_jacobian_cs(q, n, c, s, omega, par, out):
    """Exact Jacobian of `contact_force_cs` with respect to the state, written into ``out[2, 2n]``.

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
    `contact_force_cs`; zero at ``d = 0``.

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
def contact_series(time, states, omega, par, out):
    """Contact force along a recorded trajectory: ``out[k] = (fx, fy, f_n, in contact)``.

    The same law and branch test the integrator uses (`contact_force_cs`,
    `switch_value`), so reported forces and contact fractions are the model's.
    """
    n = free_dofs(states.shape[1], par)
    for k in range(time.shape[0]):
        y = states[k]
        if switch_value(time[k], y, n, omega, par) > 0.0:
            c, s, w, _ = shaft_state(time[k], y, omega, par)
            fx, fy = contact_force_cs(y, n, c, s, w, par)
            out[k, 0] = fx
            out[k, 1] = fy
            out[k, 2] = normal_force(y, n, c, s, w, par)
            out[k, 3] = 1.0
        else:
            for j in range(4):
                out[k, j] = 0.0


@nb.njit(**KERNEL)
def gap_series(time, states, omega, par, out):
    for k in range(time.shape[0]):
        out[k, 0], out[k, 1] = gap(time[k], states[k], omega, par)


@nb.njit(**KERNEL)
def aft_contact(Y, n, cs, sn, omega, par, F, JF, dF):
    """Piecewise contact force at the samples: ``F[j] = f_c`` where contact holds, else 0.

    ``Y[j]`` is the state at phase ``j`` (``cs, sn`` its cos/sin); contact
    holds where `rubdyn.system.in_contact_cs` says so (``|d| > h``, and a
    pushing normal force for ``no-pull`` damping). ``JF[j]`` receives the
    state Jacobian (`rubdyn.system.contact_jacobian_cs`, zero outside contact)
    and ``dF[j]`` the derivative with respect to ``Omega`` at fixed phase
    (every velocity scales with ``Omega``). Returns the number of samples in contact.
    """
    count = 0
    for j in range(Y.shape[0]):
        y = Y[j]
        if in_contact_cs(y, n, cs[j], sn[j], omega, par):
            count += 1
            fx, fy = contact_force_cs(y, n, cs[j], sn[j], omega, par)
            F[j, 0] = fx
            F[j, 1] = fy
            dfx, dfy = contact_jacobian_cs(y, n, cs[j], sn[j], omega, par, JF[j])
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
