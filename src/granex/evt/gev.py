"""The generalised extreme-value (GEV) distribution, in logs, stable through shape = 0.

Convention (used everywhere in granex): with ``z = (x - loc) / scale``,

    F(x) = exp(-t(x)),   t(x) = (1 + shape z)^(-1/shape)    (shape != 0)
                         t(x) = exp(-z)                        (shape = 0, Gumbel)

on the support ``1 + shape z > 0``. ``shape > 0`` is the heavy-tailed (Frechet) case with a lower
endpoint ``loc - scale/shape``; ``shape < 0`` the bounded (reversed Weibull) case with an upper
endpoint ``loc - scale/shape``. :data:`scipy.stats.genextreme` uses the opposite sign,
``c = -shape``.

The shape = 0 limit is taken without branching: every ``log1p(u)/u`` (``u = shape z``) and
its derivative is evaluated by its Taylor series for ``|u|`` small, so the functions are smooth
and accurate to a few ulp at shape = 0, 1e-300 or 1e-3 alike.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex._validation import as_float_array, check_positive, check_scalar, scalar_or_array
from granex.evt._special import log1mexp

__all__ = [
    "gev_logpdf",
    "gev_logcdf",
    "gev_logsf",
    "gev_pdf",
    "gev_cdf",
    "gev_sf",
    "gev_ppf",
    "gev_isf",
    "gev_rvs",
    "gev_nllh",
    "gev_return_level",
]

#: below this |u| the series of log1p(u)/u (4 terms) is used: truncation error u^4/5 < 1e-17
_SERIES_R = 1e-4


def _log1p_ratio(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """``log1p(u) / u`` for ``u > -1``, equal to 1 at ``u = 0``."""
    small = np.abs(u) < _SERIES_R
    us = np.where(small, u, 0.0)
    series = 1.0 + us * (-0.5 + us * (1.0 / 3.0 - 0.25 * us))
    ul = np.where(small, 1.0, u)
    return np.where(small, series, np.log1p(ul) / ul)


def _series_where_small(u, coefficients, direct, radius):
    """``sum_j c_j u^j`` where ``|u| < radius`` and ``direct(u)`` elsewhere."""
    out = np.empty_like(u)
    small = np.abs(u) < radius
    us = u[small]
    acc = np.zeros_like(us)
    for c in coefficients[::-1]:
        acc = acc * us + c
    out[small] = acc
    big = ~small
    out[big] = direct(u[big])
    return out


#: coefficients of q(u) = sum_j (-1)^(j+1) (j+1)/(j+2) u^j (used for |u| < 0.1: 22 terms
#: leave < 1e-20) and of s(u) = sum_j (-1)^j (j+1)(j+2)/(j+3) u^j (|u| < 0.4: 56 terms
#: leave < 1e-20); beyond, the direct formulas lose about eps/|u| resp. eps/u^2 < 2e-15
_Q_COEFFS = tuple((-1.0) ** (j + 1) * (j + 1.0) / (j + 2.0) for j in range(22))
_S_COEFFS = tuple((-1.0) ** j * (j + 1.0) * (j + 2.0) / (j + 3.0) for j in range(56))


def _q_direct(u):
    return (1.0 / (1.0 + u) - np.log1p(u) / u) / u


def _log1p_ratio_derivative(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """``q(u) = (1/(1+u) - log1p(u)/u) / u`` for ``u > -1``, equal to -1/2 at ``u = 0``.

    ``d/dshape [log1p(shape z)/shape] = z^2 q(shape z)``. The direct formula loses about
    ``eps/|u|`` to cancellation, hence the series near 0.
    """
    return _series_where_small(np.asarray(u, dtype=np.float64), _Q_COEFFS, _q_direct, 0.1)


def _log1p_ratio_second_derivative(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """``s(u)`` with ``d^2/dshape^2 [log1p(shape z)/shape] = z^3 s(shape z)``; s(0) = 2/3.

    ``s(u) = -(1/(1+u)^2 + 2 q(u)) / u``; the direct formula loses about ``eps/u^2``, hence
    the series for ``|u| < 0.4``.
    """
    return _series_where_small(np.asarray(u, dtype=np.float64), _S_COEFFS,
                               lambda v: -(1.0 / (1.0 + v) ** 2 + 2.0 * _q_direct(v)) / v,
                               0.4)


def expm1_ratio(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """``expm1(u) / u``, equal to 1 at ``u = 0``."""
    small = np.abs(u) < _SERIES_R
    us = np.where(small, u, 0.0)
    series = 1.0 + us * (0.5 + us * (1.0 / 6.0 + us / 24.0))
    ul = np.where(small, 1.0, u)
    return np.where(small, series, np.expm1(ul) / ul)


#: d/du [expm1(u)/u] = sum_{j>=0} (j+1) u^j / (j+2)!; at |u| < 0.5, 20 terms leave < 1e-23
_E_COEFFS = tuple((j + 1.0) / math.factorial(j + 2) for j in range(20))


def _expm1_ratio_derivative(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """``d/du [expm1(u)/u] = (u e^u - expm1(u)) / u^2``, equal to 1/2 at ``u = 0``.

    The direct formula loses about ``eps/u^2``, hence the series for ``|u| < 0.5``.
    """
    def direct(v):
        with np.errstate(over="ignore", invalid="ignore"):
            return (v * np.exp(v) - np.expm1(v)) / (v * v)

    return _series_where_small(np.asarray(u, dtype=np.float64), _E_COEFFS, direct, 0.5)


def _prepare(x, loc, scale, shape, xname: str = "x"):
    x = as_float_array(xname, x, allow_inf=True)
    loc = as_float_array("loc", loc)
    scale = check_positive("scale", scale)
    shape = as_float_array("shape", shape)
    return np.broadcast_arrays(x, loc, scale, shape)


def _log_t(x, loc, scale, shape):
    """``ln t(x) = -log1p(shape z)/shape`` and the support mask, for finite x.

    Outside the (open) support ``ln t`` is +inf below a lower endpoint (shape > 0) and -inf
    above an upper endpoint (shape < 0).
    """
    z = (x - loc) / scale
    u = shape * z
    inside = u > -1.0
    ui = np.where(inside, u, 0.0)
    log_t = -z * _log1p_ratio(ui)
    log_t = np.where(inside, log_t, np.where(shape > 0, np.inf, -np.inf))
    return z, ui, log_t, inside


def gev_logcdf(x: ArrayLike, loc: ArrayLike = 0.0, scale: ArrayLike = 1.0,
               shape: ArrayLike = 0.0):
    """Log of the GEV distribution function, ``ln F(x) = -t(x)``.

    Parameters
    ----------
    x : array_like
        Points, any shape (broadcast with the parameters); +-inf allowed.
    loc, scale, shape : array_like
        Location, scale (> 0) and shape (``xi > 0`` heavy tail; scipy's ``c = -xi``), in the
        units of ``x`` (shape dimensionless).

    Returns
    -------
    float or ndarray
        ``ln F(x)`` in [-inf, 0]; -inf below a lower endpoint, 0 above an upper one.
    """
    xb, lb, sb, kb = _prepare(x, loc, scale, shape)
    finite = np.isfinite(xb)
    _, _, log_t, _ = _log_t(np.where(finite, xb, lb), lb, sb, kb)
    with np.errstate(over="ignore"):
        out = -np.exp(log_t)
    out = np.where(finite, out, np.where(xb > 0, 0.0, -np.inf))
    return scalar_or_array(out, x, loc, scale, shape)


def gev_logsf(x: ArrayLike, loc: ArrayLike = 0.0, scale: ArrayLike = 1.0,
              shape: ArrayLike = 0.0):
    """Log of the GEV survival function, ``ln(1 - exp(-t(x)))``, accurate far into the tail.

    Parameters and broadcasting as :func:`gev_logcdf`. Returns values in [-inf, 0]; in the
    upper tail ``ln S ~ ln t(x)`` without underflow.
    """
    xb, lb, sb, kb = _prepare(x, loc, scale, shape)
    finite = np.isfinite(xb)
    _, _, log_t, _ = _log_t(np.where(finite, xb, lb), lb, sb, kb)
    with np.errstate(over="ignore"):
        t = np.exp(log_t)
    # for t < 1e-8, 1 - exp(-t) = t (1 - t/2 + ...) is best taken in logs directly
    tiny = t < 1e-8
    with np.errstate(divide="ignore"):
        out = np.where(tiny, log_t + np.log1p(-0.5 * np.where(tiny, t, 0.0)),
                       log1mexp(np.where(tiny, 1.0, t)))
    out = np.where(finite, out, np.where(xb > 0, -np.inf, 0.0))
    return scalar_or_array(out, x, loc, scale, shape)


def gev_logpdf(x: ArrayLike, loc: ArrayLike = 0.0, scale: ArrayLike = 1.0,
               shape: ArrayLike = 0.0):
    """Log of the GEV density, ``-ln scale - (1 + shape) ln(1 + shape z)/shape - t(x)``.

    Parameters and broadcasting as :func:`gev_logcdf`. -inf outside the open support.
    """
    xb, lb, sb, kb = _prepare(x, loc, scale, shape)
    finite = np.isfinite(xb)
    z, _, log_t, inside = _log_t(np.where(finite, xb, lb), lb, sb, kb)
    lt = np.where(inside, log_t, 0.0)
    with np.errstate(over="ignore"):
        out = -np.log(sb) + (1.0 + kb) * lt - np.exp(lt)
    out = np.where(inside & finite, out, -np.inf)
    return scalar_or_array(out, x, loc, scale, shape)


def gev_pdf(x: ArrayLike, loc: ArrayLike = 0.0, scale: ArrayLike = 1.0, shape: ArrayLike = 0.0):
    """GEV density, ``exp(gev_logpdf(...))``."""
    return np.exp(gev_logpdf(x, loc, scale, shape))


def gev_cdf(x: ArrayLike, loc: ArrayLike = 0.0, scale: ArrayLike = 1.0, shape: ArrayLike = 0.0):
    """GEV distribution function, ``exp(gev_logcdf(...))``."""
    return np.exp(gev_logcdf(x, loc, scale, shape))


def gev_sf(x: ArrayLike, loc: ArrayLike = 0.0, scale: ArrayLike = 1.0, shape: ArrayLike = 0.0):
    """GEV survival function, ``exp(gev_logsf(...))``."""
    return np.exp(gev_logsf(x, loc, scale, shape))


def _quantile_from_log_y(log_y, loc, scale, shape):
    """``x`` with ``t(x) = y``: ``loc + scale (y^-shape - 1)/shape``.

    Written ``loc - scale ln(y) E(-shape ln y)`` with ``E(u) = expm1(u)/u`` (smooth at 0).
    """
    u = -shape * log_y
    with np.errstate(over="ignore", invalid="ignore"):
        return loc - scale * log_y * expm1_ratio(u)


def gev_ppf(q: ArrayLike, loc: ArrayLike = 0.0, scale: ArrayLike = 1.0, shape: ArrayLike = 0.0):
    """GEV quantile function: the ``x`` with ``F(x) = q``.

    Parameters
    ----------
    q : array_like
        Probabilities in [0, 1]; 0 and 1 give the endpoints (finite or infinite).
    loc, scale, shape : array_like
        As :func:`gev_logcdf`.
    """
    qb, lb, sb, kb = _prepare(q, loc, scale, shape, xname="q")
    if np.any((qb < 0) | (qb > 1)):
        raise ValueError("q must lie in [0, 1]")
    # y = t(x) = -ln q
    with np.errstate(divide="ignore"):
        log_y = np.log(-np.log(qb))
    out = _finite_or_endpoint(log_y, lb, sb, kb)
    return scalar_or_array(out, q, loc, scale, shape)


def gev_isf(p: ArrayLike, loc: ArrayLike = 0.0, scale: ArrayLike = 1.0, shape: ArrayLike = 0.0):
    """GEV inverse survival function: the ``x`` with ``1 - F(x) = p``, accurate for tiny ``p``.

    ``p`` in [0, 1]; ``t(x) = -ln(1 - p) = -log1p(-p)``.
    """
    pb, lb, sb, kb = _prepare(p, loc, scale, shape, xname="p")
    if np.any((pb < 0) | (pb > 1)):
        raise ValueError("p must lie in [0, 1]")
    with np.errstate(divide="ignore"):
        log_y = np.log(-np.log1p(-pb))
    out = _finite_or_endpoint(log_y, lb, sb, kb)
    return scalar_or_array(out, p, loc, scale, shape)


def _finite_or_endpoint(log_y, loc, scale, shape):
    finite = np.isfinite(log_y)
    x = _quantile_from_log_y(np.where(finite, log_y, 0.0), loc, scale, shape)
    # log_y = +inf is q = 0 (lower end), log_y = -inf is q = 1 (upper end)
    # a subnormal shape puts the endpoint at an honest +-inf
    with np.errstate(divide="ignore", over="ignore"):
        endpoint = loc - scale / shape
    lower = np.where(shape > 0, endpoint, -np.inf)
    upper = np.where(shape < 0, endpoint, np.inf)
    return np.where(finite, x, np.where(log_y > 0, lower, upper))


def gev_rvs(loc: float, scale: float, shape: float, size, rng: np.random.Generator):
    """Draw GEV variates by inversion, ``x = gev_isf(U)`` with ``U`` uniform on (0, 1).

    Parameters
    ----------
    loc, scale, shape : float
        GEV parameters (shape convention as :func:`gev_logcdf`).
    size : int or tuple of int
        Output shape.
    rng : numpy.random.Generator
        Source of randomness, e.g. ``np.random.default_rng(seed)``.
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    check_positive("scale", scale)
    as_float_array("loc", loc)
    as_float_array("shape", shape)
    # y = t(X) = -ln F(X) is standard exponential: inverting t keeps both tails exact
    with np.errstate(divide="ignore"):
        log_y = np.log(rng.standard_exponential(size))
    return _quantile_from_log_y(log_y, loc, scale, shape)


def gev_nllh(maxima: ArrayLike, loc: float, scale: float, shape: float) -> float:
    """Negative log-likelihood of a sample of maxima under a GEV; +inf off the support.

    Parameters
    ----------
    maxima : array_like, shape (m,)
        Observed block maxima.
    loc, scale, shape : float
        GEV parameters; ``scale`` > 0.
    """
    x = as_float_array("maxima", maxima).ravel()
    check_positive("scale", scale)
    return float(_nllh_and_grad(x, float(loc), float(scale), float(shape), grad=False)[0])


def _nllh_and_grad(x: NDArray[np.float64], loc: float, scale: float, shape: float,
                   grad: bool = True):
    """Negative log-likelihood and its gradient in (loc, scale, shape); see :func:`nllh_terms`.

    Returns ``(inf, None)`` off the support.
    """
    f, g, _ = nllh_terms(x, loc, scale, shape, order=1 if grad else 0)
    return f, g


def nllh_terms(x: NDArray[np.float64], loc: float, scale: float, shape: float,
                order: int = 2):
    """Negative log-likelihood with its analytic gradient and Hessian in (loc, scale, shape).

    With ``z = (x - loc)/scale``, ``w = 1 + shape z``, ``L = log1p(shape z)/shape``,
    ``t = exp(-L)`` and ``A = 1 + shape - t``, each observation contributes
    ``l = ln scale + (1 + shape) L + t``, so that, for parameters a, b,

        dl/da      = [a = scale]/scale + A L_a + [a = shape] L
        d2l/da db  = -[a = b = scale]/scale^2 + t L_a L_b + A L_ab
                     + [b = shape] L_a + [a = shape] L_b

    with ``L_z = 1/w``, ``L_zz = -shape/w^2``, ``L_z,shape = -z/w^2``,
    ``L_shape = z^2 q(shape z)``, ``L_shape,shape = z^3 s(shape z)`` (series near 0) and
    ``z_loc = -1/scale``, ``z_scale = -z/scale``, ``z_loc,scale = 1/scale^2``,
    ``z_scale,scale = 2 z/scale^2``.

    Parameters
    ----------
    order : {0, 1, 2}
        0: value only; 1: and gradient; 2: and Hessian.

    Returns
    -------
    (f, g, H)
        ``f`` float (+inf off the support, where the data have zero likelihood); ``g`` shape
        (3,) and ``H`` shape (3, 3), or None when not asked for or not finite.
    """
    z = (x - loc) / scale
    u = shape * z
    if not np.all(u > -1.0) or not scale > 0:
        return np.inf, None, None
    L = z * _log1p_ratio(u)
    if np.any(-L > 700.0):
        # t overflows: the likelihood is zero to double precision there
        return np.inf, None, None
    t = np.exp(-L)
    nllh = x.size * np.log(scale) + (1.0 + shape) * L.sum() + t.sum()
    if order == 0:
        return nllh, None, None
    A = 1.0 + shape - t
    w = 1.0 + u
    with np.errstate(over="ignore", invalid="ignore"):
        Lz = 1.0 / w
        z_loc = -1.0 / scale
        z_scale = -z / scale
        q = _log1p_ratio_derivative(u)
        L1 = [Lz * z_loc, Lz * z_scale, z * z * q]
        g = np.array([np.sum(A * L1[0]), x.size / scale + np.sum(A * L1[1]),
                      np.sum(A * L1[2] + L)])
        if not np.all(np.isfinite(g)):
            # so far from the data that the gradient overflows: treat as off the support
            return np.inf, None, None
        if order == 1:
            return nllh, g, None
        Lzz = -shape * Lz * Lz
        Lzk = -z * Lz * Lz
        L2 = np.empty((3, 3), dtype=object)
        L2[0][0] = Lzz * z_loc * z_loc
        L2[0][1] = Lzz * z_loc * z_scale + Lz / scale / scale
        L2[1][1] = Lzz * z_scale * z_scale + Lz * 2.0 * z / scale / scale
        L2[0][2] = Lzk * z_loc
        L2[1][2] = Lzk * z_scale
        L2[2][2] = z**3 * _log1p_ratio_second_derivative(u)
        H = np.empty((3, 3))
        for a in range(3):
            for b in range(a, 3):
                term = t * L1[a] * L1[b] + A * L2[a][b]
                if b == 2:
                    term = term + L1[a]
                if a == 2:
                    term = term + L1[b]
                H[a, b] = H[b, a] = np.sum(term)
        H[1, 1] -= x.size / scale / scale
    if not np.all(np.isfinite(H)):
        return nllh, g, None
    return nllh, g, H


def gev_return_level(period: ArrayLike, loc: float, scale: float, shape: float,
                     covariance: ArrayLike | None = None):
    """Return level of a GEV: the level exceeded once per ``period`` blocks on average.

    ``z_T = gev_isf(1/period)``. With a (3, 3) ``covariance`` of (loc, scale, shape) the
    delta-method standard error ``sqrt(g^T C g)`` is returned too, ``g = dz_T/d(loc, scale,
    shape)`` computed analytically (stable through shape = 0).

    Parameters
    ----------
    period : array_like
        Return periods in blocks, > 1.
    loc, scale, shape : float
        GEV parameters.
    covariance : array_like of shape (3, 3), optional
        Covariance of the estimates in the order (loc, scale, shape).

    Returns
    -------
    level : float or ndarray
        Same shape as ``period``.
    stderr : float or ndarray
        Only when ``covariance`` is given.
    """
    T = as_float_array("period", period)
    if np.any(T <= 1):
        raise ValueError(f"period must be > 1 (in blocks), got min {float(np.min(T))!r}")
    loc = check_scalar("loc", loc)
    scale = check_scalar("scale", scale, positive=True)
    shape = check_scalar("shape", shape)
    log_y = np.log(-np.log1p(-1.0 / T))
    u = -shape * log_y
    level = loc - scale * log_y * expm1_ratio(u)
    if covariance is None:
        return scalar_or_array(level, period)
    cov = as_float_array("covariance", covariance)
    if cov.shape != (3, 3):
        raise ValueError(f"covariance must have shape (3, 3), got {cov.shape}")
    g = np.stack([np.ones_like(level), -log_y * expm1_ratio(u),
                  scale * log_y * log_y * _expm1_ratio_derivative(u)])
    var = np.einsum("i...,ij,j...->...", g, cov, g)
    stderr = np.sqrt(np.maximum(var, 0.0))
    return scalar_or_array(level, period), scalar_or_array(stderr, period)
