"""Relaxation time from the noise level, and the calibration constant C from the loss peak.

The experiment (D'Anna & Gremaud 2001; D'Anna et al. 2003) relates the low-frequency noise level
|theta(f)|^2 of the torsion oscillator to the relaxation time by ``1 / |theta(f)|^2 = C tau_x``,
with C calibrated where the loss peak of the susceptibility is in the measured window
(``omega_p tau_x = 1``). The paper quotes ``C ~ 2 pi 1500 mrad^-2 s``.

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

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from granex._validation import (
    as_float_array,
    check_choice,
    check_positive,
    check_scalar,
    scalar_or_array,
)
from granex.analysis.powerlaw import NoiseLevel
from granex.errors import FitError
from granex.units import C_UNITS, PAPER_C, PAPER_JUMP, REFERENCE_FREQUENCY

__all__ = [
    "PAPER_C",
    "PAPER_JUMP",
    "REFERENCE_FREQUENCY",
    "calibration_from_jump",
    "relaxation_time",
    "calibrate_from_susceptibility",
    "SusceptibilityCalibration",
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


@dataclass(frozen=True, eq=False)
class SusceptibilityCalibration:
    """The loss peak of a susceptibility and the calibration constant it gives.

    Attributes
    ----------
    f_peak, f_peak_stderr : float
        Fitted loss-peak frequency f_p and its standard error [Hz].
    tau_x, tau_x_stderr : float
        1 / (2 pi f_p) and its error [s].
    loss_peak : float
        Height of the fitted loss-factor peak (dimensionless).
    width : float
        Fuoss-Kirkwood beta (1 for a Debye peak; < 1 broader).
    model : str
        "debye" or "fuoss_kirkwood".
    n_points : int
        Points used in the fit.
    C, C_stderr : float or None
        1 / (tau_x |theta(f)|^2) in ``C_units``, when a noise level was given; the error
        combines those of f_p and of a NoiseLevel's value.
    C_units : str
    """

    f_peak: float
    f_peak_stderr: float
    tau_x: float
    tau_x_stderr: float
    loss_peak: float
    width: float
    model: str
    n_points: int
    C: float | None = None
    C_stderr: float | None = None
    C_units: str = "mrad^-2 s"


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


def calibrate_from_susceptibility(
    f: ArrayLike,
    chi: ArrayLike,
    noise_level: float | NoiseLevel | None = None,
    *,
    model: Literal["debye", "fuoss_kirkwood"] = "debye",
    threshold: float = 0.3,
    units: LevelUnits = "rad^2/Hz",
    C_units: CUnits = "mrad^-2 s",
) -> SusceptibilityCalibration:
    """Fit the loss peak of chi(f), tau_x = 1/(2 pi f_p), and C = 1/(tau_x |theta(f)|^2).

    The loss factor ``L = tan(delta) = |Im chi| / Re chi`` is fitted by least squares (equal
    weights: noise of chi proportional to |chi| gives a uniform noise of L) around its maximum
    by ``L(f) = L_p sech(beta ln(f / f_p))``: the exact shape of a Debye / standard-linear-solid
    loss peak for beta = 1 (``model="debye"``), broadened symmetrically in ln f for beta < 1
    (Fuoss-Kirkwood, ``model="fuoss_kirkwood"``). The peak frequency is therefore resolved
    between grid points, unlike the raw argmax. Errors come from the Gauss-Newton covariance
    scaled by the residual variance.

    Parameters
    ----------
    f : array_like, shape (n,)
        Frequencies [Hz], > 0, increasing.
    chi : array_like of complex, shape (n,)
        Susceptibility (either sign convention of the imaginary part), Re chi > 0.
    noise_level : float or NoiseLevel, optional
        |theta(f)|^2 measured at the same conditions, in ``units``; gives C.
    model : {"debye", "fuoss_kirkwood"}
    threshold : float
        Points with L >= threshold * max(L) around the maximum are fitted, 0 < threshold < 1.
    units : {"rad^2/Hz", "mrad^2/Hz"}
        Unit of a float ``noise_level``.
    C_units : {"mrad^-2 s", "rad^-2 s"}
        Convention of the returned C (see the module docstring).

    Returns
    -------
    SusceptibilityCalibration

    Raises
    ------
    ValueError
        Bad shapes or values, a maximum at the edge of the frequency range (no peak inside),
        too few points above ``threshold``.
    FitError
        The least-squares fit failed.
    """
    check_choice("model", model, ("debye", "fuoss_kirkwood"))
    check_choice("C_units", C_units, C_UNITS)
    thr = check_scalar("threshold", threshold, minimum=0.0, exclusive=True)
    if thr >= 1:
        raise ValueError(f"threshold must be < 1, got {thr!r}")
    fa = check_positive("f", f)
    if fa.ndim != 1 or np.shape(chi) != fa.shape:
        raise ValueError(
            f"f and chi must be 1-D of the same shape, got {fa.shape} and {np.shape(chi)}"
        )
    if np.any(np.diff(fa) <= 0):
        raise ValueError("f must be strictly increasing")
    loss = loss_factor(chi)
    if not np.any(loss > 0):
        raise ValueError("chi has no loss (Im chi = 0 everywhere)")
    i_max = int(np.argmax(loss))
    if i_max == 0 or i_max == fa.size - 1:
        raise ValueError(
            f"the loss factor is largest at the edge of the frequency range "
            f"({fa[i_max]:.4g} Hz): the loss peak is not inside the data"
        )
    # the contiguous run of points above threshold around the maximum
    above = loss >= thr * loss[i_max]
    lo = i_max
    while lo > 0 and above[lo - 1]:
        lo -= 1
    hi = i_max
    while hi < fa.size - 1 and above[hi + 1]:
        hi += 1
    n_par = 2 if model == "debye" else 3
    n = hi - lo + 1
    if n < n_par + 1:
        raise ValueError(
            f"only {n} points have a loss factor >= {thr} x its maximum; "
            f"the {model} fit needs at least {n_par + 1}"
        )
    x = np.log(fa[lo : hi + 1])
    y = loss[lo : hi + 1]

    def model_loss(p: NDArray[np.float64]) -> NDArray[np.float64]:
        beta = p[2] if n_par == 3 else 1.0
        z = np.abs(beta * (x - p[1]))
        # L_p sech z = 2 L_p e^{-z} / (1 + e^{-2z}), stable for large z
        return 2.0 * np.exp(p[0] - z) / (1.0 + np.exp(-2.0 * z))

    def residuals(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return model_loss(p) - y

    def jac(p: NDArray[np.float64]) -> NDArray[np.float64]:
        beta = p[2] if n_par == 3 else 1.0
        th = np.tanh(beta * (x - p[1]))
        m = model_loss(p)
        cols = [m, m * beta * th]
        if n_par == 3:
            cols.append(-m * (x - p[1]) * th)
        return np.column_stack(cols)

    p0 = np.array([np.log(y[i_max - lo]), x[i_max - lo], 1.0][:n_par])
    lower = [-np.inf, x[0] - 1.0, 0.05][:n_par]
    upper = [np.inf, x[-1] + 1.0, 20.0][:n_par]
    sol = scipy.optimize.least_squares(
        residuals,
        p0,
        jac=jac,
        bounds=(lower, upper),
        x_scale="jac",
        ftol=1e-13,
        xtol=1e-13,
        gtol=1e-13,
    )
    if not sol.success:
        raise FitError(f"loss-peak fit failed: {sol.message}")
    p = sol.x
    dof = n - n_par  # >= 1: n > n_par was required above
    rss = float(np.sum(sol.fun**2))
    jtj = sol.jac.T @ sol.jac
    try:
        pcov = np.linalg.inv(jtj) * (rss / dof)
    except np.linalg.LinAlgError as exc:
        raise FitError("loss-peak fit: singular Jacobian") from exc
    f_p = float(np.exp(p[1]))
    rel_fp = float(np.sqrt(max(pcov[1, 1], 0.0)))  # error of ln f_p
    tau = 1.0 / (2.0 * np.pi * f_p)
    c_val = c_err = None
    if noise_level is not None:
        level, rel_level = _level_rad2(noise_level, units)
        level = float(level)
        if not level > 0:
            raise ValueError("noise_level must be > 0 to calibrate C")
        c_val = float(1.0 / (tau * _level_in_c_units(level, C_units)))
        c_err = float(c_val * np.hypot(rel_fp, rel_level or 0.0))
    return SusceptibilityCalibration(
        f_peak=f_p,
        f_peak_stderr=f_p * rel_fp,
        tau_x=float(tau),
        tau_x_stderr=float(tau * rel_fp),
        loss_peak=float(np.exp(p[0])),
        width=float(p[2]) if n_par == 3 else 1.0,
        model=model,
        n_points=n,
        C=c_val,
        C_stderr=c_err,
        C_units=C_units,
    )
