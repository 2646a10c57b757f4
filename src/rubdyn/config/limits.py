"""Size and effort limits, checked before a run allocates its arrays or starts integrating.

Every limit is a named constant here, and every check raises a `ConfigError`
(exit 2 from the CLI) with one line that names the input, the number that is
too big and the limit, before anything large is allocated or computed:

- `MAX_SPEEDS` speeds in one sweep;
- `MAX_RECORD_SAMPLES` samples in one recorded window
  (``solver.record_periods * solver.samples_per_period``), which every run
  holds in memory;
- `MAX_RESULT_BYTES` for the in-memory result arrays of one sweep (strobe
  points, kept spectra and orbits, plus the integration buffers) and for the
  template of a study's store (`check_sweep_size`, `check_study_size`);
- `MAX_STUDY_TASKS` tasks (parameter sets) in one study;
- the step budget ``solver.max_steps`` of one run (`check_step_budget`): a
  run whose duration needs more steps than that even at the largest step the
  explicit integrator can keep stable is refused instead of running into the
  step limit after minutes or hours.

The physical bounds of the inputs are here too (`check_within`): every mass,
stiffness, frequency, damping, length, force, torque and time of a general
system, an engine, an event or a fatigue curve is bounded relative to the
reference mass ``m_ref``, stiffness ``k_ref`` and frequency
``omega_ref = sqrt(k_ref/m_ref)`` (the units of the normalised set,
docs/theory.md §1) and the length unit, as the built-in formulations bound
their mass and stiffness ratios (`RATIO_MIN`, `RATIO_MAX`). Beyond them the
modes and responses are rounding noise or overflow, not physics.
"""

from __future__ import annotations

import math

import numpy as np

from rubdyn.config.base import RATIO_MAX, RATIO_MIN
from rubdyn.errors import ConfigError, shown

MAX_SPEEDS = 1_000_000
MAX_RECORD_SAMPLES = 2**22  # 65536 periods at the default 64 samples; 335 MB for the 10 states of a wing model
MAX_RESULT_BYTES = 2 * 2**30
MAX_STUDY_TASKS = 1_000_000
# The Lyapunov exponent's window (``solver.lyapunov_periods``) needs its alignment periods and
# ten blocks of at least two periods each (`rubdyn.timeint.lyapunov`), with room to spare.
LYAPUNOV_MIN_PERIODS = 40

# Per sweep point and direction, besides strobe points, spectra and orbits: the scalar
# metrics, labels and counters (about 40 numbers and three short strings).
SWEEP_POINT_OVERHEAD_BYTES = 512
# Per study task: the message (200 characters of 4 bytes), status and compute time.
STUDY_TASK_OVERHEAD_BYTES = 200 * 4 + 1 + 8
# Per study task, direction and speed: the float64 variables plus the int8 regime and int16 period.
STUDY_POINT_BYTES_EXTRA = 1 + 2

# Largest modulus of a point of each method's stability region {z : |R(z)| <= 1}
# (rounded up; computed from the tableau, see tests/test_limits.py): an explicit step
# h with h |lambda| beyond it amplifies the mode of eigenvalue lambda.
STABILITY_RADIUS = {"dop853": 6.8, "dopri5": 4.0}
# The step-budget check refuses a run only if it would need more than ``max_steps`` steps
# even with steps this many times longer than the stability bound (measured averages at very
# low speed stay below the bound itself), so a run that could finish is never refused.
STEP_BOUND_SAFETY = 4.0


