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

from rubdyn.errors import ConfigError

RAD_PER_CYCLE = 2.0 * math.pi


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
    freq = np.sqrt(np.maximum(w2, 0.0)) / RAD_PER_CYCLE
    keep = freq <= cutoff_hz
    if max_modes is not None:
        keep &= np.arange(freq.size) < max_modes
    dropped = float(freq[~keep][0]) if (~keep).any() else math.inf
    T[i, :] = Psi
    modes = np.zeros((n, int(keep.sum())))
    modes[i, :] = Phi[:, keep]
    return Basis(np.hstack([T, modes]), b, freq[keep], dropped)
