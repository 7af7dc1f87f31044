"""The default material reproduces the paper's Fig. 1b law at every frequency; the paper's own
Gaussian per-cycle reading does not; the three attempt mechanisms predict what they say."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.optimize import least_squares

from granex import analysis, evt, fit, laws, model

P = laws.PAPER_FIG1B
LO, HI = laws.PAPER_FIG1B_UPSILON_RANGE
FREQUENCIES = (30.0, 60.0, 113.0)


def paper_ln_tau(u):
    return np.asarray(laws.vft_p(u, P["A"], P["B"], P["upsilon0"], P["p"]))


def paper_range(f_s, n=200):
    """The paper's Upsilon range, cut where Gamma > 1 at f_s (none of it at these f_s)."""
    u = np.linspace(LO, HI, n)
    gamma = u**2 * (2 * math.pi * f_s) ** 2 / 9.81
    return u[gamma <= 1.0]


@pytest.mark.parametrize("f_s", FREQUENCIES)
def test_default_material_follows_the_papers_law_at_every_frequency(f_s):
    m = model.default_material()
    u = paper_range(f_s)
    assert u.size == 200  # Gamma <= 1 over the whole range at 30..113 Hz
    residual = m.log_tau(u**2, f_s) - paper_ln_tau(u)
    assert np.sqrt(np.mean(residual**2)) <= 0.15  # the bound
    assert np.sqrt(np.mean(residual**2)) < 0.005  # what the calibration reaches (0.0029)


@pytest.mark.parametrize(("f_s", "rms"), [(30.0, 1.43), (60.0, 0.80), (113.0, 0.43)])
def test_paper_material_misfit_is_the_stated_result(f_s, rms):
    m = model.paper_material()
    u = paper_range(f_s)
    residual = m.log_tau(u**2, f_s) - paper_ln_tau(u)
    assert np.sqrt(np.mean(residual**2)) == pytest.approx(rms, abs=0.006)


def test_default_material_constants_are_the_fit_model_optimum():
    u = np.linspace(LO, HI, 200)
    res = fit.fit_model(u, np.exp(paper_ln_tau(u)), parent="stretched", n=3.0, profile=False)
    m = model.default_material()
    assert m.n == 3.0 and m.coupling == "fixed"
    assert m.parent.beta == pytest.approx(res.params["beta"], rel=1e-6)
    assert m.a0 == pytest.approx(res.material["a0"], rel=1e-6)
    assert m.theta_f / m.theta_el == pytest.approx(res.material["theta_ratio"], rel=1e-6)
    assert m.attempt == pytest.approx(res.material["tau0"], rel=1e-6)


def test_default_material_refit_independently_with_least_squares():
    # Independent of fit_model: scipy's least_squares on the exact model built from evt.
    u = np.linspace(LO, HI, 200)
    y = paper_ln_tau(u)

    def resid(q):
        u0, ratio, tau0, beta = np.exp(q[0]), np.exp(q[1]), np.exp(q[2]), q[3]
        x = ratio * u0 / np.sqrt(u**2 - u0**2)
        return math.log(tau0) - evt.log_exceedance(x, 3.0, evt.StretchedExponential(beta)) - y

    r = least_squares(resid, [math.log(2e-4), math.log(15.0), math.log(1e-3), 1.2],
                      bounds=([math.log(1e-5), 0.0, -12.0, 0.5], [math.log(4.9e-4), 6.0, 0.0, 3.0]),
                      xtol=1e-14, ftol=1e-14)
    m = model.default_material()
    assert math.exp(r.x[0]) ** 2 == pytest.approx(m.a0, rel=2e-3)
    assert r.x[3] == pytest.approx(m.parent.beta, rel=2e-3)
    assert math.sqrt(np.mean(r.fun**2)) == pytest.approx(0.0029316, rel=1e-3)


def test_default_jump_matches_the_papers_calibration_at_the_reference_frequency():
    # A walk of jumps J every tau_x: |theta(f)|^2 = J^2/(2 pi^2 f^2 tau_x) [rad^2/Hz], so
    # tau_x = 1/(C |theta(f_ref)|^2) with C = 2 pi^2 f_ref^2/J^2 = the paper's 2 pi 1500 mrad^-2 s
    # at f_ref = 1 Hz (level in mrad^2/Hz).
    J = model.default_material().theta_f
    f_ref = 1.0
    C_mrad = 2 * math.pi**2 * f_ref**2 / (J * 1e3) ** 2
    assert C_mrad == pytest.approx(2 * math.pi * 1500.0, rel=1e-12)
    level = J**2 / (2 * math.pi**2 * f_ref**2 * 0.72)  # rad^2/Hz for tau_x = 0.72 s
    assert analysis.relaxation_time(level) == pytest.approx(0.72, rel=1e-12)


