"""Butcher tableaux of `rubdyn.timeint.tableaux`: consistency, order conditions, dense output."""

from __future__ import annotations

import functools
import itertools

import numpy as np
import pytest
from scipy.integrate import DOP853, RK45

from internals import TABLEAUX, _dense

METHODS = sorted(TABLEAUX)
# method: (order of b, order of the embedded estimate(s), order of the dense output)
ORDERS = {"dopri5": dict(b=5, e5=4, e3=None, dense=4), "dop853": dict(b=8, e5=5, e3=3, dense=7)}


# --------------------------------------------------------------------------
# rooted trees and elementary weights (Butcher's order conditions)
# --------------------------------------------------------------------------


@functools.cache
def trees(n):
    """All rooted trees with ``n`` nodes, each a sorted tuple of its subtrees."""
    if n == 1:
        return ((),)

    def partitions(rest, largest):
        if rest == 0:
            yield ()
            return
        for k in range(min(rest, largest), 0, -1):
            for tail in partitions(rest - k, k):
                yield (k, *tail)

    found = set()
    for sizes in partitions(n - 1, n - 1):
        for children in itertools.product(*(trees(k) for k in sizes)):
            found.add(tuple(sorted(children)))
    return tuple(sorted(found))


def n_nodes(t):
    return 1 + sum(n_nodes(c) for c in t)


def density(t):
    """gamma(t): the exact solution's coefficient is 1/gamma(t)."""
    return n_nodes(t) * int(np.prod([density(c) for c in t])) if t else 1


def stage_weights(t, a):
    """Phi_i(t): the i-th stage's elementary weight (computed from ``a`` only, not ``c``)."""
    g = np.ones(a.shape[0])
    for child in t:
        g = g * (a @ stage_weights(child, a))
    return g


def order_defects(weights, a, max_order, x=1.0):
    """max over trees of each order of |w . Phi(t) - x^|t| / gamma(t)|."""
    return [
        max(abs(weights @ stage_weights(t, a) - x**n / density(t)) for t in trees(n)) for n in range(1, max_order + 1)
    ]


def test_tree_counts():
    assert [len(trees(n)) for n in range(1, 9)] == [1, 1, 2, 4, 9, 20, 48, 115]
    assert density(((),)) == 2 and density(((), ())) == 3 and density((((),),)) == 6


# --------------------------------------------------------------------------
# consistency
# --------------------------------------------------------------------------


def padded_b(tab, size):
    b = np.zeros(size)
    b[: tab.n_stages] = tab.b
    return b


@pytest.mark.parametrize("method", METHODS)
def test_shapes_and_explicitness(method):
    tab = TABLEAUX[method]
    n = tab.p.shape[0]
    assert tab.a.shape == (n, n) and tab.c.shape == (n,)
    assert tab.b.shape == (tab.n_stages,)
    assert tab.e5.shape == (tab.n_stages + 1,) and tab.e3.shape == (tab.n_stages + 1,)
    assert np.all(np.triu(tab.a) == 0.0)  # explicit
    assert tab.c[0] == 0.0 and np.all((tab.c >= 0) & (tab.c <= 1))
    assert tab.order == ORDERS[method]["b"]


@pytest.mark.parametrize("method", METHODS)
def test_rows_of_a_sum_to_c(method):
    tab = TABLEAUX[method]
    np.testing.assert_allclose(tab.a.sum(axis=1), tab.c, rtol=0, atol=1e-14)


@pytest.mark.parametrize("method", METHODS)
def test_weights_and_fsal_row(method):
    tab = TABLEAUX[method]
    s = tab.n_stages
    assert tab.b.sum() == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_array_equal(tab.a[s, :s], tab.b)  # FSAL: stage s is f(t + h, y_new)
    assert np.all(tab.a[s, s:] == 0.0)
    assert tab.c[s] == 1.0


@pytest.mark.parametrize("method", METHODS)
def test_error_weights_sum_to_zero(method):
    tab = TABLEAUX[method]
    assert abs(tab.e5.sum()) < 1e-14 and np.any(tab.e5 != 0)
    assert abs(tab.e3.sum()) < 1e-14
    assert tab.use_e3 == (method == "dop853")
    if not tab.use_e3:
        assert np.all(tab.e3 == 0)