# Physical bounds, relative to the references (see the module docstring). Masses and stiffnesses
# span RATIO_MIN ... RATIO_MAX, so the natural frequencies sqrt(k/m) span the square root of that
# spread either side of omega_ref; speeds and mode frequencies share those bounds.
FREQUENCY_MIN = math.sqrt(RATIO_MIN / RATIO_MAX)
FREQUENCY_MAX = math.sqrt(RATIO_MAX / RATIO_MIN)
# A damping coefficient, in units of sqrt(k_ref m_ref) = m_ref omega_ref, is bounded as a stiffness ratio.
DAMPING_MAX = RATIO_MAX
# A mode's damping ratio: a hundred times critical puts its slow root 4e4 times below its frequency,
# far past the damping of any real structure.
DAMPING_RATIO_MAX = 100.0
# Lengths (clearances, radii, offsets, unbalances) in the length unit (h-units, mm in SI): a nanometre
# to a kilometre in mm. Static forces (in k_ref times the length unit) and accelerations (in the length
# unit times omega_ref^2) are bounded by the deflection they give the reference spring, LENGTH_MAX.
LENGTH_MIN, LENGTH_MAX = 1e-6, 1e6
FORCE_MAX = LENGTH_MAX
ACCELERATION_MAX = LENGTH_MAX
# A manoeuvre's or a crash's load factor is a few tens; a thousand is past any aircraft.
LOAD_FACTOR_MAX = 1e3
# A mount's displacement per unit modal coordinate: its square multiplies the stiffness a spring adds
# to the mode, which then spans the ratio bounds.
PARTICIPATION_MAX = math.sqrt(RATIO_MAX)
# Coulomb friction coefficients of real rubs are below 1; ten is past any.
FRICTION_MAX = 10.0
# A polar inertia (in m_ref times the length unit squared) and a torque (k_ref times the length unit
# squared): a mass ratio at a radius, a stiffness ratio at a lever, both within the bounds above.
INERTIA_MIN = RATIO_MIN * LENGTH_MIN**2
INERTIA_MAX = RATIO_MAX * LENGTH_MAX**2
TORQUE_MAX = RATIO_MAX * LENGTH_MAX**2
# A load amplitude (a fatigue curve's, in k_ref times the length unit): a stiffness ratio times a length.
#: the longest run of an event, in 1/omega_r (about 1.6e11 revolutions at omega_r): beyond it a count of
#: samples or steps overflows before the record and step budgets can say what fits
DURATION_MAX = 1e12
LOAD_MIN = RATIO_MIN * LENGTH_MIN
LOAD_MAX = RATIO_MAX * LENGTH_MAX
# A dimensionless factor on an input (the event's torque_scale) spans the ratio bounds.
SCALE_MIN, SCALE_MAX = RATIO_MIN, RATIO_MAX
# SI input: masses (kg) and stiffnesses (N/m), from a micro-rig to a wing, with decades to spare
MASS_MIN_KG, MASS_MAX_KG = 1e-9, 1e12
STIFFNESS_MIN, STIFFNESS_MAX = 1e-6, 1e18


def within(low: float, high: float) -> str:
    """How a message says a range: ``within [1e-06, 1e+06]``."""
    return f"within [{low:g}, {high:g}]"


def check_within(
    where: str,
    given: object,
    value: float,
    low: float,
    high: float,
    quantity: str = "a finite number",
    unit: str = "",
    zero: bool = False,
) -> None:
    """Raise a one-line ValueError naming ``where`` if ``value`` is outside ``[low, high]`` (or 0 with ``zero``).

    ``given`` is the number the user wrote, ``value`` the same in the bounded
    (normalised) unit, ``quantity`` what that is (``"a ratio to the reference
    mass"``). ``unit`` is the unit of ``given`` when it is not ``value``
    itself (SI input): the message then shows both.
    """
    if (zero and value == 0.0) or low <= value <= high:
        return
    if unit:
        raise ValueError(
            f"{where} = {shown(given)} {unit} is {quantity} of {value:.6g}; it must be {'0 or ' if zero else ''}"
            f"{within(low, high)}"
        )
    raise ValueError(f"{where} = {shown(given)}: must be {'0 or ' if zero else ''}{quantity} {within(low, high)}")


def _gib(nbytes: float) -> str:
    return f"{nbytes / 2**30:.3g} GiB"


def check_record_samples(record_periods: int, samples_per_period: int) -> None:
    """The recorded window of one run must fit `MAX_RECORD_SAMPLES` samples."""
    n = record_periods * samples_per_period
    if n > MAX_RECORD_SAMPLES:
        raise ValueError(
            f"solver.record_periods x solver.samples_per_period = {record_periods} x {samples_per_period} = {n} "
            f"samples per run; at most {MAX_RECORD_SAMPLES} (the recorded window is held in memory)"
        )


def check_speed_count(count: float, step: float) -> None:
    """A sweep has at most `MAX_SPEEDS` speeds (``count`` may be a float estimate, even inf)."""
    if count > MAX_SPEEDS:
        shown = f"{count:.0f}" if count < 2 * MAX_SPEEDS else f"{count:.3g}"
        raise ConfigError(f"step {step:g} gives {shown} speeds; at most {MAX_SPEEDS} allowed", "step")


def sweep_bytes(
    n_speeds: int,
    n_directions: int,
    record_periods: int,
    samples_per_period: int,
    n_dof: int,
    keep: set[str],
    buffers: int,
) -> int:
    """Bytes of a sweep's result arrays plus ``buffers`` recorded windows being integrated."""
    per_point = SWEEP_POINT_OVERHEAD_BYTES + record_periods * 5 * 8 + 2 * n_dof * 8
    if "spectra" in keep:
        per_point += 2 * 4 * (10 * record_periods + 1)  # two spectra of orders |omega/Omega| <= 5, float32
    if "orbits" in keep:
        per_point += record_periods * samples_per_period * n_dof * 4
    record = record_periods * samples_per_period * 2 * n_dof * 8
    return n_speeds * n_directions * per_point + buffers * record


