"""The result of a fit of granex.fit: :class:`FitResult`, and :func:`finish`, which builds it.

:func:`finish` checks the convergence of :func:`granex.fit._least_squares.solve` and computes what a
result holds: covariance and standard errors, parameters at a bound, information criteria and
the profile-likelihood intervals.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray
from scipy import optimize, stats

from granex import laws as _laws
from granex._repr import VALUE_HEADER, draw, result_html, short_repr
from granex.errors import FitError
from granex.fit._least_squares import (
    PENALTY,
    Problem,
    covariance,
    information_criteria,
    profile_interval,
)

__all__ = ["FitResult", "finish"]


# --------------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class FitResult:
    """Result of a weighted least-squares fit in ln tau.

    Attributes
    ----------
    law : str
        Name of the fitted law (or model).
    formula : str
        The law in words.
    params : mapping
        Parameter name -> best-fit value (fixed parameters included).
    stderr : mapping
        Parameter name -> standard error from the covariance (0.0 for fixed parameters;
        ``inf`` where the data do not determine the parameter). For ``A``, fitted as
        ``ln A``, it is ``A * stderr(ln A)``.
    free, fixed : tuple of str
        Names of the varied and the held parameters.
    covariance : ndarray, shape (nvarys, nvarys)
        Covariance of the free parameters, in the order of ``free`` (natural units).
    intervals : mapping
        name -> (low, high) profile-likelihood confidence interval at level ``confidence``
        for the profiled parameters (``upsilon0``, ``p``, ``beta``, ... by default).
    interval_open : mapping
        name -> (low open, high open): True where the profile never reached the threshold
        before the parameter's bound, which is then the end point given.
    confidence : float
        Level of the intervals.
    chisqr : float
        ``sum [(ln tau_model - ln tau) / sigma]^2`` (sigma = 1 when not given).
    redchi : float
        ``chisqr / (ndata - nvarys)``.
    aic, aicc, bic : float
        With ``N = ndata`` and ``K`` parameters of the Gaussian likelihood:
        sigma given: ``-2 ln L = chisqr`` (+ a constant dropped), ``K = nvarys``;
        sigma not given (estimated from the scatter): ``-2 ln L = N ln(chisqr/N)``,
        ``K = nvarys + 1``. ``AIC = -2 ln L + 2K``, ``BIC = -2 ln L + K ln N``,
        ``AICc = AIC + 2K(K+1)/(N-K-1)`` (``inf`` when ``N <= K + 1``).
    ndata, nvarys : int
        Number of points and of free parameters.
    success : bool
        True: the optimiser met its convergence criteria (fits that do not raise
        :class:`granex.errors.FitError` instead).
    message : str
        The optimiser's message and notes (parameters at a bound).
    scale_covar : bool
        True when sigma was not given: the covariance is scaled by ``redchi`` (errors
        estimated from the scatter of the residuals about the fit).
    at_bounds : tuple of str
        Free parameters that ended at (within 1e-6 relative of) a bound; their standard
        errors are not meaningful.
    x : ndarray
        The control variable of the data (``upsilon``; shape (N, 2) ``(a_s, f_s)`` for
        collapse fits).
    y : ndarray, shape (N,)
        The data fitted, the quantity ``observable`` names: ln tau for the relaxation-time
        laws, rho for compaction, ln D for diffusion.
    sigma : ndarray or None, shape (N,)
        Error of ``y``, if given.
    residual : ndarray, shape (N,)
        ``y_model - y`` (not weighted).
    observable : str
        What ``y`` is, for reports: "ln tau", "rho" or "ln D".
    """

    law: str
    formula: str
    params: Mapping[str, float]
    stderr: Mapping[str, float]
    free: tuple[str, ...]
    fixed: tuple[str, ...]
    covariance: NDArray
    intervals: Mapping[str, tuple[float, float]]
    interval_open: Mapping[str, tuple[bool, bool]]
    confidence: float
    chisqr: float
    redchi: float
    aic: float
    aicc: float
    bic: float
    ndata: int
    nvarys: int
    success: bool
    message: str
    scale_covar: bool
    at_bounds: tuple[str, ...]
    x: NDArray
    y: NDArray
    sigma: NDArray | None
    residual: NDArray
    _predict: Callable[[NDArray, Mapping[str, float]], NDArray] = field(repr=False, default=None)
    _refit: Callable[..., FitResult] | None = field(repr=False, default=None)
    observable: str = "ln tau"

    def __repr__(self) -> str:
        """The headline numbers only, no arrays (``.report()``: the detail)."""
        return short_repr(self, law=self.law, params=dict(self.params), chisqr=self.chisqr,
                          ndata=self.ndata, at_bounds=self.at_bounds)

    def _repr_html_(self) -> str:
        """Parameters with errors and units, the fit's statistics and notes."""
        law = _laws.LAWS.get(self.law)
        unit = dict(law.units) if law is not None else {}
        rows = [(k, v, "fixed" if k in self.fixed else self.stderr[k], unit.get(k, ""))
                for k, v in self.params.items()]
        notes = [self.formula,
                 f"{self.ndata} points, {self.nvarys} free; chi-square {self.chisqr:.4g}, "
                 f"reduced {self.redchi:.4g}; AICc {self.aicc:.4g}"]
        notes += [f"{k} is at a bound of the fit" for k in self.at_bounds]
        return result_html(f"{type(self).__name__}: {self.law}", VALUE_HEADER,
                          rows + self._extra_rows(), notes + ([self.message] * bool(self.message)))

    def _extra_rows(self) -> list:
        """Rows a kind of fit adds to :meth:`_repr_html_` (derived quantities)."""
        return []

    def plot(self, ax=None, *, groups=None):
        """The data with the fitted law (:func:`granex.plots.plot_fit`); returns (fig, ax)."""
        return draw("plot_fit", self, ax, groups=groups)

    @property
    def neg2_loglik(self) -> float:
        """``-2 ln L`` of the criteria (``aic - 2K``): chisqr, or ``N ln(chisqr/N)``."""
        return self.aic - 2.0 * (self.nvarys + (1 if self.scale_covar else 0))

    def predict(self, x: NDArray | None = None) -> NDArray:
        """ln tau of the fitted law at ``x`` (default: the data's control variable)."""
        xx = self.x if x is None else np.asarray(x, dtype=np.float64)
        return self._predict(xx, self.params)

    def delta_variance(self, grad: Mapping[str, float]) -> float:
        """Variance of a derived quantity by the delta method: ``g C g`` for its gradient
        ``grad`` (parameter -> derivative; fixed parameters and unknown names contribute
        nothing), >= 0; inf where the covariance of those parameters is not finite."""
        idx = {k: i for i, k in enumerate(self.free)}
        keys = [k for k in grad if k in idx]
        if not keys:
            return 0.0
        g = np.array([grad[k] for k in keys])
        sub = self.covariance[np.ix_([idx[k] for k in keys], [idx[k] for k in keys])]
        if not np.all(np.isfinite(sub)):
            return math.inf
        return float(max(g @ sub @ g, 0.0))

    def correlation(self) -> NDArray:
        """Correlation matrix of the free parameters (order of ``free``)."""
        d = np.sqrt(np.diag(self.covariance))
        with np.errstate(invalid="ignore", divide="ignore"):
            c = self.covariance / np.outer(d, d)
        return np.where(np.isfinite(c), c, 0.0)

    def report(self) -> str:
        """A text summary: law, statistics, parameters with errors and intervals."""
        lines = [
            f"[[Fit of {self.law}]]  {self.formula}",
            f"    points = {self.ndata}, free parameters = {self.nvarys}",
            f"    chi-square = {self.chisqr:.6g}, reduced chi-square = {self.redchi:.6g}",
            f"    AIC = {self.aic:.6g}, AICc = {self.aicc:.6g}, BIC = {self.bic:.6g}",
            "    errors: " + (
                f"scaled by the reduced chi-square (sigma of {self.observable} not given: "
                "estimated from the scatter)" if self.scale_covar
                else f"from the given sigma of {self.observable}"),
            "[[Parameters]]",
        ]
        law = _laws.LAWS.get(self.law)
        unit = {k: f" {u}" for k, u in (law.units if law is not None else {}).items() if u}
        for k, v in self.params.items():
            if k in self.fixed:
                lines.append(f"    {k:>10} = {v:.6g}{unit.get(k, '')} (fixed)")
                continue
            se = self.stderr[k]
            rel = f" ({100 * se / abs(v):.3g}%)" if v != 0 and math.isfinite(se) else ""
            note = " (at a bound)" if k in self.at_bounds else ""
            lines.append(f"    {k:>10} = {v:.6g} +/- {se:.3g}{unit.get(k, '')}{rel}{note}")
        if self.intervals:
            lines.append(f"[[Profile-likelihood intervals, {100 * self.confidence:.3g}%]]")
            for k, (lo, hi) in self.intervals.items():
                ol, oh = self.interval_open[k]
                lo_s = f"{lo:.6g}" + (" (bound)" if ol else "")
                hi_s = f"{hi:.6g}" + (" (bound)" if oh else "")
                lines.append(f"    {k:>10}: [{lo_s}, {hi_s}]{unit.get(k, '')}")
        if self.message:
            lines.append(f"    note: {self.message}")
        return "\n".join(lines)


