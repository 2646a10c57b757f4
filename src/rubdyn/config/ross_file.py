"""Reading a ROSS finite-element rotor file: its lateral matrices in SI (docs/theory.md §15).

ROSS (``ross-rotordynamics``, the optional extra ``rubdyn[ross]``) builds the
shaft, disk and bearing elements and assembles them; this module only reads
its assembled matrices. ROSS 2.x carries six degrees of freedom per node,
``(x, y, z, alpha, beta, theta)``; its linear shaft, disk and bearing
elements do not couple the axial ``z`` and torsional ``theta`` motion to the
lateral one (`FERotor.uncoupled` measures it), so rubdyn keeps the lateral
four, ``(x, y, alpha, beta)`` per node, in node order.

The matrices stay in SI (kg, N/m, N s/m, m, rad); `FERotor.matrices` gives
``K(Omega)`` and ``C(Omega) + Omega G`` at a shaft speed in rad/s, the
bearings' coefficients taken at that speed as ROSS interpolates them.
Bearings that a config mounts on a casing node are left out of these
matrices and read one by one (`FERotor.bearing_by_tag`). This is the input
side (the config checks read the rotor's nodes and bearings here);
`rubdyn.model.ross` reduces and assembles it.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import re
import warnings
from dataclasses import dataclass
from functools import cached_property, lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from rubdyn.config.files import check_input_file
from rubdyn.errors import ConfigError

#: the lateral degrees of freedom of a ROSS node kept by rubdyn, in this order
LATERAL = ("x", "y", "alpha", "beta")
#: the degrees of freedom of a ROSS 2.x node (`Rotor.number_dof`)
ROSS_DOFS = ("x", "y", "z", "alpha", "beta", "theta")
INSTALL_HINT = "pip install 'rubdyn[ross]'"
#: the name of ROSS node ``k`` in a config (contact stations, unbalances)
NODE_PREFIX = "shaft_"


def import_ross() -> Any:
    """The ``ross`` package, imported quietly; a ConfigError with the install line if it is missing.

    Its dependency ccp prints a notice about the optional REFPROP library on
    the process's standard output and error streams and warns about it; both
    are silenced here (file descriptors 1 and 2 redirected for the import).
    """
    try:
        with warnings.catch_warnings(), _quiet_descriptors():
            warnings.simplefilter("ignore")
            return importlib.import_module("ross")
    except ImportError as exc:
        raise ConfigError(
            f"a [rotor_model] needs the ROSS package ({exc.name or 'ross'} is not installed): {INSTALL_HINT}"
        ) from None


@contextlib.contextmanager
def _quiet_descriptors():
    """Redirect the process's file descriptors 1 and 2 to the null device for the duration."""
    saved = []
    with open(os.devnull, "w") as null:
        try:
            for fd in (1, 2):
                try:
                    saved.append((fd, os.dup(fd)))
                    os.dup2(null.fileno(), fd)
                except OSError:
                    continue
            yield
        finally:
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)


def node_name(node: int) -> str:
    """The config name of ROSS node ``node``: ``shaft_<node>``."""
    return f"{NODE_PREFIX}{node}"


def parse_node(name: str) -> int | None:
    """The ROSS node number of a name ``shaft_<k>``, or ``None`` if the name has not that form."""
    if not name.startswith(NODE_PREFIX):
        return None
    tail = name[len(NODE_PREFIX) :]
    return int(tail) if tail.isdigit() else None


