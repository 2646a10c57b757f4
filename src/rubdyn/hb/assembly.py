"""The compiled assembly of the harmonic-balance Jacobian ``dR/dQ`` from its parts (docs/theory.md §8).

`rubdyn.hb.problem.Evaluation.jacobians` projects each station's contact
Jacobian onto the basis (`rubdyn.hb.aft.contact_weights`) and hands the
pieces to `assemble_jacobian`, which writes the sparse linear part and the
contact blocks of every station into one dense matrix, row by row.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def assemble_jacobian(
    w, lin_ptr, lin_cols, lin_m, lin_c, lin_k, G, Gb, S, B, active, boundary, contact_scale, scale, out
):
    """``out[:nL, :nL] = scale (w^2 K_M + w K_C + K_K - contact_scale sum_s B_s (G_s S_s + Gb_s))``: ``dR/dQ`` (DOF-major).

    The linear part is given by its nonzero entries, row by row (row ``r``
    has ``lin_*[lin_ptr[r]:lin_ptr[r + 1]]`` in columns ``lin_cols``). Per
    contact station ``s`` (those with bit ``s`` of the integer ``active`` set): ``G[s L + k, (a, b, l)]``
    is the projected ``df_a/dd_b`` against basis function ``l`` (``P W``),
    ``S[s]`` its gap map, ``B[:, 2s:2s+2]`` its force input, and where
    bit ``s`` of ``boundary`` ``Gb[s L + k]`` (``2 x n x L``) the Leibniz terms of its
    moving arc ends (the stations' blocks stacked). Each row is written in one pass.
    """
    n = B.shape[0]
    n_st = S.shape[0]
    nL = out.shape[0]
    L = nL // n
    w2 = w * w
    coupled = np.zeros((n, n), dtype=np.bool_)
    for s in range(n_st):
        if not (active >> s) & 1:
            continue
        moving_ends = (boundary >> s) & 1 == 1
        for i in range(n):
            for m in range(n):
                for a in range(2):
                    for b in range(2):
                        coupled[i, m] |= B[i, 2 * s + a] != 0.0 and (S[s, b, m] != 0.0 or moving_ends)
    acc = np.empty(L)
    gm = np.empty(L)
    for i in range(n):
        for k in range(L):
            r = i * L + k
            for c in range(nL):
                out[r, c] = 0.0
            for e in range(lin_ptr[r], lin_ptr[r + 1]):
                out[r, lin_cols[e]] = w2 * lin_m[e] + w * lin_c[e] + lin_k[e]
            for m in range(n):
                if not coupled[i, m]:
                    continue
                acc[:] = 0.0
                for s in range(n_st):
                    if not (active >> s) & 1:
                        continue
                    for a in range(2):
                        bia = B[i, 2 * s + a]
                        if bia == 0.0:
                            continue
                        gm[:] = 0.0
                        for b in range(2):
                            smb = S[s, b, m]
                            if smb != 0.0:
                                col = (2 * a + b) * L
                                for l in range(L):
                                    gm[l] += G[s * L + k, col + l] * smb
                        if (boundary >> s) & 1:
                            for l in range(L):
                                gm[l] += Gb[s * L + k, a, m, l]
                        for l in range(L):
                            acc[l] += bia * gm[l]
                for l in range(L):
                    out[r, m * L + l] -= contact_scale * acc[l]
            if scale != 1.0:
                for c in range(nL):
                    out[r, c] *= scale


# `assemble_jacobian`'s ``G`` when no station is in contact, ``Gb`` when none has Leibniz terms
_NO_PROJECTION = np.zeros((0, 1))
_NO_BOUNDARY = np.zeros((0, 2, 1, 1))


def _stacked(parts: dict[int, np.ndarray], n_st: int, shape: tuple[int, ...], empty: np.ndarray) -> np.ndarray:
    """The per-station arrays ``parts[s]`` (``shape``) stacked along their first axis, station by station.

    Zeros for the stations not in ``parts``; ``empty`` if none is.
    """
    if not parts:
        return empty
    if n_st == 1:
        return np.ascontiguousarray(parts[0])
    out = np.zeros((n_st, *shape))
    for s, value in parts.items():
        out[s] = value
    return out.reshape(n_st * shape[0], *shape[1:])
