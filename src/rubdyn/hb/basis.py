"""The real Fourier basis of harmonic balance and conversions of coefficient arrays (docs/theory.md §8).

A periodic response is written per DOF as
``q_i(theta) = Q[i, 0] + sum_k Q[i, 2k-1] cos(k theta) + Q[i, 2k] sin(k theta)``,
``k = 1..H``; this module holds that basis (`FourierBasis`, its phases and
derivative matrices), its evaluation at any phases, and the conversions
between coefficient arrays, ``cos``/``sin`` tables and time series.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import xarray as xr

from rubdyn.config import units
from rubdyn.errors import ConfigError, shown

MAX_HARMONICS = 200
# Stability (Floquet) needs about 20 harmonics: with 10 the labels are wrong over much of the
# default rub range (e.g. coupled at 1.0: |mu| 1.17 with 10, 0.991 with 20 and 40).
DEFAULT_HARMONICS = 20


def default_samples(harmonics: int) -> int:
    """The phase grid: a power of two >= 16 (H + 1), at least 256.

    With ``quadrature="uniform"`` these are the AFT samples: the contact force
    has kinks (jumps with ``c_c > 0``), so its harmonics decay slowly and
    alias back onto the retained ones, and many samples per harmonic keep
    that below the truncation error. With ``"events"`` the grid brackets the
    contact switches and sets the density of the Gauss rules (about that many
    nodes per period in contact).
    """
    return max(256, 1 << math.ceil(math.log2(16 * (harmonics + 1))))


@dataclass(frozen=True, eq=False)
class FourierBasis:
    """Real Fourier basis ``[1, cos theta, sin theta, ..., cos H theta, sin H theta]`` and its AFT matrices.

    ``E[j, l]`` is basis function ``l`` at ``theta_j = 2 pi j / N`` and ``dE``
    its ``theta``-derivative; ``D`` maps coefficients to those of the
    ``theta``-derivative (``Q -> Q D``). The projection back onto the basis
    is ``2 w_j E[j, l]`` (half that for ``l = 0``) with quadrature weights
    ``w_j`` (``1/N`` here): see `HarmonicBalance.evaluate`.
    """

    harmonics: int
    samples: int
    theta: np.ndarray
    E: np.ndarray
    dE: np.ndarray
    D: np.ndarray
    cos1: np.ndarray  # cos(theta_j), sin(theta_j): the excitation phase at the samples
    sin1: np.ndarray

    @property
    def size(self) -> int:
        return 2 * self.harmonics + 1

    @functools.cached_property
    def ET(self) -> np.ndarray:
        """``E`` transposed, contiguous (for sums over the basis at every phase at once)."""
        return np.ascontiguousarray(self.E.T)

    @functools.cached_property
    def dET(self) -> np.ndarray:
        return np.ascontiguousarray(self.dE.T)


def fourier_basis(harmonics: int, samples: int | None = None) -> FourierBasis:
    """The basis of ``harmonics`` harmonics with ``samples`` AFT phases (default `default_samples`)."""
    H = int(harmonics)
    try:
        N = default_samples(H) if samples is None else int(samples)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"samples (AFT phases) must be an integer, got {shown(samples)}", "samples") from None
    if N < 2 * H + 2:
        raise ConfigError(
            f"samples (AFT phases) must be at least 2 * harmonics + 2 = {2 * H + 2}, got {shown(N)}", "samples"
        )
    theta = 2.0 * np.pi * np.arange(N) / N
    E = synthesis_matrix(H, theta)
    L = 2 * H + 1
    D = np.zeros((L, L))
    for k in range(1, H + 1):
        D[2 * k - 1, 2 * k] = -k  # d/dtheta cos k theta = -k sin k theta
        D[2 * k, 2 * k - 1] = k
    return FourierBasis(H, N, theta, E, E @ D.T, D, np.cos(theta), np.sin(theta))


def synthesis_matrix(harmonics: int, theta: np.ndarray) -> np.ndarray:
    """``E[j, l]``: the basis functions at the phases ``theta``."""
    theta = np.asarray(theta, dtype=float)
    k = np.arange(1, harmonics + 1)
    E = np.empty((theta.size, 2 * harmonics + 1))
    E[:, 0] = 1.0
    E[:, 1::2] = np.cos(np.outer(theta, k))
    E[:, 2::2] = np.sin(np.outer(theta, k))
    return E


@nb.njit(cache=True)
def basis_at(harmonics, theta):
    """``E`` and its ``theta``-derivative ``dE`` at the phases ``theta`` (cos/sin recurrences)."""
    N = theta.shape[0]
    L = 2 * harmonics + 1
    E = np.empty((N, L))
    dE = np.empty((N, L))
    for j in range(N):
        c1 = math.cos(theta[j])
        s1 = math.sin(theta[j])
        E[j, 0] = 1.0
        dE[j, 0] = 0.0
        ck, sk = 1.0, 0.0
        for k in range(1, harmonics + 1):
            ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
            E[j, 2 * k - 1] = ck
            E[j, 2 * k] = sk
            dE[j, 2 * k - 1] = -k * sk
            dE[j, 2 * k] = k * ck
    return E, dE


@nb.njit(cache=True)
def series_modulus2(cx, cy, theta):
    """``x^2 + y^2`` of two real Fourier series ``cx, cy`` at ``theta``, and its first two ``theta``-derivatives."""
    H = (cx.shape[0] - 1) // 2
    c1 = math.cos(theta)
    s1 = math.sin(theta)
    x, y = cx[0], cy[0]
    x1 = y1 = x2 = y2 = 0.0
    ck, sk = 1.0, 0.0
    for k in range(1, H + 1):
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
        a, b = cx[2 * k - 1], cx[2 * k]
        x += a * ck + b * sk
        x1 += k * (b * ck - a * sk)
        x2 -= k * k * (a * ck + b * sk)
        a, b = cy[2 * k - 1], cy[2 * k]
        y += a * ck + b * sk
        y1 += k * (b * ck - a * sk)
        y2 -= k * k * (a * ck + b * sk)
    return x * x + y * y, 2.0 * (x * x1 + y * y1), 2.0 * (x1 * x1 + x * x2 + y1 * y1 + y * y2)


def check_harmonics(harmonics) -> int:
    try:
        H = int(harmonics)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"harmonics must be an integer >= 1, got {shown(harmonics)}", "harmonics") from None
    if H != harmonics or not 1 <= H <= MAX_HARMONICS:
        raise ConfigError(
            f"harmonics must be an integer from 1 to {MAX_HARMONICS}, got {shown(harmonics)}", "harmonics"
        )
    return H


def time_series(ds: xr.Dataset, samples_per_period: int = 64, periods: int = 1) -> xr.Dataset:
    """The orbit of a one-point HB result sampled in time, like a time response (rotor_x ... on ``time``).

    In the result's units (s for a physical config).
    """
    source = ds
    ds = units.normalised(ds)
    omega = float(ds.attrs["speed"])
    H = ds.sizes["harmonic"] - 1
    n_t = samples_per_period * periods
    theta = 2.0 * np.pi * np.arange(n_t) / samples_per_period
    E = synthesis_matrix(H, theta)
    Q = coefficients(ds)
    data = {name: ("time", E @ Q[i], {"quantity": "length"}) for i, name in enumerate(ds.dof.values)}
    out = xr.Dataset(data, coords={"time": ("time", theta / omega, {"quantity": "time"})}, attrs={"speed": omega})
    return units.finish_like(out, source, {"speed": "speed"})


def coefficients(ds: xr.Dataset) -> np.ndarray:
    """The ``(n_dof, 2H + 1)`` coefficient array of a one-point HB Dataset (or one branch point)."""
    cos = ds.fourier_cos.values
    sin = ds.fourier_sin.values
    n, m = cos.shape
    Q = np.zeros((n, 2 * m - 1))
    Q[:, 0] = cos[:, 0]
    Q[:, 1::2] = cos[:, 1:]
    Q[:, 2::2] = sin[:, 1:]
    return Q


def split_coefficients(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(cos, sin)`` arrays ``(n_dof, H + 1)`` of a coefficient array (``sin[:, 0] = 0``)."""
    n, L = Q.shape
    cos = np.zeros((n, (L + 1) // 2))
    sin = np.zeros_like(cos)
    cos[:, 0] = Q[:, 0]
    cos[:, 1:] = Q[:, 1::2]
    sin[:, 1:] = Q[:, 2::2]
    return cos, sin
