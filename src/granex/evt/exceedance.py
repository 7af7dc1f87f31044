"""Exceedance of the maximum of n iid draws: S_n(x) = P[max(X_1..X_n) > x] = 1 - F(x)^n.

Computed in logs, without cancellation or underflow, for every finite x and every n >= 1 (up to
1e15 and beyond; non-integer n is the continuous extension ``1 - exp(n ln F)``):

    ln S_n(x) = ln(1 - exp(v)),   v = n ln F(x) <= 0,

with one evaluation of the parent's tail ``T = ln P[X > |x|]`` per point. ``ln F`` is ``T`` on
the left and ``log1p(-e^T)`` on the right; ``ln S`` is ``log1p(-exp(v))`` for ``v < -ln 2``
(the left tail, S_n -> 1) and ``ln(-expm1(v))`` beyond. In the far right tail, where ``e^T``
would be exponentiated away, ``ln S_n = ln n + ln sf(x)`` to double precision: the exact law
decays like ``n sf(x)`` there, not like the Gumbel exponential (see :mod:`granex.evt.asymptotics`).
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
#: above this fraction of points outside the far tail, the gather and scatter no longer save
#: (measured once, 1e6 Gaussian points on idle cores: 0.73x the whole pass at a fraction of
#: 0.5, 0.94-1.06x from 0.7 to 0.95; not a benchmark row)
_NEAR_FRACTION = 0.7
_LN_EXP_MIN = -700.0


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

    With ``T = ln P[X > |x|]`` (one evaluation of the parent's tail per point): in the far
    right tail (``x > 0``, ``ln n + T <= ln 1e-20``) ``ln S = ln n + T`` to double precision
    (``-log1p(-e^T) = e^T`` and ``-expm1(-z) = z`` there); the other points go through
    :func:`_near`, gathered when they are fewer than ``_NEAR_FRACTION`` of the chunk (numpy's
    masked selects are slow on unsorted input; libm's log1p/expm1 are slow on arguments below
    ~1e-20, which the split avoids).
    """
    shape = np.shape(x)
    x = np.atleast_1d(x)
    tail = parent._log_tail(np.abs(x))
    # the far right tail, x > 0 and ln n + T <= ln 1e-20: both clamps below bind and
    # ln S = ln n + T exactly; the dozen passes below run on the other points only (when
    # they are few enough for the gather and scatter to pay)
    with np.errstate(divide="ignore"):
        far_s = np.add(tail, np.log(n))
    near = np.flatnonzero(np.ravel((far_s > _LN_TINY) | (x <= 0)))
    if near.size < _NEAR_FRACTION * far_s.size:
        out = np.ravel(far_s)
        if near.size:
            out[near] = _near(np.ravel(x)[near], np.ravel(tail)[near],
                              n if np.ndim(n) == 0 else np.ravel(n)[near])
        return out.reshape(shape)
    return _near(x, tail, n).reshape(shape)


def _near(x: NDArray[np.float64], tail: NDArray[np.float64],
          n: float | NDArray[np.float64]) -> NDArray[np.float64]:
    """ln S for points given their tail ``T`` (any shape; ``x``, ``T`` and ``n`` broadcast).

    ``v = n ln F``: ``n T`` for ``x <= 0``; ``n log1p(-e^T)`` for ``x > 0``, or
    ``-exp(ln n + T)`` where ``T <= ln 1e-20`` (there ``log1p(-e^T) = -e^T`` exactly, and
    ``e^T`` alone may underflow). ``ln S = log1p(-exp(v))`` for ``v < -ln 2`` (S -> 1),
    ``ln(-expm1(v))`` beyond, ``ln n + T`` where that is below ln 1e-20 (``S = n sf`` to double
    precision); ``exp(v)`` is taken as 0 below ``v = -700`` (``ln S`` is then
    within 1e-304 of 0, and libm's exp is slow where it underflows).
    """
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        v = np.exp(tail)
        np.negative(v, out=v)
        np.log1p(v, out=v)
        np.multiply(v, n, out=v)
        tiny = np.flatnonzero(np.ravel((tail <= _LN_TINY) & (x > 0)))
        if tiny.size:
            far = np.ravel(np.broadcast_to(tail + np.log(n), v.shape))[tiny]
            np.ravel(v)[tiny] = -np.exp(far)
        left = np.flatnonzero(np.ravel(x <= 0))
        if left.size:
            nl = n if np.ndim(n) == 0 else np.ravel(np.broadcast_to(n, v.shape))[left]
            np.ravel(v)[left] = nl * np.ravel(tail)[left]
        out = np.maximum(v, _LN_EXP_MIN)
        np.exp(out, out=out)
        np.copyto(out, 0.0, where=v < _LN_EXP_MIN)
        np.negative(out, out=out)
        np.log1p(out, out=out)
        small = np.flatnonzero(np.ravel(v >= -LN2))
        if small.size:
            vs = np.ravel(v)[small]
            np.ravel(out)[small] = np.log(-np.expm1(vs))
        if tiny.size:  # the far tail (v may underflow): ln S = ln n + T
            deep = far <= _LN_TINY
            np.ravel(out)[tiny[deep]] = far[deep]
    return out


def exceedance(x: ArrayLike, n: ArrayLike, parent: Parent | None = None
               ) -> NDArray[np.float64] | float:
    """``P[max of n iid draws > x] = 1 - F(x)^n`` (underflows to 0 in the far tail).

    Same arguments as :func:`log_exceedance`; use that one when S_n is below ~1e-300.
    """
    return scalar_or_array(np.exp(np.asarray(log_exceedance(x, n, parent))), x, n)
