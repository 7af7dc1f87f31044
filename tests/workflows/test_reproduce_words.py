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
