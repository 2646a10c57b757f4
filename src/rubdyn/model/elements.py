"""Structural elements behind one contract: their matrices, their DOF map and the load they pass on (§14, §15, §17).

Every part of a structure's linear model is an `Element`, as in ROSS's
elements: point masses, wing modes, spring-dampers, a ROSS rotor's block and
its casing bearings. An element has local coordinates ``u = T q`` (its DOF
map, `Element.dof_map`) and local matrices on them (`Element.matrices`:
``M``, ``C(Omega)`` with the gyroscopic term ``Omega G`` in it, ``K(Omega)``
at a normalised speed); it adds ``T^T X T`` of each to the system's
matrices (`Element.add_to`). The assembler (`rubdyn.model.assembly`) does
nothing but lay out the coordinates elements bring (`Element.coordinates`,
`Element.node_dofs`, `Element.moves`) and sum their contributions in order.

A support (an element that `Element.transmits`, with ``ends``) also passes on a load, the force on its
second end along a state record (`Element.load`, eq. 60); `rubdyn.post.loads`
asks every support the same way. `LinearSupport` is a support with ``2 x 2``
stiffness and damping on the relative displacement of its ends: a new kind
of linear support is one subclass giving `LinearSupport.coefficients`, and
one builder added with `register` that turns a general config into its
elements (docs/theory.md §14).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple

import numpy as np

from rubdyn.config.system import GROUND

#: the two axes of a node's displacement (x, y)
AXES = 2


class Local(NamedTuple):
    """An element's local matrices at one speed; None where it adds nothing. ``C`` holds ``Omega G``."""

    M: np.ndarray | None = None
    C: np.ndarray | None = None
    K: np.ndarray | None = None


class Layout(NamedTuple):
    """The degrees of freedom elements act on: their names, the nodes' x, y indices and every node's ``2 x n`` map.

    An `rubdyn.model.assembly.Assembly` has the same fields, so an element
    reads an assembly as it reads the layout it was assembled on.
    """

    dof_names: tuple[str, ...]
    node_dofs: dict[str, tuple[int, int]]
    node_maps: dict[str, np.ndarray]


class SupportLoad(NamedTuple):
    """A support's static preload ``(x, y)`` and its load history ``(n_t, 2)``, the preload included (eq. 60)."""

    preload: np.ndarray
    load: np.ndarray


def node_map(layout: Layout, node: str) -> np.ndarray:
    """The ``2 x n`` map of ``node``'s (x, y) displacement from ``q``; the ground's is zero."""
    if node == GROUND:
        return np.zeros((AXES, len(layout.dof_names)))
    return layout.node_maps[node]


@dataclass(frozen=True)
class Selection:
    """A DOF map that picks entries of ``q``: the local coordinates are ``q[index]`` (``T`` a selection)."""

    index: np.ndarray

    def scatter(self, A: np.ndarray, X: np.ndarray) -> None:
        """``A += T^T X T``: ``X`` added on the selected rows and columns."""
        A[np.ix_(self.index, self.index)] += X


@dataclass(frozen=True)
class Relative:
    """A DOF map onto the relative displacement of two nodes: ``u = T q`` with ``T = T_first - T_second`` (2 x n)."""

    T: np.ndarray

    def scatter(self, A: np.ndarray, X: np.ndarray) -> None:
        """``A += T^T X T`` for a full ``2 x 2`` ``X`` (cross terms included)."""
        A += self.T.T @ X @ self.T

    def scatter_axes(self, targets: Iterable[tuple[np.ndarray, tuple[float, float]]]) -> None:
        """``A += sum_a x_a t_a t_a^T`` for each ``(A, (x_x, x_y))``: a diagonal ``X``, axis by axis.

        Each axis updates only the DOFs its row ``t_a`` moves (a spring's two,
        not all of them, so a spring costs the same in a large system); the
        other products are zeros, which leave ``A`` as it is.
        """
        targets = tuple(targets)
        for axis in range(AXES):
            d = self.T[axis]
            at = np.flatnonzero(d)
            dd = np.outer(d[at], d[at])
            pair = np.ix_(at, at)
            for A, values in targets:
                A[pair] += values[axis] * dd


