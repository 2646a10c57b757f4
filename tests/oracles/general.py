"""Plain-numpy reference for a general system with N contact stations, for tests and benchmarks only.

Written from the equations of docs/theory.md §4 and §14, independently of
`rubdyn.model.system` and `rubdyn.model.contact`: it reads the matrices and
the stations' plain fields off a `rubdyn.model.assembly.Assembly` and
evaluates

    M q'' + C q' + K q = Omega^2 (a cos Omega t + b sin Omega t) + sum_k (forces of station k)

where station ``k``'s contact force ``f_k`` (complex ``fx + i fy``) acts with
``-`` on its rotor node's ``(x, y)`` and ``+`` on its static node's, and
``d = r_rotor + eps_r e^{i Omega t} - r_static - eps_s`` (eq. 1). The state is
``[q, q']``, as in rubdyn.

Two ways to integrate it with `scipy.integrate.solve_ivp`:

- `GeneralOracle.rhs`: the branch of every station decided by its own test
  at each evaluation (``|d| > h``, and a pushing normal force for no-pull
  damping). This is the right-hand side a user would hand to ``solve_ivp``; its
  kinks are left to the step-size control.
- `GeneralOracle.integrate`: the branch mask held fixed between switches and
  each station's switching function (docs/theory.md §4.5) located as a
  terminal ``solve_ivp`` event (scipy's root finder on its dense output), then
  the branch flipped and the integration restarted there. Each piece is then
  smooth, so the tolerance holds across every switch; with the branch decided
  per evaluation the error estimate of a step across a kink (or across the
  force jump at entry with contact damping) is not a bound, and tight
  agreement needs very many rejected steps. The tests use this one.

Nothing in the package's solvers calls this module.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

START_MARGIN = 1e-300  # the switching function's value on the held side at the start of a piece


def station_force(st, d: complex, dd: complex, omega: float, branch: bool | None = None) -> complex:
    """Contact force ``f_c`` of one station (docs/theory.md §4.1-§4.4) for the gap ``d`` and its rate ``dd``.

    ``st`` is any object with the fields of `rubdyn.model.assembly.Station`.
    ``branch=None``: the physical law, zero out of contact (``|d| <= h``, or a
    pulling normal force under no-pull damping). ``branch=True``: the contact
    formula evaluated whatever ``|d|`` is (the penetration power continued as
    ``p |p|^(e-1)``, no cut at zero normal force), the smooth extension a held
    branch integrates; ``branch=False``: zero.
    """
    if branch is False:
        return 0.0
    ad = abs(d)
    if ad == 0.0:
        return 0.0
    h, kc, cc, mu, e = st.clearance, st.stiffness, st.damping, st.friction, st.exponent
    if branch is None and ad <= h:
        return 0.0
    u = d / ad
    pen = ad - h
    pen_rate = (u.conjugate() * dd).real
    if e == 1.0 and (cc == 0.0 or not st.no_pull):
        # eq. 2 as printed: f_n = k_c delta + c_c delta', delta = pen u, u' = (d' - pen' u) / |d|
        fn = kc * pen * u + cc * (pen_rate * u + pen * (dd - pen_rate * u) / ad)
    else:
        # eq. 18-19: radial, k_c pen^e + c_c pen'
        fr = kc * pen * abs(pen) ** (e - 1.0) + cc * pen_rate
        if branch is None and st.no_pull and cc != 0.0 and fr <= 0.0:
            return 0.0
        fn = fr * u
    if st.sliding:
        slip = st.radius * omega + (u.conjugate() * dd).imag  # eq. 20
        return (1 + 1j * mu * slip / math.hypot(slip, st.slip_regularisation)) * fn
    return (1 + 1j * mu) * fn


def station_switch(st, d: complex, dd: complex) -> float:
    """The switching function ``g`` of eq. 21: positive in contact."""
    g = abs(d) ** 2 - st.clearance**2
    if st.no_pull and st.damping != 0.0:
        ad = abs(d)
        pen = ad - st.clearance
        fr = st.stiffness * pen * abs(pen) ** (st.exponent - 1.0) + st.damping * (d.conjugate() * dd).real / max(
            ad, 1e-300
        )
        g = min(g, fr)
    return g


class GeneralOracle:
    """The equations of an `Assembly` at the constant speed ``omega``, in plain numpy."""

    def __init__(self, assembly, omega: float):
        self.stations = tuple(assembly.stations)
        self.omega = float(omega)
        self.n = assembly.M.shape[0]
        self.Minv = np.linalg.solve(assembly.M, np.eye(self.n))
        self.K = np.asarray(assembly.K, dtype=float)
        self.C = np.asarray(assembly.C, dtype=float)
        self.a = np.asarray(assembly.a, dtype=float)
        self.b = np.asarray(assembly.b, dtype=float)

    def _gap(self, st, t: float, y: np.ndarray) -> tuple[complex, complex]:
        """``d`` (eq. 1) and ``d'`` of station ``st``."""
        n, w = self.n, self.omega
        rx, ry = st.rotor_dofs
        sx, sy = st.static_dofs
        rot = complex(math.cos(w * t), math.sin(w * t))
        eps_r = complex(*st.rotor_offset)
        d = complex(y[rx], y[ry]) + eps_r * rot - complex(y[sx], y[sy]) - complex(*st.static_offset)
        dd = complex(y[n + rx], y[n + ry]) + 1j * w * eps_r * rot - complex(y[n + sx], y[n + sy])
        return d, dd

    def _accel(self, t: float, y: np.ndarray, branches) -> np.ndarray:
        n, w = self.n, self.omega
        q, v = y[:n], y[n:]
        load = w * w * (self.a * math.cos(w * t) + self.b * math.sin(w * t)) - self.K @ q - self.C @ v
        for st, branch in zip(self.stations, branches):
            d, dd = self._gap(st, t, y)
            f = station_force(st, d, dd, w, branch)
            if f != 0.0:
                rx, ry = st.rotor_dofs
                sx, sy = st.static_dofs
                load[rx] -= f.real
                load[ry] -= f.imag
                load[sx] += f.real
                load[sy] += f.imag
        return np.concatenate([v, self.Minv @ load])

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """``y' = f(t, y)``, every station's branch decided at this evaluation."""
        return self._accel(t, y, (None,) * len(self.stations))

    def branch_rhs(self, mask: int):
        """``f(t, y)`` with station ``k`` held on the contact branch where bit ``k`` of ``mask`` is set."""
        branches = tuple(bool((mask >> k) & 1) for k in range(len(self.stations)))
        return lambda t, y: self._accel(t, y, branches)

    def switch(self, k: int, t: float, y: np.ndarray) -> float:
        """Station ``k``'s switching function (eq. 21) in state ``y`` at time ``t``."""
        st = self.stations[k]
        return station_switch(st, *self._gap(st, t, y))

    def mask(self, t: float, y: np.ndarray) -> int:
        """The stations in contact in state ``y`` (``g > 0``), as the bits of an integer."""
        return sum(1 << k for k in range(len(self.stations)) if self.switch(k, t, y) > 0.0)

    def _event(self, k: int, mask: int, t_start: float):
        """Station ``k``'s switching function as a terminal ``solve_ivp`` event of a piece starting at ``t_start``.

        It fires when ``g`` leaves the held branch's side. At the piece's
        start, where the previous switch left ``g`` at (about) zero, it reads
        as just inside the held side: else scipy, seeing ``g = 0`` there,
        would put the next root of that station back at the start.
        """
        inside = 1.0 if (mask >> k) & 1 else -1.0

        def event(t, y):
            g = self.switch(k, t, y)
            if t == t_start:
                return inside * max(abs(g), START_MARGIN)
            return g

        event.terminal = True
        event.direction = -inside
        return event

    def integrate(self, y0, t_eval, *, rtol: float = 1e-10, atol: float = 1e-12, max_switches: int = 100_000):
        """States at ``t_eval`` (from ``y0`` at ``t_eval[0]``), switches located as events.

        Returns ``(states, switches)``: ``states[i]`` at ``t_eval[i]``, and the
        number of branch changes of each station.
        """
        t_eval = np.asarray(t_eval, dtype=float)
        t, t_end = float(t_eval[0]), float(t_eval[-1])
        y = np.array(y0, dtype=float)
        mask = self.mask(t, y)
        out = np.empty((t_eval.size, y.size))
        out[0] = y
        filled = 1
        switches = np.zeros(len(self.stations), dtype=int)
        while t < t_end:
            events = [self._event(k, mask, t) for k in range(len(self.stations))]
            wanted = t_eval[filled:]
            sol = solve_ivp(
                self.branch_rhs(mask),
                (t, t_end),
                y,
                method="DOP853",
                rtol=rtol,
                atol=atol,
                t_eval=wanted,
                events=events,
            )
            if not sol.success:
                raise RuntimeError(f"solve_ivp failed at t = {t}: {sol.message}")
            got = np.size(sol.t)  # a list, not an array, when no sample falls in the piece
            if got:
                out[filled : filled + got] = np.asarray(sol.y).T
            filled += got
            if sol.status != 1:
                break
            fired = [k for k in range(len(self.stations)) if sol.t_events[k].size]
            k = min(fired, key=lambda j: sol.t_events[j][0])
            t, y = float(sol.t_events[k][0]), sol.y_events[k][0].copy()
            mask ^= 1 << k
            switches[k] += 1
            if switches.sum() > max_switches:
                raise RuntimeError(f"more than {max_switches} switches by t = {t}")
        if filled != t_eval.size:
            raise RuntimeError(f"filled {filled} of {t_eval.size} samples")
        return out, switches