def check_sweep_size(
    n_speeds: int,
    n_directions: int,
    record_periods: int,
    samples_per_period: int,
    n_dof: int,
    keep: set[str],
    buffers: int,
) -> None:
    """A sweep's results must fit `MAX_RESULT_BYTES` (see `sweep_bytes`)."""
    need = sweep_bytes(n_speeds, n_directions, record_periods, samples_per_period, n_dof, keep, buffers)
    if need > MAX_RESULT_BYTES:
        kept = f", keeping {' and '.join(sorted(keep))}" if keep else ""
        raise ConfigError(
            f"a sweep of {n_speeds} speeds x {n_directions} direction(s) with solver.record_periods = "
            f"{record_periods}{kept} needs {_gib(need)} of memory for its results; at most "
            f"{_gib(MAX_RESULT_BYTES)}: use a larger step, a shorter speed range or fewer record periods"
        )


def check_study_size(source: str, n_tasks: int, n_directions: int, n_speeds: int, n_variables: int) -> None:
    """A study has at most `MAX_STUDY_TASKS` tasks and a store template of at most `MAX_RESULT_BYTES`."""
    if n_tasks > MAX_STUDY_TASKS:
        raise ConfigError(
            f"{source}: the study has {n_tasks} tasks (parameter sets); at most {MAX_STUDY_TASKS}: "
            "use fewer axis values or samples"
        )
    per_task = STUDY_TASK_OVERHEAD_BYTES + n_directions * n_speeds * (8 * n_variables + STUDY_POINT_BYTES_EXTRA)
    need = n_tasks * per_task
    if need > MAX_RESULT_BYTES:
        raise ConfigError(
            f"{source}: {n_tasks} tasks x {n_directions} direction(s) x {n_speeds} speeds need {_gib(need)} "
            f"of memory for the study's store; at most {_gib(MAX_RESULT_BYTES)}: use fewer tasks or speeds"
        )


def excited_frequency(lin: np.ndarray, frc: np.ndarray) -> float:
    """Spectral radius of the free (no-contact) dynamics on the part of the state the unbalance drives.

    ``lin = -M^-1 [K | C]`` and ``frc = M^-1 [a | b]`` (`rubdyn.model.system.System`).
    A mode the forcing does not reach can stay exactly at rest, and then it
    does not limit the step; a mode it reaches is nonzero at least by
    rounding, and an explicit step longer than the stability bound of its
    eigenvalue makes it grow. 0 if there is no forcing.
    """
    n = lin.shape[0]
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:] = lin
    drive = np.zeros((2 * n, frc.shape[1]))
    drive[n:] = frc
    krylov = [drive]
    for _ in range(2 * n - 1):
        krylov.append(a @ krylov[-1])
    basis, sv, _ = np.linalg.svd(np.hstack(krylov), full_matrices=False)
    rank = int(np.sum(sv > 1e-10 * max(sv[0], 1e-300))) if sv.size else 0
    if rank == 0:
        return 0.0
    q = basis[:, :rank]
    return float(np.max(np.abs(np.linalg.eigvals(q.T @ a @ q))))


def min_steps(method: str, frequency: float, duration: float) -> float:
    """A lower bound of the steps a run of ``duration`` needs, with ``frequency`` from `excited_frequency`."""
    if frequency <= 0.0:
        return 0.0
    return duration * frequency / (STEP_BOUND_SAFETY * STABILITY_RADIUS[method])


def check_step_budget(
    method: str, lin: np.ndarray, frc: np.ndarray, omega: float, periods: int, max_steps: int, what: str = "speed"
) -> None:
    """Refuse a run of ``periods`` forcing periods at ``omega`` that cannot finish inside ``max_steps`` steps."""
    frequency = excited_frequency(lin, frc)
    duration = periods * 2.0 * math.pi / omega
    need = min_steps(method, frequency, duration)
    if need > max_steps:
        lowest = omega * need / max_steps
        raise ConfigError(
            f"{what} {omega:g}: {periods} forcing periods last {duration:.3g} time units and need at least "
            f"{need:.3g} steps (the excited mode at {frequency:.3g} omega_r bounds a stable {method} step), "
            f"more than solver.max_steps = {max_steps}: use a speed >= {lowest:.3g}, fewer transient/record "
            "periods or a larger solver.max_steps"
        )
