"""Exceedance of the maximum of n iid draws: S_n(x) = P[max(X_1..X_n) > x] = 1 - F(x)^n.

Computed in logs, without cancellation or underflow, for every finite x and every n >= 1 (up to
1e15 and beyond; non-integer n is the continuous extension ``1 - exp(n ln F)``):

    ln S_n(x) = ln(1 - exp(-z)),   z = -n ln F(x) = exp(w),   w = ln n + ln(-ln F(x)),

with one evaluation of the parent's tail ``T = ln P[X > |x|]`` per point. ``ln(-ln F)`` is
``ln(-T)`` on the left and ``T + ln(-log1p(-e^T)/e^T)`` on the right, so a tiny sf is never
exponentiated away; ``ln S`` is ``w + ln(-expm1(-z)/z)`` for ``z <= ln 2`` and
``log1p(-exp(-z))`` beyond (the left tail, S_n -> 1). In the far right tail this is
``ln S_n = ln n + ln sf(x)`` to double precision: the exact law decays like ``n sf(x)`` there,
not like the Gumbel exponential (see :mod:`granex.evt.asymptotics`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex._validation import as_float_array, broadcast_together, scalar_or_array
from granex.evt.parents import Gaussian, Parent, check_parent

__all__ = ["exceedance", "log_exceedance"]

LN2 = math.log(2.0)
#: points per chunk of the vectorised core (a few arrays of this size fit in the L2 cache)
_CHUNK = 16384
#: ln 1e-20: below e^this, log1p(-v) = -v and expm1(-v) = -v in double precision
_LN_TINY = math.log(1e-20)


def check_n(n: ArrayLike) -> NDArray[np.float64]:
    arr = as_float_array("n", n)
    bad = arr < 1
    if bad.any():
        got = arr[bad].ravel()[:3].tolist()
        raise ValueError(f"n must be >= 1 (the number of draws), got {got!r}")
    return arr


def log_exceedance(x: ArrayLike, n: ArrayLike, parent: Parent | None = None
                   ) -> NDArray[np.float64] | float:
    """``ln P[max of n iid draws > x] = ln(1 - F(x)^n)``, finite for every finite ``x``.

    Parameters
    ----------
    x : array_like
        Threshold, in units of the parent's standard deviation (dimensionless). ``+inf`` gives
        ``-inf`` and ``-inf`` gives 0; NaN is rejected.
    n : array_like
        Number of draws, >= 1 (finite; non-integer values are the continuous extension).
        Broadcast with ``x``.
    parent : Parent, optional
        The parent law (default :class:`~granex.evt.Gaussian`).

    Returns
    -------
    ndarray or float
        ``ln S_n(x)`` with the broadcast shape of ``x`` and ``n``; a float when both are scalars.
        Accuracy against mpmath (x from -10 to 1e5, n from 1 to 1e15, the registered parents):
        relative error of ``ln S`` below 1e-14 where ``|ln S| >= 1``, absolute below 1e-14
        where ``|ln S| < 1``.

    Examples
    --------
    >>> from granex import evt
    >>> round(evt.log_exceedance(10.0, 1e3, evt.Gaussian()), 6)  # ln(n sf(10))
    -46.32353
    >>> evt.log_exceedance(1e3, 1e15, evt.StretchedExponential(4.0)) < -1e11  # no underflow
    True
    """
    parent = Gaussian() if parent is None else check_parent(parent)
    xa = as_float_array("x", x, allow_inf=True)
    na = check_n(n)
    if na.ndim == 0:
        nn: float | NDArray[np.float64] = float(na)
    else:
        xa, nn = broadcast_together(x=xa, n=na)
    return scalar_or_array(_chunked(parent, xa, nn), x, n)


def _chunked(parent: Parent, x: NDArray[np.float64],
             n: float | NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`_log_exceedance` over cache-sized chunks of the flattened input.

    The core makes a dozen passes over its arrays; chunks that stay in the CPU cache make
    those passes cheap compared with one pass over a large array in memory.
    """
    if x.size <= _CHUNK:
        return _log_exceedance(parent, x, n)
    xf = np.ravel(x)
    nf = n if np.ndim(n) == 0 else np.ravel(n)
    out = np.empty(xf.shape, dtype=np.float64)
    for start in range(0, xf.size, _CHUNK):
        sl = slice(start, start + _CHUNK)
        out[sl] = _log_exceedance(parent, xf[sl], nf if np.ndim(nf) == 0 else nf[sl])
    return out.reshape(x.shape)


