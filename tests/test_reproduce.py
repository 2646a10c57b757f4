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
VERDICTS = (
    "reproduced",
    "differs",
    "contradicted",
    "not testable in the paper's model",
    "not distinguishable at this resolution",
)
LABELS = ("reproduced", "differ", "contradicted", VERDICTS[3], VERDICTS[4])  # as counted in the summary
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


def _members(reproduction, name: str) -> xr.Dataset:
    """The ensemble of perturbed starts behind the report's numbers for the sweep ``name``."""
    return _open(reproduction, f"members_{name}")


def _runaway_speeds(ds: xr.Dataset) -> np.ndarray:
    """Speeds where some start of some direction ran away."""
    runaway = ds.regime.values == "runaway"
    return ds.speed.values[runaway.reshape(-1, runaway.shape[-1]).any(axis=0)]


def _ensemble_envelope(ds: xr.Dataset, var: str) -> np.ndarray:
    """Per speed: the mean over the starts (with a bounded value) of the max over the directions."""
    per_member = np.fmax.reduce(ds[var].values, axis=1)
    with np.errstate(invalid="ignore"):
        return np.nanmean(np.where(np.isfinite(per_member), per_member, np.nan), axis=0)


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
        for verdict, label in zip(VERDICTS, LABELS):
            assert f"{verdicts.count(verdict)} {label}" in line, (line, verdict)
    # the hysteresis remark is a note below the table, not a statement
    assert "(up/down differ" not in text
    assert "Note (not a statement of the paper)" in text


