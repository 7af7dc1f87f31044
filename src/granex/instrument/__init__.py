"""The instrument: a torsion oscillator in a granular medium, as measured.

granex models the medium; this package models the probe that measures it (D'Anna & Gremaud,
PRE 64, 011306 (2001); D'Anna, PRE 62 (2000)): its susceptibility and loss peak, Langevin
records with FDT noise and the medium's configurational jumps, the lock-in estimate of chi, the
FDT effective temperature, the loss-peak fit, and the calibration ``1/|theta(f)|^2 = C tau_x``.

- :class:`TorsionOscillator` (``.susceptibility``, ``.loss_factor``, ``.loss_peak``,
  ``.simulate``), :func:`zener_loss_factor`
- :func:`simulate` / :class:`Drive`: exact Langevin records (``langevin``; the shared types
  in ``statespace``)
- :func:`lock_in` -> :class:`LockInResult`
- :func:`effective_temperature` -> :class:`EffectiveTemperature`
- :func:`fit_loss_peak` -> :class:`LossPeakFit`
- :func:`medium_response`: tau and k_g of the medium from a measured chi
- :func:`predicted_C`, :func:`calibrate_C`, :func:`simulated_calibration`,
  :func:`noise_level_at`
- :func:`susceptibility_scan`, :func:`peak_amplitude`: the loss peak versus a_s (Gamma)
"""

from granex.instrument.calibration import (
    CalibrationPrediction,
    ScanCalibration,
    SimulatedCalibration,
    calibrate_C,
    noise_level_at,
    predicted_C,
    simulated_calibration,
)
from granex.instrument.langevin import simulate
from granex.instrument.lockin import LockInResult, lock_in
from granex.instrument.losspeak import LossPeakFit, fit_loss_peak
from granex.instrument.medium import MediumResponse, medium_response
from granex.instrument.oscillator import LossPeak, TorsionOscillator, zener_loss_factor
from granex.instrument.scan import peak_amplitude, susceptibility_scan
from granex.instrument.statespace import Drive
from granex.instrument.teff import EffectiveTemperature, effective_temperature

__all__ = [
    "CalibrationPrediction",
    "Drive",
    "EffectiveTemperature",
    "LockInResult",
    "LossPeak",
    "LossPeakFit",
    "MediumResponse",
    "ScanCalibration",
    "SimulatedCalibration",
    "TorsionOscillator",
    "calibrate_C",
    "effective_temperature",
    "fit_loss_peak",
    "lock_in",
    "medium_response",
    "noise_level_at",
    "peak_amplitude",
    "predicted_C",
    "simulate",
    "simulated_calibration",
    "susceptibility_scan",
    "zener_loss_factor",
]
