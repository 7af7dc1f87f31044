"""Tests of granex.model's asymptotic methods, closed form and effective VFT exponent."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest
from scipy.optimize import curve_fit

from granex import evt, fit
from granex.errors import AsymptoticValidityWarning
from granex.model import (
    EffectiveVFT,
    ExtremeEventModel,
    VFTParameters,
    paper_material,
)


def gaussian_model(**kw):
    base = dict(a0=1e-8, theta_el=1e-4, theta_f=3e-3, n=100.0)
    base.update(kw)
    return ExtremeEventModel(**base)


def closed_form_log_tau(a_s, f_s, m):
    """The paper's closed form written out by hand (Gaussian parent, Galambos constants)."""
    ln_n = math.log(m.n)
    A = (1.0 / f_s) * math.sqrt(4 * math.pi * ln_n) / m.n**2
    u0 = math.sqrt(m.a0)
    B = (m.theta_f / m.theta_el) * u0 * math.sqrt(2 * ln_n)
    u = np.sqrt(a_s)
    return np.log(A) + B / np.sqrt(u**2 - u0**2)


# ------------------------------------------------------------------ closed form


@pytest.mark.parametrize("n", [10.0, 100.0, 1e4, 1e9])
def test_paper_method_equals_the_closed_form(n):
    m = gaussian_model(n=n, theta_f=5e-3)
    a_s = np.geomspace(1.5e-8, 5e-7, 25)
    f_s = 113.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AsymptoticValidityWarning)
        lt = m.log_tau(a_s, f_s, method="paper")
    ref = closed_form_log_tau(a_s, f_s, m)
    # tau to 1e-12 relative is ln tau to 1e-12 absolute
    assert np.max(np.abs(ref)) < 700  # exp(ref) stays finite
    np.testing.assert_allclose(lt, ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.exp(lt), np.exp(ref), rtol=1e-12)
    A, B, u0 = m.vft_parameters(f_s)
    np.testing.assert_allclose(np.log(A) + B / np.sqrt(a_s - u0**2), lt, rtol=1e-12)


@pytest.mark.parametrize("parent", [evt.Laplace(), evt.StretchedExponential(0.95),
                                    evt.StudentT(4.0)], ids=lambda p: p.name)
def test_paper_method_equals_vft_parameters_for_other_parents(parent):
    # with the quantile constants: S = exp[-(x_f - c_n)/d_n], so ln tau = ln A + B/sqrt(...)
    m = gaussian_model(parent=parent, n=300.0, theta_f=8e-3)
    a_s = np.geomspace(1.5e-8, 5e-7, 10)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AsymptoticValidityWarning)
        lt = m.log_tau(a_s, 113.0, method="paper")
    c, d = evt.norming_constants(300.0, parent, kind="quantile")
    A, B, u0 = m.vft_parameters(113.0)
    assert B == pytest.approx(80.0 * 1e-4 / d, rel=1e-14)
    assert A == pytest.approx(np.exp(-c / d) / 113.0, rel=1e-14)
    np.testing.assert_allclose(lt, np.log(A) + B / np.sqrt(np.sqrt(a_s) ** 2 - u0**2),
                               rtol=0, atol=1e-12)


def test_vft_parameters_are_the_papers_expressions():
    m = gaussian_model(n=50.0, theta_el=2e-5, theta_f=4e-4, a0=1.8769e-8)
    p = m.vft_parameters(113.0)
    assert isinstance(p, VFTParameters)
    ln_n = math.log(50.0)
    assert p.upsilon0 == pytest.approx(1.37e-4, rel=1e-14)
    assert p.B == pytest.approx(20.0 * 1.37e-4 * math.sqrt(2 * ln_n), rel=1e-14)
    assert p.A == pytest.approx(math.sqrt(4 * math.pi * ln_n) / 50.0**2 / 113.0, rel=1e-14)
    # A follows tau_0: an array of frequencies gives an array of A
    A = m.vft_parameters(np.array([50.0, 100.0])).A
    np.testing.assert_allclose(A, p.A * 113.0 / np.array([50.0, 100.0]), rtol=1e-14)
    # a fixed attempt time needs no frequency
    fixed = dataclasses.replace(m, attempt=0.01)
    assert fixed.vft_parameters().A == pytest.approx(p.A * 113.0 * 0.01, rel=1e-14)


