"""The fixed band rules of :func:`granex.analysis.summarize`: ``band="decade"`` and ``"auto"``.

The older rules, kept next to the blind one (:func:`granex.analysis.bands.choose_band`, the
default ``band="blind"``): :func:`default_band`, a fixed low-frequency decade of bins, and
:func:`auto_band`, the same decade ended where the spectrum meets its high-frequency floor.
"""

from __future__ import annotations

import numpy as np

from granex._validation import check_scalar
from granex.analysis.spectrum import Spectrum

__all__ = ["default_band", "auto_band"]

_UNTAPERED = ("boxcar", "rect", "rectangular", "ones")


def default_band(spectrum: Spectrum) -> tuple[float, float]:
    """The fixed low-frequency decade [Hz]: ``band="decade"`` of :func:`summarize`.

    :func:`auto_band` (the default of :func:`summarize`) starts from it and ends it earlier
    where the spectrum meets its high-frequency floor.

    Bins 8 to 80 of a tapered estimate (its lowest bins are biased by the taper's main lobe on
    a steep spectrum), bins 1 to 80 of an untapered one; capped at sample_rate/10 (where the
    sampled walk's spectrum starts to bend away from 1/f^2) and at the highest resolved
    frequency, keeping at least 3 ordinates.
    """
    f = spectrum.f
    k0 = 1 if spectrum.window in _UNTAPERED else 8
    k0 = min(k0, max(f.size - 3, 1))
    k1 = min(80, f.size)
    lo = float(f[k0 - 1])
    hi = float(min(f[k1 - 1], max(spectrum.sample_rate / 10.0, f[k0 + 1])))
    return lo, hi


def auto_band(spectrum: Spectrum, *, max_frequency: float | None = None,
              floor_factor: float = 30.0) -> tuple[float, float]:
    """The low-frequency band of the 1/f^2 part, its upper end read from the data [Hz].

    A torsion-oscillator spectrum is ``K/f^2`` (the fracture walk) down to a high-frequency
    floor (the plastic fluctuations, sensor noise), which it meets near ``1/tau_x``: for a
    short ``tau_x`` the upper end of :func:`default_band` lies on the knee, and the fit there
    biases the level low. Default material at 113 Hz, 1000 fractures, C from the jump at
    the band centre, ``ln(tau/tau_true)`` (mean of 4 seeds, +/- its error) with
    :func:`default_band` / with ``summarize(band="auto")``: tau_x = 7.9 s (sampled at
    11.3 Hz) +0.03 / +0.03 (+/- 0.03); 2.2 s, +0.03 / +0.03 (0.03); 0.72 s (11.3 Hz), -0.15
    (0.03) / +0.06 (0.06); 0.32 s, -0.05 / +0.04 (0.04); 0.11 s, -0.39 (0.03) / +0.04 (0.06);
    0.046 s, -0.42 (0.04) / +0.09 (0.10). tests/analysis/test_auto_band.py checks the
    0.046 s case on 8 seeds.

    The band starts where :func:`default_band` starts and ends at the first ordinate past
    that where the PSD is no longer above ``floor_factor`` times the floor, the median PSD
    between a quarter and a half of the Nyquist frequency; at most at ``max_frequency``
    (default: the upper end of :func:`default_band`), and at least 3 ordinates wide. A
    series without a floor (a pure walk) keeps the band of :func:`default_band` wherever that
    lies below about ``0.03 sample_rate``, where a sampled walk comes within 30 x its own floor.

    Parameters
    ----------
    spectrum : Spectrum
        From :func:`power_spectrum` with ``full_output=True``.
    max_frequency : float, optional
        Largest upper end [Hz], > 0.
    floor_factor : float
        How far above the floor the band must stay, > 1.

    Returns
    -------
    (fmin, fmax) : tuple of float
        [Hz].
    """
    floor_factor = check_scalar("floor_factor", floor_factor, minimum=1.0, exclusive=True)
    lo, hi = default_band(spectrum)
    if max_frequency is not None:
        hi = check_scalar("max_frequency", max_frequency, positive=True)
    f, psd = spectrum.f, spectrum.psd
    nyq = spectrum.sample_rate / 2.0
    top = (f >= nyq / 4) & (f <= nyq / 2)
    floor = float(np.median(psd[top])) if top.any() else 0.0
    if floor > 0:
        # the first ordinate past `lo` where the spectrum drops to floor_factor x the floor
        below = np.flatnonzero((psd <= floor_factor * floor) & (f > lo))
        if below.size:
            hi = min(hi, float(f[below[0]]))
    k_lo = int(np.searchsorted(f, lo))
    min_hi = float(f[min(k_lo + 2, f.size - 1)])
    return lo, max(hi, min_hi)
