"""Linear modes without contact: frequencies, damping and the whirl direction of each mode (docs/theory.md §12)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from rubdyn.config import units
from rubdyn.config.checks import check_number
from rubdyn.config.schema import Config
from rubdyn.config.system import MASSIVE_PARTS
from rubdyn.errors import ConfigError
from rubdyn.model.handle import Model, config_and_system, config_of
from rubdyn.model.system import System, system_state_matrix

#: the most degrees of freedom whose modes are computed: the dense eigenproblem of the 2n states costs
#: O(n^3) time (about a minute on one core at this size) and O(n^2) memory
MAX_MODE_DOFS = 1600


def check_mode_size(n_dof: int) -> None:
    """Refuse, before the eigenproblem, a system of more than `MAX_MODE_DOFS` degrees of freedom."""
    if n_dof > MAX_MODE_DOFS:
        raise ConfigError(
            f"the system has {n_dof} degrees of freedom; the modes are computed for at most {MAX_MODE_DOFS} "
            f"(a dense eigenproblem of {2 * n_dof} states): use fewer nodes, or reduce the model"
        )


@dataclass(frozen=True)
class _LinearPart:
    """The linear structure of a ROSS rotor without contact stations (no `System`: nothing to rub), at a speed."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    dof_names: tuple[str, ...]

    @property
    def planes(self) -> tuple[tuple[int, int], ...]:
        from rubdyn.model.system import planes_of

        return planes_of(self.dof_names)


def _rotor_alone(cfg, speed: float) -> _LinearPart:
    from rubdyn.model.assembly import assemble_at

    a = assemble_at(cfg, speed)
    return _LinearPart(a.M, a.C, a.K, a.dof_names)


def modes(cfg: Model | Config, speed: float | None = None) -> xr.Dataset:
    """Linear modes without contact: natural frequency, damped frequency, damping ratio.

    Frequencies are in ``omega/omega_r``; one row per conjugate pair (the x and
    y modes of an isotropic part appear twice). ``dominant`` names the DOF
    with the largest share of kinetic energy (``m_i |phi_i|^2``) in the mode;
    ``energy_share`` is that share.

    ``whirl`` is the direction of the mode's rotor and stator motion:
    ``"forward"`` (with the shaft, counter-clockwise), ``"backward"``, or
    ``"planar"`` where every rotor/stator plane moves along a line (a wing
    mode, or an x or y mode of anisotropic supports). ``forward_fraction`` is
    the forward share of that motion (`whirl_fractions`). A degenerate pair
    (an isotropic part: the x and y modes at the same eigenvalue, which
    numpy returns in an arbitrary basis) is rotated to its purely forward and
    purely backward circular combinations (`circular_modes`), forward first.
    ``speed``: a speed-dependent system's (a ROSS rotor's, docs/theory.md §15)
    linear part at this normalised speed; default its first tabulated speed (rest).
    A system of more than `MAX_MODE_DOFS` degrees of freedom is refused before
    the dense eigenproblem (`check_mode_size`). ``cfg``: a `rubdyn.Model` (its system is not rebuilt) or a Config.
    """
    given, cfg = cfg, config_of(cfg)
    if cfg.is_general and cfg.rotor_model is None:
        # the DOFs of the tables (two per node with a mass, one per wing mode): refused before the assembly
        nodes = sum(node.part in MASSIVE_PARTS for node in (cfg.node or {}).values())
        check_mode_size(2 * nodes + len(cfg.mode or {}))
    system: _LinearPart | System
    if cfg.formulation == "general" and cfg.rotor_model is not None and not cfg.stations:
        system = _rotor_alone(cfg, 0.0 if speed is None else float(speed))
    else:  # a Model's held system; a config's built (at the speed for a ROSS rotor)
        at = None if speed is None else check_number(speed, "speed", "a speed >= 0 (Omega/omega_r)", low=0.0)
        _, system = config_and_system(given if isinstance(given, Model) else cfg, at)
    check_mode_size(system.M.shape[0])
    A = system_state_matrix(system)
    n = A.shape[0] // 2
    lam, vec = np.linalg.eig(A)
    keep = lam.imag >= 0
    lam, vec = lam[keep], vec[:, keep]
    order = np.lexsort((np.arange(lam.size), np.round(np.abs(lam), 12)))
    lam, vec = lam[order], vec[:, order]
    wn = np.abs(lam)
    zeta = np.where(wn > 0, -lam.real / np.where(wn > 0, wn, 1.0), 1.0)
    masses = np.diag(system.M).copy()
    planes = system.planes
    vec = circular_modes(lam, vec[:n], masses, planes)
    fraction, planar = whirl_fractions(vec, masses, lam, planes)
    whirl = np.where(planar, "planar", np.where(fraction > 0.5, "forward", "backward")).astype(object)
    share = np.abs(vec[:n]) ** 2 * masses[:, None]
    share /= share.sum(axis=0, keepdims=True)
    # rounded: the equal x and y shares of a circular mode go to x, not to the rounding error
    dominant = [system.dof_names[int(np.argmax(np.round(share[:, k], 12)))] for k in range(lam.size)]
    ds = xr.Dataset(
        {
            "natural_frequency": (
                "mode",
                wn,
                {"quantity": "frequency", "long_name": "undamped natural frequency |lambda|"},
            ),
            "damped_frequency": (
                "mode",
                lam.imag,
                {"quantity": "frequency", "long_name": "damped frequency Im(lambda)"},
            ),
            "damping_ratio": ("mode", zeta, {"quantity": "dimensionless", "long_name": "-Re(lambda)/|lambda|"}),
            "growth_rate": ("mode", lam.real, {"quantity": "rate", "long_name": "Re(lambda)"}),
            "dominant_dof": ("mode", np.array(dominant, dtype=object)),
            "energy_share": ("mode", share.max(axis=0), {"quantity": "dimensionless"}),
            "whirl": (
                "mode",
                whirl,
                {"long_name": "whirl direction of the rotor/stator motion (forward, backward, planar)"},
            ),
            "forward_fraction": (
                "mode",
                fraction,
                {
                    "quantity": "dimensionless",
                    "long_name": "forward share sum m|phi_x + i phi_y|^2 / sum m(|phi_x + i phi_y|^2 + |phi_x - i phi_y|^2)",
                },
            ),
        },
        coords={"mode": np.arange(lam.size)},
        attrs={"formulation": cfg.formulation},
    )
    return units.finish(ds, units.scales_of(cfg))


