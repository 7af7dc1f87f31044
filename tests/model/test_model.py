"""Tests of granex.model: regimes, fluctuations, exact fracture probability and tau_x."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from granex import evt, units
from granex.errors import FluidRegimeWarning
from granex.model import ExtremeEventModel, default_material, paper_material

# The paper's fit of its Fig. 1b (D'Anna et al., EPL 61, 60 (2003)), written out independently
# of granex.laws.
PAPER_A, PAPER_B, PAPER_P, PAPER_U0 = 6.5e-4, 0.0072, 0.95, 1.37e-4


def paper_log_tau(upsilon):
    return math.log(PAPER_A) + PAPER_B / (upsilon - PAPER_U0) ** PAPER_P


def make(**kw):
    base = dict(a0=1e-8, theta_el=1e-4, theta_f=1e-3, n=10.0)
    base.update(kw)
    return ExtremeEventModel(**base)


# ------------------------------------------------------------------ the paper's numbers


def test_paper_material_has_the_papers_upsilon0():
    m = paper_material()
    assert m.upsilon0 == pytest.approx(PAPER_U0, rel=1e-15)
    assert round(m.a0 * 1e9, 1) == 18.8
    assert m.parent == evt.Gaussian()
    assert (m.coupling, m.attempt, m.n) == ("fixed", "cycle", 3.0)


def test_gamma_one_at_113_hz_is_19_5_um_and_the_fluid_boundary():
    m = default_material()
    a_f = units.amplitude(m.gamma_f, 113.0)
    assert round(a_f * 1e6, 1) == 19.5
    assert m.regime(0.99 * a_f, 113.0) == "extreme"
    assert m.regime(1.01 * a_f, 113.0) == "fluid"


def test_paper_material_tracks_the_papers_fig1b_at_113_hz():
    # The calibration stated in paper_material's docstring: rms 0.45, max 1.4 in ln tau.
    m = paper_material()
    u = np.linspace(4e-4, 2e-3, 200)
    residual = m.log_tau(u**2, 113.0) - paper_log_tau(u)
    assert np.sqrt(np.mean(residual**2)) < 0.46
    assert np.max(np.abs(residual)) < 1.40
    # and the range of the paper's curve itself: 4.9e4 s down to 1.1e-2 s
    assert math.exp(paper_log_tau(4e-4)) == pytest.approx(4.86e4, rel=1e-2)
    assert math.exp(paper_log_tau(2e-3)) == pytest.approx(1.09e-2, rel=1e-2)


def test_paper_material_calibration_is_reproduced_by_a_refit():
    # Independent refit: for each integer n, the best theta_f/theta_el by a bounded scalar
    # minimisation of the same least-squares objective; n = 3 must be best, at ratio 15.2.
    from scipy.optimize import minimize_scalar

    u = np.linspace(4e-4, 2e-3, 200)
    target = paper_log_tau(u)
    m0 = paper_material()

    def cost(ratio, n):
        m = ExtremeEventModel(a0=m0.a0, theta_el=1.0, theta_f=ratio, n=n)
        return float(np.sum((m.log_tau(u**2, 113.0) - target) ** 2))

    fits = {n: minimize_scalar(cost, bounds=(5.0, 40.0), args=(n,), method="bounded",
                               options={"xatol": 1e-6}) for n in (2, 3, 4, 5)}
    best_n = min(fits, key=lambda n: fits[n].fun)
    assert best_n == 3
    assert fits[3].x == pytest.approx(m0.theta_f / m0.theta_el, abs=0.01)


# ------------------------------------------------------------------ regimes


def test_regime_boundary_at_a0_is_exact():
    m = make()
    above = np.nextafter(m.a0, np.inf)
    assert m.regime(m.a0, 100.0) == "elastic"
    assert m.regime(above, 100.0) == "extreme"
    assert m.sigma(m.a0) == 0.0
    assert m.threshold(m.a0) == math.inf
    assert m.log_tau(m.a0, 100.0) == math.inf
    assert m.tau(m.a0, 100.0) == math.inf
    assert m.log_fracture_probability(m.a0) == -math.inf
    assert m.fracture_probability(m.a0) == 0.0
    # just above a0: tiny sigma, huge but finite threshold and tau
    assert m.sigma(above) > 0
    assert math.isfinite(m.threshold(above))
    assert math.isfinite(m.log_tau(above, 100.0))
    assert m.log_tau(above, 100.0) > 1e6


def test_regime_boundary_at_gamma_f_is_exact():
    a_s, f_s = 3e-6, 113.0
    gam = a_s * (2 * math.pi * f_s) ** 2 / 9.81
    on = make(gamma_f=gam)
    below = make(gamma_f=np.nextafter(gam, 0.0))
    assert on.regime(a_s, f_s) == "extreme"
    assert below.regime(a_s, f_s) == "fluid"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        on.log_tau(a_s, f_s)
    with pytest.warns(FluidRegimeWarning, match=r"1 point\(s\) lie in the fluid regime"):
        below.log_tau(a_s, f_s)


def test_fluid_takes_precedence_over_elastic():
    m = make()
    # a_s < a0 at a frequency so high that Gamma > 1
    assert m.regime(0.5e-8, 1e4) == "fluid"
    with pytest.warns(FluidRegimeWarning):
        assert m.log_tau(0.5e-8, 1e4) == math.inf


def test_elastic_points_give_inf_without_runtime_warnings():
    m = make()
    a_s = np.array([0.0, 1e-9, 1e-8, 2e-8, 1e-6])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lt = m.log_tau(a_s, 100.0)
        t = m.tau(a_s, 100.0)
        s = m.fracture_probability(a_s)
        x = m.threshold(a_s)
    np.testing.assert_array_equal(lt[:3], np.inf)
    np.testing.assert_array_equal(t[:3], np.inf)
    np.testing.assert_array_equal(s[:3], 0.0)
    np.testing.assert_array_equal(x[:3], np.inf)
    assert np.all(np.isfinite(lt[3:])) and not np.isnan(lt).any()


# ------------------------------------------------------------------ formulas


def test_sigma_threshold_n_against_hand_formulas():
    m = make(a0=2e-8, theta_el=3e-5, theta_f=4e-4, n=7.0)
    a_s = np.array([4e-8, 1e-7, 5e-6])
    sigma = 3e-5 * np.sqrt((a_s - 2e-8) / 2e-8)
    np.testing.assert_allclose(m.sigma(a_s), sigma, rtol=1e-14)
    np.testing.assert_allclose(m.threshold(a_s), 4e-4 / sigma, rtol=1e-14)
    np.testing.assert_array_equal(m.n_fluctuations(a_s), 7.0)
    np.testing.assert_allclose(m.walk_steps(a_s), (a_s - 2e-8) / 2e-8, rtol=1e-14)


def test_exact_tau_against_scipy_where_it_does_not_underflow():
    from scipy.stats import laplace, norm

    a_s = np.array([2e-7, 1e-6, 5e-6])
    f_s = 113.0
    for parent, ref in ((evt.Gaussian(), norm()), (evt.Laplace(), laplace(scale=1 / np.sqrt(2)))):
        m = make(parent=parent)
        x = 1e-3 / (1e-4 * np.sqrt((a_s - 1e-8) / 1e-8))
        s_ref = 1.0 - ref.cdf(x) ** 10
        np.testing.assert_allclose(m.fracture_probability(a_s), s_ref, rtol=1e-9)
        np.testing.assert_allclose(m.tau(a_s, f_s), 1 / (f_s * s_ref), rtol=1e-9)


def test_attempt_time_in_seconds():
    m = make(attempt=0.25)
    assert m.tau0() == 0.25
    np.testing.assert_array_equal(m.tau0(np.array([10.0, 100.0])), [0.25, 0.25])
    a_s = 1e-6
    assert m.log_tau(a_s, 100.0) == pytest.approx(
        math.log(0.25) - m.log_fracture_probability(a_s), rel=1e-15)
    # for attempt "cycle" tau_0 = 1/f_s and f_s is required
    c = make()
    assert c.tau0(200.0) == pytest.approx(5e-3, rel=1e-15)
    with pytest.raises(ValueError, match="f_s is required for attempt 'cycle'"):
        c.tau0()


def test_tau_decreases_with_amplitude_and_scales_as_one_over_f():
    m = make()
    a_s = np.geomspace(1.01e-8, 1e-5, 300)
    lt = m.log_tau(a_s, 50.0)
    assert np.all(np.diff(lt) < 0)
    np.testing.assert_allclose(m.log_tau(a_s, 100.0), lt - math.log(2.0), rtol=1e-13)


def test_walk_coupling_is_finite_continuous_and_monotone_above_a0():
    m = ExtremeEventModel(a0=1e-8, theta_el=1e-4, theta_f=1e-3, coupling="walk")
    a_s = np.linspace(1e-8, 5e-8, 4001)[1:]
    n = m.n_fluctuations(a_s)
    steps = (a_s - 1e-8) / 1e-8
    np.testing.assert_allclose(n, np.maximum(steps, 1.0), rtol=1e-12)
    assert m.n_fluctuations(1e-8) == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lt = m.log_tau(a_s, 113.0)
    assert np.all(np.isfinite(lt))
    assert np.all(np.diff(lt) < 0)
    # continuity across N = 1 (a_s = 2 a0)
    i = np.searchsorted(a_s, 2e-8)
    assert abs(lt[i] - lt[i - 1]) < 1e-2 * abs(lt[i])
    # the walk value against its definition: S = 1 - F(x_f)^N
    a = 31e-9
    x = 1e-3 / (1e-4 * math.sqrt(2.1))
    assert m.log_fracture_probability(a) == pytest.approx(
        float(evt.log_exceedance(x, 2.1, evt.Gaussian())), rel=1e-12)


# ------------------------------------------------------------------ shapes


def test_broadcasting_and_scalars():
    m = make()
    a_s = np.array([1e-9, 1e-7, 1e-6])
    f_s = np.array([[50.0], [100.0]])
    assert m.log_tau(a_s, f_s).shape == (2, 3)
    assert m.regime(a_s, f_s).shape == (2, 3)
    assert m.regime(a_s, f_s)[1, 0] == "elastic"
    assert isinstance(m.log_tau(1e-6, 100.0), float)
    assert isinstance(m.tau(1e-6, 100.0), float)
    assert isinstance(m.regime(1e-6, 100.0), str)
    assert isinstance(m.sigma(1e-6), float)
    assert isinstance(m.threshold(1e-6), float)
    assert isinstance(m.n_fluctuations(1e-6), float)
    assert isinstance(m.fracture_probability(1e-6), float)
    assert isinstance(m.log_fracture_probability(1e-6), float)
    assert m.log_tau([1e-6], 100.0).shape == (1,)
    assert m.log_tau(np.array([]), 100.0).shape == (0,)
    assert m.regime(np.array([]), 100.0).shape == (0,)
    np.testing.assert_allclose(m.log_tau(a_s, f_s)[1], [m.log_tau(a, 100.0) for a in a_s],
                               rtol=1e-15)


# ------------------------------------------------------------------ validation


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (dict(a0=0.0), "a0 must be > 0"),
        (dict(a0=-1e-8), "a0 must be > 0"),
        (dict(a0=float("nan")), "a0 contains NaN"),
        (dict(theta_el=0.0), "theta_el must be > 0"),
        (dict(theta_f=-1.0), "theta_f must be > 0"),
        (dict(n=0.5), "n must be >= 1"),
        (dict(n=None), "n .* is required for coupling 'fixed'"),
        (dict(coupling="random"), "coupling must be one of 'fixed', 'walk', 'rate'; got 'random'"),
        (dict(coupling="walk"), "n must be None for coupling 'walk'"),
        (dict(parent="gaussian"), "parent must be a granex.evt.Parent"),
        (dict(attempt="second"), "attempt must be 'cycle' or a positive number of seconds"),
        (dict(attempt=-1.0), "attempt must be > 0"),
        (dict(attempt=True), "attempt must be 'cycle' or a positive number"),
        (dict(gamma_f=0.0), "gamma_f must be > 0"),
        (dict(g=-9.81), "g must be > 0"),
    ],
)
def test_bad_parameters_raise(kw, match):
    with pytest.raises(ValueError, match=match):
        make(**kw)


def test_bad_inputs_raise():
    m = make()
    with pytest.raises(ValueError, match="a_s must be >= 0"):
        m.log_tau(-1e-6, 100.0)
    with pytest.raises(ValueError, match="a_s contains NaN"):
        m.sigma([1e-6, float("nan")])
    with pytest.raises(ValueError, match="a_s must be finite"):
        m.threshold(float("inf"))
    with pytest.raises(ValueError, match="f_s must be > 0"):
        m.log_tau(1e-6, 0.0)
    with pytest.raises(ValueError, match="f_s must be finite"):
        m.regime(1e-6, float("inf"))
    with pytest.raises(ValueError, match="method must be one of 'exact', 'gumbel', 'paper'"):
        m.log_tau(1e-6, 100.0, method="asymptotic")
    with pytest.raises(ValueError, match=r"a_s of shape \(3,\) and f_s of shape \(2,\) do not"):
        m.log_tau(np.ones(3) * 1e-6, np.ones(2) * 100.0)


def test_model_is_frozen():
    m = make()
    with pytest.raises(AttributeError):
        m.a0 = 2e-8  # type: ignore[misc]


# ------------------------------------------------------------------ brute-force Monte Carlo


def _amplitude_for_probability(m, s_target):
    """a_s at which 1 - F(x_f)^n = s_target, through the parent's quantile function."""
    x = float(m.parent.ppf((1.0 - s_target) ** (1.0 / m.n)))
    sigma = m.theta_f / x
    return m.a0 * (1.0 + (sigma / m.theta_el) ** 2)


