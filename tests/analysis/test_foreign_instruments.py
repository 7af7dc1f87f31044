"""Instruments other than the default lab record's: the blind pipeline with the record's own C.

Written without granex (conftest.make_lab_record): another resonance, quality, jump size,
thermal floor, shaking frequency and drift. The truth: the record's own calibration
C = 2 pi^2 f_ref^2 / jump^2 (the jumps' mean square, conftest's DC gain 1), tau_x = tau,
K2 = D / pi^2, D = jump^2 / (2 tau), and the realised number of jumps. 48 records each: a
coverage of 0.9 is measured to +/- 0.04.
"""

from __future__ import annotations

import functools
import math
import re
import warnings

import numpy as np
import pytest
import scipy.stats

from granex import analysis
from granex.errors import AnalysisWarning
from granex.workflows.analyze_fit_pages import analysis_html
from granex.workflows.records import analysis_record

#: a slow, sharp resonance, small jumps, a 50-Hz line; a fast, broad one, large jumps, a
#: thermal floor 4x the default and 10x its drift
INSTRUMENTS = {
    "slow_sharp": dict(sample_rate=250.0, tau=3.0, jump=3e-4, f0=20.0, q=25.0, thermal=2e-5,
                       shaking=50.0, line_amplitudes=(1e-4,)),
    "fast_broad": dict(sample_rate=500.0, tau=8.0, jump=2e-3, f0=80.0, q=5.0, thermal=3e-4,
                       shaking=113.0, drift=1e-5),
}


def _replicates(make_lab_record, name):
    """z of the level, tau_x and D (one-sided where a systematic is stated), the jump-count
    ratio, and ln(level / the realised jumps' level) over its spectral error."""
    kw = INSTRUMENTS[name]
    fs = kw["sample_rate"]
    out = {"level": [], "tau": [], "D": [], "jumps": [], "realised": [], "bound": []}
    for seed in range(8000, 8048):
        x, truth = make_lab_record(600.0, seed=seed, **kw)
        c = analysis.calibration_from_jump(truth["jump"])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AnalysisWarning)
            s = analysis.summarize(x, fs, C=c, C_units="rad^-2 s")
        d = s.diffusion
        rel = s.noise.stderr / s.noise.value
        out["level"].append(math.log(s.noise.value / truth["K2"]) / rel)
        out["tau"].append(math.log(s.tau_x / truth["tau"]) / (s.tau_x_stderr / s.tau_x))
        out["D"].append((d.D - truth["D"]) / (d.stderr_up if truth["D"] > d.D else d.stderr))
        out["jumps"].append(s.jumps.n_jumps / truth["n_jumps"])
        flagged = any(getattr(w, "code", "") == "jumps_unresolved" for w in s.warnings)
        assert flagged == s.jumps.count_is_bound
        out["bound"].append(flagged)
        # the level of the jumps that happened: sum J^2 / (2 pi^2 T)
        realised = truth["sum_j2"] / (2 * np.pi**2 * 600.0)
        out["realised"].append(math.log(s.noise.value / realised))
    return {k: np.array(v) for k, v in out.items()}


@pytest.fixture(scope="module")
def replicates(lab_record_module):
    """_replicates, computed once per instrument for the module's tests."""
    return functools.cache(functools.partial(_replicates, lab_record_module))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(INSTRUMENTS))
def test_D_and_the_jump_count_on_foreign_instruments(replicates, name):
    r = replicates(name)
    assert np.mean(np.abs(r["D"]) <= 2) >= 0.9, r["D"]
    within = (r["jumps"] > 0.5) & (r["jumps"] < 2.0)
    assert np.mean(within) >= 0.9, r["jumps"]
    # a count off by more than 2x is one the record says is no count
    assert np.all(within | r["bound"]), (r["jumps"], r["bound"])
    # the level follows the jumps that happened to within a few percent: what scatters the
    # level against the expected one is their number, which the finite-jump error carries
    assert np.std(r["realised"]) < 0.1, r["realised"]


#: a 2-sigma coverage of 0.9 (the issue's target) is not rejected at this level: 48 records
#: cannot tell 0.9 from the nominal 0.954 (a binomial sd of 0.04), so a fixed fraction would
#: make one record's flip the verdict
SIGNIFICANCE = 0.01


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(INSTRUMENTS))
def test_level_and_tau_coverage_on_foreign_instruments(replicates, name):
    # measured (seeds 8000-8047): slow_sharp 45 of 48 within 2 sigma, z sd 0.98; fast_broad
    # 43 of 48, z sd 1.20 (65 of 72 on 8000-8071). fast_broad's misses are its records'
    # realised sum J^2 (sd of its log 0.225 on these seeds, where the compound-Poisson sum of
    # Poisson(75) Gaussian jumps has 0.203, whose symmetric 2-sigma log interval covers 95 %):
    # the level follows the realised jumps to sd 0.06
    r = replicates(name)
    for key in ("level", "tau"):
        z = r[key]
        inside = int(np.count_nonzero(np.abs(z) <= 2))
        assert scipy.stats.binom.cdf(inside, z.size, 0.9) >= SIGNIFICANCE, (key, inside, z)
        # the errors' scale: z's sd within the issue's band for D from the spectrum
        assert 0.7 <= np.std(z, ddof=1) <= 1.4, (key, z)


def test_a_compound_poisson_sum_is_covered_by_its_symmetric_log_interval():
    # docs/tutorials/own_record.md: the level's misses on fast_broad are its seeds', not the
    # interval's shape. The sum of squared N(0, 1) jumps over Poisson(75) jumps (relative
    # variance 3/75): ln(sum / 75) scatters by ~0.2 and |ln| <= 2 sqrt(3/75) holds 95 % of the time
    rng = np.random.default_rng(23)
    n = rng.poisson(75.0, 40000)
    ln_sum = np.log(rng.gamma(np.maximum(n, 1) / 2.0, 2.0) / 75.0)
    assert 0.19 < np.std(ln_sum) < 0.215
    assert 0.94 < np.mean(np.abs(ln_sum) <= 2 * math.sqrt(3 / 75)) < 0.96


def test_a_count_at_the_detection_limit_says_so(lab_record):
    # slow_sharp seed 8032 (193 jumps): near-Gaussian increments at the jumps' lag; on main
    # it reported about 1400 jumps as a count, with no warning
    x, truth = lab_record(600.0, seed=8032, **INSTRUMENTS["slow_sharp"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnalysisWarning)
        s = analysis.summarize(x, 250.0)
    assert s.jumps.n_jumps > 2 * truth["n_jumps"]
    assert s.jumps.count_is_bound
    assert "jumps_unresolved" in [getattr(w, "code", "") for w in s.warnings]
    assert "not resolved" in s.report()
    # analysis.json says so, and the report's results table shows no count (it read "about
    # 1400" beside the warning)
    rec = analysis_record(s)
    assert rec["jump_count_is_bound"] is True
    page = analysis_html(rec, {})
    cell = re.search(r"jumps in the record</td><td>([^<]*)</td>", page).group(1)
    assert cell.startswith("not resolved") and "about" not in cell, cell
