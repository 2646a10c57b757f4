"""Result datasets: schema, units, provenance attributes; output paths and atomic writing.

Every result is an `xarray.Dataset` whose attributes hold the full config
(TOML text), the package and library versions and the solver settings, so a
file reproduces itself: ``rubdyn.config_from_dataset(ds)`` gives the config back.

Output paths are checked before any computation (`check_output_path`): a
result that cannot be written is refused at once, not after a long run. Files
are written atomically (`atomic_write`): into a hidden temporary file beside
the target, then renamed onto it, so a crash never leaves a half-written file
under the target's name. Only regular files are ever replaced; a replaced file
keeps its mode, a new one gets the user's umask. Temporaries are named
``.NAME.XXXXXXXX.tmp``; an interrupted write removes its own
(`remove_temporaries`), and one left behind by a killed process (SIGKILL) is
removed by the next write to the same target.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import platform
import re
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rubdyn.config.checks import as_dataset, check_instance, check_path
from rubdyn.config.schema import Config, config_from_dict, parse_toml
from rubdyn.errors import ConfigError, RubdynError

if TYPE_CHECKING:
    import xarray as xr


def provenance(cfg: Config) -> dict[str, str | int | float]:
    """Attributes that make a result file reproduce itself."""
    import numba
    import scipy
    import xarray as xr

    from rubdyn import __version__

    attrs: dict[str, str | int | float] = {
        "title": "rubdyn result",
        "rubdyn_version": __version__,
        "formulation": cfg.formulation,
        "config_toml": cfg.to_toml(),
        "solver_method": cfg.solver.method,
        "solver_rtol": cfg.solver.rtol,
        "solver_atol": cfg.solver.atol,
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "python_version": platform.python_version(),
        "numpy_version": np.__version__,
        "scipy_version": scipy.__version__,
        "numba_version": numba.__version__,
        "xarray_version": xr.__version__,
        "conventions": "each variable's units attribute (UDUNITS, pint-parseable); the normalised set, the scales "
        "and the physical units in docs/theory.md §1",
    }
    attrs["model_options"] = "; ".join(cfg.options()) or "none (the paper's model)"
    if cfg.formulation == "general" and getattr(cfg, "rotor_model", None) is not None:
        from rubdyn.model.assembly import assemble_at
        from rubdyn.model.ross import rotor_provenance

        attrs.update(rotor_provenance(cfg, assemble_at))
    return attrs


def config_from_dataset(ds: xr.Dataset) -> Config:
    """The config a result was computed with (from its ``config_toml`` attribute); ``ds`` may be a result file's path."""
    ds = as_dataset(ds, "ds")
    text = ds.attrs.get("config_toml")
    if text is None:
        raise RubdynError("this dataset has no 'config_toml' attribute: not a rubdyn result")
    if not isinstance(text, str):
        raise RubdynError(f"the 'config_toml' attribute is a {type(text).__name__}, not TOML text")
    return config_from_dict(parse_toml(text, "config_toml attribute"), "config_toml attribute")


def _netcdf_safe(attrs: dict) -> dict:
    safe = {}
    for key, value in attrs.items():
        if value is None:
            continue
        if isinstance(value, (bool, np.bool_)):
            value = int(value)
        safe[key] = value
    return safe


def netcdf_ready(ds: xr.Dataset) -> xr.Dataset:
    """A copy whose attributes and object variables NetCDF can store (booleans as 0/1, no None)."""
    out = ds.copy()
    out.attrs = _netcdf_safe(ds.attrs)
    for name in out.variables:
        out[name].attrs = _netcdf_safe(out[name].attrs)
        if out[name].dtype == object:
            out[name] = out[name].astype(str)
    return out


OUTPUT_KINDS = ("file", "figure", "folder", "store")
TMP_SUFFIX = ".tmp"
TMP_RANDOM = re.compile(r"[a-z0-9_]{8}")  # the random part of a `tempfile.mkstemp` name
STUDY_ANALYSIS = "parameter study"  # the ``analysis`` attribute of a study store's root


class OutputPathError(ConfigError):
    """An output path rubdyn will not write (a folder, a device, an unwritable folder, ...): bad input."""