class Element:
    """One structural element: what it adds to ``M``, ``C(Omega)``, ``K(Omega)``, and the load it passes on.

    Subclasses give `dof_map` and `matrices`; an element with degrees of
    freedom of its own names them (`coordinates`, placed from index
    ``first`` of ``q``). A support (`transmits`) has ``ends``, its two
    nodes (the second possibly ``"ground"``), and a `load` the loads read.
    """

    name: str
    #: whether the element is a support: a load path with ``ends``, its two nodes (the load acts on the second)
    transmits: ClassVar[bool] = False

    @property
    def coordinates(self) -> tuple[str, ...]:
        """The names of the degrees of freedom the element adds to ``q`` (none by default)."""
        return ()

    def node_dofs(self, first: int) -> dict[str, tuple[int, int]]:
        """The nodes whose (x, y) are among the element's own coordinates, with their indices in ``q``."""
        return {}

    def moves(self, first: int) -> Iterator[tuple[str, int, tuple[float, float]]]:
        """``(node, column, (px, py))``: the element's coordinate ``column`` moves ``node`` by ``px``, ``py``."""
        return iter(())

    def dof_map(self, layout: Layout, first: int = 0) -> Selection | Relative:
        """How the element's local coordinates follow ``q`` (``first``: the index of its own first coordinate)."""
        raise NotImplementedError(f"{type(self).__name__} gives no DOF map")

    def matrices(self, speed: float = 0.0) -> Local:
        """The element's local ``M``, ``C(Omega) + Omega G`` and ``K(Omega)`` at normalised speed ``speed``."""
        raise NotImplementedError(f"{type(self).__name__} gives no matrices")

    def add_to(self, M: np.ndarray, C: np.ndarray, K: np.ndarray, layout: Layout, first: int, speed: float) -> None:
        """Add ``T^T X T`` of each local matrix ``X`` (`matrices`) to the system's ``M``, ``C``, ``K``."""
        T = self.dof_map(layout, first)
        local = self.matrices(speed)
        for A, X in ((M, local.M), (C, local.C), (K, local.K)):
            if X is not None:
                T.scatter(A, X)

    def weight(self, first: int) -> tuple[Any, np.ndarray] | None:
        """``(index, f)``: the load on ``q[index]`` per unit normalised acceleration along ``-y``; None if massless."""
        return None

    def load(self, layout: Layout, q: np.ndarray, v: np.ndarray, q_s: np.ndarray, speeds: np.ndarray, table=None):
        """The `SupportLoad` on the second end along displacements ``q`` and velocities ``v`` (``n_t x n``).

        ``q_s`` is the static state; ``speeds`` the normalised shaft speed
        per sample and ``table`` the speeds a speed-dependent support is
        interpolated on (None: taken exactly at each speed).
        """
        raise TypeError(f"{self.name!r} ({type(self).__name__}) is not a support: it passes on no load")


@dataclass(frozen=True)
class PointMass(Element):
    """A node's mass on its own (x, y) coordinates, ``<node>_x`` and ``<node>_y`` (eq. 35)."""

    name: str
    mass: float

    @property
    def coordinates(self) -> tuple[str, ...]:
        return (f"{self.name}_x", f"{self.name}_y")

    def node_dofs(self, first: int) -> dict[str, tuple[int, int]]:
        return {self.name: (first, first + 1)}

    def dof_map(self, layout: Layout, first: int = 0) -> Selection:
        return Selection(np.arange(first, first + AXES))

    def matrices(self, speed: float = 0.0) -> Local:
        return Local(M=np.diag([self.mass, self.mass]))

    def weight(self, first: int) -> tuple[Any, np.ndarray]:
        return [first + 1], np.array([-self.mass])


