"""Issue 22: what ``granex reproduce`` says follows from what it computed.

Each test builds data whose answer is known independently (a seeded generator written here,
closed forms), or reads the quick run's summary and checks a sentence against its numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from granex.workflows.reproduce_page import tau_check_text
from granex.workflows.synthetic import tau_check


def _points(offset, rel_c, n=12, seed=5):
    """n synthetic points: tau = tau_true exp(-offset + e_i), e_i ~ N(0, s_i), one C for all."""
    rng = np.random.default_rng(seed)
    s = rng.uniform(0.03, 0.06, n)
    e = rng.normal(0.0, s)
    tau_true = np.geomspace(0.05, 20.0, n)
    tau = tau_true * np.exp(-offset + e)
    return [{"tau_true": float(t), "tau_noise": float(x), "sigma_ln_tau": float(si),
             "sigma_ln_tau_calibration": rel_c, "ln_calibration_offset": offset,
             "z_tau": (math.log(x / t)) / math.hypot(si, rel_c),
             "z_tau_scatter": (math.log(x / t) + offset) / si}
            for t, x, si in zip(tau_true, tau, s, strict=True)], e / s


def test_the_common_calibration_offset_is_told_apart_from_the_scatter():
    # issue 22: all z(noise) of one sign came from the one C shared by every point; the
    # report must show that offset, with its error, apart from the points' scatter around it
    pts, z_true = _points(0.09, 0.053)
    tc = tau_check(pts)
    assert tc["calibration_offset"] == pytest.approx(0.09, abs=1e-12)
    assert tc["calibration_offset_stderr"] == 0.053
    assert tc["calibration_offset_z"] == pytest.approx(0.09 / 0.053)
    assert tc["scatter_max_abs_z"] == pytest.approx(np.max(np.abs(z_true)), rel=1e-9)
    assert tc["scatter_median_abs_z"] == pytest.approx(np.median(np.abs(z_true)), rel=1e-9)
    assert tc["scatter_chi2"] == pytest.approx(np.sum(z_true**2), rel=1e-9)
    assert tc["mean_ln_ratio"] == pytest.approx(
        np.mean([math.log(p["tau_noise"] / p["tau_true"]) for p in pts]), abs=1e-12)
    text = tau_check_text(tc)
    assert "ln(C / C_true) = +0.090 +- 0.053" in text
    assert f"within {tc['scatter_max_abs_z']:.2g} of their own standard errors" in text
    assert f"within {tc['total_max_abs_z']:.2g} (median {tc['total_median_abs_z']:.2g})" in text


@pytest.mark.slow
def test_reproduce_reports_the_calibration_offset_and_the_scatter(quick_results):
    out, summary, output = quick_results
    cal, synth = summary["calibration"], summary["synthetic"]
    pts = synth["points"]
    rel = cal["C_stderr"] / cal["C"] if cal["used"] else 0.0
    # the truth of C in a simulation: the jump calibration 2 pi^2 f_ref^2 / J^2
    off = math.log(cal["C"] / cal["C_jump"]) if cal["used"] else 0.0
    for p in pts:
        assert p["ln_calibration_offset"] == pytest.approx(off, abs=1e-9)
        assert p["sigma_ln_tau_total"] == pytest.approx(math.hypot(p["sigma_ln_tau"], rel))
        ln_r = math.log(p["tau_noise"] / p["tau_true"])
        assert p["z_tau"] == pytest.approx(ln_r / p["sigma_ln_tau_total"])
        assert p["z_tau_scatter"] == pytest.approx((ln_r + off) / p["sigma_ln_tau"])
    tc = synth["tau_check"]
    assert tc["calibration_offset"] == pytest.approx(off, abs=1e-9)
    for rec in synth["law_fits"]:
        a = rec["params"]["A"]
        assert a["stderr_with_calibration"] == pytest.approx(
            math.hypot(a["stderr"], a["value"] * rel))
    line = tau_check_text(tc)
    assert line in output
    html = (out / "report.html").read_text()
    assert "around it the" in html and "standard errors of the truth (median" not in html


def _d_points(curved, seed=11):
    rng = np.random.default_rng(seed)
    u = np.linspace(6e-4, 1.6e-3, 13)
    s = np.full(u.size, 0.02)
    ln_d = np.log(4e-6) - (7e-3 / u if not curved else 4e-6 / u**2) + rng.normal(0, s)
    return u, np.exp(ln_d), s


def _weighted_line_chi2(u, d, s):
    """chi-square of ln D = c - B / u by weighted least squares, written out (numpy only)."""
    X = np.column_stack([np.ones_like(u), -1.0 / u])
    w = 1.0 / s
    coef, *_ = np.linalg.lstsq(X * w[:, None], np.log(d) * w, rcond=None)
    return float(np.sum(((np.log(d) - X @ coef) * w) ** 2)), math.exp(coef[0]), coef[1]


def test_the_inset_d_law_is_tested_with_the_d_own_errors():
    from scipy import stats

    from granex.errors import PoorFitWarning
    from granex.workflows.compaction import compaction_record, compaction_section

    kw = dict(gammas=(3.0,), n_taps=(50,), replicas=2, seed=1)
    u, d, s = _d_points(curved=False)
    sec = compaction_section(u, d, s, **kw)
    chi2, d0, b = _weighted_line_chi2(u, d, s)
    assert sec.diffusion.chisqr == pytest.approx(chi2, rel=1e-6)
    assert sec.diffusion.params["D0"] == pytest.approx(d0, rel=1e-6)
    assert sec.diffusion_p_value == pytest.approx(stats.chi2.sf(chi2, 11), rel=1e-6)
    assert not sec.diffusion_rejected
    line = sec.diffusion_line()
    assert "rad^2/s" in line and "weighted by the D's own errors" in line
    assert "rejected" not in line
    # a law with another shape: its chi-square rejects it, with a warning and in the words
    u, d, s = _d_points(curved=True)
    with pytest.warns(PoorFitWarning, match="rejected by the D's own errors"):
        sec = compaction_section(u, d, s, **kw)
    chi2, _, _ = _weighted_line_chi2(u, d, s)
    assert stats.chi2.sf(chi2, 11) < 1e-3 and sec.diffusion_rejected
    rec = compaction_record(sec)
    assert rec["diffusion_test"]["rejected"] is True
    assert "the law is rejected by the data" in rec["lines"][0]
    # unweighted, nothing is tested and the words say so (no "reduced chi-square" as a test)
    sec = compaction_section(u, d, **kw)
    assert not sec.diffusion_rejected and "no test of the law" in sec.diffusion_line()


@pytest.mark.slow
def test_reproduce_fits_the_d_law_weighted_and_draws_it(quick_results):
    out, summary, output = quick_results
    pts = summary["synthetic"]["points"]
    test = summary["compaction"]["diffusion_test"]
    assert test["weighted"] is True and test["D_units"] == "rad^2/s"
    u = np.array([p["upsilon"] for p in pts])
    d = np.array([p["D"] for p in pts])
    s = np.array([p["D_err"] / p["D"] for p in pts])
    chi2, _, _ = _weighted_line_chi2(u, d, s)
    assert test["redchi"] == pytest.approx(chi2 / (len(pts) - 2), rel=1e-6)
    assert test["rejected"] == (test["p_value"] < 1e-3)
    assert test["line"] in output
    stems = {f["stem"]: f for f in summary["figures"]}
    assert "D against 1/Υ" in stems["fig1b_inset"]["title"]
    assert (out / "fig1b_inset.png").stat().st_size > 0
    if test["rejected"]:
        assert "The D law does not describe the synthetic D" in (out / "report.html").read_text()


def _kww(t, rho_inf=0.83, rho_0=0.5, tau=40.0, beta=0.8):
    return rho_inf - (rho_inf - rho_0) * np.exp(-((t / tau) ** beta))


def test_a_degenerate_best_fit_is_never_decisive():
    # issue 22: knight_log won "decisively" with tau = 8.7e7 taps (1e4 simulated) and an
    # infinite standard error. Data that saturate (a stretched exponential, seeded here)
    # and a knight_log held at such a tau: its lead over kww cannot be decisive.
    from granex import fit
    from granex.errors import DegenerateFitWarning

    t = np.arange(1.0, 10001.0)
    rng = np.random.default_rng(3)
    sig = np.full(t.size, 0.004)
    rho = _kww(t) + rng.normal(0.0, sig)
    # the regular case first: kww best, knight_log (degenerate) far behind: decisive
    c = fit.compare_compaction(t, rho, sigma=sig)
    assert c.best == "kww" and c.verdict == "decisive" and not c.caveats
    # kww held far from the data's shape: knight_log is best, with its tau far beyond the data
    with pytest.warns(DegenerateFitWarning, match="not decisive"):
        c = fit.compare_compaction(t, rho, sigma=sig,
                                   fixed={"kww": {"beta": 0.2, "tau": 5.0}})
    assert c.best == "knight_log" and c.table[1].delta_aicc > 10
    assert c.verdict == "weak"
    assert any("far outside the data" in x or "standard error" in x for x in c.caveats)
    assert "caveat: knight_log" in c.report()


def test_compaction_checks_against_the_data():
    from types import SimpleNamespace

    from granex.fit._compaction import compaction_checks

    t = np.arange(1.0, 10001.0)
    rho = _kww(t)
    sig = np.full(t.size, 0.004)
    far = SimpleNamespace(params={"rho_inf": 0.9, "rho_0": 0.5, "B": 1.0, "tau": 8.7e7},
                          stderr={"rho_inf": 0.01, "rho_0": 0.01, "B": 1.0, "tau": 1e7})
    out = compaction_checks(far, t, rho, sig)
    assert len(out) == 1 and "8.7e+07 lies far outside the data" in out[0]
    # rho_inf 0.80 with s.e. 0.001, the last 5 % of the data at 0.83 +- 0.004/sqrt(500):
    # 0.03 / hypot(0.001, 1.8e-4) = 30 standard errors short of what was reached
    passed = SimpleNamespace(params={"rho_inf": 0.80, "rho_0": 0.5, "tau": 40.0},
                             stderr={"rho_inf": 0.001, "rho_0": 0.01, "tau": 1.0})
    out = compaction_checks(passed, t, rho, sig)
    z = 0.03 / math.hypot(0.001, 0.004 / math.sqrt(500))
    assert len(out) == 1 and "below the density already reached" in out[0]
    assert f"{z:.3g} standard errors" in out[0]
    fine = SimpleNamespace(params={"rho_inf": 0.83, "rho_0": 0.5, "tau": 40.0},
                           stderr={"rho_inf": 0.001, "rho_0": 0.01, "tau": 1.0})
    assert compaction_checks(fine, t, rho, sig) == []


def test_one_verdict_table_for_every_legend():
    # issue 22: "indistinguishable" was printed for dAICc 2.5-3.9 beside a legend calling
    # 2..10 "weak": the rule that gave it (the runner-up fits as well, losing on its parameter
    # count) was not in the legend. Every legend is now written from fit.VERDICT_RULES.
    from granex import fit
    from granex.workflows.reproduce_page import build_html

    assert fit.verdict(3.0, -0.5) == "indistinguishable"
    legend = fit.verdict_legend()
    for v, rule in fit.VERDICT_RULES:
        assert f"{v}: {rule}" in legend
    assert "runner-up fits at least as well" in legend
    html = build_html({"synthetic": {"law_fits": [{"law": "vft", "params": {}}],
                                     "verdict": "indistinguishable", "best": "vft"}}, {})
    from html import escape
    assert escape(legend, quote=False) in html or escape(legend) in html


def test_the_joint_distance_is_the_likelihood_ratio():
    # issue 22: vft_p's d2 = 4.1e4 (p = 0) with every parameter 0.8-2.1 s.e. from its truth:
    # the Mahalanobis form inverted a near-singular covariance. The likelihood ratio needs no
    # inversion: checked here against its definition (a scalar minimisation over the common
    # offset) and, over seeds of data drawn from the law, against its chi-square law.
    from scipy import optimize, stats

    from granex import fit, laws
    from granex.workflows.synthetic import likelihood_ratio_distance

    truth = dict(A=5e-4, B=0.0185, upsilon0=1.8e-4, p=0.82)
    u = np.linspace(6.5e-4, 1.3e-3, 14)
    s = np.full(u.size, 0.05)
    d2s = []
    for seed in range(12):
        rng = np.random.default_rng(100 + seed)
        y = np.asarray(laws.vft_p(u, **truth)) + rng.normal(0.0, s)
        res = fit.fit_law(u, np.exp(y), "vft_p", sigma=s, profile=False)
        rec = likelihood_ratio_distance("vft_p", u, y, s, truth, res.chisqr, 0.03, 4)
        r = y - np.asarray(laws.vft_p(u, **truth))
        brute = optimize.minimize_scalar(
            lambda c, r=r: float(np.sum(((r - c) / s) ** 2) + (c / 0.03) ** 2)).fun - res.chisqr
        assert rec["d2"] == pytest.approx(max(brute, 0.0), rel=1e-6, abs=1e-9)
        assert rec["p_joint"] == pytest.approx(stats.chi2.sf(rec["d2"], 4))
        d2s.append(rec["d2"])
    # chi-square with 4 degrees of freedom: mean 4, and no draw beyond its 0.1 % tail
    assert np.mean(d2s) < 8 and max(d2s) < stats.chi2.isf(1e-3, 4), d2s


def _checks(**kw):
    base = {"psd_top_slope": -2.0, "s_first_slope": 0.9, "s_offset": 1e-9,
            "s_offset_stderr": 1e-9, "scatter_ln_tau": 0.1,
            "competitors": [{"law": "vft", "rms": 0.0042, "within_scatter": True,
                             "delta_aic_paper_range": -0.96},
                            {"law": "arrhenius", "rms": 0.17, "within_scatter": False,
                             "delta_aic_paper_range": 95.0}],
            "fracture_gap_decades": {"gumbel": 36.6, "paper": 36.6},
            "collapse_spread_upsilon": 0.047, "collapse_spread_gamma": 0.38,
            "collapse_delta_aicc_gamma": 120.0, "kappa": 0.1, "kappa_stderr": 0.06}
    return {**base, **kw}


def test_figure_checks_measure_the_figure_data():
    # seeded-free closed forms: a pure 1/f^2 spectrum, a 1/f^2 walk over a white floor, and
    # S(lag) = offset + 2 D lag with and without a visible offset
    from types import SimpleNamespace

    from granex.workflows.figures import figure_checks

    f = np.linspace(0.01, 50.0, 5000)
    lags = np.geomspace(0.01, 20.0, 300)
    dif = SimpleNamespace(offset=0.0, offset_stderr=0.0)
    walk = figure_checks({}, f, f**-2.0, (0.1, 1.0), lags, 2 * lags, dif)
    assert walk["psd_top_slope"] == pytest.approx(-2.0, abs=1e-9)
    assert walk["s_first_slope"] == pytest.approx(1.0, abs=1e-9)
    floor = figure_checks({}, f, 1e-3 * f**-2.0 + 1.0, (0.1, 1.0), lags, 1.0 + 1e-3 * lags,
                          dif)
    assert abs(floor["psd_top_slope"]) < 0.01 and floor["s_first_slope"] < 0.01


def test_each_caption_claims_only_what_its_check_found():
    from granex.workflows.figures import figure_captions

    # issue 22: "flat floor", "plateau" and "differ by less than typical experimental scatter"
    # were printed whatever the data; Arrhenius was ruled out (dAIC 95) beside that sentence
    cap = {k: v[1] for k, v in figure_captions(_checks(psd_top_slope=-0.7,
                                                       s_first_slope=0.48)).items()}
    assert "flat floor" in cap["spectrum_example"] and "without reaching" in cap[
        "spectrum_example"]
    assert "no plateau" in cap["structure_factor_example"]
    assert "less than typical experimental scatter" not in cap["fig1b_paper"]
    assert "vft (rms 0.0042) stays within" in cap["fig1b_paper"]
    assert "arrhenius departs from it by an rms of 0.17, ruled out" in cap["fig1b_paper"]
    assert "Γ is not the control parameter" in cap["collapse_gamma"]
    cap = {k: v[1] for k, v in figure_captions(_checks(psd_top_slope=-0.1, s_first_slope=0.05,
                                                       collapse_spread_gamma=0.05)).items()}
    assert "give a flat floor" in cap["spectrum_example"]
    assert "levels off on a plateau" in cap["structure_factor_example"]
    assert "not the control parameter" not in cap["collapse_gamma"]
    cap = figure_captions(_checks())["spectrum_example"][1]
    assert "continues up to the Nyquist" in cap and "floor" not in cap


@pytest.mark.slow
def test_reproduce_captions_follow_their_figure_checks(quick_results):
    from granex.workflows.figures import FLOOR_SLOPE, PLATEAU_SLOPE

    _, summary, _ = quick_results
    checks = summary["figure_checks"]
    cap = {f["stem"]: f["caption"] for f in summary["figures"]}
    floor = abs(checks["psd_top_slope"]) < FLOOR_SLOPE
    assert ("give a flat floor" in cap["spectrum_example"]) == floor
    plateau = checks["s_first_slope"] < PLATEAU_SLOPE
    assert ("levels off on a plateau" in cap["structure_factor_example"]) == plateau
    for c in checks["competitors"]:
        rms = next(r["rms"] for r in summary["paper"]["law_fits"] if r["law"] == c["law"])
        assert c["within_scatter"] == (rms < 0.1)
        word = "stay" if c["within_scatter"] else "departs"
        assert c["law"] in cap["fig1b_paper"] and word in cap["fig1b_paper"]


def test_an_indistinguishable_verdict_above_dAICc_2_says_which_rule_gave_it():
    from granex import fit
    from granex.workflows.reproduce_page import build_html

    # the nested case of fit.verdict: dAICc 3.1 but the runner-up's chi-square no worse
    assert fit.verdict(3.1, -0.2) == "indistinguishable"
    fits = [{"law": "vft", "params": {}, "delta_aicc": 0.0, "chisqr": 11.0},
            {"law": "vft_p", "params": {}, "delta_aicc": 3.1, "chisqr": 10.8}]
    html = build_html({"synthetic": {"law_fits": fits, "verdict": "indistinguishable",
                                     "best": "vft"}}, {})
    assert "vft_p trails by ΔAICc = 3.1 but fits the data at least as well" in html
    html = build_html({"synthetic": {"law_fits": fits, "verdict": "weak", "best": "vft"}}, {})
    assert "trails by" not in html


def test_a_verdict_the_replicas_do_not_share_is_not_decisive():
    from granex import fit
    from granex.workflows.compaction import CompactionRun

    t = np.arange(1.0, 2001.0)
    rng = np.random.default_rng(4)
    sig = np.full(t.size, 0.004)
    rho = _kww(t) + rng.normal(0.0, sig)
    comp = fit.compare_compaction(t, rho, sigma=sig)
    assert comp.verdict == "decisive" and comp.best == "kww"

    def run(alone):
        return CompactionRun(gamma=6.0, ratio=0.03, n_taps=t.size, replicas=len(alone),
                             rho=None, sigma=sig, comparison=comp, replica_best=alone)

    assert run(("kww", "kww")).verdict == "decisive" and not run(("kww", "kww")).caveats
    split = run(("kww", "knight_log", "kww"))
    assert split.verdict == "weak"
    assert split.caveats == ("kww is best on only 2 of the 3 replicas alone (consecutive taps "
                             "are correlated)",)


def test_the_calibration_and_d_law_sentences_follow_their_records():
    from granex.workflows.reproduce_page import build_html

    def page(**summary):
        return build_html(summary, {})

    assert "analysed with this C." in page(calibration={"used": True})
    unused = page(calibration={"used": False})
    assert "this C is an extrapolation and is not used" in unused
    assert "analysed with this C." not in unused
    test = {"weighted": True, "rejected": True, "redchi": 4.9, "p_value": 1e-7}
    assert "not the error bars" in page(compaction={"diffusion_test": {
        **test, "rms_z_D_truth": 1.06}})
    # D errors that do not match the truth: the page does not blame the law alone
    assert "not the error bars" not in page(compaction={"diffusion_test": {
        **test, "rms_z_D_truth": 4.0}})
