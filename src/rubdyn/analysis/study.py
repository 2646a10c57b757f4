"""Parameter studies: many speed sweeps over parameter grids or samples, on Dask, resumable.

A study file (TOML) names a base config, a speed axis and either grid axes or
a sampling plan::

    base = "coupled.toml"          # relative to the study file; omitted: Table 1
    [config]                       # optional overrides of the base (same schema)
    [speed]
    start = 0.2
    stop = 2.0
    step = 0.05
    direction = "both"             # up, down, both, cold
    [[axis]]                       # a grid: every combination of the axes
    name = "contact.friction"
    values = [0.05, 0.1, 0.2]      # or start, stop, num
    [sampling]                     # or a sample: Latin hypercube / Monte Carlo
    method = "lhs"                 # "lhs" or "monte-carlo"
    samples = 64
    seed = 1
    [[sampling.parameter]]
    name = "contact.clearance"
    distribution = "uniform"       # uniform(low, high), normal(mean, std), lognormal(mean, sigma)
    low = 1.5
    high = 2.5

Every parameter set is one task: a sweep (`rubdyn.sweep`, one thread) over
the speed axis. Tasks run on a `distributed` cluster (a `LocalCluster` of
processes by default, or an existing scheduler) or serially in-process. The
Zarr store (dims ``direction``, ``speed`` and one per grid axis, or
``sample``) is chunked one task per chunk, so each task owns whole chunks:
the worker that computed a task writes its data into the store itself
(`write_task`; on a cluster the store must be on a file system every worker
shares), then marks it done, and the client only records the status the
workers return. Running the same command again skips the done tasks, so a
killed study resumes where it stopped and ends with the same store as an
uninterrupted run; a task whose worker died is rerun by the scheduler. A
task that raises is recorded as failed with its message; numerical failures
at single speeds are recorded inside the sweep as usual.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import time as _time
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import xarray as xr
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from rubdyn.analysis import study_event
from rubdyn.analysis.sweep import check_workers, speed_grid, sweep
from rubdyn.config import units
from rubdyn.config.checks import check_callable, check_flag, check_instance, check_path
from rubdyn.config.dotted import set_dotted
from rubdyn.config.limits import MAX_STUDY_TASKS, check_study_size
from rubdyn.config.schema import Config, _format_error, config_from_dict, files_beside, read_toml
from rubdyn.errors import ConfigError, RubdynError, shown
from rubdyn.post.regimes import REGIMES

TASK_VARIABLES = (
    "rotor_max",
    "rotor_rms",
    "stator_max",
    "wing_max",
    "rotor_rel_max",
    "stator_rel_max",
    "contact_fraction",
    "normal_force_max",
    "whirl_speed",
    "forward_fraction",
    "steady_residual",
    "lyapunov",
    "lyapunov_spread",
)
#: what a general system's task stores per contact station too (dims ``..., direction, speed, station``)
STATION_TASK_VARIABLES = (
    "station_gap_max",
    "station_contact_fraction",
    "station_normal_force_max",
    "station_rub_torque_max",
)
TASK_INTS = ("regime", "period_multiple")
NOT_DONE, DONE, FAILED = 0, 1, 2
STATUS_VARIABLES = ("task_message", "task_compute_s", "task_status")  # written in this order, the status last
MESSAGE_CHARS = 200  # the stored width of ``task_message`` (``<U200``)
ZARR_FORMAT = 2  # its string and consolidated-metadata support is settled; v3 still warns on both
# a lognormal's median is exp(mean): beyond this |mean| it is not a finite double (and no physical value)
LOGNORMAL_MAX_MEAN = 700.0
SEED_MAX = 2**63 - 1
SCHEDULER_CONNECT_TIMEOUT_S = 10  # a scheduler that does not answer within this is reported as unreachable


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class SpeedAxis(_Strict):
    start: Annotated[float, Field(gt=0)] = 0.2
    stop: Annotated[float, Field(gt=0)] = 2.0
    step: Annotated[float, Field(gt=0)] = 0.05
    direction: Literal["up", "down", "both", "cold"] = "both"


class GridAxis(_Strict):
    """One grid axis: numbers (``values`` or ``start, stop, num``) or names (``values = ["paper", "sliding"]``)."""

    name: str
    values: list[float] | list[str] | None = None
    start: float | None = None
    stop: float | None = None
    num: Annotated[int, Field(ge=1, le=100_000)] | None = None

    @model_validator(mode="after")
    def _one_form(self):
        if (self.values is None) == (self.start is None or self.stop is None or self.num is None):
            raise ValueError(f"axis {shown(self.name)}: give either values = [...] or start, stop and num")
        if self.values is not None and not self.values:
            raise ValueError(f"axis {shown(self.name)}: values is empty")
        return self

    def grid(self) -> np.ndarray:
        if self.values is not None:
            return np.array(self.values) if isinstance(self.values[0], str) else np.array(self.values, dtype=float)
        return np.linspace(self.start, self.stop, self.num)


class SampledParameter(_Strict):
    name: str
    distribution: Literal["uniform", "normal", "lognormal"] = "uniform"
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: Annotated[float, Field(gt=0)] | None = None
    sigma: Annotated[float, Field(gt=0)] | None = None

    @model_validator(mode="after")
    def _complete(self):
        need = {"uniform": ("low", "high"), "normal": ("mean", "std"), "lognormal": ("mean", "sigma")}[
            self.distribution
        ]
        missing = [k for k in need if getattr(self, k) is None]
        if missing:
            raise ValueError(
                f"parameter {shown(self.name)}: a {self.distribution} distribution needs {' and '.join(need)}"
            )
        if self.distribution == "uniform" and not self.low < self.high:
            raise ValueError(f"parameter {shown(self.name)}: low must be < high")
        if self.distribution == "lognormal" and abs(self.mean) > LOGNORMAL_MAX_MEAN:
            raise ValueError(
                f"parameter {shown(self.name)}: lognormal mean = {shown(self.mean)} is the mean of the logarithm "
                f"(the median is exp(mean)); it must be within [-{LOGNORMAL_MAX_MEAN:g}, {LOGNORMAL_MAX_MEAN:g}]"
            )
        return self

    def transform(self, u: np.ndarray) -> np.ndarray:
        """Map uniform(0, 1) variates to this distribution (inverse CDF)."""
        from scipy import stats

        if self.distribution == "uniform":
            return self.low + (self.high - self.low) * u
        if self.distribution == "normal":
            return stats.norm.ppf(u, loc=self.mean, scale=self.std)
        return stats.lognorm.ppf(u, s=self.sigma, scale=math.exp(self.mean))


class Sampling(_Strict):
    method: Literal["lhs", "monte-carlo"] = "lhs"
    samples: Annotated[int, Field(ge=1, le=MAX_STUDY_TASKS)] = 64
    seed: Annotated[int, Field(ge=0, le=SEED_MAX)] = 0
    parameter: Annotated[list[SampledParameter], Field(min_length=1)]


class StudySpec(_Strict):
    base: str | None = None
    config: dict[str, Any] = {}
    #: what each parameter set runs: a speed sweep, or a blade-release event (`rubdyn.analysis.study_event`)
    task: Literal["sweep", "event"] = "sweep"
    speed: SpeedAxis = SpeedAxis()
    axis: list[GridAxis] = []
    sampling: Sampling | None = None

    @model_validator(mode="after")
    def _grid_or_sample(self):
        if bool(self.axis) == (self.sampling is not None):
            raise ValueError("a study needs either [[axis]] tables (a grid) or a [sampling] table, not both")
        if self.task == "event" and "speed" in self.model_fields_set:
            raise ValueError("an event study has no [speed] axis: the speeds of an event are in the config's [event]")
        return self


class Study:
    """A validated study: its base config, speeds and the parameter value of every task."""

    def __init__(self, spec: StudySpec, base_dir: Path, source: str = "study"):
        self.spec = spec
        self.source = source
        base: dict[str, Any] = {}
        if spec.base is not None:
            path = (base_dir / spec.base).resolve()
            base = read_toml(path, "base config")
            files_beside(base, path.parent)
        over = json.loads(json.dumps(spec.config))
        files_beside(over, base_dir)
        self.base_data = _embed_files(_merge(base, over))
        self.base_config = config_from_dict(self.base_data, source)
        self.station_names = _station_names(self.base_config)
        s = spec.speed
        try:
            self.speeds = speed_grid(s.start, s.stop, s.step)
        except ConfigError as exc:
            names = {k: f"speed.{k}" for k in ("start", "stop", "step")}
            raise ConfigError(f"{source}: {exc.renamed(names)}") from None
        self.directions = ("up", "down") if s.direction == "both" else (s.direction,)
        self.event = spec.task == "event"
        self.supports: tuple[str, ...] = ()
        if self.event:
            if self.base_config.event is None:
                raise ConfigError(f"{source}: an event study needs an [event] table in its base config or [config]")
            self.supports = study_event.support_names(self.base_config)
        names = [a.name for a in spec.axis] if spec.sampling is None else [p.name for p in spec.sampling.parameter]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            what = "[[axis]]" if spec.sampling is None else "[[sampling.parameter]]"
            raise ConfigError(f"{source}: parameter {shown(twice[0])} appears in two {what} tables; give it once")
        if spec.sampling is None:
            self.names = [a.name for a in spec.axis]
            self.axes = {a.name: a.grid() for a in spec.axis}
            self.shape = tuple(v.size for v in self.axes.values())
            self._check_size(math.prod(self.shape))
            self.values = np.array(list(itertools.product(*self.axes.values())), dtype=object).reshape(
                -1, len(self.names)
            )
        else:
            sp = spec.sampling
            self.names = [p.name for p in sp.parameter]
            self.shape = (sp.samples,)
            self._check_size(sp.samples)
            u = _uniforms(sp.method, sp.samples, len(self.names), sp.seed)
            self.values = np.column_stack([p.transform(u[:, k]) for k, p in enumerate(sp.parameter)])
        for name in self.names:  # every parameter must be a config field with a valid value
            self.config(0, _check=name)
        if spec.sampling is None:
            # every grid value, one axis at a time: a misspelt name on a categorical axis is an error here
            for name, grid in self.axes.items():
                for value in grid:
                    data = json.loads(json.dumps(self.base_data))
                    set_dotted(data, name, str(value) if isinstance(value, str) else float(value))
                    try:
                        Config.model_validate(data)
                    except ValidationError as exc:
                        raise ConfigError(f"{source}: parameter {shown(name)}: {_format_error(exc)}") from None
        self.n_tasks = self.values.shape[0]

    def _check_size(self, n_tasks: int) -> None:
        """Refuse a study too large to hold its task list and store template (`rubdyn.config.limits`)."""
        if self.event:
            n_variables = len(study_event.EVENT_VARIABLES) + len(study_event.SUPPORT_VARIABLES) * len(self.supports)
            check_study_size(self.source, n_tasks, 1, 1, n_variables)
            return
        n_variables = len(TASK_VARIABLES) + len(self.station_variables) * max(1, len(self.station_names))
        check_study_size(self.source, n_tasks, len(self.directions), self.speeds.size, n_variables)

    @property
    def station_variables(self) -> tuple[str, ...]:
        """The per-station variables of the store: those of a general system, none for a built-in one."""
        return STATION_TASK_VARIABLES if self.station_names else ()

    @property
    def sampled(self) -> bool:
        return self.spec.sampling is not None

    def config(self, task: int, _check: str | None = None) -> Config:
        """The config of task ``task``."""
        data = json.loads(json.dumps(self.base_data))
        for name, value in zip(self.names, self.values[task]):
            set_dotted(data, name, str(value) if isinstance(value, str) else float(value))
        try:
            return Config.model_validate(data)
        except ValidationError as exc:
            what = f"parameter values of task {task}" if _check is None else f"parameter {shown(_check)}"
            raise ConfigError(f"{self.source}: {what}: {_format_error(exc)}") from None

    def dims(self) -> tuple[str, ...]:
        return ("sample",) if self.sampled else tuple(_dim(n) for n in self.names)

    def index(self, task: int) -> dict[str, int]:
        """Position of a task in the store's parameter dims."""
        if self.sampled:
            return {"sample": task}
        return dict(zip(self.dims(), np.unravel_index(task, self.shape)))

    def fingerprint(self) -> str:
        return json.dumps({"spec": self.spec.model_dump(mode="json"), "base": self.base_data}, sort_keys=True)