@pytest.mark.parametrize("method", METHODS)
def test_error_exponent(method):
    """1/(q+1) with q the order of the error estimate (DOP853's blended 5/3 estimate behaves as order 7)."""
    q = {"dopri5": 4, "dop853": 7}[method]
    assert TABLEAUX[method].err_exponent == pytest.approx(1.0 / (q + 1))


# --------------------------------------------------------------------------
# order conditions
# --------------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_quadrature_conditions(method):
    tab = TABLEAUX[method]
    c = tab.c[: tab.n_stages]
    for k in range(ORDERS[method]["b"]):
        assert tab.b @ c**k == pytest.approx(1.0 / (k + 1), abs=1e-13), k


@pytest.mark.parametrize("method", METHODS)
def test_some_tree_conditions_written_out(method):
    tab = TABLEAUX[method]
    s = tab.n_stages
    A, b, c = tab.a[:s, :s], tab.b, tab.c[:s]
    assert b @ A @ c == pytest.approx(1 / 6, abs=1e-13)
    assert b @ A @ c**2 == pytest.approx(1 / 12, abs=1e-13)
    assert (b * c) @ A @ c == pytest.approx(1 / 8, abs=1e-13)
    assert b @ A @ A @ c == pytest.approx(1 / 24, abs=1e-13)
    assert b @ A @ A @ A @ c == pytest.approx(1 / 120, abs=1e-13)
    assert (b * c) @ A @ A @ c == pytest.approx(1 / 30, abs=1e-13)
    assert b @ ((A @ c) * (A @ c)) == pytest.approx(1 / 20, abs=1e-13)
    assert (b * c**2) @ A @ c == pytest.approx(1 / 10, abs=1e-13)


@pytest.mark.parametrize("method", METHODS)
def test_all_tree_conditions_of_the_main_weights(method):
    tab = TABLEAUX[method]
    s = tab.n_stages
    p = ORDERS[method]["b"]
    defects = order_defects(tab.b, tab.a[:s, :s], p + 1)
    assert max(defects[:p]) < 1e-12, defects
    assert defects[p] > 1e-8  # and not of order p + 1


@pytest.mark.parametrize("method", METHODS)
def test_embedded_estimates_have_their_order(method):
    """b_pad - e is the embedded method (FSAL stage included); e is orthogonal to the lower orders."""
    tab = TABLEAUX[method]
    s = tab.n_stages
    a = tab.a[: s + 1, : s + 1]
    b = padded_b(tab, s + 1)
    for name in ("e5", "e3"):
        q = ORDERS[method][name]
        if q is None:
            continue
        defects = order_defects(b - getattr(tab, name), a, q + 1)
        assert max(defects[:q]) < 1e-12, (name, defects)
        assert defects[q] > 1e-8, (name, defects)


# --------------------------------------------------------------------------
# dense output y(t + x h) = y + h sum_i K_i sum_j p[i, j] x^(j+1)
# --------------------------------------------------------------------------


def dense_weights(tab, x):
    return tab.p @ x ** np.arange(1, tab.p.shape[1] + 1)


