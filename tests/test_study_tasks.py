"""Study task kinds behind one protocol: a kind defined here runs through the real runner and store, resumably,
and the stores of the built-in kinds keep their layout."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
import xarray as xr

from rubdyn.analysis.study import tasks as task_registry
from rubdyn.analysis.study.tasks import StoredVariable, register_task, task_kinds
from rubdyn.errors import ConfigError
from rubdyn.post.regimes import REGIMES

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FRICTIONS = [0.05, 0.1, 0.2]
CLEARANCES = [1.5, 2.5]
#: the trailing dim of the closed-form task's vector variable
POWERS = (1, 2, 3)
CLOSED_FORM_STUDY = f"""task = "closed-form"
[config]
formulation = "rotor-stator"
[[axis]]
name = "contact.friction"
values = {FRICTIONS}
[[axis]]
name = "contact.clearance"
values = {CLEARANCES}
"""
#: the parameter sets the closed-form task has computed in this process, in order
CALLS: list[tuple[float, float]] = []


@dataclass(frozen=True)
class ClosedFormTask:
    """A task of no dynamics: the product of friction and clearance, and the friction's powers."""

    kind: ClassVar[str] = "closed-form"
    powers: tuple[int, ...] = ()

    @classmethod
    def check_spec(cls, spec) -> None:
        if "speed" in spec.model_fields_set:
            raise ValueError("a closed-form study has no [speed] axis")

    @classmethod
    def for_study(cls, study) -> ClosedFormTask:
        return cls(POWERS)

    def variables(self) -> dict[str, StoredVariable]:
        return {
            "product": StoredVariable(attrs={"long_name": "friction x clearance"}),
            "powers": StoredVariable(("power",), (len(self.powers),)),
        }

    def coords(self) -> dict[str, tuple]:
        return {"power": ("power", list(self.powers))}

    def check_size(self, source: str, n_tasks: int) -> None:
        if n_tasks > 100:
            raise ConfigError(f"{source}: at most 100 closed-form tasks")

    def run(self, cfg) -> dict[str, np.ndarray]:
        friction, clearance = cfg.contact.friction, cfg.contact.clearance
        CALLS.append((friction, clearance))
        return {
            "product": np.asarray(friction * clearance),
            "powers": np.array([friction**p for p in self.powers]),
        }

    def verify(self, read, count: int) -> np.ndarray:
        ok = np.ones(count, dtype=bool)
        for name in ("product", "powers"):
            values, readable = read(name)
            ok &= readable & np.isfinite(values.reshape(count, -1)).all(axis=1)
        return ok


@pytest.fixture
def closed_form(monkeypatch, tmp_path):
    """The closed-form kind registered for one test (the registry restored after it); its study file."""
    monkeypatch.setattr(task_registry, "_KINDS", dict(task_registry._KINDS))
    register_task(ClosedFormTask)
    CALLS.clear()
    path = tmp_path / "closed.toml"
    path.write_text(CLOSED_FORM_STUDY)
    return path


def expected_product() -> np.ndarray:
    return np.array([[f * c for c in CLEARANCES] for f in FRICTIONS])


def read(store: Path) -> xr.Dataset:
    return xr.open_zarr(store, zarr_format=2).load()


def test_a_registered_task_kind_runs_through_the_runner_and_store_and_resumes(closed_form, tmp_path) -> None:
    from rubdyn.analysis.study import load_study, run_study

    assert "closed-form" in task_kinds()
    study = load_study(closed_form)
    store = tmp_path / "closed.zarr"
    first = run_study(study, store, scheduler="serial", stop_after=2)
    assert first["interrupted"] and first["run"] == 2
    assert int((read(store).task_status.values == 1).sum()) == 2
    second = run_study(study, store, scheduler="serial")
    assert second["skipped"] == 2 and second["run"] == 4 and second["failed"] == 0
    assert len(CALLS) == 6 and len(set(CALLS)) == 6  # no parameter set computed twice
    ds = read(store)
    assert ds.attrs["task"] == "closed-form"
    assert ds.product.dims == ("contact_friction", "contact_clearance")
    assert ds.powers.dims == ("contact_friction", "contact_clearance", "power")
    np.testing.assert_array_equal(ds.product.values, expected_product())
    np.testing.assert_array_equal(ds.powers.values[:, 1, :], [[f, f**2, f**3] for f in FRICTIONS])
    assert (ds.task_status.values == 1).all()
    # a done task whose data chunk is lost is computed again on resume, and only that one
    (store / "powers" / "1.0.0").unlink()
    CALLS.clear()
    third = run_study(study, store, scheduler="serial")
    assert third["repaired"] == 1 and third["run"] == 1 and third["skipped"] == 5
    assert CALLS == [(FRICTIONS[1], CLEARANCES[0])]
    np.testing.assert_array_equal(read(store).powers.values[1, 0], [0.1, 0.1**2, 0.1**3])


def test_a_registered_task_kind_runs_on_a_dask_cluster(closed_form, tmp_path) -> None:
    from distributed import LocalCluster

    from rubdyn.analysis.study import load_study, run_study

    study = load_study(closed_form)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        summary = run_study(study, tmp_path / "dask.zarr", scheduler=cluster.scheduler_address, tasks_per_block=4)
    assert summary["run"] == 6 and summary["failed"] == 0
    np.testing.assert_array_equal(read(tmp_path / "dask.zarr").product.values, expected_product())


