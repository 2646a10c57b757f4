"""Craig-Bampton reduction of a finite-element rotor (docs/theory.md §15).

The interface degrees of freedom (the x, y of the contact, unbalance and
casing-bearing nodes) stay physical; the rest are replaced by the static
constraint modes ``Psi = -K_ii^-1 K_ib`` and the fixed-interface normal modes
``K_ii phi = omega^2 M_ii phi`` up to a cutoff frequency. Every matrix (``M``,
``K(Omega)``, ``C(Omega)``, ``G``) is projected on the one real basis ``T``,
``X_r = T^T X T``, so a speed-dependent matrix is reduced speed by speed with
no further approximation than the basis. The basis is built from the
stiffness at one reference speed (its symmetric part: bearings' cross
coupling is not a stiffness of the basis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from rubdyn.config.constants import RAD_PER_REV
from rubdyn.errors import ConfigError


@dataclass(frozen=True)
class Basis:
    """A Craig-Bampton basis: ``q_full = T q_r``, ``q_r = [interface DOFs, modal coordinates]``.

    ``interface`` are the full-model indices kept physical (``q_r[:len(interface)]``
    equals ``q_full[interface]`` exactly); ``frequencies`` the fixed-interface
    natural frequencies kept (Hz); ``dropped`` the lowest one left out (Hz,
    ``inf`` if none was).
    """

    T: np.ndarray
    interface: np.ndarray
    frequencies: np.ndarray
    dropped: float

    @property
    def size(self) -> int:
        return self.T.shape[1]

    @property
    def n_modes(self) -> int:
        return self.frequencies.size

    def project(self, A: np.ndarray) -> np.ndarray:
        """``T^T A T``."""
        return self.T.T @ A @ self.T


def craig_bampton(
    M: np.ndarray, K: np.ndarray, interface: np.ndarray, cutoff_hz: float, max_modes: int | None = None
) -> Basis:
    """The basis of fixed-interface modes below ``cutoff_hz`` (and at most ``max_modes``) plus constraint modes.

    ``M``, ``K``: full mass and (reference) stiffness in consistent units with
    time in seconds; ``interface``: indices kept physical. A ConfigError when
    the interior is not held with the interface fixed (``K_ii`` singular).
    """
    n = M.shape[0]
    b = np.asarray(interface, dtype=int)
    i = np.setdiff1d(np.arange(n), b)
    Ks = 0.5 * (K + K.T)
    Kii, Kib = Ks[np.ix_(i, i)], Ks[np.ix_(i, b)]
    Mii = 0.5 * (M + M.T)[np.ix_(i, i)]
    T = np.zeros((n, b.size))
    T[b, np.arange(b.size)] = 1.0
    if i.size == 0:
        return Basis(T, b, np.zeros(0), math.inf)
    try:
        Psi = -sla.solve(Kii, Kib, assume_a="sym")
        w2, Phi = sla.eigh(Kii, Mii)
    except (np.linalg.LinAlgError, sla.LinAlgError):
        raise ConfigError(
            "rotor_model: with its interface nodes fixed the rotor's interior is not held (singular stiffness); "
            "keep a bearing on the ground or add interface nodes"
        ) from None
    freq = np.sqrt(np.maximum(w2, 0.0)) / RAD_PER_REV
    keep = freq <= cutoff_hz
    if max_modes is not None:
        keep &= np.arange(freq.size) < max_modes
    dropped = float(freq[~keep][0]) if (~keep).any() else math.inf
    T[i, :] = Psi
    modes = np.zeros((n, int(keep.sum())))
    modes[i, :] = Phi[:, keep]
    return Basis(np.hstack([T, modes]), b, freq[keep], dropped)


#: an eigenvalue with ``Im lambda`` below this fraction of ``|lambda|`` does not oscillate (no critical speed)
OSCILLATING_RTOL = 1e-8


@dataclass(frozen=True)
class ResponseCheck:
    """The full model's linear unbalance response at check speeds: what a reduced basis is measured against.

    ``D[s]`` is the dynamic stiffness ``K - w^2 M + i w C`` at ``speeds[s]``,
    ``F[s]`` the load ``w^2 (a - i b)``, ``X[s]`` the response; ``maps[p]``
    the ``2 x n`` map of node ``names[p]`` and ``peak[p]`` its largest
    response amplitude over the speeds (the scale of its relative error).
    """

    speeds: np.ndarray
    D: np.ndarray
    F: np.ndarray
    X: np.ndarray
    maps: np.ndarray
    names: tuple[str, ...]
    peak: np.ndarray
    #: ``(M, K, C)`` at a few speeds, and the full model's damped frequencies below the top speed there
    modal: tuple = ()
    frequencies: tuple = ()

    @classmethod
    def of(cls, speeds, assemblies, modal=(), top: float = math.inf) -> ResponseCheck:
        """The check of the full `Assembly` ``assemblies[s]`` taken at normalised ``speeds[s]`` (their node maps alike).

        ``modal`` are full assemblies whose damped frequencies below ``top`` are checked too.
        """
        speeds = np.asarray(speeds, dtype=float)
        D = np.array([a.K - w * w * a.M + 1j * w * a.C for w, a in zip(speeds, assemblies)])
        F = np.array([w * w * (a.a - 1j * a.b) for w, a in zip(speeds, assemblies)])
        X = np.array([np.linalg.solve(d, f) for d, f in zip(D, F)])
        names = tuple(assemblies[0].node_maps)
        maps = np.array([assemblies[0].node_maps[name] for name in names])
        peak = np.linalg.norm(np.einsum("pij,sj->spi", maps, X), axis=2).max(axis=0)
        modal = tuple((a.M, a.K, a.C) for a in modal)
        frequencies = tuple(f[f < top] for f in (oscillating_eigenvalues(*mkc).imag for mkc in modal))
        return cls(speeds, D, F, X, maps, names, peak, modal, frequencies)

    def on(self, Ta: np.ndarray) -> Projected:
        """The check projected on the basis ``Ta`` (full coordinates ``= Ta`` reduced ones), for its leading columns."""
        modal = tuple(tuple(Ta.T @ A @ Ta for A in mkc) for mkc in self.modal)
        return Projected(self, Ta.T @ self.D @ Ta, self.F @ Ta, np.einsum("pij,jk->pik", self.maps, Ta), modal)


@dataclass(frozen=True)
class Projected:
    """A `ResponseCheck` on a basis ``Ta``: ``P[s] = Ta^T D[s] Ta``, ``f[s] = Ta^T F[s]``, node maps ``node[p] Ta``."""

    check: ResponseCheck
    P: np.ndarray
    f: np.ndarray
    node: np.ndarray
    modal: tuple = ()

    def frequency_error(self, r: int) -> float:
        """The largest relative error of the damped frequencies below the top speed, the first ``r`` columns kept."""
        worst = 0.0
        for (M, K, C), ref in zip(self.modal, self.check.frequencies):
            mine = oscillating_eigenvalues(M[:r, :r], K[:r, :r], C[:r, :r]).imag
            if mine.size < ref.size:
                return math.inf
            worst = max(worst, float(np.max(np.abs(mine[: ref.size] - ref) / ref, initial=0.0)))
        return worst

    def errors(self, r: int) -> np.ndarray:
        """``err[s, p]``: node ``p``'s response error at speed ``s`` with the first ``r`` columns of the basis.

        The reduced response is ``Ta_r (Ta_r^T D Ta_r)^-1 Ta_r^T F``, relative
        to the node's peak in the full model (nodes that do not move count 0).
        """
        c = self.check
        full = np.einsum("pij,sj->spi", c.maps, c.X)
        scale = np.where(c.peak > 0.0, c.peak, np.inf)
        xr = np.array([np.linalg.solve(self.P[s, :r, :r], self.f[s, :r]) for s in range(c.speeds.size)])
        got = np.einsum("pik,sk->spi", self.node[:, :, :r], xr)
        return np.linalg.norm(got - full, axis=2) / scale


def oscillating_eigenvalues(M: np.ndarray, K: np.ndarray, C: np.ndarray) -> np.ndarray:
    """The eigenvalues of ``M q'' + C q' + K q = 0`` with ``Im lambda > 0``, by ``Im lambda`` (no vectors: cheap)."""
    n = M.shape[0]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -np.linalg.solve(M, K)
    A[n:, n:] = -np.linalg.solve(M, C)
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > OSCILLATING_RTOL * np.abs(lam)]
    return lam[np.argsort(lam.imag, kind="stable")]


def synchronous_crossings(speeds: np.ndarray, eigenvalues: list[np.ndarray]) -> list[tuple[float, float]]:
    """``(speed, damping ratio)`` where the k-th damped frequency crosses ``omega = Omega`` (linear interpolation)."""
    count = min(lam.size for lam in eigenvalues)
    wd = np.array([lam.imag[:count] for lam in eigenvalues])
    zeta = np.array([-lam.real[:count] / np.abs(lam[:count]) for lam in eigenvalues])
    diff = wd - speeds[:, None]
    out = []
    for k in range(count):
        for j in range(speeds.size - 1):
            a, b = diff[j, k], diff[j + 1, k]
            if (a > 0) != (b > 0):
                t = a / (a - b)
                out.append(
                    (speeds[j] + t * (speeds[j + 1] - speeds[j]), zeta[j, k] + t * (zeta[j + 1, k] - zeta[j, k]))
                )
    return sorted(out)
