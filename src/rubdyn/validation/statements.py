"""The paper's statements and their verdicts: one `Row` per statement and damping convention.

Each ``_s*`` function judges one statement on the runs of one convention
(`Runs`) with the measures of `rubdyn.validation.measures` and the thresholds
of `rubdyn.validation.thresholds`; the ``*_reading`` functions judge the
statements about the wing's effect on a pair of sweeps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from rubdyn.io import config_from_dataset
from rubdyn.validation.cases import ANISOTROPIC, ANISOTROPIC_FORMULATIONS, ANISOTROPIC_ROTOR, FORMULATIONS
from rubdyn.validation.measures import (
    _LOCATION_SLACK,
    Peak,
    Spread,
    _chaos,
    _contact,
    _exceeds,
    _format_intervals,
    _gaps,
    _jump,
    _label_sets,
    _location,
    _peak,
    _regimes,
    _runaway_length,
    _runaway_speeds,
    _runaway_start,
    _share_text,
    _spectral_lines,
    _stator_share,
    _step,
    _sure_runaway_speeds,
    _undamped_wing,
)
from rubdyn.validation.thresholds import (
    AMPLITUDE_MARGIN,
    ANISOTROPY_VAR,
    CONTRADICTED,
    DENSER_RATIO,
    DIFFERS,
    INDISTINCT,
    MORE_CHAOS,
    NO_RESPONSE,
    NOT_TESTABLE,
    PAPER_NO_WING_PEAK,
    PAPER_WING_FREQUENCY,
    PAPER_WING_PEAK,
    PEAK_TOLERANCE,
    REPRODUCED,
    SHARE_MARGIN,
    STRONGER_CHAOS,
)

# --- verdicts ----------------------------------------------------------------------------------------


def _by_parts(*parts: bool | None) -> str:
    """Every part of a statement holds: reproduced; none: contradicted; some hold and some fail: differs;
    otherwise a part is within the uncertainty and the rest agree: not distinguishable."""
    if all(p is True for p in parts):
        return REPRODUCED
    if all(p is False for p in parts):
        return CONTRADICTED
    if any(p is True for p in parts) and any(p is False for p in parts):
        return DIFFERS
    return INDISTINCT


def _word(holds: bool | None, yes: str, no: str) -> str:
    return yes if holds is True else (no if holds is False else f"not distinguishably {yes}")


def _near(peak: Peak, target: float, step: float) -> bool | None:
    """Whether the peak is within `PEAK_TOLERANCE` of ``target``: wherever in its location (its
    ``around`` speeds, half a grid step either side), nowhere, or None (not distinguishable)."""
    if not math.isfinite(peak.speed):
        return False
    lo, hi = peak.around[0] - step / 2.0, peak.around[1] + step / 2.0
    farthest = max(abs(target - lo), abs(target - hi))
    nearest = 0.0 if lo <= target <= hi else min(abs(target - lo), abs(target - hi))
    if farthest <= PEAK_TOLERANCE + 1e-9:
        return True
    if nearest > PEAK_TOLERANCE + 1e-9:
        return False
    return None


def contact_reading(with_wing: xr.Dataset, without: xr.Dataset) -> tuple[str, bool, str]:
    """Statement 4, "the contact range is wider with the wing": (verdict, wing has an effect, reason)."""
    a, b = _contact(with_wing), _contact(without)
    if a.intervals == b.intervals:
        return CONTRADICTED, False, f"the same speeds touch with and without the wing ({b.text()})"
    step = _step(without)
    wider = a.length > b.length + 0.5 * step
    lower = bool(a.intervals) and (not b.intervals or a.intervals[0][0] < b.intervals[0][0] - 0.5 * step)
    gaps = _gaps(list(a.intervals), _step(with_wing))
    gaps = f", no contact over {_format_intervals(gaps)}" if gaps else ""
    reason = (
        f"contact {'starts lower' if lower else 'does not start lower'}"
        f" ({a.intervals[0][0] if a.intervals else math.nan:.3g} against "
        f"{b.intervals[0][0] if b.intervals else math.nan:.3g}){gaps}; "
        f"{a.length:.3g} of speed in contact against {b.length:.3g} without the wing"
    )
    verdict = REPRODUCED if wider else (DIFFERS if lower else CONTRADICTED)
    return verdict, True, reason


def regime_reading(with_wing: xr.Dataset, without: xr.Dataset) -> tuple[str, bool, str]:
    """Statement 5, "the wing brings no new nonlinear behaviour", from the dynamics.

    Chaos is where the largest Lyapunov exponent is positive beyond its
    uncertainty (`rubdyn.post.regimes`). New behaviour: a regime label that
    the no-wing sweep lacks (``undetermined`` and missing responses aside),
    chaos over markedly more speed (`MORE_CHAOS`), or markedly stronger chaos
    (`STRONGER_CHAOS`). Each is decided only beyond the ensemble's spread: a label some
    point has in every start and no start without the wing has; an extent of chaos (between every
    start chaotic and some) and an exponent apart by more than their spreads.
    """
    ignore = set(NO_RESPONSE) | {"undetermined"}
    (w_every, w_any), (wo_every, wo_any) = _label_sets(with_wing), _label_sets(without)
    sure_new = sorted(w_every - wo_any - ignore)
    maybe_new = sorted((w_any - wo_every - ignore) - set(sure_new))
    new = True if sure_new else (None if maybe_new else False)
    cw, cwo = _chaos(with_wing), _chaos(without)
    step = _step(without)
    more = _exceeds(cw.extent, cwo.extent, MORE_CHAOS, 2 * step)
    if not cw.some:
        stronger = False
    elif not cwo.some:
        stronger = True if cw.intervals else None
    else:
        stronger = _exceeds(cw.exponent, cwo.exponent, STRONGER_CHAOS)
    reason = (
        f"chaos over {cw.text()} with the wing against {cwo.text()} without;"
        f" largest exponent {cw.strongest()} against {cwo.strongest()}"
    )
    if sure_new:
        reason += f"; new regimes: {', '.join(sure_new)}"
    if maybe_new:
        reason += f"; in some starts only: {', '.join(maybe_new)}"
    parts = (new, more, stronger)
    if any(p is True for p in parts):
        return CONTRADICTED, True, reason
    if all(p is False for p in parts):
        return REPRODUCED, False, reason
    return INDISTINCT, False, reason + " (within the spread of the starts)"


def spectrum_reading(with_wing: xr.Dataset, without: xr.Dataset) -> tuple[str, bool, str]:
    """Statement 7, "denser spectrum and larger stator share with the wing" (Figs. 6-7), each beyond the
    spread of the ensemble's members."""
    lines_w, lines_wo = _spectral_lines(with_wing), _spectral_lines(without)
    share_w, share_wo = _stator_share(with_wing), _stator_share(without)
    denser = _exceeds(lines_w, lines_wo, DENSER_RATIO) if lines_w.value > lines_wo.value else False
    larger = _exceeds(share_w, share_wo, 1.0 + SHARE_MARGIN, -_LOCATION_SLACK)
    reason = (
        f"{_word(denser, 'denser', 'not denser')} ({lines_w.text()} rotor lines against {lines_wo.text()}), "
        f"stator share {_word(larger, 'larger', 'not larger')} ({_share_text(with_wing, share_wo)})"
    )
    return _by_parts(denser, larger), bool(denser or larger), reason


