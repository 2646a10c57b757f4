"""Event tasks of a parameter study (``task = "event"``, docs/theory.md §13 and §16).

Each parameter set is one blade-release event (`rubdyn.event`) instead of a
sweep. Its store holds one value per task (the settled speed, the resonance
that captures the shaft, the rub energy, the time in each rub regime) and one
per task and support (the peak load, the diversion damage), so that a user
maps them over the uncertain release speed, blade-off amount, torque scale
or clearance. `rubdyn.analysis.study` runs, writes and resumes these tasks as
it does sweeps; this module says what an event task computes and stores
(`EventTask`, a `rubdyn.analysis.study.tasks.StudyTask`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from rubdyn.analysis.study.tasks import Reader, StoredVariable
from rubdyn.config.limits import check_study_size
from rubdyn.config.schema import Config
from rubdyn.errors import ConfigError

if TYPE_CHECKING:
    from rubdyn.analysis.study.spec import Study, StudySpec

#: the task kind of an event study (``task = "event"``); once also passed as a task's sweep direction
EVENT = "event"
#: per task: the summary of `rubdyn.analysis.event.event_summary` (its quantity, in the event's own units)
EVENT_VARIABLES = {
    "final_speed": ("speed", "shaft speed at the end of the run"),
    "settled_speed": ("speed", "windmilling speed the shaft settles at (NaN: not settled)"),
    "balance_speed": ("speed", "speed where the air torque equals the drag (eq. 52)"),
    "captured_near": ("speed", "natural frequency that holds the shaft below its balance (NaN: none)"),
    "rub_energy": ("energy", "friction heat of all stations over the run"),
    "time_no_contact": ("time", "time in revolutions without contact"),
    "time_partial_rub": ("time", "time in revolutions of partial rub"),
    "time_full_annular_rub": ("time", "time in revolutions of full annular rub"),
    "normal_force_max": ("force", "largest normal force at any station"),
}
#: per task and support (`rubdyn.mount_loads`): the peak load and the diversion damage (largest over x, y, |F|)
SUPPORT_VARIABLES = {
    "peak_load": ("force", "largest load the support passes on"),
    "diversion_damage": (
        "dimensionless",
        "Miner damage of the diversion at the settled state (NaN: no [fatigue] or not settled)",
    ),
}
#: a done event task has these finite
FINITE_IF_DONE = ("final_speed", "rub_energy")


def support_names(cfg: Config) -> tuple[str, ...]:
    """The supports whose loads an event study stores (`rubdyn.model.assembly.Assembly.springs`)."""
    from rubdyn.model.assembly import assemble
    from rubdyn.post.loads import support_names as names

    return tuple(names(assemble(cfg)))


def template_variables(dims: tuple[str, ...], shape: tuple[int, ...], n_supports: int) -> dict[str, tuple]:
    """The store's data variables of an event study, filled with NaN (not run); the store uses `EventTask`."""
    task = EventTask(tuple(str(k) for k in range(n_supports)))
    return {name: ((*dims, *var.dims), var.template(shape), var.attrs) for name, var in task.variables().items()}


def run_event_task(cfg: Config) -> dict[str, Any]:
    """The stored values of one event task (`rubdyn.event` on ``cfg``, then its loads and damage)."""
    from rubdyn.analysis.event import event, settled_window
    from rubdyn.post.fatigue import fatigue

    ds = event(cfg)  # with its support loads (`rubdyn.mount_loads`)
    out: dict[str, Any] = {name: np.asarray(float(ds.attrs.get(name, math.nan))) for name in EVENT_VARIABLES}
    out["normal_force_max"] = np.asarray(float(np.nanmax(ds.normal_force.values, initial=0.0)))
    out["settled"] = np.asarray(1 if ds.attrs.get("settled") == "yes" else 0, dtype=np.int8)
    names = support_names(cfg)
    peak = np.full(len(names), np.nan)
    damage = np.full(len(names), np.nan)
    if ds.sizes["time"] > 1:
        peak = np.nanmax(ds["load_magnitude"].values, axis=0)
        window = settled_window(ds)
        if cfg.fatigue is not None and window is not None:
            fat = fatigue(window, cfg.fatigue, closed=True)
            damage = np.nanmax(fat.diversion_damage.values, axis=1)
    out["peak_load"] = peak
    out["diversion_damage"] = damage
    if ds.attrs["status"] != "ok":
        raise RuntimeError(ds.attrs["message"])
    return out


