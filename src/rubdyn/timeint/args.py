"""The compiled solvers' named records built from a config: `Method`, `Control`, `Steady`.

Time responses, sweeps, ramps and studies build their arguments here, so
that none of them imports another's driver.
"""

from __future__ import annotations

from rubdyn.config.schema import Config
from rubdyn.model.system import System
from rubdyn.timeint.integrate import Control, Method
from rubdyn.timeint.steady import Steady
from rubdyn.timeint.tableaux import get_tableau


def method_args(method: str) -> Method:
    """The compiled integrator's `Method` record of the tableau ``method`` (`rubdyn.timeint.integrate.advance`)."""
    tab = get_tableau(method)
    return Method(
        a=tab.a,
        c=tab.c,
        e5=tab.e5,
        e3=tab.e3,
        use_e3=tab.use_e3,
        p=tab.p,
        n_stages=tab.n_stages,
        err_exponent=tab.err_exponent,
        pi_alpha=tab.pi_alpha,
        pi_beta=tab.pi_beta,
    )


def control_args(cfg: Config) -> Control:
    """The compiled integrator's `Control` record (tolerances, runaway amplitude, step limit)."""
    s = cfg.solver
    return Control(rtol=s.rtol, atol=s.atol, runaway_amplitude=s.runaway_amplitude, max_steps=s.max_steps)


def steady_args(cfg: Config, system: System, warm: bool = False) -> Steady:
    """The compiled driver's `Steady` record (`rubdyn.timeint.steady.run_point`); ``warm``: a sweep's warm start."""
    s = cfg.solver
    return Steady(
        n_transient=s.warm_transient_periods if warm else s.transient_periods,
        n_transient_max=s.max_transient_periods,
        steady_tol=s.steady_tol,
        n_record=s.record_periods,
        samples=s.samples_per_period,
        proj=system.steady_projection,
    )
