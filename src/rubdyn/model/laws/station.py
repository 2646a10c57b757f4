"""A contact station's geometry, common to every contact law: its row layout and its gap (eq. 1, docs/theory.md §4).

A station's row of the compiled parameter vector (`rubdyn.model.parameters`)
is three blocks:

- the geometry (this module): the law id (`rubdyn.model.laws`), the indices
  in ``q`` of the x and y displacement of the rotor node and of the static
  node (stored as floats), the rotor and static offsets of eq. 1 and the
  clearance ``h`` at which contact begins (every law touches where ``|d| > h``);
- the law's parameters: ``N_LAW`` places from ``LAW_AT``, laid out by the law's
  own module (`rubdyn.model.laws.rub`, `rubdyn.model.laws.deadband`);
- the speed profile (`rubdyn.model.parameters`, from ``P_PROFILE`` on).
"""

import numba as nb
import numpy as np

from rubdyn.model.jit import KERNEL

P_LAW = 0  # the law id: `rubdyn.model.laws.LAWS`
P_RX, P_RY, P_SX, P_SY = range(1, 5)  # indices of the rotor node's x, y and the static node's x, y in q
P_ERX, P_ERY, P_ESX, P_ESY = range(5, 9)  # rotor offset eps_r (turns with the shaft), static offset eps_s
P_H = 9  # clearance h
LAW_AT = 10  # the first place of the law's block
N_LAW = 9  # the length of the law block: that of the law with the most parameters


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
def gap_velocity_cs(q, n, c, s, omega, par):
    """``d'``: rotor minus stator velocity plus the turning offset's ``i Omega eps_r e^{i phi}``."""
    erx, ery = par[P_ERX], par[P_ERY]
    vx = q[n + int(par[P_RX])] - omega * (erx * s + ery * c) - q[n + int(par[P_SX])]
    vy = q[n + int(par[P_RY])] + omega * (erx * c - ery * s) - q[n + int(par[P_SY])]
    return vx, vy


@nb.njit(**KERNEL)
def offset_torque(c, s, fx, fy, par):
    """Torque on the shaft of the force ``-f_c`` that the rotor feels at its turning offset ``eps_r e^{i phi}`` (eq. 55)."""
    erx, ery = par[P_ERX], par[P_ERY]
    return -(fx * -(erx * s + ery * c) + fy * (erx * c - ery * s))


@nb.njit(cache=True)
def gap_fourier(Q, par):
    """Fourier coefficients ``(gx, gy)`` of the gap (eq. 1) from those of the DOFs, ``Q[dof]`` (cos/sin rows).

    It allocates the two arrays, so it is compiled with numba's defaults, not as a kernel.
    """
    gx = Q[int(par[P_RX])] - Q[int(par[P_SX])]
    gy = Q[int(par[P_RY])] - Q[int(par[P_SY])]
    gx[0] -= par[P_ESX]
    gy[0] -= par[P_ESY]
    # eps_r e^{i theta}: x = erx cos - ery sin, y = erx sin + ery cos
    gx[1] += par[P_ERX]
    gx[2] -= par[P_ERY]
    gy[1] += par[P_ERY]
    gy[2] += par[P_ERX]
    return gx, gy


def station_dofs(par: np.ndarray) -> tuple[int, int, int, int]:
    """The indices in ``q`` of a station's rotor x, y and static x, y."""
    return int(par[P_RX]), int(par[P_RY]), int(par[P_SX]), int(par[P_SY])


def clearance(par: np.ndarray) -> float:
    """A station's clearance ``h``; of every station as an array for a stack of rows."""
    return par[..., P_H]


def offsets(par: np.ndarray):
    """A station's rotor and static offsets ``eps_r``, ``eps_s`` (eq. 1) as complex numbers; arrays for a stack of rows."""
    return par[..., P_ERX] + 1j * par[..., P_ERY], par[..., P_ESX] + 1j * par[..., P_ESY]


def rotor_offsets(rows: np.ndarray) -> np.ndarray:
    """The rotor offsets ``(eps_rx, eps_ry)`` of a stack of station rows (``station x 2``)."""
    return rows[:, [P_ERX, P_ERY]]


def without_offsets(par: np.ndarray) -> np.ndarray:
    """A copy of a station's row with both offsets zero (the linear part of its gap alone)."""
    out = par.copy()
    out[[P_ERX, P_ERY, P_ESX, P_ESY]] = 0.0
    return out
