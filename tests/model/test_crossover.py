"""ExtremeEventModel.crossover: where fractures stop being rare, against Gamma_f."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from granex import evt, model


def _material(**kw):
    base = dict(a0=1.88e-8, theta_el=5e-5, theta_f=7.6e-4, n=3)
    base.update(kw)
    return model.ExtremeEventModel(**base)


@pytest.mark.parametrize("s_c", [0.1, 0.5, 0.8])
@pytest.mark.parametrize("n", [2.0, 3.0, 20.0])
def test_rare_limit_matches_the_gaussian_quantile(s_c, n):
    """Coupling "fixed": S_n = s_c at x_c = Phi^-1((1 - s_c)^(1/n)), a = a0 [1 + (x_f/x_c)^2]."""
    m = _material(n=n, gamma_f=1e9)  # the whole range inside the model's domain
    c = m.crossover(113.0, s_c=s_c)
    q = (1.0 - s_c) ** (1.0 / n)
    if q <= 0.5:  # S_n never reaches s_c: its ceiling is 1 - 2^-n
        assert c.a_rare == math.inf and c.limit == "gamma_f"
        return
    x_c = stats.norm.ppf(q)
    a_ref = m.a0 * (1.0 + (m.theta_f / (m.theta_el * x_c)) ** 2)
    assert c.a_rare == pytest.approx(a_ref, rel=1e-9)
    assert m.fracture_probability(c.a_rare) == pytest.approx(s_c, rel=1e-9)
    assert c.gamma_rare == pytest.approx(float(m.gamma(c.a_rare, 113.0)), rel=1e-12)
    assert c.upsilon_rare == pytest.approx(math.sqrt(c.a_rare), rel=1e-15)
    # at the crossover tau is within 1/s_c of the attempt time
    assert math.exp(float(m.log_tau(c.a_rare, 113.0))) * 113.0 == pytest.approx(1 / s_c,
                                                                                 rel=1e-9)


def test_saturation_towards_the_attempt_time():
    """As a_s grows S_n -> 1 - F(0)^n = 1 - 2^-n and tau -> tau_0 / (1 - 2^-n)."""
    m = _material(gamma_f=1e9)  # keep the whole range inside the model's domain
    c = m.crossover(113.0)
    assert c.s_max == pytest.approx(1.0 - 2.0**-3, rel=1e-12)
    a = np.geomspace(2 * m.a0, 1e10 * m.a0, 60)
    s = m.fracture_probability(a)
    x_f = m.theta_f / (m.theta_el * np.sqrt(a / m.a0 - 1.0))
    np.testing.assert_allclose(s, -np.expm1(3.0 * stats.norm.logcdf(x_f)), rtol=1e-9)
    assert (np.diff(s) > 0).all() and s[-1] < c.s_max
    assert s[-1] == pytest.approx(c.s_max, rel=1e-3)
    tau_f = np.asarray(m.tau(a, 113.0)) * 113.0  # in cycles
    assert tau_f[-1] == pytest.approx(1.0 / c.s_max, rel=1e-3)
    # walk coupling: n grows with a_s, so S_n -> 1 and tau -> tau_0
    w = model.ExtremeEventModel(a0=1.88e-8, theta_el=5e-5, theta_f=7.6e-4, coupling="walk",
                                gamma_f=1e9)
    assert w.crossover(113.0).s_max == 1.0
    assert float(w.tau(1e6 * w.a0, 113.0)) * 113.0 == pytest.approx(1.0, abs=1e-6)


def test_boundary_against_gamma_f_depends_on_frequency():
    m = model.paper_material()
    low = m.crossover(113.0)
    high = m.crossover(500.0)
    # the amplitude where fractures stop being rare does not depend on f_s ...
    assert low.a_rare == pytest.approx(high.a_rare, rel=1e-12)
    # ... but Gamma there grows as f_s^2: below Gamma_f at 113 Hz, above it at 500 Hz
    assert high.gamma_rare / low.gamma_rare == pytest.approx((500 / 113) ** 2, rel=1e-12)
    assert low.limit == "rare_events" and low.gamma_boundary == low.gamma_rare < 1.0
    assert high.limit == "gamma_f" and high.gamma_boundary == 1.0
    # at Gamma_f: close to tau_0 when the rare-event regime ended before, far above otherwise
    assert low.tau_ratio_at_gamma_f < 2.0
    assert high.tau_ratio_at_gamma_f > 10.0
    assert high.tau_ratio_at_gamma_f == pytest.approx(
        math.exp(-float(m.log_fracture_probability(high.a_f))), rel=1e-12)
    assert float(m.gamma(high.a_f, 500.0)) == pytest.approx(1.0, rel=1e-12)
    # points beyond gamma_f carry the regime "fluid", as before
    assert m.regime(1.01 * high.a_f, 500.0) == "fluid"
    assert m.regime(0.99 * high.a_f, 500.0) == "extreme"


def test_other_parent_and_bad_input():
    m = _material(parent=evt.Laplace())
    c = m.crossover(113.0)
    assert m.fracture_probability(c.a_rare) == pytest.approx(0.5, rel=1e-9)
    with pytest.raises(ValueError, match=r"s_c must be in \(0, 1\)"):
        m.crossover(113.0, s_c=1.0)
    with pytest.raises(ValueError, match="f_s must be > 0"):
        m.crossover(-1.0)
