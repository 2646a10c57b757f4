"""The Zarr store of a parameter study: create it, check it on resume, write one task (docs/theory.md §13).

The store has the study's parameter dims (one per grid axis, or ``sample``)
followed by the dims of its task kind (`rubdyn.analysis.study.tasks`), and is
chunked one task per chunk: each task owns whole chunks, so the worker that
computed it writes it (`write_task`), its status last.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from rubdyn.analysis.study.spec import Study, _dim
from rubdyn.config import units
from rubdyn.errors import RubdynError
from rubdyn.post.regimes import REGIMES

NOT_DONE, DONE, FAILED = 0, 1, 2
STATUS_VARIABLES = ("task_message", "task_compute_s", "task_status")  # written in this order, the status last
MESSAGE_CHARS = 200  # the stored width of ``task_message`` (``<U200``)
ZARR_FORMAT = 2  # its string and consolidated-metadata support is settled; v3 still warns on both
VERIFY_BLOCK_VALUES = 2_000_000  # values read at a time when checking a store on resume


def _template(study: Study) -> xr.Dataset:
    """The empty store of ``study``: its task's variables at their fill, every task not done."""
    dims, shape = study.dims(), study.shape
    data: dict[str, tuple] = {
        name: ((*dims, *var.dims), var.template(shape), var.attrs) for name, var in study.task.variables().items()
    }
    coords: dict[str, Any] = dict(study.task.coords())
    data["task_status"] = (
        dims,
        np.zeros(shape, dtype=np.int8),
        {"flag_values": [0, 1, 2], "flag_meanings": "not-done done failed"},
    )
    data["task_message"] = (dims, np.full(shape, "", dtype=f"<U{MESSAGE_CHARS}"))
    data["task_compute_s"] = (dims, np.full(shape, np.nan))
    if study.sampled:
        coords["sample"] = ("sample", np.arange(shape[0]))
        for k, name in enumerate(study.names):
            coords[_dim(name)] = ("sample", study.values[:, k], {"parameter": name})
    else:
        for name in study.names:
            coords[_dim(name)] = (_dim(name), study.axes[name], {"parameter": name})
    ds = xr.Dataset(data, coords=coords)
    from rubdyn.io import provenance

    ds.attrs = provenance(study.base_config)
    ds.attrs.update(
        {
            "analysis": "parameter study",
            "task": study.spec.task,
            "study": study.fingerprint(),
            "parameters": " ".join(study.names),
            "regime_labels": " ".join(REGIMES),
        }
    )
    # the tasks' results are in the config's own units (`rubdyn.sweep`, `rubdyn.event`): so is the store
    return units.finish(ds, units.scales_of(study.base_config))


def _encoding(study: Study, ds: xr.Dataset) -> dict:
    enc = {}
    for name, var in ds.data_vars.items():
        chunks = tuple(1 if d in study.dims() else ds.sizes[d] for d in var.dims)
        enc[name] = {"chunks": chunks}
    return enc


def open_store(store: str | Path) -> xr.Dataset:
    """A study store, opened lazily with its consolidated metadata (``.zmetadata``) or, if that is gone, without.

    Asking for what the store has keeps xarray from trying one, warning and
    falling back to the other: the data read are the same.
    """
    consolidated = (Path(store) / ".zmetadata").is_file()
    return xr.open_zarr(store, zarr_format=ZARR_FORMAT, consolidated=consolidated)


def check_store(study: Study, store: str | Path) -> None:
    """A RubdynError unless an existing, non-empty ``store`` holds ``study`` (the CLI asks before its progress display)."""
    store = Path(store)
    if not store.is_dir() or not any(store.iterdir()):
        return
    try:
        existing = open_store(store)
    except Exception as exc:  # noqa: BLE001 - any unreadable store is reported the same way
        raise RubdynError(
            f"{store}: a rubdyn study store whose metadata cannot be read ({type(exc).__name__}: {exc}); "
            "give another --out, or --overwrite to start it afresh"
        ) from None
    if existing.attrs.get("study") != study.fingerprint():
        raise RubdynError(f"{store} holds a different study; give another --out or --overwrite")


def _open_or_create(study: Study, store: Path, overwrite: bool) -> tuple[np.ndarray, int]:
    """Create the store (or check it belongs to this study); return the flat task status and the repairs.

    Only a store rubdyn wrote is ever reused or replaced (`rubdyn.io.check_output_path`):
    ``overwrite`` deletes a store only at its own path (not through a symbolic link) and
    only if it holds nothing but its Zarr layout (`rubdyn.io.remove_study_store`). On
    resume every task marked done is checked against its data (`_verified_status`); one
    whose data is missing, unreadable or incomplete is marked not done, to be computed again.
    """
    from rubdyn.io import check_output_path, remove_study_store

    check_output_path(store, kind="store")
    if overwrite and (store.is_symlink() or (store.exists() and any(store.iterdir()))):
        remove_study_store(store)
    if store.exists() and any(store.iterdir()) and not overwrite:
        check_store(study, store)
        return _verified_status(study, store)
    template = _template(study)
    template.to_zarr(store, mode="w", encoding=_encoding(study, template), consolidated=True, zarr_format=ZARR_FORMAT)
    return np.zeros(study.n_tasks, dtype=np.int8), 0


