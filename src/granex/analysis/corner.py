"""The Lorentzian corner of a bound probe: where its 1/f^2 spectrum flattens.

Two kinds of probe make a 1/f^2 record. A **free walk** (the configuration angle itself,
``theta = sum J_j``) keeps a 1/f^2 spectrum down to the lowest frequency and a structure
factor that grows as ``2 D t`` for ever. A **bound probe** (a torsion spring holding the
probe: after each jump of the medium it relaxes back in a time ``tau_r``; for the Zener
oscillator of :mod:`granex.instrument`, ``tau_r = tau (1 + Delta)``) is an
Ornstein-Uhlenbeck shot noise: ``S1(f) = K2 / (f^2 + f_c^2)``, ``f_c = 1 / (2 pi tau_r)``,
the free walk's 1/f^2 law above the corner and flat below it, and ``S(t) = offset + 2 D
tau_r (1 - e^{-t / tau_r})``, which saturates. Above the corner the level K2, hence tau_x
and ``D = pi^2 K2``, are the free walk's (the same jumps at the same rate).

Which probe the paper's records resemble: D'Anna et al. (EPL 61, 60, 2003) report a noise
spectrum ``|theta(f)|^2`` that goes as 1/f^2 at low frequency and a structure factor linear
in the lag (slope 2 D) over what they measured: a free walk over their band and lags. Their
probe hangs on a torsion spring, which binds it (the Zener oscillator above), so the
1/f^2 law must stop at ``f_c = 1 / (2 pi tau (1 + Delta))``; that their band lay above f_c
is an inference (an assumption: the paper states neither f_c nor Delta for the noise
records). What each implies for the 1/f^2 band: for a free walk, the band may reach the
record's lowest reliable bin; for a bound probe, only ``f >> f_c`` is 1/f^2 (at
``f = 3 f_c`` the Lorentzian is 10 % below it), the spectrum is flat at ``K2 / f_c^2``
below, and S(t) is linear only for ``t << tau_r`` (``1 - e^{-x} = x (1 - x/2 + ...)``: 5 %
low at ``t = tau_r / 10``). :func:`granex.analysis.summarize` compensates the Lorentzian
where it finds the corner, so the level holds in either case.

Which corner is too slow to find: :func:`detection_limit` gives, from the spectra's make
alone, the corner the test finds half the time (for a 600-s record at 250 Hz, a relaxation
time of 7.8 s, T/77; measured on conftest.make_lab_record's records, tau = 10 s, seeds
7000-7015, by tests/analysis/test_unseen_corner.py's detection-rate test: found on 16 of 16
at 3.9 s, 11 of 16 at 7.8 s, 0 of 16 at 15.7 s). A slower one is taken for a free
walk, and a free walk's fit of S(t) reads its D low, by about ``t / (2 tau_r)`` at the
lags t it uses. So :func:`granex.analysis.summarize` ends the lag window of a record with
no corner by an eighth of the limit's relaxation time
(:func:`granex.analysis.choose_lag_window`) and states what such a corner would still
cost as D's one-sided (upward) systematic
(:attr:`granex.analysis.DiffusionResult.systematic_up`).

:func:`detect_corner` fits ``K2 / (f^2 + f_c^2) + W`` by Whittle likelihood to the lowest
16 ordinates of a Welch estimate, each modelled by its exact expectation (the spectrum
seen through the segment's linear detrend and Hann taper, computed once on 512-sample
segments in units of bins): the corner is reported when the likelihood ratio against
``f_c = 0`` (the free walk) exceeds 16 (4 sigma for one parameter; the ordinates'
correlation is divided out), and it lies above a tenth of a bin.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.signal
from numpy.typing import NDArray

from granex.analysis.spectrum import Spectrum

__all__ = ["Corner", "detect_corner", "detection_limit"]

#: ordinates (from the first bin) that see the corner
_N_BINS = 16
#: segment length [samples] of the exact expectations (in bins they do not depend on it)
_KERNEL_N = 512
#: corner frequencies tried [bins]
_GRID = np.geomspace(0.1, 12.0, 97)
#: likelihood ratio that makes a corner
_DETECT = 16.0


@dataclass(frozen=True)
class Corner:
    """The Lorentzian corner of a bound probe's spectrum.

    Attributes
    ----------
    frequency : float
        f_c [Hz].
    log_stderr : float
        Standard error of ln f_c (from the profile likelihood's curvature).
    relaxation_time : float
        ``tau_r = 1 / (2 pi f_c)`` [s]: the probe's return after each jump.
    likelihood_ratio : float
        Against the free walk (f_c = 0), the ordinates' correlation divided out.
    """

    frequency: float
    log_stderr: float
    relaxation_time: float
    likelihood_ratio: float


@functools.lru_cache(maxsize=8)
def _expectations(window: str, detrend: str) -> NDArray[np.float64]:
    """E[P_k] k^2 / (K2 / df^2) for bins k = 1.._N_BINS, rows: f_c = 0 then _GRID [bins]."""
    n, pad = _KERNEL_N, 8
    h = scipy.signal.get_window(window, n)
    t = np.arange(n, dtype=np.float64)
    cols = {"linear": [np.ones(n), t - t.mean()], "constant": [np.ones(n)]}.get(detrend, [])
    q = np.linalg.qr(np.column_stack(cols))[0] if cols else np.zeros((n, 0))
    size = n * pad
    u = np.abs(np.fft.fftfreq(size, 1.0 / n))  # [bins]
    rows = np.zeros((_GRID.size + 1, _N_BINS))
    u2 = u * u
    for k in range(1, _N_BINS + 1):
        g = h * np.exp(-2j * np.pi * k * t / n)
        g = g - q @ (q.T @ g)  # the segment's detrend, then the taper
        kern = np.abs(np.fft.fft(g, size)) ** 2 / (size * float(np.sum(h * h)))
        walk = np.zeros(size)
        walk[1:] = 1.0 / u2[1:]  # the detrend removes the constant: kern[0] ~ 0
        rows[0, k - 1] = float(walk @ kern) * k * k
        for i, uc in enumerate(_GRID):
            rows[i + 1, k - 1] = float(kern @ (1.0 / (u2 + uc * uc))) * k * k
    return rows


def _whittle(p: NDArray[np.float64], shape: NDArray[np.float64], floor: float) -> float:
    """-sum(ln mu + p / mu) at the best amplitude A of mu = A shape + floor."""
    a = float(np.mean(p / shape))
    for _ in range(30):
        mu = a * shape + floor
        # Newton on the score sum(shape (p - mu) / mu^2) = 0
        score = float(np.sum(shape * (p - mu) / mu**2))
        info = float(np.sum(shape**2 / mu**2))
        step = score / info
        a = max(a + step, 1e-3 * a)
        if abs(step) <= 1e-10 * a:
            break
    mu = a * shape + floor
    return -float(np.sum(np.log(mu) + p / mu))


def _usable(spectrum: Spectrum) -> bool:
    """A Welch estimate with a named taper and a detrend the expectations know."""
    return spectrum.method == "welch" and isinstance(spectrum.window, str) and (
        spectrum.detrend in ("linear", "constant"))


def _weight(spectrum: Spectrum) -> float:
    """The likelihood's weight of an ordinate: M averaged segments, divided by the
    correlation's inflation of a sum of squares (1 + 2 sum_d rho_d^2)."""
    c = spectrum.ordinate_covariance
    rho = c[1:] / c[0]
    return float(spectrum.n_averaged / (1.0 + 2.0 * float(np.sum(rho**2))))


def detection_limit(spectrum: Spectrum) -> float:
    """The fastest corner [Hz] that :func:`detect_corner` would miss as often as it finds it,
    from the spectrum's make alone (blind: its segments, taper, bins; not its values).

    For a true Lorentzian of corner ``u`` bins, the expected likelihood ratio of the test is
    its noncentrality ``lambda(u) = 2 w min_A sum_k (r_k / A - 1 - ln(r_k / A))``, ``r_k``
    the ratio of the Lorentzian's exact ordinate expectation to the free walk's, ``w`` the
    ordinates' weight (:func:`detect_corner`): the Whittle Kullback-Leibler divergence of the
    two models. The limit is where ``lambda`` reaches the threshold (16): such a corner is
    detected about half the time, a faster one mostly, a slower one mostly not. Capped at
    the test's own range (10 bins, which :func:`granex.analysis.summarize` keeps); NaN for
    a spectrum the test does not take (not Welch, fewer than 8 bins).
    """
    if not _usable(spectrum) or min(_N_BINS, spectrum.f.size) < 8:
        return float("nan")
    n = min(_N_BINS, spectrum.f.size)
    rows = _expectations(spectrum.window, spectrum.detrend)[:, :n]
    r = rows[1:] / rows[0]
    rho = r / r.mean(axis=1, keepdims=True)
    lam = 2.0 * _weight(spectrum) * np.sum(rho - 1.0 - np.log(rho), axis=1)
    above = np.nonzero(lam >= _DETECT)[0]
    if above.size == 0 or _GRID[above[0]] >= 10.0:
        return float(10.0 * spectrum.df)
    i = int(above[0])
    if i == 0:
        return float(_GRID[0] * spectrum.df)
    # lambda grows as a power of u near the limit: interpolate ln lambda in ln u
    x0, x1 = np.log(_GRID[i - 1]), np.log(_GRID[i])
    y0, y1 = np.log(lam[i - 1]), np.log(lam[i])
    u = float(np.exp(x0 + (np.log(_DETECT) - y0) * (x1 - x0) / (y1 - y0)))
    return float(u * spectrum.df)


def detect_corner(spectrum: Spectrum, mask: NDArray[np.bool_] | None = None,
                  floor: float = 0.0) -> Corner | None:
    """The Lorentzian corner of a bound probe (module docstring), or None (a free walk, or
    a corner below a tenth of a bin: the record is too short to see it).

    Parameters
    ----------
    spectrum : Spectrum
        A Welch estimate with a named taper (other estimates give None).
    mask : ndarray of bool, optional
        Ordinates to use (lines left out).
    floor : float
        The flat floor W [rad^2/Hz] (from :func:`~granex.analysis.fit_walk_floor`), held.
    """
    if not _usable(spectrum):
        return None
    n = min(_N_BINS, spectrum.f.size)
    keep = np.ones(n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)[:n]
    if keep.sum() < 8:
        return None
    rows = _expectations(spectrum.window, spectrum.detrend)[:, :n][:, keep]
    k = np.arange(1, n + 1, dtype=np.float64)[keep]
    p = spectrum.psd[:n][keep]
    scale = float(np.mean(p * k * k))
    pn, fl = p / scale, floor / scale
    ll = np.array([_whittle(pn, row / (k * k), fl) for row in rows])
    weight = _weight(spectrum)
    lr = 2.0 * weight * (ll[1:] - ll[0])
    best = int(np.argmax(lr))
    if not lr[best] > _DETECT or best == 0:
        return None
    # curvature of the profile in ln f_c (the grid is uniform in ln f_c)
    step = float(np.log(_GRID[1] / _GRID[0]))
    lo, hi = max(best - 2, 0), min(best + 2, _GRID.size - 1)
    x = np.log(_GRID[lo : hi + 1])
    coef = np.polyfit(x - x.mean(), weight * ll[1:][lo : hi + 1], 2)
    curv = -2.0 * coef[0]
    sd = float(1.0 / np.sqrt(curv)) if curv > 0 else float(step * (hi - lo))
    fc = float(_GRID[best] * spectrum.df)
    return Corner(frequency=fc, log_stderr=sd, relaxation_time=float(1.0 / (2.0 * np.pi * fc)),
                  likelihood_ratio=float(lr[best]))
