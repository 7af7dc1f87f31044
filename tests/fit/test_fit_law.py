"""fit_law and bootstrap: recovery from seeded synthetic data, references, bad input."""

from __future__ import annotations

import math

import hypothesis.strategies as st
import lmfit
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from granex import fit, laws
from granex.errors import FitError

# True parameters per registered law, and a range where each is well determined.
TRUE = {
    "vft": {"A": 6.5e-4, "B": 0.0072, "upsilon0": 1.37e-4},
    "vft_p": dict(laws.PAPER_FIG1B),
    "arrhenius": {"A": 1e-4, "B": 0.01},
    "sqrt_vft": {"A": 6.5e-4, "B": 0.004, "upsilon0": 1.37e-4},
    "model": {"A": 6.5e-4, "B": 0.004, "upsilon0": 1.37e-4, "beta": 1.5},
}
U = np.geomspace(4e-4, 2e-3, 40)
SLOW_LAWS = {"model"}


def _noisy(name, seed, u=U, rel=0.05):
    rng = np.random.default_rng(seed)
    ln_tau = laws.get_law(name)(u, **TRUE[name])
    return np.exp(ln_tau + rel * rng.standard_normal(u.size))


def test_every_law_has_recovery_parameters():
    assert set(TRUE) == set(laws.laws_for("tau"))


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_LAWS else n
             for n in sorted(laws.laws_for("tau"))])
def test_recovery_within_3_stderr_and_stderr_matches_bootstrap(name):
    tau = _noisy(name, seed=0)
    r = fit.fit_law(U, tau, name, profile=False)
    assert r.success
    assert r.scale_covar
    for k, v in TRUE[name].items():
        assert abs(r.params[k] - v) < 3 * r.stderr[k], (k, r.params[k], v, r.stderr[k])
    b = fit.bootstrap(r, n_boot=80, seed=1)
    assert b.n_failed == 0
    for k in r.free:
        ratio = r.stderr[k] / b.std[k]
        assert 1 / 1.5 < ratio < 1.5, (k, ratio)


@pytest.mark.parametrize("name", ["vft", "arrhenius", "sqrt_vft", "vft_p"])
def test_noise_free_data_recovered_exactly(name):
    tau = np.exp(laws.get_law(name)(U, **TRUE[name]))
    r = fit.fit_law(U, tau, name, profile=False)
    for k, v in TRUE[name].items():
        np.testing.assert_allclose(r.params[k], v, rtol=1e-5, atol=0)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(log_a=st.floats(-8, 2), log_b=st.floats(-1.0, 1.3), gap=st.floats(-2.0, 0.5),
       span=st.floats(0.3, 1.5), n=st.integers(6, 40), scale=st.floats(-5.0, 3.0))
def test_automatic_start_finds_noise_free_vft_parameters(log_a, log_b, gap, span, n, scale):
    # any scale of upsilon (a temperature, an Upsilon): no starting values are given
    u0 = 10.0**scale
    lo = u0 * (1 + 10**gap)
    u = np.geomspace(lo, lo * 10**span, n)
    truth = {"A": 10**log_a, "B": 10**log_b * (lo - u0), "upsilon0": u0}
    tau = np.exp(laws.vft(u, **truth))
    r = fit.fit_law(u, tau, "vft", profile=False)
    for k, v in truth.items():
        np.testing.assert_allclose(r.params[k], v, rtol=1e-4, atol=0)


def test_paper_fig1b_recovered_over_the_figure_range():
    lo, hi = laws.PAPER_FIG1B_UPSILON_RANGE
    u = np.geomspace(lo, hi, 30)
    truth = laws.PAPER_FIG1B
    tau_exact = np.exp(laws.vft_p(u, **truth))
    r0 = fit.fit_law(u, tau_exact, "vft_p", profile=False)
    for k, v in truth.items():
        np.testing.assert_allclose(r0.params[k], v, rtol=1e-5, atol=0)
    rng = np.random.default_rng(42)
    tau = tau_exact * np.exp(0.05 * rng.standard_normal(u.size))
    r = fit.fit_law(u, tau, "vft_p")
    for k, v in truth.items():
        assert abs(r.params[k] - v) < 3 * r.stderr[k], k
    # the profile intervals bracket the estimate
    for k in ("upsilon0", "p"):
        lo_k, hi_k = r.intervals[k]
        assert lo_k < r.params[k] < hi_k
        assert r.interval_open[k] == (False, False)


