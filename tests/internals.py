"""The internal names the tests and benchmarks use, imported in one place.

The package's public API is `rubdyn` and its documented modules; the tests also reach into the compiled
core (the integrator, the contact kernels, the assembler). They import those names from here, so that a
change of the package's internal layout is one edit of this file, not of every test.
"""

# ruff: noqa: F401
from rubdyn.hb.continuation import DEFAULT_DS_MIN, continuation
from rubdyn.hb.problem import DEFAULT_HARMONICS, harmonic_balance, make_problem, time_series
from rubdyn.model.assembly import (
    Assembly,
    Station,
    assemble,
    assemble_at,
    assemble_table,
    node_histories,
    preset,
    static_gaps,
)
from rubdyn.model.contact import contact_mask_cs, switch_slope
from rubdyn.model.elements import Element, LinearSupport, Relative, Selection, SupportLoad, register, unregister
from rubdyn.model.laws import station
from rubdyn.model.modal import modes
from rubdyn.model.parameters import P_OPTIONS
from rubdyn.model.ross import from_rotor, import_ross, reduced_block, reduction_of
from rubdyn.model.system import _steady_projection, _unbalance_load, build, from_assembly, linear_matrices, system_for
from rubdyn.timeint.args import control_args, method_args, steady_args
from rubdyn.timeint.integrate import N_INFO, OK, S_EVENTS, S_RHS, Control, _dense, advance
from rubdyn.timeint.lyapunov import DEFAULT_PERIODS, exponent, window_periods
from rubdyn.timeint.status import STATUS, Status, status_message
from rubdyn.timeint.steady import (
    N_RESULT,
    R_RESIDUAL,
    R_STATUS,
    STROBE_WINDOW,
    Steady,
    new_stats,
    run_batch,
    run_point,
    strobe_residual,
)
from rubdyn.timeint.tableaux import TABLEAUX, get_tableau
