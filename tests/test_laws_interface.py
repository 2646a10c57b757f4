"""The contact laws behind one interface (`rubdyn.model.laws`) and the blocks of a station's row.

Oracles: the interface as `rubdyn.model.laws` documents it (the names each law
module supplies), the layout rules of `rubdyn.model.parameters` (geometry,
then the law's block, then the speed profile), and the source of the package
(which modules index the parameter vector).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import rubdyn
from internals import station
from rubdyn import model
from rubdyn.model import laws, parameters

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SRC = Path(rubdyn.__file__).resolve().parent
KERNELS = (
    "force",
    "torque",
    "heat",
    "normal_force",
    "jacobian",
    "in_contact",
    "switch",
    "switch_slope",
    "aft",
    "velocity_dependent",
    "no_pull_damped",
    "bounded_contact_stiffness",
)
PLAIN = ("fill", "static_normal_force", "friction", "radius", "damped")
#: a subscript that names a place of the parameter vector (``par[P_H]``, ``rows[:, P_ERX]``)
INDEX_READ = re.compile(r"\[[^\]]*\bP_[A-Z_]+[^\]]*\]")


def test_the_registered_laws():
    """The built-in rub is law 0 (a row of zeros is the rub), the deadband law 1; names are the config's keys."""
    assert {name: law.LAW_ID for name, law in laws.LAWS.items()} == {"rub": 0.0, "deadband": 1.0}
    assert laws.LAWS["rub"] is laws.rub and laws.LAWS["deadband"] is laws.deadband


@pytest.mark.parametrize("name", sorted(laws.LAWS))
def test_each_law_supplies_the_interface(name):
    """Every law module has the compiled kernels and plain functions the dispatch calls, and a block that fits."""
    law = laws.LAWS[name]
    assert law.NAME == name
    for kernel in KERNELS:
        assert hasattr(getattr(law, kernel), "py_func"), kernel  # compiled
    for function in PLAIN:
        assert callable(getattr(law, function)), function
    assert 1 <= law.N_PARAMS <= station.N_LAW


def test_the_row_is_geometry_then_law_then_profile():
    """The geometry's places come first, the rub's block from ``LAW_AT``, the speed profile after ``N_LAW`` places."""
    geometry = [station.P_LAW, station.P_RX, station.P_RY, station.P_SX, station.P_SY, station.P_H]
    geometry += [station.P_ERX, station.P_ERY, station.P_ESX, station.P_ESY]
    assert sorted(geometry) == list(range(station.LAW_AT))
    rub = [laws.rub.P_KC, laws.rub.P_CC, laws.rub.P_MU, laws.rub.P_EXP, laws.rub.P_NOPULL, laws.rub.P_SLIDING]
    rub += [laws.rub.P_RADIUS, laws.rub.P_VREG, laws.rub.P_OPTIONS]
    assert sorted(rub) == list(range(station.LAW_AT, station.LAW_AT + laws.rub.N_PARAMS))
    assert [laws.deadband.P_K, laws.deadband.P_C] == [station.LAW_AT, station.LAW_AT + 1]
    assert parameters.P_PROFILE == station.LAW_AT + station.N_LAW
    # the old import path keeps the rub's names
    assert (parameters.P_KC, parameters.P_OPTIONS, model.P_H) == (laws.rub.P_KC, laws.rub.P_OPTIONS, station.P_H)


def test_rows_carry_their_law_id():
    """`rubdyn.model.system.build` writes each station's law id; the law of a row is read back from it."""
    rub_row = model.build(rubdyn.Config()).stations[0]
    deadband_row = model.build(rubdyn.load_config(EXAMPLES / "deadband.toml")).stations[0]
    assert rub_row[station.P_LAW] == 0.0 and deadband_row[station.P_LAW] == 1.0
    assert model.law_of(rub_row) is laws.rub and model.law_of(deadband_row) is laws.deadband
    assert deadband_row[laws.deadband.P_K] == 3.0 and deadband_row[laws.deadband.P_C] == 0.3
    assert np.all(deadband_row[station.LAW_AT + laws.deadband.N_PARAMS : parameters.P_PROFILE] == 0.0)


def test_only_the_model_indexes_the_parameter_vector():
    """Outside `rubdyn.model` no module subscripts a row with a ``P_*`` place: it calls model functions."""
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        if path.relative_to(SRC).parts[0] == "model":
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if INDEX_READ.search(line):
                offenders.append(f"{path.relative_to(SRC)}:{number}: {line.strip()}")
    assert offenders == []
