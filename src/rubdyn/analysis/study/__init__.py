"""Parameter studies: many speed sweeps over parameter grids or samples, on Dask, resumable.

A study file (TOML) names a base config, a speed axis and either grid axes or
a sampling plan::

    base = "coupled.toml"          # relative to the study file; omitted: Table 1
    task = "sweep"                 # what each parameter set runs: "sweep" or "event"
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

The code is split by concern: `spec` (the study file and its axes, `Study`),
`tasks` (the task protocol and registry), `sweep_task` and `event_task` (the
two task kinds), `store` (the Zarr store: create, resume, verify, write) and
`runner` (local cluster, scheduler or serial; progress; interruption). A new
task kind is one module with a `tasks.StudyTask` class and one
`register_task` line below. Every name this module had before the split is
still importable from it.
"""

from __future__ import annotations

from rubdyn.analysis.study import event_task as study_event
from rubdyn.analysis.study.event_task import EventTask
from rubdyn.analysis.study.legacy import run_task, run_tasks
from rubdyn.analysis.study.runner import (
    SCHEDULER_CONNECT_TIMEOUT_S,
    _check_address,
    _check_workers_see,
    _connect,
    _payloads,
    _unreachable,
    check_run_options,
    check_scheduler,
    compute_task,
    run_block,
    run_study,
)
from rubdyn.analysis.study.spec import (
    LOGNORMAL_MAX_MEAN,
    SEED_MAX,
    GridAxis,
    SampledParameter,
    Sampling,
    SpeedAxis,
    Study,
    StudySpec,
    _dim,
    _embed_files,
    _merge,
    _station_names,
    _uniforms,
    load_study,
)
from rubdyn.analysis.study.store import (
    DONE,
    FAILED,
    MESSAGE_CHARS,
    NOT_DONE,
    STATUS_VARIABLES,
    VERIFY_BLOCK_VALUES,
    ZARR_FORMAT,
    _blocks,
    _encoding,
    _open_or_create,
    _read_flat,
    _template,
    _verified_status,
    check_store,
    open_store,
    study_key,
    write_task,
)
from rubdyn.analysis.study.sweep_task import (
    FINITE_IF_RUN,
    STATION_TASK_VARIABLES,
    TASK_INTS,
    TASK_VARIABLES,
    SweepTask,
)
from rubdyn.analysis.study.tasks import StoredVariable, StudyTask, register_task, task_kind, task_kinds

register_task(SweepTask)
register_task(EventTask)

__all__ = [
    "DONE",
    "FAILED",
    "FINITE_IF_RUN",
    "LOGNORMAL_MAX_MEAN",
    "MESSAGE_CHARS",
    "NOT_DONE",
    "SCHEDULER_CONNECT_TIMEOUT_S",
    "SEED_MAX",
    "STATION_TASK_VARIABLES",
    "STATUS_VARIABLES",
    "TASK_INTS",
    "TASK_VARIABLES",
    "VERIFY_BLOCK_VALUES",
    "ZARR_FORMAT",
    "EventTask",
    "GridAxis",
    "SampledParameter",
    "Sampling",
    "SpeedAxis",
    "StoredVariable",
    "Study",
    "StudySpec",
    "StudyTask",
    "SweepTask",
    "check_run_options",
    "check_scheduler",
    "check_store",
    "compute_task",
    "load_study",
    "open_store",
    "register_task",
    "run_block",
    "run_study",
    "run_task",
    "run_tasks",
    "study_event",
    "study_key",
    "task_kind",
    "task_kinds",
    "write_task",
]
# the internal names tests and benchmarks reached here before the split
_INTERNAL = (
    _blocks,
    _check_address,
    _check_workers_see,
    _connect,
    _dim,
    _embed_files,
    _encoding,
    _merge,
    _open_or_create,
    _payloads,
    _read_flat,
    _station_names,
    _template,
    _uniforms,
    _unreachable,
    _verified_status,
)
