"""A corner too slow to detect: D's one-sided systematic and the lag window that bounds it.

A bound probe (conftest.make_lab_record(relax=), written without granex) whose corner lies
below what the corner test can see is analysed as a free walk; its S(t) saturates in the
lag window, so D read as a free walk's slope is low. On a record with no corner found,
:func:`granex.analysis.summarize` ends the window by 1/8 of the fastest corner the test
misses (:func:`granex.analysis.corner.detection_limit`) and states what such a corner
would still cost as D's one-sided (upward) systematic: D's interval is
``D - stderr .. D + stderr_up``. The truth: D = jump^2 / (2 tau).
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from granex import analysis
from granex.analysis import corner as corner_mod
from granex.analysis.structure import saturation_factor
from granex.errors import AnalysisWarning
from granex.workflows.analyze_fit_pages import analysis_html
from granex.workflows.records import analysis_record

FS = 250.0


def _run(x, truth):
    c = analysis.calibration_from_jump(truth["jump"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnalysisWarning)
        return analysis.summarize(x, FS, C=c, C_units="rad^-2 s")


def _z(s, truth):
    """D's z with the one-sided error: the upward one where the truth lies above."""
    d = s.diffusion
    err = d.stderr_up if truth["D"] > d.D else d.stderr
    return (d.D - truth["D"]) / err


def test_saturation_factor_is_the_least_squares_slope():
    # the slope of tau (1 - e^{-t/tau}) fitted by a line (numpy's polyfit), over the line's
    t = np.linspace(0.4, 1.2, 201)
    res = analysis.DiffusionResult(D=1.0, stderr=0.1, offset=0.0, offset_stderr=0.0,
                                   covariance=np.eye(2), lags=t, msd=2 * t)
    for tau in (2.0, 7.8, 100.0):
        slope = np.polyfit(t, tau * -np.expm1(-t / tau), 1)[0]
        assert saturation_factor(res, tau) == pytest.approx(slope, rel=1e-9)
    # with a line's 1 - cos term fitted alongside: numpy's least squares on the same columns
    f = 3.3
    design = np.column_stack([t, np.ones_like(t), 1 - np.cos(2 * np.pi * f * t)])
    ref = np.linalg.lstsq(design, 7.8 * -np.expm1(-t / 7.8), rcond=None)[0][0]
    lined = dataclasses.replace(res, line_frequencies=(f,))
    assert saturation_factor(lined, 7.8) == pytest.approx(ref, rel=1e-9)
    with pytest.raises(ValueError, match="relaxation"):
        saturation_factor(res, 0.0)


def test_the_detection_limit_is_where_the_test_reaches_its_threshold(lab_record):
    # fed the expected ordinates of a Lorentzian, the corner test finds a corner just above
    # the limit and none just below: the limit and the test are the same rule
    x, _ = lab_record(600.0, sample_rate=FS, tau=10.0, seed=1)
    sp = analysis.power_spectrum(x, FS, nperseg=2**15, full_output=True)
    limit = corner_mod.detection_limit(sp) / sp.df  # [bins]
    assert 1.0 < limit < 10.0
    rows = corner_mod._expectations(sp.window, sp.detrend)
    k = np.arange(1, 17, dtype=np.float64)
    i = int(np.searchsorted(corner_mod._GRID, limit))
    for j, found in ((i + 1, True), (i - 2, False)):
        psd = sp.psd.copy()
        psd[:16] = rows[j + 1] / k**2
        c = corner_mod.detect_corner(dataclasses.replace(sp, psd=psd))
        assert (c is not None) is found, (j, limit)
    # more segments see a slower corner (fewer bins)
    coarse = analysis.power_spectrum(x, FS, nperseg=2**13, full_output=True)
    assert corner_mod.detection_limit(coarse) / coarse.df < limit


