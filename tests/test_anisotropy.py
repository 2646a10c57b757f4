"""Anisotropic supports (docs/theory.md §12): per-axis stiffness and damping factors of rotor and stator.

Oracles, all independent of `rubdyn.model.system`'s matrices: the per-axis closed
forms written here from docs/theory.md §2 (with ``k_r -> kx k_r`` in x and
``ky k_r`` in y, the same for ``c_r``, ``k_s``, ``c_s``; the wing couples
with the y supports only), `oracles.reference.reference_rhs` under scipy's
DOP853, and harmonic balance against time integration.
"""

from __future__ import annotations

import cmath
import math
import tomllib

import numpy as np
import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import rubdyn
from oracles.common import EXAMPLES, FAR, SHORT, relative_errors, states
from oracles.hb_oracles import coupled_matrices, stator_damping
from oracles.reference import reference_rhs
from rubdyn import model
from rubdyn.config.schema import config_from_dict
from rubdyn.errors import ConfigError
from rubdyn.hb import problem as hb

# strongly anisotropic supports: rotor soft in x, stator soft in y, dampers unequal
ANISO = dict(
    rotor=dict(stiffness_xy=(0.8, 1.25), damping_xy=(0.7, 1.3)),
    stator=dict(stiffness_xy=(1.3, 0.7), damping_xy=(1.5, 0.6)),
)
ZR, ZS, GM, GK, GW, KW = 0.05, 0.05, 0.5, 2.0, 3.0, 1.6  # Table 1
FACTOR_FIELDS = [
    ("rotor", "stiffness_xy"),
    ("rotor", "damping_xy"),
    ("stator", "stiffness_xy"),
    ("stator", "damping_xy"),
]


# --------------------------------------------------------------------------
# per-axis closed forms, written by hand
# --------------------------------------------------------------------------


def oscillator_root(m, c, k):
    """The root with Im >= 0 of m s^2 + c s + k = 0 (one underdamped DOF on its support)."""
    return (-c + cmath.sqrt(c * c - 4.0 * m * k)) / (2 * m)


def axis_supports(axis, factors=ANISO, convention="paper"):
    """(k_r, c_r, k_s, c_s) of one axis (0: x, 1: y): the nominal values times the factors."""
    rot, sta = factors.get("rotor", {}), factors.get("stator", {})
    kr = 1.0 * rot.get("stiffness_xy", (1.0, 1.0))[axis]
    cr = 2 * ZR * rot.get("damping_xy", (1.0, 1.0))[axis]
    ks = GK * sta.get("stiffness_xy", (1.0, 1.0))[axis]
    cs = stator_damping(ZS, GK, GM, convention) * sta.get("damping_xy", (1.0, 1.0))[axis]
    return kr, cr, ks, cs


def expected_eigenvalues(formulation, factors=ANISO, cw=0.0, convention="paper"):
    """Eigenvalues (Im >= 0) without contact, by hand per axis.

    x axis (every formulation): rotor and stator on their own supports,
    ``x'' + c_x x' + k_x x = 0``. y axis: the same in ``rotor-stator``; in
    ``paper`` the same for ``u = y - w`` plus the free wing
    ``gw w'' + cw w' + kw w = 0``; in ``coupled`` the 3-DOF problem (y_r, y_s, w)
    of the coupled equations (docs/theory.md §2.3) with the y supports.
    """
    kxr, cxr, kxs, cxs = axis_supports(0, factors, convention)
    kyr, cyr, kys, cys = axis_supports(1, factors, convention)
    lam = [oscillator_root(1.0, cxr, kxr), oscillator_root(GM, cxs, kxs)]
    if formulation in ("rotor-stator", "paper"):
        lam += [oscillator_root(1.0, cyr, kyr), oscillator_root(GM, cys, kys)]
        if formulation == "paper":
            lam.append(oscillator_root(GW, cw, KW))
        return np.array(lam)
    # coupled y: m_r y_r'' + c(y_r' - w') + k(y_r - w) = 0, the same for the stator,
    # m_w w'' + c_w w' + k_w w = c_r(y_r' - w') + k_r(y_r - w) + c_s(y_s' - w') + k_s(y_s - w)
    M = np.diag([1.0, GM, GW])
    C = np.array([[cyr, 0, -cyr], [0, cys, -cys], [-cyr, -cys, cw + cyr + cys]])
    K = np.array([[kyr, 0, -kyr], [0, kys, -kys], [-kyr, -kys, KW + kyr + kys]])
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    ly = np.linalg.eigvals(A)
    return np.concatenate([lam, ly[ly.imag >= 0]])


