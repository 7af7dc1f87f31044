"""Maximum-likelihood GEV and Gumbel fits of block maxima, and a diagnosis of the tail's domain.

This is how one tells, from measured fluctuations, whether the parent distribution lies in the
Gumbel domain (tails faster than any power: the extreme-event model's VFT mechanism holds) or
the Frechet domain (power-law tails). Shape convention: ``shape = xi > 0`` is heavy tailed
(Frechet), ``xi < 0`` bounded (reversed Weibull), ``xi = 0`` Gumbel; scipy's
:data:`scipy.stats.genextreme` uses ``c = -xi``.

The optimiser is built not to stop where scipy's default ``genextreme.fit`` does on some classic
data sets (Oxford temperatures): the data are standardised, several starts are tried (L-moment
estimates, the Gumbel MLE and a grid of shapes, each with its L-moment location and scale),
each is run through Nelder-Mead in (loc, ln scale, shape) with the support constraint
``1 + shape (x - loc)/scale > 0`` enforced by an infinite objective, the best is polished by
a damped Newton method (analytic gradient and Hessian), and the optimum is verified: Newton
decrement below 1e-14, positive-definite Hessian, no start lower (other than at the
degenerate edges of the shape range, -1 and 10, which are reported), a Nelder-Mead restart
around it that does not improve it, and no point of the shape's profile likelihood above it.
"""

from __future__ import annotations

import math
import warnings
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from granex._validation import as_float_array, check_int, check_scalar
from granex.errors import FitError, NonRegularLikelihoodWarning
from granex.evt._block_maxima_results import BlockMaximaFit, Domain, GumbelFit
from granex.evt._gev_optimiser import (
    SHAPE_CAP,
    SHAPE_FLOOR,
    SHAPE_STARTS,
    Profile,
    at_edge,
    fit_gev,
    gumbel_mle,
    lmoment_start,
    newton,
    profile_bound,
    restricted,
    theta_objective,
)
from granex.evt.asymptotics import penultimate_shape
from granex.evt.gev import nllh_terms
from granex.evt.parents import Gaussian, Parent, get_parent

__all__ = ["BlockMaximaFit", "GumbelFit", "extract_block_maxima", "fit_block_maxima"]

#: fewest maxima accepted by :func:`fit_block_maxima`
MIN_MAXIMA = 5


# --------------------------------------------------------------------------------- blocks


def extract_block_maxima(sample: ArrayLike, block_size: int) -> NDArray[np.float64]:
    """Maxima of consecutive blocks of ``block_size`` values.

    Parameters
    ----------
    sample : array_like, shape (N,)
        A 1-D series, finite.
    block_size : int
        Values per block, 1 <= block_size <= N.

    Returns
    -------
    ndarray, shape (N // block_size,)
        The maximum of ``sample[k*block_size:(k+1)*block_size]`` for each k. The trailing
        ``N % block_size`` values, which do not fill a block, are dropped (a partial block's
        maximum would have a different distribution); the start of the series is kept.
    """
    x = as_float_array("sample", sample)
    if x.ndim != 1:
        raise ValueError(f"sample must be 1-D, got an array of shape {x.shape}")
    block_size = check_int("block_size", block_size, 1)
    if block_size > x.size:
        raise ValueError(
            f"block_size must not exceed the sample length {x.size}, got {block_size}")
    m = x.size // block_size
    return x[: m * block_size].reshape(m, block_size).max(axis=1)


# ------------------------------------------------------------------------------- the fit


def _reference_shape(block_size: int | None, parent: Parent | str | None,
                     reference_shape: float | None) -> tuple[float, str | None]:
    if reference_shape is not None:
        return check_scalar("reference_shape", reference_shape), None
    if block_size is None or (block_size == 1 and parent is None):
        if parent is not None:
            raise ValueError("parent needs block_size: the penultimate shape depends on the "
                             "number of values per maximum")
        # unknown block size, or single values (no maximum taken): the Gumbel limit 0
        return 0.0, None
    if parent is None:
        parent = Gaussian()
    elif isinstance(parent, str):
        parent = get_parent(parent)
    if not isinstance(parent, Parent):
        raise ValueError(f"parent must be a granex.evt.Parent or a registry name, got {parent!r}")
    if parent.name == "student_t":
        raise ValueError("parent must be a Gumbel-domain family (gaussian, laplace, "
                         "stretched_exponential); student_t has a power-law tail")
    if block_size == 1:
        raise ValueError("block_size must be >= 2 for a penultimate reference shape; pass "
                         "reference_shape to compare with a given value")
    return float(penultimate_shape(block_size, parent)), parent.name


