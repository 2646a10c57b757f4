"""The Campbell diagram: whirl frequencies, damping and critical speeds over the shaft speed (docs/theory.md §15).

At every speed the linear system without contact, ``M q'' + (C(Omega) +
Omega G) q' + K(Omega) q = 0``, gives its eigenvalues ``lambda``; each mode's
damped frequency ``Im lambda``, damping ratio ``-Re lambda/|lambda|``,
logarithmic decrement and whirl direction (forward fraction of its rotor
motion, eq. (33)) are recorded. A critical speed is where a mode's damped
frequency crosses the synchronous line ``omega = Omega`` (the unbalance
excites it there). Modes are sorted by frequency at each speed: the k-th
frequency is a continuous function of the speed, so its crossings with the
1x line are found by sign changes and linear interpolation.
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from threadpoolctl import threadpool_limits

from rubdyn.config import units
from rubdyn.config.constants import RAD_PER_REV
from rubdyn.config.schema import Config
from rubdyn.model.assembly import assemble_at
from rubdyn.model.handle import Model, config_of
from rubdyn.model.modal import whirl_fractions

#: BLAS threads while a Campbell diagram is computed (one: the same numbers on every run, and no thread
#: contention on the many small eigenproblems)
CAMPBELL_BLAS_THREADS = 1
#: modes reported per speed by default (the lowest by damped frequency)
DEFAULT_MODES = 12
#: a mode with |Im lambda| below this fraction of |lambda| is overdamped (no whirl, no crossing)
OVERDAMPED_RTOL = 1e-8
#: a mode whose forward fraction is within this of 1/2 whirls neither way: planar (a wing mode seen on the rotor)
PLANAR_BAND = 0.05


def eigen(M: np.ndarray, K: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The oscillating eigenvalues (``Im lambda > 0``) of ``M q'' + C q' + K q = 0``, by ``Im lambda``, and their displacement vectors."""
    n = M.shape[0]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -np.linalg.solve(M, K)
    A[n:, n:] = -np.linalg.solve(M, C)
    lam, vec = np.linalg.eig(A)
    keep = lam.imag > OVERDAMPED_RTOL * np.abs(lam)
    lam, vec = lam[keep], vec[:n, keep]
    order = np.argsort(lam.imag, kind="stable")
    return lam[order], vec[:, order]


#: the name of the rotor's part in `mode_part` (a ROSS rotor's coordinates, or the nodes of part "rotor")
ROTOR_PART = "rotor"


def dof_parts(cfg, dof_names, block) -> list[str]:
    """The part each coordinate belongs to, by which modes are named: the rotor, a node, or a structure mode.

    A ROSS rotor's coordinates (nodes and fixed-interface modes) and the
    nodes of part ``rotor`` are the rotor; a ``[mode.NAME]`` coordinate (a
    wing or airframe mode) is ``structure mode NAME``; any other coordinate
    ``NODE_x``/``NODE_y`` is its node (casing, pylon, ...; ``stator`` and
    ``wing`` in the built-in formulations).
    """
    rotor = set(block.names) if block is not None else set()
    nodes = (cfg.node or {}) if cfg.formulation == "general" else {}
    modes = set((cfg.mode or {}) if cfg.formulation == "general" else ())
    parts = []
    for name in dof_names:
        node = name[:-2] if name.endswith(("_x", "_y")) else name
        if name in rotor or node == ROTOR_PART or (node in nodes and nodes[node].part == ROTOR_PART):
            parts.append(ROTOR_PART)
        elif name in modes:
            parts.append(f"structure mode {name}")
        else:
            parts.append(node)
    return parts