def _embed_files(data: dict) -> dict:
    """The config with the files it names read in (``event.torque`` as ``event.torque_table``): a task travels alone."""
    event = data.get("event")
    if isinstance(event, dict) and isinstance(event.get("torque"), str):
        from rubdyn.analysis.event import read_torque_csv

        rows = read_torque_csv(event["torque"])
        data = {**data, "event": {**{k: v for k, v in event.items() if k != "torque"}, "torque_table": rows}}
    return data


def _merge(base: dict, over: dict) -> dict:
    out = json.loads(json.dumps(base))
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _station_names(cfg: Config) -> tuple[str, ...]:
    """The contact stations of a general config (docs/theory.md §14); empty for a built-in formulation.

    Every task of a study has the same stations: its axes change values, never the structure.
    """
    if cfg.formulation == "general":
        return tuple(cfg.stations)  # the config's order, which is the assembly's
    from rubdyn import model
    from rubdyn.post.stations import is_general

    system = model.build(cfg)
    return tuple(system.station_names) if is_general(system) else ()


def _dim(name: str) -> str:
    return name.replace(".", "_")


def _uniforms(method: str, n: int, d: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if method == "monte-carlo":
        return rng.random((n, d))
    from scipy.stats import qmc

    return qmc.LatinHypercube(d=d, seed=rng).random(n)


def load_study(path: str | Path) -> Study:
    """Read and validate a study file, or raise ConfigError naming the problem."""
    check_path(path, "path")
    p = Path(path)
    data = read_toml(p, "study")
    try:
        spec = StudySpec.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_format_error(exc, str(p))) from None
    if spec.speed.stop < spec.speed.start:
        raise ConfigError(f"{p}: speed.stop ({spec.speed.stop:g}) must be >= speed.start ({spec.speed.start:g})")
    return Study(spec, p.parent, str(p))


