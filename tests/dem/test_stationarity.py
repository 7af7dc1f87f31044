"""Stationarity tools on seeded synthetic jump series (generated here, independently of the
code): the halves test's false-alarm rate on stationary Poisson and clustered series, its
power on a rate step, the waiting time after an aging transient, the scatter between beds."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from granex.dem import stationarity as st
from granex.errors import DEMWarning


def _poisson_flags(rng, rate, n):
    return rng.random(n) < rate


def _clustered_flags(rng, n, n_bursts, length):
    """Bursts of `length` consecutive jumps at Poisson-random starts (avalanches)."""
    j = np.zeros(n, bool)
    for s in rng.integers(0, n - length, n_bursts):
        j[s:s + length] = True
    return j


def test_halves_test_false_alarms_at_the_normal_rate():
    rng = np.random.default_rng(11)
    fails_p = sum(not st.stationarity(_poisson_flags(rng, 0.05, 4000), warn=False).stationary
                  for _ in range(400))
    # |z| > 3: two-sided 2.7e-3; 400 trials expect ~1, allow the 99.9 % Poisson quantile (6)
    assert fails_p <= 6
    # avalanches: without the overdispersion factor the naive Poisson z fails often
    fails_c, naive = 0, 0
    for _ in range(200):
        j = _clustered_flags(rng, 4000, 40, 8)
        r = st.stationarity(j, warn=False)
        fails_c += not r.stationary
        naive += abs(r.n_second - r.n_first) / np.sqrt(max(r.n_first + r.n_second, 1)) > 3
        assert r.dispersion > 2
    assert fails_c <= 10 and naive > 5 * max(fails_c, 1)


def test_halves_test_detects_a_rate_step_and_warns():
    rng = np.random.default_rng(12)
    j = np.concatenate([_poisson_flags(rng, 0.10, 2000), _poisson_flags(rng, 0.03, 2000)])
    with pytest.warns(DEMWarning, match="not stationary"):
        r = st.stationarity(j)
    assert not r.stationary and r.z < -3 and r.n_first > r.n_second
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert st.stationarity(np.zeros(100, bool)).z == 0.0


def test_waiting_time_after_an_aging_transient():
    rng = np.random.default_rng(13)
    n = 6000
    t = np.arange(n)
    # 90 extra jumps relaxing over ~300 cycles on 60 per half: z ~ -6 uncut; a cut w leaves
    # 90 exp(-w/300), which passes |z| <= 3 from w ~ 280 on
    rate = 0.02 + 0.3 * np.exp(-t / 300.0)
    j = rng.random(n) < rate
    w = st.waiting_time(j)
    assert w is not None and 150 <= w <= 1500
    assert st.stationarity(j[w:], warn=False).stationary
    assert not st.stationarity(j, warn=False).stationary
    curve = st.aging_curve(j, f_s=100.0)
    assert curve["rate"].values[0] > 5 * curve["rate"].values[-1]
    np.testing.assert_allclose(curve["cycles"].sum(), n)
    np.testing.assert_allclose(curve["t_end"].values[-1], n / 100.0)


def test_between_beds_is_the_scatter_not_poisson():
    vals = np.array([39.0, 1081.0, 247.0, 400.0, 120.0, 610.0])    # jumps in six beds
    r = st.between_beds(vals)
    assert r.mean == pytest.approx(vals.mean())
    assert r.stderr == pytest.approx(np.std(vals, ddof=1) / np.sqrt(6))
    assert r.stderr > 5 * np.sqrt(vals.sum()) / 6           # far above the Poisson error
    with pytest.warns(DEMWarning, match="only 3 beds"):
        st.between_beds(vals[:3])
    with pytest.raises(ValueError, match="at least 2 finite"):
        st.between_beds([1.0])


def test_waiting_time_finds_a_short_transient_and_rarely_cuts_a_stationary_record():
    """A short record (300 cycles) with an early transient (0.3 per cycle for 60 cycles, then
    0.02): the halves test, cut at 150, sees it on about half such records, and the old rule
    (the shortest cut after which the rest passes it) waited under 60 cycles on all but 1 in
    2000. The change point is found on ~92 % (measured), at ~59 cycles; stationary records of
    the same length are cut on ~0.07 % (Poisson) and ~3 % (avalanches) of them (measured)."""
    rng = np.random.default_rng(14)
    rate = np.where(np.arange(300) < 60, 0.3, 0.02)
    waits = np.array([st.waiting_time(rng.random(300) < rate) for _ in range(500)], float)
    found = waits >= 40
    # binomial sd of the found share at 0.92 over 500: 0.012
    assert found.mean() >= 0.85, found.mean()
    assert 52 <= np.median(waits[found]) <= 68
    cut_poisson = np.mean([st.waiting_time(_poisson_flags(rng, 0.05, 300)) != 0
                           for _ in range(1000)])
    cut_bursts = np.mean([st.waiting_time(_clustered_flags(rng, 300, 6, 5)) != 0
                          for _ in range(1000)])
    assert cut_poisson <= 0.01 and cut_bursts <= 0.06, (cut_poisson, cut_bursts)
