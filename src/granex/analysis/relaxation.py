"""Relaxation time from the noise level, and the calibration constant C.

The experiment (D'Anna & Gremaud 2001; D'Anna et al. 2003) relates the low-frequency noise level
|theta(f)|^2 of the torsion oscillator to the relaxation time by ``1 / |theta(f)|^2 = C tau_x``,
with C calibrated where the loss peak of the susceptibility is in the measured window
(``omega_p tau_x = 1``: :func:`granex.instrument.fit_loss_peak` and
:func:`granex.instrument.calibrate_C`). The paper quotes ``C ~ 2 pi 1500 mrad^-2 s``.

Unit convention (stated because the paper's is loose): C is a number such that

    tau_x [s] = 1 / (C * |theta(f)|^2 [mrad^2/Hz])      (C_units = "mrad^-2 s", the paper's)
    tau_x [s] = 1 / (C * |theta(f)|^2 [rad^2/Hz])       (C_units = "rad^-2 s")

so that the same physical C is 1e6 times larger in "rad^-2 s" than in "mrad^-2 s". Dimensionally
C carries mrad^-2 s^-2 (a level in mrad^2/Hz is mrad^2 s); the relation holds at the fixed
frequency where the level is read, which must be the same for calibration and use.

The reference frequency
-----------------------
A 1/f^2 level has no value without its frequency: read at the centre of whatever band the
data allow, tau_x would go as f^2 with the record's length. granex therefore reads the level
for tau_x from the fitted 1/f^2 law at ONE fixed frequency, :data:`REFERENCE_FREQUENCY` = 1 Hz
(a parameter, ``at=``, of :func:`granex.analysis.summarize`): ``|theta(f_ref)|^2 = K / f_ref^2``
with ``K = f^2 |theta(f)|^2`` the law's frequency-free amplitude, so at 1 Hz the level is K
numerically. C is defined at that frequency, and the paper's ``2 pi 1500 mrad^-2 s`` is taken
to hold there.

C and the jump size
-------------------
For a compound-Poisson walk (jumps J at rate 1/tau_x) the one-sided PSD is
``S1(f) = E[J^2] / (2 pi^2 f^2 tau_x)``, hence

    C = 2 pi^2 f_ref^2 / E[J^2]      (rad^-2 s convention, J in rad),

:func:`calibration_from_jump`. At f_ref = 1 Hz the paper's C corresponds to an rms jump of
``sqrt(2 pi^2 / (2 pi 1500e6)) = 4.577e-5 rad`` (:data:`PAPER_JUMP`).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex._validation import (
    as_float_array,
    check_choice,
    check_positive,
    check_scalar,
    scalar_or_array,
)
from granex.analysis.powerlaw import NoiseLevel
from granex.units import C_UNITS, PAPER_C, PAPER_JUMP, REFERENCE_FREQUENCY

__all__ = [
    "PAPER_C",
    "PAPER_JUMP",
    "REFERENCE_FREQUENCY",
    "calibration_from_jump",
    "relaxation_time",
]

LevelUnits = Literal["rad^2/Hz", "mrad^2/Hz"]
CUnits = Literal["mrad^-2 s", "rad^-2 s"]
LEVEL_UNITS: tuple[str, ...] = ("rad^2/Hz", "mrad^2/Hz")
_LEVEL_TO_RAD2 = {"rad^2/Hz": 1.0, "mrad^2/Hz": 1e-6}


def _level_in_c_units(level_rad2, c_units: str):
    return level_rad2 * C_UNITS[c_units]


def _level_rad2(noise_level, units: str) -> tuple[NDArray[np.float64], float | None]:
    """The level in rad^2/Hz and, for a NoiseLevel, its relative standard error."""
    if isinstance(noise_level, NoiseLevel):
        f = _LEVEL_TO_RAD2[check_choice("noise_level.units", noise_level.units, LEVEL_UNITS)]
        if not noise_level.value > 0:
            raise ValueError(f"noise_level.value must be > 0, got {noise_level.value!r}")
        return np.asarray(noise_level.value * f), noise_level.stderr / noise_level.value
    check_choice("units", units, LEVEL_UNITS)
    level = check_positive("noise_level", noise_level, strict=False)
    return level * _LEVEL_TO_RAD2[units], None


def calibration_from_jump(
    jump: float,
    reference_frequency: float = REFERENCE_FREQUENCY,
    *,
    C_units: CUnits = "rad^-2 s",
) -> float:
    """C = 2 pi^2 f_ref^2 / E[J^2] of a compound-Poisson walk with rms jump ``jump`` [rad].

    Then ``1 / (C |theta(f_ref)|^2)`` is the walk's mean time between jumps (module docstring).

    Parameters
    ----------
    jump : float
        Rms jump sqrt(E[J^2]) [rad], > 0.
    reference_frequency : float
        f_ref [Hz], > 0, where the level is read (:data:`REFERENCE_FREQUENCY`).
    C_units : {"rad^-2 s", "mrad^-2 s"}

    Returns
    -------
    float
        C in ``C_units``.

    Examples
    --------
    >>> round(calibration_from_jump(PAPER_JUMP, C_units="mrad^-2 s") / PAPER_C, 12)
    1.0
    """
    j = check_scalar("jump", jump, positive=True)
    f = check_scalar("reference_frequency", reference_frequency, positive=True)
    check_choice("C_units", C_units, C_UNITS)
    c_rad = 2.0 * np.pi**2 * f * f / (j * j)
    return float(c_rad / C_UNITS[C_units])


def relaxation_time(
    noise_level: float | ArrayLike | NoiseLevel,
    C: float = PAPER_C,
    *,
    units: LevelUnits = "rad^2/Hz",
    C_units: CUnits = "mrad^-2 s",
) -> float | NDArray[np.float64]:
    """tau_x = 1 / (C |theta(f)|^2) [s].

    Parameters
    ----------
    noise_level : float, array_like or NoiseLevel
        |theta(f)|^2, >= 0, in ``units`` (a NoiseLevel brings its own units). A zero level gives
        tau_x = +inf (nothing relaxes).
    C : float
        Calibration constant, > 0, in ``C_units``; default the paper's 2 pi 1500 mrad^-2 s.
    units : {"rad^2/Hz", "mrad^2/Hz"}
        Unit of ``noise_level``.
    C_units : {"mrad^-2 s", "rad^-2 s"}
        Convention of C (see the module docstring).

    Returns
    -------
    float or ndarray
        [s], shaped like ``noise_level``.

    Examples
    --------
    A level of 1 mrad^2/Hz (1e-6 rad^2/Hz) with the paper's C gives 1/(2 pi 1500) s = 106 us.
    """
    c = check_scalar("C", C, positive=True)
    check_choice("C_units", C_units, C_UNITS)
    level, _ = _level_rad2(noise_level, units)
    with np.errstate(divide="ignore"):
        tau = 1.0 / (c * _level_in_c_units(level, C_units))
    if isinstance(noise_level, NoiseLevel):
        return float(tau)
    return scalar_or_array(tau, noise_level)


def loss_factor(chi: ArrayLike) -> NDArray[np.float64]:
    """tan(delta) = |Im chi| / Re chi of a complex susceptibility, shape of ``chi``."""
    c = np.asarray(chi)
    if not np.iscomplexobj(c):
        raise ValueError("chi must be complex (chi' + i chi''), got a real array")
    re = as_float_array("chi.real", c.real)
    im = as_float_array("chi.imag", c.imag)
    if np.any(re <= 0):
        raise ValueError("chi must have a positive real part for the loss factor Im/Re")
    return np.abs(im) / re
