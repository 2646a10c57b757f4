"""Structural elements behind one contract (`rubdyn.model.elements`): a new kind is one class and one registration.

The kind defined here, a support with cross-coupled stiffness between the
casing and the ground, is registered for a small general config; its
matrices in the assembly and its load in `rubdyn.mount_loads` are checked
against values written out by hand. The built-in elements' declared local
matrices and DOF maps are checked against what they add to the assembly.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import rubdyn
from internals import Element, LinearSupport, Relative, Selection, SupportLoad, assemble, build, register, unregister
from rubdyn.config.schema import config_from_dict, load_config
from rubdyn.io import provenance
from rubdyn.model import elements

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: the new support's direct stiffness, cross-coupled stiffness and damping (normalised)
K_DIRECT, K_CROSS, C_DIRECT = 3.0, 0.7, 0.05
#: the casing's mass, the stiffness of its plain spring to the ground and the gravity of [loads]
CASING_MASS, CASING_SPRING, GRAVITY = 2.0, 0.5, 0.01
NEW_SUPPORT = "casing_seal"

CONFIG = f"""
formulation = "general"
[node.disk]
part = "rotor"
mass = 1.0
[node.casing]
part = "static"
mass = {CASING_MASS}
[spring.bearing]
nodes = ["disk"]
stiffness = [1.0, 1.0]
damping = [0.02, 0.02]
[spring.casing_spring]
nodes = ["casing"]
stiffness = [{CASING_SPRING}, {CASING_SPRING}]
[contact.tip]
rotor = "disk"
static = "casing"
clearance = 5.0
stiffness_ratio = 20.0
[unbalance.u]
node = "disk"
amount = 0.1
phase = 0.0
[loads]
gravity = {GRAVITY}
"""


@dataclass(frozen=True)
class CrossCoupledSupport(LinearSupport):
    """A support whose stiffness couples its axes (``k`` direct, ``+-kc`` across), with damping ``c`` per axis."""

    name: str
    ends: tuple[str, str]
    k: float
    kc: float
    c: float

    def coefficients(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        return np.array([[self.k, self.kc], [-self.kc, self.k]]), np.array([[self.c, 0.0], [0.0, self.c]])


def cross_coupled_supports(tables) -> tuple[CrossCoupledSupport, ...]:
    """The builder: the casing of a config on a cross-coupled support to the ground."""
    if "casing" not in (tables.cfg.node or {}):
        return ()
    return (CrossCoupledSupport(NEW_SUPPORT, ("casing", "ground"), K_DIRECT, K_CROSS, C_DIRECT),)


@pytest.fixture
def cross_coupled():
    """`cross_coupled_supports` registered for the test; the config of `CONFIG`."""
    register("cross_coupled", cross_coupled_supports)
    try:
        yield config_from_dict(tomllib.loads(CONFIG), "cross-coupled")
    finally:
        unregister("cross_coupled")


def test_a_new_kind_adds_its_matrices_to_the_assembly(cross_coupled):
    asm = assemble(cross_coupled)
    assert asm.dof_names == ("disk_x", "disk_y", "casing_x", "casing_y")
    assert [e.name for e in asm.supports] == ["bearing", "casing_spring", NEW_SUPPORT]
    K = np.array(
        [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, CASING_SPRING + K_DIRECT, K_CROSS],
            [0.0, 0.0, -K_CROSS, CASING_SPRING + K_DIRECT],
        ]
    )
    C = np.diag([0.02, 0.02, C_DIRECT, C_DIRECT])
    np.testing.assert_allclose(asm.K, K, rtol=1e-15, atol=0)
    np.testing.assert_allclose(asm.C, C, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(asm.M, np.diag([1.0, 1.0, CASING_MASS, CASING_MASS]))


def test_a_new_kind_is_assembled_after_the_built_in_kinds_and_leaves_them_unchanged(cross_coupled):
    with_it = assemble(cross_coupled)
    unregister("cross_coupled")
    try:
        without = assemble(cross_coupled)
    finally:
        register("cross_coupled", cross_coupled_supports)
    assert list(elements.ELEMENT_KINDS)[-1] == "cross_coupled"
    extra = with_it.K - without.K
    expected = np.zeros((4, 4))
    expected[2:, 2:] = [[K_DIRECT, K_CROSS], [-K_CROSS, K_DIRECT]]
    np.testing.assert_allclose(extra, expected, rtol=1e-15, atol=0)


def test_a_new_kind_passes_on_its_load_in_mount_loads(cross_coupled):
    """Its force on the ground: the static preload plus ``k t q + c t q'``, with ``t`` the casing's displacement."""
    names = list(build(cross_coupled).state_names)
    time = np.array([0.0, 0.5, 1.0])
    cx, cy = np.array([0.0, 0.2, -0.1]), np.array([0.0, 0.05, 0.3])
    cvx, cvy = np.array([0.0, -0.4, 0.1]), np.array([0.0, 0.6, 0.0])
    values = {name: np.zeros(time.size) for name in names}
    values.update(casing_x=cx, casing_y=cy, casing_vx=cvx, casing_vy=cvy)
    ds = xr.Dataset(
        {name: ("time", values[name]) for name in names},
        coords={"time": time, "state": names},
        attrs=provenance(cross_coupled),
    )
    loads = rubdyn.mount_loads(ds).sel(support=NEW_SUPPORT)
    assert (str(loads.first_end.values), str(loads.second_end.values)) == ("casing", "ground")
    # the casing's static deflection under its weight, on its spring and the new support together
    weight = -CASING_MASS * GRAVITY
    k = CASING_SPRING + K_DIRECT
    det = k * k + K_CROSS * K_CROSS
    sx, sy = -K_CROSS * weight / det, k * weight / det
    px, py = K_DIRECT * sx + K_CROSS * sy, -K_CROSS * sx + K_DIRECT * sy
    np.testing.assert_allclose([float(loads.preload_x), float(loads.preload_y)], [px, py], rtol=1e-12, atol=1e-15)
    load_x = px + K_DIRECT * cx + K_CROSS * cy + C_DIRECT * cvx
    load_y = py - K_CROSS * cx + K_DIRECT * cy + C_DIRECT * cvy
    np.testing.assert_allclose(loads.load_x.values, load_x, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(loads.load_y.values, load_y, rtol=1e-12, atol=1e-15)
    # the casing's weight is shared by its spring and the new support
    at_rest = rubdyn.mount_loads(ds).sel(support=["casing_spring", NEW_SUPPORT])
    assert float(at_rest.preload_y.sum()) == pytest.approx(weight, rel=1e-12)
    assert float(at_rest.preload_x.sum()) == pytest.approx(0.0, abs=1e-15)


def test_a_kind_is_registered_once():
    with pytest.raises(ValueError, match="element kind 'spring' is already registered"):
        register("spring", cross_coupled_supports)


def test_an_element_that_is_no_support_passes_on_no_load():
    asm = assemble(load_config(EXAMPLES / "coupled.toml"))
    mode = next(e for e in asm.elements if not e.transmits)
    with pytest.raises(TypeError, match="is not a support"):
        mode.load(asm, np.zeros((1, 5)), np.zeros((1, 5)), np.zeros(5), np.zeros(1))


def _dense(T, n: int) -> np.ndarray:
    """A DOF map as the dense matrix ``T`` of ``u = T q``."""
    if isinstance(T, Relative):
        return T.T
    dense = np.zeros((T.index.size, n))
    dense[np.arange(T.index.size), T.index] = 1.0
    return dense


@pytest.mark.parametrize("example", ["coupled.toml", "two_stations.toml", "engine/engine.toml"])
def test_every_element_adds_what_its_matrices_and_dof_map_say(example):
    """``sum T^T X T`` over the elements' declared matrices and maps is the assembly; each support's load is
    `LinearSupport.load` of its declared ``2 x 2`` coefficients (a spring computes both axis by axis).

    The engine's ROSS rotor is tabulated over speed: its ``K`` and ``C`` are those of the first speed.
    """
    if example.startswith("engine"):
        pytest.importorskip("ross")
    asm = assemble(load_config(EXAMPLES / example))
    speed = 0.0 if asm.speeds is None else float(asm.speeds[0])
    n = len(asm.dof_names)
    M, C, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    first = 0
    for element in asm.elements:
        T = _dense(element.dof_map(asm, first), n)
        local = element.matrices(speed)
        for A, X in ((M, local.M), (C, local.C), (K, local.K)):
            if X is not None:
                A += T.T @ X @ T
        first += len(element.coordinates)
    for got, want in ((asm.M, M), (asm.C, C), (asm.K, K)):
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-14 * np.abs(want).max())
    rng = np.random.default_rng(3)
    q, v = rng.standard_normal((6, n)), rng.standard_normal((6, n))
    speeds = np.ones(6)
    for support in asm.supports:
        got = support.load(asm, q, v, asm.static_state, speeds)
        want = LinearSupport.load(support, asm, q, v, asm.static_state, speeds)
        assert isinstance(got, SupportLoad)
        np.testing.assert_allclose(got.preload, want.preload, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(got.load, want.load, rtol=1e-14, atol=1e-14)


def test_the_element_classes_keep_their_old_import_paths():
    from rubdyn.model import assembly

    assert assembly.SupportSpring is elements.SupportSpring
    assert assembly.BearingSupport is elements.BearingSupport
    assert issubclass(elements.SupportSpring, Element) and issubclass(elements.WingMode, Element)
    assert isinstance(elements.PointMass("n", 1.0).dof_map(None, 4), Selection)
