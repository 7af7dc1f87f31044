"""GEV distribution functions against scipy, against mpmath at 50 digits, and at the edges."""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from granex import evt
from granex.evt import gev

SHAPES = [-0.8, -0.3, -0.05, 0.05, 0.3, 1.0]


def _inside(shape, loc=1.0, scale=2.0):
    """A grid of points well inside the support, from far below to far above the mode."""
    z = np.linspace(-4.0, 30.0, 69)
    z = z[1.0 + shape * z > 1e-3]
    return loc + scale * z


@pytest.mark.parametrize("shape", SHAPES)
def test_against_scipy_genextreme(shape):
    x = _inside(shape)
    ref = stats.genextreme(-shape, loc=1.0, scale=2.0)  # scipy's c = -xi
    np.testing.assert_allclose(gev.gev_logpdf(x, 1.0, 2.0, shape), ref.logpdf(x),
                               rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(gev.gev_logcdf(x, 1.0, 2.0, shape), ref.logcdf(x),
                               rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(gev.gev_logsf(x, 1.0, 2.0, shape), ref.logsf(x),
                               rtol=1e-10, atol=1e-13)
    q = np.array([1e-6, 0.01, 0.3, 0.5, 0.9, 0.999])
    np.testing.assert_allclose(gev.gev_ppf(q, 1.0, 2.0, shape), ref.ppf(q), rtol=1e-11,
                               atol=1e-12)
    np.testing.assert_allclose(gev.gev_isf(q, 1.0, 2.0, shape), ref.isf(q), rtol=1e-11,
                               atol=1e-12)


def _mp_reference(x, loc, scale, shape):
    """(logpdf, logcdf, logsf) at 50 digits; log1p keeps tiny shapes exact."""
    with mp.workdps(50):
        z = (mp.mpf(x) - loc) / scale
        xi = mp.mpf(shape)
        log_t = -z if shape == 0 else -mp.log1p(xi * z) / xi
        t = mp.exp(log_t)
        logpdf = -mp.log(scale) + (1 + xi) * log_t - t
        return float(logpdf), float(-t), float(mp.log(-mp.expm1(-t)))


@pytest.mark.parametrize("shape", [0.0, 1e-300, -1e-300, 1e-12, -1e-12, 1e-8, -1e-8, 1e-5,
                                   -1e-5, 3e-3, -3e-3, 0.05])
def test_small_shapes_against_mpmath(shape):
    # the shape -> 0 limit is where a naive (1 + xi z)^(-1/xi) loses all its digits
    loc, scale = 0.5, 1.5
    xs = loc + scale * np.array([-2.5, -1.0, 0.0, 0.7, 3.0, 10.0, 25.0])
    ref = np.array([_mp_reference(v, loc, scale, shape) for v in xs])
    np.testing.assert_allclose(gev.gev_logpdf(xs, loc, scale, shape), ref[:, 0], rtol=1e-13,
                               atol=1e-14)
    np.testing.assert_allclose(gev.gev_logcdf(xs, loc, scale, shape), ref[:, 1], rtol=1e-13,
                               atol=1e-300)
    np.testing.assert_allclose(gev.gev_logsf(xs, loc, scale, shape), ref[:, 2], rtol=1e-13,
                               atol=1e-14)


@pytest.mark.parametrize(("shape", "x"), [(0.0, 40.0), (0.2, 1e6), (-0.2, 4.99)])
def test_far_upper_tail_logsf_against_mpmath(shape, x):
    # 1 - F(x) = 1 - exp(-t) with t below 1e-13: a plain 1 - cdf keeps no digit (points
    # chosen where ln S is well conditioned in x: not within 1e-6 of an endpoint)
    ref = _mp_reference(x, 0.0, 1.0, shape)[2]
    assert ref < -30.0
    np.testing.assert_allclose(gev.gev_logsf(x, 0.0, 1.0, shape), ref, rtol=1e-13, atol=0.0)


def test_outside_support_and_infinities():
    # shape 0.5: lower endpoint loc - scale/shape = -2; shape -0.5: upper endpoint +2
    lo = np.array([-5.0, -2.0, -np.inf])
    assert np.all(gev.gev_logcdf(lo, 0.0, 1.0, 0.5) == -np.inf)
    assert np.all(gev.gev_logsf(lo, 0.0, 1.0, 0.5) == 0.0)
    assert np.all(gev.gev_logpdf(lo, 0.0, 1.0, 0.5) == -np.inf)
    hi = np.array([2.0, 7.0, np.inf])
    assert np.all(gev.gev_logcdf(hi, 0.0, 1.0, -0.5) == 0.0)
    assert np.all(gev.gev_logsf(hi, 0.0, 1.0, -0.5) == -np.inf)
    assert np.all(gev.gev_logpdf(hi, 0.0, 1.0, -0.5) == -np.inf)
    # Gumbel far left: F underflows to an honest -inf in logs only beyond exp(-z) overflow
    assert gev.gev_logcdf(-800.0) == -np.inf
    np.testing.assert_allclose(gev.gev_logcdf(-700.0), -np.exp(700.0), rtol=1e-13, atol=0.0)
    assert gev.gev_logpdf(-800.0) == -np.inf
    assert gev.gev_logsf(-800.0) == 0.0
    # endpoints of the quantile function
    np.testing.assert_array_equal(gev.gev_ppf([0.0, 1.0], 0.0, 1.0, 0.5), [-2.0, np.inf])
    np.testing.assert_array_equal(gev.gev_ppf([0.0, 1.0], 0.0, 1.0, -0.5), [-np.inf, 2.0])
    np.testing.assert_array_equal(gev.gev_ppf([0.0, 1.0]), [-np.inf, np.inf])


def test_scalar_in_scalar_out_and_broadcasting():
    assert isinstance(gev.gev_logpdf(0.3, 0.0, 1.0, 0.1), float)
    out = gev.gev_logcdf(np.zeros((4, 1)), 0.0, np.array([1.0, 2.0, 3.0]), 0.1)
    assert out.shape == (4, 3)
    np.testing.assert_allclose(gev.gev_cdf(0.3, 0, 1, 0.1) + gev.gev_sf(0.3, 0, 1, 0.1), 1.0,
                               rtol=1e-15, atol=0.0)
    np.testing.assert_allclose(gev.gev_pdf(0.3, 0, 1, 0.1), stats.genextreme.pdf(0.3, -0.1),
                               rtol=1e-13, atol=0.0)


@pytest.mark.parametrize("shape", [-0.4, 0.0, 1e-9, 0.4])
def test_isf_round_trip_to_tiny_probabilities(shape):
    # with shape < 0 the upper tail ends at a finite endpoint; p far below 1e-6 maps to
    # points within rounding of it, where no double can carry the round trip
    p = np.logspace(-300 if shape >= 0 else -6, -1, 30)
    x = gev.gev_isf(p, 2.0, 0.5, shape)
    np.testing.assert_allclose(gev.gev_logsf(x, 2.0, 0.5, shape), np.log(p), rtol=1e-12,
                               atol=0.0)
    q = np.linspace(0.01, 0.99, 9)
    np.testing.assert_allclose(gev.gev_cdf(gev.gev_ppf(q, 2.0, 0.5, shape), 2.0, 0.5, shape), q,
                               rtol=1e-13, atol=0.0)


@pytest.mark.parametrize("shape", [-0.3, 0.0, 0.4])
def test_rvs_follow_the_distribution(shape):
    rng = np.random.default_rng(20261214)
    x = gev.gev_rvs(1.0, 2.0, shape, 20000, rng)
    ks = stats.kstest(x, stats.genextreme(-shape, loc=1.0, scale=2.0).cdf)
    assert ks.pvalue > 0.01
    again = gev.gev_rvs(1.0, 2.0, shape, 20000, np.random.default_rng(20261214))
    np.testing.assert_array_equal(x, again)


def test_nllh_against_scipy_and_off_support():
    x = stats.genextreme.rvs(-0.2, loc=3.0, scale=0.7, size=40, random_state=5)
    for shape in (-0.2, 0.0, 0.3):
        ref = -np.sum(stats.genextreme.logpdf(x, -shape, loc=3.0, scale=0.7))
        assert gev.gev_nllh(x, 3.0, 0.7, shape) == pytest.approx(ref, rel=1e-12, abs=1e-12)
    # an observation beyond the upper endpoint 3 + 0.7/0.5 = 4.4 has zero likelihood
    assert gev.gev_nllh(np.append(x, 4.5), 3.0, 0.7, -0.5) == np.inf


def _mp_nllh(x, loc, scale, shape):
    total = mp.mpf(0)
    for v in x:
        z = (mp.mpf(v) - loc) / scale
        log_t = -z if shape == 0 else -mp.log1p(shape * z) / shape
        total += mp.log(scale) - (1 + shape) * log_t + mp.exp(log_t)
    return total


@pytest.mark.parametrize("shape", [-0.3, -1e-9, 0.0, 1e-6, 0.25])
def test_analytic_gradient_against_mpmath(shape):
    x = stats.genextreme.rvs(0.1, loc=0.2, scale=1.3, size=25, random_state=11)
    loc, scale = 0.25, 1.2
    _, g = gev._nllh_and_grad(x, loc, scale, shape)
    with mp.workdps(40):
        ref = [mp.diff(lambda a: _mp_nllh(x, a, mp.mpf(scale), mp.mpf(shape)), mp.mpf(loc)),
               mp.diff(lambda b: _mp_nllh(x, mp.mpf(loc), b, mp.mpf(shape)), mp.mpf(scale)),
               mp.diff(lambda c: _mp_nllh(x, mp.mpf(loc), mp.mpf(scale), c), mp.mpf(shape))]
    np.testing.assert_allclose(g, np.array(ref, dtype=float), rtol=1e-10, atol=1e-11)


@pytest.mark.parametrize("shape", [-0.25, 0.0, 1e-10, 0.3])
def test_return_level_and_its_delta_method_error(shape):
    period = np.array([2.0, 10.0, 100.0, 1e4])
    loc, scale = 3.0, 0.4
    cov = np.array([[4e-4, 1e-4, -5e-4], [1e-4, 3e-4, -2e-4], [-5e-4, -2e-4, 6e-3]])
    level, se = gev.gev_return_level(period, loc, scale, shape, cov)
    np.testing.assert_allclose(level, stats.genextreme.isf(1 / period, -shape, loc, scale),
                               rtol=1e-12, atol=0.0)
    # brute-force gradient by central differences with mpmath-free step control
    h = 1e-6
    grads = []
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        up = gev.gev_return_level(period, *(np.array([loc, scale, shape]) + e))
        dn = gev.gev_return_level(period, *(np.array([loc, scale, shape]) - e))
        grads.append((up - dn) / (2 * h))
    g = np.array(grads)
    np.testing.assert_allclose(se, np.sqrt(np.einsum("ik,ij,jk->k", g, cov, g)), rtol=1e-6,
                               atol=0.0)
    assert isinstance(gev.gev_return_level(10.0, loc, scale, shape), float)


def test_exported_from_evt():
    assert evt.gev_logpdf is gev.gev_logpdf
    assert evt.gev_return_level is gev.gev_return_level


def test_bad_input():
    with pytest.raises(ValueError, match="scale must be > 0"):
        gev.gev_logpdf(1.0, 0.0, -1.0, 0.1)
    with pytest.raises(ValueError, match="x contains NaN"):
        gev.gev_logcdf([0.0, np.nan])
    with pytest.raises(ValueError, match="shape must be finite"):
        gev.gev_logsf(0.0, 0.0, 1.0, np.inf)
    with pytest.raises(ValueError, match=r"q must lie in \[0, 1\]"):
        gev.gev_ppf(1.5)
    with pytest.raises(ValueError, match=r"p must lie in \[0, 1\]"):
        gev.gev_isf(-0.1)
    with pytest.raises(ValueError, match="period must be > 1"):
        gev.gev_return_level(1.0, 0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match=r"covariance must have shape \(3, 3\)"):
        gev.gev_return_level(10.0, 0.0, 1.0, 0.0, np.eye(2))
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator"):
        gev.gev_rvs(0.0, 1.0, 0.0, 3, rng=42)
    with pytest.raises(ValueError, match="maxima contains NaN"):
        gev.gev_nllh([1.0, np.nan], 0.0, 1.0, 0.0)


@pytest.mark.parametrize("shape", [-0.3, -1e-9, 0.0, 2e-3, 0.25, 1.5])
def test_analytic_hessian_against_mpmath(shape):
    x = stats.genextreme.rvs(0.1, loc=0.2, scale=1.3, size=15, random_state=12)
    # keep every point inside the support (lower endpoint loc - scale/shape for shape > 0)
    loc, scale = (0.25 if shape < 1 else float(np.min(x)) + 0.5), 1.2
    _, _, H = gev.nllh_terms(x, loc, scale, shape)
    p = [mp.mpf(loc), mp.mpf(scale), mp.mpf(shape)]
    ref = np.empty((3, 3))
    with mp.workdps(40):
        for i in range(3):
            for j in range(i, 3):
                order = [0, 0, 0]
                order[i] += 1
                order[j] += 1
                ref[i, j] = ref[j, i] = float(mp.diff(lambda a, b, c: _mp_nllh(x, a, b, c), p,
                                                      tuple(order)))
    np.testing.assert_allclose(H, ref, rtol=1e-10, atol=1e-10 * np.max(np.abs(ref)))


def test_series_helpers_against_mpmath_across_their_switch_points():
    # q, s (derivatives of log1p(u)/u) and d/du expm1(u)/u switch from a series to the
    # direct formula at |u| = 0.1, 0.4, 0.5: both sides must be accurate
    u = np.array([-0.9, -0.5001, -0.4999, -0.4001, -0.3999, -0.1001, -0.0999, -1e-6, 0.0, 1e-6,
                  0.0999, 0.1001, 0.3999, 0.4001, 0.4999, 0.5001, 2.0])
    with mp.workdps(50):
        def q(v):
            return (1 / (1 + v) - mp.log1p(v) / v) / v if v != 0 else mp.mpf(-0.5)

        def s(v):
            return -(1 / (1 + v) ** 2 + 2 * q(v)) / v if v != 0 else mp.mpf(2) / 3

        def e(v):
            return (v * mp.exp(v) - mp.expm1(v)) / v**2 if v != 0 else mp.mpf(0.5)

        ref = {f: np.array([float(f(mp.mpf(v))) for v in u]) for f in (q, s, e)}
    np.testing.assert_allclose(gev._log1p_ratio_derivative(u), ref[q], rtol=5e-15, atol=0)
    np.testing.assert_allclose(gev._log1p_ratio_second_derivative(u), ref[s], rtol=5e-15,
                               atol=0)
    np.testing.assert_allclose(gev._expm1_ratio_derivative(u), ref[e], rtol=5e-15, atol=0)


@settings(max_examples=300, deadline=None)
@given(x=st.floats(-50, 50), loc=st.floats(-5, 5), scale=st.floats(0.05, 20),
       shape=st.one_of(st.floats(-2, 3), st.sampled_from([0.0, 1e-300, -1e-12, 5e-9])))
def test_properties(x, loc, scale, shape):
    # cdf + sf = 1, both in [0, 1]; the density is finite or -inf, never NaN; quantile
    # function inverts the cdf where the cdf is neither 0 nor 1
    lc, ls, lp = (gev.gev_logcdf(x, loc, scale, shape), gev.gev_logsf(x, loc, scale, shape),
                  gev.gev_logpdf(x, loc, scale, shape))
    assert lc <= 0.0 and ls <= 0.0 and not math.isnan(lp) and lp < math.inf
    assert math.exp(lc) + math.exp(ls) == pytest.approx(1.0, rel=0, abs=1e-12)
    if -30 < lc < -1e-6:
        xq = gev.gev_ppf(math.exp(lc), loc, scale, shape)
        assert gev.gev_logcdf(xq, loc, scale, shape) == pytest.approx(lc, rel=1e-8, abs=1e-12)
    # monotone: a point further right has a larger cdf
    assert gev.gev_logcdf(x + 1.0, loc, scale, shape) >= lc
