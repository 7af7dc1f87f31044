"""The exact linear profiling of (ln A, B) against scipy's bounded linear least squares."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy import optimize

from granex import fit
from granex.errors import ConvergenceWarning
from granex.fit._least_squares import _illinois
from granex.fit._linear_grid import linear_grid


def _reference(y, w, g_row, ln_a, b, b_min, extra=None):
    sw = np.sqrt(w)
    cols, lo = [], []
    yy = y.copy()
    if ln_a is None:
        cols.append(np.ones_like(y))
        lo.append(-np.inf)
    else:
        yy = yy - ln_a
    if b is None:
        cols.append(g_row)
        lo.append(b_min)
    else:
        yy = yy - b * g_row
    if extra is not None:
        for j in range(extra.shape[1]):
            cols.append(extra[:, j])
            lo.append(-np.inf)
    if not cols:
        return float(w @ yy**2)
    d = np.column_stack(cols) * sw[:, None]
    res = optimize.lsq_linear(d, yy * sw, bounds=(lo, np.inf), tol=1e-14, lsmr_tol="auto")
    return float(np.sum((d @ res.x - yy * sw) ** 2))


@pytest.mark.parametrize("ln_a", [None, -3.0])
@pytest.mark.parametrize("b", [None, 0.5])
@pytest.mark.parametrize("with_extra", [False, True])
def test_linear_grid_matches_bounded_lstsq(ln_a, b, with_extra):
    rng = np.random.default_rng(0)
    n = 20
    u = np.linspace(1.0, 3.0, n)
    g = np.array([1 / (u - c) for c in (0.0, 0.5, 0.9)] + [-1 / u])  # last: slope < 0 wanted
    y = -2.0 + 0.8 / (u - 0.5) + 0.05 * rng.standard_normal(n)
    w = rng.uniform(0.5, 2.0, n)
    extra = np.log(u)[:, None] if with_extra else None
    chi2, la, bb, cc = linear_grid(y, w, g, ln_a=ln_a, b=b, extra=extra, b_min=0.0)
    for j in range(g.shape[0]):
        ref = _reference(y, w, g[j], ln_a, b, 0.0, extra)
        np.testing.assert_allclose(chi2[j], ref, rtol=1e-7, atol=1e-12)
        if b is None:
            assert bb[j] >= 0.0
        # the returned coefficients reproduce the chi-square
        model = la[j] + bb[j] * g[j] + (0 if extra is None else extra @ cc[j])
        np.testing.assert_allclose(float(w @ (y - model) ** 2), chi2[j], rtol=1e-9, atol=1e-12)


def test_linear_grid_skips_non_finite_rows():
    y = np.array([1.0, 2.0, 3.0])
    g = np.array([[1.0, np.inf, 2.0], [1.0, 2.0, 3.0]])
    chi2, la, bb, _ = linear_grid(y, np.ones(3), g, ln_a=None, b=None)
    assert chi2[0] == np.inf
    np.testing.assert_allclose([chi2[1], la[1], bb[1]], [0.0, 0.0, 1.0], rtol=0, atol=1e-12)


def test_start_must_name_every_free_parameter():
    u = np.geomspace(4e-4, 2e-3, 10)
    tau = np.exp(1e-3 / u)
    with pytest.raises(ValueError, match="start: no value for B"):
        fit.fit_law(u, tau, "arrhenius", start={"A": 1.0})


def test_root_finder_that_runs_out_of_iterations_warns():
    # A step function: false position falls back to bisection, which needs ~34 halvings of
    # [0, 1] to reach the relative tolerance; five are not enough, one hundred are.
    def step(x):
        return -1.0 if x < 1.0 / 3.0 else 1.0

    with pytest.warns(ConvergenceWarning, match="did not converge in 5 iterations"):
        root = _illinois(step, 0.0, -1.0, 1.0, 1.0, xtol=0.0, maxiter=5)
    assert abs(root - 1.0 / 3.0) < 2.0**-5
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        root = _illinois(step, 0.0, -1.0, 1.0, 1.0, xtol=0.0, maxiter=100)
    assert root == pytest.approx(1.0 / 3.0, abs=1e-9)


def test_delta_variance_is_g_c_g_over_the_free_parameters():
    rng = np.random.default_rng(11)
    u = np.linspace(0.6e-3, 2e-3, 25)
    ln_tau = np.log(1e-3) + 4e-3 / (u - 1.5e-4)
    res = fit.fit_law(u, np.exp(ln_tau + 0.05 * rng.standard_normal(u.size)), "vft",
                      sigma=0.05, profile=False)
    grad = {"A": 2.0, "B": -3.0, "not_a_parameter": 7.0}
    keys = [k for k in ("A", "B") if k in res.free]
    i = [res.free.index(k) for k in keys]
    g = np.array([grad[k] for k in keys])
    expected = float(g @ res.covariance[np.ix_(i, i)] @ g)  # written out here
    np.testing.assert_allclose(res.delta_variance(grad), expected, rtol=1e-12)
    assert res.delta_variance({"not_a_parameter": 1.0}) == 0.0
