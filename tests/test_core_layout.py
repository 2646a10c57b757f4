"""The compiled core's records, status codes and messages, the contact-law predicates and the switching gradient.

Oracles: the integer codes the compiled integrator returns (read from a run
that hits each limit), the config's own words for "the paper's law", central
differences of the gap of eq. 1 written here from its definition, and the
source of `rubdyn.hb.stability` (its imports).
"""

from __future__ import annotations

import ast
import inspect
import math

import numpy as np
import pytest

import rubdyn
from internals import P_OPTIONS, STATUS, Status, status_message
from rubdyn import model
from rubdyn.hb import stability


def test_status_codes_are_the_integers_the_runs_store():
    """`Status` keeps the codes of the result vectors: 0 ok, 1 runaway, 2 step collapse, 3 step limit, 4 non-finite,
    5 an event's shaft speed beyond its validity range."""
    assert [int(s) for s in Status] == [0, 1, 2, 3, 4, 5]
    assert STATUS == {
        0: "ok",
        1: "runaway",
        2: "step-size collapse",
        3: "step limit reached",
        4: "non-finite state",
        5: "speed out of range",
    }


def test_a_step_limit_is_reported_by_its_label_in_every_context():
    """A run stopped by ``solver.max_steps`` says so: the compiled code 3 is `Status.MAX_STEPS` and its label."""
    cfg = rubdyn.Config(formulation="rotor-stator", solver=dict(max_steps=100))
    ds = rubdyn.simulate(cfg, 1.5)
    assert ds.attrs["status"] == "step limit reached"
    t = ds.attrs["status_time"]
    assert ds.attrs["message"] == f"integration failed at speed 1.5: step limit reached at t = {t:.6g}"
    assert status_message(3, t, "sweep") == f"step limit reached at t = {t:.6g}"
    assert status_message(3, t, "ramp") == f"integration failed: step limit reached at t = {t:.6g}; record ends there"


def test_messages_of_a_runaway_and_of_success():
    """The runaway texts users read (a point, a sweep point, a ramp) and the messages of a run that ended well."""
    assert status_message(Status.RUNAWAY, 12.5, "sweep") == "runaway at t = 12.5"
    assert status_message(Status.RUNAWAY, 12.5, "sweep", cause="dry whip") == "runaway (dry whip) at t = 12.5"
    assert (
        status_message(Status.RUNAWAY, 12.5, "ramp", speed=1.25)
        == "runaway at t = 12.5, Omega = 1.25; record ends there"
    )
    assert status_message(Status.RUNAWAY, 12.5, "point", runaway_amplitude=1000.0, t_below=3.0, cause="dry whip") == (
        "runaway (dry whip): amplitude passed 1000 at t = 12.5; last below 10 at t = 3"
    )
    assert status_message(Status.OK, 1.0, "point") == "ok"
    assert status_message(Status.OK, 1.0, "ramp") == "ok"
    assert status_message(Status.OK, 1.0, "sweep") == ""
    with pytest.raises(ValueError, match="context"):
        status_message(Status.RUNAWAY, 1.0, "study")


CONTACTS = [
    (dict(), True),
    (dict(damping=0.5, damping_law="paper"), True),
    (dict(damping=0.0, damping_law="no-pull"), True),
    (dict(damping=0.5), False),
    (dict(exponent=1.5), False),
    (dict(friction_law="sliding", radius=0.5, slip_regularisation=0.3), False),
]


@pytest.mark.parametrize(("contact", "paper"), CONTACTS)
def test_the_paper_law_predicate_reads_the_config(contact, paper):
    """``paper_law`` is true exactly for eq. 2-3 as printed (linear spring, damping of d(delta)/dt, friction mu),
    and the hot path's flag in ``par`` is set from it."""
    sys = model.build(rubdyn.Config(contact=contact))
    assert bool(model.paper_law(sys.stations[0])) is paper
    assert sys.stations[0][P_OPTIONS] == (0.0 if paper else 1.0)


@pytest.mark.parametrize(("contact", "paper"), CONTACTS)
def test_the_hot_path_is_the_law_of_the_options_path(contact, paper):
    """With the hot path's flag cleared, the paper's law gives the very same bits through the options path."""
    cfg = rubdyn.Config(formulation="coupled", contact=contact, rotor=dict(offset=(0.1, 0.05)))
    sys = model.build(cfg)
    slow = sys.stations[0].copy()
    slow[P_OPTIONS] = 1.0
    rng = np.random.default_rng(3)
    n = sys.n_dof
    for k in range(50):
        q = rng.normal(size=2 * n) * 2.0
        q[0] += 3.0
        c, s = math.cos(0.3 * k), math.sin(0.3 * k)
        assert model.contact_force_cs(q, n, c, s, 1.4, sys.stations[0]) == model.contact_force_cs(q, n, c, s, 1.4, slow)


def _geometric_switch(y, phi, cfg):
    """``|d|^2 - h^2`` with ``d = r_r + eps_r e^{i phi} - r_s - eps_s`` (eq. 1), from the config alone."""
    er = complex(*cfg.rotor.offset)
    es = complex(*cfg.stator.offset)
    d = y[0] + 1j * y[1] + er * np.exp(1j * phi) - y[2] - 1j * y[3] - es
    return abs(d) ** 2 - cfg.contact.clearance**2


def test_switch_gradient_matches_central_differences():
    """``dg/dy`` and the explicit ``dg/dt`` of the turning offset equal central differences of eq. 1's ``|d|^2 - h^2``."""
    cfg = rubdyn.Config(formulation="coupled", rotor=dict(offset=(0.2, -0.1)), stator=dict(offset=(0.05, 0.02)))
    sys = model.build(cfg)
    n, omega, phi = sys.n_dof, 1.3, 0.7
    y = np.random.default_rng(5).normal(size=2 * n)
    grad = np.full(2 * n, np.nan)
    rate = model.switch_gradient_cs(y, n, math.cos(phi), math.sin(phi), omega, sys.stations[0], grad)
    eps = 1e-6
    want = np.zeros(2 * n)
    for i in range(2 * n):
        e = np.zeros(2 * n)
        e[i] = eps
        want[i] = (_geometric_switch(y + e, phi, cfg) - _geometric_switch(y - e, phi, cfg)) / (2 * eps)
    np.testing.assert_allclose(grad, want, rtol=1e-7, atol=1e-8)
    dphi = eps
    want_rate = omega * (_geometric_switch(y, phi + dphi, cfg) - _geometric_switch(y, phi - dphi, cfg)) / (2 * dphi)
    assert rate == pytest.approx(want_rate, rel=1e-7, abs=1e-9)


def test_stability_does_not_import_the_hb_problem():
    """The dependency goes one way: `rubdyn.hb.problem` uses `rubdyn.hb.stability`, never the reverse."""
    tree = ast.parse(inspect.getsource(stability))
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            imported.add(node.module or "")
            imported.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            imported.update(a.name for a in node.names)
    assert not {name for name in imported if name.startswith("rubdyn.hb")}, imported