def test_vft_parameters_without_frequency_are_per_cycle():
    m = gaussian_model()
    per_cycle = m.vft_parameters()
    assert per_cycle.time_unit == "cycle"
    np.testing.assert_allclose(per_cycle.A, m.vft_parameters(113.0).A * 113.0, rtol=1e-14)
    assert tuple(per_cycle)[1:] == tuple(m.vft_parameters(113.0))[1:]


def test_vft_parameters_errors():
    walk = ExtremeEventModel(a0=1e-8, theta_el=1e-4, theta_f=3e-3, coupling="walk")
    with pytest.raises(ValueError, match="needs coupling 'fixed'"):
        walk.vft_parameters(113.0)
    with pytest.raises(ValueError, match=r"needs n > 1"):
        gaussian_model(n=1.0).vft_parameters(113.0)


@pytest.mark.parametrize("parent", [evt.Gaussian(), evt.Laplace(), evt.StretchedExponential(0.95)])
def test_from_vft_parameters_round_trip_with_cycle_attempt(parent):
    m = ExtremeEventModel.from_vft_parameters(6.5e-4, 0.0072, 1.37e-4, f_s=113.0,
                                              theta_el=3e-5, parent=parent)
    assert m.attempt == "cycle" and m.coupling == "fixed" and m.parent == parent
    assert m.a0 == pytest.approx(1.37e-4**2, rel=1e-15)
    assert m.theta_el == 3e-5
    A, B, u0 = m.vft_parameters(113.0)
    assert A == pytest.approx(6.5e-4, rel=1e-10)
    assert B == pytest.approx(0.0072, rel=1e-12)
    assert u0 == pytest.approx(1.37e-4, rel=1e-15)
    # for the Gaussian the n solved from A is the root of sqrt(4 pi ln n)/(n^2 f_s) = A
    if isinstance(parent, evt.Gaussian):
        ln_n = math.log(m.n)
        assert math.sqrt(4 * math.pi * ln_n) / m.n**2 / 113.0 == pytest.approx(6.5e-4, rel=1e-10)


def test_from_vft_parameters_with_fixed_attempt_and_identifiability():
    m = ExtremeEventModel.from_vft_parameters(6.5e-4, 0.0072, 1.37e-4, n=20.0)
    ln_n = math.log(20.0)
    assert m.attempt == pytest.approx(6.5e-4 * 20.0**2 / math.sqrt(4 * math.pi * ln_n), rel=1e-13)
    assert m.theta_f / m.theta_el == pytest.approx(0.0072 / (1.37e-4 * math.sqrt(2 * ln_n)),
                                                   rel=1e-13)
    # theta_el is not identifiable: scaling it (with theta_f) leaves tau unchanged
    m2 = ExtremeEventModel.from_vft_parameters(6.5e-4, 0.0072, 1.37e-4, n=20.0, theta_el=1e-5)
    a_s = np.geomspace(3e-8, 4e-6, 20)
    np.testing.assert_allclose(m2.log_tau(a_s, 113.0), m.log_tau(a_s, 113.0), rtol=1e-13)
    # n and theta_f/theta_el trade off: two n give the same closed form
    m3 = ExtremeEventModel.from_vft_parameters(6.5e-4, 0.0072, 1.37e-4, n=200.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AsymptoticValidityWarning)
        np.testing.assert_allclose(m3.log_tau(a_s, 113.0, "paper"),
                                   m.log_tau(a_s, 113.0, "paper"), rtol=1e-12)
    assert m3.theta_f / m3.theta_el != pytest.approx(m.theta_f / m.theta_el, rel=1e-2)