def finish(problem: Problem, *, law: str, formula: str, params: Mapping[str, float],
           res: optimize.OptimizeResult, free: Sequence[str], fixed: Sequence[str],
           profile: Sequence[str], confidence: float, x: NDArray,
           predict: Callable[[NDArray, Mapping[str, float]], NDArray],
           refit: Callable[..., FitResult] | None = None,
           order: Sequence[str] | None = None, observable: str = "ln tau") -> FitResult:
    """Check convergence and build the :class:`FitResult` (covariance, criteria, profiles)."""
    if res.status <= 0 or not np.isfinite(res.cost):
        raise FitError(f"fit of {law} did not converge: {res.message} (status {res.status})")
    if np.any(res.fun == PENALTY):
        raise FitError(
            f"fit of {law} did not converge to a valid point: the model is not finite at "
            "some data points (for tau laws: at or below the fitted divergence)"
        )
    n = problem.y.size
    k = len(free)
    chisqr = 2.0 * res.cost
    dof = n - k
    redchi = chisqr / dof if dof > 0 else math.inf
    scale = 1.0 if problem.sigma_given else redchi
    # Jacobian at the optimum, central differences in the internal coordinates
    jac = np.asarray(res.jac, dtype=np.float64) if k else np.zeros((n, 0))
    cov = covariance(problem, params, free, jac, scale)
    se = {name: (math.sqrt(cov[i, i]) if math.isfinite(cov[i, i]) else math.inf)
          for i, name in enumerate(free)}
    at_bounds = _at_bounds(problem, params, free)
    aic, aicc, bic, _ = information_criteria(chisqr, n, k, problem.sigma_given,
                                             float(np.max(np.abs(problem.y))))
    intervals, opened = _intervals(problem, params, free, profile, confidence, chisqr, dof, se)
    names = list(order) if order is not None else list(problem.names)
    message = str(res.message)
    if at_bounds:
        message += f"; at a bound: {', '.join(at_bounds)} (standard errors not meaningful)"
    if any(not math.isfinite(se[k_]) for k_ in free):
        message += "; some parameters are not determined by the data (infinite stderr)"
    residual = problem.predict(params) - problem.y
    return FitResult(
        law=law,
        formula=formula,
        params=MappingProxyType({k_: float(params[k_]) for k_ in names}),
        stderr=MappingProxyType({k_: float(se.get(k_, 0.0)) for k_ in names}),
        free=tuple(k_ for k_ in names if k_ in free),
        fixed=tuple(k_ for k_ in names if k_ in fixed),
        covariance=_reorder(cov, list(free), [k_ for k_ in names if k_ in free]),
        intervals=MappingProxyType(intervals),
        interval_open=MappingProxyType(opened),
        confidence=confidence,
        chisqr=chisqr,
        redchi=redchi,
        aic=aic,
        aicc=aicc,
        bic=bic,
        ndata=n,
        nvarys=k,
        success=True,
        message=message,
        scale_covar=not problem.sigma_given,
        at_bounds=tuple(at_bounds),
        x=x,
        y=problem.y.copy(),
        sigma=problem.sigma.copy() if problem.sigma_given else None,
        residual=residual,
        _predict=predict,
        _refit=refit,
        observable=observable,
    )


