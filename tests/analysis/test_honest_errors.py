"""The errors the blind pipeline quotes, checked over seeded records written without granex.

D from the spectrum is ``pi^2 K2``: its error is K2's whole one (spectral and finite-jump),
and the finite-jump term of the level is weighted by where the jumps fall in the record's
segments, end segments included (:func:`granex.analysis.jumps.position_variance`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.signal

from granex import analysis
from granex.analysis.jumps import position_variance
from granex.errors import AnalysisWarning


def _brute_force_v(h, step, valid, n_samples):
    """Var/mean^2 of sum_s h(t - s step)^2 over the valid segments, t over every sample."""
    g = np.zeros(n_samples)
    for s in np.flatnonzero(valid):
        g[s * step : s * step + h.size] += h**2
    return float(np.var(g) / np.mean(g) ** 2)


def test_position_variance_counts_the_end_segments():
    h = scipy.signal.get_window("hann", 2048)
    # the interior value, 1/18 for Hann at 50 % overlap (sin^4 + cos^4)
    assert position_variance(h, 1024) == pytest.approx(1 / 18, rel=1e-6)
    every = np.ones(15, dtype=bool)
    assert position_variance(h, 1024, segment_valid=every) == pytest.approx(
        _brute_force_v(h, 1024, every, 16 * 1024), rel=1e-3)
    assert position_variance(h, 1024, segment_valid=every) == pytest.approx(0.12, abs=5e-4)
    # a skipped segment (a gap) and samples past the last segment weigh nothing
    holed = every.copy()
    holed[6] = False
    assert position_variance(h, 1024, segment_valid=holed, n_samples=17 * 1024) == (
        pytest.approx(_brute_force_v(h, 1024, holed, 17 * 1024), rel=1e-3))


@pytest.fixture(scope="module")
def replicates(lab_record_module):
    out = []
    for seed in range(4100, 4124):
        x, truth = lab_record_module(300.0, sample_rate=250.0, tau=2.0, seed=seed)
        c = analysis.calibration_from_jump(truth["jump"])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AnalysisWarning)
            out.append((analysis.summarize(x, 250.0, C=c, C_units="rad^-2 s"), truth))
    return out


def test_D_from_the_spectrum_has_an_honest_error(replicates):
    z = np.array([(s.D_spectrum - t["D"]) / s.D_spectrum_stderr for s, t in replicates])
    # 24 records: the sd of z is measured to about 15 %
    assert 0.7 <= np.std(z) <= 1.4, z
    assert np.mean(np.abs(z) <= 2) >= 0.85, z
    for s, _ in replicates:
        # pi^2 K2: the same relative error as the level's
        assert s.D_spectrum_stderr / s.D_spectrum == pytest.approx(
            s.noise.stderr / s.noise.value, rel=1e-12)


def test_the_D_cross_check_raises_no_false_alarm(replicates):
    # the two D's of a record written as a walk agree: the check's z spreads by about 1
    z = []
    for s, _ in replicates:
        assert "D_mismatch" not in {w.code for w in s.warnings}
        shared = 2 * s.diffusion.D * s.D_spectrum * s.jumps.relative_variance
        sig = math.sqrt(s.diffusion.stderr**2 + s.D_spectrum_stderr**2 - shared)
        z.append((s.diffusion.D - s.D_spectrum) / sig)
    assert 0.6 <= np.std(z) <= 1.4, z
