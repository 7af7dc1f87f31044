"""How many jumps a record holds, from its increments past the ring-down.

A walk made of N rare jumps J has a 1/f^2 level (and a D) proportional to the realised sum of
its squared jumps, which fluctuates from record to record with a relative variance

    Var(sum J^2) / E[sum J^2]^2 = E[J^4] / (N E[J^2]^2) = 1 / N_eff      (compound Poisson),

whatever the spectral estimator: no average over frequencies removes it. ``N_eff`` (the
effective number of jumps, N divided by the jumps' kurtosis ``E[J^4]/E[J^2]^2``, 3 for
Gaussian jumps) is estimated here from the data alone.

Method
------
Increments ``d_t = theta(t + L) - theta(t)`` at a lag L past the oscillator's ring-down (all
starts t, overlapping; pairs with a NaN end are skipped) have, for a compound-Poisson walk
plus Gaussian stationary noise, the fourth cumulant ``kappa_4 = (L / tau_x) E[J^4]`` (Gaussian
noise has none) while the walk's share of their variance is ``2 D L``. With M increments,

    1 / N_eff = k_4 / (M (2 D L)^2),

with ``k_4`` the increments' sample fourth cumulant, M = (valid increments) / L the number of
independent ones, and D from the structure factor. The lag that resolves ``k_4`` best is
``L = offset / (6 D)`` (the noise variance of an increment, ``offset``, against the walk's
``2 D L``: the signal ``3/(L/tau)`` over the error ``sqrt(24/M) m_2^2``), kept within the
structure factor's lag window by the caller. A
sinusoidal line of amplitude A adds the negative cumulant ``-3 B^4 / 8``, ``B^2 = 2 A^2 (1 -
cos 2 pi f L)``, which is added back (A^2 from the structure-factor fit). Where ``k_4`` is
not resolved from zero (a walk of many small jumps, or noise-dominated increments) it is
replaced by its standard error under Gaussian increments, ``sqrt(24 / M) m_2^2``: the term
is then N_eff at the fourth cumulant's detection limit, not a guess of zero; where the
mixture (below) does not count the jumps either, ``n_jumps`` is 3 times that limit, not a
count (``count_is_bound``): on one slow_sharp record of tests/analysis/test_foreign_instruments.py
(tau = 3 s, increments at 4.5 s, M = 131) the sample k_4 fell below its Gaussian error, where
heavy-tailed increments have a larger one, and the limit read 1400 jumps against 193.

Lines: L is moved (within L/2 .. 2L) to where the lines' increments nearly vanish, a near
whole number of periods of each (their powers from the structure-factor fit); what remains
is corrected as above.

The number of jumps itself needs the jumps' size distribution, which increments cannot
separate from N where jump sizes are continuous (small jumps hide in the noise). With
Gaussian jumps (``kurtosis_source`` says so) the increments at lag L are a Poisson mixture,
``p(d) = sum_n Pois(n; mu) N(d; 0, s0^2 + n s^2)`` (mu = L / tau_x, s^2 the jumps' variance,
s0^2 the noise's, all three fitted): ``n_jumps = mu T / L`` is its maximum-likelihood count
(the overlapping increments taken 8 per lag, at most 20000: a composite likelihood), the kurtosis
``n_jumps / N_eff``. It uses the whole shape of the increments' distribution, not only their
fourth cumulant: on the free walks of tests/analysis/test_blind.py (tau = 5 s, 600 s, ~120
jumps) ln(n_jumps / truth) scatters by 0.13 against 0.40 for ``3 N_eff``. Where the mixture
is not resolved (mu > 3: the increments are near Gaussian, the jumps many and small) the
count is ``3 N_eff``; so it is for a bound probe, whose relaxation within L the mixture
does not hold (on the bound probes of tests/analysis/test_bound_probe.py at tau = 0.5 s,
Delta = 1 the mixture's count was low, within a factor 2 of the truth on 20 of 24 seeds).
``n_steps`` counts the increments more than 5 noise standard
deviations (``sqrt(offset)`` of the structure factor) out, a lower bound on the number of
jumps (Poisson-corrected for two in one increment); where it exceeds the estimate, it is
the estimate (and the kurtosis ``n_steps / N_eff``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.signal
import scipy.special
from numpy.typing import NDArray

__all__ = ["JumpStatistics", "jump_statistics", "position_variance"]


def position_variance(
    window: NDArray[np.float64],
    step: int,
    bins: NDArray[np.int64] | None = None,
    weights: NDArray[np.float64] | None = None,
    *,
    detrend: str = "linear",
    n_positions: int = 32,
    segment_valid: NDArray[np.bool_] | None = None,
    n_samples: int | None = None,
) -> float:
    """Relative variance of a jump's weight in a segment-averaged spectral estimate.

    A jump at time t0 adds to the level in proportion to ``w(t0)``: the estimator (linear
    weights over bins) applied to the periodograms of every segment that holds it, each a
    unit step at its place, detrended and tapered as the spectrum was. ``v = Var(w) /
    E[w]^2`` over a uniform t0 multiplies the finite-jump term: the level's relative variance
    from N jumps is ``(1 + v) / N_eff``. Far above a segment's lowest bins ``w`` is the sum
    of the squared taper over the segments, ``sin^4 + cos^4`` for Hann at 50 % overlap
    (v = 1/18, what ``bins=None`` computes); the lowest bins add the detrend's share.

    Parameters
    ----------
    window : ndarray, shape (nperseg,), or str
        The taper, or its ``scipy.signal.get_window`` name (then the geometry is scaled down
        to 2048-sample segments: a step's periodogram at bin k depends on k, not on the
        segment length; bins above 512 take the 1/k^2 form of bin 512).
    step : int
        Segment step nperseg - noverlap [samples].
    bins, weights : ndarray, optional
        Bin indices (1 = the first ordinate above DC, as in ``Spectrum.f``: index j is bin
        j + 1) and the estimator's weights on them (:class:`~granex.analysis.WalkFloorFit`).
    detrend : {"linear", "constant", "none"}
    n_positions : int
        Places of the jump sampled over one segment step.
    segment_valid : ndarray of bool, shape (n_segments,), optional
        The record's segments (starts ``0, step, 2 step, ...``) and which entered the average
        (False: skipped for a gap). Given, ``t0`` runs over the whole record of
        ``n_samples`` samples: its end segments (covered once, not twice) and its skipped
        ones count (a 15-segment Hann record has v = 0.12, not the interior's 1/18).
        Without it, ``t0`` runs over one step of the interior.
    n_samples : int, optional
        The record's length [samples] with ``segment_valid`` (default: as far as its
        segments reach); samples past the last segment hold no segment (weight 0).
    """
    step = int(step)
    k = None if bins is None else np.asarray(bins, dtype=np.int64) + 1
    if isinstance(window, str | tuple):
        raise ValueError("window must be an array of the taper (nperseg,)")
    h = np.asarray(window, dtype=np.float64)
    n = h.size
    scale = 1
    if k is not None and n > 2048 and n % 2048 == 0 and step % (n // 2048) == 0:
        # the same geometry on 2048-sample segments (taper resampled)
        r = n // 2048
        h = h[::r]
        n, step, scale = h.size, step // r, r
    per_step = int(np.ceil(n / step))
    if bins is None:
        # far above the lowest bins a segment passes a step at u with the weight h(u)^2
        u = ((np.arange(n_positions * per_step) + 0.5) * step / n_positions).astype(np.int64)
        inside = u < n
        profile = np.where(inside, h[np.minimum(u, n - 1)] ** 2, 0.0)
        return _over_record(profile, n_positions, step, n, segment_valid, n_samples, scale)
    a = np.asarray(weights, dtype=np.float64)
    top = max(1, n // 4)
    kk = np.minimum(k, top)
    a = a * (kk / k) ** 2  # far above the lowest bins a step's periodogram goes as 1/k^2
    k = kk
    # one segment's weight of a step at each place u across it (n_positions per step)
    places = (np.arange(n_positions * per_step) + 0.5) * step / n_positions
    profile = np.zeros(places.size)
    t = np.arange(n)
    for i in range(0, places.size, 16):
        chunk = places[i : i + 16]
        seg = (t[None, :] >= chunk[:, None]).astype(np.float64)
        if detrend in ("linear", "constant"):
            seg = scipy.signal.detrend(seg, axis=-1, type=detrend)
        spec = np.fft.rfft(seg * h, axis=-1)[:, k]
        profile[i : i + chunk.size] = np.where(chunk < n, (np.abs(spec) ** 2) @ a, 0.0)
    return _over_record(profile, n_positions, step, n, segment_valid, n_samples, scale)


def _over_record(profile: NDArray[np.float64], n_positions: int, step: int, n: int,
                 segment_valid: NDArray[np.bool_] | None, n_samples: int | None,
                 scale: int) -> float:
    """Var(w) / E[w]^2 of a step's total weight ``w(t0)``: the sum over the segments that
    hold t0 of one segment's ``profile`` (sampled ``n_positions`` times per step), t0 over
    one interior step (``segment_valid`` None) or over the whole record."""
    per_step = profile.size // n_positions
    if segment_valid is None:
        w = profile.reshape(per_step, n_positions).sum(axis=0)
        return float(np.var(w) / np.mean(w) ** 2)
    valid = np.asarray(segment_valid, dtype=bool)
    k = valid.size
    length = (k - 1 + per_step) * n_positions
    w = np.zeros(length)
    for s in np.flatnonzero(valid):
        w[s * n_positions : s * n_positions + profile.size] += profile
    if n_samples is not None:
        # samples past the last segment: in no segment (scale: the resampled geometry)
        covered = ((k - 1) * step + n) * scale
        extra = max(int(n_samples) - covered, 0) * n_positions / (step * scale)
        w = np.concatenate([w, np.zeros(int(round(extra)))])
    return float(np.var(w) / np.mean(w) ** 2)


#: above this many jumps per increment the Poisson mixture is not resolved (near Gaussian)
_MAX_MIXTURE_RATE = 3.0


def _poisson_mixture_rate(u: NDArray[np.float64]) -> float:
    """mu of the maximum-likelihood Poisson mixture ``sum_n Pois(n; mu) N(0, s0^2 + n s^2)``
    of the increments u (centred; mu, s^2 and s0^2 fitted in logs, from several starts).

    The likelihood depends on u only through u^2: the largest 256 values enter one by one, the
    rest as 256 quantile bins (their mean u^2, weighted by their count), and the gradient is
    analytic, so a fit costs milliseconds whatever the record's length."""
    u2 = np.sort((u / np.std(u)) ** 2)
    weight = np.ones(u2.size)
    if u2.size > 512:
        bulk, tail = u2[:-256], u2[-256:]
        edges = np.linspace(0, bulk.size, 257).astype(int)
        counts = np.diff(edges).astype(np.float64)
        u2 = np.concatenate([np.add.reduceat(bulk, edges[:-1]) / counts, tail])
        weight = np.concatenate([counts, np.ones(tail.size)])
    ns = np.arange(0, 25, dtype=np.float64)
    log_factorial = scipy.special.gammaln(ns + 1.0)
    u2 = u2[:, None]

    def nll(p: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        mu, s2, n2 = np.exp(p)
        var = n2 + ns * s2
        terms = ns * np.log(mu) - mu - log_factorial - 0.5 * np.log(2 * np.pi * var) \
            - u2 / (2 * var)
        dens = scipy.special.logsumexp(terms, axis=1)
        resp = weight[:, None] * np.exp(terms - dens[:, None])  # weighted responsibilities
        d_var = resp * (u2 / var - 1.0) / (2 * var)  # d terms / d var, summed below
        grad = np.array([np.sum(resp @ (ns - mu)), s2 * np.sum(d_var @ ns),
                         n2 * np.sum(d_var)])
        return -float(weight @ dens), -grad

    best = None
    for mu0 in (0.05, 0.3, 1.5):
        p0 = np.log([mu0, 0.8 / mu0, 0.2])
        r = scipy.optimize.minimize(nll, p0, jac=True, method="L-BFGS-B",
                                    bounds=[(np.log(1e-4), np.log(20.0)), (-12.0, 12.0),
                                            (-12.0, 12.0)])
        if best is None or r.fun < best.fun:
            best = r
    return float(np.exp(best.x[0]))


@dataclass(frozen=True)
class JumpStatistics:
    """Number of jumps of a record and the relative variance they add to its level.

    Attributes
    ----------
    n_jumps : float
        Estimated number of jumps in the record.
    n_eff : float
        N E[J^2]^2 / E[J^4]: ``1 / n_eff`` is the level's (and D's) relative variance from
        the finite number of jumps.
    kurtosis : float
        E[J^4] / E[J^2]^2 of the jumps.
    kurtosis_source : str
        "assumed Gaussian" (kurtosis 3) or "counted steps" (more resolved steps than 3 N_eff).
    n_steps : float
        Increments far out of the noise (Poisson-corrected): a lower bound on the jumps.
    relative_variance : float
        ``1 / n_eff`` as used (where k_4 was not resolved: at its detection limit, which
        may be low for heavy-tailed increments, see ``count_is_bound``).
    resolved : bool
        Whether k_4 was resolved from zero (more than its standard error).
    lag : float
        L [s].
    n_increments : int
        M.
    count_is_bound : bool
        ``n_jumps`` is ``3 n_eff`` at k_4's detection limit (neither k_4 nor the mixture
        resolved, no more steps counted), not a count; ``1 / n_eff`` may then be low too.
    """

    n_jumps: float
    n_eff: float
    kurtosis: float
    kurtosis_source: str
    relative_variance: float
    resolved: bool
    lag: float
    n_increments: int
    n_steps: float = float("nan")
    count_is_bound: bool = False


def jump_statistics(
    x: NDArray[np.float64],
    sample_rate: float,
    lag: float,
    D: float,
    *,
    noise_variance: float = 0.0,
    line_frequencies: tuple[float, ...] = (),
    line_powers: tuple[float, ...] = (),
    mixture: bool = True,
) -> JumpStatistics:
    """N_eff, the number of jumps and their kurtosis from increments at lag ``lag``.

    Parameters
    ----------
    x : ndarray, shape (N,)
        The series [rad], NaN allowed (increments with a NaN end are skipped).
    sample_rate : float
        [Hz].
    lag : float
        L [s], past the ring-down (rounded to whole samples, >= 1).
    D : float
        Diffusion coefficient [rad^2/s] (structure factor); D <= 0 gives NaN statistics.
    noise_variance : float
        Variance of the increments' non-walk part [rad^2] (the structure factor's offset).
    line_frequencies, line_powers
        Lines and their ``A^2`` [Hz, rad^2] (from :func:`diffusion_coefficient`).
    mixture : bool
        Count the jumps with the Poisson mixture (module docstring), else ``3 N_eff``
        (a bound probe's increments: its relaxation within L is no compound-Poisson step).

    Returns
    -------
    JumpStatistics
    """
    k = max(1, int(round(lag * sample_rate)))
    if line_frequencies:
        # the lag between k/2 and 2k where the lines' increments nearly vanish (close to a
        # whole number of periods of each): a line's own cumulants would swamp the jumps'
        ks = np.arange(k, 2 * k + 1)
        cost = np.zeros(ks.size)
        for fl, b in zip(line_frequencies, line_powers, strict=True):
            cost += max(b, 0.0) * (1.0 - np.cos(2.0 * np.pi * fl * ks / sample_rate))
        k = int(ks[np.argmin(cost)])
    # every increment at lag k (overlapping): the fourth cumulant's estimate is less noisy
    # than from the non-overlapping ones; M counts the independent ones for its error
    d = x[k:] - x[:-k]
    if np.isnan(d).any():
        d = d[np.isfinite(d)]
    m = int(d.size // k)
    lag_s = k / sample_rate
    nan_result = JumpStatistics(
        n_jumps=float("nan"), n_eff=float("nan"), kurtosis=float("nan"),
        kurtosis_source="none", relative_variance=float("nan"), resolved=False,
        lag=lag_s, n_increments=m,
    )
    if m < 8 or not D > 0:
        return nan_result
    # in units of the walk's increment scale: d^4 of an absurdly scaled series stays finite
    walk = 2.0 * D * lag_s
    u = d
    u -= d.mean()
    u /= np.sqrt(walk)
    # for the mixture: 8 increments per lag, at most 20000 (its likelihood's cost)
    sample = u[:: max(1, k // 8, u.size // 20000)].copy()
    sd_noise = np.sqrt(max(noise_variance, 0.0) / walk)
    u_ind = u[::k]  # the non-overlapping increments
    n_big = int(np.count_nonzero(np.abs(u_ind) > 5.0 * sd_noise)) if sd_noise > 0 else 0
    np.square(u, out=u)
    m2 = float(np.mean(u))
    k4 = float(np.dot(u, u)) / u.size - 3.0 * m2 * m2
    for fl, b in zip(line_frequencies, line_powers, strict=True):
        if b > 0:
            b2 = 2.0 * b * (1.0 - np.cos(2.0 * np.pi * fl * lag_s)) / walk
            k4 += 3.0 * b2 * b2 / 8.0
    k4_err = np.sqrt(24.0 / m) * m2 * m2  # with M independent increments: conservative
    resolved = k4 > k4_err
    k4_used = max(k4, k4_err)
    rel = k4_used / m  # (1/M) k4 / (2 D L)^2 in these units
    n_eff = 1.0 / rel
    # counting: increments far out of the noise, a lower bound on the jumps
    n_steps = -m * np.log1p(-n_big / m) if n_big < m else float(m)
    mu = _poisson_mixture_rate(sample) if mixture else np.inf
    source = "assumed Gaussian"
    counted = mu <= _MAX_MIXTURE_RATE
    n_jumps = mu * d.size / k if counted else 3.0 * n_eff
    bound = not (counted or resolved)
    kurt = n_jumps / n_eff
    if n_steps > n_jumps:
        n_jumps, kurt, source, bound = n_steps, n_steps / n_eff, "counted steps", False
    return JumpStatistics(
        n_jumps=float(n_jumps),
        n_eff=float(n_eff),
        kurtosis=float(kurt),
        kurtosis_source=source,
        relative_variance=float(rel),
        resolved=bool(resolved),
        lag=lag_s,
        n_increments=m,
        n_steps=float(n_steps),
        count_is_bound=bool(bound),
    )