def _blocks(study: Study, values_per_task: int):
    """Slices of the store's first dim, each holding whole tasks: ``(slice, first task, n tasks)``."""
    lead = study.shape[0]
    per_row = study.n_tasks // lead
    rows = max(1, VERIFY_BLOCK_VALUES // max(1, per_row * values_per_task))
    for r0 in range(0, lead, rows):
        r1 = min(lead, r0 + rows)
        yield slice(r0, r1), r0 * per_row, (r1 - r0) * per_row


def _read_flat(array, study: Study, block: slice, first: int, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Values of ``count`` tasks from ``first`` as ``(count, ...)``, and which tasks could be read.

    One read of the block; if that fails (a truncated or corrupt chunk), one read per task, so
    only the damaged tasks are lost.
    """
    tail = array.shape[len(study.shape) :]
    try:
        return np.asarray(array[block]).reshape(count, *tail), np.ones(count, dtype=bool)
    except Exception:  # noqa: BLE001 - the codec's error for a damaged chunk
        pass
    values = np.zeros((count, *tail), dtype=array.dtype)
    readable = np.ones(count, dtype=bool)
    for k in range(count):
        index = tuple(int(i) for i in study.index(first + k).values())
        try:
            values[k] = array[index]
        except Exception:  # noqa: BLE001
            readable[k] = False
    return values, readable


def _values_per_task(study: Study) -> int:
    """The largest number of values one task stores in a variable: the unit of a verification read."""
    return max((int(np.prod(var.shape)) for var in study.task.variables().values()), default=1)


def _verified_status(study: Study, store: Path) -> tuple[np.ndarray, int]:
    """The flat task status of an existing store, with every done task checked against its data.

    A done task is complete when its message and compute time read back and
    its task kind finds its data complete (`rubdyn.analysis.study.tasks.StudyTask.verify`:
    for a sweep, every point run with finite measures). A missing chunk
    reads as its fill value, so a deleted one fails these checks; a truncated
    one fails the read. Returns the status (damaged done tasks reset to not
    done) and the number reset. A task whose own status cannot be read counts
    as damaged too.
    """
    import zarr

    group = zarr.open_group(str(store), mode="r", zarr_format=ZARR_FORMAT)
    status = np.zeros(study.n_tasks, dtype=np.int8)
    damaged = np.zeros(study.n_tasks, dtype=bool)
    for block, first, count in _blocks(study, _values_per_task(study)):
        part = slice(first, first + count)

        def read(name: str, b=block, f=first, c=count) -> tuple[np.ndarray, np.ndarray]:
            return _read_flat(group[name], study, b, f, c)

        values, readable = read("task_status")
        status[part] = np.where(readable, values, NOT_DONE)
        damaged[part] = ~readable
        finished = readable & (values != NOT_DONE)
        for name in ("task_message", "task_compute_s"):
            bad = finished & ~read(name)[1]
            status[part][bad] = NOT_DONE
            damaged[part] |= bad
        done = finished & (values == DONE) & ~damaged[part]
        if not done.any():
            continue
        bad = done & ~study.task.verify(read, count)
        status[part][bad] = NOT_DONE
        damaged[part] |= bad
    return status, int(damaged.sum())


def study_key(study: Study) -> str:
    """A short digest of the study's fingerprint: a writer checks it against the store before it writes."""
    return hashlib.sha256(study.fingerprint().encode()).hexdigest()


def write_task(store: str, key: str, index: tuple[int, ...], result: dict) -> None:
    """Write one task's region of the store, then mark it done: run on the worker that computed it.

    ``index`` is the task's position in the parameter dims. Every array of the
    store is chunked 1 along those dims (`_encoding`), so a task owns whole
    chunks and two writers never touch the same chunk. The data are written
    first, then the message and compute time, and the status last: every chunk
    write is atomic (a temporary file renamed), so a writer killed at any point
    leaves the task not done, or done with all of its data, never done and
    incomplete. Rewriting a task (a rerun after a lost worker) writes the same
    bytes. A store that no longer holds this study (``key``, `study_key`: it
    was started afresh with another study since) is refused, not written.
    """
    from zarr.core.sync import sync

    try:
        sync(_write(store, key, index, result))
    except RubdynError:
        raise
    except Exception as exc:  # noqa: BLE001 - any failure to write is reported with the store and task
        raise RubdynError(
            f"{store}: task {result['task']} could not be written ({type(exc).__name__}: {exc}); "
            "every worker must see the store at this path (a shared file system)"
        ) from None


async def _write(store: str, key: str, index: tuple[int, ...], result: dict) -> None:
    """The chunk writes of `write_task`: the data concurrently (on an object store each is one request), status last."""
    import asyncio

    from zarr.api import asynchronous as zarr_async

    group = await zarr_async.open_group(store=store, mode="r+", zarr_format=ZARR_FORMAT, use_consolidated=True)
    if hashlib.sha256(str(group.attrs.get("study", "")).encode()).hexdigest() != key:
        raise RubdynError(f"{store} no longer holds this study (it was started afresh since); task not written")
    data = result.get("data", {}) if result["status"] == DONE else {}
    values = {
        **{name: np.asarray(v) for name, v in data.items()},
        "task_message": np.array(result["message"][:MESSAGE_CHARS], dtype=f"<U{MESSAGE_CHARS}"),
        "task_compute_s": np.array(result["compute_s"], dtype=float),
        "task_status": np.array(result["status"], dtype=np.int8),
    }
    arrays = dict(zip(values, await asyncio.gather(*(group.getitem(name) for name in values))))
    for name, array in arrays.items():
        chunks = array.metadata.chunks[: len(index)]
        if any(c != 1 for c in chunks):
            raise RubdynError(
                f"{store}: {name} is chunked {array.metadata.chunks}, not one task per chunk; "
                "give another --out or --overwrite to start it afresh"
            )
    data_names = [name for name in values if name not in STATUS_VARIABLES]
    await asyncio.gather(*(arrays[name].setitem(index, values[name]) for name in data_names))
    for name in STATUS_VARIABLES:
        await arrays[name].setitem(index, values[name])