def test_from_vft_parameters_errors():
    with pytest.raises(ValueError, match="without f_s .* n must be given"):
        ExtremeEventModel.from_vft_parameters(6.5e-4, 0.0072, 1.37e-4)
    with pytest.raises(ValueError, match="n=20.0 is inconsistent with A"):
        ExtremeEventModel.from_vft_parameters(6.5e-4, 0.0072, 1.37e-4, n=20.0, f_s=113.0)
    with pytest.raises(ValueError, match="no n > 1 gives A"):
        ExtremeEventModel.from_vft_parameters(1.0, 0.0072, 1.37e-4, f_s=113.0)
    with pytest.raises(ValueError, match="B must be > 0"):
        ExtremeEventModel.from_vft_parameters(6.5e-4, -1.0, 1.37e-4, n=10.0)
    with pytest.raises(ValueError, match="n must be > 1"):
        ExtremeEventModel.from_vft_parameters(6.5e-4, 0.0072, 1.37e-4, n=1.0)


# ------------------------------------------------------------------ asymptotic methods


def test_gumbel_method_against_hand_formula():
    m = gaussian_model(n=1e4, theta_f=4e-3)
    a_s = np.array([2e-8, 5e-8, 2e-7])
    ln_n = math.log(1e4)
    c = math.sqrt(2 * ln_n) - (math.log(ln_n) + math.log(4 * math.pi)) / (2 * math.sqrt(2 * ln_n))
    d = 1 / math.sqrt(2 * ln_n)
    x = 4e-3 / (1e-4 * np.sqrt((a_s - 1e-8) / 1e-8))
    ref = np.log(-np.expm1(-np.exp(-(x - c) / d)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AsymptoticValidityWarning)
        got = m.log_fracture_probability(a_s, method="gumbel")
    np.testing.assert_allclose(got, ref, rtol=1e-12)


def test_asymptotic_methods_agree_with_exact_in_their_domain():
    # large n, moderate threshold: (x - c_n)/d_n well above 3 and S far from the n*sf tail
    # x_f = 2.44e-3 / (1e-4 sqrt(10)) = 7.72 = c_n + 5 d_n for n = 1e12
    m = gaussian_model(n=1e12, theta_f=2.44e-3)
    a_s = 1.1e-7
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        exact = m.log_fracture_probability(a_s)
        gumbel = m.log_fracture_probability(a_s, method="gumbel")
        paper = m.log_fracture_probability(a_s, method="paper")
    assert exact < math.log(1e-2)
    assert abs(gumbel - exact) < math.log(10.0)
    assert abs(paper - gumbel) < 0.05


def test_asymptotic_validity_warnings():
    m = paper_material()  # n = 3: far from the asymptotic regime
    a_s = np.array([2e-7, 1e-6])
    with pytest.warns(AsymptoticValidityWarning,
                      match=r"method 'paper' is outside its validity: .*decade"):
        m.log_tau(a_s, 113.0, method="paper")
    with pytest.warns(AsymptoticValidityWarning, match=r"\(x_f - c_n\)/d_n <= 3"):
        m.log_tau(4e-6, 113.0, method="gumbel")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m.log_tau(a_s, 113.0, method="exact")


def test_asymptotic_methods_need_more_than_one_fluctuation():
    with pytest.raises(ValueError, match="method 'gumbel' needs more than one fluctuation"):
        gaussian_model(n=1.0).log_tau(1e-6, 113.0, method="gumbel")
    walk = ExtremeEventModel(a0=1e-8, theta_el=1e-4, theta_f=1e-3, coupling="walk")
    with pytest.raises(ValueError, match="method 'paper' needs more than one fluctuation"):
        walk.log_tau(1.5e-8, 113.0, method="paper")


def test_asymptotic_methods_for_other_parents_use_quantile_constants():
    m = gaussian_model(parent=evt.Laplace(), n=1e3, theta_f=2e-3)
    assert m.norming_kind == "quantile"
    a_s = np.array([3e-8, 1e-7])
    c = -math.log(2 / 1e3) / math.sqrt(2)  # Laplace of unit variance: sf = exp(-sqrt2 x)/2
    d = 1 / math.sqrt(2)  # 1/(n f(c_n)) with f = sqrt2 sf in the tail
    x = 2e-3 / (1e-4 * np.sqrt((a_s - 1e-8) / 1e-8))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AsymptoticValidityWarning)
        got = m.log_fracture_probability(a_s, method="paper")
    np.testing.assert_allclose(got, -(x - c) / d, rtol=1e-12)


