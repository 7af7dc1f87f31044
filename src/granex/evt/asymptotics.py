"""Asymptotic forms of the exceedance of the maximum, and how far they are from the exact law.

With norming constants ``(c_n, d_n)`` and the reduced variable ``y = (x - c_n)/d_n``:

* Gumbel limit: ``S_n(x) ~ 1 - exp(-exp(-y))``;
* exponential tail (the paper's form, valid for ``y >> 1``): ``S_n(x) ~ exp(-y)``; for the
  Gaussian with Galambos' constants this is ``n^2/sqrt(4 pi ln n) exp(-x sqrt(2 ln n))``;
* penultimate GEV: ``S_n(x) ~ 1 - exp(-(1 + xi_n y)^(-1/xi_n))`` with the finite-n shape
  ``xi_n`` of :func:`penultimate_shape`.

The exact law (:func:`~granex.evt.log_exceedance`) decays like ``n sf(x)`` far out, while the
exponential tail linearises ``ln sf`` about ``c_n``: for the Gaussian the two differ by many
decades once ``x`` is a few times ``c_n``. :func:`asymptotic_diagnostic` reports that gap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex._validation import as_float_array, broadcast_together, check_choice, scalar_or_array
from granex.evt._special import log1mexp_of_exp
from granex.evt.exceedance import (
    check_n,
    log_exceedance,
)
from granex.evt.parents import Gaussian, Parent, check_parent

__all__ = [
    "AsymptoticDiagnostic",
    "NormingKind",
    "asymptotic_diagnostic",
    "exponential_tail_exceedance",
    "gumbel_exceedance",
    "log_exponential_tail_exceedance",
    "log_gumbel_exceedance",
    "log_penultimate_exceedance",
    "norming_constants",
    "penultimate_exceedance",
    "penultimate_shape",
]

NormingKind = Literal["galambos", "quantile"]
_KINDS = ("galambos", "quantile")
_LN10 = math.log(10.0)
_LN_4PI = math.log(4.0 * math.pi)


def norming_constants(n: ArrayLike, parent: Parent | None = None,
                      kind: NormingKind = "galambos"
                      ) -> tuple[NDArray[np.float64] | float, NDArray[np.float64] | float]:
    """Location and scale ``(c_n, d_n)`` that bring the maximum of n draws to the Gumbel law.

    Parameters
    ----------
    n : array_like
        Number of draws, > 1 (at n = 1 there is no maximum to normalise: ``c_1 = -inf`` for
        the quantile constants and ``ln ln 1 = -inf`` for Galambos', so both raise).
    parent : Parent, optional
        The parent law (default Gaussian).
    kind : {"galambos", "quantile"}
        ``"galambos"``: the Gaussian closed forms used in the paper,
        ``c_n = sqrt(2 ln n) - (ln ln n + ln 4 pi) / (2 sqrt(2 ln n))``,
        ``d_n = 1 / sqrt(2 ln n)`` (Gaussian parent only; they converge like 1/ln n).
        ``"quantile"``: ``c_n = F^-1(1 - 1/n)``, ``d_n = 1 / (n f(c_n))``, for every parent
        (much closer to the exact law at finite n).

    Returns
    -------
    (c_n, d_n) : ndarrays (or floats for scalar n)
        Same shape as ``n``; in units of the parent's standard deviation.
    """
    parent = Gaussian() if parent is None else check_parent(parent)
    check_choice("kind", kind, _KINDS)
    na = check_n(n)
    if (na <= 1).any():
        raise ValueError(
            f"n must be > 1 for norming constants (kind={kind!r}): the maximum of one draw has "
            f"c_1 = -inf; got {na[na <= 1].ravel()[:3].tolist()!r}")
    ln_n = np.log(na)
    if kind == "galambos":
        if not isinstance(parent, Gaussian):
            raise ValueError(
                f"kind='galambos' norming constants are the Gaussian closed forms; parent is "
                f"{parent!r}: use kind='quantile'")
        r = np.sqrt(2.0 * ln_n)
        c = r - (np.log(ln_n) + _LN_4PI) / (2.0 * r)
        d = 1.0 / r
    else:
        c = np.asarray(parent.log_isf(-ln_n), dtype=np.float64)
        d = np.exp(-ln_n - np.asarray(parent.logpdf(c)))
    return scalar_or_array(c, n), scalar_or_array(d, n)


def _reduced(x: ArrayLike, n: ArrayLike, parent: Parent | None, kind: NormingKind):
    xa = as_float_array("x", x, allow_inf=True)
    c, d = norming_constants(n, parent, kind)
    xa, c = broadcast_together(x=xa, n=np.asarray(c))
    return (xa - c) / np.asarray(d)


def log_gumbel_exceedance(x: ArrayLike, n: ArrayLike, parent: Parent | None = None,
                          kind: NormingKind = "galambos") -> NDArray[np.float64] | float:
    """``ln[1 - exp(-exp(-(x - c_n)/d_n))]``, the log of the Gumbel-limit exceedance.

    Parameters
    ----------
    x : array_like
        Threshold (units of the parent's standard deviation).
    n : array_like
        Number of draws, > 1; broadcast with ``x``.
    parent : Parent, optional
        Default Gaussian.
    kind : {"galambos", "quantile"}
        Norming constants, see :func:`norming_constants`.

    Returns
    -------
    ndarray or float
        Broadcast shape of ``x`` and ``n``.
    """
    y = _reduced(x, n, parent, kind)
    return scalar_or_array(log1mexp_of_exp(-y), x, n)


def gumbel_exceedance(x: ArrayLike, n: ArrayLike, parent: Parent | None = None,
                      kind: NormingKind = "galambos") -> NDArray[np.float64] | float:
    """``1 - exp(-exp(-(x - c_n)/d_n))``: the Gumbel-limit exceedance of the maximum."""
    return scalar_or_array(np.exp(np.asarray(log_gumbel_exceedance(x, n, parent, kind))), x, n)


def log_exponential_tail_exceedance(x: ArrayLike, n: ArrayLike, parent: Parent | None = None,
                                    kind: NormingKind = "galambos"
                                    ) -> NDArray[np.float64] | float:
    """``-(x - c_n)/d_n``: the log of the paper's exponential-tail form exp[-(x - c_n)/d_n].

    Valid only where the reduced variable is >> 1 (it exceeds 0, i.e. S > 1, for x < c_n).
    Same arguments as :func:`log_gumbel_exceedance`.
    """
    y = _reduced(x, n, parent, kind)
    return scalar_or_array(-y, x, n)


def exponential_tail_exceedance(x: ArrayLike, n: ArrayLike, parent: Parent | None = None,
                                kind: NormingKind = "galambos") -> NDArray[np.float64] | float:
    """``exp[-(x - c_n)/d_n]``, the paper's exponential tail of the Gumbel law.

    For the Gaussian with Galambos' constants it equals
    ``n^2 / sqrt(4 pi ln n) * exp(-x sqrt(2 ln n))``.
    """
    ly = np.asarray(log_exponential_tail_exceedance(x, n, parent, kind))
    with np.errstate(over="ignore"):
        return scalar_or_array(np.exp(ly), x, n)


def penultimate_shape(n: ArrayLike, parent: Parent | None = None) -> NDArray[np.float64] | float:
    """The GEV shape ``xi_n`` that best describes the maximum of n draws at finite n.

    Von Mises' choice: ``xi_n = d/dx [1/h(x)]`` at ``x = c_n`` (quantile constant), with
    ``h = f/(1 - F)`` the hazard rate. Since ``1/h(c_n) = d_n``, this is
    ``xi_n = -1 - d_n (ln f)'(c_n)``. Sign convention: ``xi > 0`` heavy tail (scipy's
    genextreme uses ``c = -xi``). Limits: Gaussian ``~ -1/(2 ln n)``; exp(-|x|^beta)
    ``~ (1 - beta)/(beta ln n)``; Student-t ``-> 1/nu``.

    Parameters
    ----------
    n : array_like
        Number of draws, > 1.
    parent : Parent, optional
        Default Gaussian.

    Returns
    -------
    ndarray or float
        Same shape as ``n``.
    """
    parent = Gaussian() if parent is None else check_parent(parent)
    return scalar_or_array(_penultimate(n, parent)[2], n)


def _penultimate(n: ArrayLike, parent: Parent) -> tuple[NDArray, NDArray, NDArray]:
    """Quantile constants and penultimate shape ``(c_n, d_n, xi_n)`` as arrays of n's shape."""
    c, d = norming_constants(n, parent, "quantile")
    c, d = np.asarray(c), np.asarray(d)
    return c, d, -1.0 - d * np.asarray(parent.dlogpdf(c))


def log_penultimate_exceedance(x: ArrayLike, n: ArrayLike, parent: Parent | None = None
                               ) -> NDArray[np.float64] | float:
    """Log of the GEV exceedance with the penultimate ``(c_n, d_n, xi_n)``.

    ``S = 1 - exp(-(1 + xi y)^(-1/xi))``, ``y = (x - c_n)/d_n`` (quantile constants); ``-inf``
    above the upper end point when ``xi < 0``, 0 below the lower one when ``xi > 0``.
    """
    parent = Gaussian() if parent is None else check_parent(parent)
    xa = as_float_array("x", x, allow_inf=True)
    c, d, xi = _penultimate(n, parent)
    xa, c = broadcast_together(x=xa, n=c)
    y = (xa - c) / d
    xi, y = np.broadcast_arrays(xi, y)
    small = np.abs(xi) < 1e-12
    xs = np.where(small, 1.0, xi)
    arg = xs * y
    with np.errstate(divide="ignore", invalid="ignore"):
        # ln of (1 + xi y)^(-1/xi); outside the support arg <= -1 gives +-inf as it should
        log_t = np.where(arg > -1.0, -np.log1p(np.maximum(arg, -1.0)) / xs,
                         np.where(xs < 0, -np.inf, np.inf))
    log_t = np.where(small, -y, log_t)
    return scalar_or_array(log1mexp_of_exp(log_t), x, n)


def penultimate_exceedance(x: ArrayLike, n: ArrayLike, parent: Parent | None = None
                           ) -> NDArray[np.float64] | float:
    """GEV exceedance with the penultimate ``(c_n, d_n, xi_n)``; see the log version."""
    return scalar_or_array(np.exp(np.asarray(log_penultimate_exceedance(x, n, parent))), x, n)


@dataclass(frozen=True)
class AsymptoticDiagnostic:
    """How far the asymptotic forms are from the exact exceedance at given (x, n).

    Every array field has the broadcast shape of ``x`` and ``n`` (floats when both were
    scalars). Log-probabilities are natural logs; errors are in decades,
    ``log10(S_approx / S_exact)``.

    Attributes
    ----------
    x, n : ndarray or float
        The inputs.
    parent : Parent
        The parent law.
    kind : str
        Norming constants used ("galambos" or "quantile").
    c_n, d_n : ndarray or float
        The norming constants.
    reduced : ndarray or float
        ``(x - c_n)/d_n``.
    log_exact : ndarray or float
        ``ln S_n(x)``, exact.
    log_n_sf : ndarray or float
        ``ln n + ln sf(x)``: the far-tail form of the exact law (``S ~ n sf`` when ``n sf << 1``).
    log_gumbel, log_exponential_tail : ndarray or float
        ``ln`` of the Gumbel-limit and exponential-tail forms.
    gumbel_error_decades, exponential_tail_error_decades : ndarray or float
        ``(log_approx - log_exact) / ln 10``.
    valid : ndarray of bool or bool
        The paper's validity condition ``reduced > validity_threshold`` (default 3).
    n_sf_regime : ndarray of bool or bool
        The exact law equals ``n sf(x)`` to 1 %: the far tail, where S decays with the parent's
        own tail rather than with the Gumbel exponential.
    far_tail_miss : ndarray of bool or bool
        ``valid`` and ``n_sf_regime`` and the exponential tail off by more than
        ``tolerance_decades``: the asymptotics are "valid" yet wrong by orders of magnitude.
    regime : ndarray of str or str
        ``"bulk"`` (validity condition fails), ``"asymptotic"`` (valid and within tolerance) or
        ``"far_tail"`` (``far_tail_miss``).
    """

    x: NDArray[np.float64] | float
    n: NDArray[np.float64] | float
    parent: Parent
    kind: str
    c_n: NDArray[np.float64] | float
    d_n: NDArray[np.float64] | float
    reduced: NDArray[np.float64] | float
    log_exact: NDArray[np.float64] | float
    log_n_sf: NDArray[np.float64] | float
    log_gumbel: NDArray[np.float64] | float
    log_exponential_tail: NDArray[np.float64] | float
    gumbel_error_decades: NDArray[np.float64] | float
    exponential_tail_error_decades: NDArray[np.float64] | float
    valid: NDArray[np.bool_] | bool
    n_sf_regime: NDArray[np.bool_] | bool
    far_tail_miss: NDArray[np.bool_] | bool
    regime: NDArray[np.str_] | str
    validity_threshold: float = 3.0
    tolerance_decades: float = 1.0

    def report(self) -> str:
        """A short text summary: how many points are in each regime, and the worst errors."""
        regime = np.atleast_1d(self.regime)
        gum = np.atleast_1d(self.gumbel_error_decades)
        exp_ = np.atleast_1d(self.exponential_tail_error_decades)
        lines = [
            f"asymptotic diagnostic for {self.parent!r}, {self.kind} norming constants, "
            f"{regime.size} point(s)",
            f"  validity condition (x - c_n)/d_n > {self.validity_threshold:g}: "
            f"{int(np.count_nonzero(np.atleast_1d(self.valid)))} point(s)",
        ]
        for name in ("bulk", "asymptotic", "far_tail"):
            lines.append(f"  {name:>10}: {int(np.count_nonzero(regime == name))} point(s)")
        lines.append(f"  worst Gumbel error: {np.max(np.abs(gum)):.3g} decades; "
                     f"worst exponential-tail error: {np.max(np.abs(exp_)):.3g} decades")
        if np.any(regime == "far_tail"):
            lines.append("  far tail: the exact S_n ~ n sf(x) decays faster than the Gumbel "
                         "exponential exp(-(x - c_n)/d_n); use the exact law there")
        return "\n".join(lines)


def asymptotic_diagnostic(x: ArrayLike, n: ArrayLike, parent: Parent | None = None,
                          kind: NormingKind = "galambos", *, validity_threshold: float = 3.0,
                          tolerance_decades: float = 1.0) -> AsymptoticDiagnostic:
    """Compare the Gumbel and exponential-tail forms with the exact exceedance.

    Parameters
    ----------
    x : array_like
        Threshold (units of the parent's standard deviation), finite.
    n : array_like
        Number of draws, > 1; broadcast with ``x``.
    parent : Parent, optional
        Default Gaussian.
    kind : {"galambos", "quantile"}
        Norming constants (Galambos' are Gaussian only).
    validity_threshold : float
        The paper's condition ``(x - c_n)/d_n >> 1`` is taken as ``reduced > validity_threshold``.
    tolerance_decades : float
        An asymptotic form is "off" when ``|log10(S_approx / S_exact)|`` exceeds this.

    Returns
    -------
    AsymptoticDiagnostic
    """
    parent = Gaussian() if parent is None else check_parent(parent)
    check_choice("kind", kind, _KINDS)
    xa = as_float_array("x", x)
    na = check_n(n)
    xb, nb = broadcast_together(x=xa, n=na)
    c, d = norming_constants(nb, parent, kind)
    c, d = np.asarray(c), np.asarray(d)
    y = (xb - c) / d
    log_exact = np.asarray(log_exceedance(xb, nb, parent))
    log_n_sf = np.log(nb) + np.asarray(parent.logsf(xb))
    log_gum = log1mexp_of_exp(-y)
    log_exp = -y
    gum_err = (log_gum - log_exact) / _LN10
    exp_err = (log_exp - log_exact) / _LN10
    valid = y > validity_threshold
    n_sf = np.abs(log_exact - log_n_sf) < 0.01
    miss = valid & n_sf & (np.abs(exp_err) > tolerance_decades)
    regime = np.where(~valid, "bulk", np.where(miss, "far_tail", "asymptotic"))

    def out(a):
        if np.ndim(x) == 0 and np.ndim(n) == 0:
            return np.asarray(a).reshape(()).item()
        return a

    return AsymptoticDiagnostic(
        x=out(xb), n=out(nb), parent=parent, kind=kind, c_n=out(c), d_n=out(d), reduced=out(y),
        log_exact=out(log_exact), log_n_sf=out(log_n_sf), log_gumbel=out(log_gum),
        log_exponential_tail=out(log_exp), gumbel_error_decades=out(gum_err),
        exponential_tail_error_decades=out(exp_err), valid=out(valid), n_sf_regime=out(n_sf),
        far_tail_miss=out(miss), regime=out(regime), validity_threshold=float(validity_threshold),
        tolerance_decades=float(tolerance_decades))