@dataclass(frozen=True)
class WingMode(Element):
    """A wing mode on its modal coordinate: modal mass, ``m omega^2``, ``2 zeta omega m`` (eq. 35).

    ``participation`` maps the nodes it moves (mounts) to their ``(px, py)``
    per unit modal coordinate.
    """

    name: str
    mass: float
    stiffness: float
    damping: float
    participation: dict[str, tuple[float, float]]

    @property
    def coordinates(self) -> tuple[str, ...]:
        return (self.name,)

    def moves(self, first: int) -> Iterator[tuple[str, int, tuple[float, float]]]:
        for node, share in self.participation.items():
            yield node, first, share

    def dof_map(self, layout: Layout, first: int = 0) -> Selection:
        return Selection(np.array([first]))

    def matrices(self, speed: float = 0.0) -> Local:
        return Local(M=np.array([[self.mass]]), C=np.array([[self.damping]]), K=np.array([[self.stiffness]]))


class LinearSupport(Element):
    """A support between two nodes with ``2 x 2`` stiffness ``k(Omega)`` and damping ``c(Omega)`` (docs/theory.md §17).

    Its local coordinates are the relative displacement ``t q`` of its ends
    (``t = T_first - T_second``); it adds ``t^T k t`` to ``K`` and
    ``t^T c t`` to ``C``, and passes on ``k(0) t q_s + k(Omega) t q + c(Omega) t q'``
    to its second end: the preload takes the support at rest, as the static
    state does. A subclass gives ``name``, ``ends`` and `coefficients`.
    """

    name: str
    ends: tuple[str, str]
    transmits: ClassVar[bool] = True

    def coefficients(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """The normalised ``2 x 2`` stiffness and damping at normalised ``speed``."""
        raise NotImplementedError(f"{type(self).__name__} gives no coefficients")

    def dof_map(self, layout: Layout, first: int = 0) -> Relative:
        return Relative(node_map(layout, self.ends[0]) - node_map(layout, self.ends[1]))

    def matrices(self, speed: float = 0.0) -> Local:
        k, c = self.coefficients(speed)
        return Local(C=c, K=k)

    def load(self, layout: Layout, q: np.ndarray, v: np.ndarray, q_s: np.ndarray, speeds: np.ndarray, table=None):
        D = self.dof_map(layout).T
        du, dv = q @ D.T, v @ D.T  # time x 2
        k0, _ = self.coefficients(0.0)
        pre = k0 @ (D @ q_s)
        return SupportLoad(pre, pre + self.force(speeds, du, dv, table))

    def force(self, speeds: np.ndarray, du: np.ndarray, dv: np.ndarray, table=None) -> np.ndarray:
        """``k(Omega) du + c(Omega) dv`` per sample; at one speed exactly, over a speed history on the table (eq. 47)."""
        unique = np.unique(speeds)
        if unique.size == 1 or table is None:
            out = np.empty_like(du)
            for w in unique:
                at = speeds == w
                k, c = self.coefficients(float(w))
                out[at] = du[at] @ k.T + dv[at] @ c.T
            return out
        nodes = np.asarray(table, dtype=float)
        coef = [self.coefficients(float(w)) for w in nodes]
        kb = np.array([c[0] for c in coef])
        cb = np.array([c[1] for c in coef])
        j = np.clip(np.searchsorted(nodes, speeds, side="right") - 1, 0, nodes.size - 2)
        theta = (speeds - nodes[j]) / (nodes[j + 1] - nodes[j])
        K = kb[j] + theta[:, None, None] * (kb[j + 1] - kb[j])
        C = cb[j] + theta[:, None, None] * (cb[j + 1] - cb[j])
        return np.einsum("tab,tb->ta", K, du) + np.einsum("tab,tb->ta", C, dv)


@dataclass(frozen=True)
class SupportSpring(LinearSupport):
    """A named spring and damper per axis, normalised (docs/theory.md §14, §17): a support without cross terms.

    ``ends`` names its two nodes (the second may be ``"ground"``, whose
    displacement is zero); ``stiffness`` and ``damping`` are ``(x, y)`` in
    units of ``k_r`` and ``m_r omega_r``. Its axes are uncoupled, so it adds
    ``k_a t_a t_a^T`` axis by axis on the DOFs each moves (eq. 35), and its
    load is eq. 60 per axis.
    """

    name: str
    ends: tuple[str, str]
    stiffness: tuple[float, float]
    damping: tuple[float, float]

    def coefficients(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        return np.diag(self.stiffness), np.diag(self.damping)

    def add_to(self, M: np.ndarray, C: np.ndarray, K: np.ndarray, layout: Layout, first: int, speed: float) -> None:
        self.dof_map(layout).scatter_axes(((K, self.stiffness), (C, self.damping)))

    def load(self, layout: Layout, q: np.ndarray, v: np.ndarray, q_s: np.ndarray, speeds: np.ndarray, table=None):
        D = self.dof_map(layout).T
        pre = np.zeros(AXES)
        out = np.zeros((q.shape[0], AXES))
        for axis in range(AXES):
            preload = self.stiffness[axis] * float(D[axis] @ q_s)
            pre[axis] = preload
            out[:, axis] = preload + self.stiffness[axis] * (q @ D[axis]) + self.damping[axis] * (v @ D[axis])
        return SupportLoad(pre, out)


@dataclass(frozen=True, eq=False)
class BearingSupport(LinearSupport):
    """A ROSS rotor's bearing that acts on a casing node (``bearings_to``, docs/theory.md §15): its load path.

    ``ends`` are the shaft node and the static node; ``coefficients(speed)``
    gives its normalised ``2 x 2`` stiffness and damping at a normalised
    speed, speed-dependent with cross terms.
    """

    name: str
    ends: tuple[str, str]
    block: Any = field(repr=False)

    def coefficients(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        return self.block.at(float(speed)).bearing(self.name)


@dataclass(frozen=True, eq=False)
class RotorBlockElement(Element):
    """A ROSS rotor's reduced block (`rubdyn.model.ross.RotorBlock`) on its own coordinates (docs/theory.md §15).

    Its matrices are the block's ``M``, ``C(Omega) + Omega G`` and ``K(Omega)``
    without the casing bearings (those are `BearingSupport` elements).
    """

    name: str
    block: Any = field(repr=False)

    @property
    def coordinates(self) -> tuple[str, ...]:
        return self.block.names

    def node_dofs(self, first: int) -> dict[str, tuple[int, int]]:
        return {name: (first + i, first + j) for name, (i, j) in self.block.interface.items()}

    def dof_map(self, layout: Layout, first: int = 0) -> Selection:
        return Selection(np.arange(first, first + self.block.size))

    def matrices(self, speed: float = 0.0) -> Local:
        M, K, C = self.block.at(float(speed)).matrices()
        return Local(M=M, C=C, K=K)

    def weight(self, first: int) -> tuple[Any, np.ndarray]:
        return slice(first, first + self.block.size), self.block.weight()


class Tables(NamedTuple):
    """What a builder reads: the general config, its `rubdyn.config.system.reference_factors`, whether to reduce.

    ``reduce`` says whether a ROSS rotor is reduced (Craig-Bampton) or keeps
    every lateral DOF.
    """

    cfg: Any
    factors: dict[str, float]
    reduce: bool = True


#: a builder turns a general config's tables into elements, in the order they are assembled
Builder = Callable[[Tables], Iterable[Element]]
#: the element kinds of a general config, by name, in assembly order (`register`)
ELEMENT_KINDS: dict[str, Builder] = {}


def register(kind: str, builder: Builder | None = None):
    """Add the builder of element kind ``kind``: `rubdyn.model.assembly` assembles its elements after the earlier kinds'.

    ``builder(tables)`` gets a `Tables` and returns the kind's elements
    (none if the config has none). Usable as a decorator,
    ``@register("kind")``. A kind registered twice is a ValueError;
    `unregister` removes one.
    """

    def add(fn: Builder) -> Builder:
        if kind in ELEMENT_KINDS:
            raise ValueError(f"element kind {kind!r} is already registered")
        ELEMENT_KINDS[kind] = fn
        return fn

    return add if builder is None else add(builder)


def unregister(kind: str) -> None:
    """Remove element kind ``kind`` (a KeyError if it is not registered)."""
    del ELEMENT_KINDS[kind]


def build_elements(tables: Tables) -> tuple[Element, ...]:
    """Every registered kind's elements of a general config, in registration order."""
    return tuple(element for builder in ELEMENT_KINDS.values() for element in builder(tables))
