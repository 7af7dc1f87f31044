"""The power law P(f) = K f^-alpha fitted to a spectrum by Whittle likelihood, and the level.

:func:`fit_power_law` (free slope), :func:`fixed_slope_amplitude` and :func:`fit_walk_floor`
(the 1/f^2 law of a walk plus a flat floor, whose amplitude gives tau_x) and
:func:`noise_level` (|theta(f)|^2 at one frequency) take a :class:`~granex.analysis.spectrum.
Spectrum` (or its arrays) and use its ordinate covariance for honest errors.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.fft
import scipy.optimize
import scipy.signal
import scipy.special
from numpy.typing import ArrayLike, NDArray

from granex._repr import short_repr
from granex._validation import as_float_array, check_range, check_scalar
from granex.analysis.spectrum import Spectrum

__all__ = ["PowerLawFit", "NoiseLevel", "WalkFloorFit", "fit_power_law", "noise_level",
           "fixed_slope_amplitude", "fit_walk_floor"]

@dataclass(frozen=True, eq=False)
class PowerLawFit:
    """Whittle maximum-likelihood fit of P(f) = K f^-alpha over a band.

    Attributes
    ----------
    alpha : float
        Spectral exponent (2 for a random walk).
    K : float
        Level at f = 1 Hz [rad^2/Hz * Hz^alpha].
    stderr : dict
        ``{"alpha": ..., "K": ...}``; the error of K by the delta method, K * stderr(ln K).
    covariance : ndarray, shape (2, 2)
        Covariance of (alpha, ln K).
    band : tuple of float
        (fmin, fmax) [Hz] as requested.
    n_points : int
        Ordinates used.
    dof : float
        Equivalent chi-square degrees of freedom per ordinate (2 for a raw periodogram).
    f_ref : float
        Geometric mean frequency of the ordinates used [Hz]; ln P(f_ref) and alpha are
        uncorrelated.
    log_level_ref : float
        ln P(f_ref).
    variance_inflation : float
        Ratio of the slope variance to the one that treats the ordinates as independent (> 1 for
        tapered, overlapping Welch estimates).
    covariance_ref : ndarray, shape (2, 2)
        Covariance of (ln P(f_ref), alpha), the fit's natural (nearly uncorrelated) parameters.

    Notes
    -----
    The ordinates are modelled as ``P_j ~ P(f_j) Gamma(M, 1)/M`` (chi-square with 2M degrees of
    freedom over 2M). Maximising the likelihood gives
    ``K f_ref^-alpha = mean(P_j (f_j/f_ref)^alpha)`` and a convex one-dimensional problem in
    alpha (M drops out of the estimates). The covariance is the sandwich ``A^-1 B A^-1`` with
    ``A = sum_j g_j g_j^T`` and
    ``B = sum_{j,k} g_j g_k^T c[|j-k|]``, ``g_j = (1, -ln(f_j/f_ref))`` and ``c`` the ordinate
    covariance kernel; for independent ordinates it is the inverse expected Fisher information
    ``A^-1 / M``.

    The errors assume Gaussian ordinate statistics (any Gaussian process, and a compound-Poisson
    walk with many jumps per segment). A walk of N rare jumps has, in addition, a level that
    fluctuates with the realised sum of its squared jumps, a relative variance
    ``E[J^4] / (N E[J^2]^2)`` (3/N for Gaussian jumps) common to every ordinate, which the fit
    cannot see; add it to the variance of ln K when N is small. The batch-means error of
    :func:`diffusion_coefficient` includes it.
    """

    alpha: float
    K: float
    stderr: dict[str, float]
    covariance: NDArray[np.float64] = field(repr=False)
    band: tuple[float, float] = (0.0, 0.0)
    n_points: int = 0
    dof: float = 0.0
    f_ref: float = 0.0
    log_level_ref: float = 0.0
    variance_inflation: float = 1.0
    covariance_ref: NDArray[np.float64] = field(default=None, repr=False)

    @property
    def alpha_stderr(self) -> float:
        return self.stderr["alpha"]

    @property
    def K_stderr(self) -> float:
        return self.stderr["K"]

    def __repr__(self) -> str:
        """The headline numbers only, no arrays (``.report()``: the detail)."""
        return short_repr(self, alpha=self.alpha, K=self.K, band=tuple(self.band),
                          n_points=self.n_points)

    def __call__(self, f: ArrayLike) -> NDArray[np.float64] | float:
        """The fitted law K f^-alpha [rad^2/Hz] at ``f`` [Hz]."""
        fa = np.asarray(f, dtype=np.float64)
        out = np.exp(self.log_level_ref - self.alpha * np.log(fa / self.f_ref))
        return float(out) if out.ndim == 0 else out

    def level_at(self, f: float) -> tuple[float, float]:
        """(P(f), its standard error) [rad^2/Hz] at one frequency ``f`` [Hz]."""
        f = check_scalar("at", f, positive=True)
        u = np.log(f / self.f_ref)
        grad = np.array([1.0, -u])
        var_log = float(grad @ self.covariance_ref @ grad)
        value = float(self(f))
        return value, value * np.sqrt(var_log)

    def report(self) -> str:
        """A short text summary."""
        return (
            f"P(f) = K f^-alpha over {self.band[0]:.4g}..{self.band[1]:.4g} Hz "
            f"({self.n_points} ordinates, {self.dof:.3g} dof each)\n"
            f"  alpha = {self.alpha:.5g} +/- {self.alpha_stderr:.2g}\n"
            f"  K     = {self.K:.5g} +/- {self.K_stderr:.2g} rad^2/Hz at 1 Hz"
        )


def _as_spectrum_arrays(f: Any, psd: Any, n_averaged: float, covariance: Any):
    if isinstance(f, Spectrum):
        if psd is not None:
            raise ValueError("psd must be omitted when f is a Spectrum")
        return f.f, f.psd, f.ordinate_covariance
    if psd is None:
        raise ValueError("psd is required unless f is a Spectrum")
    fa = as_float_array("f", f)
    pa = as_float_array("psd", psd)
    if fa.ndim != 1 or pa.shape != fa.shape:
        raise ValueError(f"f and psd must be 1-D of the same shape, got {fa.shape} and {pa.shape}")
    if covariance is None:
        m = check_scalar("n_averaged", n_averaged, positive=True)
        cov = np.array([1.0 / m])
    else:
        cov = as_float_array("ordinate_covariance", covariance)
        if cov.ndim != 1 or cov.size == 0 or not cov[0] > 0:
            raise ValueError("ordinate_covariance must be 1-D with a positive first entry")
    return fa, pa, cov


def _fit_band(fa: NDArray, band: tuple[float, float] | None) -> tuple[float, float]:
    """The band (fmin, fmax) [Hz] of a fit: all of ``fa``, or ``band`` checked against it."""
    if band is None:
        return float(fa[0]), float(fa[-1])
    lo, hi = check_range("band", band, "fmin", "fmax")
    tol_lo = 0.5 * (fa[1] - fa[0])
    tol_hi = 0.5 * (fa[-1] - fa[-2])
    if lo < fa[0] - tol_lo or hi > fa[-1] + tol_hi:
        raise ValueError(
            f"band {band!r} lies outside the resolved frequencies {fa[0]:.6g}..{fa[-1]:.6g} Hz"
        )
    return lo, hi


def _whittle_slope(pb: NDArray, u: NDArray) -> float:
    """The Whittle estimate of alpha from ordinates ``pb`` at ``u = ln(f/f_ref)``."""
    def score(alpha: float) -> float:
        # d/dalpha of n ln mean(P u^alpha) - alpha sum(u): increasing (convex objective)
        lw = alpha * u
        w = pb * np.exp(lw - lw.max())
        return float(np.sum(w * u) / np.sum(w))

    lo_a, hi_a = -1.0, 5.0
    while score(lo_a) > 0:
        lo_a -= 10.0
        if lo_a < -200:
            raise ValueError("fit_power_law: no maximum of the likelihood (degenerate psd)")
    while score(hi_a) < 0:
        hi_a += 10.0
        if hi_a > 200:
            raise ValueError("fit_power_law: no maximum of the likelihood (degenerate psd)")
    return float(scipy.optimize.brentq(score, lo_a, hi_a, xtol=1e-13, rtol=1e-14))


def fit_power_law(
    f: ArrayLike | Spectrum,
    psd: ArrayLike | None = None,
    band: tuple[float, float] | None = None,
    *,
    n_averaged: float = 1,
    ordinate_covariance: ArrayLike | None = None,
    mask: ArrayLike | None = None,
) -> PowerLawFit:
    """Fit P(f) = K f^-alpha to spectral ordinates by Whittle maximum likelihood.

    Least squares on log P is biased (the log of a chi-square(2) ordinate has mean
    ln P - 0.5772, Euler's gamma) and mis-weighted; the Whittle likelihood is not.

    Parameters
    ----------
    f : array_like, shape (n,), or Spectrum
        Frequencies [Hz], increasing, > 0. A :class:`Spectrum` brings its PSD and ordinate
        covariance (then ``psd`` must be omitted): the honest choice for Welch estimates.
    psd : array_like, shape (n,)
        Ordinates [rad^2/Hz], >= 0.
    band : (fmin, fmax), optional
        Frequencies used [Hz], inclusive; default all of ``f``. It must lie within the resolved
        frequencies (half a bin of slack at each end).
    n_averaged : float
        M, for arrays: each ordinate is the mean of M independent chi-square(2) periodogram
        ordinates and ordinates are independent (raw periodogram: 1; non-overlapping boxcar
        segments with end-matching: the segment count). Ignored with a Spectrum.
    ordinate_covariance : array_like, optional
        The kernel c[d] of :func:`ordinate_covariance`, for consecutive bins; overrides
        ``n_averaged``.
    mask : array_like of bool, shape (n,), optional
        Ordinates to use (False: left out, e.g. the bins of a shaking line). The covariance
        counts the separations of the ordinates kept on the original bin grid.

    Returns
    -------
    PowerLawFit

    Raises
    ------
    ValueError
        Bad shapes, NaN, non-positive frequencies, a band outside the resolved frequencies or with
        fewer than 3 ordinates, an all-zero PSD.
    """
    fa, pa, cov = _as_spectrum_arrays(f, psd, n_averaged, ordinate_covariance)
    if fa.size < 3:
        raise ValueError(f"fit_power_law needs at least 3 ordinates, got {fa.size}")
    if np.any(fa <= 0):
        raise ValueError("f must be > 0 (drop the DC ordinate)")
    if np.any(np.diff(fa) <= 0):
        raise ValueError("f must be strictly increasing")
    if np.any(pa < 0):
        raise ValueError("psd must be >= 0")
    lo, hi = _fit_band(fa, band)
    sel = (fa >= lo) & (fa <= hi)
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != fa.shape:
            raise ValueError(f"mask must have the shape of f {fa.shape}, got {m.shape}")
        sel &= m
    n = int(sel.sum())
    if n < 3:
        raise ValueError(f"band {(lo, hi)!r} holds {n} ordinates; at least 3 are needed")
    fb, pb = fa[sel], pa[sel]
    pos = np.flatnonzero(sel)
    pos -= pos[0]
    if not np.any(pb > 0):
        raise ValueError("psd is zero throughout the band")
    f_ref = float(np.exp(np.mean(np.log(fb))))
    u = np.log(fb / f_ref)  # sum(u) = 0

    alpha = _whittle_slope(pb, u)
    log_level_ref = float(scipy.special.logsumexp(alpha * u, b=pb) - np.log(n))

    g = np.column_stack([np.ones(n), -u])
    a = g.T @ g
    b = cov[0] * a
    grid = np.zeros((int(pos[-1]) + 1, 2))  # rows of left-out bins stay zero
    grid[pos] = g
    for d in range(1, min(cov.size, grid.shape[0])):
        cross = grid[:-d].T @ grid[d:]
        b += cov[d] * (cross + cross.T)
    a_inv = np.linalg.inv(a)
    cov_ref = a_inv @ b @ a_inv  # of (ln P(f_ref), alpha)
    inflation = float(cov_ref[1, 1] / (cov[0] * a_inv[1, 1]))
    # (alpha, ln K) with ln K = ln P(f_ref) + alpha ln f_ref
    jac = np.array([[0.0, 1.0], [1.0, np.log(f_ref)]])
    cov_ak = jac @ cov_ref @ jac.T
    log_k = log_level_ref + alpha * np.log(f_ref)
    k_val = float(np.exp(log_k))
    stderr = {
        "alpha": float(np.sqrt(cov_ak[0, 0])),
        "K": float(k_val * np.sqrt(cov_ak[1, 1])),
    }
    return PowerLawFit(
        alpha=alpha,
        K=k_val,
        stderr=stderr,
        covariance=cov_ak,
        band=(lo, hi),
        n_points=n,
        dof=float(2.0 / cov[0]),
        f_ref=f_ref,
        log_level_ref=log_level_ref,
        variance_inflation=inflation,
        covariance_ref=cov_ref,
    )


def fixed_slope_amplitude(
    f: Spectrum,
    band: tuple[float, float],
    *,
    alpha: float = 2.0,
    mask: ArrayLike | None = None,
) -> tuple[float, float, int]:
    """Whittle estimate of the amplitude A of P(f) = A f^-alpha with alpha held fixed.

    The maximum-likelihood A is the mean of ``P_j f_j^alpha`` over the ordinates used (any
    ordinate dof), unbiased. Its relative variance, for Gaussian ordinate statistics, is
    ``sum_{j,k} c[|i_j - i_k|] / n^2`` with c the spectrum's ordinate covariance and i the
    bin indices (left-out bins counted at their place).

    Parameters
    ----------
    f : Spectrum
    band : (fmin, fmax)
        [Hz], inclusive.
    alpha : float
        The slope held fixed (2: the 1/f^2 law of a random walk).
    mask : array_like of bool, optional
        Ordinates to use, as in :func:`fit_power_law`.

    Returns
    -------
    (ln A, var(ln A), n_points) : tuple
        A in rad^2/Hz Hz^alpha; the variance is the spectral one only (a walk of few jumps
        adds its own, see :mod:`granex.analysis.jumps`).
    """
    fa, pa, cov = f.f, f.psd, f.ordinate_covariance
    lo, hi = band
    sel = (fa >= lo) & (fa <= hi)
    if mask is not None:
        sel &= np.asarray(mask, dtype=bool)
    n = int(sel.sum())
    if n < 1:
        raise ValueError(f"band {band!r} holds no ordinate")
    pos = np.flatnonzero(sel)
    # in logs: f^alpha and P may each leave the float range for absurd sample rates
    with np.errstate(divide="ignore"):
        terms = np.log(pa[sel]) + alpha * np.log(fa[sel])
    log_a = float(scipy.special.logsumexp(terms) - np.log(n))
    v = np.zeros(int(pos[-1] - pos[0]) + 1)
    v[pos - pos[0]] = 1.0
    total = cov[0] * n
    for d in range(1, min(cov.size, v.size)):
        total += 2.0 * cov[d] * float(np.dot(v[:-d], v[d:]))
    return log_a, float(total) / n**2, n


@dataclass(frozen=True)
class WalkFloorFit:
    """Whittle fit of P(f) = K2 / f^2 + W (the walk's 1/f^2 law over a flat floor).

    Attributes
    ----------
    log_amplitude : float
        ln K2, K2 in rad^2/s (= rad^2/Hz Hz^2).
    log_amplitude_var : float
        Spectral variance of ln K2 (sandwich with the ordinate covariance; Gaussian ordinates).
    floor, floor_stderr : float
        W [rad^2/Hz] (>= 0: held at 0 where the free fit gives W < 0).
    band : (fmin, fmax)
        [Hz].
    n_points : int
    bins, weights : ndarray, shape (n_points,)
        Bin indices (into ``spectrum.f``) of the ordinates used, and the estimator's linear
        weights at the optimum, ``K2 ~ sum_j weights_j P_j`` up to a constant: what a single
        jump's contribution passes through (:func:`granex.analysis.jumps.position_variance`).
    """

    log_amplitude: float
    log_amplitude_var: float
    floor: float
    floor_stderr: float
    band: tuple[float, float]
    n_points: int
    bins: NDArray[np.int64] = field(default=None, repr=False)
    weights: NDArray[np.float64] = field(default=None, repr=False)

    def crossover(self) -> float:
        """Frequency where K2/f^2 = W [Hz] (inf without a floor)."""
        if not self.floor > 0:
            return float("inf")
        return float(np.exp(0.5 * (self.log_amplitude - np.log(self.floor))))


def fit_walk_floor(
    spectrum: Spectrum,
    band: tuple[float, float],
    *,
    mask: ArrayLike | None = None,
    floor: bool = True,
) -> WalkFloorFit:
    """Whittle fit of ``P(f) = K2 f^-2 + W`` over a band (lines masked).

    Below an oscillator's resonance a record's spectrum is the walk's ``K2/f^2`` plus what is
    flat there to leading order: thermal or plastic fluctuations, sensor noise, and the
    resonance's own ``2 K2 / f0^2`` (from ``|H|^2 = 1 + 2 (f/f0)^2 + ...``). Fitting W with K2
    removes the bias a floor gives a pure 1/f^2 fit. The Whittle estimating equations are
    solved by iteratively reweighted least squares (weights 1/mu^2, exact at the optimum);
    the covariance is the sandwich ``A^-1 B A^-1`` with ``h_j = grad mu_j / mu_j``,
    ``A = sum h h^T`` and ``B = sum_{j,k} h_j h_k^T c[|i_j - i_k|]``. With ``floor=False``,
    W = 0 and ``K2 = mean(P_j f_j^2)`` (:func:`fixed_slope_amplitude`).

    Parameters
    ----------
    spectrum : Spectrum
    band : (fmin, fmax)
        [Hz], inclusive.
    mask : array_like of bool, optional
    floor : bool
        Fit W (default) or hold it at 0.

    Returns
    -------
    WalkFloorFit
    """
    fa, pa, cov = spectrum.f, spectrum.psd, spectrum.ordinate_covariance
    lo, hi = band
    sel = (fa >= lo) & (fa <= hi)
    if mask is not None:
        sel &= np.asarray(mask, dtype=bool)
    n = int(sel.sum())
    if n < 3:
        raise ValueError(f"band {band!r} holds {n} ordinates; at least 3 are needed")
    pos = np.flatnonzero(sel)
    fb = fa[sel]
    # scaled: x = (f0/f)^2 in [0, 1], P / its mean, so absurd scales stay in range
    x = (fb[0] / fb) ** 2
    p_scale = float(np.mean(pa[sel]))
    if not (np.isfinite(p_scale) and p_scale > 0):
        raise ValueError("the spectrum is zero or not finite in the band")
    y = pa[sel] / p_scale
    k, w = float(np.mean(y / x)), 0.0
    if floor:
        for _ in range(100):
            mu = k * x + w
            wt = 1.0 / mu**2
            g = np.column_stack([x, np.ones(n)])
            a = g.T @ (g * wt[:, None])
            rhs = g.T @ (y * wt)
            k_new, w_new = np.linalg.solve(a, rhs)
            if w_new < 0 or k_new <= 0:
                k_new, w_new = float(np.mean(y / x)), 0.0
            done = abs(k_new - k) <= 1e-12 * abs(k) and abs(w_new - w) <= 1e-12 * (abs(w) + k)
            k, w = float(k_new), float(w_new)
            if done or w == 0.0:
                break
    mu = k * x + w
    if w > 0:
        g = np.column_stack([x, np.ones(n)])
        wt = 1.0 / mu**2
        lin = np.linalg.solve(g.T @ (g * wt[:, None]), (g * wt[:, None]).T)[0]
    else:
        lin = 1.0 / x
    cols = [x / mu] + ([np.ones(n) / mu] if w > 0 else [])
    h = np.column_stack(cols)
    a = h.T @ h
    b = cov[0] * a
    grid = np.zeros((int(pos[-1] - pos[0]) + 1, h.shape[1]))
    grid[pos - pos[0]] = h
    for d in range(1, min(cov.size, grid.shape[0])):
        cross = grid[:-d].T @ grid[d:]
        b += cov[d] * (cross + cross.T)
    a_inv = np.linalg.inv(a)
    c = a_inv @ b @ a_inv
    log_k2 = float(np.log(k) + np.log(p_scale) + 2.0 * np.log(fb[0]))
    w_err = float(np.sqrt(c[1, 1])) * p_scale if w > 0 else 0.0
    return WalkFloorFit(
        log_amplitude=log_k2,
        log_amplitude_var=float(c[0, 0] / k**2),
        floor=w * p_scale,
        floor_stderr=w_err,
        band=(float(lo), float(hi)),
        n_points=n,
        bins=np.flatnonzero(sel),
        weights=lin / np.sum(np.abs(lin)),
    )


@dataclass(frozen=True)
class NoiseLevel:
    """The noise level |theta(f)|^2 at one frequency, from a fitted power law.

    Attributes
    ----------
    value : float
        [rad^2/Hz].
    stderr : float
        [rad^2/Hz], by the delta method from the fit covariance.
    frequency : float
        [Hz].
    units : str
        "rad^2/Hz".
    """

    value: float
    stderr: float
    frequency: float
    units: str = "rad^2/Hz"

    def __float__(self) -> float:
        return self.value


def noise_level(
    f: ArrayLike | Spectrum | PowerLawFit,
    psd: ArrayLike | None = None,
    at: float | None = None,
    *,
    band: tuple[float, float] | None = None,
    n_averaged: float = 1,
    ordinate_covariance: ArrayLike | None = None,
) -> NoiseLevel:
    """|theta(f)|^2 [rad^2/Hz] at frequency ``at`` from the power law fitted to the spectrum.

    Parameters
    ----------
    f : array_like, Spectrum or PowerLawFit
        Frequencies [Hz] (with ``psd``), a Spectrum, or an existing fit (then ``band``,
        ``n_averaged`` and ``ordinate_covariance`` are not used).
    psd : array_like, optional
        [rad^2/Hz], with array ``f``.
    at : float, optional
        [Hz]; default the fit's reference frequency (geometric centre of the band), where the
        level is best determined.
    band, n_averaged, ordinate_covariance
        Passed to :func:`fit_power_law`.

    Returns
    -------
    NoiseLevel
    """
    if isinstance(f, PowerLawFit):
        if psd is not None:
            raise ValueError("psd must be omitted when f is a PowerLawFit")
        fit = f
    else:
        fit = fit_power_law(
            f, psd, band, n_averaged=n_averaged, ordinate_covariance=ordinate_covariance
        )
    freq = fit.f_ref if at is None else check_scalar("at", at, positive=True)
    value, err = fit.level_at(freq)
    return NoiseLevel(value=value, stderr=err, frequency=freq)