def anisotropy_reading(isotropic: xr.Dataset, anisotropic: xr.Dataset) -> tuple[str, str]:
    """Statement 8, "rotor non-isotropy brings larger amplitudes at lower speed": (verdict, reason).

    Judged on the rotor's motion relative to the wing, where its supports are mounted
    (`ANISOTROPY_VAR`; the absolute motion without a wing): the motion the anisotropic support acts on.
    A response that runs away somewhere has no bounded maximum: it counts as larger than a bounded
    one, two such compare by the length of speed that runs away, and its speed is where the runaway
    begins (what a run-up meets first). Each comparison is decided only beyond the ensemble's spread
    and the grid step (`_exceeds`).
    """
    iso, aniso = _peak(isotropic, ANISOTROPY_VAR), _peak(anisotropic, ANISOTROPY_VAR)
    r_iso, r_aniso = _runaway_speeds(isotropic), _runaway_speeds(anisotropic)
    step = _step(isotropic)
    if r_iso.size and r_aniso.size:
        l_iso, l_aniso = _runaway_length(isotropic), _runaway_length(anisotropic)
        larger = _exceeds(l_aniso, l_iso, margin=0.5 * step)
        size = f"runs away over {l_aniso.text()} of speed against {l_iso.text()}"
    elif r_aniso.size:
        larger = True if _sure_runaway_speeds(anisotropic).size else None  # it may be bounded in every start
        size = "runs away against bounded"
    elif r_iso.size:
        larger = False if _sure_runaway_speeds(isotropic).size else None
        size = "bounded against runs away"
    else:
        larger = _exceeds(aniso.value, iso.value, 1.0 + AMPLITUDE_MARGIN, -_LOCATION_SLACK)
        size = f"max {aniso.value.text()} against {iso.value.text()}"
    s_iso = _runaway_start(isotropic) if r_iso.size else _location(iso)
    s_aniso = _runaway_start(anisotropic) if r_aniso.size else _location(aniso)
    lower = _exceeds(s_iso, s_aniso, margin=0.5 * step)

    def where(runaway: np.ndarray, peak: Peak, at: Spread) -> str:
        if runaway.size:
            return f"runaway from {at.lo:.3g}" + (f"-{at.hi:.3g}" if at.half > 0 else "")
        lo, hi = peak.around
        return f"peak at {peak.speed:.3g}" + (f" (as high over {lo:.3g}-{hi:.3g})" if hi - lo > _LOCATION_SLACK else "")

    reason = (
        f"{_word(larger, 'larger', 'not larger')} ({size}), "
        f"{_word(lower, 'at lower speed', 'not at lower speed')} "
        f"({where(r_aniso, aniso, s_aniso)} against {where(r_iso, iso, s_iso)})"
    )
    return _by_parts(larger, lower), reason


