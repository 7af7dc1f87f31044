"""Tests of granex.laws: closed forms against mpmath, the paper's Fig. 1b, registry-wide checks."""

from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest

from granex import laws

mp.mp.dps = 50

# One typical parameter set per registered law (Upsilon-like scale, m^1/2).
TYPICAL = {
    "vft": {"A": 6.5e-4, "B": 0.0072, "upsilon0": 1.37e-4},
    "vft_p": dict(laws.PAPER_FIG1B),
    "arrhenius": {"A": 1e-3, "B": 0.004},
    "sqrt_vft": {"A": 6.5e-4, "B": 0.004, "upsilon0": 1.37e-4},
    "model": {"A": 6.5e-4, "B": 0.004, "upsilon0": 1.37e-4, "beta": 1.5},
}


def _mp_stretched_log_sf(x, beta):
    """ln P[X > x] of the unit-variance symmetric stretched exponential, in mpmath."""
    beta = mp.mpf(beta)
    s = mp.sqrt(mp.gamma(1 / beta) / mp.gamma(3 / beta))
    return mp.log(mp.gammainc(1 / beta, (x / s) ** beta, mp.inf, regularized=True) / 2)


def _mp_model(u, A, B, upsilon0, beta, n=laws.MODEL_N):
    u, A, B, u0, n = (mp.mpf(v) for v in (u, A, B, upsilon0, n))
    if u <= u0:
        return mp.inf
    ln_n = mp.log(n)
    x = B / (mp.sqrt(2 * ln_n) * mp.sqrt(u**2 - u0**2))
    if beta == 2.0:
        log_sf = mp.log(mp.erfc(x / mp.sqrt(2)) / 2)
    else:
        log_sf = _mp_stretched_log_sf(x, beta)
    log_s = mp.log(-mp.expm1(n * mp.log1p(-mp.exp(log_sf))))
    return mp.log(A) + 2 * ln_n - mp.log(4 * mp.pi * ln_n) / 2 - log_s


def _mp_reference(name, u, params):
    u = mp.mpf(u)
    A, B = mp.mpf(params["A"]), mp.mpf(params["B"])
    if name == "vft":
        u0 = mp.mpf(params["upsilon0"])
        return mp.inf if u <= u0 else mp.log(A) + B / (u - u0)
    if name == "vft_p":
        u0, p = mp.mpf(params["upsilon0"]), mp.mpf(params["p"])
        return mp.inf if u <= u0 else mp.log(A) + B / (u - u0) ** p
    if name == "arrhenius":
        return mp.inf if u <= 0 else mp.log(A) + B / u
    if name == "sqrt_vft":
        u0 = mp.mpf(params["upsilon0"])
        return mp.inf if u <= u0 else mp.log(A) + B / mp.sqrt(u**2 - u0**2)
    if name == "model":
        return _mp_model(u, params["A"], params["B"], params["upsilon0"], params["beta"])
    raise KeyError(name)


ALL_LAWS = sorted(laws.laws_for("tau"))
GRID = np.array([-1e-3, 0.0, 1e-4, 1.37e-4, 1.3700001e-4, 1.5e-4, 2e-4, 5e-4, 1e-3, 3e-3, 1e-2])


def test_every_law_has_a_reference_and_typical_parameters():
    assert set(TYPICAL) == set(laws.laws_for("tau"))
    for name in ALL_LAWS:
        _mp_reference(name, 1e-3, TYPICAL[name])


@pytest.mark.parametrize("name", ALL_LAWS)
def test_law_matches_mpmath_reference(name):
    law = laws.get_law(name)
    params = TYPICAL[name]
    got = law(GRID, **params)
    assert got.shape == GRID.shape
    ref = np.array([float(_mp_reference(name, u, params)) for u in GRID])
    inf = np.isinf(ref)
    np.testing.assert_array_equal(np.isinf(got), inf)
    assert np.all(got[inf] > 0)
    np.testing.assert_allclose(got[~inf], ref[~inf], rtol=1e-11, atol=0)


