"""How a compiled run ended: the status codes, their labels, and the one builder of the messages users read.

The compiled integrator (`rubdyn.timeint.integrate.advance`) returns a
`Status` as its integer value; the drivers store it in their result vectors
(`rubdyn.timeint.steady.Result`). A status other than ``OK`` stops the run
with the state, time and statistics where it stopped.
"""

from __future__ import annotations

from enum import IntEnum


class Status(IntEnum):
    """End of a run. The values are the codes the compiled integrator returns and the result vectors store."""

    OK = 0
    RUNAWAY = 1
    STEP_COLLAPSE = 2
    MAX_STEPS = 3
    NOT_FINITE = 4
    SPEED_RANGE = 5

    @property
    def label(self) -> str:
        """The short text of the status, as the ``status`` attribute and variable of the outputs hold it."""
        return _LABELS[self]


_LABELS = {
    Status.OK: "ok",
    Status.RUNAWAY: "runaway",
    Status.STEP_COLLAPSE: "step-size collapse",
    Status.MAX_STEPS: "step limit reached",
    Status.NOT_FINITE: "non-finite state",
    Status.SPEED_RANGE: "speed out of range",
}

#: label of each status code (the former ``STATUS`` table of `rubdyn.timeint.integrate`)
STATUS = {int(code): code.label for code in Status}

BELOW_FRACTION = 0.01  # the "last below" time is when the amplitude was last below this share of the runaway amplitude

#: what the message describes: one steady run, one point of a sweep, or a ramp record
CONTEXTS = ("point", "sweep", "ramp")


def status_message(
    status: int,
    t: float,
    context: str,
    *,
    speed: float = float("nan"),
    runaway_amplitude: float = float("nan"),
    t_below: float = float("nan"),
    cause: str | None = None,
) -> str:
    """The message of a run that ended with ``status`` at time ``t``.

    ``context`` (`CONTEXTS`) says what ran: ``"point"`` (a steady run at
    ``speed``; a runaway names ``runaway_amplitude`` and ``t_below``, the
    last time below `BELOW_FRACTION` of it), ``"sweep"`` (one point of a
    sweep: empty when ``ok``) or ``"ramp"`` (``speed`` is the shaft speed at
    ``t``, where the record ends; for `Status.SPEED_RANGE` the limit it passed). A runaway names its ``cause`` only when one
    is known (`rubdyn.model.system.runaway_cause`).
    """
    status = Status(status)
    runaway = f"runaway ({cause})" if cause else "runaway"
    if context == "sweep":
        if status == Status.OK:
            return ""
        if status == Status.RUNAWAY:
            return f"{runaway} at t = {t:.6g}"
        return f"{status.label} at t = {t:.6g}"
    if status == Status.OK:
        return "ok"
    if context == "ramp":
        if status == Status.RUNAWAY:
            return f"{runaway} at t = {t:.6g}, Omega = {speed:.4g}; record ends there"
        if status == Status.SPEED_RANGE:
            return (
                f"the shaft speed passed Omega = {speed:.4g}, the top of the model's validity range "
                f"(docs/theory.md §16), at t = {t:.6g}; record ends there"
            )
        return f"integration failed: {status.label} at t = {t:.6g}; record ends there"
    if context != "point":
        raise ValueError(f"context must be one of {', '.join(CONTEXTS)}, got {context!r}")
    if status == Status.RUNAWAY:
        return (
            f"{runaway}: amplitude passed {runaway_amplitude:g} at t = "
            f"{t:.6g}; last below {BELOW_FRACTION * runaway_amplitude:g} at t = {t_below:.6g}"
        )
    return f"integration failed at speed {speed:g}: {status.label} at t = {t:.6g}"