@dataclass(frozen=True)
class Row:
    """One statement's verdict, the measured numbers per formulation and the one-line reason."""

    number: int
    statement: str
    verdict: str
    cells: dict[str, str]
    reason: str

    def line(self) -> str:
        cells = " | ".join(self.cells.get(f, "") for f in FORMULATIONS)
        return f"| {self.number} | {self.statement} | **{self.verdict}** | {cells} | {self.reason} |"


@dataclass(frozen=True)
class Runs:
    """The datasets of one damping convention: sweeps and orbit grids by formulation, anisotropic sweeps."""

    sweeps: dict[str, xr.Dataset]
    orbits: dict[str, xr.Dataset]
    anisotropic: dict[str, xr.Dataset]

    @classmethod
    def of(cls, runs: dict, convention: str) -> Runs:
        """The runs of ``convention``: the ensembles of `run_all` (or the plain sweeps, as one member each)."""
        return cls(
            {f: runs[(f, convention)][0] for f in FORMULATIONS},
            {f: runs[(f, convention)][1] for f in FORMULATIONS},
            {f: runs[(f, convention, ANISOTROPIC)][0] for f in ANISOTROPIC_FORMULATIONS},
        )


def _wing_peaks(r: Runs) -> dict[str, Peak]:
    paper = r.sweeps["paper"]
    return {
        "paper": _peak(paper, "wing_max", undamped=_undamped_wing(paper)),
        "coupled": _peak(r.sweeps["coupled"], "wing_max"),
    }


def _s1_wing_resonance(r: Runs) -> Row:
    wing = _wing_peaks(r)
    near = _near(wing["paper"], PAPER_WING_PEAK, _step(r.sweeps["paper"]))
    verdict = {True: REPRODUCED, False: DIFFERS, None: INDISTINCT}[near]
    return Row(
        1,
        f"the wing/engine resonance is near Omega/omega_r = {PAPER_WING_PEAK} (Fig. 3)",
        verdict,
        {
            "paper": f"wing {wing['paper'].text()}",
            "coupled": f"wing {wing['coupled'].text()}",
            "rotor-stator": "no wing",
        },
        f"the printed model's wing peaks at {wing['paper'].speed:.3g}"
        f" ({_word(near, 'within', 'not within')} {PEAK_TOLERANCE:g} of {PAPER_WING_PEAK} at a speed step of"
        f" {_step(r.sweeps['paper']):g});"
        f" coupled to the engine (`coupled`) the engine mass loads the wing and its peak moves to"
        f" {wing['coupled'].speed:.3g}",
    )


