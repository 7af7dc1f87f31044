"""The calibration ``1 / |theta(f)|^2 = C tau_x``: C predicted by the instrument, and measured.

The prediction (the Maxwell arm's FDT noise, ``C = omega_ref^2 (1 + Delta)^2 / (2 Delta^2 J^2)``
for jumps of rms J) and the paper's measurement protocol (a loss-peak scan over a_s, the level
at f_ref at the peak): docs/notes/calibration.md (the documentation site).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex._validation import as_float_array, check_choice, check_scalar
from granex.analysis import power_spectrum
from granex.errors import CalibrationRegimeWarning
from granex.instrument.lockin import lock_in
from granex.instrument.losspeak import LossPeakFit, fit_loss_peak
from granex.instrument.oscillator import TorsionOscillator
from granex.instrument.statespace import Drive
from granex.model import ExtremeEventModel
from granex.units import C_UNITS

__all__ = [
    "C_UNITS",
    "CalibrationPrediction",
    "NoiseLevelAt",
    "ScanCalibration",
    "SimulatedCalibration",
    "calibrate_C",
    "noise_level_at",
    "predicted_C",
    "simulated_calibration",
]

CUnits = Literal["mrad^-2 s", "rad^-2 s"]
# omega_ref tau below this, or f_ref above this fraction of the resonance: C is not constant.
_MIN_X_REF = 5.0
_MAX_F_OVER_F0 = 1.0 / 3.0
# Scan points nearest the loss peak through which ln S1 is interpolated, quadratic in ln a_s.
_LEVEL_POINTS = 5
_LEVEL_DEGREE = 2


def _c_from(level_rad2: float, tau: float, c_units: str) -> float:
    return 1.0 / (tau * level_rad2 * C_UNITS[c_units])


@dataclass(frozen=True)
class CalibrationPrediction:
    """C predicted from the oscillator (see the module docstring).

    Attributes
    ----------
    C : float
        ``omega_ref^2 (K + k_g)^2 / (4 T k_g)`` in ``C_units``.
    C_exact : float
        ``1 / (tau S1_exact(f_ref))`` with the exact FDT PSD at this oscillator's tau, in
        ``C_units`` (equals C inside the regime).
    relative_error : float
        ``C_exact / C - 1``.
    C_per_f2 : float
        ``C / f_ref^2``: the constant of the frequency-free amplitude ``f^2 S1`` (C_units Hz^-2).
    reference_frequency : float
        [Hz].
    temperature : float
        The noise temperature used, ``k_B T`` [J].
    C_units : str
    omega_tau : float
        ``omega_ref tau`` (>> 1 needed).
    f_over_f0 : float
        ``f_ref / f_0`` (<< 1 needed).
    """

    C: float
    C_exact: float
    relative_error: float
    C_per_f2: float
    reference_frequency: float
    temperature: float
    C_units: str
    omega_tau: float
    f_over_f0: float


def predicted_C(osc: TorsionOscillator, *, reference_frequency: float = 1.0,
                temperature: float | None = None, C_units: CUnits = "mrad^-2 s"
                ) -> CalibrationPrediction:
    """The C of ``1 / S1(f_ref) = C tau`` that this oscillator implies.

    Parameters
    ----------
    osc : TorsionOscillator
        With a Maxwell medium (``medium_stiffness > 0``).
    reference_frequency : float
        f_ref [Hz], > 0, where the level is read (default 1 Hz; the calibration and its use
        must read at the same one).
    temperature : float, optional
        Noise temperature ``k_B T`` [J]; default the jumps' ``osc.jump_temperature``.
    C_units : {"mrad^-2 s", "rad^-2 s"}

    Raises
    ------
    ValueError
        No Maxwell medium, or no temperature (no jumps and none given).
    """
    f_ref = check_scalar("reference_frequency", reference_frequency, positive=True)
    check_choice("C_units", C_units, C_UNITS)
    if osc.medium != "maxwell" or osc.medium_stiffness == 0:
        raise ValueError("predicted_C needs a Maxwell medium (medium_stiffness > 0)")
    if temperature is None:
        T = osc.jump_temperature
        if not T > 0:
            raise ValueError("temperature is needed: the oscillator has no jumps to set one")
    else:
        T = check_scalar("temperature", temperature, positive=True)
    K, kg = osc.stiffness, osc.medium_stiffness
    w = 2.0 * math.pi * f_ref
    c_rad = w * w * (K + kg) ** 2 / (4.0 * T * kg)
    c = c_rad / C_UNITS[C_units]
    tau = osc.medium_tau
    if math.isfinite(tau):
        c_exact = _c_from(float(osc.thermal_psd(f_ref, T)), tau, C_units)
    else:
        c_exact = math.inf
    return CalibrationPrediction(C=c, C_exact=c_exact, relative_error=c_exact / c - 1.0,
                                 C_per_f2=c / f_ref**2, reference_frequency=f_ref,
                                 temperature=T, C_units=C_units, omega_tau=w * tau,
                                 f_over_f0=f_ref / osc.natural_frequency)


@dataclass(frozen=True)
class NoiseLevelAt:
    """A noise level read at a reference frequency from the local 1/f^2 amplitude.

    Attributes
    ----------
    value, stderr : float
        ``S1(f_ref)`` [rad^2/Hz] and its standard error (spectral estimate; the extra variance
        of a record made of few jumps is not included).
    amplitude : float
        ``<f^2 S1>`` over the band [rad^2 Hz].
    reference_frequency : float
        [Hz].
    band : tuple of float
        [Hz].
    n_bins : int
    """

    value: float
    stderr: float
    amplitude: float
    reference_frequency: float
    band: tuple[float, float]
    n_bins: int


def noise_level_at(theta: ArrayLike, sample_rate: float | None, reference_frequency: float,
                   *, width: float = math.sqrt(2.0), nperseg: int | None = None
                   ) -> NoiseLevelAt:
    """S1(f_ref) from the mean of ``f^2 S1(f)`` over ``[f_ref / width, f_ref * width]``.

    The band is set by the stated reference frequency alone (nothing is chosen from the data
    or from a truth); on a 1/f^2 spectrum ``f^2 S1`` is flat there and its mean over the
    band divided by ``f_ref^2`` is the level at f_ref.

    Parameters
    ----------
    theta : array_like or xarray.DataArray
        [rad].
    sample_rate : float or None
        [Hz].
    reference_frequency : float
        f_ref [Hz], > 0, below the Nyquist frequency / width.
    width : float
        Half-width factor of the band, > 1.
    nperseg : int, optional
        Welch segment length.
    """
    f_ref = check_scalar("reference_frequency", reference_frequency, positive=True)
    width = check_scalar("width", width, minimum=1.0, exclusive=True)
    sp = power_spectrum(theta, sample_rate, nperseg=nperseg, full_output=True)
    lo, hi = f_ref / width, f_ref * width
    if hi > sp.sample_rate / 2:
        raise ValueError(f"reference_frequency * width = {hi:.4g} Hz is above the Nyquist "
                         f"frequency {sp.sample_rate / 2:.4g} Hz")
    sel = (sp.f >= lo) & (sp.f <= hi)
    n = int(sel.sum())
    if n < 3:
        raise ValueError(f"only {n} spectral bin(s) in [{lo:.4g}, {hi:.4g}] Hz (resolution "
                         f"{sp.df:.4g} Hz): use a longer record or a larger nperseg")
    y = sp.f[sel] ** 2 * sp.psd[sel]
    c = sp.ordinate_covariance
    var = sum((2.0 if d else 1.0) * float(c[d]) * float(y[: n - d] @ y[d:])
              for d in range(min(c.size, n))) / n**2
    amp = float(np.mean(y))
    return NoiseLevelAt(value=amp / f_ref**2, stderr=math.sqrt(var) / f_ref**2, amplitude=amp,
                        reference_frequency=f_ref, band=(lo, hi), n_bins=n)


@dataclass(frozen=True, eq=False)
class ScanCalibration:
    """C measured from a loss-peak scan over the shaking amplitude.

    Attributes
    ----------
    C, C_stderr : float
        In ``C_units``.
    C_units : str
    tau_peak, tau_peak_stderr : float
        ``tau(a_p) = (1 + Delta)^(-1/2) / omega_p`` [s].
    amplitude_peak, amplitude_peak_stderr : float
        ``a_p`` [m].
    level_peak, level_peak_stderr : float
        ``S1(f_ref)`` at ``a_p`` [rad^2/Hz].
    delta : float
    reference_frequency, drive_frequency : float
        [Hz].
    fit : LossPeakFit
    level_slope : float
        ``d ln S1 / d ln a_s`` of the scan's levels at the peak.
    level_curvature : float
        ``d^2 ln S1 / d (ln a_s)^2 / 2`` there.
    peak_in_range : bool
        Whether ``a_p`` lies inside the scanned amplitudes; if not, C is an extrapolation
        and should not be used (the fit warns with a LossPeakRangeWarning).
    """

    C: float
    C_stderr: float
    C_units: str
    tau_peak: float
    tau_peak_stderr: float
    amplitude_peak: float
    amplitude_peak_stderr: float
    level_peak: float
    level_peak_stderr: float
    delta: float
    reference_frequency: float
    drive_frequency: float
    fit: LossPeakFit = field(repr=False)
    level_slope: float = math.nan
    level_curvature: float = math.nan
    peak_in_range: bool = True

    def tau_from_level(self, level: ArrayLike) -> NDArray[np.float64]:
        """``tau = 1 / (C S1)`` [s] from levels S1(f_ref) in rad^2/Hz."""
        lv = as_float_array("level", level)
        return 1.0 / (self.C * lv * C_UNITS[self.C_units])


def calibrate_C(a_s: ArrayLike, tan_phi: ArrayLike, level: ArrayLike, *,
                drive_frequency: float, reference_frequency: float,
                tan_phi_stderr: ArrayLike | None = None, level_stderr: ArrayLike | None = None,
                C_units: CUnits = "mrad^-2 s", offset: bool = False,
                resonance_frequency: float | None = None) -> ScanCalibration:
    """C from a scan over a_s at fixed f_p: loss-peak fit, then the level at the peak.

    Parameters
    ----------
    a_s : array_like, shape (n,)
        Shaking amplitudes [m].
    tan_phi : array_like, shape (n,)
        Loss factor at f_p at each (e.g. ``LockInResult.loss_factor``).
    level : array_like, shape (n,)
        Noise level S1(f_ref) [rad^2/Hz] at each (e.g. :func:`noise_level_at`).
    drive_frequency, reference_frequency : float
        f_p and f_ref [Hz].
    tan_phi_stderr, level_stderr : array_like, optional
        Standard errors.
    C_units : {"mrad^-2 s", "rad^-2 s"}
    offset : bool
        Fit a constant background loss (the bare oscillator's).
    resonance_frequency : float, optional
        The oscillator's resonance [Hz], to check ``f_ref << f_0``.

    Warns
    -----
    CalibrationRegimeWarning
        When ``omega_ref tau(a_p) < 5`` or ``f_ref > f_0 / 3``.
    """
    check_choice("C_units", C_units, C_UNITS)
    f_ref = check_scalar("reference_frequency", reference_frequency, positive=True)
    a = as_float_array("a_s", a_s).ravel()
    lv = as_float_array("level", level).ravel()
    if lv.shape != a.shape:
        raise ValueError(f"level must have the length of a_s ({a.size}), got {lv.size}")
    if (lv <= 0).any():
        raise ValueError("level must be > 0 rad^2/Hz")
    fit = fit_loss_peak(a, tan_phi, sigma=tan_phi_stderr, variable="amplitude",
                        drive_frequency=drive_frequency, offset=offset)
    a_p, a_p_err = fit.peak_amplitude, fit.peak_amplitude_stderr
    # ln S1 = alpha + beta u + gamma u^2, u = ln(a / a_p): weighted through the levels of the
    # scan points nearest the peak (ln tau is concave in ln a there: a line reads it low)
    rel = (np.full(a.shape, 0.05) if level_stderr is None
           else as_float_array("level_stderr", level_stderr).ravel() / lv)
    if rel.shape != a.shape or (rel <= 0).any():
        raise ValueError("level_stderr must be > 0 and have the length of a_s")
    u = np.log(a) - math.log(a_p)
    near = np.argsort(np.abs(u))[: min(_LEVEL_POINTS, a.size)]
    u, ll, wts = u[near], np.log(lv[near]), 1.0 / rel[near] ** 2
    X = np.vander(u, min(_LEVEL_DEGREE, u.size - 2) + 1, increasing=True)
    cov_line = np.linalg.inv(X.T @ (X * wts[:, None]))
    coef = cov_line @ (X.T @ (wts * ll))
    resid = ll - X @ coef
    dof = max(u.size - X.shape[1], 1)
    if level_stderr is None:
        cov_line = cov_line * float(np.sum(wts * resid**2)) / dof
    ln_level = float(coef[0])
    slope = float(coef[1])
    curvature = float(coef[2]) if coef.size > 2 else 0.0
    var_ln_level = float(cov_line[0, 0]) + (slope * a_p_err / a_p) ** 2
    level_pk = math.exp(ln_level)
    tau_pk, tau_err = fit.tau, fit.tau_stderr
    c = _c_from(level_pk, tau_pk, C_units)
    c_err = c * math.sqrt(var_ln_level + (tau_err / tau_pk) ** 2)
    x_ref = 2.0 * math.pi * f_ref * tau_pk
    if x_ref < _MIN_X_REF:
        warnings.warn(
            f"omega_ref tau at the loss peak is {x_ref:.3g} (< {_MIN_X_REF:g}): f_ref = "
            f"{f_ref:.4g} Hz is not well above the loss peak, where 1/S1 = C tau holds; the "
            "calibrated C is not a constant there: raise reference_frequency",
            CalibrationRegimeWarning, stacklevel=2)
    if resonance_frequency is not None:
        f0 = check_scalar("resonance_frequency", resonance_frequency, positive=True)
        if f_ref > _MAX_F_OVER_F0 * f0:
            warnings.warn(
                f"f_ref = {f_ref:.4g} Hz is not well below the resonance ({f0:.4g} Hz): the "
                "level there carries the resonance; lower reference_frequency",
                CalibrationRegimeWarning, stacklevel=2)
    return ScanCalibration(C=c, C_stderr=c_err, C_units=C_units, tau_peak=tau_pk,
                           tau_peak_stderr=tau_err, amplitude_peak=a_p,
                           amplitude_peak_stderr=a_p_err, level_peak=level_pk,
                           level_peak_stderr=level_pk * math.sqrt(var_ln_level),
                           delta=fit.delta, reference_frequency=f_ref,
                           drive_frequency=fit.peak_frequency, fit=fit, level_slope=slope,
                           level_curvature=curvature,
                           peak_in_range=bool(a.min() <= a_p <= a.max()))


@dataclass(frozen=True, eq=False)
class SimulatedCalibration:
    """A simulated susceptibility experiment and the C it gives.

    Attributes
    ----------
    calibration : ScanCalibration
        The measured C.
    predicted : CalibrationPrediction
        The C the oscillator model predicts (at the peak's tau).
    a_s : ndarray, shape (n,)
        [m].
    chi, chi_stderr : ndarray, shape (n,)
        Lock-in chi [rad/(N m)] at f_p and its per-quadrature error.
    tan_phi, tan_phi_stderr : ndarray, shape (n,)
    level, level_stderr : ndarray, shape (n,)
        S1(f_ref) [rad^2/Hz].
    tau_true : ndarray, shape (n,)
        The model's tau_x(a_s, f_s) [s] (truth, for comparison only; not used).
    n_jumps : ndarray of int, shape (n,)
    """

    calibration: ScanCalibration
    predicted: CalibrationPrediction
    a_s: NDArray[np.float64]
    chi: NDArray[np.complex128]
    chi_stderr: NDArray[np.float64]
    tan_phi: NDArray[np.float64]
    tan_phi_stderr: NDArray[np.float64]
    level: NDArray[np.float64]
    level_stderr: NDArray[np.float64]
    tau_true: NDArray[np.float64]
    n_jumps: NDArray[np.int64]


def simulated_calibration(model: ExtremeEventModel, f_s: float, a_s: ArrayLike, *, inertia: float,
                          stiffness: float, medium_stiffness: float, damping: float = 0.0,
                          drive_frequency: float, torque_amplitude: float, duration: float,
                          sample_rate: float, reference_frequency: float,
                          temperature: float = 0.0, seed: Any = None,
                          C_units: CUnits = "mrad^-2 s",
                          jump: float | None = None) -> SimulatedCalibration:
    """The paper's calibration run on a simulated material: C from a loss-peak scan.

    At each amplitude, a driven record of the oscillator in the shaken material
    (:meth:`TorsionOscillator.in_shaken_medium`, jumps included) is lock-in analysed at f_p
    (chi, tan(phi)) and its noise level read at f_ref (:func:`noise_level_at`); then
    :func:`calibrate_C`. Nothing is chosen from the truth (tau_true is returned for
    comparison only).

    Parameters
    ----------
    model : granex.model.ExtremeEventModel
    f_s : float
        Shaking frequency [Hz].
    a_s : array_like, shape (n,)
        Amplitudes [m] bracketing the loss peak at f_p.
    inertia, stiffness, medium_stiffness, damping : float
        The oscillator (see :class:`TorsionOscillator`).
    drive_frequency : float
        f_p [Hz].
    torque_amplitude : float
        M0 [N m].
    duration, sample_rate : float
        Of each record [s], [Hz].
    reference_frequency : float
        f_ref [Hz].
    temperature : float
        Bath ``k_B T`` [J] (usually negligible against the jumps').
    seed : int or SeedSequence, optional
        One child stream per amplitude.
    C_units : {"mrad^-2 s", "rad^-2 s"}
    jump : float, optional
        Rms jump of the medium's equilibrium [rad] (default the model's ``theta_f``); the
        probe's angle steps by ``jump * Delta / (1 + Delta)``.
    """
    a = as_float_array("a_s", a_s).ravel()
    if a.size < 4:
        raise ValueError(f"a_s needs at least 4 amplitudes across the loss peak, got {a.size}")
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    children = seq.spawn(a.size)
    drive = Drive(torque_amplitude, drive_frequency)
    chi = np.empty(a.size, dtype=complex)
    chi_err = np.empty(a.size)
    tanp = np.empty(a.size)
    tanp_err = np.empty(a.size)
    lev = np.empty(a.size)
    lev_err = np.empty(a.size)
    tau_true = np.empty(a.size)
    n_j = np.empty(a.size, dtype=np.int64)
    osc = None
    for i, (amp, child) in enumerate(zip(a, children, strict=True)):
        osc = TorsionOscillator.in_shaken_medium(
            model, float(amp), f_s, inertia=inertia, stiffness=stiffness,
            medium_stiffness=medium_stiffness, damping=damping, jump=jump)
        rec = osc.simulate(duration, sample_rate, temperature=temperature, drive=drive,
                           seed=child)
        li = lock_in(rec, sample_rate, drive_frequency, torque_amplitude)
        chi[i], chi_err[i] = li.chi, li.chi_stderr
        tanp[i], tanp_err[i] = li.loss_factor, li.loss_factor_stderr
        nl = noise_level_at(rec, sample_rate, reference_frequency)
        lev[i], lev_err[i] = nl.value, nl.stderr
        tau_true[i] = osc.medium_tau
        n_j[i] = rec.attrs["n_fractures"]
    cal = calibrate_C(a, tanp, lev, drive_frequency=drive_frequency,
                      reference_frequency=reference_frequency, tan_phi_stderr=tanp_err,
                      level_stderr=lev_err, C_units=C_units,
                      resonance_frequency=osc.natural_frequency)
    ref_osc = osc.replace(medium_tau=cal.tau_peak, jump_time=cal.tau_peak)
    pred = predicted_C(ref_osc, reference_frequency=reference_frequency, C_units=C_units)
    return SimulatedCalibration(calibration=cal, predicted=pred, a_s=a, chi=chi,
                                chi_stderr=chi_err, tan_phi=tanp, tan_phi_stderr=tanp_err,
                                level=lev, level_stderr=lev_err, tau_true=tau_true,
                                n_jumps=n_j)