@pytest.mark.parametrize("method", METHODS)
def test_dense_output_ends_on_the_step(method):
    tab = TABLEAUX[method]
    n = tab.p.shape[0]
    np.testing.assert_allclose(tab.p.sum(axis=1), padded_b(tab, n), rtol=0, atol=1e-13)  # x = 1: y_new
    np.testing.assert_allclose(dense_weights(tab, 0.0), 0.0)  # x = 0: y_n
    # C1 interpolant: slope K_0 at x = 0 and the FSAL stage f(t + h, y_new) at x = 1
    e0 = np.zeros(n)
    e0[0] = 1.0
    np.testing.assert_allclose(tab.p[:, 0], e0, rtol=0, atol=1e-13)
    slope1 = tab.p @ np.arange(1, tab.p.shape[1] + 1)
    e_fsal = np.zeros(n)
    e_fsal[tab.n_stages] = 1.0
    np.testing.assert_allclose(slope1, e_fsal, rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("x", [0.13, 0.5, 0.77])
def test_dense_output_order(method, x):
    tab = TABLEAUX[method]
    q = ORDERS[method]["dense"]
    defects = order_defects(dense_weights(tab, x), tab.a, q + 1, x=x)
    assert max(defects[:q]) < 1e-12, defects
    assert defects[q] > 1e-8, defects


def forced_oscillator(t, y):
    """A non-autonomous, nonlinear test problem (so c and the extra stages matter)."""
    return np.array([-y[1] + 0.3 * np.sin(3.0 * t), y[0] - 0.2 * y[0] ** 3])


@pytest.mark.parametrize("scipy_method, method", [(DOP853, "dop853"), (RK45, "dopri5")])
@pytest.mark.parametrize("y0", [(1.0, 0.0), (0.3, -1.2)])
def test_dense_output_matches_scipy(scipy_method, method, y0):
    tab = TABLEAUX[method]
    solver = scipy_method(forced_oscillator, 0.4, np.array(y0), t_bound=10.0, first_step=0.35, rtol=1e-3, atol=1e-6)
    solver.step()
    assert solver.status == "running"
    t_old, h = solver.t_old, solver.t - solver.t_old
    sol = solver.dense_output()  # for DOP853 this also fills the extra dense stages
    K = solver.K_extended if method == "dop853" else solver.K
    assert K.shape[0] == tab.p.shape[0]
    y_start = solver.y_old
    np.testing.assert_allclose(sol(t_old), y_start, rtol=1e-15, atol=1e-15)
    # the stages scipy took are the tableau's stages
    for i in range(tab.p.shape[0]):
        yi = y_start + h * tab.a[i, :i] @ K[:i]
        np.testing.assert_allclose(forced_oscillator(t_old + tab.c[i] * h, yi), K[i], rtol=1e-13, atol=1e-13)
    w = np.empty(tab.p.shape[0])
    out = np.empty(2)
    for x in np.linspace(0.0, 1.0, 11):
        ours = y_start + h * dense_weights(tab, x) @ K
        np.testing.assert_allclose(ours, sol(t_old + x * h), rtol=1e-13, atol=1e-14)
        _dense(y_start, np.ascontiguousarray(K), h, x, tab.p, w, 2, out)  # the compiled routine
        np.testing.assert_allclose(out, sol(t_old + x * h), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(y_start + h * dense_weights(tab, 1.0) @ K, solver.y, rtol=1e-13, atol=1e-14)


# --------------------------------------------------------------------------
# the per-user cache file
# --------------------------------------------------------------------------


def _fresh_tableau(name):
    from rubdyn.timeint import tableaux

    tableaux.get_tableau.cache_clear()
    return tableaux.get_tableau(name)


@pytest.mark.parametrize("damage", ["scaled", "truncated", "digest-removed"])
def test_a_damaged_cache_file_is_rebuilt(tmp_path, monkeypatch, damage):
    """Edited coefficients, a cut-off file or a file without its digest are not used: the file is rebuilt."""
    from rubdyn.timeint import tableaux

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    try:
        _fresh_tableau("dop853")
        path = tableaux._cache_file("dop853")
        assert path.is_file()
        with np.load(path) as data:
            arrays = {k: data[k] for k in data.files}
        if damage == "scaled":
            arrays["b"] = arrays["b"] * 1.001
            arrays["a"] = arrays["a"] * 1.001
            np.savez(path, **arrays)
        elif damage == "truncated":
            path.write_bytes(path.read_bytes()[:200])
        else:
            del arrays["sha256"]
            np.savez(path, **arrays)
        tab = _fresh_tableau("dop853")
        np.testing.assert_array_equal(tab.b, DOP853.B)
        np.testing.assert_array_equal(tab.a[: DOP853.n_stages, : DOP853.n_stages], DOP853.A)
        with np.load(path) as data:  # rebuilt: the file now holds scipy's coefficients again
            np.testing.assert_array_equal(data["b"], DOP853.B)
            assert "sha256" in data.files
    finally:
        tableaux.get_tableau.cache_clear()
