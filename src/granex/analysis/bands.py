"""Blind choice of the windows of an analysis: lines, the resonance, the 1/f^2 band, the lag window.

A torsion-oscillator record's spectrum is, from low to high frequency: the lowest bins of the
estimate (biased by the taper's main lobe on a steep spectrum), the 1/f^2 part of the
configurational walk, a floor (thermal or plastic fluctuations, sensor noise), the
oscillator's resonance and, anywhere, narrow shaking lines at f_s and its harmonics. Every
choice here is made from the data (and from metadata a measurement has, such as f_s), never
from a simulation's truth:

- :func:`detect_lines`: narrow lines, ordinates far above the running median (a false-alarm
  rate set by the ordinates' chi-square law) and at most a few bins wide, plus the harmonics
  of a known shaking frequency (aliased into the resolved band); their bins are masked.
- :func:`detect_resonance`: the most prominent broad peak of the line-free spectrum smoothed in
  log-frequency, with its half-power width and the ring-down time ``1 / (pi FWHM)``.
- :func:`choose_band`: from the lowest reliable bin up to where the flat floor (fitted with
  the walk, ``K2/f^2 + W``) reaches 3x the walk, never above a quarter of the resonance nor
  above sample_rate/20 (where a sampled walk bends away from 1/f^2 by 1 %); the slope check's
  band stops where the floor reaches 5 % of the walk.
- :func:`choose_lag_window`: the structure-factor window past the ring-down (10 ring-down
  times), two periods of the slowest line and 10 samples, ten times as long, and as long as
  8 to 16 blocks of 4 times the largest lag allow (the batch-means error).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.ndimage
import scipy.signal
import scipy.stats
from numpy.typing import NDArray

from granex.analysis.powerlaw import fit_walk_floor
from granex.analysis.spectrum import Spectrum

__all__ = [
    "LineSet",
    "Resonance",
    "BandChoice",
    "LagWindow",
    "UNSEEN_SHARE",
    "detect_lines",
    "detect_resonance",
    "choose_band",
    "choose_lag_window",
    "lowest_reliable_bin",
]

#: a record with no corner found: its lag window ends by this fraction of the fastest
#: corner's relaxation time the corner test misses (:func:`choose_lag_window`)
UNSEEN_SHARE = 8.0
_UNTAPERED = ("boxcar", "rect", "rectangular", "ones")
#: half-width of the running median of the line detector [bins]
_MEDIAN_HALF_WIDTH = 16
#: a line is at most this many bins wide (a Hann main lobe is 4)
_MAX_LINE_WIDTH = 9
#: bins masked on each side of a line's peak
_LINE_GUARD = 3
#: most lines kept (the strongest)
_MAX_LINES = 24


@dataclass(frozen=True, eq=False)
class LineSet:
    """Narrow spectral lines found in (or declared for) a spectrum.

    Attributes
    ----------
    frequencies : tuple of float
        Line frequencies [Hz] (peak interpolated between bins), below the Nyquist frequency.
    detected : tuple of bool
        True for a line found in the data, False for a harmonic of ``shaking_frequency``
        declared by metadata and not seen.
    shaking_frequency : float or None
        [Hz], the metadata used.
    mask : ndarray of bool, shape (n_freq,)
        False on the bins of the lines (left out of every fit).
    """

    frequencies: tuple[float, ...]
    detected: tuple[bool, ...]
    shaking_frequency: float | None
    mask: NDArray[np.bool_] = field(repr=False)


@dataclass(frozen=True)
class Resonance:
    """The oscillator's resonance seen in the spectrum.

    Attributes
    ----------
    frequency : float
        Peak [Hz].
    width : float
        Half-power full width [Hz].
    ring_down : float
        Amplitude decay time 1 / (pi width) [s].
    prominence : float
        Peak height over its surroundings (ratio of the smoothed PSD).
    """

    frequency: float
    width: float
    ring_down: float
    prominence: float


@dataclass(frozen=True)
class BandChoice:
    """The 1/f^2 band and why it ends where it does.

    Attributes
    ----------
    band : (fmin, fmax)
        Band of the level's fit ``K2/f^2 + W`` [Hz].
    slope_band : (fmin, fmax)
        Band of the free slope fit (the alpha check) [Hz]: where the floor is under 5 % of
        the walk's spectrum.
    limit : str
        What set ``fmax``: "floor" (the floor reaches 3x the walk), "resonance" (a quarter of
        it), "sampling" (sample_rate/20), "resolution" (the spectrum's last bin) or "minimum"
        (the narrowest band allowed, 12 ordinates and a factor 2, already passes the cap).
    cap : float
        The upper bound allowed by the resonance and the sampling [Hz].
    crossover : float
        Where the fitted floor equals the walk's K2/f^2 [Hz] (inf without a floor).
    """

    band: tuple[float, float]
    slope_band: tuple[float, float]
    limit: str
    cap: float
    crossover: float


@dataclass(frozen=True)
class LagWindow:
    """Lag window of the structure-factor fit and what set it.

    Attributes
    ----------
    lag_range : (t_min, t_max)
        [s].
    n_blocks : int
        Blocks of the batch-means error.
    reason : str
        What set t_min ("ring-down", "line period", "10 samples").
    """

    lag_range: tuple[float, float]
    n_blocks: int
    reason: str


def lowest_reliable_bin(spectrum: Spectrum) -> int:
    """Index (into ``spectrum.f``) of the lowest ordinate used: bin 8 of a tapered estimate
    (its lowest bins are biased by the taper's main lobe on a steep spectrum), bin 1 of an
    untapered one."""
    k0 = 1 if spectrum.window in _UNTAPERED else 8
    return min(k0, max(spectrum.f.size - 3, 1)) - 1


def detect_lines(
    spectrum: Spectrum,
    shaking_frequency: float | None = None,
    *,
    false_alarm: float = 1e-3,
) -> LineSet:
    """Narrow lines of a spectrum, and the harmonics of a known shaking frequency.

    An ordinate is a line candidate where it exceeds its running median (over +/- 16 bins) by
    more than the chi-square quantile that one ordinate of the spectrum exceeds by chance with
    probability ``false_alarm`` (the estimate's equivalent dof), is a local maximum, and the
    peak, measured 20 dB below its top (and above twice the median), is at most 9 bins wide
    (a Hann line is about 3; all on the compensated
    spectrum f^2 P, flat on the 1/f^2 part, so that a steep slope makes no line; bins below
    16 and below the lowest reliable bin are not searched): a broad peak (the
    resonance) is not a line. The peak frequency is refined by a parabola through the log-PSD
    of the three bins around it. Harmonics ``m f_s`` of ``shaking_frequency`` below the
    Nyquist frequency (not within 4 bins of it; at most 64) are added where no detected line
    lies within 3 bins; aliased harmonics of a record sampled below them are not declared
    (where present, they are found as lines). Each line masks +/- 3 bins and its leakage
    skirt (the ordinates above twice the median, up to +/- 64 bins).

    Parameters
    ----------
    spectrum : Spectrum
    shaking_frequency : float, optional
        f_s [Hz], from metadata.
    false_alarm : float
        Probability of a chance line in the whole spectrum, 0 < p < 1.

    Returns
    -------
    LineSet
    """
    f, p = spectrum.f, spectrum.psd
    n = f.size
    df = spectrum.df
    fs = spectrum.sample_rate
    mask = np.ones(n, dtype=bool)
    found: list[tuple[float, float]] = []  # (frequency, strength)
    if n >= 4 * _MEDIAN_HALF_WIDTH:
        # on the compensated spectrum f^2 P, flat on the 1/f^2 part: a steep slope is no line
        g = p * (f / f[-1]) ** 2
        med = scipy.ndimage.median_filter(g, size=2 * _MEDIAN_HALF_WIDTH + 1, mode="nearest")
        med = np.where(med > 0, med, np.inf)
        ratio = g / med
        m_eff = spectrum.n_averaged
        # ratio of an ordinate to the median of its neighbours ~ Gamma(M)/median(Gamma(M))
        q = scipy.stats.gamma.isf(false_alarm / n, m_eff) / scipy.stats.gamma.median(m_eff)
        cand = np.flatnonzero(
            (ratio > q)
            & (ratio >= np.roll(ratio, 1))
            & (ratio >= np.roll(ratio, -1))
        )
        cand = cand[(cand >= max(lowest_reliable_bin(spectrum), _MEDIAN_HALF_WIDTH))
                    & (cand < n - 1)]
        runs: list[tuple[int, int]] = []
        for j in cand:
            # width at -20 dB from the peak (a Hann line: about 3 bins), at least 2x median
            level = max(2.0, ratio[j] / 100.0)
            lo = j
            while lo > 0 and ratio[lo - 1] > level and j - lo <= _MAX_LINE_WIDTH:
                lo -= 1
            hi = j
            while hi < n - 1 and ratio[hi + 1] > level and hi - j <= _MAX_LINE_WIDTH:
                hi += 1
            if hi - lo + 1 > _MAX_LINE_WIDTH:
                continue
            # the leakage skirt (above twice the median), masked too, at most +/- 64 bins
            lo2 = j
            while lo2 > 0 and ratio[lo2 - 1] > 2.0 and j - lo2 < 64:
                lo2 -= 1
            hi2 = j
            while hi2 < n - 1 and ratio[hi2 + 1] > 2.0 and hi2 - j < 64:
                hi2 += 1
            y0, y1, y2 = np.log(p[j - 1 : j + 2] + 1e-300 * p[j])
            den = y0 - 2 * y1 + y2
            shift = 0.5 * (y0 - y2) / den if den < 0 else 0.0
            found.append((float(f[j] + np.clip(shift, -0.5, 0.5) * df), float(ratio[j])))
            runs.append((lo2, hi2))
        for lo2, hi2 in runs:
            mask[lo2 : hi2 + 1] = False
        found.sort(key=lambda t: -t[1])
        found = found[:_MAX_LINES]
    freqs = [fl for fl, _ in found]
    detected = [True] * len(freqs)
    if shaking_frequency is not None and shaking_frequency > 0:
        m = 1
        while m * shaking_frequency < fs / 2 - 4 * df and m <= 64:
            fa = m * shaking_frequency
            if fa > 4 * df and all(abs(fa - g) > 3 * df for g in freqs):
                freqs.append(fa)
                detected.append(False)
            m += 1
    for fl in freqs:
        j = int(round(fl / df)) - 1
        lo, hi = max(j - _LINE_GUARD, 0), min(j + _LINE_GUARD, n - 1)
        mask[lo : hi + 1] = False
    order = np.argsort(freqs)
    return LineSet(
        frequencies=tuple(float(freqs[i]) for i in order),
        detected=tuple(bool(detected[i]) for i in order),
        shaking_frequency=None if shaking_frequency is None else float(shaking_frequency),
        mask=mask,
    )


def detect_resonance(
    spectrum: Spectrum, mask: NDArray[np.bool_] | None = None, *, min_prominence: float = 3.0
) -> Resonance | None:
    """The oscillator's resonance: the most prominent broad peak of the smoothed spectrum.

    The PSD (line bins masked) is averaged in 24 log-spaced groups per decade above the lowest
    reliable bin; the highest peak of log10 of that curve whose prominence exceeds
    ``log10(min_prominence)`` is the resonance (None when there is none: a monotone spectrum,
    e.g. stroboscopic sampling). Its half-power points are found on the PSD smoothed over 5
    bins, walking out from the peak; where one side never drops to half (the 1/f^2 part rises
    below), the width is twice the other half-width.
    """
    f, p = spectrum.f, spectrum.psd
    keep = np.ones(f.size, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    k0 = lowest_reliable_bin(spectrum)
    if f.size - k0 < 16:
        return None
    edges = np.geomspace(f[k0], f[-1] * (1 + 1e-12), int(24 * np.log10(f[-1] / f[k0])) + 2)
    idx = np.searchsorted(edges, f, side="right") - 1
    ok = keep & (idx >= 0) & (idx < edges.size - 1) & (np.arange(f.size) >= k0)
    sums = np.bincount(idx[ok], weights=p[ok], minlength=edges.size - 1)
    counts = np.bincount(idx[ok], minlength=edges.size - 1)
    good = counts > 0
    if good.sum() < 8:
        return None
    gf = np.sqrt(edges[:-1] * edges[1:])[good]
    gp = sums[good] / counts[good]
    if not np.all(gp > 0):
        return None
    lg = np.log10(gp)
    peaks, props = scipy.signal.find_peaks(lg, prominence=np.log10(min_prominence))
    if peaks.size == 0:
        return None
    best = int(np.argmax(props["prominences"]))
    f_peak_group = gf[peaks[best]]
    # refine on the fine spectrum, smoothed over a tenth of the width (two passes: 5 bins, then
    # a tenth of the first width), a half-power crossing held over 3 bins so noise does not
    # end it early
    lo_f, hi_f = f_peak_group / 10 ** (1.5 / 24), f_peak_group * 10 ** (1.5 / 24)
    win = np.flatnonzero((f >= lo_f) & (f <= hi_f))
    width = float("nan")
    j = int(np.argmin(abs(f - f_peak_group)))
    n_smooth = 5
    for _ in range(2):
        ker = np.ones(n_smooth)
        smooth = np.convolve(np.where(keep, p, 0.0), ker, "same") / np.maximum(
            np.convolve(keep.astype(float), ker, "same"), 1.0
        )
        if win.size:
            j = int(win[np.argmax(smooth[win])])
        half = smooth[j] / 2.0
        below = smooth <= half
        held = below & np.roll(below, -1) & np.roll(below, -2)
        right = np.flatnonzero(held[j:])
        held_l = below & np.roll(below, 1) & np.roll(below, 2)
        left = np.flatnonzero(held_l[k0 : j + 1][::-1])
        right_w = f[j + right[0]] - f[j] if right.size else np.nan
        left_w = f[j] - f[j - left[0]] if left.size else np.nan
        if np.isnan(right_w) and np.isnan(left_w):
            return None
        width = (
            right_w + left_w
            if np.isfinite(right_w) and np.isfinite(left_w)
            else 2.0 * float(np.nanmin([right_w, left_w]))
        )
        n_smooth = max(5, 2 * int(0.05 * width / spectrum.df) + 1)
    width = max(float(width), spectrum.df)
    return Resonance(
        frequency=float(f[j]),
        width=width,
        ring_down=float(1.0 / (np.pi * width)),
        prominence=float(10 ** props["prominences"][best]),
    )


def choose_band(
    spectrum: Spectrum,
    mask: NDArray[np.bool_] | None = None,
    resonance: Resonance | None = None,
) -> BandChoice:
    """The low-frequency band of the walk's 1/f^2 law, read from the data.

    The band starts at :func:`lowest_reliable_bin`. A first Whittle fit of ``K2/f^2 + W``
    (:func:`granex.analysis.fit_walk_floor`, lines masked) up to the cap
    ``min(resonance / 4, sample_rate / 20)`` locates the crossover f_c where the floor W
    equals the walk's K2/f^2. The level's band ends at ``min(cap, sqrt(3) f_c)`` (where the
    floor is 3x the walk: beyond, ordinates tell about W, not K2); the slope check's band at
    ``f_c / sqrt(20)`` (floor under 5 %), each at least the narrowest band (12 ordinates and
    a factor 2). Below a quarter of the resonance, ``|H|^2 = (1 - r^2)^-2 ~ 1 + 2 r^2`` is the
    walk plus a flat term (in W) to within 3 r^4 < 1.2 %; at sample_rate/20 a sampled walk's
    spectrum is within 1 % of 1/f^2.
    """
    f = spectrum.f
    keep = np.ones(f.size, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    k0 = lowest_reliable_bin(spectrum)
    lo = float(f[k0])
    cap = spectrum.sample_rate / 20.0
    limit_cap = "sampling"
    if resonance is not None and resonance.frequency / 4.0 < cap:
        cap, limit_cap = resonance.frequency / 4.0, "resonance"
    if cap >= f[-1]:
        cap, limit_cap = float(f[-1]), "resolution"
    usable = np.flatnonzero(keep & (np.arange(f.size) >= k0))
    if usable.size < 3:
        raise ValueError("fewer than 3 usable ordinates above the lowest reliable bin")
    hi_min = max(2.0 * lo, float(f[usable[min(11, usable.size - 1)]]))
    if hi_min >= cap:
        hi = max(min(hi_min, cap), float(f[usable[2]]))
        return BandChoice(band=(lo, hi), slope_band=(lo, hi), limit="minimum",
                          cap=float(cap), crossover=float("nan"))
    first = fit_walk_floor(spectrum, (lo, cap), mask=keep)
    fc = first.crossover()
    hi, limit = cap, limit_cap
    if np.sqrt(3.0) * fc < cap:
        hi, limit = max(hi_min, float(np.sqrt(3.0) * fc)), "floor"
    slope_hi = min(hi, max(hi_min, float(fc / np.sqrt(20.0))))
    return BandChoice(band=(lo, float(hi)), slope_band=(lo, float(slope_hi)), limit=limit,
                      cap=float(cap), crossover=float(fc))


def choose_lag_window(
    n_samples: int,
    sample_rate: float,
    resonance: Resonance | None = None,
    line_frequencies: tuple[float, ...] = (),
    relaxation: float | None = None,
    unseen: float | None = None,
) -> LagWindow:
    """The structure-factor lag window: past the ring-down and the lines, where S is linear.

    ``t_min`` is the largest of 10 samples, 10 ring-down times of the resonance and two
    periods of the slowest line; ``t_max = 10 t_min``, or less where 16 blocks of 4 x t_max
    (then 8) do not fit in the record, and at least ``3 t_min``. A record too short even for
    that gets the window that fits (8 blocks of 4 x the largest lag, at least 2 lags); the
    curvature check of the fit then speaks.

    A bound probe (``relaxation`` tau_r, :mod:`granex.analysis.corner`) saturates past
    tau_r: the window ends by ``max(tau_r, 3 t_min)``, and starts no later than
    ``max(tau_r / 4, 3 ring-down times, 10 samples)`` (past 3 ring-down times the ringing
    adds under 2 % to S(t)).

    A record with no corner found (``unseen``: the relaxation time [s] of the fastest corner
    the test misses, :func:`granex.analysis.corner.detection_limit`) may still be a bound
    probe that slow: its window is that of a bound probe of relaxation time
    ``unseen / UNSEEN_SHARE`` (8), so the free walk's fit reads such a probe's D only a
    little low (over tau_r/32 .. tau_r/8 the least-squares slope of
    ``1 - e^{-t/tau_r}`` is 0.92 of the free walk's; the ring-down can hold the start later,
    and :func:`granex.analysis.summarize` states what is left as D's one-sided systematic).
    A long record (``unseen / 8`` beyond the window above) keeps the window above.
    """
    n = int(n_samples)
    fs = float(sample_rate)
    t_lo, reason = 10.0 / fs, "10 samples"
    if resonance is not None and 10.0 * resonance.ring_down > t_lo:
        t_lo, reason = 10.0 * resonance.ring_down, "ring-down"
    if line_frequencies:
        t_line = 2.0 / min(line_frequencies)
        if t_line > t_lo:
            t_lo, reason = t_line, "line period"
    k_cap = None
    bound = "bound probe: before its relaxation time"
    if relaxation is None and unseen is not None and unseen / UNSEEN_SHARE < 10.0 * t_lo:
        relaxation = unseen / UNSEEN_SHARE
        bound = "no corner seen: before one the corner test misses"
    if relaxation is not None:
        ring = 3.0 * resonance.ring_down if resonance is not None else 0.0
        early = max(relaxation / 4.0, ring, 10.0 / fs)
        if early < t_lo:
            t_lo, reason = early, reason + f" ({bound})"
        k_cap = max(int(np.floor(relaxation * fs)), 3 * int(np.ceil(t_lo * fs - 1e-9)))
    k_lo = int(np.ceil(t_lo * fs - 1e-9))
    k_hi = 10 * k_lo if k_cap is None else min(10 * k_lo, k_cap)
    nb = 16
    if n // nb < 4 * k_hi:
        k_hi = n // (nb * 4)
        if k_hi < 3 * k_lo:
            nb = 8
            k_hi = min(10 * k_lo if k_cap is None else min(10 * k_lo, k_cap), n // (nb * 4))
    if k_hi < 3 * k_lo:
        k_hi = max(n // 32, 2)
        k_lo = max(1, min(k_lo, k_hi // 3))
        reason += " (shortened: record too short)"
    if k_hi <= k_lo:
        raise ValueError(f"theta has {n} samples: too short for a structure-factor lag window")
    return LagWindow(lag_range=(k_lo / fs, k_hi / fs), n_blocks=nb, reason=reason)