def fit_block_maxima(sample: ArrayLike | None = None, block_size: int | None = None, *,
                     maxima: ArrayLike | None = None, parent: Parent | str | None = None,
                     reference_shape: float | None = None,
                     confidence: float = 0.95) -> BlockMaximaFit:
    """Fit a GEV and a Gumbel distribution to block maxima by maximum likelihood.

    Parameters
    ----------
    sample : array_like, shape (N,), optional
        A raw 1-D series; it is split into ``N // block_size`` consecutive blocks and their
        maxima are fitted. The trailing ``N % block_size`` values are dropped.
    block_size : int, optional
        Values per block. Required with ``sample``; with ``maxima`` it is optional and only
        records how many values each maximum was taken over (for ``reference_shape``).
    maxima : array_like, shape (m,), optional
        Block maxima given directly (exclusive with ``sample``); at least 5, not all equal.
    parent : granex.evt.Parent or str, optional
        The Gumbel-domain family (e.g. ``evt.StretchedExponential(0.5)``, or a registry name
        of a family without parameters such as ``"gaussian"``, ``"laplace"``) whose
        penultimate shape ``xi_n = evt.penultimate_shape(block_size, parent)`` sets the
        reference band ``[min(xi_n, 0), max(xi_n, 0)]`` of the domain diagnosis; the Gaussian
        when ``block_size`` is known and ``parent`` is None.
    reference_shape : float, optional
        Use this ``xi_n`` instead (overrides ``parent``); 0 when no block size is known.
    confidence : float
        Level of the profile-likelihood interval of the shape and of the diagnosis, in (0, 1).

    Returns
    -------
    BlockMaximaFit
        Estimates (shape ``xi > 0`` heavy tail; scipy's genextreme ``c = -xi``), standard
        errors from the observed information, the Gumbel fit, the interval, the
        likelihood-ratio test and the domain.

    Raises
    ------
    ValueError
        Bad input: both or neither of ``sample`` and ``maxima``, NaN/inf, fewer than 5 maxima,
        all maxima equal, ``block_size`` < 1 or above the sample length.
    granex.errors.FitError
        No verified interior maximum of the likelihood with -1 < shape < 10 (e.g. maxima of a
        uniform parent, whose likelihood grows towards shape -1).

    Warns
    -----
    granex.errors.NonRegularLikelihoodWarning
        The fit returned is a regular local maximum, but the likelihood was found higher at a
        degenerate edge of the shape range (``global_maximum`` is then False); this happens
        with few (about 10 or fewer) maxima.

    Notes
    -----
    The search is confined to -1 < shape < 10: below -1 the GEV likelihood is unbounded, and
    on few heavy-tailed maxima it can keep growing with the shape.

    At finite block size n the maxima of a Gumbel-domain parent are best described by a GEV of
    nonzero penultimate shape ``xi_n`` (about ``-1/(2 ln n)`` for a Gaussian parent), so a
    likelihood-ratio test against ``xi = 0`` rejects the Gumbel model on large samples even
    though the tail is in the Gumbel domain. The diagnosis therefore tests whether the shape
    is compatible with the band between ``xi_n`` and 0 rather than with 0 alone: von Mises'
    ``xi_n`` (taken at the quantile ``c_n``) overstates ``|xi|`` of the fitted shape by
    0.015-0.04 for Gaussian maxima of 50-1000 values, a bias comparable to the standard
    error of 1000 maxima, while 0 is rejected outright on such samples.
    """
    if (sample is None) == (maxima is None):
        raise ValueError("give exactly one of sample (raw values, with block_size) and maxima "
                         f"(got {'both' if sample is not None else 'neither'})")
    confidence = check_scalar("confidence", confidence)
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r}")
    x, block_size, n_dropped = _maxima_of(sample, block_size, maxima)
    ref_shape, parent_name = _reference_shape(block_size, parent, reference_shape)

    # standardise: the optimiser then works on O(1) numbers whatever the units
    centre, spread = float(np.mean(x)), float(np.std(x))
    xs = (x - centre) / spread
    xs_sorted = np.sort(xs)
    m = x.size
    log_spread_term = m * math.log(spread)
    fun = theta_objective(xs)

    # --- Gumbel
    gum_free = np.array([True, True, False])
    fun_gum = restricted(fun, gum_free, np.zeros(3))
    p_gum, f_gum, dec_gum, ok_gum = newton(fun_gum, gumbel_mle(xs))
    if not ok_gum:
        raise FitError(f"the Gumbel fit did not converge (Newton decrement {dec_gum:.3g})")

    # --- GEV: several starts, Nelder-Mead each, Newton on the best, then verification
    starts = [lmoment_start(xs_sorted, None), np.array([p_gum[0], p_gum[1], 0.0])]
    starts += [lmoment_start(xs_sorted, s) for s in SHAPE_STARTS]
    p, f, f_other = fit_gev(fun, starts, f_gum, m)

    # --- profile likelihood of the shape; a profile point above the optimum away from the
    # edges is a second mode: restart from it (keeping the current optimum as a start)
    crit = float(stats.chi2.ppf(confidence, 1))
    p, f, f_other, profile, lower, upper = _profiled(xs, xs_sorted, fun, p, f, f_other,
                                                     p_gum, f_gum, crit)
    f_other = f_other if f_other < f - 1e-6 else math.inf
    global_maximum = not math.isfinite(f_other)
    if not global_maximum:
        warnings.warn(
            f"the GEV fit is a regular local maximum (shape {p[2]:.4g}); the likelihood is "
            f"higher, by {f - f_other:.3g} in nllh, at a degenerate edge of the shape range "
            "(near -1 or very large shapes), as happens with few maxima",
            NonRegularLikelihoodWarning, stacklevel=2)
    if upper >= SHAPE_CAP:
        upper = math.inf

    # --- covariances in the units of the data: (loc, scale, shape) = (c + s mu, s sigma, xi)
    q_hat, q_gum, cov, cov_gum, gradient_norm = _covariances(xs, spread, p, p_gum)

    nllh = f + log_spread_term
    nllh_gum = f_gum + log_spread_term
    gumbel = GumbelFit(
        loc=centre + spread * q_gum[0], scale=spread * q_gum[1],
        stderr=MappingProxyType({"loc": float(np.sqrt(cov_gum[0, 0])),
                                 "scale": float(np.sqrt(cov_gum[1, 1]))}),
        covariance=cov_gum, nllh=float(nllh_gum), aic=float(4 + 2 * nllh_gum))

    # --- tests and diagnosis
    lr = max(0.0, 2.0 * (f_gum - f))
    band, ref_stat, domain = _diagnosis(float(p[2]), f, ref_shape, profile, crit)

    maxima_out = x.copy()
    maxima_out.setflags(write=False)
    return BlockMaximaFit(
        loc=float(centre + spread * q_hat[0]), scale=float(spread * q_hat[1]),
        shape=float(q_hat[2]),
        stderr=MappingProxyType({k: float(np.sqrt(cov[i, i]))
                                 for i, k in enumerate(("loc", "scale", "shape"))}),
        covariance=cov, nllh=float(nllh), aic=float(6 + 2 * nllh), gumbel=gumbel,
        confidence=confidence, shape_interval=(float(lower), float(upper)),
        lr_statistic=float(lr), lr_pvalue=float(stats.chi2.sf(lr, 1)),
        reference_shape=float(ref_shape), reference_band=band, reference_statistic=float(ref_stat),
        reference_pvalue=float(stats.chi2.sf(ref_stat, 1)), domain=domain, n_maxima=int(m),
        block_size=block_size, n_dropped=n_dropped, maxima=maxima_out, parent=parent_name,
        gradient_norm=gradient_norm, global_maximum=global_maximum)


