"""Event tasks of a parameter study: they live in `rubdyn.analysis.study.event_task` now.

This module is kept for one release so that its old import path works; it
re-exports every name it had.
"""

from __future__ import annotations

from rubdyn.analysis.study.event_task import (
    EVENT,
    EVENT_VARIABLES,
    FINITE_IF_DONE,
    SUPPORT_VARIABLES,
    EventTask,
    run_event_task,
    support_names,
    template_variables,
    verified_event_tasks,
)

__all__ = [
    "EVENT",
    "EVENT_VARIABLES",
    "FINITE_IF_DONE",
    "SUPPORT_VARIABLES",
    "EventTask",
    "run_event_task",
    "support_names",
    "template_variables",
    "verified_event_tasks",
]