def _log_exceedance(parent: Parent, x: NDArray[np.float64],
                    n: float | NDArray[np.float64]) -> NDArray[np.float64]:
    """Core of :func:`log_exceedance` on validated, broadcast input.

    With ``T = ln P[X > |x|]`` (one evaluation of the parent's tail per point):

    * ``u = ln(-ln F)``: ``ln(-T)`` for ``x <= 0``; ``T + ln(-log1p(-e^T) / e^T)`` for ``x > 0``,
      the correction evaluated at ``max(e^T, 1e-20)`` (below, it is ``e^T / 2 < 5e-21``:
      ``ln(-ln F) = T`` to double precision, however small the sf);
    * ``w = ln n + u``, ``z = e^w``, and ``ln S = w + ln(-expm1(-z) / z)`` for ``z <= ln 2``
      (``z`` again clamped at 1e-20: this is the far tail ``S = n sf``),
      ``ln S = log1p(-exp(-z))`` beyond.

    Written branch-free (clamps instead of masks) where it can be: numpy's masked selects
    are slow on unsorted input, and libm's log1p/expm1 are slow on arguments below ~1e-20.
    """
    shape = np.shape(x)
    x = np.atleast_1d(x)
    tail = parent._log_tail(np.abs(x))
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        # right side: u = T + ln(-log1p(-e) / e), e = max(sf, 1e-20)
        e = np.maximum(tail, _LN_TINY)
        np.exp(e, out=e)
        u = np.negative(e)
        np.log1p(u, out=u)
        np.divide(u, e, out=u)
        np.negative(u, out=u)
        np.log(u, out=u)
        np.add(u, tail, out=u)
        left = np.flatnonzero(np.ravel(x <= 0))
        if left.size:
            np.ravel(u)[left] = np.log(-np.ravel(tail)[left])
        w = np.add(u, np.log(n), out=u)
        # ln S = w + ln(-expm1(-z)/z), z = max(e^w, 1e-20)
        z = np.maximum(w, _LN_TINY)
        np.exp(z, out=z)
        out = np.negative(z)
        np.expm1(out, out=out)
        np.divide(out, z, out=out)
        np.negative(out, out=out)
        np.log(out, out=out)
        np.add(out, w, out=out)
        # z > ln 2 (S -> 1, the left tail): log1p(-exp(n ln F)) on those points only, with
        # n ln F recomputed directly (exp(w) would add |z| ulps of rounding)
        big = np.flatnonzero(np.ravel(z) > LN2)
        if big.size:
            tb = np.ravel(tail)[big]
            lnf = np.where(np.ravel(x)[big] <= 0, tb, np.log1p(-np.exp(tb)))
            nb = n if np.ndim(n) == 0 else np.ravel(n)[big]
            np.ravel(out)[big] = np.log1p(-np.exp(nb * lnf))
    return out.reshape(shape)


def exceedance(x: ArrayLike, n: ArrayLike, parent: Parent | None = None
               ) -> NDArray[np.float64] | float:
    """``P[max of n iid draws > x] = 1 - F(x)^n`` (underflows to 0 in the far tail).

    Same arguments as :func:`log_exceedance`; use that one when S_n is below ~1e-300.
    """
    return scalar_or_array(np.exp(np.asarray(log_exceedance(x, n, parent))), x, n)