@pytest.mark.parametrize("weighted", [False, True])
def test_matches_lmfit_on_the_same_problem(weighted):
    tau = _noisy("vft_p", seed=3)
    sigma = np.linspace(0.03, 0.1, U.size) if weighted else None
    r = fit.fit_law(U, tau, "vft_p", sigma=sigma, profile=False)

    def ln_vft_p(x, A, B, upsilon0, p):
        return np.log(A) + B / (x - upsilon0) ** p

    model = lmfit.Model(ln_vft_p)
    pars = model.make_params(**{k: v * 1.01 for k, v in r.params.items()})
    pars["A"].min = 0
    pars["upsilon0"].max = U.min() * 0.999
    out = model.fit(np.log(tau), pars, x=U, method="leastsq",
                    weights=None if sigma is None else 1 / sigma, scale_covar=not weighted,
                    fit_kws={"xtol": 1e-14, "ftol": 1e-14})
    for k in r.params:
        np.testing.assert_allclose(r.params[k], out.params[k].value, rtol=1e-5, atol=0)
        np.testing.assert_allclose(r.stderr[k], out.params[k].stderr, rtol=1e-3, atol=0)
    np.testing.assert_allclose(r.chisqr, out.chisqr, rtol=1e-8, atol=0)


def test_information_criteria_formulas():
    tau = _noisy("vft", seed=4)
    n, k = U.size, 3
    r = fit.fit_law(U, tau, "vft", profile=False)
    np.testing.assert_allclose(r.chisqr, np.sum(r.residual**2), rtol=1e-12, atol=0)
    np.testing.assert_allclose(r.redchi, r.chisqr / (n - k), rtol=1e-12, atol=0)
    m2ll, K = n * math.log(r.chisqr / n), k + 1
    np.testing.assert_allclose(r.aic, m2ll + 2 * K, rtol=1e-12, atol=0)
    np.testing.assert_allclose(r.bic, m2ll + K * math.log(n), rtol=1e-12, atol=0)
    np.testing.assert_allclose(r.aicc, r.aic + 2 * K * (K + 1) / (n - K - 1), rtol=1e-12,
                               atol=0)
    rs = fit.fit_law(U, tau, "vft", sigma=0.05, profile=False)
    assert not rs.scale_covar
    np.testing.assert_allclose(rs.chisqr, np.sum((rs.residual / 0.05) ** 2), rtol=1e-12, atol=0)
    np.testing.assert_allclose(rs.aic, rs.chisqr + 2 * k, rtol=1e-12, atol=0)
    np.testing.assert_allclose(rs.bic, rs.chisqr + k * math.log(n), rtol=1e-12, atol=0)
    # same optimum; errors from sigma = errors from the scatter times sqrt(1/redchi_scaled)
    for key in r.params:
        np.testing.assert_allclose(rs.params[key], r.params[key], rtol=1e-6, atol=0)
        np.testing.assert_allclose(rs.stderr[key], r.stderr[key] * 0.05 / math.sqrt(r.redchi),
                                   rtol=1e-4, atol=0)


def test_profile_interval_matches_brute_force_profile():
    tau = _noisy("vft", seed=5, u=np.geomspace(2e-4, 2e-3, 25))
    u = np.geomspace(2e-4, 2e-3, 25)
    r = fit.fit_law(u, tau, "vft", sigma=0.05)
    lo, hi = r.intervals["upsilon0"]
    # brute force: refit with upsilon0 held on a fine grid; chi2 - min crosses 1 at the ends
    grid = np.linspace(lo - 0.3 * (hi - lo), hi + 0.3 * (hi - lo), 61)
    prof = np.array([fit.fit_law(u, tau, "vft", sigma=0.05, fixed={"upsilon0": v},
                                 profile=False).chisqr for v in grid]) - r.chisqr
    left = grid < r.params["upsilon0"]
    lo_bf = np.interp(1.0, prof[left][::-1], grid[left][::-1])
    hi_bf = np.interp(1.0, prof[~left], grid[~left])
    width = hi - lo
    np.testing.assert_allclose([lo, hi], [lo_bf, hi_bf], rtol=0, atol=0.01 * width)
    # and close to +-1 standard error for this nearly linear problem
    np.testing.assert_allclose(width, 2 * r.stderr["upsilon0"], rtol=0.2, atol=0)


