"""The study file of a parameter study and its axes: the validated `Study` (docs/theory.md §13).

A study file (TOML) names a base config, a task kind (`rubdyn.analysis.study.tasks`),
a speed axis and either grid axes or a sampling plan (the grammar is in
`rubdyn.analysis.study`). `load_study` reads and checks it; a `Study` gives the
config, the store position and the parameter values of every task.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from rubdyn.analysis.study.tasks import StudyTask, task_kind
from rubdyn.analysis.sweep import speed_grid
from rubdyn.config.checks import check_path
from rubdyn.config.dotted import set_dotted
from rubdyn.config.limits import MAX_STUDY_TASKS
from rubdyn.config.schema import Config, _format_error, config_from_dict, files_beside, read_toml
from rubdyn.errors import ConfigError, shown

# a lognormal's median is exp(mean): beyond this |mean| it is not a finite double (and no physical value)
LOGNORMAL_MAX_MEAN = 700.0
SEED_MAX = 2**63 - 1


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
    #: what each parameter set runs: a registered task kind (`rubdyn.analysis.study.tasks.task_kinds`)
    task: str = "sweep"
    speed: SpeedAxis = SpeedAxis()
    axis: list[GridAxis] = []
    sampling: Sampling | None = None

    @field_validator("task", mode="before")
    @classmethod
    def _registered(cls, value: Any) -> str:
        task_kind(value)
        return value

    @model_validator(mode="after")
    def _grid_or_sample(self):
        if bool(self.axis) == (self.sampling is not None):
            raise ValueError("a study needs either [[axis]] tables (a grid) or a [sampling] table, not both")
        task_kind(self.task).check_spec(self)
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
        #: what every parameter set computes and stores
        self.task: StudyTask = task_kind(spec.task).for_study(self)
        names = [a.name for a in spec.axis] if spec.sampling is None else [p.name for p in spec.sampling.parameter]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            what = "[[axis]]" if spec.sampling is None else "[[sampling.parameter]]"
            raise ConfigError(f"{source}: parameter {shown(twice[0])} appears in two {what} tables; give it once")
        if spec.sampling is None:
            self.names = [a.name for a in spec.axis]
            self.axes = {a.name: a.grid() for a in spec.axis}
            self.shape = tuple(v.size for v in self.axes.values())
            self.task.check_size(source, math.prod(self.shape))
            self.values = np.array(list(itertools.product(*self.axes.values())), dtype=object).reshape(
                -1, len(self.names)
            )
        else:
            sp = spec.sampling
            self.names = [p.name for p in sp.parameter]
            self.shape = (sp.samples,)
            self.task.check_size(source, sp.samples)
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

    @property
    def event(self) -> bool:
        """Whether each task is a blade-release event (kept for one release: use ``study.task.kind``)."""
        from rubdyn.analysis.study.tasks import is_kind

        return is_kind(self.task, "event")

    @property
    def supports(self) -> tuple[str, ...]:
        """The supports an event study stores loads of; empty for other kinds (kept for one release)."""
        return getattr(self.task, "supports", ())

    @property
    def station_variables(self) -> tuple[str, ...]:
        """The per-station variables of a sweep study's store; empty for other kinds (kept for one release)."""
        return getattr(self.task, "station_variables", ())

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
