"""Harmonic balance by alternating frequency/time (AFT) on the real model (docs/theory.md §8).

A periodic response of period ``T = 2 pi/Omega`` is written per DOF in a real
Fourier basis with the constant term,

    q_i(theta) = Q[i, 0] + sum_k Q[i, 2k-1] cos(k theta) + Q[i, 2k] sin(k theta),   theta = Omega t,

``k = 1..H``. The wing breaks rotational symmetry and the stator offset makes
the orbit off-centre, so no complex (whirl) shortcut is taken. Galerkin
projection of

    M q'' + C q' + K q = Omega^2 (a cos + b sin) + B f_c(q, q', t)

(the matrices of `rubdyn.model.system.build`, the equations time integration uses)
gives the residual, with ``D`` the derivative in coefficient space,

    R(Q, Omega) = Omega^2 M Q D^2 + Omega C Q D + K Q - Omega^2 [a | b]_1 - B P f_c(E Q^T, Omega dE Q^T).

AFT: the coefficients are synthesised at phases in the time domain, the true
piecewise contact law is evaluated there with the compiled
`rubdyn.model.contact.contact_force_cs` (zero where ``|d| <= h``), and the force is
projected back onto the basis. Two placements of the phases
(``quadrature``):

- ``"events"`` (default): the contact switches of the orbit (roots of
  ``|d|^2 - h^2`` of its Fourier series, grazing arcs between grid points
  included) are located first, and the projection integral is taken over the
  contact arcs only, by Gauss-Legendre rules on sub-arcs (uniform
  trapezoidal samples, which are spectrally accurate, when the contact is
  permanent). The force is smooth on each arc, so the projection is accurate
  to rounding and the residual is as smooth as the continuous Galerkin
  residual (continuously differentiable; only a grazing onset of a new arc
  bends the branch sharply).
- ``"uniform"``: the classical ``N`` equally spaced samples. The kink of the
  force at ``|d| = h`` then aliases at ``O(N^-2)`` and the discrete residual
  has a corner each time a sample crosses ``|d| = h``; kept for comparison.

The Jacobian is analytic, not finite differences: the compiled
`rubdyn.model.contact.contact_jacobian_cs` at every phase, pushed through the same
synthesis and projection,

    dR/dQ = lin(Omega) - B P [J_q(t_j) E + Omega J_v(t_j) dE].

The contact arcs move with ``Q``; since the force vanishes at their ends
(``c_c = 0``) that adds nothing (Leibniz), and with contact damping, where the
force jumps there, the boundary terms are added. ``dR/dOmega`` is analytic as
well (the damping force is linear in the velocities, which scale with
``Omega`` at fixed ``Q``). So the Jacobian is exact to the accuracy of the
quadrature, and Newton's method converges quadratically down to rounding.

With several contact stations (docs/theory.md §14) every station has its own
contact arcs and quadrature; its force enters through its two columns of
``B`` and its gap map ``S_s`` (``d_s = S_s q + offsets``), and the contact
terms of ``R`` and of the Jacobians are sums over the stations.

Unknowns are ordered DOF-major: ``x[i * L + k] = Q[i, k]``, ``L = 2H + 1``.

The pieces live in modules of one job each: the Fourier basis
(`rubdyn.hb.basis`), the AFT kernels (`rubdyn.hb.aft`), the Newton corrector
(`rubdyn.hb.solver`) and the orbit measures (`rubdyn.hb.orbit_measures`); this
module assembles the problem (`HarmonicBalance`, `make_problem`) and solves
one point (`harmonic_balance`). It still gives every name it held before
that split (the old import path is kept for one release).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from rubdyn import model
from rubdyn.config import units
from rubdyn.config.checks import check_speed
from rubdyn.config.schema import Config
from rubdyn.errors import ConfigError, shown
from rubdyn.hb import stability as _stability
from rubdyn.hb.aft import (  # noqa: F401  (re-exported: the former names of this module)
    _GAUSS_W,
    _GAUSS_X,
    GAUSS_ORDER,
    QUADRATURES,
    ROOT_OF_GAP,
    ROOT_OF_SLOPE,
    Quadrature,
    StationAFT,
    _bracketed_root,
    _gap_series,
    arc_nodes,
    contact_arcs_of,
    contact_switches,
    contact_weights,
    gap_coefficients,
    gap_function,
    normal_forces,
)
from rubdyn.hb.assembly import _NO_BOUNDARY, _NO_PROJECTION, _stacked, assemble_jacobian  # noqa: F401  (re-exported)
from rubdyn.hb.basis import (  # noqa: F401  (re-exported: the former names of this module)
    DEFAULT_HARMONICS,
    MAX_HARMONICS,
    FourierBasis,
    basis_at,
    check_harmonics,
    coefficients,
    default_samples,
    fourier_basis,
    series_modulus2,
    split_coefficients,
    synthesis_matrix,
    time_series,
)
from rubdyn.hb.orbit_measures import (  # noqa: F401  (re-exported: the former names of this module)
    GENERAL,
    MEASURES,
    STATION_MEASURE_NAMES,
    STATION_MEASURES,
    _max_modulus,
    hardest_station,
    max_modulus,
    max_normal_force,
    measures,
    overall_measures,
    station_measures,
    union_share,
)
from rubdyn.hb.solver import LADDER_HARMONICS, NewtonResult, newton, solve  # noqa: F401  (re-exported)
from rubdyn.hb.strategies import StabilityMethod, stability_of
from rubdyn.io import provenance
from rubdyn.model.contact import aft_contact
from rubdyn.model.handle import Model, config_and_system
from rubdyn.model.parameters import (  # noqa: F401  (P_EXP ... as before: imported here by former users)
    P_CC,
    P_ERX,
    P_ERY,
    P_ESX,
    P_ESY,
    P_EXP,
    P_H,
    P_KC,
    P_RX,
    P_RY,
    P_SX,
    P_SY,
)
from rubdyn.model.tables import SpeedTables
from rubdyn.post import stations as _stations


@dataclass(eq=False)
class Evaluation:
    """The residual ``R`` of `HarmonicBalance.evaluation` at one point and the pieces of its Jacobians.

    ``count`` is the number of phases in contact (over all stations);
    ``stations`` holds the part of each station that has phases in contact.
    """

    problem: HarmonicBalance
    Q: np.ndarray
    omega: float
    contact_scale: float
    _QD: np.ndarray = field(repr=False)
    _QDD: np.ndarray = field(repr=False)
    R: np.ndarray | None = None
    count: int = 0
    scale: float = 1.0  # `HarmonicBalance.residual_scale` at this point
    stations: list[StationAFT] = field(default_factory=list, repr=False)

    def jacobians(self, scale: float = 1.0, out: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(scale dR/dQ, dR/dOmega)`` (flat); with ``out`` (``size x (size + 1)``) written into it, side by side.

        The contact part is the exact Jacobian of the AFT force (module doc),
        summed over the stations: ``- B_s P_s [J_q(t_j) E + Omega J_v(t_j) dE] S_s``.
        """
        pb = self.problem
        sys = pb.system
        n, L = pb.n_dof, pb.basis.size
        nL = n * L
        n_st = sys.n_stations
        w = self.omega
        cs = self.contact_scale
        if out is None:
            out = np.empty((nL, nL + 1))
        J = out[:, :nL]
        dRdw = 2.0 * w * (sys.M @ self._QDD) + pb.linear_at(w)[1] @ self._QD - 2.0 * w * pb._load
        if pb._tables is not None:
            dK, dC = pb._tables.slopes(w)
            dRdw += w * (dC @ self._QD) + dK @ self.Q
        lin_c, lin_k = pb._lin_values(w)
        active = boundary = 0  # bitmasks of the stations in contact, and of those with Leibniz terms
        parts = [part for part in self.stations if part.count > 0]
        G_of, Gb_of = {}, {}
        for part in parts:
            k = part.station
            # the force depends on the state through the gap d = S q (and d' = S q'): project
            # df/dd and df/dd' (the rotor-node columns of the state Jacobian), then spread with S
            W = np.empty((part.E.shape[0], 4 * L))
            rx, ry = pb._rotor_cols[k]
            contact_weights(part.JF, part.E, part.dE, w, n, pb._moving[k], rx, ry, W)
            G_of[k] = part.P @ W
            active |= 1 << k
            quad = part.quad
            if pb._damped[k] and quad.arcs.shape[0] and not quad.full:
                Gb_of[k] = pb._boundary_terms(self.Q, w, quad, k)
                boundary |= 1 << k
        G = _stacked(G_of, n_st, (L, 4 * L), _NO_PROJECTION)
        Gb = _stacked(Gb_of, n_st, (L, 2, n, L), _NO_BOUNDARY)
        assemble_jacobian(
            w,
            pb._lin_ptr,
            pb._lin_cols,
            pb._lin_m,
            lin_c,
            lin_k,
            G,
            Gb,
            pb._gap_map,
            sys.B,
            active,
            boundary,
            cs,
            float(scale),
            J,
        )
        for part in parts:
            if pb._moving[part.station]:
                dRdw -= cs * (pb._B_blocks[part.station] @ (part.P @ part.dF).T)
        out[:, nL] = dRdw.ravel()
        return J, out[:, nL]