def _s2_wing_frequency(r: Runs) -> Row:
    wing = _wing_peaks(r)
    cfg = config_from_dataset(r.sweeps["paper"])
    own = math.sqrt(cfg.wing.stiffness_ratio / cfg.wing.mass_ratio)
    step = _step(r.sweeps["paper"])
    printed, inverse = (
        _near(wing["paper"], PAPER_WING_FREQUENCY, step),
        _near(wing["paper"], 1.0 / PAPER_WING_FREQUENCY, step),
    )
    if printed:
        verdict, why = REPRODUCED, "the wing peaks at the printed frequency"
    elif printed is False and inverse:
        verdict = CONTRADICTED
        why = (
            f"the printed value is inverted: the wing's own frequency is sqrt(kappa_w/gamma_w) = {own:.3f}"
            f" = 1/{PAPER_WING_FREQUENCY:.3f}, and the wing peaks there ({wing['paper'].speed:.3g}), not at"
            f" {PAPER_WING_FREQUENCY:.3f}"
        )
    elif printed is False and inverse is False:
        verdict = DIFFERS
        why = f"the wing peaks at {wing['paper'].speed:.3g}, neither at {PAPER_WING_FREQUENCY:.3f} nor at its inverse"
    else:
        verdict = INDISTINCT
        why = (
            f"the wing peaks at {wing['paper'].speed:.3g}: at a speed step of {step:g} not distinguishable from"
            f" {PAPER_WING_FREQUENCY:.3f} or its inverse {1.0 / PAPER_WING_FREQUENCY:.3f} within {PEAK_TOLERANCE:g}"
        )
    return Row(
        2,
        f"the wing natural frequency is {PAPER_WING_FREQUENCY:.3f} (printed)",
        verdict,
        {
            "paper": f"wing peak at {wing['paper'].speed:.3g}; sqrt(kappa_w/gamma_w) = {own:.3f}",
            "coupled": f"wing peak at {wing['coupled'].speed:.3g} (wing loaded by the engine)",
            "rotor-stator": "no wing",
        },
        why,
    )


def _s3_no_wing_maximum(r: Runs) -> Row:
    rs = r.sweeps["rotor-stator"]
    rotor, stator = _peak(rs, "rotor_max"), _peak(rs, "stator_max")
    near = _near(rotor, PAPER_NO_WING_PEAK, _step(rs))
    if rotor.unbounded:
        verdict = DIFFERS
        why = (
            f"no bounded maximum: the no-wing response {rotor.near_text}, next to {rotor.speed:.3g}"
            f" (the paper: near {PAPER_NO_WING_PEAK})"
        )
    elif near:
        verdict, why = REPRODUCED, f"the no-wing rotor peaks at {rotor.speed:.3g}"
    elif near is False:
        verdict = DIFFERS
        why = f"the no-wing rotor peaks at {rotor.speed:.3g}, {rotor.speed - PAPER_NO_WING_PEAK:+.2g} from {PAPER_NO_WING_PEAK}"
    else:
        verdict = INDISTINCT
        lo, hi = rotor.around
        why = (
            f"the no-wing rotor peaks at {rotor.speed:.3g}, as high within the spread over {lo:.3g}-{hi:.3g}: not"
            f" distinguishable from {PAPER_NO_WING_PEAK} within {PEAK_TOLERANCE:g}"
        )
    return Row(
        3,
        f"without the wing the rotor/stator maximum is near {PAPER_NO_WING_PEAK}",
        verdict,
        {
            "paper": f"rotor relative to the wing: {_peak(r.sweeps['paper'], 'rotor_rel_max').text()}",
            "coupled": f"rotor relative to the wing: {_peak(r.sweeps['coupled'], 'rotor_rel_max').text()}",
            "rotor-stator": f"rotor {rotor.text()}; stator {stator.text()}",
        },
        why,
    )


BY_CONSTRUCTION = (
    "the printed equations give the no-wing rub with the wing (docs/theory.md §2.1, §2.4), so the paper's model"
    " cannot show it"
)