def run_task(config_json: str, speeds: list[float], direction: str, task: int) -> dict[str, Any]:
    """One task: the sweep of one parameter set, reduced to the stored variables.

    Runs on a worker, which needs only rubdyn installed: the config travels as JSON.
    """
    start = _time.perf_counter()
    if direction == study_event.EVENT:
        try:
            out = study_event.run_event_task(Config.model_validate(json.loads(config_json)))
        except Exception as exc:  # recorded for this task; the study goes on
            message = f"{type(exc).__name__}: {exc}"
            return {"task": task, "status": FAILED, "message": message, "compute_s": _time.perf_counter() - start}
        return {"task": task, "status": DONE, "message": "", "data": out, "compute_s": _time.perf_counter() - start}
    try:
        cfg = Config.model_validate(json.loads(config_json))
        ds = sweep(cfg, speeds=speeds, direction=direction, workers=1)
        if ds.attrs["interrupted"]:  # the sweep stops on Ctrl-C/SIGTERM and returns what it has: not a result
            raise KeyboardInterrupt
    except Exception as exc:  # recorded for this task; the study goes on
        return {
            "task": task,
            "status": FAILED,
            "message": f"{type(exc).__name__}: {exc}",
            "compute_s": _time.perf_counter() - start,
        }
    codes = {name: k for k, name in enumerate(REGIMES)}
    out = {name: ds[name].values for name in TASK_VARIABLES}
    out.update({name: ds[name].values for name in STATION_TASK_VARIABLES if name in ds})
    out["regime"] = np.vectorize(lambda r: codes.get(str(r), codes["failed"]))(ds.regime.values).astype(np.int8)
    out["period_multiple"] = ds.period_multiple.values.astype(np.int16)
    return {"task": task, "status": DONE, "message": "", "data": out, "compute_s": _time.perf_counter() - start}