def assert_same_eigenvalues(ds, lam, rtol=1e-10):
    got = np.sort_complex(ds.growth_rate.values + 1j * ds.damped_frequency.values)
    want = np.sort_complex(lam)
    assert got.size == want.size
    assert np.abs(got - want).max() < rtol * np.abs(want).max(), (got, want)
    np.testing.assert_allclose(np.sort(ds.natural_frequency.values), np.sort(np.abs(lam)), rtol=rtol)


@pytest.mark.parametrize("formulation", ["rotor-stator", "paper", "coupled"])
@pytest.mark.parametrize("convention", ["paper", "modal"])
def test_modes_match_per_axis_closed_forms(formulation, convention):
    cw = 2 * 0.02 * math.sqrt(KW * GW)
    cfg = rubdyn.Config(
        formulation=formulation,
        contact=dict(clearance=FAR),
        wing=dict(zeta=0.02),
        rotor=ANISO["rotor"],
        stator={**ANISO["stator"], "damping_convention": convention},
    )
    ds = rubdyn.modes(cfg)
    assert_same_eigenvalues(ds, expected_eigenvalues(formulation, cw=cw, convention=convention))
    # no two modes share an eigenvalue, and without gyroscopic terms x and y do not mix:
    # every mode moves each plane along a line
    assert set(ds.whirl.values) == {"planar"}
    np.testing.assert_allclose(ds.forward_fraction.values, 0.5, atol=1e-9)


def test_rotor_frequencies_are_sqrt_of_the_factors():
    """Normalisation stays on the nominal k_r: an undamped rotor on (0.8, 1.2) has sqrt(0.8), sqrt(1.2)."""
    cfg = rubdyn.Config(formulation="rotor-stator", rotor=dict(zeta=0.0, stiffness_xy=(0.8, 1.2)))
    ds = rubdyn.modes(cfg)
    rotor = ds.natural_frequency.values[[d.startswith("rotor") for d in ds.dominant_dof.values]]
    np.testing.assert_allclose(np.sort(rotor), [math.sqrt(0.8), math.sqrt(1.2)], rtol=1e-13)


# --------------------------------------------------------------------------
# whirl direction of the linear modes
# --------------------------------------------------------------------------


@pytest.mark.parametrize("formulation", ["rotor-stator", "paper"])
def test_isotropic_pair_is_one_forward_one_backward(formulation):
    ds = rubdyn.modes(rubdyn.Config(formulation=formulation))
    wn, whirl, fwd = ds.natural_frequency.values, ds.whirl.values, ds.forward_fraction.values
    for w in (1.0, math.sqrt(GK / GM)):  # the isotropic rotor and stator
        pair = np.flatnonzero(np.abs(wn - w) < 1e-10)
        assert pair.size == 2
        assert list(whirl[pair]) == ["forward", "backward"]
        np.testing.assert_allclose(fwd[pair], [1.0, 0.0], atol=1e-12)
    if formulation == "paper":
        wing = np.flatnonzero(np.abs(wn - math.sqrt(KW / GW)) < 1e-10)
        assert wing.size == 1 and whirl[wing[0]] == "planar"  # rotor and stator ride on the vertical wing