@dataclass(frozen=True, eq=False)
class HarmonicBalance:
    """The HB residual of one config and basis: ``R(Q, Omega)`` and its exact derivatives.

    ``Q`` is an ``(n_dof, L)`` array or its DOF-major flattening.
    ``contact_scale`` multiplies the contact force (1: the model; 0: linear),
    used by the contact homotopy of `solve`. Every contact station of the
    system contributes its force on its own contact arcs (docs/theory.md §14).
    """

    cfg: Config
    system: model.System
    basis: FourierBasis
    kind: str
    _gap_map: np.ndarray = field(repr=False)  # S[s] with d_s = S[s] q + offsets (from model.gap_cs), per station
    # nonzero entries of the linear part of dR/dQ, w^2 kron(M, D^2^T) + w kron(C, D^T) + kron(K, I)
    _lin_ptr: np.ndarray = field(repr=False)
    _lin_cols: np.ndarray = field(repr=False)
    _lin_m: np.ndarray = field(repr=False)
    _lin_c: np.ndarray = field(repr=False)
    _lin_k: np.ndarray = field(repr=False)
    _load: np.ndarray = field(repr=False)
    _B_blocks: tuple[np.ndarray, ...] = field(repr=False)  # B[:, 2s:2s+2]: station s's force input
    _rotor_cols: tuple[tuple[int, int], ...] = field(repr=False)  # the indices of station s's rotor node in q
    _moving: tuple[bool, ...] = field(repr=False)  # station s's force depends on the velocities
    _damped: tuple[bool, ...] = field(repr=False)  # station s has contact damping (its force jumps at a switch)
    _arc_memo: dict = field(default_factory=dict, repr=False)
    #: a linear part tabulated over speed (`rubdyn.model.tables.SpeedTables`, docs/theory.md §15), else None
    _tables: Any = field(default=None, repr=False)
    _lin_index: tuple | None = field(default=None, repr=False)  # (i, m, k, l) of each nonzero of the linear part

    def linear_at(self, w: float) -> tuple[np.ndarray, np.ndarray]:
        """``K(w)``, ``C(w)``: the system's, or their interpolation in its speed table."""
        if self._tables is None:
            return self.system.K, self.system.C
        return self._tables.at(w)

    def _lin_values(self, w: float) -> tuple[np.ndarray, np.ndarray]:
        """The nonzero entries of ``kron(C(w), D^T)`` and ``kron(K(w), I)`` (those of the problem at one speed)."""
        if self._tables is None:
            return self._lin_c, self._lin_k
        i, m, k, l = self._lin_index
        K, C = self._tables.at(w)
        D = self.basis.D
        return np.ascontiguousarray(C[i, m] * D.T[k, l]), np.ascontiguousarray(K[i, m] * (k == l))

    @property
    def n_dof(self) -> int:
        return self.system.n_dof

    @property
    def n_stations(self) -> int:
        return self.system.n_stations

    @property
    def length_scale(self) -> float:
        """The clearance ``h`` (the smallest of the stations'): the length unit of tolerances and continuation."""
        return float(model.clearance(self.system.stations).min())

    @property
    def size(self) -> int:
        """Number of unknowns ``n_dof (2H + 1)``."""
        return self.system.n_dof * self.basis.size

    def shape(self, Q: np.ndarray) -> np.ndarray:
        return np.asarray(Q, dtype=float).reshape(self._dims)

    @functools.cached_property
    def _dims(self) -> tuple[int, int]:
        return self.system.n_dof, self.basis.size

    def states(self, Q: np.ndarray, omega: float) -> np.ndarray:
        """First-order states ``[q, q']`` at the AFT phases, shape ``(N, 2 n_dof)``."""
        Q = self.shape(Q)
        return np.ascontiguousarray(np.hstack([self.basis.E @ Q.T, omega * (self.basis.dE @ Q.T)]))

    def state_at(self, Q, omega: float, theta: float = 0.0) -> np.ndarray:
        """The first-order state ``[q, q']`` of the orbit at phase ``theta`` (default: excitation phase 0)."""
        Q = self.shape(Q)
        e = synthesis_matrix(self.basis.harmonics, np.array([theta]))[0]
        return np.concatenate([Q @ e, omega * (Q @ self.basis.D) @ e])

    def arcs(self, Q, omega: float | None = None, station: int = 0) -> tuple[tuple[tuple[float, float], ...], bool]:
        """Contact arcs ``((start, end), ...)`` of one station along the orbit and whether its contact is permanent.

        With ``no-pull`` contact damping the arcs end where the normal force
        falls to zero (which needs ``omega``); otherwise where ``|d| = h``.
        """
        Q = np.ascontiguousarray(self.shape(Q))
        key = (Q.tobytes(), None if omega is None else float(omega))
        # the last orbit asked for, per station: post-processing asks for it several times
        memo = self._arc_memo.setdefault(station, {})
        if memo.get("key") != key:
            arcs, full = self._arcs(Q, omega, station)
            memo["key"], memo["value"] = key, (tuple((float(a), float(b)) for a, b in arcs), bool(full))
        return memo["value"]

    def _arcs(self, Q, omega: float | None = None, station: int = 0) -> tuple[np.ndarray, bool]:
        par = self.system.stations[station]
        gx, gy = gap_coefficients(self, Q, station)
        arcs, full = contact_arcs_of(gx, gy, model.clearance(par) ** 2, self.basis.ET, self.basis.dET)
        if omega is not None and model.no_pull_damped(par) and arcs.shape[0]:
            arcs, full = self._pushing(Q, float(omega), arcs, full, station)
        return arcs, full

    def _pushing(self, Q, omega: float, arcs: np.ndarray, full: bool, station: int = 0) -> tuple[np.ndarray, bool]:
        """The parts of the geometric arcs where a no-pull normal force pushes (`rubdyn.model.contact.normal_force` > 0).

        There the force is continuous (it falls to zero), so these ends add no
        Leibniz terms; the force only jumps where contact starts.
        """
        from scipy.optimize import brentq

        Q = self.shape(Q)
        n, par = self.n_dof, self.system.stations[station]
        H = self.basis.harmonics

        def force(theta: float) -> float:
            E, dE = basis_at(H, np.array([theta]))
            y = np.concatenate([Q @ E[0], omega * (Q @ dE[0])])
            return model.normal_force(y, n, math.cos(theta), math.sin(theta), omega, par)

        pieces = []
        for a, b in arcs:
            theta = np.linspace(
                a, b, 2 * GAUSS_ORDER * max(2, int(math.ceil((b - a) * self.basis.samples / (2.0 * np.pi)))) + 1
            )
            E, dE = basis_at(H, theta)
            Y = np.ascontiguousarray(np.hstack([E @ Q.T, omega * (dE @ Q.T)]))
            values = np.empty(theta.size)
            normal_forces(Y, n, E, omega, par, values)
            push = values > 0.0
            start = a if push[0] else None
            for j in np.flatnonzero(push[1:] != push[:-1]) + 1:
                root = brentq(force, theta[j - 1], theta[j], xtol=1e-14)
                if push[j]:
                    start = root
                else:
                    pieces.append((start, root))
                    start = None
            if start is not None:
                pieces.append((start, b))
        if full:
            if len(pieces) == 1 and pieces[0] == (arcs[0, 0], arcs[0, 1]):
                return arcs, True
            if len(pieces) > 1 and pieces[0][0] == 0.0 and pieces[-1][1] == 2.0 * np.pi:
                pieces = [(pieces[-1][0], pieces[0][1] + 2.0 * np.pi)] + pieces[1:-1]
        return np.array(pieces, dtype=float).reshape(-1, 2), False

    def quadrature(self, Q, omega: float | None = None, station: int = 0) -> Quadrature:
        """Where one station's contact force is sampled (see the module doc, ``quadrature``)."""
        b = self.basis
        uniform = np.full(b.samples, 1.0 / b.samples)
        if self.kind == "uniform":
            return Quadrature(b.theta, uniform, np.zeros((0, 2)), False)
        arcs, full = self._arcs(Q, omega, station)
        if full:
            return Quadrature(b.theta, uniform, arcs, True)
        if arcs.shape[0] == 0:
            return Quadrature(np.zeros(0), np.zeros(0), arcs, False)
        theta, weights = arc_nodes(arcs, 2.0 * np.pi * GAUSS_ORDER / b.samples, _GAUSS_X, _GAUSS_W)
        return Quadrature(theta, weights, arcs, False)

    def evaluate(self, Q, omega: float, *, jacobian: bool = True, contact_scale: float = 1.0):
        """``(R, dR/dQ, dR/dOmega, n_contact)``: flat residual, its exact Jacobians, phases in contact.

        Without ``jacobian`` the two derivatives are ``None``.
        """
        ev = self.evaluation(Q, omega, contact_scale=contact_scale)
        if not jacobian:
            return ev.R, None, None, ev.count
        J, dRdw = ev.jacobians()
        return ev.R, J, dRdw, ev.count

    def evaluation(self, Q, omega: float, *, contact_scale: float = 1.0) -> Evaluation:
        """The residual at ``(Q, omega)``, with what its Jacobians are assembled from (`Evaluation.jacobians`).

        A solver that may not need the Jacobian of a trial point (a rejected
        Newton step) computes the residual only and the Jacobian on demand,
        without evaluating the contact force again. Each station's force is
        sampled on its own quadrature and enters through its columns of ``B``.
        """
        b = self.basis
        sys = self.system
        Q = self.shape(Q)
        w = float(omega)
        D = b.D
        QD = Q @ D
        QDD = QD @ D
        K, C = self.linear_at(w)
        KQ = K @ Q
        MQDD = sys.M @ QDD
        R = w * w * MQDD + w * (C @ QD) + KQ - w * w * self._load
        ev = Evaluation(self, Q, w, contact_scale, QD, QDD)
        ev.scale = self._scale_of(KQ, MQDD, w)
        on_grid = None  # the uniform phases' basis, projection and states, shared by the stations that use them
        for k in range(sys.n_stations):
            quad = self.quadrature(Q, w, k)
            N = quad.theta.size
            if N == 0:
                continue
            if quad.theta is b.theta:
                if on_grid is None:
                    on_grid = self._sampled(Q, w, quad, b.E, b.dE, b.cos1, b.sin1)
                E, dE, cs, sn, P, Y = on_grid
            else:
                E, dE = basis_at(b.harmonics, quad.theta)
                cs, sn = np.ascontiguousarray(E[:, 1]), np.ascontiguousarray(E[:, 2])
                E, dE, cs, sn, P, Y = self._sampled(Q, w, quad, E, dE, cs, sn)
            F = np.empty((N, 2))
            JF = np.empty((N, 2, 2 * self.n_dof))
            dF = np.empty((N, 2))
            count = aft_contact(Y, self.n_dof, cs, sn, w, sys.stations[k], F, JF, dF)
            R -= contact_scale * (self._B_blocks[k] @ (P @ F).T)
            ev.count += count
            ev.stations.append(StationAFT(k, quad, E, dE, P, JF, dF, count))
        ev.R = R.ravel()
        return ev

    @staticmethod
    def _sampled(Q, w, quad, E, dE, cs, sn):
        """``(E, dE, cos, sin, P, Y)`` at the phases of ``quad``: basis, projection onto it and the states there."""
        # projection: coefficient k of f is (1/pi) int f e_k (k >= 1), (1/2 pi) int f (k = 0)
        P = (E * (2.0 * quad.weights)[:, None]).T
        P[0] *= 0.5
        Y = np.ascontiguousarray(np.hstack([E @ Q.T, w * (dE @ Q.T)]))
        return E, dE, cs, sn, P, Y

    def _boundary_terms(self, Q, omega: float, quad: Quadrature, station: int = 0) -> np.ndarray:
        """Leibniz terms of one station's moving arc ends, ``+- f(theta_r) e_k(theta_r) d theta_r / dQ`` (``c_c > 0``).

        The force jumps there by its damping part; ``d theta_r/dQ = -(dg/dQ)/(dg/dtheta)``
        with ``g = |d|^2 - h^2``.
        """
        par = self.system.stations[station]
        b = self.basis
        n, L = self.n_dof, b.size
        h2 = model.clearance(par) ** 2
        gx, gy = gap_coefficients(self, Q, station)
        G = np.zeros((L, 2, n, L))
        sel = self._gap_map[station]  # d = sel q + offsets
        norm = np.full(L, 1.0 / np.pi)
        norm[0] = 0.5 / np.pi
        for a, e in quad.arcs:
            for th, sign in ((a, -1.0), (e, 1.0)):
                g1 = gap_function(gx, gy, h2, th)[1]
                if g1 == 0.0:
                    continue
                basis = synthesis_matrix(b.harmonics, np.array([th]))[0]
                y = np.concatenate([Q @ basis, omega * (Q @ b.D) @ basis])
                cth, sth = math.cos(th), math.sin(th)
                if model.no_pull_damped(par) and model.normal_force(y, n, cth, sth, omega, par) <= 0.0:
                    continue  # a no-pull force has already fallen to zero (continuously) at this end
                fx, fy = model.contact_force_cs(y, n, cth, sth, omega, par)
                dx, dy = basis @ gx, basis @ gy
                dgdq = 2.0 * (dx * sel[0] + dy * sel[1])  # (n,), times basis over l
                dtheta = -np.outer(dgdq, basis) / g1  # (n, L)
                force = np.array([fx, fy])
                G += sign * (norm * basis)[:, None, None, None] * force[None, :, None, None] * dtheta[None, None, :, :]
        return G

    def residual_scale(self, Q, omega: float) -> float:
        """Size of the terms of the residual (for relative tolerances; `Evaluation.scale` at an evaluated point)."""
        Q = self.shape(Q)
        w = float(omega)
        D = self.basis.D
        return self._scale_of(self.linear_at(w)[0] @ Q, self.system.M @ (Q @ D @ D), w)

    def _scale_of(self, KQ: np.ndarray, MQDD: np.ndarray, w: float) -> float:
        terms = (np.abs(KQ).max(), w * w * np.abs(MQDD).max(), w * w * np.abs(self._load).max())
        return max(max(terms), 1e-300)

    def linear_guess(self, omega: float) -> np.ndarray:
        """Coefficients of the no-contact steady response (`rubdyn.model.system.linear_response`).

        At an undamped natural frequency there is none (the dynamic stiffness is
        singular): the guess is then zero, the HB counterpart of a start from rest.
        """
        Q = np.zeros((self.n_dof, self.basis.size))
        if self._tables is not None:
            from rubdyn.model.tables import system_at_speed

            X = model.linear_response(self.cfg, omega, system_at_speed(self.system, omega), finite=True)
        else:
            X = model.linear_response(self.cfg, omega, self.system, finite=True)
        if X is not None:
            Q[:, 1] = X.real  # Re(X e^{i theta}) = Re X cos - Im X sin
            Q[:, 2] = -X.imag
        return Q

    def with_harmonics(self, harmonics: int, samples: int | None = None) -> HarmonicBalance:
        return make_problem(self.cfg, harmonics, samples, quadrature=self.kind, system=self.system)

    def resize(self, Q: np.ndarray, harmonics: int) -> np.ndarray:
        """Coefficients padded with zeros (or truncated) to ``harmonics``."""
        Q = np.asarray(Q, dtype=float).reshape(self.n_dof, -1)
        L = 2 * harmonics + 1
        out = np.zeros((self.n_dof, L))
        m = min(L, Q.shape[1])
        out[:, :m] = Q[:, :m]
        return out