def mode_parts(M: np.ndarray, vec: np.ndarray, parts: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Per mode, the part holding the largest share of its kinetic energy ``phi^H M phi``, and that share.

    The share of coordinate ``k`` is ``Re(conj(phi_k) (M phi)_k)``: the shares sum to the whole for any
    symmetric ``M``, a reduced rotor's coupled mass matrix too.
    """
    energy = np.real(np.conj(vec) * (M @ vec))
    names = sorted(set(parts))
    index = np.array([names.index(p) for p in parts])
    per_part = np.zeros((len(names), vec.shape[1]))
    np.add.at(per_part, index, energy)
    total = np.maximum(per_part.sum(axis=0), np.finfo(float).tiny)
    best = np.argmax(per_part, axis=0)
    return np.array(names, dtype=object)[best], per_part[best, np.arange(vec.shape[1])] / total


def node_whirl(phi: np.ndarray) -> np.ndarray:
    """ROSS's whirl of each mode ``phi[:, k]`` (rows ``x, y`` of every node in turn): forward, backward or mixed.

    A node's orbit turns forward when its ``y`` lags its ``x`` (``0 < arg x -
    arg y < pi``), backward otherwise (a straight line counts backward, as in
    ROSS's ``Orbit``); a mode is forward or backward if every node's is, else
    mixed. Unlike the forward fraction (an energy share, which calls planar a
    mode whose elliptical orbits are nearly lines), this follows only the sense
    of each orbit, as ROSS's Campbell diagram labels its modes.
    """
    lag = np.angle(phi[0::2]) - np.angle(phi[1::2])
    forward = np.sin(lag) > 0.0
    return np.where(forward.all(axis=0), "forward", np.where((~forward).all(axis=0), "backward", "mixed"))


def log_decrement(zeta: np.ndarray) -> np.ndarray:
    """``delta = 2 pi zeta / sqrt(1 - zeta^2)``: the log of the ratio of successive peaks of a free decay."""
    zeta = np.asarray(zeta, dtype=float)
    return RAD_PER_REV * zeta / np.sqrt(np.maximum(1.0 - zeta**2, np.finfo(float).tiny))


def _rotor_planes(assembly, block) -> tuple[np.ndarray | None, tuple[tuple[int, int], ...], np.ndarray]:
    """What the whirl is measured on: the rotor's ``(x, y)`` planes, and a map to them from ``q``.

    With a ROSS rotor: every ROSS node's ``x, y`` (from the block's basis, so
    interior nodes count too), weighted alike. Otherwise the rotor and static
    node planes of the assembly, weighted by their masses (as ``rubdyn modes``).
    """
    if block is None:
        names = assembly.dof_names
        planes = tuple(
            (i, i + 1)
            for i in range(len(names) - 1)
            if names[i].endswith("_x") and names[i + 1] == names[i][:-2] + "_y"
        )
        return None, planes, np.diag(assembly.M).copy()
    first = len(assembly.dof_names) - block.size
    n_nodes = len(block.fe.nodes)
    R = np.zeros((2 * n_nodes, len(assembly.dof_names)))
    T = block.basis.T
    for k in range(n_nodes):
        R[2 * k, first:] = T[4 * k]
        R[2 * k + 1, first:] = T[4 * k + 1]
    return R, tuple((2 * k, 2 * k + 1) for k in range(n_nodes)), np.ones(2 * n_nodes)


def campbell(cfg: Model | Config, speeds: np.ndarray, n_modes: int = DEFAULT_MODES, reduce: bool = True) -> xr.Dataset:
    """The Campbell diagram of ``cfg`` over normalised ``speeds`` (``Omega/omega_ref``).

    Variables over ``(speed, mode)``: ``damped_frequency`` and
    ``natural_frequency`` (``omega_ref`` units, and in Hz for SI input),
    ``damping_ratio``, ``log_decrement``, ``forward_fraction``, ``whirl``;
    over ``critical``: the critical speeds, the mode, its whirl and damping
    there. A speed with fewer oscillating modes than ``n_modes`` fills NaN.
    ``reduce=False`` keeps every lateral DOF of a ROSS rotor (no reduction);
    the reduction's sizes and error are attributes (`rubdyn.model.ross.Reduction.attrs`).
    The eigenproblems run on one BLAS thread: the same numbers every run (a
    threaded LAPACK may split its sums differently from one run to the next).
    ``cfg``: a `rubdyn.Model` or a Config (the linear part is assembled at each speed: no held system is used).
    """
    cfg = config_of(cfg)
    with threadpool_limits(limits=CAMPBELL_BLAS_THREADS, user_api="blas"):
        return _campbell(cfg, np.asarray(speeds, dtype=float), n_modes, reduce)


def _campbell(cfg, speeds: np.ndarray, n_modes: int, reduce: bool) -> xr.Dataset:
    g = speeds.size
    wd = np.full((g, n_modes), np.nan)
    wn = np.full((g, n_modes), np.nan)
    zeta = np.full((g, n_modes), np.nan)
    fwd = np.full((g, n_modes), np.nan)
    whirl = np.full((g, n_modes), "", dtype=object)
    ross_whirl = np.full((g, n_modes), "", dtype=object)
    part = np.full((g, n_modes), "", dtype=object)
    part_share = np.full((g, n_modes), np.nan)
    block = _block_of(cfg, reduce)
    for j, w in enumerate(speeds):
        a = assemble_at(cfg, float(w), reduce)
        R, planes, masses = _rotor_planes(a, block)
        lam, vec = eigen(a.M, a.K, a.C)
        m = min(n_modes, lam.size)
        lam, vec = lam[:m], vec[:, :m]
        phi = vec if R is None else R @ vec
        fraction, planar = whirl_fractions(phi, masses, lam, planes)
        planar = planar | (np.abs(fraction - 0.5) < PLANAR_BAND)
        wd[j, :m] = lam.imag
        wn[j, :m] = np.abs(lam)
        zeta[j, :m] = -lam.real / np.abs(lam)
        fwd[j, :m] = fraction
        whirl[j, :m] = np.where(planar, "planar", np.where(fraction > 0.5, "forward", "backward"))
        if block is not None:
            ross_whirl[j, :m] = node_whirl(phi)
        part[j, :m], part_share[j, :m] = mode_parts(a.M, vec, dof_parts(cfg, a.dof_names, block))
    crit = critical_speeds(speeds, wd, zeta, whirl)
    data = {
        "damped_frequency": (("speed", "mode"), wd, {"quantity": "frequency", "long_name": "Im(lambda)"}),
        "natural_frequency": (("speed", "mode"), wn, {"quantity": "frequency", "long_name": "|lambda|"}),
        "damping_ratio": (("speed", "mode"), zeta, {"quantity": "dimensionless", "long_name": "-Re(lambda)/|lambda|"}),
        "log_decrement": (
            ("speed", "mode"),
            log_decrement(zeta),
            {"quantity": "dimensionless", "long_name": "2 pi zeta/sqrt(1-zeta^2)"},
        ),
        "forward_fraction": (
            ("speed", "mode"),
            fwd,
            {"quantity": "dimensionless", "long_name": "forward share of the rotor whirl"},
        ),
        "whirl": (("speed", "mode"), whirl.astype(str), {"long_name": "forward, backward or planar"}),
        "mode_part": (
            ("speed", "mode"),
            part.astype(str),
            {
                "long_name": "the part with the largest share of the mode's kinetic energy (rotor, a node, a structure mode)"
            },
        ),
        "mode_part_share": (
            ("speed", "mode"),
            part_share,
            {"quantity": "dimensionless", "long_name": "that part's share of the kinetic energy"},
        ),
        "critical_speed": ("critical", crit["speed"], {"quantity": "speed", "long_name": "Im(lambda) = Omega"}),
        "critical_mode": ("critical", crit["mode"], {"long_name": "index of the mode (by frequency) crossing 1x"}),
        "critical_whirl": ("critical", crit["whirl"]),
        "critical_damping_ratio": ("critical", crit["zeta"], {"quantity": "dimensionless"}),
    }
    if block is not None:
        data["whirl_ross"] = (
            ("speed", "mode"),
            ross_whirl.astype(str),
            {"long_name": "ROSS's whirl: forward or backward if every node's orbit turns that way, else mixed"},
        )
        data["critical_whirl_ross"] = ("critical", critical_speeds(speeds, wd, zeta, ross_whirl)["whirl"])
    coords = {"speed": ("speed", speeds, {"quantity": "speed"}), "mode": np.arange(n_modes)}
    attrs = {"analysis": "campbell", "formulation": cfg.formulation}
    if block is not None:
        from rubdyn.model.ross import reduction_of, unreduced

        attrs.update(reduction_of(cfg if reduce else unreduced(cfg), assemble_at).attrs())
        attrs["reduced_size"] = block.size
        attrs["full_size"] = block.fe.n_dof
    return units.finish(xr.Dataset(data, coords=coords, attrs=attrs), units.scales_of(cfg))


def _block_of(cfg, reduce: bool = True):
    if cfg.formulation != "general" or cfg.rotor_model is None:
        return None
    from rubdyn.model.ross import reduced_block

    return reduced_block(cfg, reduce=reduce, assemble=assemble_at)


def critical_speeds(speeds: np.ndarray, wd: np.ndarray, zeta: np.ndarray, whirl: np.ndarray) -> dict[str, np.ndarray]:
    """Where each mode's damped frequency crosses ``omega = Omega``: speed (linear interpolation), mode, whirl, damping."""
    out: dict[str, list] = {"speed": [], "mode": [], "whirl": [], "zeta": []}
    diff = wd - speeds[:, None]
    for k in range(wd.shape[1]):
        for j in range(speeds.size - 1):
            a, b = diff[j, k], diff[j + 1, k]
            if not (np.isfinite(a) and np.isfinite(b)) or a == 0.0 or (a > 0) == (b > 0):
                if a == 0.0 and np.isfinite(a):
                    out["speed"].append(speeds[j])
                    out["mode"].append(k)
                    out["whirl"].append(str(whirl[j, k]))
                    out["zeta"].append(zeta[j, k])
                continue
            s = a / (a - b)
            out["speed"].append(speeds[j] + s * (speeds[j + 1] - speeds[j]))
            out["mode"].append(k)
            out["whirl"].append(str(whirl[j if s < 0.5 else j + 1, k]))
            out["zeta"].append(zeta[j, k] + s * (zeta[j + 1, k] - zeta[j, k]))
    order = np.argsort(out["speed"], kind="stable")
    return {
        "speed": np.asarray(out["speed"], dtype=float)[order],
        "mode": np.asarray(out["mode"], dtype=int)[order],
        "whirl": np.asarray(out["whirl"], dtype=str)[order] if out["whirl"] else np.zeros(0, dtype=str),
        "zeta": np.asarray(out["zeta"], dtype=float)[order],
    }


