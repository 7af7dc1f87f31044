"""Model comparison of relaxation laws (AICc, Akaike weights, BIC) and discrimination power."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex import laws as _laws
from granex._repr import draw, result_html, short_repr
from granex._validation import as_float_array, check_choice, check_int, check_positive
from granex.errors import DegenerateFitWarning, FitError
from granex.fit._checks import check_data, check_fixed, check_mapping, tau_law, warn_data
from granex.fit._law_fit import fit_law_logs
from granex.fit._result import FitResult

__all__ = [
    "DECISIVE",
    "VERDICT_RULES",
    "WEAK",
    "Comparison",
    "ComparisonRow",
    "Discrimination",
    "compare_laws",
    "discrimination",
    "fit_degeneracies",
    "rank_fits",
    "verdict",
    "verdict_legend",
]

#: delta-AICc above which the evidence is "decisive" (Burnham & Anderson: essentially no
#: support for the worse law; an Akaike weight ratio above e^5 ~ 150).
DECISIVE = 10.0
#: delta-AICc below which two laws are "indistinguishable" (both substantially supported).
WEAK = 2.0

Verdict = Literal["decisive", "weak", "indistinguishable"]

#: The one table of verdict rules (the verdict, and the rule that gives it, in words): every
#: legend (:func:`verdict_legend`, the reports) is written from it.
VERDICT_RULES: tuple[tuple[str, str], ...] = (
    ("decisive", f"dAICc > {DECISIVE:g}, the best law's fit regular"),
    ("weak", f"{WEAK:g} <= dAICc <= {DECISIVE:g}, or a dAICc > {DECISIVE:g} whose best law's "
             "fit is degenerate (an infinite or undefined error, a parameter at a bound or far "
             "outside the data, an asymptote the data have passed)"),
    ("indistinguishable", f"dAICc < {WEAK:g}, or the runner-up fits at least as well and "
                          "loses on its parameter count alone"),
)


def verdict_legend() -> str:
    """The verdict rules of :data:`VERDICT_RULES` in one line."""
    return "; ".join(f"{v}: {rule}" for v, rule in VERDICT_RULES)


def fit_degeneracies(res: FitResult) -> list[str]:
    """Why a fit cannot carry a conclusion: free parameters with an infinite or undefined
    standard error, parameters at a bound of the fit (empty when none)."""
    out = []
    for name in res.free:
        err = float(dict(res.stderr).get(name, math.nan))
        if not math.isfinite(err):
            out.append(f"the standard error of {name} is {'undefined' if math.isnan(err) else err}")
    out += [f"{name} is at a bound of the fit" for name in res.at_bounds]
    return out


def verdict(delta: float, delta_fit: float | None = None) -> Verdict:
    """The verdict for a delta-AICc between two laws (the worse minus the better).

    "decisive" if ``delta > 10``, "weak" if ``2 <= delta <= 10``, else "indistinguishable".
    ``delta_fit`` is the difference of ``-2 ln L`` alone (the same order): when it is <= 0
    (to 1e-6, rounding) the worse-ranked law fits the data at least as well and loses on its
    parameter count only (a nested law whose extra parameter is not needed): the data do not
    tell the two apart, "indistinguishable" whatever ``delta``.
    """
    if delta_fit is not None and delta_fit <= 1e-6:
        return "indistinguishable"
    if delta > DECISIVE:
        return "decisive"
    if delta >= WEAK:
        return "weak"
    return "indistinguishable"


@dataclass(frozen=True)
class ComparisonRow:
    """One law of a :class:`Comparison`.

    ``neg2_loglik`` is ``-2 ln L`` (see :class:`granex.fit.FitResult`); ``delta_aicc`` and
    ``delta_bic`` are relative to the best law of the table; ``weight`` is
    the Akaike weight ``exp(-delta_aicc/2) / sum exp(-delta_aicc/2)``. A law whose fit failed
    has ``success = False``, infinite criteria, weight 0 and its error in ``message``.
    """

    law: str
    nvarys: int
    chisqr: float
    neg2_loglik: float
    aicc: float
    delta_aicc: float
    weight: float
    bic: float
    delta_bic: float
    success: bool
    message: str


@dataclass(frozen=True, eq=False)
class Comparison:
    """Laws fitted to the same data, ranked by AICc.

    Attributes
    ----------
    table : tuple of ComparisonRow
        Ranked, best first (failed fits last).
    best : str
        Name of the law with the smallest AICc.
    verdict : {"decisive", "weak", "indistinguishable"}
        How clearly the best law beats the runner-up: delta-AICc > 10 "decisive",
        2..10 "weak", < 2 "indistinguishable" (:data:`DECISIVE`, :data:`WEAK`); also
        "indistinguishable" when the runner-up fits at least as well (:func:`verdict`).
    fits : mapping
        law name -> FitResult of the successful fits.
    caveats : tuple of str
        Why the best law's fit cannot carry a conclusion
        (:func:`fit_degeneracies`, and the caller's checks against the data); with any, the
        verdict is never "decisive" (:data:`VERDICT_RULES`).
    """

    table: tuple[ComparisonRow, ...]
    best: str
    verdict: Verdict
    fits: Mapping[str, FitResult]
    caveats: tuple[str, ...] = ()

    def __repr__(self) -> str:
        """The headline numbers only, no arrays (``.report()``: the detail)."""
        return short_repr(self, best=self.best, verdict=self.verdict,
                          laws=tuple(r.law for r in self.table))

    def _repr_html_(self) -> str:
        """The ranked table, the verdict and its caveats."""
        rows = [(r.law, r.nvarys, r.chisqr, r.aicc, r.delta_aicc, r.weight) if r.success
                else (r.law, None, None, None, None, f"fit failed: {r.message}")
                for r in self.table]
        return result_html(f"Comparison: best {self.best}, {self.verdict}",
                          ("law", "k", "chi-square", "AICc", "ΔAICc", "weight"), rows,
                          [verdict_legend()] + [f"caveat: {c}" for c in self.caveats])

    def plot(self, ax=None, *, groups=None):
        """The data with every fitted law (:func:`granex.plots.plot_comparison`)."""
        return draw("plot_comparison", self, ax, groups=groups)

    def delta_aicc(self, law: str) -> float:
        """AICc of ``law`` minus the best AICc."""
        return self._row(law).delta_aicc

    def verdict_against(self, law: str) -> Verdict:
        """The verdict between the best law and ``law`` (see :func:`verdict`)."""
        r, b = self._row(law), self.table[0]
        return verdict(r.delta_aicc, r.neg2_loglik - b.neg2_loglik)

    def _row(self, law: str) -> ComparisonRow:
        for r in self.table:
            if r.law == law:
                return r
        raise ValueError(f"law {law!r} is not in this comparison "
                         f"({', '.join(r.law for r in self.table)})")

    def report(self) -> str:
        """The ranked table as text."""
        lines = [f"{'law':>10} {'k':>3} {'chi-square':>12} {'AICc':>11} {'dAICc':>9} "
                 f"{'weight':>8} {'dBIC':>9}"]
        for r in self.table:
            if not r.success:
                lines.append(f"{r.law:>10}   fit failed: {r.message}")
                continue
            lines.append(f"{r.law:>10} {r.nvarys:>3} {r.chisqr:>12.5g} {r.aicc:>11.5g} "
                         f"{r.delta_aicc:>9.3g} {r.weight:>8.3g} {r.delta_bic:>9.3g}")
        lines.append(f"best: {self.best}; verdict against the runner-up: {self.verdict} "
                     f"({verdict_legend()})")
        lines += [f"caveat: {c}" for c in self.caveats]
        return "\n".join(lines)


def compare_laws(upsilon: ArrayLike, tau: ArrayLike,
                 laws: Sequence[str | _laws.Law] = _laws.DEFAULT_LAWS["tau"],
                 sigma: ArrayLike | None = None,
                 fixed: Mapping[str, Mapping[str, float]] | None = None) -> Comparison:
    """Fit several laws to the same data and rank them by AICc.

    Each law is fitted with :func:`granex.fit.fit_law` (automatic starting values, no
    profiles). The criteria follow :class:`granex.fit.FitResult`: with ``sigma`` not given,
    the noise variance is estimated and counted as a parameter of every law. The verdict
    compares the best law with the runner-up; :meth:`Comparison.verdict_against` compares it
    with any other. Nested laws (``vft`` inside ``vft_p``) differ by about 2 in AICc when the
    extra parameter is not needed, hence "weak" at best between them.

    Parameters
    ----------
    upsilon, tau : array_like, shape (N,)
        Data as for :func:`granex.fit.fit_law`.
    laws : sequence of str or Law
        At least two laws.
    sigma : float or array_like, optional
        Error of ln tau.
    fixed : mapping, optional
        law name -> parameters held fixed for that law.

    Returns
    -------
    Comparison

    Raises
    ------
    ValueError
        Bad data, fewer than two laws, a law given twice.
    granex.errors.FitError
        Fewer than two laws could be fitted.
    """
    u, y, s = check_data(upsilon, tau, sigma)
    lws, fixed = check_law_list(laws, tau_law, fixed)
    warn_data("compare_laws", u, y, max(len(lw.param_names) - len(fixed.get(lw.name) or {})
                                        for lw in lws))
    fits: dict[str, FitResult] = {}
    errors: dict[str, str] = {}
    for lw in lws:
        try:
            fits[lw.name] = fit_law_logs(u, y, s, lw, check_fixed(lw, fixed.get(lw.name)), None,
                                         profile=False)
        except (FitError, ValueError) as exc:
            errors[lw.name] = str(exc)
    return rank_fits(fits, errors, u.size, who="compare_laws")


def check_law_list(laws: Any, resolve: Callable[[Any], _laws.Law],
                   fixed: Mapping[str, Any] | None) -> tuple[list[_laws.Law], dict[str, Any]]:
    """The laws of a comparison (``resolve`` turns a name into a Law of the right kind): a
    sequence, at least two, each once; ``fixed`` a mapping whose keys are among them."""
    if isinstance(laws, (str, _laws.Law)) or not isinstance(laws, Sequence):
        raise ValueError(f"laws must be a sequence of law names, got {laws!r}")
    lws = [resolve(name) for name in laws]
    names = [lw.name for lw in lws]
    if len(lws) < 2:
        raise ValueError(f"laws: compare at least two laws, got {names!r}")
    if len(set(names)) != len(names):
        raise ValueError(f"laws: each law once, got {names!r}")
    fixed = check_mapping("fixed", fixed)
    for k in fixed:
        if k not in names:
            raise ValueError(f"fixed: {k!r} is not among the laws compared ({', '.join(names)})")
    return lws, fixed


def sorted_grid(name: str, grid: ArrayLike, noise: float | ArrayLike
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A discrimination's measurement points, sorted, each keeping its own error (``noise``: a
    scalar or one per point, > 0): two arrays of shape (N,)."""
    g = as_float_array(name, grid)
    if g.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {g.shape}")
    sig = check_positive("noise", noise)
    sig = np.full(g.shape, float(sig)) if sig.ndim == 0 else sig
    if sig.shape != g.shape:
        raise ValueError(f"noise must be a scalar or have the shape of {name} {g.shape}")
    order = np.argsort(g, kind="stable")
    return g[order], sig[order]


def discriminate(la: _laws.Law, lb: _laws.Law, params_a: Mapping[str, float],
                 grid: NDArray[np.float64], sig: NDArray[np.float64],
                 y_true: NDArray[np.float64],
                 fit: Callable[[_laws.Law, NDArray, NDArray, NDArray, Any], FitResult], *,
                 grid_name: str, vary: str, method: str, n_mc: int, seed: Any,
                 min_points: int | None) -> Discrimination:
    """The discrimination of law B from data of law A (``y_true`` on the sorted ``grid``, errors
    ``sig``) as the range's moving end goes, for any kind of law: ``fit(law, x, y, sigma,
    start)`` fits one (:func:`discrimination`, the compaction one)."""
    ka, kb = len(la.param_names), len(lb.param_names)
    mp = (max(ka, kb) + 2 if min_points is None
          else check_int("min_points", min_points, max(ka, kb) + 1))
    if grid.size < mp:
        raise ValueError(f"{grid_name} has {grid.size} points; at least {mp} are needed")
    if vary == "upper":
        slices = [slice(0, m) for m in range(mp, grid.size + 1)]
        ends = np.array([grid[sl.stop - 1] for sl in slices])
    else:
        slices = [slice(i, grid.size) for i in range(grid.size - mp, -1, -1)]
        ends = np.array([grid[sl.start] for sl in slices])
    delta = np.empty(len(slices))
    power = np.empty(len(slices)) if method == "monte_carlo" else None
    n_mc = check_int("n_mc", n_mc, 2)
    rng = np.random.default_rng(seed)
    for j, sl in enumerate(slices):
        x, s = grid[sl], sig[sl]
        if method == "expected":
            fb = fit(lb, x, y_true[sl], s, None)
            delta[j] = fb.chisqr + kb - ka
        else:
            d = np.empty(n_mc)
            for i in range(n_mc):
                y = y_true[sl] + s * rng.standard_normal(x.size)
                fa = fit(la, x, y, s, dict(params_a))
                fb = fit(lb, x, y, s, None)
                d[i] = fb.aic - fa.aic
            delta[j] = float(d.mean())
            power[j] = float((d > DECISIVE).mean())

    def first(th: float) -> float | None:
        hit = np.flatnonzero(delta >= th)
        return float(ends[hit[0]]) if hit.size else None

    return Discrimination(law_a=la.name, law_b=lb.name, vary=vary, ends=ends,
                          n_points=np.array([sl.stop - sl.start for sl in slices]),
                          delta_aic=delta, power=power, end_weak=first(WEAK),
                          end_decisive=first(DECISIVE), noise=sig, method=method)


def rank_fits(fits: Mapping[str, FitResult], errors: Mapping[str, str], ndata: int, *,
              who: str, checks: Callable[[FitResult], list[str]] | None = None) -> Comparison:
    """Rank fits of several laws to the same data by AICc (the core of every comparison).

    ``fits``: law name -> successful fit; ``errors``: law name -> why its fit failed; ``who``
    names the caller in error messages; ``checks``: the caller's reasons a fit cannot carry a
    conclusion on its data (beyond :func:`fit_degeneracies`). A degenerate best law caps the
    verdict below "decisive" with a :class:`granex.errors.DegenerateFitWarning`.
    """
    if len(fits) < 2:
        raise FitError(f"{who}: fewer than two laws could be fitted: "
                       + "; ".join(f"{k}: {v}" for k, v in errors.items()))
    best_aicc = min(f.aicc for f in fits.values())
    best_bic = min(f.bic for f in fits.values())
    if not math.isfinite(best_aicc):
        raise ValueError(f"{who}: {ndata} points are too few for AICc of these laws")
    raw = {k: math.exp(-0.5 * (f.aicc - best_aicc)) for k, f in fits.items()}
    tot = sum(raw.values())
    rows = [ComparisonRow(law=k, nvarys=f.nvarys, chisqr=f.chisqr,
                          neg2_loglik=f.neg2_loglik, aicc=f.aicc,
                          delta_aicc=f.aicc - best_aicc, weight=raw[k] / tot, bic=f.bic,
                          delta_bic=f.bic - best_bic, success=True, message=f.message)
            for k, f in fits.items()]
    rows.sort(key=lambda r: r.aicc)
    rows += [ComparisonRow(law=k, nvarys=0, chisqr=math.inf, neg2_loglik=math.inf,
                           aicc=math.inf,
                           delta_aicc=math.inf, weight=0.0, bic=math.inf, delta_bic=math.inf,
                           success=False, message=m) for k, m in errors.items()]
    v = verdict(rows[1].delta_aicc, rows[1].neg2_loglik - rows[0].neg2_loglik)
    # the verdict rests on the best law's fit (a degenerate runner-up that fits far worse
    # is still decisively beaten)
    best = fits[rows[0].law]
    caveats = [f"{rows[0].law}: {c}"
               for c in fit_degeneracies(best) + (checks(best) if checks is not None else [])]
    if caveats and v == "decisive":
        v = "weak"
        warnings.warn(
            f"{who}: {rows[0].law} leads {rows[1].law} by dAICc = {rows[1].delta_aicc:.3g}, "
            "but the verdict is not decisive: " + "; ".join(caveats) + "; extend the data "
            "(longer run) or fix the degenerate parameter", DegenerateFitWarning, stacklevel=3)
    return Comparison(table=tuple(rows), best=rows[0].law, verdict=v,
                      fits=MappingProxyType(dict(fits)), caveats=tuple(caveats))


# --------------------------------------------------------------------------- discrimination


@dataclass(frozen=True, eq=False)
class Discrimination:
    """Expected evidence for law A over law B as the range of the data grows.

    Attributes
    ----------
    law_a, law_b : str
    vary : {"upper", "lower"}
        Which end of the range moves: ``"upper"``: points ``grid[0] .. end``;
        ``"lower"``: points ``end .. grid[-1]``.
    ends : ndarray, shape (M,)
        The moving end of the range.
    n_points : ndarray of int, shape (M,)
    delta_aic : ndarray, shape (M,)
        Expected ``AIC_B - AIC_A`` (> 0 favours A). Method ``"expected"``: ``lambda + k_B - k_A``
        with ``lambda`` the chi-square of law B fitted to the noise-free curve of A (the
        noncentrality), since ``E[chi2_A] = N - k_A`` and ``E[chi2_B] ~ lambda + N - k_B``.
        Method ``"monte_carlo"``: the mean over seeded noisy replicates.
    power : ndarray, shape (M,) or None
        Monte Carlo only: fraction of replicates with ``delta_aic > 10``.
    end_weak, end_decisive : float or None
        The first end at which ``delta_aic`` reaches 2 and 10 (None if never).
    noise : ndarray, shape (N,)
        The error of ln tau used on each grid point, in the sorted order of the points.
    method : {"expected", "monte_carlo"}
    """

    law_a: str
    law_b: str
    vary: str
    ends: NDArray
    n_points: NDArray
    delta_aic: NDArray
    power: NDArray | None
    end_weak: float | None
    end_decisive: float | None
    noise: NDArray
    method: str

    def __repr__(self) -> str:
        """The headline numbers only, no arrays (``.report()``: the detail)."""
        return short_repr(self, law_a=self.law_a, law_b=self.law_b, vary=self.vary,
                          end_decisive=self.end_decisive, n_ends=int(np.size(self.ends)))

    def report(self) -> str:
        """The expected delta-AIC against the moving end, and the ends that reach 2 and 10."""
        which = "lower end (range extends down to it)" if self.vary == "lower" else \
            "upper end (range extends up to it)"
        lines = [f"[[Discrimination of {self.law_a} (true) from {self.law_b}, {self.method}]]",
                 f"    {'end':>12} {'points':>7} {'dAIC':>10}" + (
                     f" {'P(dAIC>10)':>11}" if self.power is not None else ""),
                 ]
        for j, e in enumerate(self.ends):
            row = f"    {e:>12.5g} {int(self.n_points[j]):>7} {self.delta_aic[j]:>10.4g}"
            if self.power is not None:
                row += f" {self.power[j]:>11.3g}"
            lines.append(row)

        def fmt(v: float | None) -> str:
            return "never in this grid" if v is None else f"{v:.5g}"

        lines.append(f"    moving {which}: dAIC >= {WEAK:g} from {fmt(self.end_weak)}, "
                     f">= {DECISIVE:g} from {fmt(self.end_decisive)}")
        return "\n".join(lines)


def discrimination(law_a: str | _laws.Law, params_a: Mapping[str, float],
                   law_b: str | _laws.Law, upsilon_grid: ArrayLike, noise: float | ArrayLike, *,
                   vary: Literal["upper", "lower"] = "lower",
                   method: Literal["expected", "monte_carlo"] = "expected",
                   n_mc: int = 50, seed: int | np.random.SeedSequence | None = None,
                   min_points: int | None = None) -> Discrimination:
    """How far the range (or how small the error bars) must be before A and B can be told apart.

    Data are law A with ``params_a`` on sub-ranges of ``upsilon_grid`` with error ``noise`` on
    ln tau (known sigma, so ``AIC = chi^2 + 2k``). For each position of the moving end of the
    range the expected ``delta AIC = AIC_B - AIC_A`` is computed; the paper's question ("the
    three laws cannot be discriminated") becomes: down to which ``Upsilon`` (``vary="lower"``)
    or up to which (``vary="upper"``) must one measure for ``delta AIC > 10``? Smaller error bars
    scale the noise-free ``lambda`` as ``1/noise^2``.

    Parameters
    ----------
    law_a, law_b : str or Law
        The true law and the competitor.
    params_a : mapping
        Parameters of law A.
    upsilon_grid : array_like, shape (N,)
        Measurement points (sorted here), all above law A's ``upsilon0``.
    noise : float or array_like, shape (N,)
        Error of ln tau (0.05 for 5 % errors on tau), > 0; an array gives the error of each
        point of ``upsilon_grid`` as given (it is sorted with the points).
    vary : {"lower", "upper"}
        Which end moves.
    method : {"expected", "monte_carlo"}
        Noise-free noncentrality (fast, deterministic) or seeded Monte Carlo (``n_mc``
        replicates per range).
    n_mc : int
    seed : int or SeedSequence, optional
        Monte Carlo seed.
    min_points : int, optional
        Smallest sub-range (default: parameters of B + 2).

    Returns
    -------
    Discrimination
    """
    la, lb = tau_law(law_a), tau_law(law_b)
    check_choice("vary", vary, ("upper", "lower"))
    check_choice("method", method, ("expected", "monte_carlo"))
    grid, sig = sorted_grid("upsilon_grid", upsilon_grid, noise)
    y_true = np.asarray(la(grid, **dict(params_a)), dtype=np.float64)
    if not np.all(np.isfinite(y_true)):
        raise ValueError("upsilon_grid has points where law A's tau is infinite (at or below "
                         "its upsilon0)")
    return discriminate(la, lb, params_a, grid, sig, y_true,
                        lambda law, x, y, s_, start: fit_law_logs(x, y, s_, law, {}, None,
                                                                  profile=False, start=start),
                        grid_name="upsilon_grid", vary=vary, method=method, n_mc=n_mc,
                        seed=seed, min_points=min_points)