def test_fixed_parameters_and_bounds():
    tau = _noisy("vft_p", seed=6)
    r = fit.fit_law(U, tau, "vft_p", fixed={"p": 1.0}, profile=False)
    assert r.fixed == ("p",)
    assert r.params["p"] == 1.0 and r.stderr["p"] == 0.0
    assert r.nvarys == 3
    rv = fit.fit_law(U, tau, "vft", profile=False)
    np.testing.assert_allclose(r.chisqr, rv.chisqr, rtol=1e-7, atol=0)
    rb = fit.fit_law(U, tau, "vft_p", bounds={"p": (0.5, 0.9)}, profile=False)
    assert 0.5 <= rb.params["p"] <= 0.9


def test_report_and_predict():
    tau = _noisy("vft", seed=7)
    r = fit.fit_law(U, tau, "vft")
    text = r.report()
    for word in ("vft", "AICc", "BIC", "upsilon0", "reduced chi-square", "Profile"):
        assert word in text
    np.testing.assert_allclose(r.predict(), np.log(tau) + r.residual, rtol=1e-12, atol=0)
    np.testing.assert_allclose(r.predict(U[:3]), laws.vft(U[:3], **r.params), rtol=1e-12,
                               atol=0)
    c = r.correlation()
    np.testing.assert_allclose(np.diag(c), 1.0, rtol=1e-12, atol=0)


def test_glycerol_vft_converges_without_starting_values(glycerol):
    t_k, eta = glycerol
    r = fit.fit_law(t_k, eta, "vft")
    assert r.success and not r.at_bounds
    # T0 well below the data (0 C) and positive; the fit describes the data to a few percent
    assert 50.0 < r.params["upsilon0"] < 250.0
    assert np.sqrt(np.mean(r.residual**2)) < 0.05
    assert r.intervals["upsilon0"][0] < r.params["upsilon0"] < r.intervals["upsilon0"][1]


def test_case_bootstrap_and_seed_reproducibility():
    tau = _noisy("vft", seed=8)
    r = fit.fit_law(U, tau, "vft", profile=False)
    b1 = fit.bootstrap(r, n_boot=30, kind="case", seed=11)
    b2 = fit.bootstrap(r, n_boot=30, kind="case", seed=11)
    np.testing.assert_array_equal(b1.samples["B"], b2.samples["B"])
    assert b1.kind == "case" and b1.n_boot == 30
    assert b1.samples["B"].size == 30 - b1.n_failed
    lo, hi = b1.intervals["B"]
    assert lo < r.params["B"] < hi
    with pytest.raises(ValueError, match="kind must be one of"):
        fit.bootstrap(r, kind="wild")
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(ValueError, match=r"confidence must be in \(0, 1\)"):
            fit.bootstrap(r, n_boot=30, confidence=bad)


# ----------------------------------------------------------------------------- bad input