def test_circular_combinations_are_modes():
    """The rotated pair still solves (lambda^2 M + lambda C + K) phi = 0, with phi_y = -i phi_x (forward) or +i phi_x."""
    cfg = rubdyn.Config(formulation="rotor-stator")
    M, C, K = model.linear_matrices(cfg)
    lam, vec = np.linalg.eig(model.state_matrix(cfg))
    keep = lam.imag > 0
    lam, phi = lam[keep], vec[:4, keep]
    out = model.circular_modes(lam, phi, np.diag(M))
    for k in range(lam.size):
        v = out[:, k]
        assert np.abs((lam[k] ** 2 * M + lam[k] * C + K) @ v).max() < 1e-12 * np.abs(v).max()
        moving = 0 if abs(v[0]) > abs(v[2]) else 2
        ratio = v[moving + 1] / v[moving]
        assert abs(abs(ratio) - 1.0) < 1e-12 and abs(abs(ratio.imag) - 1.0) < 1e-12
    fraction, planar = model.whirl_fractions(out, np.diag(M), lam)
    assert not planar.any() and sorted(np.round(fraction, 12)) == [0.0, 0.0, 1.0, 1.0]


def test_anisotropic_split():
    """kx != ky splits the rotor pair into an x and a y mode; the isotropic stator keeps its circular pair."""
    cfg = rubdyn.Config(formulation="rotor-stator", rotor=dict(stiffness_xy=(0.8, 1.2)))
    ds = rubdyn.modes(cfg)
    lam = ds.growth_rate.values + 1j * ds.damped_frequency.values
    for kx in (0.8, 1.2):
        want = oscillator_root(1.0, 2 * ZR, kx)
        k = int(np.argmin(np.abs(lam - want)))
        assert abs(lam[k] - want) < 1e-12
        assert ds.whirl.values[k] == "planar" and ds.forward_fraction.values[k] == pytest.approx(0.5, abs=1e-12)
    stator = np.flatnonzero(np.abs(ds.natural_frequency.values - 2.0) < 1e-10)
    assert list(ds.whirl.values[stator]) == ["forward", "backward"]


def test_damping_anisotropy_alone_splits_the_pair():
    """Equal stiffness, unequal dampers: same |lambda| = 1, damping ratios zeta cx and zeta cy, planar."""
    cfg = rubdyn.Config(formulation="rotor-stator", rotor=dict(damping_xy=(0.5, 1.5)))
    ds = rubdyn.modes(cfg)
    rotor = np.flatnonzero(np.abs(ds.natural_frequency.values - 1.0) < 1e-12)
    np.testing.assert_allclose(np.sort(ds.damping_ratio.values[rotor]), [0.5 * ZR, 1.5 * ZR], rtol=1e-12)
    assert set(ds.whirl.values[rotor]) == {"planar"}


@pytest.mark.parametrize("split, expect", [(1e-12, {"forward", "backward"}), (1e-6, {"planar"})])
def test_degeneracy_tolerance(split, expect):
    """A split of 1e-12 (relative eigenvalue gap 5e-13 < 1e-8) is a degenerate pair; 1e-6 is two planar modes."""
    ds = rubdyn.modes(rubdyn.Config(formulation="rotor-stator", rotor=dict(stiffness_xy=(1.0, 1.0 + split))))
    rotor = np.flatnonzero(np.abs(ds.natural_frequency.values - 1.0) < 1e-5)
    assert set(ds.whirl.values[rotor]) == expect


# --------------------------------------------------------------------------
# linear unbalance response: per-axis complex amplitudes, an elliptical orbit
# --------------------------------------------------------------------------


def rotor_amplitudes(speed, factors=ANISO, eps_m=1j):
    """X, Y with x = Re(X e^{i Omega t}), y = Re(Y e^{i Omega t}).

    x'' + c_x x' + k_x x = Re(Omega^2 eps_m e^{i Omega t}),
    y'' + c_y y' + k_y y = Im(Omega^2 eps_m e^{i Omega t}) = Re(-i Omega^2 eps_m e^{i Omega t}).
    """
    kx, cx, _, _ = axis_supports(0, factors)
    ky, cy, _, _ = axis_supports(1, factors)
    X = speed**2 * eps_m / (kx - speed**2 + 1j * cx * speed)
    Y = -1j * speed**2 * eps_m / (ky - speed**2 + 1j * cy * speed)
    return X, Y