def _at_bounds(problem: Problem, params: Mapping[str, float],
               free: Sequence[str]) -> list[str]:
    """The free parameters within 1e-6 of their scale of a finite bound."""
    at_bounds = []
    for name in free:
        lo, hi = problem.bounds[name]
        v = params[name]
        tol = 1e-6 * max(abs(v), problem.scales.get(name, 1.0) if name not in
                         problem.log_params else abs(v))
        if (math.isfinite(lo) and v - lo <= tol) or (math.isfinite(hi) and hi - v <= tol):
            at_bounds.append(name)
    return at_bounds


def _intervals(problem: Problem, params: Mapping[str, float], free: Sequence[str],
               profile: Sequence[str], confidence: float, chisqr: float, dof: int,
               se: Mapping[str, float]
               ) -> tuple[dict[str, tuple[float, float]], dict[str, tuple[bool, bool]]]:
    """Profile-likelihood intervals of the free parameters in ``profile``, and whether each
    end is open (at a bound)."""
    intervals: dict[str, tuple[float, float]] = {}
    opened: dict[str, tuple[bool, bool]] = {}
    if profile:
        if problem.sigma_given:
            delta = float(stats.chi2.ppf(confidence, 1))
        else:
            # F test, as lmfit's conf_interval: chi2 <= chi2_min (1 + F(cl; 1, N-k) / (N-k))
            delta = chisqr * float(stats.f.ppf(confidence, 1, dof)) / dof
        for name in profile:
            if name not in free:
                continue
            iv, op = profile_interval(problem, params, free, name, chisqr, delta, se[name])
            intervals[name] = iv
            opened[name] = op
    return intervals, opened


def _reorder(cov: NDArray, old: list[str], new: list[str]) -> NDArray:
    idx = [old.index(k) for k in new]
    return cov[np.ix_(idx, idx)]
