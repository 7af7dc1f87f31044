"""fit_model: the exact extreme-event model fitted to tau(Upsilon)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granex import fit, laws, model

U = np.geomspace(2e-4, 2e-3, 30)
TRUE = {"A": 6.5e-4, "B": 0.004, "upsilon0": 1.37e-4}


def test_default_material_recovered_from_its_exact_curve():
    # tau from the model engineer's ExtremeEventModel at 113 Hz (attempt = one cycle)
    m = model.paper_material()
    f_s = 113.0
    tau = m.tau(U**2, f_s, method="exact")
    r = fit.fit_model(U, tau, n=m.n, f_s=f_s, profile=False)
    np.testing.assert_allclose(r.material["a0"], m.a0, rtol=1e-6, atol=0)
    np.testing.assert_allclose(r.material["theta_ratio"], m.theta_f / m.theta_el, rtol=1e-6,
                               atol=0)
    np.testing.assert_allclose(r.material["tau0_cycles"], 1.0, rtol=1e-6, atol=0)
    a, b, u0 = m.vft_parameters(f_s)
    np.testing.assert_allclose([r.params["A"], r.params["B"], r.params["upsilon0"]], [a, b, u0],
                               rtol=1e-6, atol=0)


@pytest.mark.parametrize("seed", [0, 1])
def test_gaussian_recovery_with_noise(seed):
    rng = np.random.default_rng(seed)
    tau = np.exp(laws.model_law(U, **TRUE) + 0.05 * rng.standard_normal(U.size))
    r = fit.fit_model(U, tau)
    assert r.params["beta"] == 2.0 and "beta" in r.fixed
    for k, v in TRUE.items():
        assert abs(r.params[k] - v) < 3 * r.stderr[k], k
    n = laws.MODEL_N
    np.testing.assert_allclose(r.material["a0"], r.params["upsilon0"] ** 2, rtol=1e-12, atol=0)
    np.testing.assert_allclose(r.material_stderr["a0"],
                               2 * r.params["upsilon0"] * r.stderr["upsilon0"], rtol=1e-9,
                               atol=0)
    ratio = r.params["B"] / (r.params["upsilon0"] * math.sqrt(2 * math.log(n)))
    np.testing.assert_allclose(r.material["theta_ratio"], ratio, rtol=1e-12, atol=0)
    lo, hi = r.intervals["upsilon0"]
    assert lo < r.params["upsilon0"] < hi
    # the material rebuilt as an ExtremeEventModel reproduces the fitted curve
    mm = r.to_model(theta_el=3e-5)
    np.testing.assert_allclose(mm.log_tau(U**2, 1.0), r.predict(), rtol=1e-10, atol=1e-12)
    assert "Material" in r.report()


def test_stretched_parent_recovers_beta():
    rng = np.random.default_rng(2)
    truth = {**TRUE, "beta": 1.2}
    tau = np.exp(laws.model_law(U, **truth) + 0.05 * rng.standard_normal(U.size))
    r = fit.fit_model(U, tau, parent="stretched", profile=False)
    assert "beta" in r.free
    for k, v in truth.items():
        assert abs(r.params[k] - v) < 3 * r.stderr[k], k


def test_fit_with_the_true_n_beats_another_n():
    # n enters the curve's shape (near saturation) weakly, but 5 % data over this range see it
    rng = np.random.default_rng(3)
    tau = np.exp(laws.model_law(U, **TRUE, n=10.0) + 0.05 * rng.standard_normal(U.size))
    r10 = fit.fit_model(U, tau, n=10.0, profile=False)
    r3 = fit.fit_model(U, tau, n=3.0, profile=False)
    assert r10.n == 10.0
    assert r10.chisqr < r3.chisqr
    for k, v in TRUE.items():
        assert abs(r10.params[k] - v) < 3 * r10.stderr[k], k


def test_fit_model_bad_input():
    tau = np.exp(laws.model_law(U, **TRUE))
    with pytest.raises(ValueError, match="parent must be one of"):
        fit.fit_model(U, tau, parent="laplace")
    with pytest.raises(ValueError, match="use parent='stretched'"):
        fit.fit_model(U, tau, fixed={"beta": 1.5})
    with pytest.raises(ValueError, match="n must be > 1"):
        fit.fit_model(U, tau, n=1.0)
    with pytest.raises(ValueError, match="tau must be > 0"):
        fit.fit_model(U, -tau)
    with pytest.raises(ValueError, match=r"confidence must be in \(0, 1\)"):
        fit.fit_model(U, tau, confidence=1.5)