def ellipse(X, Y):
    """(semi-major axis, forward share): x + i y = (F/2) e^{i Omega t} + (conj(B)/2) e^{-i Omega t}, F = X + iY, B = X - iY."""
    F, B = abs(X + 1j * Y), abs(X - 1j * Y)
    return (F + B) / 2, F**2 / (F**2 + B**2)


@pytest.mark.parametrize("speed", [0.5, 1.0, 1.6])
def test_linear_unbalance_response_is_the_per_axis_ellipse(speed):
    eps_m = 0.7 * np.exp(0.4j)
    cfg = rubdyn.Config(
        formulation="rotor-stator",
        contact=dict(clearance=FAR),
        rotor={**ANISO["rotor"], "unbalance": (eps_m.real, eps_m.imag)},
        stator=ANISO["stator"],
        solver=dict(
            rtol=1e-10, atol=1e-12, initial="rest", transient_periods=5, max_transient_periods=2000, record_periods=4
        ),
    )
    ds = rubdyn.simulate(cfg, speed)
    assert ds.attrs["status"] == "ok" and ds.attrs["steady_converged"]
    X, Y = rotor_amplitudes(speed, eps_m=eps_m)
    phase = np.exp(1j * speed * ds.time.values)
    scale = max(abs(X), abs(Y))
    assert np.abs(ds.rotor_x.values - (X * phase).real).max() < 1e-6 * scale
    assert np.abs(ds.rotor_y.values - (Y * phase).real).max() < 1e-6 * scale
    semi_major, forward = ellipse(X, Y)
    # the window samples 64 points a period: the sampled max is within (pi/64)^2/2 of the semi-major axis
    assert semi_major * (1 - (math.pi / 64) ** 2 / 2) - 1e-9 <= ds.attrs["rotor_max"] <= semi_major * (1 + 1e-9)
    assert ds.attrs["forward_fraction"] == pytest.approx(forward, abs=1e-6)
    assert ds.attrs["stator_max"] < 1e-12  # no contact: the stator is never loaded
    if speed == 1.0:
        # between the split criticals sqrt(0.8) and sqrt(1.25) the unbalance orbit whirls backward
        assert forward < 0.5 and ds.attrs["whirl_speed"] < 0


# --------------------------------------------------------------------------
# rub: rubdyn against scipy on the independent reference equations
# --------------------------------------------------------------------------


def rub_run(formulation, speed, sections=ANISO):
    cfg = rubdyn.Config(
        formulation=formulation,
        solver=dict(
            initial="rest", rtol=1e-10, atol=1e-12, transient_periods=0, max_transient_periods=0, record_periods=20
        ),
        **sections,
    )
    return cfg, rubdyn.simulate(cfg, speed)


def scipy_states(cfg, speed, ds):
    # scipy steps over the contact kinks without locating them: at rtol 1e-10 its own error on this
    # run is ~3e-6 (against its rtol 1e-12 run), at 1e-12 ~1e-9, well inside TOL
    sol = solve_ivp(
        reference_rhs(cfg, speed),
        (0.0, float(ds.time.values[-1])),
        ds.state_initial.values,
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        t_eval=ds.time.values,
    )
    assert sol.success, sol.message
    return sol.y.T


