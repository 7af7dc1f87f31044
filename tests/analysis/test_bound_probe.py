"""A bound probe: the probe relaxes back after each jump (conftest.make_lab_record(relax=)).

Written without granex: an Ornstein-Uhlenbeck shot noise of the jumps through the
oscillator. Its spectrum is a Lorentzian K2 / (f^2 + f_c^2) (f_c = 1 / (2 pi relax)), the free
walk's 1/f^2 law above the corner, and S(t) saturates; the truth above the corner is the
free walk's: D = jump^2 / (2 tau), K2 = D / pi^2, tau_x = tau with C from the jump.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from granex import analysis
from granex.errors import AnalysisWarning

FS = 250.0


def _run(x, truth):
    c = analysis.calibration_from_jump(truth["jump"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnalysisWarning)
        return analysis.summarize(x, FS, C=c, C_units="rad^-2 s")


def _z(s, truth):
    return {
        "level": math.log(s.noise.value / truth["K2"]) / (s.noise.stderr / s.noise.value),
        "tau": math.log(s.tau_x / truth["tau"]) / (s.tau_x_stderr / s.tau_x),
        "D": (s.diffusion.D - truth["D"]) / s.diffusion.stderr,
    }


def test_the_issue_bound_probe(lab_record):
    # tau = 2 s, Delta = 0.5: the probe relaxes in tau (1 + Delta) = 3 s; 600 s, ~300 jumps
    x, truth = lab_record(600.0, sample_rate=FS, tau=2.0, relax=3.0, seed=101)
    s = _run(x, truth)
    assert s.corner is not None
    assert abs(math.log(s.corner.frequency / truth["corner"])) < 3 * s.corner.log_stderr
    assert 0.5 < s.jumps.n_jumps / truth["n_jumps"] < 2.0
    assert "few_jumps" not in {w.code for w in s.warnings}
    # increments are taken before the saturation, S(t) fitted with it
    assert s.jumps.lag <= 0.5 * s.corner.relaxation_time + 1 / FS
    assert s.diffusion.lag_range[1] <= s.corner.relaxation_time + 1 / FS
    z = _z(s, truth)
    assert all(abs(v) < 3 for v in z.values()), z
    # the errors are not inflated by a lost jump count: ~300 jumps give ~10 % on the level
    assert s.noise.stderr / s.noise.value < 0.2
    assert "bound probe" in s.report()
    assert s.to_dataset().attrs["corner_frequency"] == s.corner.frequency


@pytest.mark.parametrize("tau", [2.0, 20.0])
def test_a_free_walk_has_no_corner(lab_record, tau):
    for seed in (102, 103):
        x, truth = lab_record(600.0, sample_rate=FS, tau=tau, seed=seed)
        s = _run(x, truth)
        assert s.corner is None
        assert "corner_frequency" not in s.to_dataset().attrs


def test_white_noise_is_no_bound_probe():
    x = np.random.default_rng(1).normal(0.0, 1e-4, 2**16)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnalysisWarning)
        s = analysis.summarize(x, 1000.0)
    assert s.corner is None and "alpha" in {w.code for w in s.warnings}


@pytest.mark.slow
@pytest.mark.parametrize(("tau", "delta"), [(2.0, 0.5), (0.5, 1.0), (5.0, 0.2)])
def test_two_sigma_coverage_on_bound_probes(lab_record, tau, delta):
    zs, ratio = [], []
    for seed in range(5000, 5024):
        x, truth = lab_record(600.0, sample_rate=FS, tau=tau, relax=tau * (1 + delta),
                              seed=seed)
        s = _run(x, truth)
        zs.append(_z(s, truth))
        ratio.append(s.jumps.n_jumps / truth["n_jumps"])
    for name in ("level", "tau", "D"):
        z = np.array([v[name] for v in zs])
        assert np.mean(np.abs(z) <= 2) >= 0.9, (name, z)
    assert np.mean((np.array(ratio) > 0.5) & (np.array(ratio) < 2)) >= 0.9, ratio
