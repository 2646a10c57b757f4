"""Sweep tasks of a parameter study (``task = "sweep"``, the default; docs/theory.md §13).

Each parameter set is one speed sweep (`rubdyn.sweep`, one thread) over the
study's speed axis. Its store holds the sweep's measures on ``direction`` x
``speed`` (and ``station`` for a general system), its regime codes and period
multiples.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from rubdyn.analysis.study.tasks import Reader, StoredVariable
from rubdyn.analysis.sweep import sweep
from rubdyn.config.limits import check_study_size
from rubdyn.post.regimes import REGIMES

if TYPE_CHECKING:
    from rubdyn.analysis.study.spec import Study, StudySpec
    from rubdyn.config.schema import Config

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
#: a done sweep task has these finite at every point that ran (not runaway, not failed)
FINITE_IF_RUN = ("rotor_max", "rotor_rms", "rotor_rel_max", "contact_fraction", "normal_force_max")
REGIME_CODES = {name: k for k, name in enumerate(REGIMES)}


def _quantity(name: str) -> dict:
    """The attributes naming the quantity of a stored sweep number (`rubdyn.post.metrics.metric_quantity`)."""
    from rubdyn.post.metrics import metric_quantity

    quantity = metric_quantity(name)
    return {"quantity": quantity} if quantity else {}


@dataclass(frozen=True)
class SweepTask:
    """A sweep of one parameter set over the study's speeds, in its direction(s)."""

    kind: ClassVar[str] = "sweep"
    speeds: tuple[float, ...]
    direction: str  # the spec's: up, down, both or cold
    directions: tuple[str, ...]  # the store's direction coordinate
    station_names: tuple[str, ...] = ()

    @classmethod
    def account(cls, ds, store: str) -> list[str]:
        """What a sweep study's store holds: its regimes, the largest amplitude, runaway and failed tasks."""
        from rubdyn.analysis.study.store import FAILED, NOT_DONE
        from rubdyn.analysis.study.tasks import largest
        from rubdyn.analysis.summary import fmt

        regime = ds.regime.values
        codes, counts = np.unique(regime, return_counts=True)
        points = ", ".join(f"{REGIMES[int(c)]} {n}" for c, n in zip(codes, counts))
        lines = [f"regimes over {regime.size} points: {points}"]
        peak = largest(ds, "rotor_max")
        if peak is not None:
            lines.append(f"largest bounded max |rotor|: {fmt(peak[0])} ({peak[1]})")
        status = ds.task_status.values
        runaway_tasks = (regime == REGIMES.index("runaway")).reshape(status.size, -1).any(axis=1)
        lines.append(
            f"runaway (unbounded, dry whip): {int(runaway_tasks.sum())} of {status.size} tasks; "
            f"failed tasks: {int((status == FAILED).sum())}; not run: {int((status == NOT_DONE).sum())}"
        )
        lines.append(f"results in {store} (draw them with: rubdyn plot-study {store})")
        return lines

    @classmethod
    def check_spec(cls, spec: StudySpec) -> None:
        """Every study file table suits a sweep."""

    @classmethod
    def for_study(cls, study: Study) -> SweepTask:
        speeds = tuple(float(v) for v in study.speeds)
        return cls(speeds, study.spec.speed.direction, study.directions, study.station_names)

    @property
    def station_variables(self) -> tuple[str, ...]:
        """The per-station variables: those of a general system, none for a built-in one."""
        return STATION_TASK_VARIABLES if self.station_names else ()

    @property
    def _points(self) -> tuple[int, int]:
        return (len(self.directions), len(self.speeds))

    def variables(self) -> dict[str, StoredVariable]:
        points, dims = self._points, ("direction", "speed")
        out = {name: StoredVariable(dims, points, attrs=_quantity(name)) for name in TASK_VARIABLES}
        for name in self.station_variables:
            out[name] = StoredVariable((*dims, "station"), (*points, len(self.station_names)), attrs=_quantity(name))
        out["regime"] = StoredVariable(
            dims,
            points,
            REGIME_CODES["not-run"],
            np.int8,
            {"flag_values": list(range(len(REGIMES))), "flag_meanings": " ".join(REGIMES)},
        )
        out["period_multiple"] = StoredVariable(dims, points, 0, np.int16)
        return out

    def coords(self) -> dict[str, tuple]:
        out = {
            "direction": ("direction", list(self.directions)),
            "speed": ("speed", np.array(self.speeds), {"quantity": "speed", "long_name": "shaft speed Omega"}),
        }
        if self.station_names:
            out["station"] = ("station", list(self.station_names), {"long_name": "contact station"})
        return out

    def check_size(self, source: str, n_tasks: int) -> None:
        n_variables = len(TASK_VARIABLES) + len(self.station_variables) * max(1, len(self.station_names))
        check_study_size(source, n_tasks, len(self.directions), len(self.speeds), n_variables)

    def run(self, cfg: Config) -> dict[str, np.ndarray]:
        ds = sweep(cfg, speeds=list(self.speeds), direction=self.direction, workers=1)
        if ds.attrs["interrupted"]:  # the sweep stops on Ctrl-C/SIGTERM and returns what it has: not a result
            raise KeyboardInterrupt
        out = {name: ds[name].values for name in TASK_VARIABLES}
        out.update({name: ds[name].values for name in STATION_TASK_VARIABLES if name in ds})
        failed = REGIME_CODES["failed"]
        out["regime"] = np.vectorize(lambda r: REGIME_CODES.get(str(r), failed))(ds.regime.values).astype(np.int8)
        out["period_multiple"] = ds.period_multiple.values.astype(np.int16)
        return out

    def verify(self, read: Reader, count: int) -> np.ndarray:
        """Complete: no point ``not-run``, every point that ran with finite amplitudes and contact measures,
        and a ``no-contact`` point without normal force."""
        n_points = int(np.prod(self._points))
        regime, ok = read("regime")
        regime = regime.reshape(count, n_points)
        ok &= ((regime >= 0) & (regime < len(REGIMES)) & (regime != REGIME_CODES["not-run"])).all(axis=1)
        ran = ~np.isin(regime, [REGIME_CODES["runaway"], REGIME_CODES["failed"]])
        for name in (*TASK_VARIABLES, *self.station_variables, "period_multiple"):
            data, readable = read(name)
            ok &= readable
            if name in FINITE_IF_RUN:
                finite = np.isfinite(data.reshape(count, n_points))
                ok &= np.where(ran, finite, True).all(axis=1)
                if name == "normal_force_max":
                    quiet = data.reshape(count, n_points) == 0.0
                    ok &= np.where(regime == REGIME_CODES["no-contact"], quiet, True).all(axis=1)
        return ok
