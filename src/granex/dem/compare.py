"""Grain-level results against the extreme-event model's hypotheses.

- :func:`sigma_law`: does the intra-cycle spread grow like ``sigma^2 = c (a_s - a0)``? Fit a0.
- :func:`tail_shape`: Gaussian or exponential tails of the fluctuations (the effective VFT
  exponent p of ``tau = A exp[B/(Upsilon - Upsilon0)^p]`` depends on the parent's tail: a
  Gaussian parent gives the paper's ``B / sqrt(Upsilon^2 - Upsilon0^2)``, an exponential one a
  larger effective p).
- :func:`jump_precursor`: do jumps follow the largest fluctuation of their cycle?
- :func:`jump_step`: P(jump | the cycle's largest fluctuation) against a step at a threshold
  (the model's mechanism) or a smooth logistic rise, by AIC.
- :func:`jump_rate_collapse`: jump rate versus a_s at two or more frequencies through
  :func:`granex.fit.collapse` (``mu/lambda = 0``: tau depends on a_s, not Gamma).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike
from scipy import stats

from granex import fit
from granex._validation import as_float_array, check_positive
from granex.errors import DEMWarning
from granex.fit import CollapseResult

__all__ = ["SigmaLaw", "sigma_law", "TailShape", "tail_shape", "JumpPrecursor",
           "jump_precursor", "jump_rate_collapse", "JumpStep", "jump_step"]


@dataclass(frozen=True)
class SigmaLaw:
    """``sigma^2 = slope * (a_s - a0)`` fitted by weighted linear least squares.

    Attributes
    ----------
    a0, a0_stderr : float
        Threshold amplitude [m] and its standard error (propagated from the line's covariance).
    slope, slope_stderr : float
        [rad^2/m].
    chisqr : float
        Sum of squared weighted residuals (unweighted residuals / 1 when no errors given).
    dof : int
        Points minus 2.
    """

    a0: float
    a0_stderr: float
    slope: float
    slope_stderr: float
    chisqr: float
    dof: int


def sigma_law(a_s: ArrayLike, sigma: ArrayLike, sigma_stderr: ArrayLike | None = None
              ) -> SigmaLaw:
    """Fit ``sigma^2 = c (a_s - a0)`` (the model's plastic regime) to spreads versus amplitude.

    Parameters
    ----------
    a_s : array_like, shape (n,)
        Amplitudes [m], > 0, n >= 3.
    sigma : array_like, shape (n,)
        Spreads [rad], > 0.
    sigma_stderr : array_like, shape (n,), optional
        Their standard errors [rad], > 0; without them the errors are scaled by the residuals.
    """
    a = check_positive("a_s", a_s)
    s = check_positive("sigma", sigma)
    if a.ndim != 1 or a.shape != s.shape:
        raise ValueError(f"a_s and sigma must be 1-D of one length, got {a.shape} and "
                         f"{s.shape}")
    if a.size < 3:
        raise ValueError(f"sigma_law needs at least 3 points, got {a.size}")
    y = s * s
    if sigma_stderr is not None:
        e = check_positive("sigma_stderr", sigma_stderr)
        if e.shape != s.shape:
            raise ValueError(f"sigma_stderr must have shape {s.shape}, got {e.shape}")
        (c, b), cov = np.polyfit(a, y, 1, w=1.0 / (2.0 * s * e), cov="unscaled")
        resid = (y - (c * a + b)) / (2.0 * s * e)
    else:
        (c, b), cov = np.polyfit(a, y, 1, cov=True)
        resid = (y - (c * a + b)) / max(float(np.std(y)), np.finfo(float).tiny)
    if not c > 0:
        raise ValueError(f"sigma^2 does not grow with a_s (fitted slope {c:.3g}): no "
                         "threshold to fit")
    a0 = -b / c
    g = np.array([b / c**2, -1.0 / c])  # d a0 / d(c, b)
    var = float(g @ cov @ g)
    chisqr, dof = float(np.sum(resid**2)), int(a.size - 2)
    if sigma_stderr is not None and stats.chi2.sf(chisqr, dof) < 1e-3:
        warnings.warn(
            f"sigma^2 = c (a_s - a0) does not describe these spreads (chi2/dof = "
            f"{chisqr:.3g}/{dof} for the stated errors): a0 = {a0:.3g} m is not a threshold of "
            "these data; fit the range where sigma^2 grows linearly, or check the errors",
            DEMWarning, stacklevel=2)
    return SigmaLaw(a0=float(a0), a0_stderr=math.sqrt(var) if var >= 0 else math.inf,
                    slope=float(c), slope_stderr=math.sqrt(float(cov[0, 0])),
                    chisqr=chisqr, dof=dof)


@dataclass(frozen=True)
class TailShape:
    """Gaussian versus exponential (Laplace) description of a sample.

    Attributes
    ----------
    n : int
    excess_kurtosis : float
        0 for a Gaussian, 3 for a Laplace distribution.
    delta_aic : float
        ``AIC(Gaussian) - AIC(Laplace)`` of the two two-parameter maximum-likelihood fits;
        > 0 favours exponential tails.
    verdict : {"gaussian", "exponential", "undecided"}
        ``|delta_aic| > 10`` decides.
    """

    n: int
    excess_kurtosis: float
    delta_aic: float
    verdict: Literal["gaussian", "exponential", "undecided"]


def tail_shape(sample: ArrayLike) -> TailShape:
    """Are the tails of ``sample`` Gaussian or exponential? (maximum likelihood, AIC)

    Parameters
    ----------
    sample : array_like
        At least 20 finite values (e.g. the per-cycle changes of theta [rad]).
    """
    x = as_float_array("sample", sample).ravel()
    if x.size < 20:
        raise ValueError(f"tail_shape needs at least 20 values, got {x.size}")
    sd = float(x.std())
    if sd == 0:
        raise ValueError("sample is constant: no tail to describe")
    ll_g = float(np.sum(stats.norm.logpdf(x, x.mean(), sd)))
    med = float(np.median(x))
    b = float(np.mean(np.abs(x - med)))
    ll_l = float(np.sum(stats.laplace.logpdf(x, med, b))) if b > 0 else -math.inf
    d_aic = (4.0 - 2.0 * ll_g) - (4.0 - 2.0 * ll_l)
    verdict: Literal["gaussian", "exponential", "undecided"] = (
        "exponential" if d_aic > 10 else "gaussian" if d_aic < -10 else "undecided")
    return TailShape(n=int(x.size), excess_kurtosis=float(stats.kurtosis(x)),
                     delta_aic=float(d_aic), verdict=verdict)


@dataclass(frozen=True)
class JumpPrecursor:
    """How well the largest fluctuation of a cycle separates jump cycles from the others.

    Attributes
    ----------
    n_jumps, n_cycles : int
    auc_same : float
        P(max fluctuation of a jump cycle > that of a quiet cycle) (Mann-Whitney AUC; 0.5: no
        relation). The jump itself raises its cycle's fluctuation, so this is an upper bound.
    auc_previous : float
        The same with the fluctuation of the cycle before: a precursor free of that bias.
    p_same, p_previous : float
        One-sided Mann-Whitney p-values of AUC > 0.5.
    """

    n_jumps: int
    n_cycles: int
    auc_same: float
    auc_previous: float
    p_same: float
    p_previous: float


def _auc(pos: np.ndarray, neg: np.ndarray) -> tuple[float, float]:
    res = stats.mannwhitneyu(pos, neg, alternative="greater")
    return float(res.statistic) / (pos.size * neg.size), float(res.pvalue)


def jump_precursor(records: xr.Dataset) -> JumpPrecursor:
    """Do the jumps follow the largest fluctuation of their cycle passing a threshold?

    Parameters
    ----------
    records : xarray.Dataset
        From :func:`granex.dem.records.cycle_records`, with at least one jump and one quiet
        cycle (after the first).
    """
    jump = np.asarray(records["jump"], dtype=bool)
    m = np.asarray(records["max_fluctuation"], dtype=np.float64)
    if jump.sum() == 0:
        raise ValueError("no jump in these records: nothing to relate to the fluctuations "
                         "(lower the threshold of cycle_records or record more cycles)")
    if (~jump).sum() == 0:
        raise ValueError("every cycle is a jump: no quiet cycle to compare with")
    auc_s, p_s = _auc(m[jump], m[~jump])
    j1, prev = jump[1:], m[:-1]
    if j1.sum() and (~j1).sum():
        auc_p, p_p = _auc(prev[j1], prev[~j1])
    else:
        raise ValueError("the only jump is in the first cycle: no previous cycle to use")
    return JumpPrecursor(n_jumps=int(jump.sum()), n_cycles=int(jump.size), auc_same=auc_s,
                         auc_previous=auc_p, p_same=p_s, p_previous=p_p)


def jump_rate_collapse(a_s: ArrayLike, f_s: ArrayLike, n_jumps: ArrayLike,
                       duration: ArrayLike, law: str = "vft", **options) -> CollapseResult:
    """Collapse the mean time between jumps, ``tau = duration / n_jumps``, over (a_s, f_s).

    Points without a jump (tau unknown, > duration) are left out; the error of ``ln tau`` is
    ``1/sqrt(n_jumps)`` (Poisson counts).

    Parameters
    ----------
    a_s, f_s : array_like, shape (n,)
        [m], [Hz].
    n_jumps : array_like of int, shape (n,)
    duration : float or array_like, shape (n,)
        Measured time of each point [s].
    law : str
        A law of :mod:`granex.laws` with a linear basis ("vft", "vft_p", "sqrt_vft",
        "arrhenius"); default "vft".
    **options
        Passed to :func:`granex.fit.collapse`.
    """
    a, f, k, t = np.broadcast_arrays(as_float_array("a_s", a_s), as_float_array("f_s", f_s),
                                     as_float_array("n_jumps", n_jumps),
                                     check_positive("duration", duration))
    if np.any(k < 0) or np.any(k != np.round(k)):
        raise ValueError("n_jumps must be counts (non-negative integers)")
    keep = k >= 1
    if np.unique(f[keep]).size < 2:
        raise ValueError("jump_rate_collapse needs points with jumps at two or more "
                         f"frequencies; got jumps at f_s = {np.unique(f[keep]).tolist()}")
    return fit.collapse(a[keep], f[keep], t[keep] / k[keep], sigma=1.0 / np.sqrt(k[keep]),
                        law=law, **options)


@dataclass(frozen=True)
class JumpStep:
    """P(jump | the cycle's largest fluctuation x): a step against a smooth (logistic) rise.

    Attributes
    ----------
    threshold : float
        x0 of the step's maximum-likelihood fit [rad]: ``P = p_below`` for x <= x0, ``p_above``
        above.
    p_below, p_above : float
        The step's two jump probabilities.
    aic_step, aic_logistic : float
        AIC of the step (3 parameters) and of ``P = 1 / (1 + exp(-(ln x - m) / w))`` (2).
    step_preferred : bool
        ``aic_step < aic_logistic``.
    binned : xarray.Dataset
        Over ``bin`` (quantile bins of x): ``x`` (median), ``cycles``, ``jumps``, ``p`` and its
        binomial standard error ``p_err``.
    """

    threshold: float
    p_below: float
    p_above: float
    aic_step: float
    aic_logistic: float
    step_preferred: bool
    binned: xr.Dataset


def _bernoulli_ll(k: float, n: float) -> float:
    if n == 0 or k in (0, n):
        return 0.0
    p = k / n
    return k * math.log(p) + (n - k) * math.log1p(-p)


def jump_step(records: xr.Dataset, n_bins: int = 8) -> JumpStep:
    """P(jump | the cycle's largest fluctuation) and the step test (the extreme-event model:
    a cycle rearranges when its largest fluctuation crosses a threshold).

    Parameters
    ----------
    records : xarray.Dataset
        :func:`granex.dem.cycle_records` (``max_fluctuation``, ``jump``), > 0 fluctuations.
    n_bins : int
        Quantile bins of the tabulated curve (the fits use every cycle).
    """
    x = np.asarray(records["max_fluctuation"].values, dtype=float)
    j = np.asarray(records["jump"].values, dtype=bool)
    if x.size < 2 * n_bins or not np.all(x > 0):
        raise ValueError(f"need at least {2 * n_bins} cycles with positive largest "
                         f"fluctuations, got {x.size}")
    if not (j.any() and (~j).any()):
        raise ValueError("every cycle or no cycle jumped: P(jump | fluctuation) is flat")
    order = np.argsort(x)
    xs, js = x[order], j[order].astype(float)
    cum = np.concatenate([[0.0], np.cumsum(js)])
    n = xs.size
    best = (-math.inf, 0)
    for m in range(1, n):                   # the step between xs[m - 1] and xs[m]
        if xs[m] == xs[m - 1]:
            continue
        ll = _bernoulli_ll(cum[m], m) + _bernoulli_ll(cum[n] - cum[m], n - m)
        if ll > best[0]:
            best = (ll, m)
    ll_step, m = best
    lx = np.log(xs)

    def nll(par: np.ndarray) -> float:
        z = (lx - par[0]) / math.exp(par[1])
        return float(np.sum(np.logaddexp(0.0, -z) * js + np.logaddexp(0.0, z) * (1 - js)))

    from scipy.optimize import minimize

    start = np.array([float(np.median(lx[js > 0])), math.log(max(float(lx.std()), 1e-6))])
    fitres = minimize(nll, start, method="Nelder-Mead",
                      options={"xatol": 1e-8, "fatol": 1e-10, "maxiter": 4000})
    aic_step, aic_log = 2 * 3 - 2 * ll_step, 2 * 2 + 2 * float(fitres.fun)
    edges = np.quantile(x, np.linspace(0, 1, n_bins + 1))
    idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, n_bins - 1)
    cyc = np.bincount(idx, minlength=n_bins)
    jmp = np.bincount(idx, weights=j.astype(float), minlength=n_bins)
    p = np.divide(jmp, cyc, out=np.zeros(n_bins), where=cyc > 0)
    med = np.array([float(np.median(x[idx == b])) if cyc[b] else float("nan")
                    for b in range(n_bins)])
    binned = xr.Dataset({"x": ("bin", med), "cycles": ("bin", cyc), "jumps": ("bin", jmp),
                         "p": ("bin", p),
                         "p_err": ("bin", np.sqrt(p * (1 - p) / np.maximum(cyc, 1)))})
    return JumpStep(threshold=float(0.5 * (xs[m - 1] + xs[m])), p_below=cum[m] / m,
                    p_above=(cum[n] - cum[m]) / (n - m), aic_step=aic_step,
                    aic_logistic=aic_log, step_preferred=aic_step < aic_log, binned=binned)