@pytest.mark.parametrize("formulation", ["rotor-stator", "coupled"])
def test_rub_transient_matches_reference_equations(formulation):
    """20 periods from rest with dozens of contact switches; 1e-6 is 1e4 x the solvers' tolerances."""
    speed = 2.0
    cfg, ds = rub_run(formulation, speed)
    assert ds.attrs["status"] == "ok"
    assert ds.attrs["n_events"] >= 20 and 0 < ds.contact.values.mean() < 1
    ref = scipy_states(cfg, speed, ds)
    err_x, err_v = relative_errors(states(ds), ref)
    assert err_x < 1e-6 and err_v < 1e-6, (err_x, err_v)
    if formulation == "rotor-stator":
        # the comparison sees the axes: the reference with the rotor's x and y stiffness swapped is far off
        swapped = cfg.model_copy(update=dict(rotor=cfg.rotor.model_copy(update=dict(stiffness_xy=(1.25, 0.8)))))
        assert relative_errors(states(ds), scipy_states(swapped, speed, ds))[0] > 1e-2


def test_hb_agrees_with_time_integration_on_anisotropic_rub():
    """A stable period-1 rub orbit (most anisotropic rub speeds are not periodic; 1.8 is).

    HB with 40 harmonics differs from 80 by ~4e-5 of the orbit (the stator's impact
    harmonics), which bounds the orbit tolerance; the time maximum is sampled at
    1024 points a period (relative error < (pi/1024)^2/2 ~ 5e-6).
    """
    cfg = rubdyn.Config(formulation="rotor-stator", **ANISO)
    speed = 1.8
    ds = rubdyn.harmonic_balance(cfg, speed, harmonics=40)
    assert ds.attrs["converged"] and ds.attrs["stability"] == "stable"
    assert 0.02 < ds.attrs["contact_fraction"] < 0.98
    tight = cfg.replace(
        solver=dict(
            rtol=1e-11,
            atol=1e-13,
            samples_per_period=1024,
            record_periods=2,
            steady_tol=1e-9,
            max_transient_periods=40000,
        )
    )
    ti = rubdyn.simulate(tight, speed)  # from the default initial state, independent of HB
    assert ti.attrs["status"] == "ok" and ti.attrs["steady_converged"] and ti.attrs["steady_period_multiple"] == 1
    for key in ("rotor_max", "stator_max"):
        assert ds.attrs[key] == pytest.approx(ti.attrs[key], rel=1e-4), key
    assert ds.attrs["contact_fraction"] == pytest.approx(ti.attrs["contact_fraction"], abs=2.0 / 1024)
    orbit = hb.time_series(ds, samples_per_period=1024, periods=1)
    for name in orbit.data_vars:
        ref = ti[name].values[:1024]
        assert np.abs(orbit[name].values - ref).max() < 2e-4 * np.abs(ref).max(), name
    # an elliptical, not circular, orbit: x and y amplitudes of the rotor differ
    assert abs(np.abs(ti.rotor_x.values).max() / np.abs(ti.rotor_y.values).max() - 1) > 0.05


# --------------------------------------------------------------------------
# sweeps, and defaults unchanged
# --------------------------------------------------------------------------


def test_no_contact_sweep_follows_the_ellipse():
    cfg = rubdyn.Config(formulation="rotor-stator", contact=dict(clearance=FAR), solver=SHORT, **ANISO)
    ds = rubdyn.sweep(cfg, speeds=[0.5, 0.95, 1.0, 1.05, 1.5], direction="up").sel(direction="up")
    for k, speed in enumerate(ds.speed.values):
        semi_major, forward = ellipse(*rotor_amplitudes(speed))
        assert semi_major * (1 - (math.pi / 64) ** 2 / 2) - 1e-9 <= float(ds.rotor_max[k]) <= semi_major * (1 + 1e-6)
        assert float(ds.forward_fraction[k]) == pytest.approx(forward, abs=1e-5)
    assert set(ds.regime.values) == {"no-contact"}


def test_rub_sweep_runs():
    cfg = rubdyn.Config(formulation="rotor-stator", solver=SHORT, **ANISO)
    ds = rubdyn.sweep(cfg, speeds=[1.6, 1.8, 2.0], direction="up").sel(direction="up")
    assert (ds.status.values == "ok").all(), ds.message.values
    assert np.isfinite(ds.rotor_max.values).all()
    assert (ds.contact_fraction.values > 0).all()
    assert "failed" not in set(ds.regime.values)