@pytest.mark.parametrize("name", ALL_LAWS)
def test_law_fast_path_equals_public_function(name):
    law = laws.get_law(name)
    params = TYPICAL[name]
    np.testing.assert_allclose(law.evaluate(GRID, params), law(GRID, **params), rtol=1e-14,
                               atol=0)


@pytest.mark.parametrize("name", ALL_LAWS)
def test_law_is_inf_below_threshold_never_nan_and_decreasing(name):
    law = laws.get_law(name)
    params = TYPICAL[name]
    u0 = params.get("upsilon0", 0.0)
    below = np.array([u0 - 1.0, u0 - 1e-6, u0, np.nextafter(u0, -np.inf)])
    assert np.all(law(below, **params) == np.inf)
    # just above the threshold and far above it: finite or +inf, never NaN
    edge = u0 + np.array([1e-300, 1e-30, 1e-20, 1e-12, 1e-9, 1e-6, 1.0, 1e3, 1e300])
    got = law(edge, **params)
    assert not np.any(np.isnan(got))
    above = np.geomspace(u0 + 1e-6, u0 + 1e-1, 200)
    vals = law(above, **params)
    assert np.all(np.isfinite(vals))
    assert np.all(np.diff(vals) <= 0)


@pytest.mark.parametrize("name", ALL_LAWS)
def test_law_with_zero_b_is_flat_and_inf_below(name):
    params = {**TYPICAL[name], "B": 0.0}
    u0 = params.get("upsilon0", 0.0)
    got = laws.get_law(name)(np.array([u0, np.nextafter(u0, 1.0), u0 + 1e-3]), **params)
    assert got[0] == np.inf
    assert not np.any(np.isnan(got))
    if name != "model":  # B = 0 in the model is x_f = 0: certain fracture, tau = tau0
        np.testing.assert_allclose(got[1:], np.log(params["A"]), rtol=1e-14, atol=0)


@pytest.mark.parametrize("name", ALL_LAWS)
def test_law_scalar_in_scalar_out_and_shapes(name):
    law = laws.get_law(name)
    params = TYPICAL[name]
    x = law(1e-3, **params)
    assert isinstance(x, float)
    grid = np.full((2, 3), 1e-3)
    assert law(grid, **params).shape == (2, 3)
    assert law(np.array([]), **params).shape == (0,)


@pytest.mark.parametrize("name", ALL_LAWS)
def test_law_rejects_bad_input(name):
    law = laws.get_law(name)
    params = TYPICAL[name]
    with pytest.raises(ValueError, match="upsilon contains NaN"):
        law(np.array([1e-3, np.nan]), **params)
    with pytest.raises(ValueError, match="upsilon must be finite"):
        law(np.inf, **params)
    with pytest.raises(ValueError, match="A must be > 0"):
        law(1e-3, **{**params, "A": 0.0})
    with pytest.raises(ValueError, match="B must be >= 0"):
        law(1e-3, **{**params, "B": -1.0})
    missing = dict(params)
    missing.pop("B")
    with pytest.raises(ValueError, match="needs parameter"):
        law(1e-3, **missing)
    with pytest.raises(ValueError, match="has no parameter"):
        law(1e-3, **params, kappa=1.0)


@pytest.mark.parametrize("name", ALL_LAWS)
def test_registry_entries_are_consistent(name):
    law = laws.LAWS[name]
    assert law.name == name
    assert set(law.bounds) == set(law.param_names)
    assert set(law.nonlinear) <= set(law.param_names)
    for lo, hi in law.bounds.values():
        assert lo < hi
    assert law.bounds["A"][0] >= 0
    assert isinstance(law.formula, str) and "tau" in law.formula


def test_get_law_unknown_name():
    with pytest.raises(ValueError, match="law must be one of"):
        laws.get_law("no_such_law")
    assert laws.get_law(laws.LAWS["vft"]) is laws.LAWS["vft"]


