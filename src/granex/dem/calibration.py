"""C from grains up: the shaken bed's loss peak gives tau_x, its own noise the level.

The paper's calibration (DESIGN.md): ``1 / |theta(f)|^2 = C tau_x`` at a stated reference
frequency, with tau_x from the loss peak of the susceptibility. Here both halves come from one
shaken DEM run (:func:`granex.dem.susceptibility` with ``a_s > 0``, ``full_output=True``):

1. **tau_x from the loss peak.** The medium's part of the inverse susceptibility, ``Z = chi^-1
   - (K - I omega^2 + i omega c)`` (the probe's spring, inertia and damper taken off exactly,
   :func:`granex.instrument.medium_response`), gives the medium's loss factor ``tan phi_g = Im
   Z / (K + Re Z)``, which for a Maxwell medium is the Zener form ``Delta x / (1 + (1 + Delta)
   x^2)``, ``x = omega tau``, ``Delta = k_g / K``; :func:`granex.instrument.fit_loss_peak`
   (``variable="frequency"``) fits tau and Delta. The peak lies at ``omega_p tau = (1 +
   Delta)^(-1/2)``: the paper's ``omega_p tau_x = 1`` holds only when Delta << 1 (the
   medium soft against the spring), and :attr:`GrainCalibration.regime` says which regime the
   run is in.
2. **The level** from the record with the torque lines subtracted (the bed's own theta(t)
   noise under the same shaking): :func:`granex.instrument.noise_level_at` reads ``<f^2 S1>``
   in ``[f_b / sqrt 2, f_b sqrt 2]`` around a band frequency f_b inside ``1/tau << omega <<
   omega_0`` (checked, with a :class:`granex.errors.CalibrationRegimeWarning` otherwise);
   the 1/f^2 law carries it to the reference frequency f_ref, where C is defined
   (``units.REFERENCE_FREQUENCY``, 1 Hz, by default).

``C = 1 / (S1(f_ref) tau)``, its error from tau's (the fit's) and the level's (spectral)
errors. One run is one bed: the scatter between beds (:func:`granex.dem.stationarity.
between_beds`) is the error a scan should quote.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from granex._validation import check_choice, check_scalar
from granex.dem.bed import Bed
from granex.dem.susceptibility import susceptibility
from granex.errors import CalibrationRegimeWarning
from granex.instrument import (
    LossPeakFit,
    MediumResponse,
    fit_loss_peak,
    medium_response,
    noise_level_at,
)
from granex.instrument.calibration import NoiseLevelAt
from granex.units import C_UNITS, REFERENCE_FREQUENCY

__all__ = ["GrainCalibration", "grain_calibration", "calibrate"]

# omega_b tau below this, or f_b above this fraction of the probe's resonance: not 1/f^2.
_MIN_X = 5.0
_MAX_F_OVER_F0 = 1.0 / 3.0
# Delta below which omega_p tau = 1 reads tau within 1 % (1 - (1 + Delta)^(-1/2) < 0.01).
_SMALL_DELTA = 0.02


@dataclass(frozen=True, eq=False)
class GrainCalibration:
    """C of a shaken DEM bed (module docstring).

    Attributes
    ----------
    C, C_stderr : float
        ``1 / (S1(f_ref) tau)`` in ``C_units``.
    C_units : str
    tau, tau_stderr : float
        The medium's relaxation time [s] from the loss-peak fit.
    delta, delta_stderr : float
        ``k_g / K``.
    peak_frequency : float
        The loss peak [Hz] (``omega_p tau = (1 + Delta)^(-1/2)``).
    naive_error : float
        ``(1 + Delta)^(1/2) - 1``: the relative error of tau read by ``omega_p tau = 1``.
    regime : str
        ``"soft medium"`` (Delta < 0.02: ``omega_p tau = 1`` within 1 %) or ``"stiff
        medium"`` (the (1 + Delta) correction is needed, and applied).
    level, level_stderr : float
        S1(f_ref) [rad^2/Hz] by the 1/f^2 law from the band.
    band : NoiseLevelAt
        The level as read in the band around ``band_frequency``.
    spectral_slope, spectral_slope_stderr : float
        d ln S1 / d ln f between the octaves below and above f_b (-2 where the 1/f^2 law
        that carries the level to f_ref holds; a warning when it differs by > 3 errors).
    reference_frequency, band_frequency : float
        [Hz].
    omega_tau : float
        ``2 pi f_b tau`` (>= 5 for the 1/f^2 regime).
    f_over_f0 : float
        ``f_b`` over the probe's resonance ``sqrt((K + k_g) / I) / 2 pi``.
    fit : LossPeakFit
    medium : MediumResponse
        tau and k_g point by point (a Maxwell medium gives one tau at every frequency).
    tan_phi, tan_phi_stderr : ndarray
        The medium's loss factor at each probe frequency.
    """

    C: float
    C_stderr: float
    C_units: str
    tau: float
    tau_stderr: float
    delta: float
    delta_stderr: float
    peak_frequency: float
    naive_error: float
    regime: str
    level: float
    level_stderr: float
    band: NoiseLevelAt
    spectral_slope: float
    spectral_slope_stderr: float
    reference_frequency: float
    band_frequency: float
    omega_tau: float
    f_over_f0: float
    fit: LossPeakFit = field(repr=False)
    medium: MediumResponse = field(repr=False)
    tan_phi: np.ndarray = field(repr=False)
    tan_phi_stderr: np.ndarray = field(repr=False)


def grain_calibration(chi: xr.DataArray, noise: xr.DataArray, band_frequency: float, *,
                      reference_frequency: float = REFERENCE_FREQUENCY,
                      C_units: str = "mrad^-2 s") -> GrainCalibration:
    """C from a measured chi(f) and the same bed's noise record (module docstring).

    Parameters
    ----------
    chi : xarray.DataArray
        complex chi(frequency) with the coordinate ``chi_stderr`` and the attrs
        ``probe_stiffness``, ``probe_inertia``, ``probe_damping`` (as
        :func:`granex.dem.susceptibility` returns it); at least 3 frequencies.
    noise : xarray.DataArray
        theta(time) [rad] with the attr ``sample_rate`` (``SusceptibilityRun.noise``).
    band_frequency : float
        f_b [Hz] where the level is read, > 0.
    reference_frequency : float
        f_ref [Hz] where C is defined, > 0.
    C_units : {"mrad^-2 s", "rad^-2 s"}

    Warns
    -----
    CalibrationRegimeWarning
        ``2 pi f_b tau < 5`` (not above the loss peak), f_b above a third of the probe's
        resonance, a spectrum that is not 1/f^2 around f_b, or the shaking's line (``f_s``
        from chi's or the noise's attrs, or a harmonic) within ``[f_b / 2, 2 f_b]``.
    LossPeakRangeWarning, LossPeakFitWarning
        From the loss-peak fit (a peak outside the probe frequencies; a misfit).
    """
    check_choice("C_units", C_units, tuple(C_UNITS))
    f_b = check_scalar("band_frequency", band_frequency, positive=True)
    f_ref = check_scalar("reference_frequency", reference_frequency, positive=True)
    for name, value in (("chi", chi), ("noise", noise)):
        if not isinstance(value, xr.DataArray):
            raise ValueError(f"{name} must be an xarray.DataArray (granex.dem.susceptibility("
                             "..., a_s > 0, full_output=True)'s chi and noise; noise is None "
                             f"at rest), got {type(value).__name__}")
    for key in ("probe_stiffness", "probe_inertia", "probe_damping"):
        if key not in chi.attrs:
            raise ValueError(f"chi has no attr {key!r}: pass granex.dem.susceptibility's "
                             "result")
    if "sample_rate" not in noise.attrs:
        raise ValueError("noise has no attr 'sample_rate': pass SusceptibilityRun.noise")
    K, inertia, damping = (float(chi.attrs[k]) for k in ("probe_stiffness", "probe_inertia",
                                                          "probe_damping"))
    f = np.asarray(chi["frequency"].values, float)
    c = np.asarray(chi.values, complex)
    err = np.asarray(chi["chi_stderr"].values, float)
    med = medium_response(f, c, stiffness=K, inertia=inertia, damping=damping, chi_stderr=err)
    Z = med.impedance
    s_z = err / np.abs(c) ** 2              # error of Re Z and of Im Z each
    den = K + Z.real
    tan_g = Z.imag / den
    tan_err = s_z * np.sqrt(1.0 / den**2 + Z.imag**2 / den**4)
    fit = fit_loss_peak(f, tan_g, sigma=tan_err, variable="frequency")
    tau, tau_err = fit.tau, fit.tau_stderr
    rate = float(noise.attrs["sample_rate"])
    if 2.0 * f_b > rate / 2.0:   # the octave above f_b reaches 2 f_b
        raise ValueError(f"band_frequency {f_b:.4g} Hz: the level and its 1/f^2 check read the "
                         f"noise up to 2 band_frequency = {2 * f_b:.4g} Hz, above the record's "
                         f"Nyquist frequency {rate / 2:.4g} Hz; lower band_frequency")
    band = noise_level_at(noise.values, rate, f_b)
    # the 1/f^2 law checked where it is used: f^2 S1 in the octaves below and above f_b
    lo, hi = (noise_level_at(noise.values, rate, f_b * r) for r in (2**-0.5, 2**0.5))
    slope = -2.0 + math.log(hi.amplitude / lo.amplitude) / math.log(2.0)
    slope_err = math.hypot(lo.stderr / lo.value, hi.stderr / hi.value) / math.log(2.0)
    if abs(slope + 2.0) > 3.0 * slope_err:
        warnings.warn(
            f"the noise is not 1/f^2 around the band at {f_b:.4g} Hz (local slope "
            f"{slope:.2f} +/- {slope_err:.2f}): C carried to {f_ref:.4g} Hz by the 1/f^2 law "
            "depends on the band; read the level where the spectrum is 1/f^2 (another "
            "band_frequency)", CalibrationRegimeWarning, stacklevel=2)
    f_s = chi.attrs.get("f_s", noise.attrs.get("f_s"))
    if f_s is not None and float(f_s) > 0:
        # the noise record keeps the shaking's own response at f_s and its harmonics
        line = max(1, math.ceil(0.5 * f_b / float(f_s) - 1e-12)) * float(f_s)
        if line <= 2.0 * f_b:
            warnings.warn(
                f"the shaking's line at {line:.4g} Hz (f_s = {float(f_s):.4g} Hz or a harmonic) "
                f"lies in [{f_b / 2:.4g}, {2 * f_b:.4g}] Hz, where the level and its 1/f^2 "
                "check are read: the noise record keeps the shaking's own response there, "
                "which can set the level (C too small); give band_frequency below f_s / 2",
                CalibrationRegimeWarning, stacklevel=2)
    level = band.amplitude / f_ref**2
    level_err = band.stderr * (f_b / f_ref) ** 2
    unit = C_UNITS[C_units]
    C = 1.0 / (tau * level * unit)
    C_err = C * math.hypot(tau_err / tau, level_err / level)
    x_b = 2.0 * math.pi * f_b * tau
    f0 = math.sqrt(K * (1.0 + fit.delta) / inertia) / (2.0 * math.pi)
    if x_b < _MIN_X:
        warnings.warn(
            f"2 pi f_b tau = {x_b:.3g} (< {_MIN_X:g}): the band at {f_b:.4g} Hz is not well "
            "above the loss peak, where 1/S1 = C tau holds; raise band_frequency (or record "
            "at a larger a_s / lower tau)", CalibrationRegimeWarning, stacklevel=2)
    if f_b > _MAX_F_OVER_F0 * f0:
        warnings.warn(
            f"band_frequency {f_b:.4g} Hz is not well below the probe's resonance ({f0:.4g} "
            "Hz): the level there carries the resonance; lower band_frequency",
            CalibrationRegimeWarning, stacklevel=2)
    regime = "soft medium" if fit.delta < _SMALL_DELTA else "stiff medium"
    return GrainCalibration(
        C=C, C_stderr=C_err, C_units=C_units, tau=tau, tau_stderr=tau_err, delta=fit.delta,
        delta_stderr=fit.delta_stderr, peak_frequency=fit.peak_frequency,
        naive_error=math.sqrt(1.0 + fit.delta) - 1.0, regime=regime, level=level,
        level_stderr=level_err, band=band, spectral_slope=slope,
        spectral_slope_stderr=slope_err, reference_frequency=f_ref, band_frequency=f_b,
        omega_tau=x_b, f_over_f0=f_b / f0, fit=fit, medium=med, tan_phi=tan_g,
        tan_phi_stderr=tan_err)


def calibrate(bed: Bed, a_s: float, f_s: float, frequencies: Any, torque: float,
              band_frequency: float, seed: Any = None, *,
              reference_frequency: float = REFERENCE_FREQUENCY, C_units: str = "mrad^-2 s",
              **options: Any) -> tuple[GrainCalibration, xr.DataArray]:
    """Shake the bed with the probe torque at ``frequencies`` and calibrate C from it.

    ``options``: :func:`granex.dem.susceptibility`'s (``n_periods``, ``probe_delta``, the
    shaking options, ...). Returns the calibration and chi (attrs: the run's).
    """
    run = susceptibility(bed, frequencies, torque, seed, a_s=a_s, f_s=f_s, full_output=True,
                         **options)
    cal = grain_calibration(run.chi, run.noise, band_frequency,
                            reference_frequency=reference_frequency, C_units=C_units)
    return cal, run.chi
