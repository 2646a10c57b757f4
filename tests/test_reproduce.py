"""`rubdyn reproduce --quick` as a user runs it (every figure, the data behind it, the report's
verdicts checked against that data), and the verdict helpers on small synthetic datasets."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
import xarray as xr

from rubdyn.analysis import reproduce as rep

FORMULATIONS = ("paper", "coupled", "rotor-stator")
CONVENTIONS = ("paper", "modal")
VERDICTS = ("reproduced", "differs", "contradicted", "not testable in the paper's model")
COLUMNS = {"paper": 3, "coupled": 4, "rotor-stator": 5}  # table columns after "#", statement, verdict
REACH = 2  # grid steps: a runaway band this close to a quoted peak makes it unbounded


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory, cli):
    """`rubdyn reproduce --quick` as documented, once for the whole module."""
    out = tmp_path_factory.mktemp("repro")
    res = cli("reproduce", "--quick", "--out", out)
    assert res.returncode == 0, res.stderr[-3000:]
    return out


def _open(reproduction, name: str) -> xr.Dataset:
    return xr.open_dataset(reproduction / "data" / f"{name}.nc", engine="h5netcdf")


def _tables(text: str) -> dict[str, dict[int, list[str]]]:
    """``{convention: {statement number: cells}}`` of the report's verdict tables."""
    tables: dict[str, dict[int, list[str]]] = {}
    convention = None
    for line in text.splitlines():
        if line.startswith("## Stator damping convention: `"):
            convention = line.split("`")[1]
            tables[convention] = {}
        elif convention is not None and line.startswith("| ") and line.split("|")[1].strip().isdigit():
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            tables[convention][int(cells[0])] = cells
    return tables


def _runaway_speeds(ds: xr.Dataset) -> np.ndarray:
    return ds.speed.values[(ds.regime.values == "runaway").any(axis=0)]


def test_every_figure_is_written(reproduction) -> None:
    names = []
    for conv in CONVENTIONS:
        names += [f"fig3_wing_amplitude_{conv}", f"fig6_rotor_spectrum_map_{conv}", f"fig7_stator_spectrum_map_{conv}"]
        names += [f"sweep_{f}_{conv}" for f in FORMULATIONS]
        names += [f"sweep_{f}_{conv}_anisotropic" for f in ("coupled", "rotor-stator")]
    names += [f"fig4_orbits_{f}_paper" for f in FORMULATIONS]
    for name in names:
        for suffix in (".png", ".pdf"):
            path = reproduction / f"{name}{suffix}"
            assert path.stat().st_size > 5_000, path


def test_data_behind_the_figures(reproduction) -> None:
    for f in FORMULATIONS:
        for conv in CONVENTIONS:
            sw = _open(reproduction, f"sweep_{f}_{conv}")
            assert sw.attrs["formulation"] == f
            assert f'damping_convention = "{conv}"' in sw.attrs["config_toml"]
            assert list(sw.direction.values) == ["up", "down"]
            assert "rotor_spectrum" in sw
            orb = _open(reproduction, f"orbits_{f}_{conv}")
            np.testing.assert_allclose(orb.speed.values, np.round(np.arange(0.4, 2.0001, 0.1), 10))


def test_anisotropic_sweeps_are_the_anisotropic_rotor(reproduction) -> None:
    for f in ("coupled", "rotor-stator"):
        for conv in CONVENTIONS:
            cfg = tomllib.loads(_open(reproduction, f"sweep_{f}_{conv}_anisotropic").attrs["config_toml"])
            assert cfg["formulation"] == f and cfg["stator"]["damping_convention"] == conv
            assert cfg["rotor"]["stiffness_xy"] == [0.8, 1.2]


