"""Contact laws, one module each, behind one interface (docs/theory.md §4).

A station's row (`rubdyn.model.laws.station`) names its law by the id in
``P_LAW``; `rubdyn.model.contact` is the one place that dispatches on it.
Each law module supplies:

- ``NAME`` (its ``law`` key in a config), ``LAW_ID``, ``N_PARAMS`` (the length
  of its block from ``LAW_AT``, at most ``N_LAW``) and ``fill(station, par)``,
  which writes a `rubdyn.model.assembly.Station`'s parameters into its block;
- compiled kernels (allocation-free, `rubdyn.model.jit`): ``force`` (``f_c``),
  ``torque`` (its torque on the shaft), ``normal_force``, ``jacobian`` (exact,
  and the derivative with respect to the speed), ``in_contact``, ``switch`` and
  ``switch_slope`` (the switching function and its time derivative), ``aft``
  (the piecewise force, Jacobian and speed derivative at the samples of
  harmonic balance), and the predicates ``velocity_dependent``,
  ``no_pull_damped`` (contact also ends where the normal force falls to zero)
  and ``bounded_contact_stiffness``;
- plain functions ``static_normal_force``, ``friction``, ``radius`` and ``damped``.

Adding a law is its module, its line in `LAWS`, its line in each dispatch
chain of `rubdyn.model.contact` and its config entry (`rubdyn.config.schema.ContactStation`).
"""

from rubdyn.model.laws import deadband, rub
from rubdyn.model.laws.station import N_LAW, P_LAW

#: law name (the ``law`` key of a config's contact station) -> its module
LAWS = {rub.NAME: rub, deadband.NAME: deadband}

for _law in LAWS.values():
    if _law.N_PARAMS > N_LAW:
        raise ImportError(f"contact law {_law.NAME!r} has {_law.N_PARAMS} parameters, more than N_LAW = {N_LAW}")


def law_of(par):
    """The module of the law of a station's row."""
    for law in LAWS.values():
        if par[P_LAW] == law.LAW_ID:
            return law
    raise ValueError(f"unknown contact law id {par[P_LAW]!r}")