@pytest.mark.parametrize(
    ("parent", "n", "s_target", "expected_events"),
    [
        (evt.Gaussian(), 10, 2e-4, 500),
        (evt.Gaussian(), 10, 1e-3, 2000),
        (evt.Gaussian(), 100, 1e-2, 2000),
        (evt.Gaussian(), 1000, 1e-1, 2000),
        (evt.Laplace(), 30, 3e-3, 2000),
        (evt.StretchedExponential(0.95), 100, 1e-2, 2000),
        (evt.StudentT(5.0), 50, 5e-3, 2000),
    ],
)
def test_exact_fracture_rate_matches_brute_force_maxima(parent, n, s_target, expected_events):
    m = make(n=float(n), parent=parent, theta_el=2e-5, theta_f=5e-4)
    a_s = _amplitude_for_probability(m, s_target)
    s_model = m.fracture_probability(a_s)
    # explicit maxima of n draws per cycle, the fluctuations being sigma X
    rng = np.random.default_rng(20030101 + n)
    n_cycles = int(round(expected_events / s_target))
    sigma = m.sigma(a_s)
    events = 0
    for start in range(0, n_cycles, 20000):
        rows = min(20000, n_cycles - start)
        maxima = sigma * parent.rvs(size=(rows, n), rng=rng).max(axis=1)
        events += int(np.count_nonzero(maxima > m.theta_f))

    def z_score(s):
        return (events - n_cycles * s) / math.sqrt(n_cycles * s * (1 - s))

    assert abs(z_score(s_model)) < 4.0, (events, n_cycles * s_model)
    # the test has the power to see a model with 30 % more fluctuations per cycle
    wrong = dataclasses.replace(m, n=1.3 * n).fracture_probability(a_s)
    assert abs(z_score(wrong)) > 4.0
    # the chosen amplitude is where intended (a check on the quantile route, not the model)
    assert s_model == pytest.approx(s_target, rel=1e-6)


def test_walk_fracture_rate_matches_brute_force():
    # coupling "walk" at integer N = 40: n = N fluctuations of width theta_el sqrt(N)
    m = ExtremeEventModel(a0=1e-8, theta_el=1e-4, theta_f=1.8e-3, coupling="walk")
    a_s = 41e-8
    s_model = m.fracture_probability(a_s)
    assert 1e-3 < s_model < 1e-1
    rng = np.random.default_rng(7)
    n_cycles = int(round(2000 / s_model))
    maxima = m.sigma(a_s) * evt.Gaussian().rvs(size=(n_cycles, 40), rng=rng).max(axis=1)
    events = int(np.count_nonzero(maxima > m.theta_f))
    z = (events - n_cycles * s_model) / math.sqrt(n_cycles * s_model * (1 - s_model))
    assert abs(z) < 4.0