# ------------------------------------------------------------------ effective VFT exponent

# The exponents recorded in the README and granex.fit.effective_vft's docstring (paper material with
# the parent swapped, 113 Hz, Upsilon 4e-4 .. 1e-3 m^1/2).
RECORDED = {"gaussian": 1.60, "laplace": 0.95, "stretched_exponential": 0.91}


def _vft_p(u, ln_a, b, u0, p):
    return ln_a + b / (u - u0) ** p


@pytest.mark.parametrize(
    "parent", [evt.Gaussian(), evt.Laplace(), evt.StretchedExponential(0.95)],
    ids=lambda p: p.name,
)
def test_effective_vft_exponents_are_those_recorded(parent):
    m = dataclasses.replace(paper_material(), parent=parent)
    r = fit.effective_vft(m, (4e-4, 1e-3), 113.0)
    assert isinstance(r, EffectiveVFT)
    assert r.p == pytest.approx(RECORDED[parent.name], abs=0.005)
    # the fitted law reproduces the model's curve to the recorded residual
    assert r.rms < 1e-3 and r.max_abs < 3e-3
    np.testing.assert_allclose(r(r.upsilon), r.log_tau, rtol=0, atol=3e-3)
    np.testing.assert_allclose(r.log_tau, m.log_tau(r.upsilon**2, 113.0), rtol=1e-14)
    # independent refit of the same curve with scipy's curve_fit from other start values
    popt, _ = curve_fit(_vft_p, r.upsilon, r.log_tau,
                        p0=[math.log(r.A) + 0.5, r.B * 1.5, 0.5 * r.upsilon0, r.p * 0.8],
                        bounds=([-50, 0, 0, 0.05], [50, 10, 3.99e-4, 10]), maxfev=20000,
                        xtol=1e-15, ftol=1e-15, gtol=1e-15)
    assert popt[3] == pytest.approx(r.p, abs=5e-3)
    ref_rms = np.sqrt(np.mean((_vft_p(r.upsilon, *popt) - r.log_tau) ** 2))
    assert r.rms <= ref_rms * (1 + 1e-6)


def test_effective_vft_of_the_paper_method():
    # the "paper" curve is exactly ln A + B/sqrt(U^2 - U0^2); its effective p over a window
    # well above U0 is below 1 (sqrt(U^2 - U0^2) -> U far from U0), and the fit uses that curve
    m = ExtremeEventModel.from_vft_parameters(6.5e-4, 0.0072, 1.37e-4, f_s=113.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AsymptoticValidityWarning)
        r = fit.effective_vft(m, (4e-4, 1.2e-3), 113.0, method="paper")
        ref = m.log_tau(r.upsilon**2, 113.0, method="paper")
    assert r.method == "paper"
    np.testing.assert_allclose(r.log_tau, ref, rtol=1e-14)
    assert r.rms < 1e-3
    assert 0.8 < r.p < 0.95  # 0.88


def test_effective_vft_errors():
    m = paper_material()
    with pytest.raises(ValueError, match="fracture probability per cycle reaches 0.382"):
        fit.effective_vft(m, (4e-4, 2e-3), 113.0)
    with pytest.raises(ValueError, match="must start above Upsilon0"):
        fit.effective_vft(m, (1e-4, 1e-3), 113.0)
    with pytest.raises(ValueError, match="must be increasing"):
        fit.effective_vft(m, (1e-3, 5e-4), 113.0)
    with pytest.raises(ValueError, match=r"must be \(low, high\)"):
        fit.effective_vft(m, (4e-4, 6e-4, 1e-3), 113.0)
    with pytest.raises(ValueError, match="n_points must be >= 5"):
        fit.effective_vft(m, (4e-4, 1e-3), 113.0, n_points=3)