def _maxima_of(sample: ArrayLike | None, block_size: int | None,
               maxima: ArrayLike | None) -> tuple[NDArray[np.float64], int | None, int]:
    """The maxima to fit, the block size and the values dropped, checked (one of sample and
    maxima is given)."""
    if sample is not None:
        if block_size is None:
            raise ValueError("block_size is required with sample")
        x = extract_block_maxima(sample, block_size)
        n_dropped = int(np.size(sample) - x.size * int(block_size))
        block_size = int(block_size)
    else:
        x = as_float_array("maxima", maxima)
        if x.ndim != 1:
            raise ValueError(f"maxima must be 1-D, got an array of shape {x.shape}")
        n_dropped = 0
        if block_size is not None:
            try:
                block_size = check_int("block_size", block_size, 1)
            except ValueError:
                raise ValueError(
                    f"block_size must be an integer >= 1, got {block_size!r}") from None
    name = "maxima" if maxima is not None else "sample"
    if x.size < MIN_MAXIMA:
        raise ValueError(f"{name} gives {x.size} maxima; at least {MIN_MAXIMA} are needed")
    if np.all(x == x[0]):
        raise ValueError(f"{name} gives maxima that are all equal ({float(x[0])!r}): "
                         "the scale is zero")
    return x, block_size, n_dropped