def _payloads(study: Study, tasks: list[int]):
    """``(task, config JSON)`` per task, or a failed result for a parameter set the config rejects."""
    for task in tasks:
        try:
            yield task, json.dumps(study.config(task).to_dict()), None
        except ConfigError as exc:
            yield task, None, {"task": task, "status": FAILED, "message": str(exc), "compute_s": 0.0}


def _template(study: Study) -> xr.Dataset:
    dims = study.dims()
    shape = study.shape
    data: dict[str, tuple] = {}
    coords: dict[str, Any] = {}
    if study.event:
        data.update(study_event.template_variables(dims, shape, len(study.supports)))
        coords["support"] = ("support", list(study.supports), {"long_name": "support spring (rubdyn.mount_loads)"})
    else:
        _sweep_template(study, data, coords)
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


def _quantity(name: str) -> dict:
    """The attributes naming the quantity of a stored sweep number (`rubdyn.post.metrics.metric_quantity`)."""
    from rubdyn.post.metrics import metric_quantity

    quantity = metric_quantity(name)
    return {"quantity": quantity} if quantity else {}


def _sweep_template(study: Study, data: dict, coords: dict) -> None:
    """The variables on ``direction`` x ``speed`` (and ``station``) of a sweep study, and those coordinates."""
    dims = study.dims()
    full = (*study.shape, len(study.directions), study.speeds.size)
    for name in TASK_VARIABLES:
        data[name] = ((*dims, "direction", "speed"), np.full(full, np.nan), _quantity(name))
    for name in study.station_variables:
        data[name] = (
            (*dims, "direction", "speed", "station"),
            np.full((*full, len(study.station_names)), np.nan),
            _quantity(name),
        )
    data["regime"] = (
        (*dims, "direction", "speed"),
        np.full(full, REGIMES.index("not-run"), dtype=np.int8),
        {"flag_values": list(range(len(REGIMES))), "flag_meanings": " ".join(REGIMES)},
    )
    data["period_multiple"] = ((*dims, "direction", "speed"), np.zeros(full, dtype=np.int16))
    coords["direction"] = ("direction", list(study.directions))
    coords["speed"] = ("speed", study.speeds, {"quantity": "speed", "long_name": "shaft speed Omega"})
    if study.station_names:
        coords["station"] = ("station", list(study.station_names), {"long_name": "contact station"})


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