def test_chaos_section_is_the_sweeps_exponents(reproduction) -> None:
    """The report's chaos table: per convention and formulation, the largest ensemble-mean exponent of the
    chaotic points of the members file, and its speed (docs/theory.md §7, §7.3)."""
    import warnings

    text = (reproduction / "report.md").read_text()
    section = text.split("## Chaos: where the largest Lyapunov exponent is positive", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        if line.startswith("| `"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            rows[(cells[0].strip("`"), cells[1].strip("`"))] = cells
    for conv in CONVENTIONS:
        for f in FORMULATIONS:
            ens = _members(reproduction, f"sweep_{f}_{conv}")
            chaotic = ens.regime.values == "chaotic"
            cells = rows[(conv, f)]
            if not chaotic.any():
                assert cells[2] == "none" and cells[3] == "none", cells
                continue
            assert np.all(ens.lyapunov.values[chaotic] > 0)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # points chaotic in no start
                mean = np.nanmean(np.where(chaotic, ens.lyapunov.values, np.nan), axis=0)
            j, i = np.unravel_index(int(np.nanargmax(mean)), mean.shape)
            assert cells[3].startswith(f"{mean[j, i]:.3g}") and cells[3].endswith(f"at {ens.speed.values[i]:.3g}")
            agree = (ens.regime.values == ens.regime.values[:1]).all(axis=0)
            quasi = int((agree & (ens.regime.values[0] == "quasi-periodic")).sum())
            assert cells[4] == str(quasi), cells
            assert cells[6] == str(int((~agree).sum())), cells


def _quoted(cell: str, speed: float, value: float, runaway: bool) -> bool:
    if runaway:
        return "UNBOUNDED" in cell
    return f"peak at {speed:.3g} (max {value:.3g}" in cell


def test_quoted_peaks_are_unbounded_where_the_response_runs_away(reproduction) -> None:
    """Each quoted maximum, found again from the members files: UNBOUNDED if some start runs away next to it,
    else the ensemble mean of its starts' maxima."""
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
            ds = _members(reproduction, name.format(conv))
            values = _ensemble_envelope(ds, var)
            speed = ds.speed.values[int(np.nanargmax(values))]
            step = float(ds.speed.values[1] - ds.speed.values[0])
            runaway = bool((np.abs(_runaway_speeds(ds) - speed) <= REACH * step + 1e-9).any())
            cell = tables[conv][number][COLUMNS[column]].split("k_x, k_y")[part]
            assert _quoted(cell, speed, np.nanmax(values), runaway), (conv, number, column, part, cell)
            unbounded += runaway
            if number == 3 and column == "rotor-stator" and runaway:
                assert "run away" in tables[conv][3][6] or "runs away" in tables[conv][3][6]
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
            ds = _members(reproduction, f"sweep_{f}_{conv}")
            contact = ds.contact_fraction.fillna(0).values > 0
            touching = contact.reshape(-1, contact.shape[-1]).any(axis=0)
            speeds = np.union1d(ds.speed.values[touching], _runaway_speeds(ds))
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
    assert "UNBOUNDED" not in text and "also runs away (dry whip) over 1.08, 1.19" in text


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
    assert j.jumps and j.largest_step.value == pytest.approx(rising[3] / 0.3) and not j.interior
    peaked = 1.0 + np.exp(-(((speeds - 1.3) / 0.2) ** 2))
    j = rep._jump(orbits(peaked))
    assert not j.jumps and j.interior and j.peak.speed == pytest.approx(1.3)


def test_comparisons_are_decided_only_beyond_the_spreads() -> None:
    a, b = rep.Spread(10.0, 1.0), rep.Spread(7.0, 1.0)
    assert rep._exceeds(a, b) is True and rep._exceeds(b, a) is False
    assert rep._exceeds(rep.Spread(8.5, 1.0), b) is None  # 7.5 < 8.0: the spreads overlap
    assert rep._exceeds(a, b, ratio=1.2) is None  # 9 against 9.6
    assert rep._exceeds(rep.Spread(math.nan), b) is None
    assert rep._by_parts(True, True) == "reproduced" and rep._by_parts(False, False) == "contradicted"
    assert rep._by_parts(True, False) == "differs" and rep._by_parts(True, None) == rep.INDISTINCT
    assert rep._by_parts(None, None) == rep.INDISTINCT


def _ensemble(values_by_member, regimes_by_member) -> xr.Dataset:
    """A two-direction ensemble, up and down the same, on a leading member axis."""
    values = np.asarray(values_by_member, dtype=float)
    regimes = np.asarray(regimes_by_member)
    both = lambda a: np.stack([a, a], axis=1)  # noqa: E731 - (member, speed) -> (member, direction, speed)
    data = {
        "rotor_max": (("member", "direction", "speed"), both(values)),
        "regime": (("member", "direction", "speed"), both(regimes)),
        "contact_fraction": (("member", "direction", "speed"), both(np.full(values.shape, 0.5))),
    }
    coords = {"member": np.arange(values.shape[0]), "direction": ["up", "down"], "speed": SPEEDS[: values.shape[1]]}
    return xr.Dataset(data, coords=coords)


def test_runaway_in_some_starts_is_said_with_its_count() -> None:
    n = SPEEDS.size
    plain = np.array(["periodic-partial-rub"] * n, dtype=object)
    regimes = np.array([plain.copy() for _ in range(3)])
    values = np.array([_bump(1.05) for _ in range(3)])
    regimes[:, 15] = "runaway"  # 1.15 in every start
    regimes[1, 16] = "runaway"  # 1.16 in one start of three
    values[:, 15] = np.nan
    values[1, 16] = np.nan
    ds = _ensemble(values, regimes)
    assert rep.runaway_text(ds) == "runs away (dry whip) over 1.15 and may run away over 1.16 (1 of 3 starts)"
    np.testing.assert_allclose(rep._sure_runaway_speeds(ds), [1.15])
    np.testing.assert_allclose(rep._runaway_speeds(ds), [1.15, 1.16])


def test_a_peak_on_a_spread_says_where_it_is_as_high() -> None:
    n = SPEEDS.size
    values = np.array([_bump(1.10) for _ in range(3)])
    values[:, 8] = values[:, 10] - 0.05 + np.array([-0.2, 0.0, 0.2])  # 1.08: as high within its spread
    peak = rep._peak(_ensemble(values, [["chaotic"] * n] * 3), "rotor_max")
    assert peak.speed == pytest.approx(1.10) and peak.around == pytest.approx((1.08, 1.10))
    assert "as high within the spread over 1.08-1.1" in peak.text()
    # near a speed: decided only where the whole location (half a step either side) is or is not near it
    assert rep._near(peak, 1.10, STEP) is True
    assert rep._near(peak, 1.20, STEP) is False
    assert rep._near(peak, 1.13, STEP) is None  # 1.105 is within 0.05 of it, 1.075 is not


@pytest.mark.slow
def test_verdicts_hold_when_every_start_is_perturbed(tmp_path) -> None:
    """The quick grid with the full run's ensembles (five starts), and again with every start moved by a
    relative 1e-12: the same verdict words, contact ranges and up/down differences, the same settled peaks
    (docs/theory.md §7.3). The quick run's own ensembles of three are a smoke test, not for conclusions."""
    members = rep.ENSEMBLE_MEMBERS
    plain = rep.reproduce(tmp_path / "plain", quick=True, _members=members)
    files = rep.reproduce(tmp_path / "moved", quick=True, _perturbation=1e-12, _members=members)
    assert files[-1].name == "report.md" and plain[-1].name == "report.md"
    before = plain[-1].read_text()
    after = files[-1].read_text()
    a, b = _tables(before), _tables(after)
    for conv in CONVENTIONS:
        for number in range(1, 9):
            assert a[conv][number][2] == b[conv][number][2], (conv, number, a[conv][number], b[conv][number])
        for f in FORMULATIONS:
            assert a[conv][4][COLUMNS[f]] == b[conv][4][COLUMNS[f]], (conv, f)
        assert a[conv][1][COLUMNS["paper"]].split(";")[0] == b[conv][1][COLUMNS["paper"]].split(";")[0]

    def summary(text: str) -> list[str]:
        return [x for x in text.splitlines() if x.startswith(("- Stator damping", "Note (not a statement"))]

    assert summary(before) == summary(after)
