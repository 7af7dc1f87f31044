"""dem.calibration: C = 1 / (S1(f_ref) tau) from a Maxwell medium's chi written here in closed
form and a random walk of known diffusion (one-sided PSD D / (pi^2 f^2)), generated here."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import xarray as xr

from granex.dem.calibration import grain_calibration
from granex.errors import CalibrationRegimeWarning

K, INERTIA, K_G, TAU = 1.0e-3, 4.0e-11, 0.8e-3, 0.01      # Delta = 0.8: a stiff medium
DAMPING = 2 * 0.5 * math.sqrt(K * INERTIA)
RATE, STEP = 2000.0, 1e-6                                  # the walk: D = STEP^2 RATE / 2


def _chi(rng: np.random.Generator, rel: float = 2e-3) -> xr.DataArray:
    f = np.geomspace(0.1, 10.0, 9) / (2 * math.pi * TAU)
    w = 2 * math.pi * f
    chi = 1.0 / (K - INERTIA * w**2 + 1j * w * DAMPING
                 + K_G * 1j * w * TAU / (1 + 1j * w * TAU))
    err = rel * np.abs(chi)
    noisy = chi + err * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    da = xr.DataArray(noisy, dims=("frequency",), coords={"frequency": f},
                      attrs={"probe_stiffness": K, "probe_inertia": INERTIA,
                             "probe_damping": DAMPING})
    return da.assign_coords(chi_stderr=("frequency", err))


def _walk(rng: np.random.Generator, n: int = 2**17) -> xr.DataArray:
    theta = np.cumsum(STEP * rng.standard_normal(n))
    return xr.DataArray(theta, dims=("time",), attrs={"sample_rate": RATE})


def test_c_from_a_maxwell_chi_and_a_random_walk():
    rng = np.random.default_rng(27)
    cal = grain_calibration(_chi(rng), _walk(rng), 150.0, reference_frequency=1.0,
                            C_units="rad^-2 s")
    d = STEP**2 * RATE / 2
    expect = math.pi**2 * 1.0**2 / (d * TAU)                # 1 / (tau D / (pi^2 f_ref^2))
    assert cal.tau == pytest.approx(TAU, abs=3 * cal.tau_stderr)
    assert cal.tau_stderr < 0.02 * TAU
    assert cal.delta == pytest.approx(K_G / K, abs=3 * cal.delta_stderr)
    assert cal.C == pytest.approx(expect, abs=3 * cal.C_stderr)
    assert cal.C_stderr < 0.1 * cal.C
    assert cal.spectral_slope == pytest.approx(-2.0, abs=3 * cal.spectral_slope_stderr)
    assert cal.regime == "stiff medium"
    assert cal.naive_error == pytest.approx(math.sqrt(1 + cal.delta) - 1)
    # the loss peak at omega_p tau = (1 + Delta)^(-1/2), not 1
    assert 2 * math.pi * cal.peak_frequency * TAU == pytest.approx(
        1 / math.sqrt(1 + K_G / K), rel=0.02)
    # every point's Maxwell tau agrees with the true one within its error
    assert np.all(np.abs(cal.medium.tau - TAU) < 4 * cal.medium.tau_stderr)
    # per mrad^-2: the same C, a million times smaller
    rng = np.random.default_rng(27)
    cal_m = grain_calibration(_chi(rng), _walk(rng), 150.0)
    assert cal_m.C == pytest.approx(cal.C * 1e-6, rel=1e-12)


def test_a_spectrum_that_is_not_1_over_f2_warns():
    # a walk of a walk (1/f^4), generated here: the level carried by the 1/f^2 law is wrong
    rng = np.random.default_rng(5)
    walk2 = xr.DataArray(np.cumsum(np.cumsum(STEP * rng.standard_normal(2**17))) / RATE,
                         dims=("time",), attrs={"sample_rate": RATE})
    with pytest.warns(CalibrationRegimeWarning, match=r"not 1/f\^2 around the band"):
        cal = grain_calibration(_chi(rng), walk2, 150.0)
    assert cal.spectral_slope == pytest.approx(-4.0, abs=0.3)


def test_a_band_below_the_1_over_f2_regime_warns():
    rng = np.random.default_rng(3)
    with pytest.warns(CalibrationRegimeWarning, match="not well above the loss peak"):
        grain_calibration(_chi(rng), _walk(rng), 40.0)


@pytest.mark.parametrize(("kw", "match"), [
    ({"band_frequency": -1.0}, "band_frequency must be > 0"),
    ({"C_units": "furlong"}, "C_units must be one of"),
])
def test_bad_calibration_input(kw, match):
    rng = np.random.default_rng(1)
    args = {"band_frequency": 150.0, **kw}
    with pytest.raises(ValueError, match=match):
        grain_calibration(_chi(rng), _walk(rng), **args)


def test_a_record_without_noise_is_refused():
    rng = np.random.default_rng(1)
    quiet = xr.DataArray(np.zeros(2**14), dims=("time",), attrs={"sample_rate": RATE})
    with pytest.raises(ValueError, match="theta is constant"):     # e.g. the grains deleted
        grain_calibration(_chi(rng), quiet, 150.0)


def test_chi_without_the_probe_attrs_is_refused():
    rng = np.random.default_rng(1)
    chi = _chi(rng)
    chi.attrs = {}
    with pytest.raises(ValueError, match="probe_stiffness"):
        grain_calibration(chi, _walk(rng), 150.0)


@pytest.mark.parametrize(("kw", "match"), [
    ({"band_frequency": 600.0}, "band_frequency 600 Hz: .* above the record's Nyquist"),
    ({"noise": None}, "noise must be an xarray.DataArray .* got NoneType"),
])
def test_a_band_above_nyquist_or_no_noise_names_the_argument(kw, match):
    # 2 x 600 Hz > 1000 Hz (the walk's Nyquist frequency): the octave check cannot be read;
    # noise None is what an unshaken SusceptibilityRun holds
    rng = np.random.default_rng(1)
    args = {"chi": _chi(rng), "noise": _walk(rng), "band_frequency": 150.0, **kw}
    with pytest.raises(ValueError, match=match):
        grain_calibration(**args)


def test_the_shaking_line_in_the_band_warns():
    # a line at f_s = f_b on the walk, generated here, sets the level (C ~10x too small
    # at this amplitude) while the slope check, its two octaves sharing the line, passes
    rng = np.random.default_rng(27)
    chi, walk = _chi(rng), _walk(rng)
    t = np.arange(walk.size) / RATE
    shaken = walk.copy(data=walk.values + 3e-6 * np.sin(2 * math.pi * 150.0 * t))
    shaken.attrs["f_s"] = 150.0
    with pytest.warns(CalibrationRegimeWarning, match=r"shaking's line at 150 Hz"):
        wrong = grain_calibration(chi, shaken, 150.0)
    assert wrong.C < 0.2 * grain_calibration(chi, walk, 150.0).C
    # f_s above 2 f_b: no line in the bands read, no warning
    walk.attrs["f_s"] = 400.0
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationRegimeWarning)
        grain_calibration(chi, walk, 150.0)
