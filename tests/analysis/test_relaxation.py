"""relaxation_time, and the loss factor of a susceptibility."""

from __future__ import annotations

import numpy as np
import pytest

from granex import analysis, instrument
from granex.analysis import NoiseLevel


def test_paper_constant_conversion():
    # 1 mrad^2/Hz = 1e-6 rad^2/Hz with C = 2 pi 1500 mrad^-2 s: tau = 1/(2 pi 1500) s
    expected = 1.0 / (2 * np.pi * 1500)
    np.testing.assert_allclose(analysis.PAPER_C, 2 * np.pi * 1500, rtol=1e-15, atol=0)
    np.testing.assert_allclose(analysis.relaxation_time(1e-6), expected, rtol=1e-14, atol=0)
    np.testing.assert_allclose(
        analysis.relaxation_time(1.0, units="mrad^2/Hz"), expected, rtol=1e-14, atol=0
    )
    # the same physical C in rad^-2 s is 1e6 times larger
    np.testing.assert_allclose(
        analysis.relaxation_time(1e-6, C=analysis.PAPER_C * 1e6, C_units="rad^-2 s"),
        expected,
        rtol=1e-14,
        atol=0,
    )
    # a level of 1e-8 rad^2/Hz = 0.01 mrad^2/Hz: tau = 100 / (2 pi 1500) s ~ 10.6 ms
    np.testing.assert_allclose(analysis.relaxation_time(1e-8), 100 * expected, rtol=1e-14, atol=0)


def test_relaxation_time_shapes_and_limits():
    levels = np.array([1e-6, 2e-6, 0.0])
    tau = analysis.relaxation_time(levels)
    assert isinstance(tau, np.ndarray) and tau.shape == (3,)
    np.testing.assert_allclose(
        tau[:2], [1 / (2 * np.pi * 1500), 0.5 / (2 * np.pi * 1500)], rtol=1e-14, atol=0
    )
    assert tau[2] == np.inf  # no noise: nothing relaxes
    assert isinstance(analysis.relaxation_time(1e-6), float)
    lev = NoiseLevel(value=1e-6, stderr=1e-7, frequency=1.0)
    np.testing.assert_allclose(
        analysis.relaxation_time(lev), 1 / (2 * np.pi * 1500), rtol=1e-14, atol=0
    )


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((-1e-6,), {}, "noise_level must be >= 0"),
        ((np.nan,), {}, "NaN"),
        ((1e-6,), {"C": 0.0}, "C must be > 0"),
        ((1e-6,), {"units": "rad^2"}, "units must be one of"),
        ((1e-6,), {"C_units": "s"}, "C_units must be one of"),
    ],
)
def test_relaxation_time_bad_input(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        analysis.relaxation_time(*args, **kwargs)


def test_relaxation_time_rejects_a_zero_noise_level_object():
    with pytest.raises(ValueError, match="noise_level.value must be > 0"):
        analysis.relaxation_time(NoiseLevel(value=0.0, stderr=0.0, frequency=1.0))


def zener_chi(f, tau=0.01, g_relaxed=1.0, g_delta=0.5):
    """Compliance of a standard linear solid; its loss factor is a Debye peak in ln f."""
    w = 2 * np.pi * f
    modulus = g_relaxed + g_delta * 1j * w * tau / (1 + 1j * w * tau)
    f_peak = np.sqrt(g_relaxed / (g_relaxed + g_delta)) / (2 * np.pi * tau)
    return 1.0 / modulus, f_peak


def test_loss_peak_of_a_standard_linear_solid_between_grid_points_exact():
    # C from a loss peak has one path, instrument.fit_loss_peak (+ calibrate_C): its Zener
    # form is the exact loss factor of a standard linear solid's compliance, whose peak
    # frequency is written out in zener_chi
    f = np.logspace(0, 3, 16)  # 5 points per decade: steps of 58%
    chi, f_peak = zener_chi(f)
    i = np.searchsorted(f, f_peak)
    assert min(f_peak / f[i - 1], f[i] / f_peak) > 1.15  # well between two points
    fit = instrument.fit_loss_peak(f, analysis.loss_factor(chi))
    np.testing.assert_allclose(fit.peak_frequency, f_peak, rtol=1e-8, atol=0)
    raw = f[np.argmax(analysis.loss_factor(chi))]
    assert abs(raw / f_peak - 1) > 0.1  # what the raw argmax would have given


@pytest.mark.parametrize(("make", "match"), [
    (lambda chi: chi.real, "must be complex"),
    (lambda chi: -chi, "positive real part"),
])
def test_loss_factor_bad_input(make, match):
    chi, _ = zener_chi(np.logspace(0, 3, 31))
    with pytest.raises(ValueError, match=match):
        analysis.loss_factor(make(chi))