def test_report_has_a_summary_and_one_verdict_per_statement(reproduction) -> None:
    text = (reproduction / "report.md").read_text()
    summary = text.split("## Summary", 1)[1].split("\n## ", 1)[0]
    tables = _tables(text)
    assert set(tables) == set(CONVENTIONS)
    for conv in CONVENTIONS:
        assert sorted(tables[conv]) == list(range(1, 9)), conv
        verdicts = []
        for number, cells in tables[conv].items():
            assert len(cells) == 7, (conv, number, cells)
            assert cells[2].strip("*") in VERDICTS, (conv, number, cells[2])
            assert cells[6], (conv, number)  # a reason
            verdicts.append(cells[2].strip("*"))
        # the summary's counts are the table's
        line = next(x for x in summary.splitlines() if f"Stator damping `{conv}`" in x)
        for verdict, label in zip(VERDICTS, ("reproduced", "differ", "contradicted", VERDICTS[3])):
            assert f"{verdicts.count(verdict)} {label}" in line, (line, verdict)
    # the hysteresis remark is a note below the table, not a statement
    assert "(up/down differ" not in text
    assert "Note (not a statement of the paper)" in text


def test_chaos_section_is_the_sweeps_exponents(reproduction) -> None:
    """The report's chaos table: per convention and formulation, the largest exponent of the chaotic points
    of the sweep file, and its speed (docs/theory.md §7)."""
    text = (reproduction / "report.md").read_text()
    section = text.split("## Chaos: where the largest Lyapunov exponent is positive", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        if line.startswith("| `"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            rows[(cells[0].strip("`"), cells[1].strip("`"))] = cells
    for conv in CONVENTIONS:
        for f in FORMULATIONS:
            sw = _open(reproduction, f"sweep_{f}_{conv}")
            chaotic = sw.regime.values == "chaotic"
            cells = rows[(conv, f)]
            if not chaotic.any():
                assert cells[2] == "none" and cells[3] == "none", cells
                continue
            lam = np.where(chaotic, sw.lyapunov.values, -np.inf)
            j, i = np.unravel_index(int(np.argmax(lam)), lam.shape)
            assert np.all(sw.lyapunov.values[chaotic] > 0)
            assert cells[3] == f"{lam[j, i]:.3g} at {sw.speed.values[i]:.3g}", cells
            assert cells[4] == str(int((sw.regime.values == "quasi-periodic").sum())), cells


def _quoted(cell: str, speed: float, value: float, runaway: bool) -> bool:
    if runaway:
        return "UNBOUNDED" in cell
    return f"peak at {speed:.3g} (max {value:.3g})" in cell


def test_quoted_peaks_are_unbounded_where_the_response_runs_away(reproduction) -> None:
    """Each quoted maximum, found again from the data files: UNBOUNDED if runaway lies next to it, else its value."""
    tables = _tables((reproduction / "report.md").read_text())
    quoted = [  # statement, column, data file, variable, part of the cell
        (1, "paper", "sweep_paper_{}", "wing_max", 0),
        (1, "coupled", "sweep_coupled_{}", "wing_max", 0),
        (3, "paper", "sweep_paper_{}", "rotor_rel_max", 0),
        (3, "coupled", "sweep_coupled_{}", "rotor_rel_max", 0),
        (3, "rotor-stator", "sweep_rotor-stator_{}", "rotor_max", 0),
        (8, "coupled", "sweep_coupled_{}", "rotor_rel_max", 0),
        (8, "coupled", "sweep_coupled_{}_anisotropic", "rotor_rel_max", 1),
        (8, "rotor-stator", "sweep_rotor-stator_{}", "rotor_max", 0),
        (8, "rotor-stator", "sweep_rotor-stator_{}_anisotropic", "rotor_max", 1),
    ]
    unbounded = 0
    for conv in CONVENTIONS:
        for number, column, name, var, part in quoted:
            ds = _open(reproduction, name.format(conv))
            values = np.fmax.reduce(ds[var].values, axis=0)
            speed = ds.speed.values[int(np.nanargmax(values))]
            step = float(ds.speed.values[1] - ds.speed.values[0])
            runaway = bool((np.abs(_runaway_speeds(ds) - speed) <= REACH * step + 1e-9).any())
            cell = tables[conv][number][COLUMNS[column]].split("k_x, k_y")[part]
            assert _quoted(cell, speed, np.nanmax(values), runaway), (conv, number, column, part, cell)
            unbounded += runaway
            if number == 3 and column == "rotor-stator" and runaway:
                assert "runs away" in tables[conv][3][6]  # the verdict's reason says so too
    # the quick grid has runaway next to quoted peaks (modal convention): the check above is not vacuous
    assert unbounded >= 1


def test_undamped_paper_wing_peak_says_so(reproduction) -> None:
    tables = _tables((reproduction / "report.md").read_text())
    sw = _open(reproduction, "sweep_paper_paper")
    wing = np.nanmax(sw.wing_max.values, axis=0)
    peak = sw.speed.values[int(np.nanargmax(wing))]
    cell = tables["paper"][1][COLUMNS["paper"]]
    assert f"peak at {peak:.3g} (max {np.nanmax(wing):.3g})" in cell
    assert "undamped: the peak value is set by the speed grid" in cell
    # the wing peak sits at the wing's own frequency sqrt(kappa_w/gamma_w) = 1/1.370, within the quick grid's step
    assert abs(peak - math.sqrt(1.6 / 3.0)) <= 0.05 + 1e-9
    assert tables["paper"][2][2] == "**contradicted**"


def test_contact_ranges_are_intervals_with_their_gaps(reproduction) -> None:
    tables = _tables((reproduction / "report.md").read_text())
    gaps = 0
    for conv in CONVENTIONS:
        for f in FORMULATIONS:
            ds = _open(reproduction, f"sweep_{f}_{conv}")
            touching = (ds.contact_fraction.fillna(0).values > 0).any(axis=0) | (ds.regime.values == "runaway").any(
                axis=0
            )
            speeds = ds.speed.values[touching]
            step = float(ds.speed.values[1] - ds.speed.values[0])
            breaks = np.flatnonzero(np.diff(speeds) > 1.5 * step)
            starts = np.r_[speeds[0], speeds[breaks + 1]]
            ends = np.r_[speeds[breaks], speeds[-1]]
            expected = ", ".join(f"{a:.3g}-{b:.3g}" if a != b else f"{a:.3g}" for a, b in zip(starts, ends))
            cell = tables[conv][4][COLUMNS[f]]
            assert cell.startswith(expected + " ("), (conv, f, cell, expected)
            gaps += len(breaks)
    assert gaps >= 1  # the coupled contact range has a gap on this grid


def test_no_wing_cells_do_not_speak_of_the_wing(reproduction) -> None:
    for conv, table in _tables((reproduction / "report.md").read_text()).items():
        for number, cells in table.items():
            cell = cells[COLUMNS["rotor-stator"]]
            assert "rel. to wing" not in cell and "relative to the wing" not in cell, (conv, number, cell)


def test_report_explains_the_length_unit(reproduction) -> None:
    text = (reproduction / "report.md").read_text()
    assert "h = 2" in text and "mm" in text


# --- the verdict helpers on synthetic data -----------------------------------------------------------

STEP = 0.01
SPEEDS = np.round(np.arange(1.0, 1.2 + STEP / 2, STEP), 10)


def _sweep(values, regimes=None, contact=None, var="rotor_max", exponent=0.1) -> xr.Dataset:
    """A two-direction sweep with the same ``values``, ``regimes`` and ``contact`` fractions up and down;
    the Lyapunov exponent is ``exponent`` at chaotic points, NaN elsewhere."""
    values = np.asarray(values, dtype=float)
    regimes = np.asarray(regimes if regimes is not None else ["periodic-partial-rub"] * values.size)
    contact = np.asarray(contact if contact is not None else np.ones(values.size) * 0.5)
    lyapunov = np.where(regimes == "chaotic", exponent, np.nan)
    data = {
        "lyapunov": (("direction", "speed"), np.vstack([lyapunov, lyapunov])),
        var: (("direction", "speed"), np.vstack([values, values])),
        "regime": (("direction", "speed"), np.vstack([regimes, regimes])),
        "contact_fraction": (("direction", "speed"), np.vstack([contact, contact])),
    }
    return xr.Dataset(data, coords={"direction": ["up", "down"], "speed": SPEEDS[: values.size]})


def _bump(centre: float, height: float = 5.0) -> np.ndarray:
    return 1.0 + height * np.exp(-(((SPEEDS - centre) / 0.03) ** 2))


def _runaway_at(values: np.ndarray, speeds: list[float]):
    regimes = np.array(["periodic-partial-rub"] * values.size, dtype=object)
    values = values.copy()
    for s in speeds:
        i = int(np.argmin(np.abs(SPEEDS - s)))
        regimes[i] = "runaway"
        values[i] = np.nan
    return values, regimes


def test_peak_next_to_a_runaway_band_is_unbounded() -> None:
    values, regimes = _runaway_at(_bump(1.10), [1.12, 1.13, 1.14])
    peak = rep._peak(_sweep(values, regimes), "rotor_max")
    assert peak.speed == pytest.approx(1.10)
    assert peak.unbounded and peak.runaway == ((1.12, 1.14),)
    text = peak.text()
    assert "UNBOUNDED" in text and "1.12-1.14" in text and "max 6" not in text


def test_runaway_inside_the_peak_is_unbounded() -> None:
    values, regimes = _runaway_at(_bump(1.10), [1.10])
    peak = rep._peak(_sweep(values, regimes), "rotor_max")
    assert peak.unbounded and peak.runaway == ((1.10, 1.10),)


def test_runaway_far_from_the_peak_leaves_it_bounded_but_is_named() -> None:
    # three grid steps away: beyond the reach of two
    values, regimes = _runaway_at(_bump(1.05), [1.08, 1.19])
    peak = rep._peak(_sweep(values, regimes), "rotor_max")
    assert not peak.unbounded
    assert peak.elsewhere == ((1.08, 1.08), (1.19, 1.19))
    text = peak.text()
    assert text.startswith(f"peak at 1.05 (max {np.nanmax(values):.3g})")
    assert "UNBOUNDED" not in text and "also runs away over 1.08, 1.19" in text


def test_undamped_peak_says_its_value_is_the_grid_s() -> None:
    text = rep._peak(_sweep(_bump(1.1)), "rotor_max", undamped=True).text()
    assert "undamped: the peak value is set by the speed grid" in text


def test_contact_range_with_a_gap_is_two_intervals() -> None:
    contact = np.where((SPEEDS > 1.035) & (SPEEDS < 1.085), 0.0, 0.3)
    c = rep._contact(_sweep(np.ones(SPEEDS.size), contact=contact))
    assert c.intervals == ((1.0, 1.03), (1.09, 1.2))
    assert c.text().startswith("1-1.03, 1.09-1.2 (")
    assert c.length == pytest.approx((SPEEDS.size - 5) * STEP)


def test_contact_reading_wider_same_and_lower_start() -> None:
    base = np.where(SPEEDS >= 1.1, 0.5, 0.0)
    without = _sweep(np.ones(SPEEDS.size), contact=base)
    assert rep.contact_reading(without, without)[:2] == ("contradicted", False)
    wider = _sweep(np.ones(SPEEDS.size), contact=np.where(SPEEDS >= 1.05, 0.5, 0.0))
    assert rep.contact_reading(wider, without)[:2] == ("reproduced", True)
    # starts lower but with a gap that leaves less contact in all: differs, and the gap is named
    gapped = _sweep(np.ones(SPEEDS.size), contact=np.where((SPEEDS < 1.025) | (SPEEDS > 1.135), 0.5, 0.0))
    verdict, effect, reason = rep.contact_reading(gapped, without)
    assert (verdict, effect) == ("differs", True)
    assert "no contact over 1.03-1.13" in reason


def test_regime_reading_on_where_and_how_strongly_chaos_occurs() -> None:
    n = SPEEDS.size
    plain = ["periodic-partial-rub"] * (n - 2) + ["quasi-periodic"] * 2
    without = _sweep(np.ones(n), plain)
    assert rep.regime_reading(without, without)[:2] == ("reproduced", False)
    chaotic = ["periodic-partial-rub"] * (n - 3) + ["chaotic"] * 3
    verdict, effect, reason = rep.regime_reading(_sweep(np.ones(n), chaotic), without)
    assert (verdict, effect) == ("contradicted", True) and "new regimes: chaotic" in reason
    assert "chaos over 1.18-1.2 (0.03 of speed) with the wing against none without" in reason
    assert "largest exponent 0.1 at 1.18 against none" in reason
    # chaos on both sides, over the same speeds and as strong: nothing new
    assert rep.regime_reading(_sweep(np.ones(n), chaotic), _sweep(np.ones(n), chaotic))[:2] == ("reproduced", False)
    # ... over markedly more speed, or markedly stronger (a larger exponent): new behaviour
    wide = ["periodic-partial-rub"] * (n - 12) + ["chaotic"] * 12
    assert rep.regime_reading(_sweep(np.ones(n), wide), _sweep(np.ones(n), chaotic))[:2] == ("contradicted", True)
    strong = rep.regime_reading(_sweep(np.ones(n), chaotic, exponent=0.3), _sweep(np.ones(n), chaotic))
    assert strong[:2] == ("contradicted", True) and "largest exponent 0.3 at 1.18 against 0.1 at 1.18" in strong[2]
    # a failed point is no behaviour of the rotor, nor is an undetermined one
    failed = ["periodic-partial-rub"] * (n - 3) + ["quasi-periodic"] * 2 + ["failed"]
    assert rep.regime_reading(_sweep(np.ones(n), failed), without)[:2] == ("reproduced", False)
    unsure = ["periodic-partial-rub"] * (n - 3) + ["quasi-periodic"] * 2 + ["undetermined"]
    assert rep.regime_reading(_sweep(np.ones(n), unsure), without)[:2] == ("reproduced", False)


def test_anisotropy_reading() -> None:
    var = rep.ANISOTROPY_VAR
    iso = _sweep(_bump(1.15), var=var)
    assert rep.anisotropy_reading(iso, _sweep(_bump(1.10, 7.0), var=var))[0] == "reproduced"
    assert rep.anisotropy_reading(iso, _sweep(_bump(1.10, 5.0), var=var))[0] == "differs"
    assert rep.anisotropy_reading(iso, _sweep(_bump(1.15), var=var))[0] == "contradicted"
    # running away next to the peak counts as larger than any bounded maximum
    values, regimes = _runaway_at(_bump(1.15), [1.16, 1.17])
    verdict, reason = rep.anisotropy_reading(_sweep(_bump(1.05), var=var), _sweep(values, regimes, var=var))
    assert "runs away against bounded" in reason and verdict == "differs"
    # both run away: the wider runaway band, starting lower, is larger at lower speed
    v_iso, r_iso = _runaway_at(_bump(1.15), [1.15, 1.16])
    v_aniso, r_aniso = _runaway_at(_bump(1.10), [1.08, 1.09, 1.10, 1.11])
    verdict, reason = rep.anisotropy_reading(_sweep(v_iso, r_iso, var=var), _sweep(v_aniso, r_aniso, var=var))
    assert verdict == "reproduced" and "runaway from 1.08 against runaway from 1.15" in reason


def test_orbit_jump_and_interior_maximum() -> None:
    speeds = np.round(np.arange(0.4, 2.0001, 0.1), 10)

    def orbits(amplitudes):
        return xr.Dataset(
            {
                "rotor_max": (("direction", "speed"), np.asarray(amplitudes, dtype=float)[None, :]),
                "regime": (("direction", "speed"), np.array(["periodic-partial-rub"] * speeds.size)[None, :]),
            },
            coords={"direction": ["up"], "speed": speeds},
        )

    rising = np.linspace(1.0, 3.0, speeds.size)
    rising[2] = 0.3  # a dip at 0.6, a jump x4.6 to 0.7, then a steady rise: no interior maximum
    j = rep._jump(orbits(rising))
    assert j.jumps and j.largest_step == pytest.approx(rising[3] / 0.3) and not j.interior
    peaked = 1.0 + np.exp(-(((speeds - 1.3) / 0.2) ** 2))
    j = rep._jump(orbits(peaked))
    assert not j.jumps and j.interior and j.peak.speed == pytest.approx(1.3)