@dataclass(frozen=True)
class FEBearing:
    """A ROSS bearing element: its tag, node, the lateral indices it acts on, and the element itself."""

    tag: str
    node: int
    linked: int | None
    rows: np.ndarray  # local rows of the element's matrices kept (lateral)
    dofs: np.ndarray  # their indices in the lateral model
    element: Any

    def coefficients(self, speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The element's lateral ``K``, ``C`` and ``M`` at ``speed`` (rad/s), as ROSS interpolates them."""
        r = np.ix_(self.rows, self.rows)
        return (
            np.asarray(self.element.K(speed), dtype=float)[r],
            np.asarray(self.element.C(speed), dtype=float)[r],
            np.asarray(self.element.M(speed), dtype=float)[r],
        )

    @cached_property
    def at_rest(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`coefficients` at speed 0, evaluated once (the mass at rest is in `FERotor.M`, the reference scales read ``k_yy``)."""
        return self.coefficients(0.0)


@dataclass(frozen=True)
class FERotor:
    """The lateral matrices of a ROSS rotor, in SI, with its bearings kept apart.

    ``M``, ``K0``, ``C0`` and ``G`` are the speed-independent parts
    (shaft and disk elements, plus bearing masses taken at speed 0); each
    bearing adds its ``K(Omega)``, ``C(Omega)``. ``nodes`` are the ROSS node
    numbers and ``positions`` their axial coordinates (m); DOF ``4 k + j``
    is `LATERAL` ``[j]`` of ``nodes[k]``.
    """

    rotor: Any
    nodes: tuple[int, ...]
    positions: np.ndarray
    M: np.ndarray
    K0: np.ndarray
    C0: np.ndarray
    G: np.ndarray
    bearings: tuple[FEBearing, ...]
    keep: np.ndarray  # the ROSS global DOF index of each lateral DOF
    uncoupled: float  # the largest |entry| coupling lateral to axial/torsional DOFs, relative to each matrix's largest

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def dof_names(self) -> tuple[str, ...]:
        return tuple(f"{node_name(n)}_{d}" for n in self.nodes for d in LATERAL)

    def index(self, node: int) -> int:
        """The lateral index of ``x`` of ROSS node ``node`` (``y``, ``alpha``, ``beta`` follow)."""
        return 4 * self.nodes.index(node)

    def bearing_by_tag(self, tag: str) -> FEBearing:
        for b in self.bearings:
            if b.tag == tag:
                return b
        raise KeyError(tag)

    def matrices(self, speed: float, without: tuple[str, ...] = ()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``M``, ``K(Omega)``, ``C(Omega) + Omega G`` at ``speed`` (rad/s), the bearings tagged ``without`` left out."""
        M, K, C = self.M.copy(), self.K0.copy(), self.C0 + speed * self.G
        for b in self.bearings:
            if b.tag in without:
                continue
            kb, cb, mb = b.coefficients(speed)
            ix = np.ix_(b.dofs, b.dofs)
            K[ix] += kb
            C[ix] += cb
            M[ix] += mb - b.at_rest[2]
        return M, K, C

    @cached_property
    def mass_and_rest_stiffness(self) -> tuple[float, float]:
        """The rotor's total mass (kg) and its bearings' summed ``k_yy`` at rest (N/m), computed once per rotor.

        The mass is ``e^T M e`` for a rigid translation ``e`` in x (the mass the elements carry).
        """
        e = np.zeros(self.n_dof)
        e[0::4] = 1.0
        stiffness = sum(float(b.at_rest[0][1, 1]) for b in self.bearings)
        return float(e @ self.M @ e), stiffness


def _lateral_index(rotor: Any) -> np.ndarray:
    per = int(rotor.number_dof)
    if per != len(ROSS_DOFS):
        raise ConfigError(
            f"ROSS rotor: {per} degrees of freedom per node; rubdyn reads ROSS 2.x rotors with "
            f"{len(ROSS_DOFS)} ({', '.join(ROSS_DOFS)})"
        )
    local = [ROSS_DOFS.index(d) for d in LATERAL]
    n_nodes = int(rotor.ndof) // per
    return np.array([per * k + j for k in range(n_nodes) for j in local])


def _base_matrices(rotor: Any) -> dict[str, np.ndarray]:
    """ROSS's speed-independent ``M0``, ``K0``, ``C0``, ``G0``, summed again over its elements in their list order.

    ROSS sums them over a ``set`` of its elements, whose order follows the
    hash of their tags, which Python randomises per process: the same rotor
    gives matrices that differ in the last bits from one run to the next. The
    same element matrices summed in the rotor's own order are the same
    numbers every run.
    """
    n = int(rotor.ndof)
    out = {key: np.zeros((n, n)) for key in "MKCG"}
    bearing_ids = {id(b) for b in rotor.bearing_elements}
    for elm in rotor.elements:
        if id(elm) in bearing_ids:
            continue
        dofs = list(elm.dof_global_index.values())
        ix = np.ix_(dofs, dofs)
        out["M"][ix] += elm.M()
        out["C"][ix] += elm.C()
        out["K"][ix] += elm.K()
        out["G"][ix] += elm.G()
    return out


def from_rotor(rotor: Any) -> FERotor:
    """The `FERotor` of a ``ross.Rotor`` (its elements and assembly are ROSS's own)."""
    keep = _lateral_index(rotor)
    n_nodes = int(rotor.ndof) // int(rotor.number_dof)
    drop = np.setdiff1d(np.arange(int(rotor.ndof)), keep)
    position = {int(n): float(p) for n, p in zip(rotor.nodes, rotor.nodes_pos)}
    nodes = tuple(range(n_nodes))
    positions = np.array([position.get(n, np.nan) for n in nodes])
    lateral = {int(g): i for i, g in enumerate(keep)}
    bearings = []
    base = _base_matrices(rotor)
    M0 = base["M"].copy()
    for elm in rotor.bearing_elements:
        idx = list(elm.dof_global_index.values())
        rows = np.array([i for i, g in enumerate(idx) if int(g) in lateral])
        dofs = np.array([lateral[int(idx[i])] for i in rows])
        b = FEBearing(str(elm.tag), int(elm.n), getattr(elm, "n_link", None), rows, dofs, elm)
        M0[np.ix_(idx, idx)] += np.asarray(elm.M(0.0), dtype=float)
        bearings.append(b)
    full = {"M": M0, "K": base["K"], "C": base["C"], "G": base["G"]}
    coupling = 0.0
    for A in full.values():
        scale = float(np.max(np.abs(A))) or 1.0
        if drop.size:
            coupling = max(coupling, float(np.max(np.abs(A[np.ix_(keep, drop)]))) / scale)
    for elm in rotor.bearing_elements:
        idx = np.array(list(elm.dof_global_index.values()))
        for fn in (elm.K, elm.C):
            A = np.asarray(fn(0.0), dtype=float)
            lat = np.isin(idx, keep)
            if (~lat).any() and lat.any():
                scale = float(np.max(np.abs(A))) or 1.0
                coupling = max(coupling, float(np.max(np.abs(A[np.ix_(lat, ~lat)]))) / scale)
    sub = np.ix_(keep, keep)
    return FERotor(
        rotor=rotor,
        nodes=nodes,
        positions=positions,
        M=full["M"][sub],
        K0=full["K"][sub],
        C0=full["C"][sub],
        G=full["G"][sub],
        bearings=tuple(bearings),
        keep=keep,
        uncoupled=coupling,
    )


def _checked_file(path: str | Path) -> Path:
    """``path`` if it is a regular file that is not empty, else a ConfigError that says what it is."""
    try:
        p = check_input_file(path, "ROSS rotor")
        if p.stat().st_size == 0:
            raise ConfigError(f"{p}: the ROSS rotor file is empty (a rotor ROSS saved, Rotor.save, is expected)")
    except ConfigError as exc:
        raise ConfigError(f"rotor_model.ross: {exc}") from None
    return p


def _load_problem(exc: Exception) -> str:
    """What went wrong when ROSS loaded a file: the error's kind and, for TOML, where; never the file's text.

    A module ROSS needs for the file and cannot import is named, with the
    install line: that is the real cause, and no text of the file.
    """
    if isinstance(exc, ImportError):
        return f"it needs the Python module {exc.name or 'that ROSS imports'}, which is not installed: {INSTALL_HINT}"
    where = re.search(r"line (\d+),? column (\d+)", str(exc))
    return type(exc).__name__ + (f" at line {where[1]}, column {where[2]}" if where else "")


def load_rotor(path: str | Path) -> Any:
    """A ``ross.Rotor`` from a file ROSS saved (``Rotor.save``); a ConfigError naming the file if it does not load.

    The message says what kind of error ROSS raised (and where, for a TOML
    error), not its text: that may quote the file.
    """
    p = _checked_file(path)
    rs = import_ross()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rotor = rs.Rotor.load(str(p))
    except Exception as exc:  # ROSS raises what its TOML reader and element constructors raise
        raise ConfigError(f"rotor_model.ross: {p}: not a rotor ROSS can load ({_load_problem(exc)})") from None
    if not hasattr(rotor, "shaft_elements") or not rotor.shaft_elements:
        raise ConfigError(f"rotor_model.ross: {p}: ROSS loaded no shaft elements")
    return rotor


@lru_cache(maxsize=8)
def _cached(path: str, mtime_ns: int) -> FERotor:
    return from_rotor(load_rotor(path))


def read_rotor(path: str | Path) -> FERotor:
    """The `FERotor` of a ROSS rotor file, cached by path and modification time (the same file is read once)."""
    p = _checked_file(Path(path).resolve())
    return _cached(str(p), p.stat().st_mtime_ns)