# planes whose whirl is classified in the built-in formulations: (x DOF, y DOF) of rotor and stator
# (`rubdyn.model.system.System.planes` gives them for any system); the x DOF's mass weighs the plane
WHIRL_PLANES = ((0, 1), (2, 3))
DEGENERATE_RTOL = 1e-8  # eigenvalues this close (relative) are one degenerate eigenspace
PLANAR_RTOL = 1e-6  # a mode whose every plane has |F|^2 - |B|^2 below this (relative) moves along lines


def _circular_amplitudes(
    phi: np.ndarray, masses: np.ndarray, planes: tuple[tuple[int, int], ...] = WHIRL_PLANES
) -> tuple[np.ndarray, np.ndarray]:
    """Mass-weighted forward and backward amplitudes ``sqrt(m) (phi_x +- i phi_y)``, one row per plane.

    A mode ``q = Re(phi e^{lambda t})`` (``Im lambda > 0``) moves each plane as
    ``x + i y = (F/2) e^{lambda t} + (conj(B)/2) e^{conj(lambda) t}`` with
    ``F = phi_x + i phi_y`` (forward) and ``B = phi_x - i phi_y`` (backward).
    """
    F = np.array([math.sqrt(masses[ix]) * (phi[ix] + 1j * phi[iy]) for ix, iy in planes])
    B = np.array([math.sqrt(masses[ix]) * (phi[ix] - 1j * phi[iy]) for ix, iy in planes])
    return F, B


def whirl_fractions(
    phi: np.ndarray, masses: np.ndarray, lam: np.ndarray, planes: tuple[tuple[int, int], ...] = WHIRL_PLANES
) -> tuple[np.ndarray, np.ndarray]:
    """Forward fraction ``sum m|F|^2 / sum m(|F|^2 + |B|^2)`` over the node planes, and whether the mode is planar.

    ``phi`` holds the displacement parts of the eigenvectors (one column per
    mode of eigenvalue ``lam``, ``Im lam >= 0``). A real eigenvalue
    (overdamped) moves every plane along a fixed line: planar, fraction 1/2.
    """
    F, B = _circular_amplitudes(phi, masses, planes)
    f2, b2 = np.abs(F) ** 2, np.abs(B) ** 2
    total = (f2 + b2).sum(axis=0)
    safe = np.where(total > 0, total, 1.0)
    fraction = np.where(total > 0, f2.sum(axis=0) / safe, 0.5)
    planar = np.abs(f2 - b2).max(axis=0) <= PLANAR_RTOL * safe
    real = np.abs(lam.imag) <= DEGENERATE_RTOL * np.abs(lam)
    return np.where(real, 0.5, fraction), planar | real


def circular_modes(
    lam: np.ndarray, phi: np.ndarray, masses: np.ndarray, planes: tuple[tuple[int, int], ...] = WHIRL_PLANES
) -> np.ndarray:
    """``phi`` with each degenerate eigenspace turned to its purely forward and backward combinations.

    Eigenvalues within `DEGENERATE_RTOL` of each other (and oscillating) form a
    cluster; its columns ``V`` span the eigenspace and any ``V c`` is a mode.
    The combinations that extremise the forward fraction solve the Hermitian
    generalised eigenproblem ``Gf c = rho (Gf + Gb) c`` with ``Gf = F^H F``,
    ``Gb = B^H B`` (`_circular_amplitudes` of ``V``); for an isotropic part
    ``rho`` is 1 (pure forward) and 0 (pure backward). Columns come out
    forward first. A cluster without rotor/stator motion is left as it is.
    """
    out = np.array(phi, dtype=complex)
    done = np.zeros(lam.size, dtype=bool)
    for k in range(lam.size):
        if done[k] or abs(lam[k].imag) <= DEGENERATE_RTOL * abs(lam[k]):
            continue
        near = ~done[k:] & (np.abs(lam[k:] - lam[k]) <= DEGENERATE_RTOL * abs(lam[k]))
        group = (k + np.flatnonzero(near)).tolist()
        done[group] = True
        if len(group) < 2:
            continue
        V = out[:, group]
        F, B = _circular_amplitudes(V, masses, planes)
        Gf, Gb = F.conj().T @ F, B.conj().T @ B
        G = Gf + Gb
        if np.linalg.cond(G) > 1e12:
            continue
        L = np.linalg.cholesky(G)
        Linv = np.linalg.inv(L)
        rho, U = np.linalg.eigh(Linv @ Gf @ Linv.conj().T)
        c = Linv.conj().T @ U[:, ::-1]  # descending rho: forward first
        W = V @ c
        out[:, group] = W / np.abs(W).max(axis=0, keepdims=True)
    return out
