"""Fit of a measured loss-peak curve with the Zener form (not an argmax).

Inertia-free, a spring K with a Maxwell arm (k_g, tau) has
``tan(phi) = Delta X / (1 + (1 + Delta) X^2)`` with ``X = omega tau`` and ``Delta = k_g/K``
(:func:`granex.instrument.zener_loss_factor`); it peaks at ``X_p = (1 + Delta)^(-1/2)`` with
height ``Delta / (2 sqrt(1 + Delta))``.

* A scan in the drive frequency at fixed medium (``variable="frequency"``):
  ``X = 2 pi f tau``; parameters ``tau`` [s] and ``Delta``; the peak frequency is
  ``X_p / (2 pi tau)``.
* A scan in the shaking amplitude at fixed drive frequency f_p (``variable="amplitude"``):
  tau depends on a_s; across the peak it is taken as a local power law,
  ``omega_p tau(a) = X_p (a / a_p)^(-s)``, so the peak sits at ``a = a_p`` and
  ``tau(a_p) = X_p / omega_p``: the paper's ``omega_p tau_x = 1`` with the ``(1 + Delta)``
  correction. Parameters ``a_p`` [m], ``s`` (= -d ln tau / d ln a_s at a_p, > 0) and
  ``Delta``; with ``tau_shape="quadratic"`` (the default) also a curvature ``q``:
  ``ln(omega_p tau) = ln X_p - s u - q u^2``, ``u = ln(a / a_p)`` (the extreme-event tau_x
  bends on a log-log plot over the two decades a loss peak spans; the peak stays at u = 0).

A frequency scan that reaches the probe's resonance (where the Zener form misfits: the
warning's test below) is fitted with the inertia term too, ``chi^-1 = K (1 - (omega /
omega_0)^2) + i omega gamma0 + k_g i X / (1 + i X)``, i.e. ``tan(phi) = (Delta X + g X (1 +
X^2)) / ((1 - b X^2)(1 + X^2) + Delta X^2)`` with ``b = (omega_0 tau)^-2`` and ``g = gamma0
/ (K tau)`` (exact), kept where it lowers the residuals fourfold; tau, Delta and the Zener
peak keep their meaning.

An optional constant ``offset`` absorbs the instrument's own loss (``omega gamma0 / K``, flat
over a narrow scan). Weighted least squares (scipy.optimize.least_squares, parameters in logs);
standard errors from the Jacobian, scaled by the reduced chi-square (with ``sigma`` given, only
when it exceeds 1: the points scatter more than their stated errors, or the shape is off).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.optimize
import scipy.stats
from numpy.typing import ArrayLike, NDArray

from granex._validation import as_float_array, check_choice, check_scalar
from granex.errors import FitError, LossPeakFitWarning, LossPeakRangeWarning

__all__ = ["SCAN_VARIABLES", "TAU_SHAPES", "LossPeakFit", "fit_loss_peak"]

ScanVariable = Literal["frequency", "amplitude"]
SCAN_VARIABLES: tuple[str, ...] = ("frequency", "amplitude")
TauShape = Literal["power", "quadratic"]
TAU_SHAPES: tuple[str, ...] = ("power", "quadratic")


# Residuals above this fraction of the peak height (rms) mean the Zener form does not fit.
_MAX_RMS = 0.1


def _zener(X: NDArray, delta: float) -> NDArray:
    return delta * X / (1.0 + (1.0 + delta) * X * X)


def _delta_from_height(h: float) -> float:
    return 2.0 * h * h + 2.0 * h * math.sqrt(h * h + 1.0)


@dataclass(frozen=True, eq=False)
class LossPeakFit:
    """A Zener fit of a loss-peak scan.

    Attributes
    ----------
    variable : {"frequency", "amplitude"}
    params, stderr : dict
        Fitted parameters and their standard errors: ``tau`` [s] (frequency scan) or
        ``amplitude_peak`` [m], ``slope`` and (quadratic shape) ``curvature`` (amplitude
        scan); ``delta``; ``offset`` when fitted.
    tau, tau_stderr : float
        The medium's tau [s]: the fitted one (frequency scan) or ``tau(a_p) = X_p / omega_p``
        at the peak amplitude (amplitude scan).
    delta, delta_stderr : float
        ``k_g / K``.
    peak_frequency, peak_frequency_stderr : float
        The loss-peak frequency [Hz] (frequency scan) or the drive frequency (amplitude scan,
        error 0).
    peak_amplitude, peak_amplitude_stderr : float or None
        ``a_p`` [m] (amplitude scan).
    height : float
        ``Delta / (2 sqrt(1 + Delta))`` (+ offset).
    correction : float
        ``(1 + Delta)^(-1/2)``: ``omega_p tau`` at the peak.
    chisqr, redchi : float
        Weighted sum of squared residuals and its value per degree of freedom: a chi-square
        only when ``weighted`` (errors given); unweighted, ``redchi`` is the residual
        variance.
    n_points, dof : int
    covariance : ndarray
        Of the fitted (log-) parameters, in the order of ``params``.
    drive_frequency : float or None
    weighted : bool
        Whether the points carried errors (``sigma``).
    rms : float
        Rms residual of tan(phi).
    inertia : bool
        A frequency scan that reaches the resonance, fitted with the probe's inertia
        (``params["resonance_frequency"]``, the bare spring's ``sqrt(K/I) / 2 pi``).
    """

    variable: str
    params: dict[str, float]
    stderr: dict[str, float]
    tau: float
    tau_stderr: float
    delta: float
    delta_stderr: float
    peak_frequency: float
    peak_frequency_stderr: float
    peak_amplitude: float | None
    peak_amplitude_stderr: float | None
    height: float
    correction: float
    chisqr: float
    redchi: float
    n_points: int
    dof: int
    covariance: NDArray[np.float64] = field(repr=False)
    drive_frequency: float | None = None
    weighted: bool = False
    rms: float = math.nan
    inertia: bool = False

    def __call__(self, x: ArrayLike) -> NDArray[np.float64]:
        """The fitted tan(phi) at scan positions ``x`` (Hz or m)."""
        xa = as_float_array("x", x)
        off = self.params.get("offset", 0.0)
        return _zener(self._X(xa), self.delta) + off

    def _X(self, x: NDArray) -> NDArray:
        if self.variable == "frequency":
            return 2.0 * math.pi * x * self.tau
        u = np.log(x / self.peak_amplitude)
        q = self.params.get("curvature", 0.0)
        return self.correction * np.exp(-self.params["slope"] * u - q * u * u)

    def tau_at(self, a_s: ArrayLike) -> NDArray[np.float64]:
        """tau [s] at amplitudes ``a_s`` [m] from the local power law (amplitude scans)."""
        if self.variable != "amplitude":
            raise ValueError("tau_at needs an amplitude scan")
        return self._X(as_float_array("a_s", a_s)) / (2.0 * math.pi * self.drive_frequency)


def fit_loss_peak(x: ArrayLike, tan_phi: ArrayLike, *, sigma: ArrayLike | None = None,
                  variable: ScanVariable = "frequency", drive_frequency: float | None = None,
                  offset: bool = False, tau_shape: TauShape = "quadratic") -> LossPeakFit:
    """Fit a loss-peak curve tan(phi)(x) with the Zener form (module docstring).

    Parameters
    ----------
    x : array_like, shape (n,)
        Drive frequencies [Hz] (``variable="frequency"``) or shaking amplitudes [m]
        (``"amplitude"``), > 0.
    tan_phi : array_like, shape (n,)
        Loss factor at each.
    sigma : array_like, shape (n,), optional
        Standard errors of tan_phi (> 0); then the errors are absolute.
    variable : {"frequency", "amplitude"}
    drive_frequency : float, optional
        f_p [Hz] of an amplitude scan (needed for tau).
    offset : bool
        Fit a constant background loss too.
    tau_shape : {"power", "quadratic"}
        ln tau against ln a_s across the peak (amplitude scans; module docstring).

    Returns
    -------
    LossPeakFit

    Raises
    ------
    ValueError
        Mismatched shapes, too few points, non-positive x, a curve with no loss (no positive
        tan_phi), a missing drive frequency.
    FitError
        When the optimiser fails.

    Warns
    -----
    LossPeakRangeWarning
        When the fitted peak lies outside the scanned range.
    LossPeakFitWarning
        When the form does not fit: chi-square p-value < 1e-6 (``sigma`` given), or an rms
        residual above 10 % of the peak height.
    """
    variable = check_choice("variable", variable, SCAN_VARIABLES)
    tau_shape = check_choice("tau_shape", tau_shape, TAU_SHAPES)
    quad = variable == "amplitude" and tau_shape == "quadratic"
    n_par = (2 if variable == "frequency" else 3) + int(quad) + int(offset)
    xa, y, s, absolute = _scan(x, tan_phi, sigma, n_par)
    fp = None
    if variable == "amplitude":
        if drive_frequency is None:
            raise ValueError("an amplitude scan needs drive_frequency (Hz) to give tau")
        fp = check_scalar("drive_frequency", drive_frequency, positive=True)
    lx = np.log(xa)
    model = _zener_model(lx, variable, quad, offset, inertial=False)
    best = _fit_zener(xa, lx, y, s, model, variable, quad, offset)
    inertial = False  # the frequency scan's inertia term b X^2 (where the Zener form misfits)
    if variable == "frequency" and _misfit(best, model, y, xa.size - n_par, absolute):
        model4 = _zener_model(lx, variable, quad, offset, inertial=True)
        better = _fit_inertial(xa, y, s, model4, best)
        if better is not None:
            best, model, inertial = better, model4, True
            n_par += 2
    p = best.x
    dof = xa.size - n_par
    chisqr = float(2.0 * best.cost)
    redchi = chisqr / dof if dof > 0 else math.nan
    try:
        cov = np.linalg.inv(best.jac.T @ best.jac)
    except np.linalg.LinAlgError:
        raise FitError("fit_loss_peak: singular Jacobian (the scan does not constrain the "
                       "peak; extend it across the peak)") from None
    if dof > 0 and (not absolute or redchi > 1):
        # absolute sigma: still scaled when the points scatter more than their errors
        cov = cov * redchi
    err = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    d = math.exp(p[1])
    params, stderr, peak = _peak(p, err, cov, variable, quad, offset, inertial, fp)
    tau, tau_err, f_pk, f_pk_err, a_pk, a_pk_err = peak
    rms = math.sqrt(float(np.mean((model(p) - y) ** 2)))
    height = d / (2.0 * math.sqrt(1.0 + d))
    if _misfit(best, model, y, dof, absolute):
        warnings.warn(
            f"the Zener form does not describe this scan (chi2/dof = {redchi:.3g}, rms "
            f"residual {rms:.3g} against a peak height {height:.3g}): tau and Delta are "
            "not to be trusted; restrict the scan to below the resonance, fit an offset, "
            "or check the errors", LossPeakFitWarning, stacklevel=2)
    if not xa[0] <= (f_pk if variable == "frequency" else a_pk) <= xa[-1]:
        where = f"{f_pk:.4g} Hz" if variable == "frequency" else f"{a_pk:.4g} m"
        warnings.warn(
            f"the fitted loss peak ({where}) lies outside the scanned range "
            f"[{xa[0]:.4g}, {xa[-1]:.4g}]: its position and Delta are extrapolations; extend "
            "the scan across the peak", LossPeakRangeWarning, stacklevel=2)
    return LossPeakFit(
        variable=variable, params=params, stderr=stderr, tau=tau, tau_stderr=tau_err,
        delta=d, delta_stderr=d * err[1], peak_frequency=f_pk, peak_frequency_stderr=f_pk_err,
        peak_amplitude=a_pk, peak_amplitude_stderr=a_pk_err,
        height=height + params.get("offset", 0.0), correction=1.0 / math.sqrt(1.0 + d),
        chisqr=chisqr, redchi=redchi, n_points=int(xa.size), dof=int(dof), covariance=cov,
        drive_frequency=fp, weighted=absolute, rms=rms, inertia=inertial)


def _scan(x: ArrayLike, tan_phi: ArrayLike, sigma: ArrayLike | None, n_par: int
          ) -> tuple[NDArray, NDArray, NDArray, bool]:
    """The checked scan sorted by x: ``(x, tan_phi, sigma, absolute)`` (sigma 1 when not
    given, ``absolute`` whether it was)."""
    xa = as_float_array("x", x).ravel()
    y = as_float_array("tan_phi", tan_phi).ravel()
    if xa.shape != y.shape:
        raise ValueError(f"x and tan_phi must have the same length, got {xa.size} and {y.size}")
    if (xa <= 0).any():
        raise ValueError("x must be > 0 (frequencies in Hz or amplitudes in m)")
    if not (y > 0).any():
        raise ValueError("tan_phi has no loss (no positive value): there is no loss peak to fit")
    if sigma is None:
        s = np.ones_like(y)
    else:
        s = as_float_array("sigma", sigma).ravel()
        if s.shape != y.shape:
            raise ValueError(f"sigma must have the length of tan_phi ({y.size}), got {s.size}")
        if (s <= 0).any():
            raise ValueError("sigma must be > 0")
    if xa.size < n_par + 1:
        raise ValueError(f"fit_loss_peak needs at least {n_par + 1} points for {n_par} "
                         f"parameters, got {xa.size}")
    order = np.argsort(xa)
    return xa[order], y[order], s[order], sigma is not None


def _zener_model(lx: NDArray, variable: str, quad: bool, offset: bool, inertial: bool):
    """tan(phi) at ``ln x = lx`` from the fitted (log-) parameters ``p``."""
    def model(p: NDArray) -> NDArray:
        d = math.exp(p[1])
        if variable == "frequency":
            X = np.exp(np.clip(lx + p[0], -300.0, 300.0)) * (2.0 * math.pi)
            if inertial:
                b, g = np.exp(np.clip(p[2:4], -300.0, 300.0))
                out = (d * X + g * X * (1.0 + X * X)) / (
                    (1.0 - b * X * X) * (1.0 + X * X) + d * X * X)
                return out + p[-1] if offset else out
        else:
            u = lx - p[0]
            q = p[3] if quad else 0.0
            X = np.exp(np.clip(-0.5 * math.log1p(d) - p[2] * u - q * u * u, -300.0, 300.0))
        out = _zener(X, d)
        return out + p[-1] if offset else out

    return model


def _fit_zener(xa: NDArray, lx: NDArray, y: NDArray, s: NDArray, model, variable: str,
               quad: bool, offset: bool):
    """The best of the Zener fits from starts about the highest point."""
    i_max = int(np.argmax(y))
    ld0 = math.log(_delta_from_height(max(float(y[i_max]), 1e-6)))
    starts = []
    if variable == "frequency":
        lt0 = -math.log(2.0 * math.pi * xa[i_max]) - 0.5 * math.log1p(math.exp(ld0))
        for dl in (0.0, -1.0, 1.0):
            starts.append([lt0 + dl, ld0])
    else:
        for slope in (1.0, 3.0, 10.0, 30.0):
            starts.append([lx[i_max], ld0, slope] + ([0.0] if quad else []))
    if offset:
        starts = [p + [max(float(np.min(y)), 0.0) * 0.5] for p in starts]
    best = None
    for p0 in starts:
        try:
            res = scipy.optimize.least_squares(lambda p: (model(p) - y) / s,
                                               np.asarray(p0, dtype=float),
                                               method="lm", x_scale="jac")
        except (ValueError, FloatingPointError):
            continue
        if variable == "amplitude" and not res.x[2] > 0:
            continue
        if best is None or res.cost < best.cost:
            best = res
    if best is None or not np.all(np.isfinite(best.x)):
        raise FitError("fit_loss_peak: the Zener fit did not converge from any start")
    return best


def _fit_inertial(xa: NDArray, y: NDArray, s: NDArray, model, best):
    """The fit with the probe's inertia, or None where it does not lower the cost fourfold.

    The probe's inertia: chi^-1 = K (1 - (omega/omega_0)^2) + medium, so tan(phi) = Delta X /
    ((1 - b X^2)(1 + X^2) + Delta X^2), b = 1/(omega_0 tau)^2: a scan that reaches the
    resonance is fitted with it (b from the resonance's rise). Starts: at fixed tau,
    y ((1 - b X^2)(1 + X^2) + Delta X^2) = Delta X + g X (1 + X^2) is linear in (Delta, b, g)
    (the equation error; a fit of tan(phi) itself meets the pole at the resonance); tau
    profiled on a grid, the best starts polished.
    """
    def resid(p: NDArray) -> NDArray:
        return (model(p) - y) / s

    def equation_error(lt: float) -> tuple[float, NDArray]:
        X = 2.0 * math.pi * xa * math.exp(lt)
        X2 = X * X
        A = np.column_stack([X - y * X2, y * X2 * (1.0 + X2), X * (1.0 + X2)]) / s[:, None]
        coef = np.linalg.lstsq(A, y * (1.0 + X2) / s, rcond=None)[0]
        if not np.all(np.isfinite(coef)) or coef[0] <= 0:
            return math.inf, np.zeros(0)
        pk = np.r_[lt, np.log(np.maximum(coef, 1e-12 * coef[0])), best.x[2:]]
        with np.errstate(all="ignore"):
            cost = float(np.sum(resid(pk) ** 2))
        return (cost if np.isfinite(cost) else math.inf), pk

    grid = best.x[0] + np.linspace(-1.5, 1.5, 61)
    costs = [equation_error(lt)[0] for lt in grid]
    starts4 = []
    for i in np.argsort(costs)[:3]:
        if not np.isfinite(costs[i]):
            continue
        # tau refined between the grid's neighbours (the profile is smooth there)
        lt = scipy.optimize.minimize_scalar(
            lambda v: equation_error(v)[0], bounds=(grid[i] - 0.05, grid[i] + 0.05),
            method="bounded", options={"xatol": 1e-10}).x
        starts4.append(equation_error(float(lt)))
    tries = []
    for _, p0 in starts4[:3]:
        try:
            tries.append(scipy.optimize.least_squares(resid, p0, method="lm", x_scale="jac",
                                                      ftol=1e-14, xtol=1e-14, gtol=1e-14))
        except (ValueError, FloatingPointError):
            continue
    tries = [t for t in tries if np.all(np.isfinite(t.x))]
    better = min(tries, key=lambda t: t.cost) if tries else None
    well_posed = better is not None and np.linalg.matrix_rank(better.jac) == better.x.size
    return better if well_posed and better.cost < 0.25 * best.cost else None


def _peak(p: NDArray, err: NDArray, cov: NDArray, variable: str, quad: bool, offset: bool,
          inertial: bool, fp: float | None):
    """``params, stderr`` and ``(tau, its error, f_peak, its error, a_peak, its error)``."""
    n_par = p.size
    d = math.exp(p[1])
    corr = 1.0 / math.sqrt(1.0 + d)
    dcorr_dlnd = -0.5 * d / (1.0 + d)  # d ln(corr) / d ln(delta)
    params: dict[str, float] = {}
    stderr: dict[str, float] = {}
    if variable == "frequency":
        tau = math.exp(p[0])
        # ln f_peak = ln corr - ln(2 pi) - ln tau
        g = np.zeros(n_par)
        g[0], g[1] = -1.0, dcorr_dlnd
        f_pk = corr / (2.0 * math.pi * tau)
        f_pk_err = f_pk * math.sqrt(max(float(g @ cov @ g), 0.0))
        params.update(tau=tau, delta=d)
        stderr.update(tau=tau * err[0], delta=d * err[1])
        if inertial:
            # f_0 = 1 / (2 pi tau sqrt(b)): the bare spring's resonance, sqrt(K / I) / 2 pi
            f0 = 1.0 / (2.0 * math.pi * tau * math.exp(0.5 * p[2]))
            g0 = np.zeros(n_par)
            g0[0], g0[2] = -1.0, -0.5
            params["resonance_frequency"] = f0
            stderr["resonance_frequency"] = f0 * math.sqrt(max(float(g0 @ cov @ g0), 0.0))
            # the probe's own loss omega gamma0 / K = g X
            params["damping_term"] = float(np.exp(p[3]))
            stderr["damping_term"] = float(np.exp(p[3]) * err[3])
        peak = (tau, tau * err[0], f_pk, f_pk_err, None, None)
    else:
        a_pk = math.exp(p[0])
        tau = corr / (2.0 * math.pi * fp)
        params.update(amplitude_peak=a_pk, slope=float(p[2]), delta=d)
        stderr.update(amplitude_peak=a_pk * err[0], slope=float(err[2]), delta=d * err[1])
        if quad:
            params["curvature"] = float(p[3])
            stderr["curvature"] = float(err[3])
        peak = (tau, tau * abs(dcorr_dlnd) * err[1], fp, 0.0, a_pk, a_pk * err[0])
    if offset:
        params["offset"] = float(p[-1])
        stderr["offset"] = float(err[-1])
    return params, stderr, peak


def _misfit(res, model, y: NDArray, dof: int, absolute: bool) -> bool:
    """The warning's test: chi-square p < 1e-6 (errors given) or rms above 10 % of the peak."""
    if dof <= 0:
        return False
    d = math.exp(res.x[1])
    rms = math.sqrt(float(np.mean((model(res.x) - y) ** 2)))
    chisqr = float(2.0 * res.cost)
    p_value = float(scipy.stats.chi2.sf(chisqr, dof)) if absolute else 1.0
    return p_value < 1e-6 or rms > _MAX_RMS * d / (2.0 * math.sqrt(1.0 + d))