def _profiled(xs, xs_sorted, fun, p, f, f_other, p_gum, f_gum, crit):
    """The profile likelihood of the shape about the GEV optimum (p, f) and its interval; a
    profile point above the optimum away from the edges is a second mode: the fit restarts
    from it (keeping the current optimum as a start), at most 3 times. Returns the optimum,
    the best edge value f_other, the profile and the interval's bounds."""
    m = xs.size
    for _ in range(3):
        profile = Profile(xs, xs_sorted, fun)
        profile.solutions[float(p[2])] = (p[:2], f)
        profile.solutions[0.0] = (p_gum, f_gum)
        H_theta = fun(p)[2]
        se_shape = float(np.sqrt(np.linalg.inv(H_theta)[2, 2]))
        step = max(0.5 * se_shape, 1e-3)
        lower = profile_bound(profile, p[2], f, crit, step, -1, SHAPE_FLOOR)
        upper = profile_bound(profile, p[2], f, crit, step, +1, SHAPE_CAP)
        interior = [k for k in profile.solutions if not at_edge(k)]
        edge = [profile.solutions[k][1] for k in profile.solutions if at_edge(k)]
        f_other = min([f_other, *edge])
        s_best = min(interior, key=lambda k: profile.solutions[k][1])
        if profile.solutions[s_best][1] >= f - 1e-7:
            break
        p_new, f_new, f_other_new = fit_gev(
            fun, [np.r_[profile.solutions[s_best][0], s_best], p], f_gum, m)
        if f_new >= f - 1e-8:
            break
        p, f, f_other = p_new, f_new, min(f_other, f_other_new)
    return p, f, f_other, profile, lower, upper


def _covariances(xs, spread, p, p_gum):
    """GEV and Gumbel estimates (loc, scale[, shape]) of the standardised maxima, their
    covariances in the units of the data ((loc, scale, shape) = (c + s mu, s sigma, xi)) and
    the largest gradient component in standard errors."""
    q_hat = np.array([p[0], math.exp(p[1]), p[2]])
    _, g_nat, H = nllh_terms(xs, q_hat[0], q_hat[1], q_hat[2])
    if H is None or np.any(np.linalg.eigvalsh(H) <= 0):
        raise FitError("the observed information of the GEV fit is not positive definite")
    D = np.diag([spread, spread, 1.0])
    cov_std = np.linalg.inv(H)
    cov = D @ cov_std @ D
    q_gum = np.array([p_gum[0], math.exp(p_gum[1])])
    Hg = nllh_terms(xs, q_gum[0], q_gum[1], 0.0)[2]
    if Hg is None or np.any(np.linalg.eigvalsh(Hg[:2, :2]) <= 0):
        raise FitError("the observed information of the Gumbel fit is not positive definite")
    cov_gum = spread**2 * np.linalg.inv(Hg[:2, :2])
    gradient_norm = float(np.max(np.abs(g_nat) * np.sqrt(np.diag(cov_std))))
    return q_hat, q_gum, cov, cov_gum, gradient_norm


def _diagnosis(shape, f, ref_shape, profile, crit):
    """The reference band [min(xi_n, 0), max(xi_n, 0)], the profile-likelihood statistic of
    its nearest point and the domain it gives."""
    band = (min(ref_shape, 0.0), max(ref_shape, 0.0))
    nearest = min(max(shape, band[0]), band[1])
    if nearest == shape:
        ref_stat = 0.0
    elif nearest > SHAPE_FLOOR:
        ref_stat = max(0.0, 2.0 * (profile(nearest) - f))
    else:
        ref_stat = math.inf
    if ref_stat <= crit:
        domain: Domain = "gumbel"
    else:
        domain = "frechet" if shape > ref_shape else "weibull"
    return band, ref_stat, domain