def figure_formats() -> tuple[str, ...]:
    """The file extensions matplotlib can save figures as (without the dot)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(sorted(FigureCanvasBase.get_supported_filetypes()))


def _existing_ancestor(path: Path) -> Path:
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    return parent


def _check_writable_folder(folder: Path, what: str) -> None:
    """Refuse unless ``folder`` (the output's folder, or the nearest existing one above it) takes new files."""
    if not folder.is_dir():
        raise OutputPathError(f"{what}: {folder} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".rubdyn-probe.", suffix=TMP_SUFFIX, dir=folder)
    except OSError as exc:
        raise OutputPathError(f"{what}: cannot create files in {folder} ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(probe)


def is_study_store(path: str | Path) -> bool:
    """Whether ``path`` is a Zarr store written by `rubdyn.analysis.study` (its root attributes say so)."""
    attrs_file = Path(path) / ".zattrs"
    try:
        attrs = json.loads(attrs_file.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(attrs, dict) and attrs.get("analysis") == STUDY_ANALYSIS and "rubdyn_version" in attrs


#: the metadata files of a Zarr (format 2) group, and of each of its arrays
GROUP_METADATA = frozenset({".zattrs", ".zgroup", ".zmetadata"})
ARRAY_METADATA = frozenset({".zarray", ".zattrs"})
#: a chunk of an array of ``n`` dims is ``n`` indices joined by dots (the separator rubdyn's stores use)
CHUNK_INDEX = re.compile(r"[0-9]+")
#: what Zarr names a chunk or metadata file while it writes it: the name, a dot, 32 hex digits, ``.partial``
ZARR_PARTIAL = re.compile(r"(?P<name>.+)\.[0-9a-f]{32}\.partial")
#: the foreign entries a refusal names (the first few)
FOREIGN_SHOWN = 3


def _listed_arrays(store: Path) -> dict[str, int] | None:
    """The arrays a Zarr store lists in its consolidated metadata (name: number of dims), or None if unreadable."""
    try:
        meta = json.loads((store / ".zmetadata").read_text(encoding="utf-8"))["metadata"]
        return {key[: -len("/.zarray")]: len(value["shape"]) for key, value in meta.items() if key.endswith("/.zarray")}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def _own_arrays(store: Path) -> dict[str, int]:
    """The arrays of a store: those its ``.zmetadata`` lists; for a store whose creation was cut short
    (no consolidated metadata yet), the sub-folders with a readable ``.zarray``."""
    listed = _listed_arrays(store)
    if listed is not None:
        return listed
    found = {}
    for entry in store.iterdir():
        if entry.is_dir() and not entry.is_symlink():
            try:
                found[entry.name] = len(json.loads((entry / ".zarray").read_text(encoding="utf-8"))["shape"])
            except (OSError, ValueError, KeyError, TypeError):
                continue
    return found


def _is_chunk(name: str, ndim: int) -> bool:
    parts = name.split(".")
    return len(parts) == max(ndim, 1) and all(CHUNK_INDEX.fullmatch(p) for p in parts)


def foreign_entries(store: str | Path) -> list[str]:
    """What a study store holds that is no part of its Zarr layout (paths relative to it; empty: nothing).

    The layout: the group's metadata files, and for each array the store lists
    (`_own_arrays`), a folder of its metadata files and chunks, plus any file
    Zarr was writing when it was killed (`ZARR_PARTIAL`). Anything else (a
    user's file, a symbolic link, another folder) is foreign.
    """
    root = Path(store)
    arrays = _own_arrays(root)
    foreign = []
    for entry in sorted(root.iterdir()):
        name = entry.name
        partial = ZARR_PARTIAL.fullmatch(name)
        if entry.is_symlink():
            foreign.append(name)
        elif entry.is_file() and (name in GROUP_METADATA or (partial and partial["name"] in GROUP_METADATA)):
            continue
        elif entry.is_dir() and name in arrays:
            for item in sorted(entry.iterdir()):
                part = ZARR_PARTIAL.fullmatch(item.name)
                own = item.name in ARRAY_METADATA or _is_chunk(item.name, arrays[name])
                if part:
                    stem = part["name"]
                    own = stem in ARRAY_METADATA or _is_chunk(stem, arrays[name]) or _is_chunk(stem, arrays[name] - 1)
                if item.is_symlink() or not item.is_file() or not own:
                    foreign.append(f"{name}/{item.name}")
        else:
            foreign.append(name)
    return foreign


def remove_study_store(store: str | Path, option: str = "--out") -> None:
    """Delete a study store rubdyn wrote, and nothing else: refuse (`OutputPathError`) a symbolic link or a
    folder that holds anything `foreign_entries` finds. Arrays go first and the root's metadata last, so
    a removal cut short still leaves a folder this accepts."""
    root = Path(store)
    what = f"{option} {root}"
    if root.is_symlink():
        raise OutputPathError(
            f"{what}: is a symbolic link (to {os.readlink(root)}); --overwrite deletes a study store only "
            "at its own path: give that path"
        )
    if not is_study_store(root):
        raise OutputPathError(f"{what}: exists and is not a study store written by rubdyn; it is left alone")
    foreign = foreign_entries(root)
    if foreign:
        shown_names = ", ".join(foreign[:FOREIGN_SHOWN]) + (", ..." if len(foreign) > FOREIGN_SHOWN else "")
        raise OutputPathError(
            f"{what}: holds what is no part of a study store ({len(foreign)} in all: {shown_names}); "
            "--overwrite deletes only what rubdyn wrote, so the folder is left alone"
        )
    entries = sorted(root.iterdir(), key=lambda e: (e.name in GROUP_METADATA, e.name == ".zattrs", e.name))
    for entry in entries:
        if entry.is_dir():
            shutil.rmtree(entry)
        else:
            entry.unlink(missing_ok=True)


def check_output_path(path: str | Path, *, kind: str, option: str = "--out") -> Path:
    """Check, before computing, that rubdyn can write ``path``; return it as a Path.

    ``kind``: ``"file"`` (a NetCDF or text file), ``"figure"`` (a file whose
    extension matplotlib can write), ``"folder"`` (a folder of outputs, made
    if missing) or ``"store"`` (a study's Zarr store: a folder rubdyn wrote, or
    a new one). A file output must not be a folder or anything but a regular
    file (a device, a FIFO); the folder it goes into must take new files.
    Raises `OutputPathError` (one line naming ``option``) otherwise.
    """
    if kind not in OUTPUT_KINDS:
        raise ValueError(f"kind must be one of {OUTPUT_KINDS}, got {kind!r}")
    target = Path(path)
    what = f"{option} {target}"
    if kind in ("file", "figure"):
        if target.is_dir():
            hint = " (give a file name inside it, e.g. " + str(target / "figure.png") + ")" if kind == "figure" else ""
            raise OutputPathError(f"{what}: is a folder, not a file{hint}")
        if target.exists() and not target.is_file():
            raise OutputPathError(f"{what}: exists and is not a regular file (a device, FIFO or socket); not replaced")
        if kind == "figure":
            formats = figure_formats()
            ext = target.suffix.lower().removeprefix(".")
            if ext not in formats:
                shown = f"'{target.suffix}'" if target.suffix else "no extension"
                raise OutputPathError(
                    f"{what}: unknown figure format ({shown}); use one of " + ", ".join("." + f for f in formats)
                )
        _check_writable_folder(_existing_ancestor(target), what)
    elif kind == "folder":
        if target.exists():
            if not target.is_dir():
                raise OutputPathError(f"{what}: exists and is not a folder")
            _check_writable_folder(target, what)
        else:
            _check_writable_folder(_existing_ancestor(target), what)
    else:
        if target.exists() or target.is_symlink():
            empty = target.is_dir() and not any(target.iterdir())
            if not empty and (not target.is_dir() or not is_study_store(target)):
                raise OutputPathError(
                    f"{what}: exists and is not a study store written by rubdyn; it is left alone "
                    "(give a new path for the store)"
                )
            _check_writable_folder(target, what)
        else:
            _check_writable_folder(_existing_ancestor(target), what)
    return target


def _temporaries(target: Path) -> Iterator[Path]:
    """Temporary files of `atomic_write` for ``target`` (``.NAME.XXXXXXXX.tmp`` beside it), and nothing else."""
    prefix = f".{target.name}."
    try:
        entries = list(os.scandir(target.parent))
    except OSError:
        return
    for entry in entries:
        name = entry.name
        if not (name.startswith(prefix) and name.endswith(TMP_SUFFIX)):
            continue
        middle = name[len(prefix) : -len(TMP_SUFFIX)]
        if TMP_RANDOM.fullmatch(middle) and entry.is_file(follow_symlinks=False):
            yield Path(entry.path)


def _new_file_mode() -> int:
    """The mode of a new file under the user's umask (as ``open`` would create it)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


#: the temporaries of the `atomic_write` calls in progress in this process (their paths)
_LIVE_TEMPORARIES: set[str] = set()


def remove_temporaries() -> None:
    """Remove every temporary of an `atomic_write` of this process that was not renamed onto its target.

    `atomic_write` removes its own when a write ends without its rename (an
    error, a KeyboardInterrupt from Ctrl-C or SIGTERM); the entry point of the
    CLI calls this on the way out, for one whose removal a second signal cut short.
    """
    for tmp in list(_LIVE_TEMPORARIES):
        Path(tmp).unlink(missing_ok=True)
        _LIVE_TEMPORARIES.discard(tmp)


@contextlib.contextmanager
def atomic_write(path: str | Path, option: str = "--out") -> Iterator[Path]:
    """Write a file atomically: yield a temporary path beside ``path``, rename it onto ``path`` on success.

    Refuses (`OutputPathError`) to replace anything but a regular file. The
    result keeps the mode of the file it replaces, or the umask's for a new
    one. Stale temporaries of this same target (a killed earlier write) are
    removed first; on an error or an interrupt (KeyboardInterrupt) the
    temporary is removed and ``path`` is left as it was.
    """
    target = Path(path)
    if target.is_dir() or (target.exists() and not target.is_file()):
        check_output_path(target, kind="file", option=option)
    target.parent.mkdir(parents=True, exist_ok=True)
    for stale in _temporaries(target):
        stale.unlink(missing_ok=True)
    mode = stat.S_IMODE(target.stat().st_mode) if target.is_file() else _new_file_mode()
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=TMP_SUFFIX, dir=target.parent)
        _LIVE_TEMPORARIES.add(tmp)
        os.close(fd)
        yield Path(tmp)
        os.chmod(tmp, mode)
        if target.exists() and not target.is_file():  # appeared while writing
            check_output_path(target, kind="file", option=option)
        os.replace(tmp, target)
        _LIVE_TEMPORARIES.discard(tmp)
    finally:
        if tmp is not None and tmp in _LIVE_TEMPORARIES:  # not renamed: an error or an interrupt
            Path(tmp).unlink(missing_ok=True)
            _LIVE_TEMPORARIES.discard(tmp)


def write_netcdf(ds: xr.Dataset, path: str | Path, groups: dict[str, xr.Dataset] | None = None) -> Path:
    """Write ``ds`` (and optional NetCDF ``groups``) with h5netcdf, atomically (`atomic_write`)."""
    import xarray as xr

    for name, value in (("ds", ds), *((f"groups[{key!r}]", g) for key, g in dict(groups or {}).items())):
        check_instance(value, xr.Dataset, name, "an xarray Dataset")
    check_path(path, "path")
    target = Path(path)
    with atomic_write(target) as tmp:
        netcdf_ready(ds).to_netcdf(tmp, engine="h5netcdf")
        for name, group in (groups or {}).items():
            netcdf_ready(group).to_netcdf(tmp, engine="h5netcdf", mode="a", group=name)
    return target


def write_text(text: str, path: str | Path) -> Path:
    """Write a UTF-8 text file atomically (`atomic_write`)."""
    target = Path(path)
    with atomic_write(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return target


def check_sweep_dataset(ds: xr.Dataset, source: str = "overlay") -> xr.Dataset:
    """``ds`` if it is a sweep Dataset (``rotor_max`` over ``direction`` and ``speed``, as `rubdyn.sweep`
    writes it), else `ConfigError` naming ``source``. The one check of every sweep overlay."""
    if "rotor_max" not in ds or not {"direction", "speed"} <= set(ds["rotor_max"].dims):
        raise ConfigError(f"{source}: not a sweep dataset (needs rotor_max over 'direction' and 'speed')")
    return ds


def read_sweep(path: str | Path, option: str = "--overlay") -> xr.Dataset:
    """A sweep written by ``rubdyn sweep`` read from ``path``, checked with `check_sweep_dataset`."""
    from rubdyn.config.files import check_input_file

    try:
        path = check_input_file(path, "sweep NetCDF")  # a FIFO or a device is named as such, not opened
    except ConfigError as exc:
        raise ConfigError(f"{option}: {exc}") from None
    import xarray as xr

    try:
        ds = xr.open_dataset(path, engine="h5netcdf").load()
    except Exception as exc:  # noqa: BLE001 - h5py/h5netcdf raise many kinds for a file that is not NetCDF
        raise ConfigError(f"{option}: {path}: not a NetCDF file ({type(exc).__name__})") from None
    return check_sweep_dataset(ds, f"{option}: {path}")
