"""The results of :func:`granex.evt.fit_block_maxima`: :class:`BlockMaximaFit`, :class:`GumbelFit`.

Shape convention: ``shape = xi > 0`` is heavy tailed (Frechet), ``xi < 0`` bounded (reversed
Weibull), ``xi = 0`` Gumbel; scipy's :data:`scipy.stats.genextreme` uses ``c = -xi``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex._repr import short_repr
from granex.evt.gev import gev_return_level

__all__ = ["BlockMaximaFit", "Domain", "GumbelFit"]

Domain = Literal["gumbel", "frechet", "weibull"]


# ----------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class GumbelFit:
    """Maximum-likelihood Gumbel fit (GEV with shape fixed at 0).

    Attributes
    ----------
    loc, scale : float
        Location and scale, units of the data.
    stderr : Mapping[str, float]
        Standard errors of "loc" and "scale" from the observed information (inverse Hessian of
        the negative log-likelihood at the optimum).
    covariance : ndarray, shape (2, 2)
        Covariance of (loc, scale).
    nllh : float
        Negative log-likelihood at the optimum.
    aic : float
        ``2 k + 2 nllh`` with k = 2.
    """

    loc: float
    scale: float
    stderr: Mapping[str, float]
    covariance: NDArray[np.float64]
    nllh: float
    aic: float

    def __repr__(self) -> str:
        """The headline numbers only, no arrays (``.report()``: the detail)."""
        return short_repr(self, loc=self.loc, scale=self.scale, stderr=dict(self.stderr))

    def return_level(self, period: ArrayLike):
        """Level exceeded once per ``period`` blocks, and its delta-method standard error."""
        cov = np.zeros((3, 3))
        cov[:2, :2] = self.covariance
        return gev_return_level(period, self.loc, self.scale, 0.0, cov)


@dataclass(frozen=True, eq=False)
class BlockMaximaFit:
    """Maximum-likelihood GEV fit of block maxima, with the Gumbel fit and the tests.

    Attributes
    ----------
    loc, scale, shape : float
        GEV parameters (units of the data; shape ``xi`` dimensionless, ``xi > 0`` heavy tail,
        scipy's ``genextreme`` ``c = -xi``).
    stderr : Mapping[str, float]
        Standard errors of "loc", "scale", "shape" from the observed information. For
        ``shape < -0.5`` the MLE is not regular (Smith 1985) and these are indicative only.
    covariance : ndarray, shape (3, 3)
        Inverse observed information, order (loc, scale, shape).
    nllh : float
        GEV negative log-likelihood at the optimum.
    aic : float
        ``2 k + 2 nllh`` with k = 3.
    gumbel : GumbelFit
        The fit with shape fixed at 0.
    confidence : float
        Level of ``shape_interval`` and of the domain diagnosis.
    shape_interval : tuple of float
        Profile-likelihood interval of the shape: the shapes whose profile deviance
        ``2 [nllh_p(xi) - nllh]`` is at most the ``confidence`` quantile of chi2(1). The lower
        end is -1 when the deviance stays below that down to -1 (the likelihood is unbounded
        beyond), the upper end +inf when it stays below up to shape = 10.
    lr_statistic, lr_pvalue : float
        Likelihood-ratio test of Gumbel (xi = 0) against GEV: deviance
        ``2 (gumbel.nllh - nllh)`` and its chi2(1) survival probability.
    reference_shape : float
        The shape a Gumbel-domain parent shows at this block size: the penultimate ``xi_n`` of
        :func:`granex.evt.penultimate_shape` when the block size is known, else 0.
    reference_band : tuple of float
        ``(min(xi_n, 0), max(xi_n, 0))``: the shapes a Gumbel-domain parent's maxima show
        between the penultimate value at this block size and the limit 0. Maximum-likelihood
        fits of finite samples land inside it (for Gaussian maxima of 50 to 1000 values, 1000
        maxima, the mean fitted shape is 0.015-0.04 above von Mises' ``xi_n`` and below 0).
    reference_statistic, reference_pvalue : float
        Profile-likelihood test of ``xi`` in ``reference_band``: the profile deviance at the
        nearest point of the band (0 when the estimate is inside), chi2(1).
    domain : {"gumbel", "frechet", "weibull"}
        "gumbel" when ``shape_interval`` meets ``reference_band`` (``reference_statistic``
        below the chi2(1) quantile); otherwise "frechet" (shape significantly above the band:
        power-law tail) or "weibull" (below it: bounded tail).
    n_maxima : int
        Number of maxima fitted.
    block_size : int or None
        Values per block, when known.
    n_dropped : int
        Trailing sample values dropped because they did not fill a block.
    maxima : ndarray, shape (n_maxima,)
        The maxima fitted (read-only).
    parent : str or None
        Name of the Gumbel-domain family used for ``reference_shape``.
    gradient_norm : float
        Largest |d nllh / d parameter| x standard error at the optimum (a verified optimum has
        it below about 1e-7).
    global_maximum : bool
        False when the fit is a regular local maximum but the likelihood was found higher at a
        degenerate edge of the shape range (-1, 10) (a NonRegularLikelihoodWarning is issued
        too); this happens with few maxima.
    """

    loc: float
    scale: float
    shape: float
    stderr: Mapping[str, float]
    covariance: NDArray[np.float64]
    nllh: float
    aic: float
    gumbel: GumbelFit
    confidence: float
    shape_interval: tuple[float, float]
    lr_statistic: float
    lr_pvalue: float
    reference_shape: float
    reference_band: tuple[float, float]
    reference_statistic: float
    reference_pvalue: float
    domain: Domain
    n_maxima: int
    block_size: int | None
    n_dropped: int
    maxima: NDArray[np.float64] = field(repr=False)
    parent: str | None
    gradient_norm: float
    global_maximum: bool

    @property
    def params(self) -> Mapping[str, float]:
        """The GEV estimates as a mapping "loc", "scale", "shape"."""
        return MappingProxyType({"loc": self.loc, "scale": self.scale, "shape": self.shape})

    def return_level(self, period: ArrayLike):
        """Level exceeded once per ``period`` blocks under the GEV, with its delta-method s.e.

        Returns ``(level, stderr)``, each shaped like ``period``.
        """
        return gev_return_level(period, self.loc, self.scale, self.shape, self.covariance)

    def __repr__(self) -> str:
        """The headline numbers only, no arrays (``.report()``: the detail)."""
        return short_repr(self, loc=self.loc, scale=self.scale, shape=self.shape,
                          domain=self.domain, n_maxima=self.n_maxima)

    def report(self) -> str:
        """A text table of the fits, the interval and the tests."""
        pct = f"{100 * self.confidence:g}%"
        lo, hi = self.shape_interval
        bs = "unknown" if self.block_size is None else str(self.block_size)
        lines = [
            f"Block maxima: {self.n_maxima} maxima, block size {bs}"
            + (f", {self.n_dropped} trailing values dropped" if self.n_dropped else ""),
            "",
            f"{'model':<8} {'param':<6} {'estimate':>12} {'std err':>12}",
            f"{'GEV':<8} {'loc':<6} {self.loc:12.6g} {self.stderr['loc']:12.4g}",
            f"{'':<8} {'scale':<6} {self.scale:12.6g} {self.stderr['scale']:12.4g}",
            f"{'':<8} {'shape':<6} {self.shape:12.6g} {self.stderr['shape']:12.4g}",
            f"{'Gumbel':<8} {'loc':<6} {self.gumbel.loc:12.6g} {self.gumbel.stderr['loc']:12.4g}",
            f"{'':<8} {'scale':<6} {self.gumbel.scale:12.6g} "
            f"{self.gumbel.stderr['scale']:12.4g}",
            "",
            f"{'model':<8} {'nllh':>12} {'AIC':>12}",
            f"{'GEV':<8} {self.nllh:12.6g} {self.aic:12.6g}",
            f"{'Gumbel':<8} {self.gumbel.nllh:12.6g} {self.gumbel.aic:12.6g}",
            "",
            f"shape {pct} profile-likelihood interval: [{lo:.4g}, {hi:.4g}]",
            f"LR test Gumbel vs GEV: deviance {self.lr_statistic:.4g}, "
            f"p = {self.lr_pvalue:.3g} (chi2, 1 dof)",
            f"Gumbel-domain band [{self.reference_band[0]:.4g}, {self.reference_band[1]:.4g}]"
            + (f" (penultimate shape of a {self.parent} parent, n = {self.block_size}, to 0)"
               if self.parent is not None else "")
            + f": deviance {self.reference_statistic:.4g}, p = {self.reference_pvalue:.3g}",
            f"domain: {self.domain}",
        ]
        if not self.global_maximum:
            lines.append("note: a regular local maximum; the likelihood is higher at a "
                         "degenerate edge of the shape range")
        if self.shape < -0.5:
            lines.append("note: shape < -0.5, the MLE is not regular; standard errors are "
                         "indicative only")
        return "\n".join(lines)