def shaft_mode_shapes(cfg, speed: float = 0.0, n_modes: int = 6) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """The lowest modes' whirl along a ROSS rotor's shaft at normalised ``speed``: positions (m), shapes, labels.

    ``shapes[j, k]`` is the whirl radius ``sqrt(|x|^2 + |y|^2)`` of mode ``k``
    at ROSS node ``j`` (interior nodes through the reduction basis), scaled to
    a largest radius of 1; each label gives the damped frequency (Hz for SI
    input) and the whirl of the rotor's motion.
    """
    block = _block_of(cfg)
    if block is None:
        raise ValueError("mode shapes along the shaft need a [rotor_model] (a ROSS rotor)")
    a = assemble_at(cfg, float(speed))
    R, planes, masses = _rotor_planes(a, block)
    lam, vec = eigen(a.M, a.K, a.C)
    lam, vec = lam[:n_modes], vec[:, :n_modes]
    phi = R @ vec
    fraction, planar = whirl_fractions(phi, masses, lam, planes)
    radius = np.sqrt(np.abs(phi[0::2]) ** 2 + np.abs(phi[1::2]) ** 2)
    radius /= np.maximum(radius.max(axis=0, keepdims=True), np.finfo(float).tiny)
    scales = units.scales_of(cfg)
    labels = []
    for k in range(lam.size):
        kind = (
            "planar"
            if planar[k] or abs(fraction[k] - 0.5) < PLANAR_BAND
            else ("forward" if fraction[k] > 0.5 else "backward")
        )
        labels.append(f"{units.said(lam[k].imag, 'frequency', scales, 4)}, {kind}")
    return block.fe.positions, radius, labels