def test_isotropic_factors_change_nothing():
    explicit = "[rotor]\nstiffness_xy = [1, 1]\ndamping_xy = [1.0, 1.0]\n[stator]\nstiffness_xy = [1.0, 1]\ndamping_xy = [1, 1]\n"
    for formulation in ("rotor-stator", "paper", "coupled"):
        a = model.build(rubdyn.Config(formulation=formulation))
        b = model.build(config_from_dict({**tomllib.loads(explicit), "formulation": formulation}))
        for name in ("M", "C", "K", "lin", "frc", "cin", "stations", "par"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    # and the default coupled matrices are still those written by hand in hb_oracles
    sys_ = model.build(rubdyn.Config())
    for got, want in zip((sys_.M, sys_.C, sys_.K), coupled_matrices()):
        np.testing.assert_allclose(got, want, rtol=1e-15, atol=0)


# --------------------------------------------------------------------------
# CLI and bad input
# --------------------------------------------------------------------------


def test_cli_modes_shows_whirl(cli):
    res = cli("modes", EXAMPLES / "anisotropic.toml")
    assert res.returncode == 0, res.stderr
    assert "whirl" in res.stdout
    for word in ("forward", "backward", "planar", f"{math.sqrt(0.8):.6g}", f"{math.sqrt(1.2):.6g}"):
        assert word in res.stdout, word
    assert "whirl" in cli("modes", "--help").stdout


BAD_VALUES = {
    "zero": [0.0, 1.0],
    "negative": [1.0, -0.5],
    "nan": [math.nan, 1.0],
    "inf": [1.0, math.inf],
    "one": [1.0],
    "three": [1.0, 1.0, 1.0],
    "scalar": 1.0,
    "text": ["a", 1.0],
}


@pytest.mark.parametrize("field", FACTOR_FIELDS, ids=".".join)
@pytest.mark.parametrize("case", sorted(BAD_VALUES))
def test_bad_factor_is_one_line_and_exit_2(field, case, cli, tmp_path):
    section, key = field
    value = BAD_VALUES[case]
    if case == "zero" and key == "damping_xy":
        value = [-1e-300, 1.0]  # zero damping is allowed; the smallest negative is not
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps({section: {key: value}}))
    res = cli("modes", path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and f"{section}.{key}" in lines[0], lines


def test_bad_factor_subprocess(cli_process, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[stator]\nstiffness_xy = [0.0, 1.0]\n")
    res = cli_process("modes", path)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "stator.stiffness_xy" in lines[0] and "> 0" in lines[0]


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=80, deadline=None)
@given(field=st.sampled_from(FACTOR_FIELDS), x=finite, y=finite)
def test_factor_bounds(field, x, y):
    section, key = field
    data = {section: {key: [x, y]}}
    ok = (x > 0 and y > 0) if key == "stiffness_xy" else (x >= 0 and y >= 0)
    if ok:
        assert getattr(getattr(config_from_dict(data), section), key) == (x, y)
    else:
        with pytest.raises(ConfigError, match=rf"^config: {section}\.{key} = .*must be finite and >=? 0$"):
            config_from_dict(data)


@settings(max_examples=40, deadline=None)
@given(
    field=st.sampled_from(FACTOR_FIELDS),
    value=st.one_of(
        st.lists(finite, max_size=5).filter(lambda v: len(v) != 2),
        st.tuples(st.sampled_from([math.nan, math.inf, -math.inf]), finite).map(list),
        finite,
    ),
)
def test_malformed_factors(field, value):
    section, key = field
    with pytest.raises(ConfigError, match=rf"{section}\.{key}") as info:
        config_from_dict({section: {key: value}})
    assert "\n" not in str(info.value)


def test_toml_round_trip():
    cfg = rubdyn.Config(formulation="paper", **ANISO)
    assert config_from_dict(tomllib.loads(cfg.to_toml())) == cfg
