"""The text of ``report.md``: the summary of the verdicts, how to read them, one table per damping convention,
the chaos section and the list of files."""

from __future__ import annotations

from rubdyn.analysis.ensemble import ENSEMBLE_LEVEL
from rubdyn.validation.cases import ANISOTROPIC_ROTOR, CONVENTIONS, FORMULATIONS, START, STOP
from rubdyn.validation.measures import (
    MIXED,
    _chaos,
    _hysteresis,
    _n_members,
    _ranges,
    _regimes,
    _runaway_bands,
    runaway_text,
)
from rubdyn.validation.statements import statement_rows
from rubdyn.validation.thresholds import HYSTERESIS, INDISTINCT, LINE_LEVEL, PLURAL, RUNAWAY_REACH, VERDICTS


def _unbounded_notes(runs: dict, convention: str) -> list[str]:
    """Every runaway band of the convention's sweeps, by formulation: in every start or in some."""
    notes = []
    for key, (sw, _) in runs.items():
        if key[1] != convention:
            continue
        if _runaway_bands(sw):
            what = f"`{key[0]}`" + (" with the anisotropic rotor" if len(key) > 2 else "")
            notes.append(f"{what} {runaway_text(sw)}")
    return notes


def _chaos_section(runs: dict) -> list[str]:
    """Where each default sweep is chaotic and how strongly: the facts behind statement 5, both conventions."""
    lines = [
        "## Chaos: where the largest Lyapunov exponent is positive",
        "",
        "A response that does not settle is `chaotic` when its largest Lyapunov exponent is positive beyond three"
        " times its uncertainty, `quasi-periodic` when it is zero and the 0-1 test finds it regular, `undetermined`"
        " otherwise (docs/theory.md §7). Exponents in units of omega_r, the mean over the starts that are chaotic"
        " +- half their range. Chaotic over: speeds where every start of a sweep direction is chaotic, then those"
        " where only some are; the point counts are of points whose starts all agree (`mixed`: they differ).",
        "",
        "| convention | formulation | chaotic over | largest exponent | quasi-periodic points | undetermined points"
        " | mixed points |",
        "|---|---|---|---|---|---|---|",
    ]
    for convention in CONVENTIONS:
        for formulation in FORMULATIONS:
            sw = runs[(formulation, convention)][0]
            chaos = _chaos(sw)
            counts = _regimes(sw)
            lines.append(
                f"| `{convention}` | `{formulation}` | {chaos.text()} | {chaos.strongest()} |"
                f" {counts.get('quasi-periodic', 0)} | {counts.get('undetermined', 0)} | {counts.get(MIXED, 0)} |"
            )
    return [*lines, ""]


def report_text(runs: dict, step: float, quick: bool) -> str:
    """The generated comparison of the paper's statements with rubdyn's numbers: one verdict per statement.

    ``runs``: the ensembles of `run_all` (plain sweeps are read as ensembles of one member).
    """
    rows = {c: statement_rows(runs, c) for c in CONVENTIONS}
    first = next(iter(runs.values()))[0]
    members, level = _n_members(first), first.attrs.get("ensemble_level", ENSEMBLE_LEVEL)
    lines = _summary(runs, rows, step, quick) + _how_to_read(members, level)
    for convention in CONVENTIONS:
        lines += _convention_section(runs, rows[convention], convention, step)
    lines += _chaos_section(runs)
    lines += FILES_SECTION
    return "\n".join(lines)


def _summary(runs: dict, rows: dict, step: float, quick: bool) -> list[str]:
    """The title and summary: what was run, the verdicts counted per damping convention, where maxima are unbounded."""
    kx, ky = ANISOTROPIC_ROTOR["stiffness_xy"]
    lines = [
        "# rubdyn reproduction of the paper's results",
        "",
        "## Summary",
        "",
        f"- Run: up and down speed sweeps over {START}..{STOP} in steps of {step:g} (Omega/omega_r) with full spectra,"
        f" and orbits at 0.4, 0.5, ..., 2.0, from the Table 1 defaults, for the `paper`, `coupled` and `rotor-stator`"
        f" formulations under both stator damping conventions; plus `coupled` and `rotor-stator` with an anisotropic"
        f" rotor support (k_x, k_y = {kx:g}, {ky:g} k_r)"
        + (". Quick grid: short windows, not for conclusions." if quick else "."),
    ]
    for convention in CONVENTIONS:
        counts = {v: sum(r.verdict == v for r in rows[convention]) for v in VERDICTS}
        lines.append(
            f"- Stator damping `{convention}`: {len(rows[convention])} statements: "
            + ", ".join(f"{counts[v]} {PLURAL.get(v, v)}" for v in VERDICTS)
            + "."
        )
        unbounded = [str(r.number) for r in rows[convention] if any("UNBOUNDED" in c for c in r.cells.values())]
        if unbounded:
            lines.append(
                f"  Maxima quoted as UNBOUNDED (runaway next to the peak) in statements {', '.join(unbounded)}."
            )
        notes = _unbounded_notes(runs, convention)
        if notes:
            lines.append(f"  Where the response runs away (unbounded): {'; '.join(notes)}.")
    return [
        *lines,
        "",
        "Generated by `rubdyn reproduce`; the data behind every number is in `data/`.",
        "",
    ]


