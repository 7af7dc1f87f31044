"""collapse_exponent: PRE 64's n in tau = h(Gamma^n / (2 pi f_s)), against analytic cases."""

from __future__ import annotations

import numpy as np
import pytest

from granex import fit
from granex.errors import FitError

FREQS = (50.0, 113.0, 200.0)  # PRE 64's range, as used there


def _stack(tau_of, amplitudes):
    """a_s, f_s, tau for each frequency on its own amplitude grid."""
    a, f, t = [], [], []
    for fr, amps in zip(FREQS, amplitudes, strict=True):
        a.append(amps)
        f.append(np.full(amps.size, fr))
        t.append(tau_of(amps, fr))
    return np.concatenate(a), np.concatenate(f), np.concatenate(t)


def _vft(upsilon):
    # the paper's Fig. 1b law written out here (A = 6.5e-4 s, B = 0.0072, p = 0.95,
    # Upsilon0 = 1.37e-4 m^1/2), independent of granex.laws
    return 6.5e-4 * np.exp(0.0072 / (upsilon - 1.37e-4) ** 0.95)


@pytest.mark.parametrize(("m", "kappa"), [(5.0, 1.0), (5.0, 0.0), (3.0, 1.0), (8.0, 0.5)])
def test_power_law_collapses_exactly_at_m_over_2m_minus_kappa(m, kappa):
    # tau = a^-m f^-kappa = (Gamma^n / omega)^q with n q = -m, (2n - 1) q = -kappa
    amps = [np.geomspace(1e-7, 1e-6, 15)] * 3
    a, f, t = _stack(lambda a, fr: a**-m * fr**-kappa, amps)
    r = fit.collapse_exponent(a, f, t)
    assert r.n == pytest.approx(m / (2 * m - kappa), abs=1e-6)
    assert r.rms < 1e-5
    assert r.frequencies == FREQS


def test_fixed_attempt_gives_one_half_exactly():
    # tau a function of Upsilon alone (a fixed attempt time), each frequency on its own grid
    amps = [np.linspace(5e-4, 1e-3, n) ** 2 for n in (17, 23, 31)]
    a, f, t = _stack(lambda a, fr: _vft(np.sqrt(a)), amps)
    r = fit.collapse_exponent(a, f, t)
    assert r.n == pytest.approx(0.5, abs=1e-4)
    assert r.rms < 1e-3
    assert r.rms_at(0.6) > 100 * r.rms


def _n_local(u):
    # n = 1/(2 + kappa/G') with kappa = 1, G' = d ln tau/d ln a_s = (1/2) d ln g/d ln Upsilon
    g_prime = -0.5 * 0.95 * 0.0072 * u / (u - 1.37e-4) ** 1.95
    return 1.0 / (2.0 + 1.0 / g_prime)


@pytest.mark.parametrize("u_mid", [5.5e-4, 7e-4, 9e-4])
def test_per_cycle_attempt_follows_the_local_slope_formula(u_mid):
    # tau = (1/f_s) g(Upsilon): on a window of +-10 % in Upsilon, the best n lies between the
    # local formula at the window's ends
    lo, hi = 0.9 * u_mid, 1.1 * u_mid
    amps = [np.linspace(lo, hi, 41) ** 2] * 3
    a, f, t = _stack(lambda a, fr: _vft(np.sqrt(a)) / fr, amps)
    r = fit.collapse_exponent(a, f, t)
    assert _n_local(lo) - 2e-3 < r.n < _n_local(hi) + 2e-3


def test_per_cycle_attempt_over_the_paper_range():
    # the module docstring: |G'| from 8.7 to 3.2 over Upsilon = 5e-4 .. 1e-3, n from 0.53 to
    # 0.59, and the best single n lies inside
    assert _n_local(5e-4) == pytest.approx(0.530, abs=1e-3)
    assert _n_local(1e-3) == pytest.approx(0.592, abs=1e-3)
    amps = [np.linspace(5e-4, 1e-3, 40) ** 2] * 3
    a, f, t = _stack(lambda a, fr: _vft(np.sqrt(a)) / fr, amps)
    r = fit.collapse_exponent(a, f, t)
    assert _n_local(5e-4) < r.n < _n_local(1e-3)


def test_bad_input_is_named():
    a = np.geomspace(1e-7, 1e-6, 5)
    with pytest.raises(ValueError, match="two distinct frequencies"):
        fit.collapse_exponent(a, 50.0, a**-3)
    with pytest.raises(ValueError, match="tau must be > 0"):
        fit.collapse_exponent(a, 50.0, -a)
    with pytest.raises(ValueError, match="n_range"):
        fit.collapse_exponent(np.r_[a, a], np.r_[a * 0 + 50, a * 0 + 200], np.r_[a, a] ** -3,
                              n_range=(0.6, 0.5))
    with pytest.raises(ValueError, match="three distinct a_s"):
        fit.collapse_exponent([1e-7, 2e-7, 1e-7, 2e-7], [50, 50, 200, 200], [1.0, 2.0, 1.0, 2.0])


def test_no_overlap_is_a_fit_error():
    # two frequencies whose tau_v ranges never meet for n in 0.5..0.6
    a = np.r_[np.geomspace(1e-7, 2e-7, 5), np.geomspace(1e-5, 2e-5, 5)]
    f = np.r_[np.full(5, 50.0), np.full(5, 200.0)]
    with pytest.raises(FitError, match="overlap"):
        fit.collapse_exponent(a, f, a**-3, n_range=(0.5, 0.6))


def test_repeated_amplitudes_enter_with_their_mean():
    # each point twice, ln tau +-0.1 about the power law: the same exponent as the clean data
    amps = [np.geomspace(1e-7, 1e-6, 12)] * 3
    a, f, t = _stack(lambda a, fr: a**-5.0 / fr, amps)
    r = fit.collapse_exponent(np.r_[a, a], np.r_[f, f], np.r_[t * np.exp(0.1), t * np.exp(-0.1)])
    assert r.n == pytest.approx(5.0 / 9.0, abs=1e-6)