def test_a_record_without_a_corner_states_the_systematic(lab_record):
    x, truth = lab_record(600.0, sample_rate=FS, tau=10.0, relax=20.0, seed=5000)
    s = _run(x, truth)
    d = s.diffusion
    assert s.corner is None
    assert d.systematic_up > 0 and d.stderr_up > d.stderr
    # the window ends by an eighth of the hidden corner's relaxation time
    assert d.lag_range[1] <= max(d.systematic_relaxation / 8, 3 * d.lag_range[0]) + 1 / FS
    assert d.systematic_up == pytest.approx(
        d.D * (1 / saturation_factor(d, d.systematic_relaxation) - 1), rel=1e-12)
    assert "one-sided systematic" in s.report()
    ds = s.to_dataset()
    assert float(ds["D_systematic_up"]) == d.systematic_up
    assert float(ds["D_stderr_up"]) == pytest.approx(np.hypot(d.stderr, d.systematic_up))
    rec = analysis_record(s)
    assert rec["D_systematic_up"] == d.systematic_up
    assert rec["D_systematic_relaxation"] == d.systematic_relaxation
    assert "one-sided systematic" in analysis_html(rec, {})
    # a bound probe whose corner is found carries none (its D is fitted with the corner)
    x, truth = lab_record(600.0, sample_rate=FS, tau=2.0, relax=3.0, seed=101)
    s = _run(x, truth)
    assert s.corner is not None and s.diffusion.systematic_up == 0.0
    assert s.diffusion.systematic_relaxation == np.inf
    rec = analysis_record(s)
    assert rec["D_systematic_up"] == 0.0 and rec["D_systematic_relaxation"] is None
    assert "one-sided systematic" not in s.report() + analysis_html(rec, {})


@pytest.mark.slow
def test_a_corner_too_slow_to_detect_is_within_D_error(lab_record):
    # tau = 10 s, relax = 20 s, 600 s: a corner at T/30, which the test sees on few records
    # (on main: none of 24, D/D_true 0.81 on average, 2-sigma coverage 21 of 24)
    zs, ratio, seen = [], [], []
    for seed in range(5000, 5024):
        x, truth = lab_record(600.0, sample_rate=FS, tau=10.0, relax=20.0, seed=seed)
        s = _run(x, truth)
        seen.append(s.corner is not None)
        zs.append(_z(s, truth))
        ratio.append(s.diffusion.D / truth["D"])
    zs = np.array(zs)
    assert np.mean(seen) < 0.5
    assert np.mean(np.abs(zs) <= 2) >= 0.9, zs
    assert np.mean(ratio) > 0.9, ratio


@pytest.mark.slow
@pytest.mark.parametrize("tau", [2.0, 5.0, 10.0])
def test_free_walk_errors_stay_useful(lab_record, tau):
    # the one-sided term must not make D's error useless on a free walk: the z-scores still
    # spread (an error twice too large gives sd 0.5), the upward error stays near the
    # statistical one, and the 2-sigma coverage is met
    zs, up = [], []
    for seed in range(5000, 5024):
        x, truth = lab_record(600.0, sample_rate=FS, tau=tau, seed=seed)
        s = _run(x, truth)
        assert s.corner is None
        zs.append(_z(s, truth))
        up.append(s.diffusion.stderr_up / s.diffusion.stderr)
    zs = np.array(zs)
    assert np.std(zs) >= 0.6, zs
    assert np.median(up) < 1.5, up
    assert np.mean(np.abs(zs) <= 2) >= 0.9, zs


@pytest.mark.slow
def test_the_detection_limit_predicts_the_detection_rate(lab_record):
    # the limit is where a corner is found about half the time; twice slower, rarely; twice
    # faster, mostly (measured on the same kind of record, 16 seeds each)
    x, truth = lab_record(600.0, sample_rate=FS, tau=10.0, seed=1)
    hidden = _run(x, truth).diffusion.systematic_relaxation
    rate = {}
    for factor in (0.5, 1.0, 2.0):
        found = []
        for seed in range(7000, 7016):
            x, truth = lab_record(600.0, sample_rate=FS, tau=10.0, relax=factor * hidden,
                                  seed=seed)
            found.append(_run(x, truth).corner is not None)
        rate[factor] = float(np.mean(found))
    assert rate[0.5] >= 0.8 and 0.25 <= rate[1.0] <= 0.85 and rate[2.0] <= 0.3, rate


def test_the_window_ends_before_an_unseen_corner():
    # 10 samples at 100 Hz start the window (0.1 s): 0.1..1 s for a free walk; an unseen
    # corner of 2.4 s ends it by 2.4 / 8 = 0.3 s; one of 80 s (80 / 8 > 1 s) changes nothing
    free = analysis.choose_lag_window(60_000, 100.0)
    assert free.lag_range == pytest.approx((0.1, 1.0))
    near = analysis.choose_lag_window(60_000, 100.0, unseen=2.4)
    assert near.lag_range == pytest.approx((0.1, 0.3))
    assert analysis.choose_lag_window(60_000, 100.0, unseen=80.0) == free
