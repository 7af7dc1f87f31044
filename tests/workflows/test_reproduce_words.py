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
