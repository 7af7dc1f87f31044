"""The fluctuation-dissipation effective temperature from noise and susceptibility.

For a linear system in equilibrium at temperature T, the one-sided PSD of theta (its integral
over f >= 0 is the variance) is ``S1(f) = 4 T |Im chi(omega)| / omega`` (FDT, classical limit).
Out of equilibrium, this defines a frequency-dependent effective temperature

    k_B T_eff(f) = omega S1(f) / (4 |Im chi(omega)|) = pi f S1(f) / (2 |Im chi(omega)|),

in J when S1 is in rad^2/Hz and chi in rad/(N m) (Bellon & Ciliberto's programme; D'Anna et
al., Nature 424, 909 (2003) for a torsion oscillator in a vibro-fluidised bed). T_eff flat in f
means the noise is FDT-like over that band; a granular medium whose noise comes from
configurational jumps has ``T_eff = k_g J^2 / 2`` on its 1/f^2 band
(:attr:`granex.instrument.TorsionOscillator.jump_temperature`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.ndimage
import scipy.stats
from numpy.typing import ArrayLike, NDArray

from granex._validation import as_float_array, check_int, check_scalar
from granex.analysis import detect_lines, detect_resonance, power_spectrum
from granex.errors import NonFlatTemperatureWarning, SpectralLineWarning

__all__ = ["EffectiveTemperature", "effective_temperature", "susceptibility_function"]

_K_B = 1.380649e-23  # J/K (exact, SI 2019)
# A band whose ln T_eff slope is beyond this many errors and this size is not flat.
_FLAT_SIGMAS = 4.0
_FLAT_SLOPE = 0.05


@dataclass(frozen=True, eq=False)
class EffectiveTemperature:
    """``k_B T_eff(f)`` over a band, and its band average.

    Attributes
    ----------
    frequency : ndarray, shape (n,)
        Spectrum frequencies in the band [Hz].
    T_eff : ndarray, shape (n,)
        ``pi f S1 / (2 |Im chi|)`` [J] at each.
    T_eff_stderr : ndarray, shape (n,)
        Standard error of each (the spectral estimate's, chi taken as exact) [J].
    value : float
        Mean of T_eff over the band [J].
    stderr : float
        Its standard error, with the correlation of neighbouring spectral bins [J]: the
        spectral estimate's only. A noise made of N rare jumps has a relative error of about
        ``sqrt(3/N)`` more (Gaussian jumps), the same in every bin.
    band : tuple of float
        (f_lo, f_hi) [Hz].
    psd : ndarray, shape (n,)
        The one-sided PSD [rad^2/Hz].
    chi : ndarray of complex, shape (n,)
        The susceptibility used [rad/(N m)].
    slope, slope_stderr : float
        ``d ln T_eff / d ln f`` over the band (least squares) and its error (0 for an
        FDT-like noise).
    units : str
        "J" (k_B T_eff).
    excluded : tuple of str
        What the default band left out (the detected resonance and lines).
    """

    frequency: NDArray[np.float64]
    T_eff: NDArray[np.float64]
    T_eff_stderr: NDArray[np.float64]
    value: float
    stderr: float
    band: tuple[float, float]
    psd: NDArray[np.float64]
    chi: NDArray[np.complex128]
    slope: float = 0.0
    slope_stderr: float = math.inf
    units: str = "J"
    excluded: tuple[str, ...] = ()

    @property
    def kelvin(self) -> float:
        """The band mean as a temperature [K] (``value / k_B``)."""
        return self.value / _K_B


def susceptibility_function(susceptibility: Any) -> tuple[Callable[[NDArray], NDArray],
                                                           tuple[float, float]]:
    """``(chi(f), (f_min, f_max))`` from a callable or from ``(f, chi)`` arrays.

    A table is interpolated linearly in ``ln f``: ``Re chi`` linearly, ``Im chi`` through
    ``ln |Im chi|`` (its sign kept), never extrapolated.
    """
    if callable(susceptibility):
        return (lambda f: np.asarray(susceptibility(f), dtype=complex)), (0.0, math.inf)
    try:
        f_tab, chi_tab = susceptibility
    except (TypeError, ValueError):
        raise ValueError("susceptibility must be a callable chi(f) or a pair of arrays "
                         "(f [Hz], chi [rad/(N m)])") from None
    f_tab = as_float_array("susceptibility frequencies", f_tab)
    chi_tab = np.asarray(chi_tab, dtype=complex)
    if f_tab.ndim != 1 or chi_tab.shape != f_tab.shape or f_tab.size < 2:
        raise ValueError(f"susceptibility table: f and chi must be 1-D of the same length >= 2, "
                         f"got shapes {f_tab.shape} and {chi_tab.shape}")
    if not np.all(np.isfinite(chi_tab)):
        raise ValueError("susceptibility table: chi has NaN or infinite values")
    if (f_tab <= 0).any():
        raise ValueError("susceptibility table: frequencies must be > 0 Hz")
    order = np.argsort(f_tab)
    f_tab, chi_tab = f_tab[order], chi_tab[order]
    if np.any(np.diff(f_tab) == 0):
        raise ValueError("susceptibility table: repeated frequencies")
    im = chi_tab.imag
    if np.all(im == 0):
        raise ValueError("susceptibility table has no loss (Im chi = 0 everywhere): no "
                         "effective temperature can be defined")
    if (im > 0).any() and (im < 0).any():
        raise ValueError("susceptibility table: Im chi changes sign (a passive system has "
                         "Im chi <= 0 for the e^{i omega t} convention)")
    if (im == 0).any():
        raise ValueError("susceptibility table: Im chi = 0 at some frequencies (no loss there)")
    sign = float(np.sign(im[0]))
    lf = np.log(f_tab)
    lim = np.log(np.abs(im))

    def chi(f: NDArray) -> NDArray:
        lx = np.log(f)
        return np.interp(lx, lf, chi_tab.real) + 1j * sign * np.exp(np.interp(lx, lf, lim))

    return chi, (float(f_tab[0]), float(f_tab[-1]))


def _band_bins(sp, band: tuple[float, float] | None, table_range: tuple[float, float],
               exclude: Any, exclude_bins: int) -> tuple[NDArray, float, float, list[str]]:
    """The spectral bins of T_eff's band (the mask, its ends [Hz]) and what was left out."""
    f = sp.f
    t_lo, t_hi = table_range
    if band is None:
        lo, hi = 4.0 * sp.df, sp.sample_rate / 4.0
    else:
        try:
            lo, hi = band
        except (TypeError, ValueError):
            raise ValueError(f"band must be (f_lo, f_hi) in Hz, got {band!r}") from None
        lo = check_scalar("band[0]", lo, positive=True)
        hi = check_scalar("band[1]", hi, positive=True)
        if hi <= lo:
            raise ValueError(f"band must have f_lo < f_hi, got {band!r}")
    if max(lo, t_lo) >= min(hi, t_hi):
        raise ValueError(f"no spectral bin in the band [{lo:.4g}, {hi:.4g}] Hz: it lies "
                         f"outside the susceptibility's range [{t_lo:.4g}, {t_hi:.4g}] Hz")
    lo, hi = max(lo, t_lo), min(hi, t_hi)
    sel = (f >= lo) & (f <= hi)
    left_out: list[str] = []
    if band is None:
        lines = detect_lines(sp)
        if lines.frequencies:
            sel &= lines.mask
            left_out.append("lines at " + ", ".join(f"{v:.4g}" for v in lines.frequencies)
                            + " Hz")
        res = detect_resonance(sp, lines.mask)
        if res is not None:
            half = max(3.0 * res.width, 8.0 * sp.df)
            sel &= np.abs(f - res.frequency) > half
            left_out.append(f"the resonance at {res.frequency:.4g} Hz (+- {half:.3g} Hz)")
    if exclude is not None:
        width = check_int("exclude_bins", exclude_bins, 1) * sp.df
        for f_line in np.atleast_1d(as_float_array("exclude", exclude)).ravel():
            sel &= np.abs(f - f_line) > width
    if sel.sum() < 1:
        raise ValueError(f"no spectral bin in the band [{lo:.4g}, {hi:.4g}] Hz (resolution "
                         f"{sp.df:.4g} Hz; the susceptibility covers [{t_lo:.4g}, {t_hi:.4g}] Hz)")
    return sel, lo, hi, left_out


def effective_temperature(theta: ArrayLike, sample_rate: float | None, susceptibility: Any,
                          *, band: tuple[float, float] | None = None,
                          nperseg: int | None = None, exclude: Any = None,
                          exclude_bins: int = 8) -> EffectiveTemperature:
    """``k_B T_eff(f) = pi f S1(f) / (2 |Im chi|)`` from a record and a susceptibility.

    Parameters
    ----------
    theta : array_like or xarray.DataArray, shape (N,)
        Angle [rad] (a DataArray's units and time coordinate are used, as in
        :func:`granex.analysis.power_spectrum`).
    sample_rate : float or None
        [Hz].
    susceptibility : callable or (f, chi)
        ``chi(f)`` [rad/(N m)] for f [Hz] (e.g. ``osc.susceptibility``), or a measured table
        (1-D arrays, interpolated in ln f, not extrapolated).
    band : (f_lo, f_hi), optional
        [Hz]. Default: from 4 spectral bins up to a quarter of the sample rate (clear of the
        detrending's low bins and of aliasing), within the table's range, without the
        resonance and the lines the spectrum shows (:func:`granex.analysis.detect_resonance`
        and :func:`~granex.analysis.detect_lines`, as the blind analysis finds them): a
        resonance narrower than a few bins is smeared by the taper (its T_eff biased up),
        so its bins within 3 half-power widths (at least 8 bins) of the peak are left out.
        ``T_eff.excluded`` lists what was left out. A band given is used as given (with
        ``exclude``).
    nperseg : int, optional
        Welch segment length (default that of :func:`granex.analysis.power_spectrum`).
    exclude : float or sequence of float, optional
        Frequencies [Hz] of lines to leave out (a drive, the shaking line and its
        harmonics): the ``exclude_bins`` bins on either side of each are dropped.
    exclude_bins : int
        Half-width of each excluded window, in spectral bins (>= 1; a Hann leakage of a
        strong line reaches several bins).

    Returns
    -------
    EffectiveTemperature

    Raises
    ------
    ValueError
        A table without loss, a band with no spectral bin, bad inputs.

    Warns
    -----
    NonFlatTemperatureWarning
        When ``d ln T_eff / d ln f`` is more than 4 errors and 0.05 away from 0.
    SpectralLineWarning
        When bins stand out of the local median of T_eff by more than the spectral estimate's
        chi-square allows (p = 1e-3 over the band): lines to leave out with ``exclude``.
    """
    chi_fn, (t_lo, t_hi) = susceptibility_function(susceptibility)
    sp = power_spectrum(theta, sample_rate, nperseg=nperseg, full_output=True)
    sel, lo, hi, left_out = _band_bins(sp, band, (t_lo, t_hi), exclude, exclude_bins)
    fb, pb = sp.f[sel], sp.psd[sel]
    chi = np.asarray(chi_fn(fb), dtype=complex)
    im = np.abs(chi.imag)
    if not np.all(np.isfinite(chi)):
        raise ValueError("susceptibility returned NaN or infinite values in the band")
    if (im == 0).any():
        raise ValueError(f"the susceptibility has no loss (Im chi = 0) at "
                         f"{int((im == 0).sum())} frequencies of the band: T_eff is undefined")
    teff = math.pi * fb * pb / (2.0 * im)
    c = sp.ordinate_covariance
    rel = math.sqrt(float(c[0]))
    n = teff.size
    var = sum((2.0 if d else 1.0) * float(c[d]) * float(teff[: n - d] @ teff[d:])
              for d in range(min(c.size, n))) / n**2
    if n >= 9:
        dof = 2.0 / float(c[0])
        local = scipy.ndimage.median_filter(teff, size=min(33, n - (n + 1) % 2), mode="nearest")
        # the median of a chi-square(dof)/dof variable, to compare with its upper tail
        med = scipy.stats.chi2.median(dof) / dof
        limit = scipy.stats.chi2.isf(1e-3 / n, dof) / dof / med
        lines = fb[teff > limit * local]
        if lines.size:
            shown = ", ".join(f"{x:.4g}" for x in lines[:5])
            warnings.warn(
                f"{lines.size} spectral bin(s) of the band stand out of the noise (at {shown} "
                "Hz): a line (a drive, the shaking line) is not FDT noise, and a resonance "
                "narrower than the resolution biases T_eff there; leave them out with "
                "exclude=[...] or narrow the band", SpectralLineWarning, stacklevel=2)
    slope, slope_err = math.nan, math.inf
    if n >= 3:
        x = np.log(fb)
        w = (x - x.mean()) / float(np.sum((x - x.mean()) ** 2))
        slope = float(w @ np.log(teff))
        # Cov(ln T_i, ln T_j) ~ c[|i - j|]
        slope_var = sum((2.0 if d else 1.0) * float(c[d]) * float(w[: n - d] @ w[d:])
                        for d in range(min(c.size, n)))
        slope_err = math.sqrt(max(slope_var, 0.0))
        if abs(slope) > max(_FLAT_SIGMAS * slope_err, _FLAT_SLOPE):
            warnings.warn(
                f"T_eff(f) is not flat over [{lo:.4g}, {hi:.4g}] Hz: d ln T_eff / d ln f = "
                f"{slope:.3g} +- {slope_err:.2g}, so the band mean is not a temperature; "
                "report T_eff(f), or narrow the band to where it is flat",
                NonFlatTemperatureWarning, stacklevel=2)
    return EffectiveTemperature(frequency=fb, T_eff=teff, T_eff_stderr=teff * rel,
                                value=float(np.mean(teff)), stderr=math.sqrt(var),
                                band=(float(lo), float(hi)), psd=pb, chi=chi, slope=slope,
                                slope_stderr=slope_err, excluded=tuple(left_out))
