"""fit_diffusion: the inset's D = D0 exp(-B/x) against weighted linear regression (numpy)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granex import fit, laws, units

U = np.linspace(5e-4, 2e-3, 12)  # Upsilon [m^1/2]
D0, B = 2e-3, 4e-3  # rad^2/s, m^1/2


def _data(seed, x=U, g=lambda x: 1.0 / x, rel=0.05):
    rng = np.random.default_rng(seed)
    return D0 * np.exp(-B * g(x) + rel * rng.standard_normal(x.size))


def test_registry_and_functions():
    assert set(laws.laws_for("D")) == {"diffusion", "diffusion_gamma"}
    np.testing.assert_allclose(laws.diffusion(U, D0, B), np.log(D0) - B / U, rtol=1e-14)
    gam = np.array([0.1, 0.5, 2.0])
    np.testing.assert_allclose(laws.diffusion_gamma(gam, D0, 0.3),
                               np.log(D0) - 0.3 / np.sqrt(gam), rtol=1e-14)
    # below zero nothing diffuses: ln D = -inf, never NaN
    assert laws.diffusion(-1.0, D0, B) == -math.inf
    assert laws.diffusion_gamma(0.0, D0, B) == -math.inf


@pytest.mark.parametrize("seed", [1, 2])
def test_fit_matches_weighted_linear_regression(seed):
    d = _data(seed)
    res = fit.fit_diffusion(U, d, sigma=0.05)
    # ln D = ln D0 - B / upsilon is a straight line in 1/upsilon: numpy's weighted polyfit
    coef, cov = np.polyfit(1.0 / U, np.log(d), 1, w=np.full(U.size, 1 / 0.05), cov="unscaled")
    assert res.params["B"] == pytest.approx(-coef[0], rel=1e-7)
    assert res.params["D0"] == pytest.approx(math.exp(coef[1]), rel=1e-7)
    assert res.stderr["B"] == pytest.approx(math.sqrt(cov[0, 0]), rel=1e-5)
    assert res.stderr["D0"] == pytest.approx(math.exp(coef[1]) * math.sqrt(cov[1, 1]), rel=1e-5)
    assert abs(res.params["B"] - B) < 3 * res.stderr["B"]
    assert abs(res.params["D0"] - D0) < 3 * res.stderr["D0"]
    # the profile interval of a linear parameter with known sigma is +/- one standard error
    lo, hi = res.intervals["B"]
    assert lo == pytest.approx(res.params["B"] - res.stderr["B"], rel=1e-5)
    assert hi == pytest.approx(res.params["B"] + res.stderr["B"], rel=1e-5)
    np.testing.assert_allclose(res.y, np.log(d), rtol=1e-14)
    np.testing.assert_allclose(res.predict(), laws.diffusion(U, **res.params), rtol=1e-12)
    np.testing.assert_allclose(res.residual, res.predict() - np.log(d), rtol=1e-9, atol=1e-12)
    assert res.observable == "ln D" and "sigma of ln D" in res.report()
    assert res.free == ("D0", "B")


def test_gamma_form_at_fixed_frequency_is_the_same_law():
    f_s = 113.0
    gam = units.gamma(U**2, f_s)  # Upsilon = sqrt(a_s)
    d = _data(3)
    r_u = fit.fit_diffusion(U, d, "diffusion", sigma=0.05)
    r_g = fit.fit_diffusion(gam, d, "diffusion_gamma", sigma=0.05)
    # sqrt(Gamma) = omega_s Upsilon / sqrt(g): B_gamma = B_upsilon omega_s / sqrt(g)
    scale = 2 * math.pi * f_s / math.sqrt(units.G)
    assert r_g.params["B"] == pytest.approx(r_u.params["B"] * scale, rel=1e-6)
    assert r_g.params["D0"] == pytest.approx(r_u.params["D0"], rel=1e-6)


def test_fixed_and_scatter_and_bootstrap():
    d = _data(4)
    r = fit.fit_diffusion(U, d)
    assert r.scale_covar
    r_fix = fit.fit_diffusion(U, d, fixed={"D0": D0}, sigma=0.05)
    assert r_fix.params["D0"] == D0 and r_fix.fixed == ("D0",)
    bs = fit.bootstrap(r, n_boot=40, seed=1)
    assert 0.5 < bs.std["B"] / r.stderr["B"] < 2.0


def test_bad_input():
    d = _data(1)
    with pytest.raises(ValueError, match="D must be > 0"):
        fit.fit_diffusion(U, -d)
    with pytest.raises(ValueError, match="upsilon must be > 0"):
        fit.fit_diffusion(U - 1e-3, d)
    with pytest.raises(ValueError, match="gamma must be > 0"):
        fit.fit_diffusion(U - 1e-3, d, "diffusion_gamma")
    with pytest.raises(ValueError, match="D must have the shape"):
        fit.fit_diffusion(U, d[:-1])
    with pytest.raises(ValueError, match="'kww' is not a diffusion law"):
        fit.fit_diffusion(U, d, "kww")
    with pytest.raises(ValueError, match="'diffusion' is a law of D against upsilon"):
        fit.fit_law(U, d, "diffusion")
    with pytest.raises(ValueError, match="no parameter 'A'"):
        fit.fit_diffusion(U, d, fixed={"A": 1.0})
    with pytest.raises(ValueError, match="fewer points"):
        fit.fit_diffusion(U[:1], d[:1], sigma=0.05)


def test_report_prints_each_parameter_with_its_unit():
    # the units of a law's parameters are the registry's (laws.Law.units): D = D0 exp(-B/Upsilon)
    # with D in rad^2/s and Upsilon in m^1/2, so D0 in rad^2/s and B in m^1/2
    u = np.linspace(5e-4, 2e-3, 12)
    d = np.exp(laws.diffusion(u, D0=1e-6, B=4e-3))
    text = fit.fit_diffusion(u, d * np.exp(0.02 * np.sin(40 * u / u[0]))).report()
    d0, b = (next(ln for ln in text.splitlines() if ln.strip().startswith(k))
             for k in ("D0 =", "B ="))
    assert " rad^2/s" in d0 and " m^1/2" in b, text
