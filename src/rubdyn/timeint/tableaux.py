"""Explicit embedded Runge-Kutta methods as data (Butcher tableaux + dense output).

Each method is one `Tableau`: the stage matrix ``a`` (with the FSAL stage and
any extra dense-output stages appended as rows), nodes ``c``, weights ``b``,
error weights ``e5`` / ``e3`` and the dense-output polynomial matrix ``p``:

    y(t_n + x h) = y_n + h * sum_i K_i * sum_j p[i, j] x^(j+1)

so one stepping loop and one interpolation routine serve every method.
The coefficients are scipy's published ones (``scipy.integrate.RK45`` and
``scipy.integrate.DOP853`` class attributes), read rather than retyped;
DOP853's nested interpolant is expanded once into the ``p`` form above.
Importing ``scipy.integrate`` costs about 0.3 s, a sixth of a CLI call, so
the assembled arrays are kept in a small per-user cache file keyed by the
scipy version (``$XDG_CACHE_HOME/rubdyn``) and read from there afterwards.
The file carries a SHA-256 digest of its arrays; a file whose arrays do not
match their digest (corrupted, edited, truncated) is ignored and rebuilt, so
a damaged cache can never change the coefficients a run uses.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import zipfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from numpy.polynomial import polynomial as P

PI_BETA_DOP853 = 0.04  # PI gain; removes most rejections at the same cost (plain I control: beta = 0)


@dataclass(frozen=True)
class Tableau:
    """An embedded RK pair with FSAL and dense output.

    ``n_stages`` stages make a step; row ``n_stages`` of ``a`` is the FSAL
    stage (``f(t+h, y_new)``); rows beyond it are extra stages needed only for
    dense output. ``err_exponent`` is ``1/(q+1)`` for the error estimator of
    order ``q`` (used after a rejection); an accepted step sets the next by the
    PI rule ``h err^-pi_alpha err_old^pi_beta`` with Hairer's gains. ``use_e3`` selects DOP853's blended 5th/3rd-order estimate.
    """

    name: str
    order: int
    n_stages: int
    a: np.ndarray
    c: np.ndarray
    b: np.ndarray
    e5: np.ndarray
    e3: np.ndarray
    use_e3: bool
    p: np.ndarray
    err_exponent: float
    pi_alpha: float
    pi_beta: float

    @property
    def n_dense(self) -> int:
        return self.p.shape[0]


def _dopri5() -> Tableau:
    from scipy.integrate import RK45

    s = RK45.n_stages
    n_dense = s + 1
    a = np.zeros((n_dense, n_dense))
    a[:s, : s - 1] = RK45.A
    a[s, :s] = RK45.B
    c = np.zeros(n_dense)
    c[:s] = RK45.C
    c[s] = 1.0
    return Tableau(
        name="dopri5",
        order=RK45.order,
        n_stages=s,
        a=a,
        c=c,
        b=np.array(RK45.B, dtype=float),
        e5=np.array(RK45.E, dtype=float),
        e3=np.zeros(s + 1),
        use_e3=False,
        p=np.array(RK45.P, dtype=float),
        err_exponent=1.0 / (RK45.error_estimator_order + 1),
        pi_alpha=1.0 / (RK45.error_estimator_order + 1) - 0.75 * 0.04,
        pi_beta=0.04,
    )


def _dop853_dense_matrix(DOP853) -> np.ndarray:
    """Expand DOP853's nested interpolant into the ``p`` matrix (16 stages x 7 powers).

    The interpolant is ``y_n + x(F0 + (1-x)(F1 + x(F2 + (1-x)(F3 + x(F4 + (1-x)(F5 + x F6))))))``
    with ``F0 = dy``, ``F1 = h K0 - dy``, ``F2 = 2 dy - h (K0 + K12)``,
    ``F3..F6 = h D K`` and ``dy = h sum b_i K_i``; each ``F_k / h`` is a
    row of stage weights, each nesting factor a polynomial in ``x``.
    """
    s = DOP853.n_stages
    n_dense = DOP853.D.shape[1]
    wb = np.zeros(n_dense)
    wb[:s] = DOP853.B
    k0 = np.zeros(n_dense)
    k0[0] = 1.0
    k_new = np.zeros(n_dense)
    k_new[s] = 1.0
    weights = [wb, k0 - wb, 2.0 * wb - (k0 + k_new), *DOP853.D]
    one_minus_x = np.array([1.0, -1.0])
    x = np.array([0.0, 1.0])
    basis = []
    for k in range(len(weights)):
        n_x = k // 2 + 1
        n_1mx = (k + 1) // 2
        poly = P.polymul(P.polypow(x, n_x), P.polypow(one_minus_x, n_1mx))
        basis.append(poly)
    degree = max(len(b) for b in basis) - 1
    p = np.zeros((n_dense, degree))
    for w, poly in zip(weights, basis):
        coeffs = np.zeros(degree + 1)
        coeffs[: len(poly)] = poly
        p += np.outer(w, coeffs[1:])
    return p


def _dop853() -> Tableau:
    from scipy.integrate import DOP853

    s = DOP853.n_stages
    n_dense = DOP853.D.shape[1]
    a = np.zeros((n_dense, n_dense))
    a[:s, :s] = DOP853.A
    a[s, :s] = DOP853.B
    a[s + 1 :, :] = DOP853.A_EXTRA
    c = np.zeros(n_dense)
    c[:s] = DOP853.C
    c[s] = 1.0
    c[s + 1 :] = DOP853.C_EXTRA
    return Tableau(
        name="dop853",
        order=DOP853.order,
        n_stages=s,
        a=a,
        c=c,
        b=np.array(DOP853.B, dtype=float),
        e5=np.array(DOP853.E5, dtype=float),
        e3=np.array(DOP853.E3, dtype=float),
        use_e3=True,
        p=_dop853_dense_matrix(DOP853),
        err_exponent=1.0 / (DOP853.error_estimator_order + 1),
        pi_alpha=1.0 / (DOP853.error_estimator_order + 1) - 0.2 * PI_BETA_DOP853,
        pi_beta=PI_BETA_DOP853,
    )


BUILDERS = {"dopri5": _dopri5, "dop853": _dop853}
METHODS = tuple(BUILDERS)
_ARRAYS = ("a", "c", "b", "e5", "e3", "p")
_CACHED = ("meta", *_ARRAYS)


def _cache_file(name: str) -> Path:
    import scipy

    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "rubdyn"
    return root / f"tableau-{name}-scipy{scipy.__version__}-v3.npz"


def _digest(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """SHA-256 of the cached arrays (name, dtype, shape and bytes of each), as 32 uint8."""
    h = hashlib.sha256()
    for key in _CACHED:
        arr = np.ascontiguousarray(arrays[key])
        h.update(f"{key}:{arr.dtype.str}:{arr.shape};".encode())
        h.update(arr.tobytes())
    return np.frombuffer(h.digest(), dtype=np.uint8)


def _read_cache(path: Path, name: str) -> Tableau | None:
    """The tableau stored at ``path``, or None if it is missing, unreadable or fails its digest."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in _CACHED}
            stored = data["sha256"]
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None
    if not np.array_equal(stored, _digest(arrays)):
        return None
    meta = arrays.pop("meta")
    return Tableau(
        name=name,
        order=int(meta[0]),
        n_stages=int(meta[1]),
        use_e3=bool(meta[2]),
        err_exponent=float(meta[3]),
        pi_alpha=float(meta[4]),
        pi_beta=float(meta[5]),
        **arrays,
    )


def _write_cache(path: Path, tab: Tableau) -> None:
    """Store ``tab`` with its digest at ``path`` atomically; a cache that cannot be written is skipped."""
    meta = np.array([tab.order, tab.n_stages, float(tab.use_e3), tab.err_exponent, tab.pi_alpha, tab.pi_beta])
    arrays = {"meta": meta, **{k: getattr(tab, k) for k in _ARRAYS}}
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz")
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, sha256=_digest(arrays), **arrays)
        os.replace(tmp, path)
    except OSError:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)


@cache
def get_tableau(name: str) -> Tableau:
    """The tableau of ``name`` (``"dop853"`` or ``"dopri5"``), from the cache file if it is intact."""
    path = _cache_file(name)
    tab = _read_cache(path, name)
    if tab is None:
        tab = BUILDERS[name]()
        _write_cache(path, tab)
    return tab


def __getattr__(name: str):
    if name == "TABLEAUX":
        return {method: get_tableau(method) for method in METHODS}
    raise AttributeError(name)
