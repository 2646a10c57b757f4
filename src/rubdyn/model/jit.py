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
"""

KERNEL = {"cache": True, "_nrt": False}
KERNEL_INLINE = {**KERNEL, "inline": "always"}
#: a thin function that allocates and calls the integrator (`rubdyn.timeint.integrate.advance`): its body is
#: inlined into each compiled caller. numba compiles every compiled function it calls into a machine-code
#: library of its own and links that into each caller's, which it compiles again: a wrapper as its own
#: function cost one more compilation of the whole integrator (about 2 s). From Python it compiles as any.
WRAPPER = {"cache": True, "inline": "always"}
