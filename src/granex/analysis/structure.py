"""Structure factor S(k) = <(theta(t+k) - theta(t))^2> and the diffusion coefficient (S = 2 D t)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.fft
from numpy.typing import ArrayLike, NDArray

from granex._repr import short_repr
from granex._validation import check_choice, check_int, check_range, check_scalar
from granex.analysis._input import angle_series_rad, as_series, resolve_sample_rate

__all__ = ["structure_factor", "diffusion_coefficient", "DiffusionResult", "saturation_factor"]

Gaps = Literal["raise", "pairs"]
#: default lag window of diffusion_coefficient [samples]
_DEFAULT_LAGS = (10, 100)


def check_max_lag(max_lag: Any, n: int) -> int:
    if max_lag is None:
        return n - 1
    k = check_int("max_lag", max_lag, 0)
    if k > n - 1:
        raise ValueError(f"max_lag must be <= N - 1 = {n - 1}, got {k}")
    return k


def _power_in_place(spec: NDArray[np.complex128]) -> None:
    """Overwrite ``spec`` by |spec|^2 (imaginary part zeroed) with one real temporary."""
    re, im = spec.real, spec.imag
    tmp = np.square(im)
    np.square(re, out=re)
    re += tmp
    del tmp
    im[...] = 0.0


def _structure_factor_dense(
    x: NDArray[np.float64], max_lag: int, workers: int | None
) -> NDArray[np.float64]:
    n = x.size
    size = scipy.fft.next_fast_len(n + max_lag, real=True)
    buf = np.zeros(size)
    centred = buf[:n]
    # centring first: the FFT's rounding scales with sum(x^2), the offset would cost digits
    np.subtract(x, x.mean(), out=centred)
    total = float(np.dot(centred, centred))
    # out[k] accumulates, in place, (N - k) S(k) = 2 total - head_k - tail_k - 2 acf_k
    out = np.zeros(max_lag + 1)
    if max_lag == 0:
        return out
    body = out[1:]
    np.square(centred[:max_lag], out=body)
    np.cumsum(body, out=body)  # head_k = sum_{t<k} x_t^2
    tail = np.square(centred[n - max_lag :][::-1])
    np.cumsum(tail, out=tail)  # tail_k = sum_{t>=N-k} x_t^2
    body += tail
    del tail
    body -= 2.0 * total
    spec = scipy.fft.rfft(buf, overwrite_x=True, workers=workers)
    del buf, centred
    _power_in_place(spec)
    acf = scipy.fft.irfft(spec, n=size, overwrite_x=True, workers=workers)
    del spec
    lagged = acf[1 : max_lag + 1]
    lagged *= 2.0
    body += lagged
    del lagged, acf
    np.negative(body, out=body)
    np.maximum(body, 0.0, out=body)  # rounding below zero
    body /= np.arange(n - 1, n - max_lag - 1, -1, dtype=np.float64)
    return out


def _structure_factor_pairs(
    x: NDArray[np.float64], max_lag: int, workers: int | None
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    n = x.size
    valid = np.isfinite(x)
    if valid.sum() < 2:
        raise ValueError("theta has fewer than 2 valid (non-NaN) samples")
    c = np.where(valid, x - x[valid].mean(), 0.0)
    m = valid.astype(np.float64)
    size = scipy.fft.next_fast_len(n + max_lag, real=True)

    def rfft(a: NDArray[np.float64]) -> NDArray[np.complex128]:
        return scipy.fft.rfft(a, n=size, workers=workers)

    def irfft(a: NDArray[np.complex128]) -> NDArray[np.float64]:
        return scipy.fft.irfft(a, n=size, workers=workers)[: max_lag + 1]

    fm = rfft(m)
    fc = rfft(c)
    fq = rfft(c * c)
    counts = np.rint(irfft(np.abs(fm) ** 2)).astype(np.int64)
    squares = irfft(2.0 * (np.conj(fm) * fq).real)  # sum m_t c_{t+k}^2 + c_t^2 m_{t+k}
    cross = irfft(np.abs(fc) ** 2)
    empty = np.flatnonzero(counts <= 0)
    if empty.size:
        raise ValueError(
            f"no valid pair of samples at lag {int(empty[0])}: lower max_lag "
            f"(gaps leave {int(valid.sum())} valid samples)"
        )
    out = np.maximum(squares - 2.0 * cross, 0.0) / counts
    out[0] = 0.0
    return out, counts


def structure_factor(
    theta: ArrayLike,
    max_lag: int | None = None,
    *,
    gaps: Gaps = "raise",
    return_counts: bool = False,
    workers: int | None = None,
) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.int64]]:
    """S(k) = mean over t of (theta[t+k] - theta[t])^2, for lags k = 0 .. max_lag (in samples).

    FFT-based, O(N log N) in float64: with x the centred series, ``(N - k) S(k) = sum_{t<N-k}
    x_t^2 + sum_{t>=k} x_t^2 - 2 sum_t x_t x_{t+k}``, the last sum from one zero-padded real FFT
    pair of length ``next_fast_len(N + max_lag)``. Centring makes the rounding error relative
    to the series' variance, not to its offset. Rounding below zero is clipped to 0. Peak
    memory is about 5 x 8 N bytes besides the input (the padded series and its transform).

    Parameters
    ----------
    theta : array_like or xarray.DataArray, shape (N,)
        The series, in any unit; S is in that unit squared.
    max_lag : int, optional
        Largest lag [samples], 0 <= max_lag <= N - 1; default N - 1.
    gaps : {"raise", "pairs"}
        NaN samples raise a ValueError ("raise"), or are gaps ("pairs"): S(k) averages over the
        pairs whose two samples are both valid (counted exactly by an FFT of the mask). Values
        are never interpolated.
    return_counts : bool
        Also return the number of pairs averaged at each lag.
    workers : int, optional
        Passed to ``scipy.fft``.

    Returns
    -------
    S : ndarray, shape (max_lag + 1,)
        S[0] = 0.
    counts : ndarray of int64, shape (max_lag + 1,)
        Only with ``return_counts``.

    Raises
    ------
    ValueError
        NaN (with ``gaps="raise"``) or inf samples, fewer than 2 samples, a bad shape or
        max_lag, or a lag with no valid pair.
    """
    check_choice("gaps", gaps, ("raise", "pairs"))
    x = as_series(theta, allow_nan=gaps == "pairs", min_length=2)
    n = x.size
    k_max = check_max_lag(max_lag, n)
    if gaps == "pairs" and np.isnan(x).any():
        out, counts = _structure_factor_pairs(x, k_max, workers)
    else:
        out = _structure_factor_dense(x, k_max, workers)
        counts = n - np.arange(k_max + 1, dtype=np.int64)
    return (out, counts) if return_counts else out


@dataclass(frozen=True, eq=False)
class DiffusionResult:
    """D from the linear part of the structure factor, S(t) = offset + 2 D t.

    Attributes
    ----------
    D : float
        [rad^2/s].
    stderr : float
        Standard error of D [rad^2/s], by batch means (see :func:`diffusion_coefficient`).
    offset : float
        Intercept [rad^2]: the noise floor (twice the variance of white sensor/plastic noise).
    offset_stderr : float
        [rad^2].
    covariance : ndarray, shape (2, 2)
        Covariance of (D, offset).
    lags : ndarray, shape (n_lags,)
        Lags used [s].
    msd : ndarray, shape (n_lags,)
        S at those lags [rad^2].
    lag_range : tuple of float
        (first, last) lag used [s].
    n_blocks : int
        Blocks of the batch-means error.
    units : str
        "rad^2/s".
    line_frequencies : tuple of float
        Frequencies [Hz] of the periodic terms ``b_l (1 - cos 2 pi f_l t)`` fitted alongside.
    line_powers : tuple of float
        Their ``b_l`` [rad^2]: a sinusoid of amplitude A adds ``A^2 (1 - cos 2 pi f t)``.
    curvature_z : float
        z-score of a term ``c t^2`` added to the fit (batch-means error): ``|z| > 3`` says
        S(t) is not linear over the window (NaN when it cannot be computed).
    systematic_up : float
        One-sided systematic error of D [rad^2/s], upward only (0 where none is stated): how
        much higher the true D would be were the record a bound probe whose corner the
        corner test cannot see (:func:`granex.analysis.summarize` states it for a record
        with no corner found: the fastest corner the test misses,
        :func:`granex.analysis.corner.detection_limit`, saturates S(t) in the window, so the
        free walk's fit reads D low by :func:`saturation_factor`; a free walk's D has no
        such bias, so it is a bound, not a scatter). D's interval is ``D - stderr`` ..
        ``D + stderr_up``.
    systematic_relaxation : float
        The relaxation time [s] of that corner (+inf where none is stated: no corner
        assumed, the free walk's S(t)).
    """

    D: float
    stderr: float
    offset: float
    offset_stderr: float
    covariance: NDArray[np.float64] = field(repr=False)
    lags: NDArray[np.float64] = field(repr=False)
    msd: NDArray[np.float64] = field(repr=False)
    lag_range: tuple[float, float] = (0.0, 0.0)
    n_blocks: int = 0
    units: str = "rad^2/s"
    line_frequencies: tuple[float, ...] = ()
    line_powers: tuple[float, ...] = ()
    curvature_z: float = float("nan")
    systematic_up: float = 0.0
    systematic_relaxation: float = float("inf")

    @property
    def stderr_up(self) -> float:
        """The upward error [rad^2/s]: ``stderr`` and ``systematic_up`` in quadrature."""
        return float(np.hypot(self.stderr, self.systematic_up))

    def __repr__(self) -> str:
        """The headline numbers only, no arrays (``.report()``: the detail)."""
        return short_repr(self, D=self.D, stderr=self.stderr, offset=self.offset,
                          lag_range=tuple(self.lag_range), n_blocks=self.n_blocks)

    def report(self) -> str:
        """A short text summary."""
        return (
            f"S(t) = offset + 2 D t over lags {self.lag_range[0]:.4g}..{self.lag_range[1]:.4g} s\n"
            f"  D      = {self.D:.5g} +/- {self.stderr:.2g} rad^2/s"
            + (f" +{self.systematic_up:.2g} one-sided systematic (upward: a bound probe's "
               f"corner too slow to detect, relaxation time >= "
               f"{self.systematic_relaxation:.3g} s, would read D low by up to this)"
               if self.systematic_up > 0 else "") + "\n"
            f"  offset = {self.offset:.5g} +/- {self.offset_stderr:.2g} rad^2 "
            f"({self.n_blocks} blocks)"
        )


def _msd_lags(x: NDArray[np.float64], lags: NDArray[np.int64]) -> NDArray[np.float64]:
    """S at the given lags (consecutive) along the last axis of a 1-D or 2-D array.

    Rows with NaN average over their valid pairs (no pair at a lag gives NaN there)."""
    if np.isnan(x).any():
        rows = np.atleast_2d(x)
        out = np.full((rows.shape[0], lags.size), np.nan)
        for i, r in enumerate(rows):
            if np.count_nonzero(np.isfinite(r)) < 2:
                continue
            try:
                s = _structure_factor_pairs(r, int(lags[-1]), None)[0]
            except ValueError:  # a lag without a valid pair in this row
                continue
            out[i] = s[lags]
        return out.reshape(x.shape[:-1] + (lags.size,))
    if lags.size > 16:
        # FFT route, O(N log N) whatever the number of lags
        rows = np.atleast_2d(x)
        out = np.stack([_structure_factor_dense(r, int(lags[-1]), None)[lags] for r in rows])
        return out.reshape(x.shape[:-1] + (lags.size,))
    out = np.empty(x.shape[:-1] + (lags.size,))
    for i, k in enumerate(lags):
        d = x[..., k:] - x[..., :-k]
        out[..., i] = np.einsum("...i,...i->...", d, d) / d.shape[-1]
    return out


def _design(t: NDArray[np.float64], relaxation: float | None,
            lines: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """The columns (D, offset, b_l ...) of the S(t) fit at lags ``t`` [s]: ``2 t`` (a free
    walk) or ``2 tau_r (1 - e^{-t/tau_r})`` (a bound probe), 1, and ``1 - cos 2 pi f_l t``."""
    walk = 2.0 * t if relaxation is None else 2.0 * relaxation * -np.expm1(-t / relaxation)
    return [walk, np.ones_like(t)] + [1.0 - np.cos(2.0 * np.pi * fl * t) for fl in lines]


def saturation_factor(result: DiffusionResult, relaxation: float) -> float:
    """D fitted as a free walk over ``result``'s lags, over the true D, were the record a
    bound probe of relaxation time ``relaxation`` [s] (its S(t) = offset + 2 D tau_r
    (1 - e^{-t/tau_r}), :mod:`granex.analysis.corner`): the expectation of the fit
    (:func:`diffusion_coefficient`'s least squares, its line terms included), < 1, toward
    1 for ``relaxation`` >> the window's lags."""
    t = np.asarray(result.lags, dtype=np.float64)
    lines = np.asarray(result.line_frequencies, dtype=np.float64)
    tau_r = check_scalar("relaxation", relaxation, positive=True)
    pinv = np.linalg.pinv(np.column_stack(_design(t, None, lines)))
    return float(pinv[0] @ _design(t, tau_r, lines)[0])


def _lag_window(lag_range: tuple[float, float] | None, fs: float, n: int) -> tuple[int, int]:
    """The lags (k_lo, k_hi) [samples] of ``lag_range`` [s], or the default window for n samples."""
    if lag_range is None:
        k_hi = int(min(_DEFAULT_LAGS[1], max(2, n // 160)))
        return int(min(_DEFAULT_LAGS[0], max(1, k_hi // 10))), k_hi
    t_lo, t_hi = check_range("lag_range", lag_range, "t_min", "t_max", " [s]")
    k_lo = int(np.ceil(t_lo * fs - 1e-9))
    k_hi = int(np.floor(t_hi * fs + 1e-9))
    if k_lo < 1 or k_hi - k_lo < 1:
        raise ValueError(
            f"lag_range {lag_range!r} s holds lags {k_lo}..{k_hi} samples at "
            f"{fs:g} Hz; at least 2 lags >= 1 sample are needed"
        )
    return k_lo, k_hi


def _block_count(n: int, n_blocks: int | None, blk: float, k_hi: int) -> int:
    """The blocks of the error estimate: ``n_blocks`` checked, or as many as fit (<= 32)."""
    need = int(np.ceil(blk * k_hi))
    if n_blocks is None:
        nb = min(32, n // need)
    else:
        nb = check_int("n_blocks", n_blocks, 8)
    if nb < 8 or n // nb < need:
        raise ValueError(
            f"theta has {n} samples: lags up to {k_hi} need at least {8 * need} "
            f"(8 blocks of {blk:g} x the largest lag) for the error estimate"
        )
    return nb


def diffusion_coefficient(
    theta: ArrayLike,
    sample_rate: float | None = None,
    lag_range: tuple[float, float] | None = None,
    *,
    units: str | None = None,
    n_blocks: int | None = None,
    line_frequencies: ArrayLike = (),
    gaps: Gaps = "raise",
    block_lags: float = 20.0,
    structure: ArrayLike | None = None,
    relaxation: float | None = None,
) -> DiffusionResult:
    """Diffusion coefficient D [rad^2/s] from S(t) = offset + 2 D t fitted over a lag window.

    The fit is ordinary least squares of S(k) (:func:`structure_factor`) on t = k/sample_rate
    over the lags of ``lag_range``. The S(k) of neighbouring lags are strongly correlated, so
    the least-squares error would be wrong; the standard error is by batch means instead: the
    series is cut into ``n_blocks`` contiguous blocks, D is estimated on each, and
    ``stderr = std(D_b) / sqrt(n_blocks)``. That is valid when the increments decorrelate
    within a block (random walk, white or short-memory noise, Poissonian jumps).

    Parameters
    ----------
    theta : array_like or xarray.DataArray, shape (N,)
        Angle in ``units`` (DataArray: its ``units`` attr and time coordinate are used when the
        arguments are None).
    sample_rate : float, optional
        [Hz], > 0.
    lag_range : (t_min, t_max), optional
        Lags used [s], inclusive, rounded to whole samples; at least 2 lags >= 1 sample.
        Default: lags 10 .. 100 samples (fewer for N < 16000: up to N // 160, from a tenth of
        that). The window starts after short-lived structure of the noise floor (white sensor
        noise; an Ornstein-Uhlenbeck plateau that saturates within a few samples, as in
        :func:`granex.simulate.vibration` with ``ou_cycles=1`` at one sample per cycle), which
        would bias the slope of a fit from lag 1. For a pure random walk with white noise, the
        short window (1 .. 10 samples) is about 3x more precise; choose the window from a look
        at S(t) when the floor saturates slowly.
    units : {"rad", "mrad"}, optional
        Unit of ``theta``; D is returned in rad^2/s.
    n_blocks : int, optional
        Blocks for the error, >= 8; default min(32, N // (block_lags k_max)).
    line_frequencies : array_like of float, optional
        Frequencies [Hz] of periodic components (shaking lines and their harmonics): each
        adds ``b (1 - cos 2 pi f t)`` to S(t), fitted alongside (linear least squares), so a
        line does not bias D. Frequencies at or above the Nyquist frequency are an error.
    gaps : {"raise", "pairs"}
        NaN samples raise, or S averages over the valid pairs (of the series and of each
        block) as in :func:`structure_factor`; never interpolated.
    block_lags : float
        Each block must hold at least ``block_lags`` times the largest lag (>= 2); 20 by
        default, :func:`granex.analysis.summarize` uses 4 to reach longer lags.
    structure : array_like, optional
        S of the whole series (in rad^2) at lags 0 .. >= the window's largest lag, from
        :func:`structure_factor` (with ``gaps="pairs"`` for a series with NaN): reused
        instead of computed again.
    relaxation : float, optional
        tau_r [s] of a bound probe (:mod:`granex.analysis.corner`): S(t) = offset +
        2 D tau_r (1 - e^{-t/tau_r}) is fitted instead of offset + 2 D t (D is still the
        short-time slope, the free walk's).

    Returns
    -------
    DiffusionResult

    Raises
    ------
    ValueError
        Bad input, a lag window outside 1 .. N/(20 n_blocks) samples, too few samples.
    """
    check_choice("gaps", gaps, ("raise", "pairs"))
    fs = resolve_sample_rate(theta, sample_rate)
    x = angle_series_rad(theta, units, min_length=16, allow_nan=gaps == "pairs")
    n = x.size
    blk = check_scalar("block_lags", block_lags, minimum=2.0)
    lines = np.atleast_1d(np.asarray(line_frequencies, dtype=np.float64))
    if lines.ndim != 1 or np.any(~np.isfinite(lines)) or np.any(lines <= 0) or np.any(
        lines >= fs / 2
    ):
        raise ValueError(
            f"line_frequencies must be finite, > 0 and below the Nyquist frequency "
            f"{fs / 2:g} Hz, got {lines!r}"
        )
    k_lo, k_hi = _lag_window(lag_range, fs, n)
    nb = _block_count(n, n_blocks, blk, k_hi)
    lags = np.arange(k_lo, k_hi + 1, dtype=np.int64)
    t = lags / fs
    if relaxation is not None:
        relaxation = check_scalar("relaxation", relaxation, positive=True)
    cols = _design(t, relaxation, lines)
    pinv = np.linalg.pinv(np.column_stack(cols))
    scale_t = t / t[-1]
    pinv_q = np.linalg.pinv(np.column_stack(cols + [scale_t**2]))
    if structure is not None:
        full = np.asarray(structure, dtype=np.float64)
        if full.ndim != 1 or full.size <= k_hi:
            raise ValueError(f"structure must hold lags 0..{k_hi} at least, got {full.shape}")
        msd = full[lags]
    else:
        msd = _msd_lags(x, lags)
    if np.isnan(msd).any():
        raise ValueError("a lag of the window has no valid pair of samples: shorten lag_range")
    coef = pinv @ msd
    block = n // nb
    per_block = _msd_lags(x[: nb * block].reshape(nb, block), lags)  # (nb, n_lags)
    ok = ~np.isnan(per_block).any(axis=1)
    if ok.sum() < 8:
        raise ValueError(
            f"only {int(ok.sum())} of {nb} blocks have valid pairs at every lag of the window: "
            "too many gaps for the error estimate; shorten lag_range"
        )
    est = per_block[ok] @ pinv.T  # (nb, n_par)
    cov = np.atleast_2d(np.cov(est[:, :2], rowvar=False, ddof=1)) / ok.sum()
    q_blocks = per_block[ok] @ pinv_q[-1]
    q_full = float(pinv_q[-1] @ msd)
    q_err = float(np.std(q_blocks, ddof=1) / np.sqrt(ok.sum()))
    curv = q_full / q_err if q_err > 0 else float("nan")
    return DiffusionResult(
        D=float(coef[0]),
        stderr=float(np.sqrt(cov[0, 0])),
        offset=float(coef[1]),
        offset_stderr=float(np.sqrt(cov[1, 1])),
        covariance=cov,
        lags=t,
        msd=msd,
        lag_range=(float(t[0]), float(t[-1])),
        n_blocks=int(ok.sum()),
        line_frequencies=tuple(float(v) for v in lines),
        line_powers=tuple(float(v) for v in coef[2:]),
        curvature_z=float(curv),
    )
