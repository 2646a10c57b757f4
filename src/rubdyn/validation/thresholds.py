"""The verdicts on the paper's statements, the values the paper states, and the thresholds that judge them.

The statements (`rubdyn.validation.statements`) compare the measured numbers
with these; the measures' own resolutions (a grid point's slack) stay with
them in `rubdyn.validation.measures`.
"""

from __future__ import annotations

# verdicts, one per statement and damping convention
REPRODUCED = "reproduced"
DIFFERS = "differs"
CONTRADICTED = "contradicted"
NOT_TESTABLE = "not testable in the paper's model"
INDISTINCT = "not distinguishable at this resolution"
VERDICTS = (REPRODUCED, DIFFERS, CONTRADICTED, NOT_TESTABLE, INDISTINCT)
PLURAL = {DIFFERS: "differ"}

# what the paper states
PAPER_WING_PEAK = 0.75  # Fig. 3: the wing/engine resonance
PAPER_WING_FREQUENCY = 1.370  # the printed wing natural frequency
PAPER_NO_WING_PEAK = 1.2  # the rotor/stator maximum without the wing
# how the statements are judged
PEAK_TOLERANCE = 0.05  # a peak is "near" the paper's speed within this (the paper reads it off a figure)
RUNAWAY_REACH = 2  # a runaway band within this many grid steps of a quoted peak makes the maximum unbounded
JUMP_RANGE = (0.4, 0.8)  # Fig. 4: where the orbits jump with the wing
JUMP_RATIO = 2.0  # a "big jump": one step of the orbit grid at least doubles the max amplitude
LINE_LEVEL = 0.01  # spectral bins counted as lines: amplitude above this (length units, -40 dB re 1)
DENSER_RATIO = 1.2  # a denser spectrum has at least this many times the lines of the other
SHARE_MARGIN = 0.1  # a larger stator share: median stator/rotor amplitude ratio at least 10 % larger
AMPLITUDE_MARGIN = 0.05  # a larger amplitude: at least 5 % larger
HYSTERESIS = 0.05  # up and down sweeps "differ" by more than this share of max |rotor|
ANISOTROPY_VAR = "rotor_rel_max"  # statement 8 compares the rotor amplitude relative to the wing
NON_PERIODIC = ("chaotic", "quasi-periodic", "self-excited-whirl", "undetermined", "runaway")
MORE_CHAOS = 1.5  # "more chaos": chaotic over more than this times the speed range without the wing, plus two steps
STRONGER_CHAOS = 2.0  # "stronger chaos": a largest exponent more than this times the one without the wing
NO_RESPONSE = ("failed", "not-run")  # labels of points without a response: never "new behaviour"
