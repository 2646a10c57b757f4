"""Compile options of the compiled kernels: the contact law, the right-hand side and the integrator's helpers.

`KERNEL` compiles without numba's reference counting of arrays (``_nrt=False``).
With it, every compiled function that takes arrays increments and decrements
the count of each array argument on each call (atomic operations), and
numba's pass that removes such pairs gives up in a function that calls
another compiled function, as `rubdyn.model.system.rhs` calls the contact law.
That traffic cost more than the arithmetic: the right-hand side of the
coupled model took about twice as long with it (benchmarks/bench_simulate.py
prints the costs). A kernel therefore neither allocates nor returns an array
(views are fine); a function that allocates (`rubdyn.timeint.integrate.advance`)
keeps numba's default and calls kernels. The results are the same either way.

``_nrt`` is a private option of numba's: a release may drop it. At import
the installed numba is asked once whether it knows the option
(`nrt_option_accepted`); if not, or if the environment variable
`DEFAULTS_ENV` is set (to anything but ``0``), the kernels compile with
numba's defaults, with the same results and a little slower, and one
RuntimeWarning names numba's version.
"""

from __future__ import annotations

import os
import warnings

import numba

#: numba's private option that turns off the reference counting of arrays
NRT_OPTION = "_nrt"
#: set (to anything but "0") to compile the kernels with numba's defaults, as if numba refused `NRT_OPTION`
DEFAULTS_ENV = "RUBDYN_NUMBA_DEFAULTS"


def nrt_option_accepted() -> bool:
    """Whether the installed numba takes ``_nrt=False``: its CPU target parses the option as it does when compiling.

    numba raises a KeyError naming the unrecognised option; any failure
    (the target's classes moved, say) counts as a refusal.
    """
    try:
        from numba.core.compiler import Flags
        from numba.core.cpu import CPUTargetOptions

        CPUTargetOptions.parse_as_flags(Flags(), {NRT_OPTION: False})
    except Exception:
        return False
    return True


def kernel_options(accepted: bool) -> dict[str, object]:
    """The options of a kernel: cached, and without reference counting when numba accepts the option."""
    return {"cache": True, NRT_OPTION: False} if accepted else {"cache": True}


def _kernel() -> dict[str, object]:
    """`kernel_options` for the installed numba (and `DEFAULTS_ENV`), with one warning when they fall back."""
    forced = os.environ.get(DEFAULTS_ENV, "0") not in ("", "0")
    if not forced and nrt_option_accepted():
        return kernel_options(True)
    reason = f"{DEFAULTS_ENV} is set" if forced else f"it does not accept the option {NRT_OPTION}=False"
    warnings.warn(
        f"numba {numba.__version__}: {reason}; rubdyn's kernels compile with numba's defaults "
        "(the same results, a little slower)",
        RuntimeWarning,
        stacklevel=2,
    )
    return kernel_options(False)


KERNEL = _kernel()
KERNEL_INLINE = {**KERNEL, "inline": "always"}
#: a thin function that allocates and calls the integrator (`rubdyn.timeint.integrate.advance`): its body is
#: inlined into each compiled caller. numba compiles every compiled function it calls into a machine-code
#: library of its own and links that into each caller's, which it compiles again: a wrapper as its own
#: function cost one more compilation of the whole integrator (about 2 s). From Python it compiles as any.
WRAPPER = {"cache": True, "inline": "always"}