# ------------------------------------------------------------------ the three mechanisms


def _rate_model(**kw):
    base = dict(a0=5e-8, theta_el=1e-5, theta_f=1.7e-4, coupling="rate", rate=2000.0)
    base.update(kw)
    return model.ExtremeEventModel(**base)


def test_rate_coupling_counts_rate_over_f_fluctuations_per_cycle():
    m = _rate_model()
    assert m.n_fluctuations(1e-6, [30.0, 113.0, 4000.0]) == pytest.approx(
        [2000 / 30, 2000 / 113, 1.0])
    x = m.threshold(1e-6)
    # brute force 1 - F^n for the Gaussian parent from scipy, n = rate/f_s
    from scipy.stats import norm
    for f in (30.0, 113.0):
        n = 2000.0 / f
        s_ref = -math.expm1(n * norm.logcdf(x))
        assert m.fracture_probability(1e-6, f_s=f) == pytest.approx(s_ref, rel=1e-10)
        assert m.log_tau(1e-6, f) == pytest.approx(-math.log(f) - math.log(s_ref), rel=1e-10)


def test_the_mechanisms_predictions_at_fixed_upsilon():
    a_rare, a_sat = 2e-7, 5e-6  # far tail (tau >> 1 cycle); saturation (x_f = 0.1 below)
    rate = _rate_model(theta_f=1e-3)
    fixed = model.ExtremeEventModel(a0=5e-8, theta_el=1e-5, theta_f=1e-3, n=3.0, attempt=1e-3)
    cycle = model.ExtremeEventModel(a0=5e-8, theta_el=1e-5, theta_f=1e-3, n=3.0)
    f = np.array([30.0, 113.0])
    # per-cycle attempt: tau f_s collapses
    lt = cycle.log_tau(a_rare, f)
    assert lt[0] - lt[1] == pytest.approx(math.log(113.0 / 30.0), rel=1e-12)
    # fixed attempt time: tau does not depend on f_s at all
    lt = fixed.log_tau(a_rare, f)
    assert lt[0] == lt[1]
    # rate: f_s-independent in the far tail, tau -> 1/f_s at saturation
    lt = rate.log_tau(a_rare, f)
    assert np.exp(lt[0] - lt[1]) == pytest.approx(1.0, abs=1e-6)
    lt = _rate_model(theta_f=1e-5).log_tau(a_sat, f)
    assert np.exp(lt) == pytest.approx(1.0 / f, rel=1e-3)


@pytest.mark.parametrize(("kw", "match"), [
    (dict(rate=None), "rate .* is required for coupling 'rate'"),
    (dict(n=3.0), "n must be None for coupling 'rate'"),
    (dict(attempt=1e-3), "needs attempt 'cycle'"),
    (dict(rate=-1.0), "rate must be > 0"),
    (dict(coupling="fixed", n=3.0), "rate is only used by coupling 'rate'"),
])
def test_rate_coupling_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        _rate_model(**kw)


def test_rate_coupling_needs_the_frequency_for_s():
    m = _rate_model()
    with pytest.raises(ValueError, match="f_s is required for coupling 'rate'"):
        m.log_fracture_probability(1e-6)


# --- the criterion's named alternative and the degeneracy of the fit (issue 22) ------------

def test_rate_material_is_one_attempt_per_cycle_with_fluctuations_at_a_rate():
    m = model.rate_material()
    assert m.coupling == "rate" and m.attempt == "cycle"
    assert isinstance(m.parent, evt.StretchedExponential)
    assert m.rate == pytest.approx(3287.7, rel=1e-4)
    assert m.parent.beta == pytest.approx(1.0815, rel=1e-4)
    assert m.a0 == pytest.approx(46.3e-9, rel=1e-3)
    assert m.theta_f / m.theta_el == pytest.approx(18.2, rel=1e-3)
    assert m.theta_f == model.default_material().theta_f
    # n = rate/f_s fluctuations per cycle: 29 at 113 Hz
    assert float(m.n_fluctuations(1e-6, 113.0)) == pytest.approx(29.1, abs=0.05)
    # tau(x_f) from evt directly: (1/f_s)/[1 - F(x_f)^(rate/f_s)]
    a, f = 6e-7, 113.0
    x = m.theta_f / (m.theta_el * math.sqrt((a - m.a0) / m.a0))
    expected = -math.log(f) - evt.log_exceedance(x, m.rate / f, m.parent)
    assert float(m.log_tau(a, f)) == pytest.approx(float(expected), rel=1e-12)