def verified_event_tasks(read, done: np.ndarray, count: int) -> np.ndarray:
    """Which done event tasks read back complete: every variable readable, the run's speed and energy finite.

    ``read(name)`` returns ``(values (count, ...), readable (count,))`` of a stored variable.
    """
    ok = done.copy()
    for name in (*EVENT_VARIABLES, *SUPPORT_VARIABLES, "settled"):
        values, readable = read(name)
        ok &= readable
        if name in FINITE_IF_DONE:
            ok &= np.isfinite(values.reshape(count))
    return ok


@dataclass(frozen=True)
class EventTask:
    """A blade-release event of one parameter set, with the loads of each support."""

    kind: ClassVar[str] = EVENT
    #: the figure of the whole store (`rubdyn.plots.study.event_study_figure`)
    figure: ClassVar[str] = "event_study_figure"
    supports: tuple[str, ...] = ()

    @classmethod
    def account(cls, ds, store: str) -> list[str]:
        """What an event study's store holds: the range of settled speeds, the captured tasks, the largest damage."""
        from rubdyn.analysis.study.store import FAILED, NOT_DONE
        from rubdyn.analysis.study.tasks import largest
        from rubdyn.analysis.summary import fmt
        from rubdyn.config.units import is_physical

        status = ds.task_status.values
        settled = ds.settled_speed.values
        captured = np.isfinite(ds.captured_near.values)
        if np.isfinite(settled).any():
            unit = ds.settled_speed.attrs["units"] if is_physical(ds) else "Omega/omega_r"
            lines = [
                f"settled speed: {fmt(float(np.nanmin(settled)))} to {fmt(float(np.nanmax(settled)))} ({unit}) "
                f"in {int(np.isfinite(settled).sum())} of {status.size} tasks; captured at a resonance: {int(captured.sum())}"
            ]
        else:
            lines = [f"settled speed: no task settled ({status.size} tasks)"]
        for name in ("peak_load", "diversion_damage"):
            peak = largest(ds, name)
            if peak is not None:
                lines.append(f"largest {name.replace('_', ' ')}: {fmt(peak[0])} ({peak[1]})")
        lines.append(
            f"failed tasks: {int((status == FAILED).sum())}; not run: {int((status == NOT_DONE).sum())}; results in {store}"
        )
        return lines

    @classmethod
    def check_spec(cls, spec: StudySpec) -> None:
        """An event has no speed axis: its speeds are the config's ``[event]``."""
        if "speed" in spec.model_fields_set:
            raise ValueError("an event study has no [speed] axis: the speeds of an event are in the config's [event]")

    @classmethod
    def for_study(cls, study: Study) -> EventTask:
        if study.base_config.event is None:
            raise ConfigError(f"{study.source}: an event study needs an [event] table in its base config or [config]")
        return cls(support_names(study.base_config))

    def variables(self) -> dict[str, StoredVariable]:
        out = {
            name: StoredVariable(attrs={"quantity": quantity, "long_name": meaning})
            for name, (quantity, meaning) in EVENT_VARIABLES.items()
        }
        for name, (quantity, meaning) in SUPPORT_VARIABLES.items():
            out[name] = StoredVariable(
                ("support",), (len(self.supports),), attrs={"quantity": quantity, "long_name": meaning}
            )
        out["settled"] = StoredVariable(fill=0, dtype=np.int8, attrs={"flag_values": [0, 1], "flag_meanings": "no yes"})
        return out

    def coords(self) -> dict[str, tuple]:
        return {"support": ("support", list(self.supports), {"long_name": "support spring (rubdyn.mount_loads)"})}

    def check_size(self, source: str, n_tasks: int) -> None:
        n_variables = len(EVENT_VARIABLES) + len(SUPPORT_VARIABLES) * len(self.supports)
        check_study_size(source, n_tasks, 1, 1, n_variables)

    def run(self, cfg: Config) -> dict[str, np.ndarray]:
        return run_event_task(cfg)

    def verify(self, read: Reader, count: int) -> np.ndarray:
        return verified_event_tasks(read, np.ones(count, dtype=bool), count)