def _wing_effect(r: Runs, number: int, statement: str, reading, cells: dict[str, str]) -> Row:
    """A statement about the wing's effect on the rub: ``reading(with wing, without)`` on the paper's model.

    Where the paper's model shows no effect, as its printed equations imply, the verdict is
    `NOT_TESTABLE`; the reason always gives the reading of the ``coupled`` model.
    """
    word, effect, why = reading(r.sweeps["paper"], r.sweeps["rotor-stator"])
    c_word, _, c_why = reading(r.sweeps["coupled"], r.sweeps["rotor-stator"])
    if effect:
        return Row(number, statement, word, cells, f"paper's model: {why}; `coupled`: {c_word}, {c_why}")
    return Row(number, statement, NOT_TESTABLE, cells, f"{BY_CONSTRUCTION}; `coupled`: {c_word}, {c_why}")


def _s4_contact_range(r: Runs) -> Row:
    cells = {f: _contact(ds).text() for f, ds in r.sweeps.items()}
    return _wing_effect(r, 4, "the contact range is wider with the wing", contact_reading, cells)


def _s5_no_new_behaviour(r: Runs) -> Row:
    cells = {f: ", ".join(f"{k}: {v}" for k, v in sorted(_regimes(ds).items())) for f, ds in r.sweeps.items()}
    return _wing_effect(r, 5, "the wing brings no new nonlinear behaviour", regime_reading, cells)


def _s6_orbit_jump(r: Runs) -> Row:
    jumps = {f: _jump(r.orbits[f], r.sweeps[f]) for f in FORMULATIONS}
    jp, jr, jc = jumps["paper"], jumps["rotor-stator"], jumps["coupled"]
    no_maximum = None if jp.interior is None else not jp.interior
    interior = {True: "have an interior maximum", False: "have no interior maximum"}.get(
        jp.interior, "have a maximum not distinguishable from the grid's ends"
    )
    return Row(
        6,
        "with the wing the orbits jump between 0.4 and 0.8 and have no maximum over 0.4-2 (Fig. 4)",
        _by_parts(jp.jumps, no_maximum),
        {f: j.text() for f, j in jumps.items()},
        f"the printed model's orbits {_word(jp.jumps, 'jump', 'do not jump')} (x{jp.largest_step.text()} in one"
        f" step; without the wing x{jr.largest_step.text()}) and {interior}"
        + (f": {jp.peak.text()}" if jp.interior is not False else "")
        + f"; `coupled`: x{jc.largest_step.text()}, {jc.peak.text()}",
    )


def _s7_spectrum(r: Runs) -> Row:
    cells = {
        f: f"{_spectral_lines(ds).text()} rotor lines; stator/rotor {_share_text(ds)}" for f, ds in r.sweeps.items()
    }
    statement = "with the wing the spectrum is denser and the stator's share larger (Figs. 6-7)"
    return _wing_effect(r, 7, statement, spectrum_reading, cells)


def _s8_anisotropy(r: Runs) -> Row:
    kx, ky = ANISOTROPIC_ROTOR["stiffness_xy"]
    cells = {"paper": "not run (its rub is the rotor-stator one)"}
    readings = {}
    for f, aniso in r.anisotropic.items():
        iso = r.sweeps[f]
        readings[f] = anisotropy_reading(iso, aniso)
        what = "rotor" if f == "rotor-stator" else "rotor relative to the wing"
        cells[f] = (
            f"{what}, isotropic: {_peak(iso, ANISOTROPY_VAR).text()}; "
            f"k_x, k_y = {kx:g}, {ky:g}: {_peak(aniso, ANISOTROPY_VAR).text()}"
        )
    (word, why), (c_word, c_why) = readings["rotor-stator"], readings["coupled"]
    return Row(
        8,
        "rotor non-isotropy brings larger amplitudes at lower speed (abstract)",
        word,
        cells,
        f"no-wing rotor with k_x, k_y = {kx:g}, {ky:g} k_r: {why}; `coupled`: {c_word}, {c_why}",
    )


STATEMENTS = (
    _s1_wing_resonance,
    _s2_wing_frequency,
    _s3_no_wing_maximum,
    _s4_contact_range,
    _s5_no_new_behaviour,
    _s6_orbit_jump,
    _s7_spectrum,
    _s8_anisotropy,
)


def statement_rows(runs: dict, convention: str) -> list[Row]:
    """The paper's statements, each judged on the runs of one damping convention."""
    r = Runs.of(runs, convention)
    return [statement(r) for statement in STATEMENTS]