def test_paper_fig1b_curve():
    p = laws.PAPER_FIG1B
    assert dict(p) == {"A": 6.5e-4, "B": 0.0072, "p": 0.95, "upsilon0": 1.37e-4}
    for u in (5e-4, 1e-3):
        ref = mp.log(mp.mpf("6.5e-4")) + mp.mpf("0.0072") / (mp.mpf(u) - mp.mpf("1.37e-4")) ** (
            mp.mpf("0.95")
        )
        np.testing.assert_allclose(laws.vft_p(u, **p), float(ref), rtol=1e-13, atol=0)
    lo, hi = laws.PAPER_FIG1B_UPSILON_RANGE
    tau = np.exp(laws.vft_p(np.geomspace(lo, hi, 50), **p))
    # the figure's ordinate: about 1e-2 s to a few 1e2 s
    assert 5e-3 < tau.min() < 2e-2
    assert 1e2 < tau.max() < 1e3
    assert np.all(np.diff(tau) < 0)


def test_upsilon0_is_a_19_nm_displacement():
    np.testing.assert_allclose(laws.PAPER_FIG1B["upsilon0"] ** 2, 18.77e-9, rtol=1e-3, atol=0)


def test_model_law_gaussian_equals_stretched_beta_2_limit():
    # beta = 2 uses the Gaussian; a beta next to 2 must give nearly the same curve
    u = np.array([2e-4, 5e-4, 1e-3])
    g = laws.model_law(u, A=6.5e-4, B=0.004, upsilon0=1.37e-4, beta=2.0)
    s = laws.model_law(u, A=6.5e-4, B=0.004, upsilon0=1.37e-4, beta=2.0 + 1e-9)
    np.testing.assert_allclose(g, s, rtol=1e-7, atol=0)


def test_model_law_tends_to_tau0_when_fracture_is_certain():
    # x_f -> 0: S_n -> 1 - 2^-n, tau -> tau0 / (1 - 2^-n)
    n = laws.MODEL_N
    tau0 = 6.5e-4 * n**2 / np.sqrt(4 * np.pi * np.log(n))
    got = laws.model_law(1.0, A=6.5e-4, B=1e-12, upsilon0=1.37e-4)
    np.testing.assert_allclose(got, np.log(tau0 / (1 - 0.5**n)), rtol=1e-9, atol=0)


@pytest.mark.parametrize("beta", [2.0, 1.0, 0.95, 3.0])
def test_model_law_equals_extreme_event_model(beta):
    from granex import evt
    from granex.model import ExtremeEventModel

    A, B, u0, n = 6.5e-4, 0.004, 1.37e-4, laws.MODEL_N
    parent = evt.Gaussian() if beta == 2.0 else evt.StretchedExponential(beta)
    tau0 = A * n**2 / np.sqrt(4 * np.pi * np.log(n))
    m = ExtremeEventModel(a0=u0**2, theta_el=5e-5, theta_f=5e-5 * B / (u0 * np.sqrt(2 * np.log(n))),
                          n=n, parent=parent, attempt=tau0)
    u = np.array([1.2e-4, 1.37e-4, 1.5e-4, 3e-4, 1e-3, 3e-3])
    ref = m.log_tau(u**2, 1.0, method="exact")
    got = laws.model_law(u, A=A, B=B, upsilon0=u0, beta=beta)
    np.testing.assert_array_equal(np.isinf(got), np.isinf(ref))
    fin = np.isfinite(ref)
    np.testing.assert_allclose(got[fin], ref[fin], rtol=1e-10, atol=1e-12)
    if beta == 2.0:
        m2 = ExtremeEventModel.from_vft_parameters(A, B, u0, n=n)
        np.testing.assert_allclose(got[fin], m2.log_tau(u[fin] ** 2, 1.0), rtol=1e-10, atol=1e-12)