# --------------------------------------------------------------------------
# a synthetic multi-station rotor, for tests and benchmarks
# --------------------------------------------------------------------------

CHAIN_ZETA = 0.05  # modal damping of the rotor's first mode (mass-proportional part)
CHAIN_STATIC_MASS = 0.2  # mass of each static node (a casing ring), in units of the rotor's total mass
CHAIN_STATIC_FREQUENCY = 2.0  # natural frequency of a static node on its support, in units of the first rotor mode
CHAIN_CONTACT_STIFFNESS = 2.0  # contact stiffness, in units of the first rotor mode's modal stiffness
CHAIN_FRICTION = 0.05
CHAIN_SPEED = 0.95  # the speed the clearances are set for, just below the first rotor mode
CHAIN_CLEARANCE_SHARE = 1.0  # clearance as a share of the linear orbit's radius at the station
CHAIN_ECCENTRICITY = 0.3  # offset of each ring (eps_s, along x), as a share of its clearance: a partial rub


def rotor_chain(n_dof: int, n_stations: int, **law):
    """A shaft of point masses joined by springs on two end bearings, rubbing at ``n_stations`` casing rings.

    ``n_dof = 2 (n_rotor + n_stations)``: ``n_rotor`` rotor nodes of equal
    mass (total 1) in a chain of shaft springs, a bearing spring to ground at
    each end, and one static node (mass `CHAIN_STATIC_MASS`, on its own
    support) per station, against which the rotor node under it rubs. The
    stiffnesses are scaled so that the first rotor mode has frequency 1; the
    unbalance (1 at the middle node) drives it near `CHAIN_SPEED`, and each
    station's clearance is `CHAIN_CLEARANCE_SHARE` of the linear orbit's
    radius there, so that every station rubs. ``law`` overrides the
    stations' contact-law fields. Returns a `rubdyn.model.assembly.Assembly`.
    """
    from rubdyn.model.assembly import Assembly, Station

    n_nodes = n_dof // 2
    n_rotor = n_nodes - n_stations
    if n_dof % 2 or n_stations < 1 or n_rotor < max(n_stations, 1):
        raise ValueError(f"{n_dof} DOFs cannot hold {n_stations} stations on distinct rotor nodes")
    m = 1.0 / n_rotor
    k_rot = np.zeros((n_rotor, n_rotor))
    for i in range(n_rotor - 1):
        k_rot[i : i + 2, i : i + 2] += np.array([[1.0, -1.0], [-1.0, 1.0]])
    k_rot[0, 0] += 1.0
    k_rot[-1, -1] += 1.0
    w1 = math.sqrt(np.linalg.eigvalsh(k_rot / m)[0])
    k_rot /= w1 * w1  # first rotor mode at frequency 1
    at = [round((j + 1) * (n_rotor + 1) / (n_stations + 1)) - 1 for j in range(n_stations)]
    mid = n_rotor // 2
    M = np.zeros((n_dof, n_dof))
    K = np.zeros((n_dof, n_dof))
    C = np.zeros((n_dof, n_dof))
    names = []
    for i in range(n_rotor):
        names += [f"rotor{i}_x", f"rotor{i}_y"]
    for j in range(n_stations):
        names += [f"ring{j}_x", f"ring{j}_y"]
    for axis in range(2):
        idx = [2 * i + axis for i in range(n_rotor)]
        M[idx, idx] = m
        K[np.ix_(idx, idx)] = k_rot
        C[idx, idx] = 2.0 * CHAIN_ZETA * m  # mass-proportional: zeta at the first mode
        for j in range(n_stations):
            s = 2 * (n_rotor + j) + axis
            ks = CHAIN_STATIC_MASS * CHAIN_STATIC_FREQUENCY**2
            M[s, s] = CHAIN_STATIC_MASS
            K[s, s] = ks
            C[s, s] = 2.0 * CHAIN_ZETA * math.sqrt(ks * CHAIN_STATIC_MASS)
    a = np.zeros(n_dof)
    b = np.zeros(n_dof)
    a[2 * mid] = b[2 * mid + 1] = m  # unbalance m eps at the middle node: Omega^2 m eps e^{i Omega t}
    w = CHAIN_SPEED
    X = np.linalg.solve(K - w * w * M + 1j * w * C, w * w * (a - 1j * b))  # q = Re(X e^{i w t})
    modal_k = 1.0  # first mode: unit total mass at unit frequency
    stations = []
    for j, node in enumerate(at):
        radius = abs(X[2 * node] - X[2 * (n_rotor + j)])
        fields = dict(
            clearance=CHAIN_CLEARANCE_SHARE * radius,
            stiffness=CHAIN_CONTACT_STIFFNESS * modal_k,
            friction=CHAIN_FRICTION,
            static_offset=(CHAIN_ECCENTRICITY * CHAIN_CLEARANCE_SHARE * radius, 0.0),
        )
        fields.update(law)
        stations.append(
            Station(
                name=f"ring{j}",
                rotor_dofs=(2 * node, 2 * node + 1),
                static_dofs=(2 * (n_rotor + j), 2 * (n_rotor + j) + 1),
                **fields,
            )
        )
    return Assembly(M=M, C=C, K=K, a=a, b=b, stations=tuple(stations), dof_names=tuple(names))
