"""fit_law's fast paths (issue 28: the variable projection's optimum taken as the fit's, Brent on
the exact profile for one nonlinear parameter, the starting grid in one call) give the optimum,
errors and profile intervals of references that share no code with granex, to 1e-6: scipy's
``curve_fit`` with the laws' derivatives written out and tight tolerances, and the profile
chi-square written out as numpy's linear least squares in ln A and B at each upsilon0.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import optimize, stats

from granex import fit, laws

U = np.geomspace(4e-4, 2e-3, 30)
_LN = {  # ln tau with ln A as the first parameter
    "vft": lambda x, la, b, u0: la + b / (x - u0),
    "vft_p": lambda x, la, b, u0, q: la + b / (x - u0) ** q,
    "sqrt_vft": lambda x, la, b, u0: la + b / np.sqrt((x - u0) * (x + u0)),
    "arrhenius": lambda x, la, b: la + b / x,
}
_JAC = {  # their derivatives, written out
    "vft": lambda x, la, b, u0: np.column_stack([np.ones_like(x), 1 / (x - u0),
                                                 b / (x - u0) ** 2]),
    "vft_p": lambda x, la, b, u0, q: np.column_stack([
        np.ones_like(x), (x - u0) ** -q, b * q * (x - u0) ** (-q - 1),
        -b * np.log(x - u0) * (x - u0) ** -q]),
    "sqrt_vft": lambda x, la, b, u0: np.column_stack([
        np.ones_like(x), (x * x - u0 * u0) ** -0.5, b * u0 * (x * x - u0 * u0) ** -1.5]),
    "arrhenius": lambda x, la, b: np.column_stack([np.ones_like(x), 1 / x]),
}
_ORDER = {"vft": ("B", "upsilon0"), "vft_p": ("B", "upsilon0", "p"),
          "sqrt_vft": ("B", "upsilon0"), "arrhenius": ("B",)}


def _data(seed, sigma):
    rng = np.random.default_rng(seed)
    y = laws.vft_p(U, **laws.PAPER_FIG1B) + 0.05 * rng.standard_normal(U.size)
    return y, (None if sigma is None else np.full(U.size, sigma))


@pytest.mark.parametrize("sigma", [None, 0.05])
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("name", list(_LN))
def test_optimum_and_errors_match_curve_fit(name, seed, sigma):
    y, s = _data(seed, sigma)
    r = fit.fit_law(U, np.exp(y), name, sigma=s, profile=False)
    p0 = [math.log(r.params["A"]) * 1.001] + [r.params[k] * 1.001 for k in _ORDER[name]]
    ref, cov = optimize.curve_fit(_LN[name], U, y, p0=p0, sigma=s, absolute_sigma=s is not None,
                                  method="trf", jac=_JAC[name], ftol=1e-15, xtol=1e-15,
                                  gtol=1e-15, max_nfev=10_000)
    got = [math.log(r.params["A"])] + [r.params[k] for k in _ORDER[name]]
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=0)
    se = np.sqrt(np.diag(cov))
    se_got = [r.stderr["A"] / r.params["A"]] + [r.stderr[k] for k in _ORDER[name]]
    np.testing.assert_allclose(se_got, se, rtol=1e-5, atol=0)


def _profile(y, w, u0):
    """min over (ln A, B) of chi^2 at upsilon0 = u0, by numpy's linear least squares."""
    sw = np.sqrt(w)
    design = np.column_stack([np.ones_like(U), 1.0 / (U - u0)]) * sw[:, None]
    coef = np.linalg.lstsq(design, y * sw, rcond=None)[0]
    r = (y - coef[0] - coef[1] / (U - u0)) * sw
    return float(r @ r)


@pytest.mark.parametrize("seed", [0, 3])
def test_profile_interval_matches_the_linear_profile(seed):
    y, s = _data(seed, 0.05)
    r = fit.fit_law(U, np.exp(y), "vft", sigma=s)
    w = 1.0 / s**2
    best = optimize.minimize_scalar(lambda v: _profile(y, w, v), bounds=(0.0, U[0] * 0.999),
                                    method="bounded", options={"xatol": 1e-14})
    np.testing.assert_allclose(r.params["upsilon0"], best.x, rtol=1e-6, atol=0)
    target = _profile(y, w, best.x) + stats.chi2.ppf(r.confidence, 1)
    lo, hi = r.intervals["upsilon0"]
    step = r.stderr["upsilon0"]
    ref_lo = optimize.brentq(lambda v: _profile(y, w, v) - target, best.x - 10 * step, best.x,
                             xtol=1e-15, rtol=1e-13)
    ref_hi = optimize.brentq(lambda v: _profile(y, w, v) - target, best.x,
                             min(best.x + 10 * step, U[0] * (1 - 1e-9)), xtol=1e-15, rtol=1e-13)
    np.testing.assert_allclose([lo, hi], [ref_lo, ref_hi], rtol=1e-6, atol=0)


def _glycerol(wt):
    """(T [K], ln viscosity) of glycerol at ``wt`` weight percent, Segur & Oberstar (1951)."""
    import csv
    import importlib.resources

    path = importlib.resources.files("granex") / "data" / \
        "glycerol_viscosity_segur_oberstar_1951.csv"
    with path.open() as fh:
        rows = [r for r in csv.DictReader(line for line in fh if not line.startswith("#"))
                if float(r["glycerol_wt_pct"]) == wt]
    return (np.array([float(r["T_C"]) for r in rows]) + 273.15,
            np.log([float(r["viscosity_cP"]) for r in rows]))


@pytest.mark.parametrize("wt", [90.0, 80.0, 50.0])  # 100 %: upsilon0 at its bound
def test_vft_p_on_published_data_matches_curve_fit(wt):
    """The two-parameter variable projection (Levenberg-Marquardt on the profiled residual)
    on measured data: the optimum and errors of curve_fit on all four parameters."""
    t, y = _glycerol(wt)
    r = fit.fit_law(t, np.exp(y), "vft_p", profile=False)
    assert not r.at_bounds
    p0 = [math.log(r.params["A"]) * 1.001] + [r.params[k] * 1.001 for k in _ORDER["vft_p"]]
    ref, cov = optimize.curve_fit(_LN["vft_p"], t, y, p0=p0, method="trf", jac=_JAC["vft_p"],
                                  ftol=1e-15, xtol=1e-15, gtol=1e-15, max_nfev=10_000)
    got = [math.log(r.params["A"])] + [r.params[k] for k in _ORDER["vft_p"]]
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=0)
    se_got = [r.stderr["A"] / r.params["A"]] + [r.stderr[k] for k in _ORDER["vft_p"]]
    np.testing.assert_allclose(se_got, np.sqrt(np.diag(cov)), rtol=1e-5, atol=0)
