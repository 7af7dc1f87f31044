"""Noise spectra of theta(t): Welch or end-matched periodograms with their ordinate statistics.

The power law fitted to a spectrum, and the level read from it, are in
:mod:`granex.analysis.powerlaw`.

Conventions
-----------
The power spectral density is **one-sided** and in rad^2/Hz, normalised so that its integral over
0 < f <= sample_rate/2 is the variance of the (detrended, tapered) series: for a boxcar window,
``sum(psd) * df`` equals the variance of the detrended series exactly (Parseval), as in
``scipy.signal.welch(..., scaling="density")``, which does the arithmetic. The DC ordinate is
dropped: only f > 0 is returned.

A random walk's ends do not match, so an untapered periodogram of it leaks the jump between the
ends into every bin and overstates the low-frequency level. Two remedies are offered:
Welch's method with a Hann taper and a linear detrend per segment (the default), and
*end-matching* (``detrend="ends"``: subtract the line joining the first and last sample of each
segment). For a Gaussian random walk, end-matching makes the untapered periodogram's ordinates
independent exponential (chi-square with 2 degrees of freedom) variables with mean
``D dt^2 / sin^2(pi f dt)`` ~ ``D / (pi^2 f^2)``: the ideal input of a Whittle fit.

Statistics of a spectral estimate
---------------------------------
Every :class:`Spectrum` carries ``ordinate_covariance``: ``c[d] = Cov(P_j, P_{j+d}) / (P_j
P_{j+d})`` for ordinates ``d`` bins apart, computed for a locally flat spectrum from the window,
the segment step and the number of segments (Percival & Walden 1993, sec. 6.17, extended to
pairs of bins). ``c[0] = 1/M_eff`` gives the equivalent degrees of freedom ``nu = 2 M_eff``; the
correlation of neighbouring bins (4/9 for a Hann taper) is what a fit that treats Welch bins as
independent chi-square(2M) variables misses: it underestimates the error of the slope by about
sqrt(2).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.fft
import scipy.optimize
import scipy.signal
import scipy.special
from numpy.typing import ArrayLike, NDArray

from granex._repr import short_repr
from granex._validation import as_float_array, check_choice, check_int
from granex.analysis._input import angle_series_rad, resolve_sample_rate

__all__ = ["Spectrum", "power_spectrum", "ordinate_covariance", "Method", "DETRENDS"]

Detrend = Literal["linear", "constant", "ends", "none"]
DETRENDS: tuple[str, ...] = ("linear", "constant", "ends", "none")
Method = Literal["welch", "periodogram"]
Gaps = Literal["raise", "skip"]
#: number of bin separations kept in an ordinate covariance kernel
_KERNEL_LAGS = 32


@dataclass(frozen=True, eq=False)
class Spectrum:
    """A one-sided power spectral density with what is needed to fit it honestly.

    Iterating gives ``(f, psd)``, so ``f, psd = power_spectrum(..., full_output=True)`` works.

    Attributes
    ----------
    f : ndarray, shape (n_freq,)
        Frequencies [Hz], f > 0, uniformly spaced by ``df``.
    psd : ndarray, shape (n_freq,)
        One-sided PSD [rad^2/Hz].
    sample_rate : float
        [Hz].
    method, window, detrend : str
        How the estimate was made.
    nperseg, noverlap, n_segments : int
        Segment length, overlap and number of segments averaged (1 for a periodogram).
    ordinate_covariance : ndarray, shape (n_lags,)
        Relative covariance of ordinates d = 0, 1, ... bins apart (see the module docstring).
    units : str
        "rad^2/Hz".
    n_skipped : int
        Segments left out of the average because they contain NaN (``gaps="skip"``);
        ``n_segments`` counts the segments averaged.
    """

    f: NDArray[np.float64]
    psd: NDArray[np.float64]
    sample_rate: float
    method: str
    window: Any
    detrend: str
    nperseg: int
    noverlap: int
    n_segments: int
    ordinate_covariance: NDArray[np.float64] = field(repr=False)
    units: str = "rad^2/Hz"
    n_skipped: int = 0

    def __iter__(self) -> Iterator[NDArray[np.float64]]:
        return iter((self.f, self.psd))

    def __repr__(self) -> str:
        """The headline numbers only, no arrays (``.report()``: the detail)."""
        return short_repr(self, method=self.method, n_frequencies=int(self.f.size),
                          df=self.df, nperseg=self.nperseg, n_segments=self.n_segments,
                          n_skipped=self.n_skipped)

    @property
    def df(self) -> float:
        """Frequency resolution [Hz]."""
        return self.sample_rate / self.nperseg

    @property
    def n_averaged(self) -> float:
        """Equivalent number of independent chi-square(2) averages per ordinate, 1/c[0]."""
        return float(1.0 / self.ordinate_covariance[0])

    @property
    def dof(self) -> float:
        """Equivalent degrees of freedom per ordinate, 2 / c[0]."""
        return 2.0 * self.n_averaged


def _detrend_ends(seg: NDArray[np.float64]) -> NDArray[np.float64]:
    """Subtract, along the last axis, the straight line joining the first and last sample."""
    n = seg.shape[-1]
    first = seg[..., :1]
    slope = (seg[..., -1:] - first) / max(n - 1, 1)
    return seg - first - slope * np.arange(n, dtype=np.float64)


def _scipy_detrend(detrend: str):
    if detrend == "ends":
        return _detrend_ends
    if detrend == "none":
        return False
    return detrend


def ordinate_covariance(
    window: Any,
    nperseg: int,
    noverlap: int = 0,
    n_segments: int = 1,
    n_lags: int = _KERNEL_LAGS,
    *,
    segment_valid: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Relative covariance of a segment-averaged spectral estimate's ordinates, by bin separation.

    For a Gaussian series with a locally flat spectrum, the averaged estimate ``P_j`` over
    ``n_segments`` segments (step ``nperseg - noverlap``, taper ``h``) has

    ``Cov(P_j, P_{j+d}) / P^2 = (1/K^2) sum_{s,s'} |sum_t h_t h_{t+D} e^{-2 pi i d t / nperseg}|^2
    / (sum_t h_t^2)^2``, with ``D = (s' - s) * step`` and K = n_segments.

    ``c[0]`` is 1/M_eff: ``2/c[0]`` is the equivalent degrees of freedom of Percival & Walden
    (1993, eq. 292b); for a Hann taper with 50% overlap, M_eff ~ 0.95 K and c[1]/c[0] ~ 0.44.

    Parameters
    ----------
    window : str, tuple or array_like
        A ``scipy.signal.get_window`` spec, or the taper itself, shape (nperseg,).
    nperseg, noverlap, n_segments : int
    n_lags : int
        Number of separations d = 0 .. n_lags - 1 returned.
    segment_valid : array_like of bool, shape (n_segments,), optional
        Which of the ``n_segments`` segments entered the average (segments with NaN are
        skipped by :func:`power_spectrum` with ``gaps="skip"``): then K is the number of valid
        segments and only pairs of valid segments count.

    Returns
    -------
    ndarray, shape (min(n_lags, nperseg // 2 + 1),)
    """
    nperseg = int(nperseg)
    if isinstance(window, str | tuple):
        h = scipy.signal.get_window(window, nperseg)
    else:
        h = as_float_array("window", window)
        if h.shape != (nperseg,):
            raise ValueError(f"window must have shape ({nperseg},), got {h.shape}")
    step = nperseg - int(noverlap)
    if step <= 0:
        raise ValueError(f"noverlap must be < nperseg, got {noverlap} >= {nperseg}")
    k = int(n_segments)
    if k < 1:
        raise ValueError(f"n_segments must be >= 1, got {k}")
    if segment_valid is None:
        valid = np.ones(k, dtype=bool)
    else:
        valid = np.asarray(segment_valid, dtype=bool)
        if valid.shape != (k,):
            raise ValueError(f"segment_valid must have shape ({k},), got {valid.shape}")
    k_valid = int(valid.sum())
    if k_valid < 1:
        raise ValueError("no valid segment")
    n_lags = min(int(n_lags), nperseg // 2 + 1)
    norm = float(np.sum(h * h)) ** 2
    total = np.zeros(n_lags)
    m = 0
    while m < k and m * step < nperseg:
        shift = m * step
        prod = h[: nperseg - shift] * h[shift:]
        spec = np.abs(scipy.fft.fft(prod, n=nperseg)[:n_lags]) ** 2
        pairs = k_valid if m == 0 else 2 * int(np.count_nonzero(valid[:-m] & valid[m:]))
        total += spec * pairs
        m += 1
    return total / (k_valid * k_valid * norm)


def _welch_skipping_nan(
    x: NDArray[np.float64], fs: float, window: Any, seg: int, overlap: int, detrend: str
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Welch's average over the segments without NaN: (f, psd, which segments were used).

    The same arithmetic as ``scipy.signal.welch(..., scaling="density", average="mean")`` on
    the segments kept (checked in the tests against scipy on a series without NaN).
    """
    n = x.size
    step = seg - overlap
    starts = np.arange(0, n - seg + 1, step)
    bad = np.concatenate(([0], np.cumsum(np.isnan(x))))
    valid = (bad[starts + seg] - bad[starts]) == 0
    if not valid.any():
        raise ValueError(
            f"every Welch segment of {seg} samples contains NaN: lower nperseg (the longest "
            "stretch without NaN must hold at least one segment)"
        )
    h = (
        scipy.signal.get_window(window, seg)
        if isinstance(window, str | tuple)
        else np.asarray(window, dtype=np.float64)
    )
    scale = 1.0 / (fs * float(np.sum(h * h)))
    acc = np.zeros(seg // 2 + 1)
    use = starts[valid]
    idx = np.arange(seg)
    for i in range(0, use.size, 64):  # bounded memory: 64 segments at a time
        block = x[use[i : i + 64, None] + idx]
        if detrend == "ends":
            block = _detrend_ends(block)
        elif detrend in ("linear", "constant"):
            block = scipy.signal.detrend(block, axis=-1, type=detrend)
        spec = scipy.fft.rfft(block * h, axis=-1)
        acc += np.sum(spec.real**2 + spec.imag**2, axis=0)
    psd = acc * (scale / use.size)
    psd[1 : -1 if seg % 2 == 0 else None] *= 2.0
    f = np.arange(seg // 2 + 1) * (fs / seg)
    return f, psd, valid


def _segments(n: int, nperseg: int | None, noverlap: int | None) -> tuple[int, int]:
    """Welch's segment length and overlap for n samples: the given ones checked, else the
    largest power of two <= n/8 (at least 16) overlapping by half."""
    if nperseg is None:
        seg = int(min(n, max(16, 2 ** int(np.floor(np.log2(n / 8))))))
    else:
        seg = check_int("nperseg", nperseg, 4)
        if seg > n:
            raise ValueError(f"nperseg must be <= the series length {n}, got {seg}")
    overlap = seg // 2 if noverlap is None else check_int("noverlap", noverlap, 0)
    if overlap >= seg:
        raise ValueError(f"noverlap must be < nperseg = {seg}, got {overlap}")
    return seg, overlap


def power_spectrum(
    theta: ArrayLike,
    sample_rate: float | None = None,
    method: Method = "welch",
    *,
    nperseg: int | None = None,
    noverlap: int | None = None,
    window: Any = None,
    detrend: Detrend | None = None,
    units: str | None = None,
    gaps: Gaps = "raise",
    full_output: bool = False,
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | Spectrum:
    """One-sided power spectral density of theta(t), in rad^2/Hz, for f > 0.

    Parameters
    ----------
    theta : array_like or xarray.DataArray, shape (N,)
        Uniformly sampled angle, in ``units``. A DataArray's ``units`` attr ("rad"/"mrad") is used
        when ``units`` is None, and its time coordinate [s] gives the sample rate when
        ``sample_rate`` is None.
    sample_rate : float, optional
        [Hz], > 0.
    method : {"welch", "periodogram"}
        Averaged over segments (Welch) or one raw periodogram of the whole series.
    nperseg : int, optional
        Segment length for "welch": default the largest power of two <= N/8 (at least 16 and at
        most N), i.e. about 15 segments with 50% overlap. Ignored by "periodogram".
    noverlap : int, optional
        Default nperseg // 2 for "welch".
    window : str, tuple or array_like, optional
        Taper (``scipy.signal.get_window`` spec). Default "hann" for "welch" and "boxcar" for
        "periodogram".
    detrend : {"linear", "constant", "ends", "none"}, optional
        Per segment. Default "linear" for "welch" and "ends" (end-matching) for "periodogram".
    units : {"rad", "mrad", "urad", "nrad", "deg"}, optional
        Unit of ``theta``; the PSD is always returned in rad^2/Hz.
    gaps : {"raise", "skip"}
        NaN samples (dropouts) raise a ValueError ("raise"), or ("skip", Welch only) every
        segment that contains one is left out of the average; the ordinate statistics count
        the segments kept. Values are never interpolated.
    full_output : bool
        Return a :class:`Spectrum` (which also unpacks as ``f, psd``) instead of the tuple.

    Returns
    -------
    f : ndarray, shape (n_freq,)
        Frequencies [Hz], from df = sample_rate/nperseg up to the Nyquist frequency.
    psd : ndarray, shape (n_freq,)
        [rad^2/Hz]; ``sum(psd) * df`` is the variance (see the module docstring).

    Raises
    ------
    ValueError
        NaN/inf samples, fewer than 8 samples, a constant series, a non-positive sample rate,
        a bad shape, or segments that do not fit.
    """
    check_choice("method", method, ("welch", "periodogram"))
    check_choice("gaps", gaps, ("raise", "skip"))
    fs = resolve_sample_rate(theta, sample_rate)
    x = angle_series_rad(theta, units, min_length=8, allow_nan=gaps == "skip")
    n = x.size
    has_nan = gaps == "skip" and bool(np.isnan(x).any())
    if has_nan and method == "periodogram":
        raise ValueError(
            "theta contains NaN: a single periodogram cannot skip them; use method='welch' "
            "(segments with NaN are skipped)"
        )
    if detrend is None:
        detrend = "linear" if method == "welch" else "ends"
    check_choice("detrend", detrend, DETRENDS)
    if window is None:
        window = "hann" if method == "welch" else "boxcar"
    if method == "periodogram":
        seg, overlap = n, 0
        f, psd = scipy.signal.periodogram(
            x, fs=fs, window=window, detrend=_scipy_detrend(detrend), scaling="density"
        )
        n_segments = 1
    else:
        seg, overlap = _segments(n, nperseg, noverlap)
    segment_valid = None
    if has_nan:
        f, psd, segment_valid = _welch_skipping_nan(x, fs, window, seg, overlap, detrend)
        n_segments = segment_valid.size
    elif method == "welch":
        f, psd = scipy.signal.welch(
            x,
            fs=fs,
            window=window,
            nperseg=seg,
            noverlap=overlap,
            detrend=_scipy_detrend(detrend),
            scaling="density",
            average="mean",
        )
        n_segments = 1 + (n - seg) // (seg - overlap)
    f = np.ascontiguousarray(f[1:])
    psd = np.ascontiguousarray(psd[1:])
    if not full_output:
        return f, psd
    win = window if isinstance(window, str | tuple) else np.asarray(window, dtype=np.float64)
    cov = ordinate_covariance(win, seg, overlap, n_segments, segment_valid=segment_valid)
    n_skipped = 0 if segment_valid is None else int(np.count_nonzero(~segment_valid))
    return Spectrum(
        f=f,
        psd=psd,
        sample_rate=fs,
        method=method,
        window=window if isinstance(window, str | tuple) else "custom",
        detrend=detrend,
        nperseg=seg,
        noverlap=overlap,
        n_segments=n_segments - n_skipped,
        ordinate_covariance=cov,
        n_skipped=n_skipped,
    )