VERIFY_BLOCK_VALUES = 2_000_000  # values read at a time when checking a store on resume
FINITE_IF_RUN = ("rotor_max", "rotor_rms", "rotor_rel_max", "contact_fraction", "normal_force_max")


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


def _verified_status(study: Study, store: Path) -> tuple[np.ndarray, int]:
    """The flat task status of an existing store, with every done task checked against its data.

    A done task is complete when every stored variable of its region reads
    back and agrees with its regime: no point ``not-run``, every point that
    ran (not ``runaway`` or ``failed``) with finite amplitudes and contact
    measures, and a ``no-contact`` point without normal force; the task's
    message and compute time must read back too. A missing chunk
    reads as its fill value, so a deleted one fails these checks; a truncated
    one fails the read. Returns the status (damaged done tasks reset to not
    done) and the number reset. A task whose own status cannot be read counts
    as damaged too.
    """
    import zarr

    group = zarr.open_group(str(store), mode="r", zarr_format=ZARR_FORMAT)
    n_points = 1 if study.event else len(study.directions) * study.speeds.size
    status = np.zeros(study.n_tasks, dtype=np.int8)
    damaged = np.zeros(study.n_tasks, dtype=bool)
    codes = {name: k for k, name in enumerate(REGIMES)}
    stopped = np.array([codes["runaway"], codes["failed"]])
    for block, first, count in _blocks(study, n_points):
        part = slice(first, first + count)
        values, readable = _read_flat(group["task_status"], study, block, first, count)
        status[part] = np.where(readable, values, NOT_DONE)
        damaged[part] = ~readable
        finished = readable & (values != NOT_DONE)
        for name in ("task_message", "task_compute_s"):
            bad = finished & ~_read_flat(group[name], study, block, first, count)[1]
            status[part][bad] = NOT_DONE
            damaged[part] |= bad
        done = finished & (values == DONE) & ~damaged[part]
        if not done.any():
            continue
        if study.event:
            ok = study_event.verified_event_tasks(
                lambda name, b=block, f=first, c=count: _read_flat(group[name], study, b, f, c), done, count
            )
            bad = done & ~ok
            status[part][bad] = NOT_DONE
            damaged[part] |= bad
            continue
        regime, ok = _read_flat(group["regime"], study, block, first, count)
        regime = regime.reshape(count, n_points)
        ok &= ((regime >= 0) & (regime < len(REGIMES)) & (regime != codes["not-run"])).all(axis=1)
        ran = ~np.isin(regime, stopped)
        for name in (*TASK_VARIABLES, *study.station_variables, "period_multiple"):
            data, readable_var = _read_flat(group[name], study, block, first, count)
            ok &= readable_var
            if name in FINITE_IF_RUN:
                finite = np.isfinite(data.reshape(count, n_points))
                ok &= np.where(ran, finite, True).all(axis=1)
                if name == "normal_force_max":
                    quiet = data.reshape(count, n_points) == 0.0
                    ok &= np.where(regime == codes["no-contact"], quiet, True).all(axis=1)
        bad = done & ~ok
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
    import asyncio

    from zarr.api import asynchronous as zarr_async
    from zarr.core.sync import sync

    async def write() -> None:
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
        # concurrent writes of the data chunks (on an object store each is one request), then status last
        data_names = [name for name in values if name not in STATUS_VARIABLES]
        await asyncio.gather(*(arrays[name].setitem(index, values[name]) for name in data_names))
        for name in STATUS_VARIABLES:
            await arrays[name].setitem(index, values[name])

    try:
        sync(write())
    except RubdynError:
        raise
    except Exception as exc:  # noqa: BLE001 - any failure to write is reported with the store and task
        raise RubdynError(
            f"{store}: task {result['task']} could not be written ({type(exc).__name__}: {exc}); "
            "every worker must see the store at this path (a shared file system)"
        ) from None