def make_problem(
    cfg: Config,
    harmonics: int = DEFAULT_HARMONICS,
    samples: int | None = None,
    *,
    quadrature: str = "events",
    system: model.System | None = None,
) -> HarmonicBalance:
    """The `HarmonicBalance` problem of a config with ``harmonics`` harmonics.

    ``samples`` is the number of uniform AFT phases (``"uniform"``) or of the
    grid that brackets the contact switches and sets the density of the Gauss
    rules (``"events"``); default `default_samples`. ``system``: the model to
    balance (default ``rubdyn.model.build(cfg)``), e.g. a system of several
    contact stations from `rubdyn.model.system.from_assembly`; ``cfg`` then
    gives the solver settings and provenance only.
    """
    H = check_harmonics(harmonics)
    if quadrature not in QUADRATURES:
        raise ConfigError(f"quadrature must be one of {', '.join(QUADRATURES)}, got {shown(quadrature)}", "quadrature")
    basis = fourier_basis(H, samples)
    sys = system if system is not None else model.build(cfg)
    L = basis.size
    D = basis.D
    eye = np.eye(L)
    load = np.zeros((sys.n_dof, L))
    load[:, 1] = sys.a
    load[:, 2] = sys.b
    tables = SpeedTables.of_system(sys)
    K, C = (sys.K, sys.C) if tables is None else tables.pattern()
    k_m, k_c, k_k = np.kron(sys.M, (D @ D).T), np.kron(C, D.T), np.kron(K, eye)
    rows, cols = np.nonzero((k_m != 0.0) | (k_c != 0.0) | (k_k != 0.0))
    return HarmonicBalance(
        cfg=cfg,
        system=sys,
        basis=basis,
        kind=quadrature,
        _gap_map=gap_map(sys),
        _lin_ptr=np.searchsorted(rows, np.arange(k_m.shape[0] + 1)),
        _lin_cols=cols,
        _lin_m=np.ascontiguousarray(k_m[rows, cols]),
        _lin_c=np.ascontiguousarray(k_c[rows, cols]),
        _lin_k=np.ascontiguousarray(k_k[rows, cols]),
        _load=load,
        _B_blocks=tuple(np.ascontiguousarray(sys.B[:, 2 * k : 2 * k + 2]) for k in range(sys.n_stations)),
        _rotor_cols=tuple(model.station_dofs(par)[:2] for par in sys.stations),
        _moving=tuple(bool(model.velocity_dependent(par)) for par in sys.stations),
        _damped=tuple(model.contact_damped(par) for par in sys.stations),
        _tables=tables,
        _lin_index=None if tables is None else (rows // L, cols // L, rows % L, cols % L),
    )


def gap_map(system: model.System) -> np.ndarray:
    """``S`` (``n_stations x 2 x n_dof``) with ``d_s = S[s] q + offsets``, read off `rubdyn.model.contact.gap_cs`.

    ``gap_cs`` is affine in ``q``; a station's gap is its rotor node's
    position minus its static node's, so the contact Jacobian's columns for
    the rotor node are ``df/dd``.
    """
    n = system.n_dof
    S = np.zeros((system.n_stations, 2, n))
    for k, row in enumerate(system.stations):
        par = model.without_offsets(row)  # the linear part alone: no rounding of offset + 1 - offset
        y = np.zeros(2 * n)
        for m in range(n):
            y[:] = 0.0
            y[m] = 1.0
            S[k, :, m] = model.gap_cs(y, 1.0, 0.0, par)
        rx, ry = model.station_dofs(par)[:2]
        if not (S[k, 0, rx] == 1.0 and S[k, 1, ry] == 1.0 and S[k, 0, ry] == 0.0 and S[k, 1, rx] == 0.0):
            raise AssertionError("gap d must be rotor position minus stator position")
    return S


def state_at(problem: HarmonicBalance, Q, omega: float, theta: float = 0.0) -> np.ndarray:
    """The first-order state ``[q, q']`` of the orbit at phase ``theta`` (`HarmonicBalance.state_at`)."""
    return problem.state_at(Q, omega, theta)


# --------------------------------------------------------------------------
# public one-point solve
# --------------------------------------------------------------------------


@_stability.with_solver_threads
def harmonic_balance(
    cfg: Model | Config,
    speed: float,
    *,
    harmonics: int = DEFAULT_HARMONICS,
    samples: int | None = None,
    quadrature: str = "events",
    guess=None,
    stability: str | StabilityMethod = "floquet",
    tol: float = 1e-10,
    max_iter: int = 30,
    system: model.System | None = None,
) -> xr.Dataset:
    """Periodic (period ``2 pi/Omega``) response at ``speed = Omega/omega_r`` by AFT harmonic balance.

    ``guess``: an ``(n_dof, 2H+1)`` coefficient array, or a Dataset from this
    function (any harmonic count); default the linear response, with a contact
    homotopy if Newton's method fails from it. ``stability``: ``"floquet"``
    (monodromy matrix along the orbit), ``"hill"`` or ``"none"``, or a
    `rubdyn.hb.strategies.StabilityMethod` object (those strings are its aliases).

    Returns a Dataset with ``fourier_cos``/``fourier_sin`` (``dof``,
    ``harmonic``), the Newton history (``newton_residual`` on ``iteration``),
    Floquet multipliers, and attributes: ``converged``, max amplitudes,
    contact fraction, ``stability`` label, settings and provenance.
    ``system``: the model to balance instead of the config's (`make_problem`);
    a general system (docs/theory.md §14) adds each station's measures on a
    ``station`` dimension (`station_measures`). ``cfg``: a `rubdyn.Model` (its system is not rebuilt) or a Config.
    """
    cfg, system = config_and_system(cfg, system=system)
    omega = check_speed(speed)
    method = stability_of(stability)
    problem = make_problem(cfg, harmonics, samples, quadrature=quadrature, system=system)
    res, how = solve(problem, omega, as_guess(problem, guess), tol=tol, max_iter=max_iter)
    mult = method.multipliers(problem, res.Q, omega) if method.computes and res.converged else None
    return point_dataset(problem, omega, res, how, mult, method.name)


def as_guess(problem: HarmonicBalance, guess) -> np.ndarray | None:
    """A starting point for ``problem``: ``None``, an ``(n_dof, 2H'+1)`` array or an HB Dataset (point or branch point),
    padded with zeros or truncated to the problem's harmonics."""
    if guess is None:
        return None
    if isinstance(guess, xr.Dataset):
        if "arc_length" in guess.dims:
            raise ConfigError("guess: pass one branch point (ds.isel(arc_length=k)), not a whole branch")
        guess = coefficients(units.normalised(guess))
    guess = np.asarray(guess, dtype=float)
    if guess.ndim != 2 or guess.shape[0] != problem.n_dof or guess.shape[1] % 2 != 1:
        raise ConfigError(f"guess must be an array of shape ({problem.n_dof}, 2H+1), got {guess.shape}")
    if not np.all(np.isfinite(guess)):
        raise ConfigError("guess has non-finite coefficients")
    return problem.resize(guess, problem.basis.harmonics)


def point_dataset(problem: HarmonicBalance, omega: float, res: NewtonResult, how: str, mult, method: str) -> xr.Dataset:
    cfg = problem.cfg
    cos, sin = split_coefficients(res.Q)
    dofs = list(problem.system.dof_names)
    H = problem.basis.harmonics
    data = {
        "fourier_cos": (
            ("dof", "harmonic"),
            cos,
            {"quantity": "length", "long_name": "cos(k Omega t) coefficient (k = 0: mean)"},
        ),
        "fourier_sin": (("dof", "harmonic"), sin, {"quantity": "length", "long_name": "sin(k Omega t) coefficient"}),
        "newton_residual": (
            "iteration",
            np.array(res.residuals),
            {"quantity": "dimensionless", "long_name": "max |R| / size of its terms"},
        ),
    }
    attrs = provenance(cfg)
    attrs.update(
        {
            "analysis": "harmonic balance",
            "speed": omega,
            "harmonics": H,
            "aft_samples": problem.basis.samples,
            "converged": bool(res.converged),
            "newton_iterations": int(res.iterations),
            "start": how,
            "message": res.message,
            "stability_method": method,
        }
    )
    if res.converged:
        attrs.update(measures(problem, res.Q, omega))
    else:
        attrs.update({k: math.nan for k in MEASURES})
    general = problem.system.formulation == GENERAL
    if general:
        per = (
            station_measures(problem, res.Q, omega)
            if res.converged
            else {k: np.full(problem.n_stations, math.nan) for k in STATION_MEASURES}
        )
        for k in STATION_MEASURES:
            data[f"station_{k}"] = ("station", per[k], {"long_name": STATION_MEASURE_NAMES[k]})
        attrs["hardest_station"] = problem.system.station_names[hardest_station(per)] if res.converged else ""
    if mult is not None:
        data["multiplier_x"] = ("multiplier", mult.real, {"long_name": "Floquet multiplier, real part"})
        data["multiplier_y"] = ("multiplier", mult.imag, {"long_name": "Floquet multiplier, imaginary part"})
        attrs["max_multiplier_modulus"] = _stability.max_modulus(mult)
        attrs["stability"] = _stability.label(mult)
    else:
        attrs["stability"] = "unknown"
    coords = {"dof": dofs, "harmonic": np.arange(H + 1), "iteration": np.arange(len(res.residuals))}
    if general:
        coords.update(_stations.station_coords(problem.system))
    if mult is not None:
        coords["multiplier"] = np.arange(mult.size)
    return units.finish(xr.Dataset(data, coords=coords, attrs=attrs), units.scales_of(cfg), {"speed": "speed"})
