"""Gaps filled by interpolation are found and analysed as gaps (granex.analysis.fills).

The records are conftest.make_lab_record's (written without granex); the fills are made
here with numpy / scipy: the last value held, np.interp, scipy's CubicSpline.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.interpolate
import scipy.signal

from granex import analysis
from granex.analysis.fills import adc_step, find_filled
from granex.errors import AnalysisWarning

FS = 250.0


def _dropouts(x, seed):
    """20 isolated dropouts of 1..19 samples and one 0.5-s gap, as NaN."""
    rng = np.random.default_rng(seed)
    y = x.copy()
    for _ in range(20):
        i = rng.integers(100, x.size - 100)
        y[i : i + rng.integers(1, 20)] = np.nan
    i = rng.integers(1000, x.size - 1000)
    y[i : i + int(0.5 * FS)] = np.nan
    return y, slice(i, i + int(0.5 * FS))


def _fill(y, how):
    bad = np.isnan(y)
    good = np.flatnonzero(~bad)
    out = y.copy()
    where = np.flatnonzero(bad)
    if how == "linear":
        out[bad] = np.interp(where, good, y[good])
    elif how == "constant":
        out[bad] = y[good[np.searchsorted(good, where) - 1]]
    else:
        out[bad] = scipy.interpolate.CubicSpline(good, y[good])(where)
    return out


@pytest.mark.parametrize("adc", [0.0, 1e-6, 1e-4])
@pytest.mark.parametrize("how", ["linear", "constant", "spline"])
def test_filled_runs_are_found(lab_record, how, adc):
    x, _ = lab_record(300.0, sample_rate=FS, tau=5.0, seed=31, adc_step=adc)
    assert not find_filled(x).runs  # the measured record has none
    y, big = _dropouts(x, 5)
    bad = np.isnan(y)
    found = find_filled(_fill(y, how))
    # the 0.5-s gap whole, and most of the dropouts (a fill of 1-2 samples is no run)
    assert found.mask[bad].mean() >= 0.75, found.describe()
    assert found.mask[big].mean() >= 0.95
    # what else is flagged is the few real neighbours a run's differences touch
    assert np.count_nonzero(found.mask & ~bad) <= 4 * len(found.runs) + 4


def test_quantised_and_slow_records_are_not_filled():
    rng = np.random.default_rng(3)
    n, q = 200_000, 1e-6
    t = np.arange(n)
    for sd in (0.05, 0.5, 2.0):  # a walk slow against the ADC step: long plateaus
        walk = np.cumsum(rng.normal(0.0, sd * q, n)) + 3e-6 * np.sin(2 * np.pi * t / 5e4)
        x = np.round(walk / q) * q
        assert adc_step(x) == pytest.approx(q, rel=1e-9)
        assert not find_filled(x).runs, sd
    for period in (1e3, 1e4, 1e5):  # a slow sinusoid, quantised or with a little noise
        s = 5e-4 * np.sin(2 * np.pi * t / period)
        assert not find_filled(np.round(s / q) * q).runs, period
        assert not find_filled(s + rng.normal(0.0, 1e-9, n)).runs, period
    # no grid: a record with continuous noise
    assert adc_step(rng.normal(size=10_000)) is None


@pytest.mark.parametrize("relax", [0.75, 15.0, 75.0])
def test_a_noiseless_smooth_relaxation_is_not_a_fill(relax):
    # a bound probe without noise: an exponential return after each jump, sampled 100 times
    # per second (its higher differences are small, never zero to rounding)
    rng = np.random.default_rng(7)
    n, dt = 90_000, 0.01
    steps = np.zeros(n)
    k = rng.poisson(n * dt / relax)
    np.add.at(steps, rng.integers(0, n, k), rng.normal(0.0, 3e-4, k))
    x = scipy.signal.lfilter([1.0], [1.0, -np.exp(-dt / relax)], steps)
    assert not find_filled(x[np.argmax(x != 0):]).runs


@pytest.mark.parametrize("how", ["linear", "spline"])
def test_summarize_treats_fills_as_gaps_and_says_so(lab_record, how):
    zs = []
    for seed in (41, 42, 43):
        x, truth = lab_record(600.0, sample_rate=FS, tau=5.0, seed=seed)
        y, _ = _dropouts(x, seed)
        c = analysis.calibration_from_jump(truth["jump"])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AnalysisWarning)
            s = analysis.summarize(_fill(y, how), FS, C=c, C_units="rad^-2 s")
            ref = analysis.summarize(y, FS, C=c, C_units="rad^-2 s")
        w = [w for w in s.warnings if w.code == "filled"]
        assert len(w) == 1 and "analysed as gaps" in str(w[0]) and "fills='keep'" in str(w[0])
        assert s.n_missing >= 0.75 * np.isnan(y).sum()
        # as good as the record given with NaN
        zs.append(math.log(s.noise.value / truth["K2"]) / (s.noise.stderr / s.noise.value))
        zs.append(math.log(s.tau_x / truth["tau"]) / (s.tau_x_stderr / s.tau_x))
        zs.append((s.diffusion.D - truth["D"]) / s.diffusion.stderr)
        assert abs(math.log(s.noise.value / ref.noise.value)) < 0.5 * s.noise.stderr / s.noise.value
    assert max(abs(z) for z in zs) < 3, zs


def test_fills_keep_leaves_the_record_alone(lab_record):
    x, _ = lab_record(300.0, sample_rate=FS, tau=5.0, seed=44)
    y = _fill(_dropouts(x, 44)[0], "linear")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnalysisWarning)
        s = analysis.summarize(y, FS, fills="keep")
    assert s.n_missing == 0 and "filled" not in {w.code for w in s.warnings}
    with pytest.raises(ValueError, match="fills"):
        analysis.summarize(y, FS, fills="interpolate")


@pytest.mark.slow
@pytest.mark.parametrize("how", ["linear", "constant", "spline"])
def test_two_sigma_coverage_with_filled_gaps(lab_record, how):
    zs = {"level": [], "tau": [], "D": []}
    ratio = []
    for seed in range(6000, 6024):
        x, truth = lab_record(600.0, sample_rate=FS, tau=2.0, seed=seed)
        y, _ = _dropouts(x, seed)
        c = analysis.calibration_from_jump(truth["jump"])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AnalysisWarning)
            s = analysis.summarize(_fill(y, how), FS, C=c, C_units="rad^-2 s")
        zs["level"].append(math.log(s.noise.value / truth["K2"]) / (s.noise.stderr / s.noise.value))
        zs["tau"].append(math.log(s.tau_x / truth["tau"]) / (s.tau_x_stderr / s.tau_x))
        zs["D"].append((s.diffusion.D - truth["D"]) / s.diffusion.stderr)
        ratio.append(s.jumps.n_jumps / truth["n_jumps"])
    for name, z in zs.items():
        assert np.mean(np.abs(np.array(z)) <= 2) >= 0.9, (name, z)
    # the jump count too, within a factor 2 of the truth (the target)
    ratio = np.array(ratio)
    assert np.mean((ratio > 0.5) & (ratio < 2.0)) >= 0.9, ratio