def test_bad_input_raises_value_error_naming_the_problem():
    tau = _noisy("vft", seed=9)
    with pytest.raises(ValueError, match="tau must be > 0"):
        fit.fit_law(U, np.where(np.arange(U.size) == 3, -1.0, tau), "vft")
    with pytest.raises(ValueError, match="tau must be > 0"):
        fit.fit_law(U, np.where(np.arange(U.size) == 3, 0.0, tau), "vft")
    with pytest.raises(ValueError, match="upsilon contains NaN"):
        fit.fit_law(np.where(np.arange(U.size) == 2, np.nan, U), tau, "vft")
    with pytest.raises(ValueError, match="upsilon must be finite"):
        fit.fit_law(np.where(np.arange(U.size) == 2, np.inf, U), tau, "vft")
    with pytest.raises(ValueError, match="tau must be finite"):
        fit.fit_law(U, np.where(np.arange(U.size) == 2, np.inf, tau), "vft")
    with pytest.raises(ValueError, match="fewer points"):
        fit.fit_law(U[:3], tau[:3], "vft_p")
    with pytest.raises(ValueError, match="fewer points"):
        fit.fit_law([], [], "vft")
    with pytest.raises(ValueError, match="more points than parameters"):
        fit.fit_law(U[:3], tau[:3], "vft")
    fit.fit_law(U[:3], tau[:3], "vft", sigma=0.05, profile=False)  # allowed with sigma
    with pytest.raises(ValueError, match="all points lie at or below upsilon0"):
        fit.fit_law(U, tau, "vft", fixed={"upsilon0": 1.0})
    with pytest.raises(ValueError, match="lie at or below upsilon0"):
        fit.fit_law(U, tau, "vft", fixed={"upsilon0": float(U[5])})
    with pytest.raises(ValueError, match="all points lie at or below upsilon0"):
        fit.fit_law(U, tau, "vft", bounds={"upsilon0": (1.0, 2.0)})
    with pytest.raises(ValueError, match="shape"):
        fit.fit_law(U, tau[:-1], "vft")
    with pytest.raises(ValueError, match="one-dimensional"):
        fit.fit_law(U.reshape(4, 10), tau.reshape(4, 10), "vft")
    with pytest.raises(ValueError, match="law must be one of"):
        fit.fit_law(U, tau, "no_such_law")
    with pytest.raises(ValueError, match="'kww' is a law of rho against t.*fit_compaction"):
        fit.fit_law(U, tau, "kww")
    with pytest.raises(ValueError, match="no parameter 'q'"):
        fit.fit_law(U, tau, "vft", fixed={"q": 1.0})
    with pytest.raises(ValueError, match="low < high"):
        fit.fit_law(U, tau, "vft", bounds={"B": (1.0, 0.0)})
    with pytest.raises(ValueError, match="sigma must be > 0"):
        fit.fit_law(U, tau, "vft", sigma=-0.1)
    with pytest.raises(ValueError, match="arrhenius needs upsilon > 0"):
        fit.fit_law(U - 1e-3, tau, "arrhenius")
    with pytest.raises(ValueError, match="confidence"):
        fit.fit_law(U, tau, "vft", confidence=1.5)


def test_non_convergence_raises_fit_error(monkeypatch):
    from granex.fit import _law_fit, _least_squares

    real = _least_squares.optimize.least_squares

    def starved(*args, **kwargs):
        kwargs["max_nfev"] = 1
        return real(*args, **kwargs)

    monkeypatch.setattr(_least_squares.optimize, "least_squares", starved)
    # and vft_p's Levenberg-Marquardt on the profiled residual declining (as towards a bound)
    monkeypatch.setattr(_law_fit, "_varpro_gauss_newton", lambda *args, **kwargs: None)
    tau = _noisy("vft_p", seed=10)
    with pytest.raises(FitError, match="did not converge"):
        fit.fit_law(U, tau, "vft_p")


@pytest.mark.slow
@pytest.mark.parametrize("sigma", [0.05, None])
def test_profile_interval_coverage(sigma):
    # seeded replicates: the one-sigma profile interval of upsilon0 covers the truth about
    # 68.3 % of the time (binomial tolerance of 3 standard deviations)
    u = np.geomspace(2e-4, 2e-3, 20)
    truth = TRUE["vft"]
    n, hits = 60, 0
    for i in range(n):
        rng = np.random.default_rng(1000 + i)
        tau = np.exp(laws.vft(u, **truth) + 0.05 * rng.standard_normal(u.size))
        lo, hi = fit.fit_law(u, tau, "vft", sigma=sigma).intervals["upsilon0"]
        hits += lo < truth["upsilon0"] < hi
    p = math.erf(1 / math.sqrt(2))  # 0.6827
    assert abs(hits / n - p) < 3 * math.sqrt(p * (1 - p) / n), hits / n


def test_fit_vft_p_of_a_vft_curve_recovers_it():
    # A synthetic check with known truth: fit the paper's own law through the VFT-p fitter that
    # fit.effective_vft uses (fit.fit_vft_p)
    u = np.linspace(4e-4, 2e-3, 150)
    y = math.log(6.5e-4) + 0.0072 / (u - 1.37e-4) ** 0.95
    best = fit.fit_vft_p(u, y).params
    ln_a, b, u0, p = math.log(best["A"]), best["B"], best["upsilon0"], best["p"]
    res = ln_a + b / (u - u0) ** p - y
    assert p == pytest.approx(0.95, rel=1e-5)
    assert u0 == pytest.approx(1.37e-4, rel=1e-5)
    assert b == pytest.approx(0.0072, rel=1e-4)
    assert math.exp(ln_a) == pytest.approx(6.5e-4, rel=1e-4)
    assert np.max(np.abs(res)) < 1e-8
