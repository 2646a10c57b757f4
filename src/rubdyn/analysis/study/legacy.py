"""The calls of the sweep-direction convention, where ``"event"`` stood for an event task: kept for one release.

`run_task` and `run_tasks` took a task's speeds and direction; the runner now
sends the study's task object (`rubdyn.analysis.study.runner.compute_task`,
`rubdyn.analysis.study.runner.run_block`).
"""

from __future__ import annotations

from typing import Any

from rubdyn.analysis.study.event_task import EVENT, EventTask
from rubdyn.analysis.study.runner import compute_task, run_block
from rubdyn.analysis.study.sweep_task import SweepTask
from rubdyn.analysis.study.tasks import StudyTask


def _task_of(speeds: list[float], direction: str) -> StudyTask:
    """The task the old arguments meant: an event for the direction ``"event"``, else a sweep."""
    if direction == EVENT:
        return EventTask()
    directions = ("up", "down") if direction == "both" else (direction,)
    return SweepTask(tuple(float(v) for v in speeds), direction, directions)


def run_task(config_json: str, speeds: list[float], direction: str, task: int) -> dict[str, Any]:
    """One task: the sweep (or, for direction ``"event"``, the event) of one parameter set, as stored."""
    return compute_task(_task_of(speeds, direction), config_json, task)


def run_tasks(store: str, key: str, speeds: list[float], direction: str, items: list[tuple]) -> list[dict]:
    """Compute and write a block of tasks ``(task, index, config JSON)`` on a worker (`run_block`)."""
    return run_block(store, key, _task_of(speeds, direction), items)
