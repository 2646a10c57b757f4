"""The kernels' compile options: numba's private ``_nrt=False`` where numba accepts it, numba's defaults where not.

The fallback is run in a fresh process (the options are fixed when the
kernels are decorated, at import) with `rubdyn.model.jit.DEFAULTS_ENV` set
and an empty numba cache (numba's cache index does not hold the compile
options, so a cached kernel would hide which options compiled it), and its
results are compared with this process's, compiled the normal way.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numba
import numpy as np
import pytest

from conftest import PROCESS_TIMEOUT_S, ProcessRunner
from rubdyn.model import jit

#: the documented environment variable that compiles the kernels with numba's defaults (docs/cli.md)
DEFAULTS_ENV = "RUBDYN_NUMBA_DEFAULTS"
#: a right-hand side evaluated at a few states in and out of contact, printed as exact float reprs
RHS_SCRIPT = """
import json, warnings
import numpy as np
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import rubdyn.model.system as system
from rubdyn.config.schema import load_config
sys_ = system.build(load_config(None, formulation="coupled"))
rng = np.random.default_rng(7)
values = []
for scale in (0.1, 3.0):
    q = scale * rng.standard_normal(sys_.n_state)
    out = np.zeros(sys_.n_state)
    system.rhs(0.3, q, np.int64(0), 1.2, *sys_.arrays, out)
    values.append([float(x) for x in out])
print(json.dumps({
    "values": values,
    "options": system.rhs.targetoptions,
    "warnings": [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)],
}, default=str))
"""

#: a short steady run of the coupled formulation, its recorded window printed as exact float reprs
SIMULATE_SCRIPT = """
import json
import rubdyn
from rubdyn.config.schema import load_config
cfg = load_config(None, formulation="coupled", solver=dict(transient_periods=20, max_transient_periods=40,
                  record_periods=2, samples_per_period=16))
ds = rubdyn.simulate(cfg, 1.2)
print(json.dumps({name: ds[name].values.ravel().tolist() for name in ds.state.values.tolist()}))
"""


def _rhs_values() -> list[list[float]]:
    """`RHS_SCRIPT`'s values in this process (compiled with the options of the installed numba)."""
    from rubdyn.config.schema import load_config
    from rubdyn.model import system

    sys_ = system.build(load_config(None, formulation="coupled"))
    rng = np.random.default_rng(7)
    values = []
    for scale in (0.1, 3.0):
        q = scale * rng.standard_normal(sys_.n_state)
        out = np.zeros(sys_.n_state)
        system.rhs(0.3, q, np.int64(0), 1.2, *sys_.arrays, out)
        values.append([float(x) for x in out])
    return values


def _run_with_defaults(script: str, tmp_path) -> dict:
    """``script`` in a fresh interpreter with `DEFAULTS_ENV` set and an empty numba cache; its JSON output."""
    env = ProcessRunner().env({DEFAULTS_ENV: "1", "NUMBA_CACHE_DIR": str(tmp_path / "numba_cache")})
    run = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=PROCESS_TIMEOUT_S
    )
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout.strip().splitlines()[-1])


def test_the_installed_numba_accepts_the_option_and_the_kernels_use_it():
    """numba 0.59 to the pinned upper bound know ``_nrt``: the kernels compile without reference counting."""
    from rubdyn.model import contact, system

    assert jit.nrt_option_accepted()
    assert jit.KERNEL == {"cache": True, "_nrt": False}
    assert system.rhs.targetoptions["_nrt"] is False
    assert contact.gap.targetoptions["_nrt"] is False


def test_a_refused_option_gives_numba_defaults_and_one_warning_naming_numba(monkeypatch):
    """numba's CPU target refusing ``_nrt`` (as a release without it does, with a KeyError) makes the probe say no."""
    from numba.core.cpu import CPUTargetOptions

    def refuse(flags, options):
        raise KeyError(f"Unrecognized options: {set(options)}")

    assert jit.DEFAULTS_ENV == DEFAULTS_ENV
    monkeypatch.delenv(DEFAULTS_ENV, raising=False)
    monkeypatch.setattr(CPUTargetOptions, "parse_as_flags", staticmethod(refuse))
    assert not jit.nrt_option_accepted()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        options = jit._kernel()
    assert options == {"cache": True}
    assert len(caught) == 1 and caught[0].category is RuntimeWarning
    assert f"numba {numba.__version__}" in str(caught[0].message)
    assert "_nrt=False" in str(caught[0].message)


@pytest.mark.parametrize("value", ["", "0"])
def test_an_unset_or_zero_environment_variable_keeps_the_option(monkeypatch, value):
    monkeypatch.setenv(DEFAULTS_ENV, value)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert jit._kernel() == {"cache": True, "_nrt": False}


def test_kernels_compiled_with_numba_defaults_give_the_same_right_hand_side(tmp_path):
    """The coupled model's right-hand side (with the contact law it calls) in a fresh process on numba's defaults."""
    fallback = _run_with_defaults(RHS_SCRIPT, tmp_path)
    assert "_nrt" not in fallback["options"]
    assert len(fallback["warnings"]) == 1
    assert f"numba {numba.__version__}" in fallback["warnings"][0]
    assert fallback["values"] == _rhs_values()  # exact: the JSON floats round-trip


@pytest.mark.slow  # compiles the integrator from an empty cache (a minute or more)
def test_a_steady_run_on_numba_defaults_is_bit_identical(tmp_path):
    import rubdyn
    from rubdyn.config.schema import load_config

    fallback = _run_with_defaults(SIMULATE_SCRIPT, tmp_path)
    cfg = load_config(
        None,
        formulation="coupled",
        solver=dict(transient_periods=20, max_transient_periods=40, record_periods=2, samples_per_period=16),
    )
    ds = rubdyn.simulate(cfg, 1.2)
    assert list(fallback) == [str(name) for name in ds.state.values]
    for name, values in fallback.items():
        assert values == ds[name].values.ravel().tolist(), name