def run_tasks(store: str, key: str, speeds: list[float], direction: str, items: list[tuple]) -> list[dict]:
    """Compute and write a block of tasks ``(task, index, config JSON)``, one after the other, on a worker.

    Each task is written (`write_task`) as soon as it is computed, so a block
    cut short keeps the tasks it finished. Returns each task's status, message
    and compute time, without the data: the client only records them.
    """
    out = []
    for task, index, config_json in items:
        result = run_task(config_json, speeds, direction, task)
        write_task(store, key, index, result)
        out.append({k: result[k] for k in ("task", "status", "message", "compute_s")})
    return out


def _check_workers_see(client, store: str, key: str) -> None:
    """A RubdynError unless every worker of ``client`` opens the store and finds this study in it."""

    def sees(store: str, key: str) -> str:
        import zarr

        try:
            group = zarr.open_group(store, mode="r", zarr_format=ZARR_FORMAT, use_consolidated=True)
            found = hashlib.sha256(str(group.attrs.get("study", "")).encode()).hexdigest()
        except Exception as exc:  # noqa: BLE001 - reported below
            return f"{type(exc).__name__}: {exc}"
        return "" if found == key else "it holds another study"

    answers = client.run(sees, store, key)
    blind = {worker: why for worker, why in answers.items() if why}
    if blind:
        worker, why = next(iter(sorted(blind.items())))
        raise RubdynError(
            f"{len(blind)} of {len(answers)} Dask workers cannot open the study store {store} "
            f"(e.g. {worker}: {why}); the workers write their tasks into it, so --out must be on a "
            "file system every worker shares, at the same path"
        )