def _how_to_read(members: int, level: float) -> list[str]:
    """How to read the verdicts: the formulations, the conventions, the verdicts, the ensembles' statistics, the units."""
    return [
        "## How to read it",
        "",
        "Formulations (docs/theory.md §2): `paper` = eq. 8-13 as printed (made well-posed); `coupled` = supports move with the wing",
        "(physically consistent); `rotor-stator` = no wing. Stator damping: `paper` convention c_s = 2 zeta_s k_s/omega_s",
        "with omega_s^2 = k_s/m_r, `modal` convention c_s = 2 zeta_s sqrt(k_s m_s) (docs/theory.md §3).",
        "",
        "Each verdict judges a statement on the paper's own model: its printed equations, `paper` with the wing and"
        " `rotor-stator` without. `reproduced`: the statement holds; `differs`: the effect is there but not where or"
        " not all of it; `contradicted`: the data show the opposite; `not testable in the paper's model`: its printed"
        " equations give the no-wing rub with the wing, so a statement about the wing's effect on the rub cannot show in"
        " it. The reason then gives what the physically consistent `coupled` model shows. The measured numbers of all"
        f" three formulations are in the columns. `{INDISTINCT}`: a difference the statement rests on is within the"
        " uncertainty of the numbers.",
        "",
        f"Statistics of an attractor, not of one trajectory (docs/theory.md §7.3): every point of a sweep that does"
        f" not settle is run from {members} starts, the sweep's own and {members - 1} perturbed by a relative"
        f" {level:.0e}. Where they differ, an amplitude is quoted as the mean of their window maxima +- half their"
        " range, a count or share likewise over the starts, and a peak's location as the speeds whose value is as"
        " high within these spreads, with half a grid step either side (the step is the resolution of a location)."
        " A comparison (larger, denser, lower, nearer) is decided only when the difference exceeds the combined"
        ' spreads; whether a point runs away is given as in how many of the starts it does ("may run away ... (k of'
        f' {members} starts)"). The starts are in `data/members_*.nc`.',
        "",
        f"A maximum next to speeds where the response runs away (within {RUNAWAY_REACH} grid steps) is written"
        " UNBOUNDED with the band: it has no finite value there (docs/theory.md §7). The `paper` formulation's wing"
        " has no damping term in the printed equations: its peak is undamped and its value is set by the speed grid.",
        "",
        "Amplitudes are maxima of |r| over the steady window, in rubdyn's normalised length unit: the unit the"
        " clearance is given in, so Table 1's clearance is h = 2, as in the paper (its figures are in mm with"
        " h = 2 mm). Numbers compare directly with the paper's mm axes; divide by 2 for multiples of the clearance."
        " `paper` and `coupled` amplitudes are absolute (they include the wing's motion) unless marked relative to the"
        f" wing. Statement 7 counts full-spectrum bins above {LINE_LEVEL:g} away from +-1 x Omega, per point"
        ' ("rotor lines"), and the median over the points in contact of max |stator| / max |rotor|.',
        "",
    ]


def _convention_section(runs: dict, rows: list, convention: str, step: float) -> list[str]:
    """The table of one damping convention's verdicts and the note on where its up and down sweeps differ."""
    lines = [
        f"## Stator damping convention: `{convention}`",
        "",
        "| # | paper's statement | verdict | paper | coupled | rotor-stator | reason |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [row.line() for row in rows]
    hyst = {f: _ranges(_hysteresis(runs[(f, convention)][0]), step) for f in FORMULATIONS}
    lines += [
        "",
        f"Note (not a statement of the paper): the up and down sweeps differ by more than {HYSTERESIS:.0%} in"
        " max |rotor|, both periodic, at: " + "; ".join(f"`{f}` {hyst[f]}" for f in FORMULATIONS) + ".",
        "",
    ]
    return lines


#: the closing section of the report: what each written file holds
FILES_SECTION = (
    "## Files",
    "",
    "- `fig3_wing_amplitude_<convention>`: max |wing| and max |rotor| against speed, every formulation, up (solid) and down (dashed).",
    "- `fig4_orbits_<formulation>_paper`: rotor (blue) and stator (green) orbits overlaid at 0.4, 0.5, ..., 2.0, "
    "with the phase-0 points and the clearance circle, like the paper's Figs. 4-5 "
    "(paper damping convention; the modal-convention orbits are in `data/orbits_*_modal.nc`).",
    "- `fig6_rotor_spectrum_map_<convention>`, `fig7_stator_spectrum_map_<convention>`: full-spectrum maps over speed.",
    "- `sweep_<formulation>_<convention>`: up/down amplitudes, contact fraction and regime strip;"
    " `sweep_<formulation>_<convention>_anisotropic`: the same with the anisotropic rotor.",
    "- `data/*.nc`: the sweeps and orbit grids behind the figures (open with xarray; the config is in `config_toml`).",
    "",
)
