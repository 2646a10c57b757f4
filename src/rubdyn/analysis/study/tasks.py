"""The study-task protocol and the registry of task kinds (docs/theory.md §13).

A study runs one task per parameter set. What a task computes and what it
stores is said by its kind, a class registered here under the name a study
file gives as ``task = "NAME"``; the spec, the store and the runner know a
task only through this protocol, so a new kind is one module defining the
class plus one `register_task` line (`rubdyn.analysis.study`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from rubdyn.errors import shown

if TYPE_CHECKING:
    from rubdyn.config.schema import Config

#: ``read(name)``: a stored variable of ``count`` tasks as ``(values (count, ...), readable (count,))``
Reader = Callable[[str], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class StoredVariable:
    """One variable a task stores: its dims and shape after the study's parameter dims, fill value and attributes.

    The fill is what the store holds for a task not yet run.
    """

    dims: tuple[str, ...] = ()
    shape: tuple[int, ...] = ()
    fill: Any = np.nan
    dtype: Any = float
    attrs: dict[str, Any] = field(default_factory=dict)

    def template(self, task_shape: tuple[int, ...]) -> np.ndarray:
        """The fill of every task of a study whose parameter dims have ``task_shape``."""
        return np.full((*task_shape, *self.shape), self.fill, dtype=self.dtype)


@runtime_checkable
class StudyTask(Protocol):
    """What every parameter set of a study computes (`run`), stores (`variables`, `coords`) and checks (`verify`).

    An instance is made once per study by `for_study` and sent to every worker
    with the tasks: it must pickle, and hold only what `run` and the store need.
    """

    #: the study file's ``task = "..."``
    kind: ClassVar[str]

    @classmethod
    def check_spec(cls, spec: Any) -> None:
        """Raise ValueError for a table of the study file (`rubdyn.analysis.study.spec.StudySpec`) it does not take."""

    @classmethod
    def for_study(cls, study: Any) -> StudyTask:
        """The task of a `rubdyn.analysis.study.spec.Study` whose axes and base config are set.

        A ConfigError for a study this kind cannot run.
        """

    def variables(self) -> dict[str, StoredVariable]:
        """The data variables each task writes, in store order (the status variables are the store's own)."""

    def coords(self) -> dict[str, tuple]:
        """The coordinates of the dims `variables` adds, as xarray ``(dim, values, attrs)`` tuples."""

    def check_size(self, source: str, n_tasks: int) -> None:
        """Refuse a study whose store would be too large (`rubdyn.config.limits.check_study_size`)."""

    def run(self, cfg: Config) -> dict[str, np.ndarray]:
        """The stored values of one parameter set; an exception marks the task failed with its message."""

    def verify(self, read: Reader, count: int) -> np.ndarray:
        """Which of ``count`` tasks marked done read back complete (``(count,)`` bool): a resume reruns the rest."""


#: the task kind of a store written before stores named theirs
DEFAULT_KIND = "sweep"


def kind_of_store(ds) -> type[StudyTask]:
    """The task kind that wrote the study store ``ds`` (its ``task`` attribute)."""
    return task_kind(ds.attrs.get("task", DEFAULT_KIND))


def is_kind(task: Any, name: str) -> bool:
    """Whether the task object ``task`` is of the kind registered as ``name`` (for code kept for one release)."""
    return getattr(task, "kind", None) == name


def store_account(ds, store: str) -> list[str]:
    """The lines that say what the study store ``ds`` (read from ``store``) holds: its kind's ``account``.

    A kind without one gets the task counts alone.
    """
    account = getattr(kind_of_store(ds), "account", None)
    if account is not None:
        return account(ds, store)
    status = ds.task_status.values
    return [f"{status.size} tasks; results in {store}"]


def store_figure(ds) -> str | None:
    """The `rubdyn.plots.study` function drawing the whole store in one figure, or None for maps per direction.

    A kind says so in its ``figure`` attribute (none: the maps of a sweep study).
    """
    return getattr(kind_of_store(ds), "figure", None)


def largest(ds, name: str) -> tuple[float, str] | None:
    """The largest finite value of the variable ``name`` and where (``"dim = value, ..."``), or None if none is."""
    from rubdyn.analysis.summary import fmt

    values = ds[name].values
    if not np.isfinite(values).any():
        return None
    flat = int(np.nanargmax(values))
    where = np.unravel_index(flat, values.shape)
    at = ", ".join(
        f"{dim} = {fmt(ds[dim].values[i]) if ds[dim].dtype.kind == 'f' else ds[dim].values[i]}"
        for dim, i in zip(ds[name].dims, where)
        if dim in ds.coords
    )
    return float(values.flat[flat]), at


_KINDS: dict[str, type[StudyTask]] = {}


def register_task(kind: type[StudyTask]) -> type[StudyTask]:
    """Make ``kind`` available to study files as ``task = kind.kind``; returns it (usable as a decorator)."""
    needed = ("kind", "check_spec", "for_study", "variables", "coords", "check_size", "run", "verify")
    missing = [name for name in needed if not hasattr(kind, name)]
    if missing:
        raise TypeError(f"{kind.__name__} is not a study task: it has no {', '.join(missing)}")
    _KINDS[kind.kind] = kind
    return kind


def task_kinds() -> tuple[str, ...]:
    """The registered task kinds, in registration order."""
    return tuple(_KINDS)


def task_kind(name: str) -> type[StudyTask]:
    """The task kind registered as ``name``; ValueError naming the registered ones otherwise."""
    try:
        return _KINDS[name]
    except (KeyError, TypeError):
        allowed = " or ".join(f"'{k}'" for k in _KINDS)
        raise ValueError(f"task = {shown(name)}: Input should be {allowed}") from None