def _check_address(scheduler: str) -> None:
    """A ConfigError unless ``scheduler`` looks like a Dask scheduler address (``tcp://HOST:PORT``)."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port

    allowed = "'serial', or a Dask scheduler address such as tcp://HOST:8786"
    if not isinstance(scheduler, str) or not scheduler:
        raise ConfigError(f"scheduler must be {allowed}, got {shown(scheduler)}", "scheduler")
    try:
        protocol, location = parse_address(scheduler)
        if protocol in ("tcp", "tls"):
            parse_host_port(location)
    except (ValueError, TypeError) as exc:
        raise ConfigError(
            f"scheduler = {shown(scheduler)} is not an address ({exc}); use {allowed}", "scheduler"
        ) from None


def check_run_options(scheduler: str | None, workers: int | None) -> int:
    """Check the ``scheduler`` and ``workers`` arguments of `run_study`; the number of local workers."""
    import numba

    if scheduler not in (None, "serial"):
        _check_address(scheduler)
    return check_workers(workers, numba.config.NUMBA_NUM_THREADS)


def _unreachable(scheduler: str, exc: BaseException) -> RubdynError:
    return RubdynError(
        f"could not reach the Dask scheduler at {shown(scheduler)} within {SCHEDULER_CONNECT_TIMEOUT_S} s "
        f"({type(exc).__name__}); start it (dask scheduler), or leave the scheduler out for a local cluster"
    )


def check_scheduler(scheduler: str | None) -> None:
    """A RubdynError, before any work, if nothing accepts a connection at a ``tcp://`` or ``tls://`` scheduler address.

    Only the port is tried (`run_study` connects the client itself); the CLI
    asks before its progress display. Other protocols are left to the client.
    """
    if scheduler in (None, "serial"):
        return
    _check_address(scheduler)
    import socket

    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port

    protocol, location = parse_address(scheduler)
    if protocol not in ("tcp", "tls"):
        return
    host, port = parse_host_port(location)
    try:
        socket.create_connection((host, port), timeout=SCHEDULER_CONNECT_TIMEOUT_S).close()
    except OSError as exc:  # refused, unreachable, unknown host, timed out
        raise _unreachable(scheduler, exc) from None


def _connect(client_class, scheduler: str):
    """A client of the scheduler at ``scheduler``, or a RubdynError saying it could not be reached."""
    try:
        return client_class(scheduler, timeout=SCHEDULER_CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise _unreachable(scheduler, exc) from None


def run_study(
    study: Study,
    store: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    overwrite: bool = False,
    progress: Callable[[int, int], None] | None = None,
    stop_after: int | None = None,
    tasks_per_block: int = 1,
) -> dict[str, Any]:
    """Run the tasks not yet done; each is written into ``store`` by the worker that computed it.

    ``scheduler``: ``None`` starts a ``LocalCluster`` of ``workers`` processes
    (default: every core), ``"serial"`` runs in this process, anything else is
    the address of a running Dask scheduler whose workers all see ``store`` at
    the same path (checked before any task is sent). The client writes no task
    data: it creates or checks the store, sends the tasks and records the
    status each worker returns (`run_tasks`). ``tasks_per_block`` parameter
    sets go into one Dask task (fewer, longer tasks: less scheduler work per
    parameter set, a coarser progress and rerun unit). ``progress(done,
    total)`` is called as tasks finish. ``stop_after`` stops after that many
    new tasks (an interruption, for tests; on a cluster, tasks already running
    may still finish and be written). Returns counts and timings; ``repaired``
    counts the tasks marked done whose data was found damaged and that were
    computed again.
    """
    if isinstance(tasks_per_block, bool) or not isinstance(tasks_per_block, int) or tasks_per_block < 1:
        raise ConfigError(
            f"tasks_per_block must be a whole number >= 1, got {shown(tasks_per_block)}", "tasks_per_block"
        )
    check_instance(study, Study, "study", "a rubdyn study (rubdyn.load_study)")
    check_path(store, "store")
    overwrite = check_flag(overwrite, "overwrite")
    check_callable(progress, "progress")
    store = Path(store)
    workers = check_run_options(scheduler, workers)
    status, repaired = _open_or_create(study, store, overwrite)
    todo = [int(t) for t in np.flatnonzero(status == NOT_DONE)]
    done0 = study.n_tasks - len(todo)
    speeds = [float(v) for v in study.speeds]
    direction = study_event.EVENT if study.event else study.spec.speed.direction
    where, key = str(store.resolve()), study_key(study)  # absolute: a worker's working directory is not ours
    summary = {
        "tasks": study.n_tasks,
        "skipped": done0,
        "repaired": repaired,
        "run": 0,
        "failed": 0,
        "compute_s": 0.0,
        "interrupted": False,
    }
    start = _time.perf_counter()
    finished = 0

    def handle(results: list[dict]) -> bool:
        """Record finished tasks (already written); whether to stop."""
        nonlocal finished
        for result in results:
            finished += 1
            summary["run"] += 1
            summary["compute_s"] += result["compute_s"]
            summary["failed"] += int(result["status"] == FAILED)
            if progress is not None:
                progress(done0 + finished, study.n_tasks)
            if stop_after is not None and finished >= stop_after:
                return True
        return False

    def index(task: int) -> tuple[int, ...]:
        return tuple(int(i) for i in study.index(task).values())

    def rejected(result: dict) -> bool:
        """A parameter set the config rejects never reaches a worker: its status is written here."""
        write_task(where, key, index(result["task"]), result)
        return handle([result])

    try:
        if scheduler == "serial":
            for task, cfg_json, failed in _payloads(study, todo):
                if failed is not None:
                    stop = rejected(failed)
                else:
                    stop = handle(run_tasks(where, key, speeds, direction, [(task, index(task), cfg_json)]))
                if stop:
                    summary["interrupted"] = True
                    break
        else:
            from distributed import Client, LocalCluster, as_completed

            cluster = None
            if scheduler is None:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
                client = Client(cluster)
            else:
                client = _connect(Client, scheduler)
            try:
                _check_workers_see(client, where, key)
                stop = False
                items = []
                for task, cfg_json, failed in _payloads(study, todo):
                    if failed is not None:
                        stop = stop or rejected(failed)
                    else:
                        items.append((task, index(task), cfg_json))
                blocks = [items[k : k + tasks_per_block] for k in range(0, len(items), tasks_per_block)]
                n = len(blocks)
                futures = client.map(
                    run_tasks, [where] * n, [key] * n, [speeds] * n, [direction] * n, blocks, pure=False, retries=2
                )
                # results gathered on the client's event loop, a batch at a time: no round trip per task
                for batch in as_completed(futures, with_results=True).batches():
                    for _, results in batch:
                        stop = stop or handle(results)
                    if stop:
                        break
                if stop:
                    summary["interrupted"] = True
                    client.cancel(futures)
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
    except KeyboardInterrupt:
        summary["interrupted"] = True
    summary["wall_s"] = _time.perf_counter() - start
    return summary
