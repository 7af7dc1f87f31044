"""The base class :class:`Parent`: a symmetric parent law of zero mean and unit variance.

A subclass supplies only the log of its upper tail, ``ln P[X > t]`` for ``t >= 0``, and the
inverse of that tail; :class:`Parent` builds ``logsf``, ``logcdf``, ``ppf``, ``isf`` and
``log_isf`` from them with one tail evaluation per point and no cancellation (the far side comes
from ``log1p(-exp(tail))``). The families are in :mod:`granex.evt.parents`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex._validation import as_float_array, scalar_or_array

__all__ = ["Parent"]

LN2 = math.log(2.0)


@dataclass(frozen=True)
class Parent:
    """Base class: a symmetric parent law with zero mean and unit variance.

    Subclasses implement ``_log_tail(t)`` = ln P[X > t] for ``t >= 0``, ``_tail_inverse(lq)``
    (the ``t >= 0`` with ``_log_tail(t) = lq`` for ``lq <= ln 1/2``), ``_logpdf``,
    ``_dlogpdf`` (the derivative of the log-density in x) and ``_rvs``, all on float64 arrays
    of at least one dimension. The public methods are vectorised: array-like in, array of the
    same shape out (a Python float when the input was a scalar).
    """

    #: registry key of the parent
    name: ClassVar[str] = "parent"
    #: domain of attraction of the maxima: "gumbel" (tails faster than any power law) or
    #: "frechet" (power-law tails)
    domain: ClassVar[Literal["gumbel", "frechet"]] = "gumbel"

    @property
    def params(self) -> dict[str, float]:
        """Shape parameters, as keyword arguments of the constructor."""
        return {}

    # --- to be supplied by subclasses -------------------------------------------------------
    def _log_tail(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        raise NotImplementedError

    def _tail_inverse(self, lq: NDArray[np.float64]) -> NDArray[np.float64]:
        raise NotImplementedError

    def _logpdf(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        raise NotImplementedError

    def _dlogpdf(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        raise NotImplementedError

    def _rvs(self, size, rng: np.random.Generator) -> NDArray[np.float64]:
        raise NotImplementedError

    # --- shared machinery ------------------------------------------------------------------
    def _both_tails(self, x: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        """``(ln min(F, sf), ln max(F, sf))`` at ``x`` from a single tail evaluation."""
        # subclasses index into their argument: hand them at least one dimension
        small = self._log_tail(np.atleast_1d(np.abs(x))).reshape(np.shape(x))
        with np.errstate(divide="ignore"):
            large = np.log1p(-np.exp(small))
        return small, large

    def _log_sf_cdf(self, x: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        small, large = self._both_tails(x)
        right = x >= 0
        return np.where(right, small, large), np.where(right, large, small)

    def log_neg_logcdf(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """``ln(-ln F(x))``, finite wherever ``F(x) < 1`` in exact arithmetic.

        In the right tail ``-ln F = -log1p(-sf)`` is evaluated from ``ln sf`` without
        exponentiating it when it is tiny: ``ln(-log1p(-e^s)) = s + log1p(e^s/2 + ...)``.
        This is the quantity :func:`granex.evt.log_exceedance` is built on.

        Parameters
        ----------
        x : array_like
            Points (dimensionless, in units of the standard deviation); ``+-inf`` allowed.

        Returns
        -------
        ndarray or float
            Same shape as ``x``; ``-inf`` at ``x = +inf``, ``+inf`` at ``x = -inf``.
        """
        xa = as_float_array("x", x, allow_inf=True)
        return scalar_or_array(self._log_neg_logcdf(xa), x)

    def _log_neg_logcdf(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        small, large = self._both_tails(x)
        with np.errstate(divide="ignore", invalid="ignore"):
            # right side: -lnF = -log1p(-e^s); for s < -30 the series s + e^s/2 is exact to
            # double precision (next term e^{2s}/6 relative) and never underflows
            right = np.where(small < -30.0, small + 0.5 * np.exp(small), np.log(-large))
            left = np.log(-small)
        return np.where(x > 0, right, left)

    def logsf(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """``ln P[X > x]``, accurate to the far right tail (``-inf`` only at ``x = +inf``)."""
        xa = as_float_array("x", x, allow_inf=True)
        return scalar_or_array(self._log_sf_cdf(xa)[0], x)

    def logcdf(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """``ln P[X <= x]``, accurate to the far left tail (``-inf`` only at ``x = -inf``)."""
        xa = as_float_array("x", x, allow_inf=True)
        return scalar_or_array(self._log_sf_cdf(xa)[1], x)

    def sf(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """``P[X > x]`` (underflows to 0 in the far tail; use :meth:`logsf` there)."""
        xa = as_float_array("x", x, allow_inf=True)
        return scalar_or_array(np.exp(self._log_sf_cdf(xa)[0]), x)

    def cdf(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """``P[X <= x]``."""
        xa = as_float_array("x", x, allow_inf=True)
        return scalar_or_array(np.exp(self._log_sf_cdf(xa)[1]), x)

    def logpdf(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """Log of the probability density at ``x`` (``-inf`` at ``+-inf``)."""
        xa = as_float_array("x", x, allow_inf=True)
        return scalar_or_array(self._logpdf(np.atleast_1d(xa)).reshape(xa.shape), x)

    def pdf(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """Probability density at ``x``."""
        xa = as_float_array("x", x, allow_inf=True)
        return scalar_or_array(np.exp(self._logpdf(np.atleast_1d(xa))).reshape(xa.shape), x)

    def dlogpdf(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """Derivative of :meth:`logpdf` with respect to ``x`` (finite ``x``)."""
        xa = as_float_array("x", x)
        return scalar_or_array(self._dlogpdf(np.atleast_1d(xa)).reshape(xa.shape), x)

    def _inverse_from_log(self, lq_right: NDArray, lq_left: NDArray,
                          right: NDArray) -> NDArray[np.float64]:
        """x >= 0 with ln sf = lq_right where ``right``, else x <= 0 with ln F = lq_left."""
        lq = np.where(right, lq_right, lq_left)
        lq = np.minimum(lq, -LN2)  # rounding guard at q = 1/2
        t = self._polish(np.atleast_1d(lq), self._tail_inverse(np.atleast_1d(lq)))
        t = t.reshape(np.shape(lq))
        return np.where(right, t, -t)

    def _polish(self, lq: NDArray, t: NDArray) -> NDArray:
        """One Newton step on ``ln sf(t) = lq`` (kept only where it lowers the residual).

        The step is ``(ln sf(t) - lq) * sf(t)/f(t)``: the inverses of scipy (ndtri_exp,
        gammainccinv, stdtrit) are good to ~1e-13 relative in the far tail, this brings the
        residual to rounding level.
        """
        ok = np.isfinite(t) & (t > 0)
        if not ok.any():
            return t
        tt = t[ok]
        tail0 = self._log_tail(tt)
        res0 = tail0 - lq[ok]
        with np.errstate(over="ignore", invalid="ignore"):
            step = res0 * np.exp(tail0 - self._logpdf(tt))
            t1 = tt + step
            good = np.isfinite(t1) & (t1 > 0)
            t1 = np.where(good, t1, tt)
            res1 = self._log_tail(t1) - lq[ok]
            better = np.abs(res1) < np.abs(res0)
        out = t.copy()
        out[ok] = np.where(better, t1, tt)
        return out

    def log_isf(self, log_q: ArrayLike) -> NDArray[np.float64] | float:
        """The ``x`` with ``logsf(x) = log_q``: the threshold exceeded with probability e^log_q.

        Parameters
        ----------
        log_q : array_like
            Log of the tail probability, ``<= 0``; valid down to -1e5 and far beyond
            (``-inf`` gives ``+inf``, 0 gives ``-inf``).

        Returns
        -------
        ndarray or float
            Same shape as ``log_q``.
        """
        lq = as_float_array("log_q", log_q, allow_inf=True)
        if (lq > 0).any():
            raise ValueError(f"log_q must be <= 0 (a log-probability), got max {lq.max()!r}")
        right = lq <= -LN2
        with np.errstate(divide="ignore"):
            other = np.log(-np.expm1(lq))  # ln(1 - q), used on the left half only
        return scalar_or_array(self._inverse_from_log(lq, other, right), log_q)

    def isf(self, q: ArrayLike) -> NDArray[np.float64] | float:
        """Inverse survival function: the ``x`` with ``sf(x) = q``, ``q`` in [0, 1]."""
        qa = self._check_probability("q", q)
        right = qa <= 0.5
        with np.errstate(divide="ignore"):
            lq, other = np.log(qa), np.log1p(-qa)
        return scalar_or_array(self._inverse_from_log(lq, other, right), q)

    def ppf(self, q: ArrayLike) -> NDArray[np.float64] | float:
        """Quantile function: the ``x`` with ``cdf(x) = q``, ``q`` in [0, 1]."""
        qa = self._check_probability("q", q)
        right = qa >= 0.5
        with np.errstate(divide="ignore"):
            lq, other = np.log1p(-qa), np.log(qa)
        return scalar_or_array(self._inverse_from_log(lq, other, right), q)

    @staticmethod
    def _check_probability(name: str, q: ArrayLike) -> NDArray[np.float64]:
        qa = as_float_array(name, q)
        bad = (qa < 0) | (qa > 1)
        if bad.any():
            raise ValueError(f"{name} must lie in [0, 1], got {qa[bad].ravel()[:3].tolist()!r}")
        return qa

    def rvs(self, size: int | tuple[int, ...] | None = None,
            rng: np.random.Generator | int | None = None) -> NDArray[np.float64] | float:
        """Random draws.

        Parameters
        ----------
        size : int or tuple of int, optional
            Output shape; ``None`` gives a single float.
        rng : numpy.random.Generator or int or None
            The generator (or a seed for :func:`numpy.random.default_rng`). Pass one for
            reproducible draws.
        """
        if isinstance(rng, np.random.Generator):
            gen = rng
        elif rng is None or (isinstance(rng, (int, np.integer)) and not isinstance(rng, bool)
                             and rng >= 0):
            gen = np.random.default_rng(rng)
        else:
            raise ValueError(f"rng must be a numpy Generator, a seed (int >= 0) or None, "
                             f"got {rng!r}")
        if size is not None:
            dims = (size,) if np.ndim(size) == 0 else tuple(size)
            if not all(isinstance(d, (int, np.integer)) and not isinstance(d, bool) and d >= 0
                       for d in dims):
                raise ValueError(f"size must be an int >= 0 or a tuple of them, got {size!r}")
        out = self._rvs(size, gen)
        return float(out) if size is None else np.asarray(out, dtype=np.float64)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"{type(self).__name__}({args})"
