"""Norming constants, Gumbel / exponential-tail / penultimate forms and the diagnostic."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
from pathlib import Path

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from granex import evt

_spec = importlib.util.spec_from_file_location(
    "evt_mp_reference", Path(__file__).with_name("mp_reference.py"))
ref = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ref)

GAUSS = evt.Gaussian()
PARENTS = [GAUSS, evt.Laplace(), evt.StretchedExponential(0.5), evt.StretchedExponential(3.0),
           evt.StudentT(4.0)]
IDS = [repr(p) for p in PARENTS]
N_VALUES = [1e2, 1e3, 1e4, 1e6, 1e8, 1e15]


def kolmogorov_distance(n, kind, form="gumbel"):
    """sup over a grid of reduced values of |S_approx - S_exact| (Gaussian parent)."""
    c, d = evt.norming_constants(n, GAUSS, "quantile" if form == "penultimate" else kind)
    x = c + d * np.linspace(-3, 8, 1101)
    exact = evt.exceedance(x, n, GAUSS)
    if form == "penultimate":
        approx = evt.penultimate_exceedance(x, n, GAUSS)
    else:
        approx = evt.gumbel_exceedance(x, n, GAUSS, kind)
    return float(np.max(np.abs(approx - exact)))


def test_galambos_constants_closed_form():
    n = np.array([10.0, 1e3, 1e15])
    c, d = evt.norming_constants(n, GAUSS, "galambos")
    r = np.sqrt(2 * np.log(n))
    np.testing.assert_allclose(d, 1 / r, rtol=1e-15)
    np.testing.assert_allclose(c, r - (np.log(np.log(n)) + np.log(4 * np.pi)) / (2 * r),
                               rtol=1e-15)
    # the default kind is Galambos'
    assert evt.norming_constants(1e3) == evt.norming_constants(1e3, GAUSS, "galambos")


def test_paper_exponential_tail_formula():
    # exp[-(x - c_n)/d_n] = n^2 / sqrt(4 pi ln n) * exp(-x sqrt(2 ln n)) with Galambos' constants
    x = np.array([2.0, 4.0, 6.5, 10.0])
    for n in (50.0, 1e3, 1e15):
        ln_n = math.log(n)
        expected = 2 * ln_n - 0.5 * math.log(4 * math.pi * ln_n) - x * math.sqrt(2 * ln_n)
        np.testing.assert_allclose(evt.log_exponential_tail_exceedance(x, n), expected,
                                   rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(evt.exponential_tail_exceedance(x, n), np.exp(expected),
                                   rtol=1e-12)


@pytest.mark.parametrize("parent", PARENTS, ids=IDS)
def test_quantile_constants_against_mpmath(parent):
    for n in (10.0, 1e3, 1e15):
        c, d = evt.norming_constants(n, parent, "quantile")
        with mp.workdps(40):
            root = mp.findroot(lambda t, n=n: ref.logsf(parent, t) + mp.log(n), c)
            scale = 1 / (n * mp.exp(ref.logpdf(parent, root)))
        assert c == pytest.approx(float(root), rel=1e-13)
        assert d == pytest.approx(float(scale), rel=1e-12)


def test_quantile_constants_are_much_closer_than_galambos():
    galambos = [kolmogorov_distance(n, "galambos") for n in N_VALUES]
    quantile = [kolmogorov_distance(n, "quantile") for n in N_VALUES]
    for g, q in zip(galambos, quantile, strict=True):
        assert q < 0.5 * g
    # both converge, the quantile constants like 1/ln n; Galambos' more slowly than 1/ln n
    assert all(np.diff(galambos) < 0) and all(np.diff(quantile) < 0)
    q_scaled = [q * math.log(n) for q, n in zip(quantile, N_VALUES, strict=True)]
    g_scaled = [g * math.log(n) for g, n in zip(galambos, N_VALUES, strict=True)]
    assert max(q_scaled) / min(q_scaled) < 1.25
    assert all(np.diff(g_scaled) > 0)


def test_penultimate_gev_beats_gumbel_at_finite_n():
    for n in N_VALUES:
        assert kolmogorov_distance(n, "quantile", "penultimate") < 0.3 * kolmogorov_distance(
            n, "quantile")


@pytest.mark.parametrize("parent", PARENTS, ids=IDS)
def test_gumbel_and_penultimate_forms_match_scipy(parent):
    n = 1e4
    c, d = evt.norming_constants(n, parent, "quantile")
    x = c + d * np.linspace(-2, 6, 17)
    np.testing.assert_allclose(evt.gumbel_exceedance(x, n, parent, "quantile"),
                               stats.gumbel_r.sf(x, loc=c, scale=d), rtol=1e-12)
    np.testing.assert_allclose(evt.log_gumbel_exceedance(x, n, parent, "quantile"),
                               stats.gumbel_r.logsf(x, loc=c, scale=d), rtol=1e-12, atol=1e-15)
    xi = evt.penultimate_shape(n, parent)
    np.testing.assert_allclose(evt.penultimate_exceedance(x, n, parent),
                               stats.genextreme.sf(x, -xi, loc=c, scale=d), rtol=1e-10,
                               atol=1e-300)


@pytest.mark.parametrize("parent", PARENTS, ids=IDS)
def test_penultimate_shape_is_the_von_mises_derivative(parent):
    # independent reference: d/dx [sf/f] at c_n by mpmath's numerical differentiation
    for n in (1e3, 1e10):
        c, _ = evt.norming_constants(n, parent, "quantile")
        with mp.workdps(40):
            deriv = mp.diff(lambda t: mp.exp(ref.logsf(parent, t) - ref.logpdf(parent, t)), c)
        assert evt.penultimate_shape(n, parent) == pytest.approx(float(deriv), rel=1e-9,
                                                                  abs=1e-14)


def test_penultimate_shape_limits():
    # Gaussian: xi_n ~ -1/(2 ln n); approached from below, slowly (relative gap ~ 1/ln n)
    ratios = [-evt.penultimate_shape(n) * 2 * math.log(n) for n in (1e3, 1e15, 1e100, 1e300)]
    assert all(np.diff(ratios) < 0) and 1 < ratios[-1] < 1.01
    # exp(-|x|^beta): xi_n ~ (1 - beta)/(beta ln n)
    for beta in (0.3, 0.5, 3.0, 4.0):
        p = evt.StretchedExponential(beta)
        r = [evt.penultimate_shape(n, p) * beta * math.log(n) / (1 - beta)
             for n in (1e15, 1e100, 1e300)]
        assert abs(r[-1] - 1) < 0.03 and abs(r[-1] - 1) < abs(r[0] - 1)
    # Laplace: the exponential tail is already exact, xi_n = 0
    assert abs(evt.penultimate_shape(1e6, evt.Laplace())) < 1e-12
    # Student-t: Frechet domain, xi_n -> 1/nu
    assert evt.penultimate_shape(1e15, evt.StudentT(4.0)) == pytest.approx(0.25, rel=1e-3)
    assert evt.penultimate_shape(np.array([10.0, 1e3])).shape == (2,)


def test_laplace_exponential_tail_is_exact_in_the_far_tail():
    p = evt.Laplace()
    x = np.array([15.0, 30.0, 100.0])
    np.testing.assert_allclose(evt.log_exponential_tail_exceedance(x, 1e3, p, "quantile"),
                               math.log(1e3) + p.logsf(x), rtol=1e-13)
    diag = evt.asymptotic_diagnostic(x, 1e3, p, "quantile")
    assert not np.any(diag.far_tail_miss)


def test_diagnostic_makes_the_far_tail_discrepancy_visible():
    # Gaussian, n = 1e3, x = 10: the exact law is n sf(x); the Gumbel exponential is ~9 decades
    # too large
    diag = evt.asymptotic_diagnostic(10.0, 1e3)
    exact = ref.log_exceedance(GAUSS, 10.0, 1e3)
    assert diag.log_exact == pytest.approx(float(exact), rel=1e-14)
    assert diag.log_n_sf == pytest.approx(float(exact), rel=1e-12)
    assert diag.n_sf_regime and diag.valid and diag.far_tail_miss
    assert diag.regime == "far_tail"
    assert diag.exponential_tail_error_decades > 8.5
    assert diag.gumbel_error_decades > 8.5
    c, d = evt.norming_constants(1e3)
    assert diag.reduced == pytest.approx((10.0 - c) / d, rel=1e-15)
    expected_decades = (-(10.0 - c) / d - float(exact)) / math.log(10)
    assert diag.exponential_tail_error_decades == pytest.approx(expected_decades, rel=1e-12)
    assert "far tail" in diag.report()


def test_diagnostic_regimes_along_x():
    x = np.array([2.0, 4.0, 4.5, 6.0, 8.0, 20.0])
    diag = evt.asymptotic_diagnostic(x, 1e3, GAUSS, "galambos")
    assert list(diag.regime) == ["bulk", "asymptotic", "asymptotic", "far_tail", "far_tail",
                                 "far_tail"]
    np.testing.assert_array_equal(diag.valid, diag.reduced > 3)
    # the error of the exponential tail grows without bound along the far tail
    assert np.all(np.diff(diag.exponential_tail_error_decades[2:]) > 0)
    # a heavy (Student-t) tail is underestimated by the exponential instead
    t = evt.asymptotic_diagnostic(np.array([50.0, 100.0]), 1e3, evt.StudentT(3.0), "quantile")
    assert np.all(t.exponential_tail_error_decades < -1) and np.all(t.far_tail_miss)


def test_diagnostic_shapes_and_frozen():
    diag = evt.asymptotic_diagnostic(np.array([[3.0], [5.0]]), np.array([1e2, 1e4, 1e6]))
    assert diag.reduced.shape == (2, 3) and diag.regime.shape == (2, 3)
    assert isinstance(evt.asymptotic_diagnostic(5.0, 1e3).log_exact, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        diag.kind = "quantile"
    assert "6 point(s)" in diag.report()


def test_penultimate_exceedance_support_edges():
    # Gaussian xi_n < 0: finite upper end point c - d/xi; beyond it the GEV exceedance is 0
    n = 1e3
    c, d = evt.norming_constants(n, GAUSS, "quantile")
    xi = evt.penultimate_shape(n)
    end = c - d / xi
    assert evt.log_penultimate_exceedance(end + 1.0, n) == -np.inf
    assert evt.penultimate_exceedance(end - 1e-3, n) > 0
    # Student-t xi_n > 0: lower end point; below it the exceedance is 1
    t = evt.StudentT(3.0)
    c, d = evt.norming_constants(n, t, "quantile")
    xi = evt.penultimate_shape(n, t)
    assert evt.log_penultimate_exceedance(c - d / xi - 1.0, n, t) == 0.0


def test_bad_arguments():
    with pytest.raises(ValueError, match="n must be > 1 for norming constants"):
        evt.norming_constants(1.0)
    with pytest.raises(ValueError, match="n must be > 1"):
        evt.gumbel_exceedance(2.0, [1.0, 10.0])
    with pytest.raises(ValueError, match="use kind='quantile'"):
        evt.norming_constants(1e3, evt.Laplace())
    with pytest.raises(ValueError, match="kind must be one of"):
        evt.norming_constants(1e3, GAUSS, "weibull")
    with pytest.raises(ValueError, match="n must be >= 1"):
        evt.penultimate_shape(0.5)
    with pytest.raises(ValueError, match="x contains NaN"):
        evt.asymptotic_diagnostic(np.nan, 10.0)
    with pytest.raises(ValueError, match="x must be finite"):
        evt.asymptotic_diagnostic(np.inf, 10.0)
    with pytest.raises(ValueError, match="parent must be"):
        evt.penultimate_exceedance(1.0, 10.0, parent=3)


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(PARENTS), st.floats(min_value=-20.0, max_value=200.0),
       st.floats(min_value=1.5, max_value=1e15))
def test_property_asymptotic_forms_are_probabilities_and_ordered(parent, x, n):
    kind = "galambos" if isinstance(parent, evt.Gaussian) else "quantile"
    for fn in (evt.log_gumbel_exceedance, evt.log_penultimate_exceedance):
        args = (x, n, parent, kind) if fn is evt.log_gumbel_exceedance else (x, n, parent)
        value = fn(*args)
        assert value <= 0.0 and not np.isnan(value)
    # the Gumbel form never exceeds its exponential tail: 1 - exp(-t) <= t
    assert (evt.log_gumbel_exceedance(x, n, parent, kind)
            <= evt.log_exponential_tail_exceedance(x, n, parent, kind) + 1e-12)
    diag = evt.asymptotic_diagnostic(x, n, parent, kind)
    assert diag.regime in ("bulk", "asymptotic", "far_tail")
    assert np.isfinite(diag.log_exact)


def test_penultimate_at_n_two_for_a_cusped_parent_is_a_probability():
    # n = 2 puts the quantile constant c_n at the median 0, where a stretched exponential of
    # beta < 1 has a cusp: d ln f/dx was sign(0) * inf = NaN there (found by hypothesis)
    parent = evt.StretchedExponential(0.5)
    assert parent.dlogpdf(np.array([0.0]))[0] == 0.0
    value = evt.log_penultimate_exceedance(0.0, 2.0, parent)
    assert value <= 0.0 and not np.isnan(value)
