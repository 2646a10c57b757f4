"""The linear part of a `System` tabulated over speed, as the harmonic balance and the Floquet analysis read it.

The compiled right-hand side interpolates ``-M^-1 [K | C]`` linearly between
the tabulated speeds (docs/theory.md §15, eq. 47). `SpeedTables` gives the
same interpolation of ``K`` and ``C`` themselves, and their slopes in the
speed, for the harmonic-balance residual and its Jacobian;
`system_at_speed` freezes a tabulated system at one speed (what the
monodromy of a periodic orbit at that speed integrates). `pack_rows` and
`pack_tables` give the packed row layout the compiled right-hand side reads.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SpeedTables:
    """``K`` and ``C`` (``C(Omega) + Omega G``) at ascending ``speeds``: ``K[g]``, ``C[g]`` (``g x n x n``)."""

    speeds: np.ndarray
    K: np.ndarray
    C: np.ndarray

    @classmethod
    def of_system(cls, system) -> SpeedTables | None:
        """The tables of a `System` (unpacked from its packed ``-M^-1 [K | C]``), or ``None`` with one speed."""
        speeds = np.asarray(system.speeds, dtype=float)
        if speeds.size <= 1:
            return None
        n = system.n_dof
        values, cols = system.lin_values, system.lin_cols
        K = np.empty((speeds.size, n, n))
        C = np.empty((speeds.size, n, n))
        rows = np.repeat(np.arange(n), cols.shape[1])
        for g in range(speeds.size):
            L = np.zeros((n, 2 * n))
            np.add.at(L, (rows, cols.ravel()), values[g].ravel())
            K[g] = -system.M @ L[:, :n]
            C[g] = -system.M @ L[:, n:]
        return cls(speeds, K, C)

    def interval(self, w: float) -> tuple[int, float]:
        """``(j, theta)`` with ``X(w) = X_j + theta (X_j+1 - X_j)``; the end intervals continue beyond the ends."""
        s = self.speeds
        j = int(np.clip(np.searchsorted(s, w, side="right") - 1, 0, s.size - 2))
        return j, (w - s[j]) / (s[j + 1] - s[j])

    def at(self, w: float) -> tuple[np.ndarray, np.ndarray]:
        """``K(w)``, ``C(w)``."""
        j, t = self.interval(w)
        return self.K[j] + t * (self.K[j + 1] - self.K[j]), self.C[j] + t * (self.C[j + 1] - self.C[j])

    def slopes(self, w: float) -> tuple[np.ndarray, np.ndarray]:
        """``dK/dw``, ``dC/dw`` on the interval holding ``w``."""
        j, _ = self.interval(w)
        ds = self.speeds[j + 1] - self.speeds[j]
        return (self.K[j + 1] - self.K[j]) / ds, (self.C[j + 1] - self.C[j]) / ds

    def pattern(self) -> tuple[np.ndarray, np.ndarray]:
        """``sum |K_g|``, ``sum |C_g|``: the union of the tables' nonzero patterns."""
        return np.abs(self.K).sum(axis=0), np.abs(self.C).sum(axis=0)


def system_at_speed(system, w: float):
    """``system`` with its linear part frozen at speed ``w`` (a one-speed table); a one-speed system as it is."""
    tables = SpeedTables.of_system(system)
    if tables is None:
        return system
    K, C = tables.at(float(w))
    lin = -np.linalg.solve(system.M, np.hstack([K, C]))
    values, cols = pack_rows(lin)
    return dataclasses.replace(
        system, K=K, C=C, lin=np.ascontiguousarray(lin), lin_values=values[None], lin_cols=cols, speeds=np.array([w])
    )


def pack_rows(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row ``i`` of ``matrix`` as its nonzero entries ``values[i]`` at the columns ``cols[i]``, in column order.

    Rows with fewer nonzeros are padded with zeros at column 0. The products
    ``sum_k values[i, k] q[cols[i, k]]`` add the same nonzero terms in the
    same order as the dense row, so they are the same numbers (a term
    ``0 q_j`` adds nothing); a structure's DOF couples to a few others, so
    for large systems the packed rows are much shorter than ``2 n``.
    """
    rows = [np.flatnonzero(row) for row in matrix]
    width = max((len(r) for r in rows), default=0)
    values = np.zeros((matrix.shape[0], max(width, 1)))
    cols = np.zeros((matrix.shape[0], max(width, 1)), dtype=np.int64)
    for i, nz in enumerate(rows):
        values[i, : nz.size] = matrix[i, nz]
        cols[i, : nz.size] = nz
    return values, cols


def pack_tables(tables: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`pack_rows` of a stack of matrices on their common pattern: ``values[g]`` of ``tables[g]`` at the one ``cols``.

    One matrix gives exactly `pack_rows` (the values with a leading axis of one).
    """
    pattern = np.abs(tables).sum(axis=0)
    _, cols = pack_rows(pattern)
    rows = np.arange(tables.shape[1])[:, None]
    values = tables[:, rows, cols]
    # the padding (column 0 of the short rows) multiplies nothing
    width = (pattern != 0).sum(axis=1)
    pad = np.arange(cols.shape[1])[None, :] >= width[:, None]
    values[:, pad] = 0.0
    return np.ascontiguousarray(values), cols