def _domain_fit_rms(**kw):
    # fixed attempt time, stretched exponential, on the criterion's domain (f_s-independent)
    u = np.linspace(5e-4, 1.0212e-3, 100)
    r = fit.fit_model(u, np.exp(paper_ln_tau(u)), parent="stretched", profile=False, **kw)
    return math.sqrt(r.chisqr / u.size)


@pytest.mark.parametrize(("kw", "lo", "hi"), [
    (dict(n=3.0, fixed={"upsilon0": math.sqrt(1e-9)}), 0.0, 0.007),     # a0 = 1 nm
    pytest.param(dict(n=3.0, fixed={"upsilon0": math.sqrt(80e-9)}), 0.0, 0.011,
                 marks=pytest.mark.slow),                              # a0 = 80 nm
    (dict(n=3.0, fixed={"upsilon0": math.sqrt(120e-9)}), 0.0, 0.025),   # a0 = 120 nm
    (dict(n=3.0, fixed={"upsilon0": math.sqrt(200e-9)}), 0.1, 1.0),     # a0 = 200 nm: misses
    pytest.param(dict(n=3.0), 0.0, 0.0005, marks=pytest.mark.slow),     # the optimum
    pytest.param(dict(n=1.5), 0.0, 0.0005, marks=pytest.mark.slow),
    (dict(n=100.0), 0.0, 0.002),
    (dict(n=3.0, fixed={"beta": 0.8}), 0.0, 0.011),
    (dict(n=3.0, fixed={"beta": 1.6}), 0.0, 0.025),
    (dict(n=3.0, fixed={"beta": 2.0}), 0.08, 0.09),                     # Gaussian-shaped
])
def test_the_fit_pins_down_neither_a0_nor_n_nor_beta(kw, lo, hi):
    # the README's degeneracy table: each parameter held, the others refitted
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # held parameters far from the optimum warn; fine here
        rms = _domain_fit_rms(**kw)
    assert lo <= rms < hi


@pytest.mark.parametrize(("parent", "lo", "hi"),
                         [("stretched", 0.0, 0.07), ("gaussian", 0.13, 0.15)])
def test_per_cycle_attempt_at_the_stated_113_hz_alone(parent, lo, hi):
    # one frequency: a per-cycle attempt is a fixed attempt time of 1/113 s; fit_model's
    # tau0 = A n^2/sqrt(4 pi ln n) held there (n = 3)
    a_held = (1.0 / 113.0) * math.sqrt(4.0 * math.pi * math.log(3.0)) / 9.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        u = np.linspace(5e-4, 1.0212e-3, 100)
        r = fit.fit_model(u, np.exp(paper_ln_tau(u)), parent=parent, n=3.0, profile=False,
                          fixed={"A": a_held})
    assert lo <= math.sqrt(r.chisqr / u.size) < hi


def test_gaussian_with_the_papers_a0_misses_the_criterion():
    # fixed attempt time, Gaussian, a0 = Upsilon0^2 = 18.8 nm held: just outside 0.1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        u = np.linspace(5e-4, 1.0212e-3, 100)
        r = fit.fit_model(u, np.exp(paper_ln_tau(u)), parent="gaussian", n=3.0, profile=False,
                          fixed={"upsilon0": P["upsilon0"]})
    assert math.sqrt(r.chisqr / u.size) == pytest.approx(0.116, abs=0.002)


def test_the_four_free_parameters_are_nearly_collinear():
    # the README: on the criterion's domain the free fit's correlations are |r| 0.976 .. 0.999
    u = np.linspace(5e-4, 1.0212e-3, 100)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = fit.fit_model(u, np.exp(paper_ln_tau(u)), parent="stretched", n=3.0, profile=False)
    assert r.free == ("A", "B", "upsilon0", "beta")
    sd = np.sqrt(np.diag(r.covariance))
    corr = np.abs(r.covariance / np.outer(sd, sd))[np.triu_indices(4, 1)]
    assert 0.97 < corr.min() and corr.max() < 1.0
    assert round(float(corr.min()), 2) == 0.98 and round(float(corr.max()), 3) == 0.999