def unbalance_responses(cfg, speeds: np.ndarray, reduce: bool = True) -> np.ndarray:
    """The linear (no contact) unbalance response ``X`` of every station's rotor node, ``(speed, station, 2)``.

    ``X`` is the complex amplitude of ``(x, y)`` (normalised, mm) with the rotor
    at each speed (``K(Omega)``, ``C(Omega) + Omega G``), reduced or not.
    """
    out = np.zeros((len(speeds), len(cfg.stations), 2), dtype=complex)
    for j, w in enumerate(speeds):
        a = assemble_at(cfg, float(w), reduce=reduce)
        X = np.linalg.solve(a.K - w * w * a.M + 1j * w * a.C, w * w * (a.a - 1j * a.b))
        for k, st in enumerate(cfg.stations.values()):
            out[j, k] = a.node_maps[st.rotor] @ X
    return out


def reduction_error(cfg, speeds: np.ndarray) -> dict[str, float]:
    """Per station: the largest ``|X_reduced - X_full|`` over ``speeds``, relative to the largest ``|X_full|``.

    The unbalance response of the station's rotor node with the Craig-Bampton
    basis against every lateral DOF kept (`unbalance_responses`).
    """
    red = unbalance_responses(cfg, speeds, reduce=True)
    full = unbalance_responses(cfg, speeds, reduce=False)
    out = {}
    for k, name in enumerate(cfg.stations):
        scale = float(np.abs(full[:, k]).max())
        out[name] = float(np.abs(red[:, k] - full[:, k]).max() / scale) if scale > 0 else 0.0
    return out