def test_a_task_that_raises_is_recorded_failed(closed_form, tmp_path, monkeypatch) -> None:
    from rubdyn.analysis.study import load_study, run_study

    def broken(self, cfg):
        raise ArithmeticError("no closed form here")

    monkeypatch.setattr(ClosedFormTask, "run", broken)
    summary = run_study(load_study(closed_form), tmp_path / "failed.zarr", scheduler="serial")
    assert summary["failed"] == 6
    ds = read(tmp_path / "failed.zarr")
    assert (ds.task_status.values == 2).all()
    assert str(ds.task_message.values[0, 0]) == "ArithmeticError: no closed form here"
    assert np.isnan(ds.product.values).all()  # a failed task writes no data


def test_the_task_kinds_own_checks_and_an_unknown_kind(closed_form, tmp_path) -> None:
    from rubdyn.analysis.study import load_study

    speed = tmp_path / "speed.toml"
    speed.write_text(CLOSED_FORM_STUDY + "[speed]\nstart = 1.0\nstop = 1.0\n")
    with pytest.raises(ConfigError, match="a closed-form study has no \\[speed\\] axis"):
        load_study(speed)
    unknown = tmp_path / "unknown.toml"
    unknown.write_text(CLOSED_FORM_STUDY.replace('"closed-form"', '"assessment"'))
    with pytest.raises(ConfigError, match="task = 'assessment': Input should be 'sweep' or 'event' or 'closed-form'"):
        load_study(unknown)


def test_a_class_without_the_protocol_is_not_registered() -> None:
    class NotATask:
        kind = "nothing"

    with pytest.raises(TypeError, match="NotATask is not a study task: it has no check_spec"):
        register_task(NotATask)
    assert "nothing" not in task_kinds()


def layout(ds: xr.Dataset) -> dict[str, tuple]:
    return {name: (var.dims, str(var.dtype), var.encoding.get("chunks")) for name, var in ds.data_vars.items()}


def test_the_sweep_store_keeps_its_layout(tmp_path) -> None:
    """The variables, dims, dtypes and chunks of a sweep study's store, as they were before the task protocol."""
    from rubdyn.analysis.study import _open_or_create, load_study

    path = tmp_path / "sweep.toml"
    path.write_text(
        '[config]\nformulation = "rotor-stator"\n[speed]\nstart = 0.8\nstop = 1.2\nstep = 0.2\n'
        '[[axis]]\nname = "contact.friction"\nvalues = [0.1, 0.2]\n'
    )
    study = load_study(path)
    _open_or_create(study, tmp_path / "sweep.zarr", overwrite=False)
    ds = xr.open_zarr(tmp_path / "sweep.zarr", zarr_format=2)
    point = ("contact_friction", "direction", "speed")
    floats = (
        "rotor_max rotor_rms stator_max wing_max rotor_rel_max stator_rel_max contact_fraction normal_force_max "
        "whirl_speed forward_fraction steady_residual lyapunov lyapunov_spread"
    ).split()
    want = {name: (point, "float64", (1, 2, 3)) for name in floats}
    want["regime"] = (point, "int8", (1, 2, 3))
    want["period_multiple"] = (point, "int16", (1, 2, 3))
    want["task_status"] = (("contact_friction",), "int8", (1,))
    want["task_message"] = (("contact_friction",), "<U200", (1,))
    want["task_compute_s"] = (("contact_friction",), "float64", (1,))
    assert layout(ds) == want
    assert list(ds.direction.values) == ["up", "down"]
    np.testing.assert_array_equal(ds.speed.values, [0.8, 1.0, 1.2])
    assert (ds.regime.values == REGIMES.index("not-run")).all() and ds.attrs["task"] == "sweep"


def test_the_event_store_keeps_its_layout(tmp_path) -> None:
    """The variables, dims, dtypes and chunks of an event study's store, as they were before the task protocol."""
    from rubdyn.analysis.study import _open_or_create, load_study

    path = tmp_path / "event.toml"
    path.write_text(
        f'base = "{(EXAMPLES / "windmilling_event.toml").as_posix()}"\ntask = "event"\n'
        '[[axis]]\nname = "event.torque_scale"\nvalues = [0.5, 1.0, 1.5]\n'
    )
    study = load_study(path)
    _open_or_create(study, tmp_path / "event.zarr", overwrite=False)
    ds = xr.open_zarr(tmp_path / "event.zarr", zarr_format=2)
    task = ("event_torque_scale",)
    floats = (
        "final_speed settled_speed balance_speed captured_near rub_energy time_no_contact time_partial_rub "
        "time_full_annular_rub normal_force_max"
    ).split()
    n_supports = ds.sizes["support"]
    want = {name: (task, "float64", (1,)) for name in floats}
    want["peak_load"] = ((*task, "support"), "float64", (1, n_supports))
    want["diversion_damage"] = ((*task, "support"), "float64", (1, n_supports))
    want["settled"] = (task, "int8", (1,))
    want["task_status"] = (task, "int8", (1,))
    want["task_message"] = (task, "<U200", (1,))
    want["task_compute_s"] = (task, "float64", (1,))
    assert layout(ds) == want
    assert n_supports >= 1 and ds.attrs["task"] == "event"
    assert np.isnan(ds.peak_load.values).all() and (ds.settled.values == 0).all()
