"""Compaction laws rho(t): fit, comparison and discrimination (laws of observable "rho").

The same machinery as the relaxation-time laws (:mod:`granex.fit._least_squares`: trust-region least
squares, covariance errors, profile-likelihood intervals, AIC/AICc/BIC; the ranking and verdicts
of :mod:`granex.fit._compare`), in the observable ``rho`` itself (absolute errors ``sigma`` of
rho), not in its log.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import digamma

from granex import laws as _laws
from granex._validation import as_float_array, check_choice
from granex.errors import FitError
from granex.fit._checks import (
    ONE_SIGMA,
    check_bounds,
    check_confidence,
    check_fixed,
    check_sigma,
    profile_names,
)
from granex.fit._compare import (
    Comparison,
    Discrimination,
    check_law_list,
    discriminate,
    rank_fits,
    sorted_grid,
)
from granex.fit._least_squares import Problem, solve
from granex.fit._result import FitResult, finish

__all__ = [
    "CompactionFit",
    "check_compaction_data",
    "compaction_discrimination",
    "compaction_law",
    "compare_compaction",
    "fit_compaction",
]

_LINEAR = ("rho_inf", "rho_0")
_LOG_PARAMS = frozenset({"tau", "B"})


def compaction_law(law: str | _laws.Law) -> _laws.Law:
    """The registered compaction law ``law``; a law of another observable is a ValueError."""
    lw = _laws.get_law(law)
    if lw.observable != "rho" or lw.relaxation is None:
        raise ValueError(f"law {lw.name!r} is not a compaction law (it gives {lw.observable} "
                         f"against {lw.variable}); compaction laws: "
                         f"{', '.join(_laws.laws_for('rho'))}")
    return lw


def check_compaction_data(t: ArrayLike, rho: ArrayLike, sigma: ArrayLike | None = None, *,
                          packing_fraction: bool = True
                          ) -> tuple[NDArray, NDArray, NDArray | None]:
    """(t, rho, sigma) as float arrays of shape (N,), or a ValueError naming the problem.

    ``t`` must be finite, >= 0 and strictly increasing (the order of the measurement);
    ``rho`` finite and in (0, 1) for a packing fraction (> 0 otherwise); ``sigma`` > 0,
    a scalar or of shape (N,).
    """
    tt = as_float_array("t", t)
    r = as_float_array("rho", rho)
    if tt.ndim != 1:
        raise ValueError(f"t must be one-dimensional, got shape {tt.shape}")
    if r.shape != tt.shape:
        raise ValueError(f"rho must have the shape of t {tt.shape}, got {r.shape}")
    if tt.size and tt[0] < 0:
        raise ValueError(f"t must be >= 0 (time or tap number since the start), got "
                         f"t[0] = {float(tt[0])!r}")
    steps = np.diff(tt)
    if (steps <= 0).any():
        i = int(np.flatnonzero(steps <= 0)[0])
        raise ValueError(f"t must be strictly increasing (the order of the measurement), got "
                         f"t[{i}] = {float(tt[i])!r} then t[{i + 1}] = {float(tt[i + 1])!r}")
    if packing_fraction:
        bad = (r <= 0) | (r >= 1)
        if bad.any():
            raise ValueError(f"rho must lie in (0, 1) for a packing fraction, got "
                             f"{r[bad][:3].tolist()!r} ({int(bad.sum())} value(s) outside); "
                             "pass packing_fraction=False for a density in other units")
    elif (r <= 0).any():
        raise ValueError(f"rho must be > 0, got {r[r <= 0][:3].tolist()!r}")
    return tt, r, check_sigma(sigma, tt.shape, "t")


@dataclass(frozen=True, eq=False)
class CompactionFit(FitResult):
    """A :class:`FitResult` of a compaction law rho(t), fitted in rho (not in logs).

    The inherited ``x`` holds ``t``, ``y`` holds the data rho and ``residual`` is
    ``rho_model - rho`` (``observable`` is "rho"); ``sigma`` is the absolute error of rho.
    ``params`` has ``rho_inf`` (the density approached), ``rho_0`` (at t = 0), ``tau`` [unit of
    t] and ``beta`` (kww) or ``B`` (knight_log), with ``stderr`` and profile-likelihood
    ``intervals`` (``rho_inf`` and the nonlinear parameters by default).

    Attributes
    ----------
    packing_fraction : bool
        Whether rho was checked (and bounded) as a packing fraction in (0, 1).
    derived, derived_stderr : mapping
        ``delta_rho = rho_inf - rho_0`` (Knight's Delta rho_inf), and for ``kww`` the mean
        relaxation time ``mean_tau = (tau/beta) Gamma(1/beta)`` [unit of t], with standard
        errors by the delta method from the covariance.
    """

    packing_fraction: bool = True
    derived: Mapping[str, float] = field(default_factory=dict)
    derived_stderr: Mapping[str, float] = field(default_factory=dict)

    @property
    def t(self) -> NDArray:
        """The data's times or tap numbers, shape (N,)."""
        return self.x

    @property
    def rho(self) -> NDArray:
        """The data rho, shape (N,)."""
        return self.y

    def _extra_rows(self) -> list:
        return [(k, v, self.derived_stderr[k], "") for k, v in self.derived.items()]

    def report(self) -> str:
        """The fit's report followed by the derived quantities."""
        lines = [FitResult.report(self), "[[Derived]]"]
        for k, v in self.derived.items():
            lines.append(f"    {k:>10} = {v:.6g} +/- {self.derived_stderr[k]:.3g}")
        return "\n".join(lines)


# ------------------------------------------------------------------------- starting values


def _nonlinear_axis(name: str, t: NDArray, bounds: Mapping[str, tuple[float, float]]
                    ) -> NDArray:
    """Candidate values of a nonlinear parameter spanning what the time range can show."""
    lo, hi = bounds[name]
    pos = t[t > 0]
    t_lo = float(pos.min()) if pos.size else 1.0
    t_hi = float(t.max()) if t.max() > 0 else 1.0
    if name == "tau":
        vals = np.geomspace(t_lo / 10.0, t_hi * 30.0, 25)
    elif name == "beta":
        vals = np.array([0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.75, 0.9, 1.0, 1.2, 1.5, 2.0])
    elif name == "B":
        vals = np.geomspace(1e-2, 1e2, 17)
    else:  # pragma: no cover - every compaction law's nonlinear parameter is listed above
        raise KeyError(name)
    vals = vals[(vals > lo) & (vals < hi)]
    return vals if vals.size else np.array([0.5 * (lo + hi) if math.isfinite(hi) else lo + 1.0])


def _linear_solve(phi: NDArray, y: NDArray, w: NDArray, fixed: Mapping[str, float]
                  ) -> tuple[float, dict[str, float]]:
    """Weighted least squares of ``y = rho_inf (1 - phi) + rho_0 phi`` over the free ones."""
    cols = {"rho_inf": 1.0 - phi, "rho_0": phi}
    yy = y.copy()
    for k, v in fixed.items():
        if k in cols:
            yy = yy - v * cols[k]
    free = [k for k in _LINEAR if k not in fixed]
    sw = np.sqrt(w)
    if free:
        d = np.stack([cols[k] for k in free], axis=1) * sw[:, None]
        coef, *_ = np.linalg.lstsq(d, yy * sw, rcond=None)
        r = yy * sw - d @ coef
        out = dict(zip(free, (float(c) for c in coef), strict=True))
    else:
        r = yy * sw
        out = {}
    return float(r @ r), out


def _candidates(law: _laws.Law, t: NDArray, y: NDArray, w: NDArray, fixed: dict[str, float],
                bounds: Mapping[str, tuple[float, float]], n_best: int = 3
                ) -> list[dict[str, float]]:
    """Starting points: (rho_inf, rho_0) solved exactly at each node of a nonlinear grid."""
    axes = [[fixed[k]] if k in fixed else _nonlinear_axis(k, t, bounds).tolist()
            for k in law.nonlinear]
    scored = []
    for combo in itertools.product(*axes):
        nl = dict(zip(law.nonlinear, combo, strict=True))
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):
            phi = law.relaxation(t, **nl)
        if not np.all(np.isfinite(phi)):
            continue
        c2, lin = _linear_solve(phi, y, w, fixed)
        if not math.isfinite(c2):
            continue
        start = {**nl, **lin, **fixed}
        for k in _LINEAR:  # inside the box, as the optimiser needs
            lo, hi = bounds[k]
            start[k] = float(np.clip(start[k], lo + 1e-9 * max(1.0, abs(lo)),
                                     hi - 1e-9 * max(1.0, abs(hi)) if math.isfinite(hi)
                                     else math.inf))
        scored.append((c2, start))
    scored.sort(key=lambda c: c[0])
    return [s for _, s in scored[:n_best]]


def _scales(law: _laws.Law, y: NDArray, start: Mapping[str, float]) -> dict[str, float]:
    ymag = float(np.max(np.abs(y))) or 1.0
    return {k: (ymag if k in _LINEAR else max(abs(start.get(k, 1.0)), 1e-3))
            for k in law.param_names}


# -------------------------------------------------------------------------------- the fit


def fit_compaction_arrays(t: NDArray, y: NDArray, sigma: NDArray | None, law: _laws.Law,
                          fixed: dict[str, float], bounds_user: Mapping | None, *,
                          packing_fraction: bool = True, start: Mapping[str, float] | None = None,
                          profile: bool | Sequence[str] = True,
                          confidence: float = ONE_SIGMA) -> CompactionFit:
    """:func:`fit_compaction` on validated arrays (internal entry point, also for refits)."""
    bounds = check_bounds(law, bounds_user)
    if packing_fraction:
        for k in _LINEAR:
            lo, hi = bounds[k]
            bounds[k] = (max(lo, 0.0), min(hi, 1.0))
    lo_tau, hi_tau = bounds["tau"]
    pos = t[t > 0]
    if lo_tau == 0.0 and pos.size:
        # tau -> 0 is a limit the data cannot resolve (knight_log: rho_0, B and tau collapse
        # into two combinations when every t >> tau): stop at a thousandth of the first time
        bounds["tau"] = (min(1e-3 * float(pos.min()), 0.5 * hi_tau), hi_tau)
    free = [k for k in law.param_names if k not in fixed]
    n, k = t.size, len(free)
    need = k + 1 if sigma is not None else k + 2
    if n < need:
        raise ValueError(
            f"too few points: {n} for the {k} free parameters of law {law.name!r} "
            f"({', '.join(free)}); at least {need} are needed"
            + ("" if sigma is not None else " when sigma is estimated from the scatter"))
    if float(np.ptp(y)) == 0.0 and sigma is None:
        raise ValueError("rho is constant: there is no compaction to fit")
    s = np.ones_like(y) if sigma is None else sigma
    w = 1.0 / s**2
    if start is not None:
        missing = [kk for kk in free if kk not in start]
        if missing:
            raise ValueError(f"start: no value for {', '.join(missing)}")
        cands = [{**dict(start), **fixed}]
    else:
        cands = _candidates(law, t, y, w, fixed, bounds)
    if not cands:
        raise FitError(f"fit of {law.name}: no starting point gives a finite chi-square")

    def predict(params: Mapping[str, float]) -> NDArray:
        return law.evaluate(t, params)

    best = None
    for c in cands:
        problem = Problem(names=law.param_names, bounds=bounds,
                          log_params=_LOG_PARAMS & set(law.param_names),
                          scales=_scales(law, y, c), predict=predict, y=y, sigma=s,
                          sigma_given=sigma is not None)
        try:
            params, res = solve(problem, c, free)
        except ValueError:  # a start outside the box of a user's bounds
            continue
        if res.status > 0 and np.isfinite(res.cost) and (best is None
                                                         or res.cost < best[2].cost):
            best = (problem, params, res)
    if best is None:
        raise FitError(f"fit of {law.name} did not converge from any starting point")
    problem, params, res = best
    problem.scales = _scales(law, y, params)
    params, res = solve(problem, params, free)
    prof = profile_names(profile, ("rho_inf", *law.nonlinear), free)

    def refit(x: NDArray, rho: NDArray, sig: NDArray | None, start_: Mapping | None = None
              ) -> CompactionFit:
        order = np.argsort(x, kind="stable")  # case resamples repeat and shuffle points
        return fit_compaction_arrays(x[order], rho[order],
                                     None if sig is None else sig[order], law, fixed,
                                     bounds_user, packing_fraction=packing_fraction,
                                     start=params if start_ is None else start_,
                                     profile=False, confidence=confidence)

    base = finish(problem, law=law.name, formula=law.formula, params=params, res=res,
                  free=free, fixed=list(fixed), profile=prof, confidence=confidence, x=t,
                  predict=lambda x, p: law.evaluate(np.asarray(x, dtype=np.float64), p),
                  refit=refit, order=law.param_names, observable="rho")
    derived, dse = _derived(law, base)
    return CompactionFit(**{fl.name: getattr(base, fl.name) for fl in fields(FitResult)},
                         packing_fraction=packing_fraction,
                         derived=MappingProxyType(derived),
                         derived_stderr=MappingProxyType(dse))


def _derived(law: _laws.Law, res: FitResult) -> tuple[dict[str, float], dict[str, float]]:
    """delta_rho (and mean_tau for kww) with delta-method errors from the covariance."""
    p = res.params

    def se_of(grad: Mapping[str, float]) -> float:
        return math.sqrt(res.delta_variance(grad))

    out = {"delta_rho": p["rho_inf"] - p["rho_0"]}
    se = {"delta_rho": se_of({"rho_inf": 1.0, "rho_0": -1.0})}
    if law.name == "kww":
        tau, beta = p["tau"], p["beta"]
        g = math.gamma(1.0 / beta)
        mean = tau / beta * g
        # d/dbeta of (tau/beta) Gamma(1/beta) = -(tau/beta^2) Gamma(1/beta) [1 + psi(1/beta)/beta]
        d_beta = -(tau / beta**2) * g * (1.0 + float(digamma(1.0 / beta)) / beta)
        out["mean_tau"] = mean
        se["mean_tau"] = se_of({"tau": mean / tau, "beta": d_beta})
    return out, se


def fit_compaction(t: ArrayLike, rho: ArrayLike, law: str | _laws.Law = "kww",
                   sigma: ArrayLike | None = None, fixed: Mapping[str, float] | None = None,
                   bounds: Mapping[str, tuple[float, float]] | None = None, *,
                   packing_fraction: bool = True, profile: bool | Sequence[str] = True,
                   confidence: float = ONE_SIGMA,
                   start: Mapping[str, float] | None = None) -> CompactionFit:
    """Fit a compaction law rho(t) (``"kww"`` or ``"knight_log"``) by weighted least squares.

    Minimises ``chi^2 = sum_i [(rho_law(t_i) - rho_i) / sigma_i]^2`` (absolute errors of rho).
    Both laws read ``rho = rho_inf + (rho_0 - rho_inf) phi(t)``: ``(rho_inf, rho_0)`` enter
    linearly and are solved exactly at every node of a grid over the nonlinear parameters
    (``tau`` from a tenth of the first positive time to 30 times the last, geometrically;
    ``beta`` from 0.15 to 2; ``B`` from 1e-2 to 1e2); the three best nodes start the
    trust-region refinement of all parameters (``tau`` and ``B`` in logs). Errors and
    intervals as in :func:`granex.fit.fit_law`: covariance standard errors (scaled by the
    reduced chi-square when ``sigma`` is not given) and profile-likelihood intervals, by
    default for ``rho_inf`` and the nonlinear parameters. Unless bounded by the caller, ``tau``
    is kept above a thousandth of the first positive time: below that the data cannot tell
    ``tau`` from 0 (a fit ending there reports ``tau`` in ``at_bounds``).

    Parameters
    ----------
    t : array_like, shape (N,)
        Time or tap number, >= 0 and strictly increasing (``tau`` comes in its unit).
    rho : array_like, shape (N,)
        Packing fraction (in (0, 1)), or a density with ``packing_fraction=False`` (> 0).
    law : {"kww", "knight_log"} or granex.laws.Law
    sigma : float or array_like, shape (N,), optional
        Absolute error of rho, > 0.
    fixed : mapping, optional
        Parameters held, e.g. ``{"beta": 1.0}`` (a simple exponential).
    bounds : mapping, optional
        name -> (low, high), replacing the registry's bounds.
    packing_fraction : bool
        True (default): rho is checked in (0, 1) and ``rho_inf``, ``rho_0`` are bounded to
        [0, 1].
    profile : bool or sequence of str
        Which parameters get profile-likelihood intervals.
    confidence : float
        Level of those intervals (default 0.6827).
    start : mapping, optional
        Starting values (skips the grid).

    Returns
    -------
    CompactionFit

    Raises
    ------
    ValueError
        Non-monotone or negative ``t``, rho outside (0, 1) for a packing fraction, too few
        points for the free parameters, shapes that differ, a law that is not a compaction law.
    granex.errors.FitError
        The fit did not converge.
    """
    lw = compaction_law(law)
    tt, r, s = check_compaction_data(t, rho, sigma, packing_fraction=packing_fraction)
    conf = check_confidence(confidence)
    return fit_compaction_arrays(tt, r, s, lw, check_fixed(lw, fixed), bounds,
                                 packing_fraction=packing_fraction, start=start,
                                 profile=profile, confidence=conf)


def compare_compaction(t: ArrayLike, rho: ArrayLike,
                       laws: Sequence[str | _laws.Law] = _laws.DEFAULT_LAWS["rho"],
                       sigma: ArrayLike | None = None,
                       fixed: Mapping[str, Mapping[str, float]] | None = None, *,
                       packing_fraction: bool = True) -> Comparison:
    """Fit compaction laws to the same rho(t) and rank them by AICc.

    As :func:`granex.fit.compare_laws` (Akaike weights, delta-BIC, the verdict "decisive",
    "weak" or "indistinguishable" between the best law and the runner-up) with the fits of
    :func:`fit_compaction` (no profiles). ``kww`` and ``knight_log`` have four parameters
    each, so the comparison is one of fit quality alone: "indistinguishable" when the time
    range does not reach where the two curves part (a stretched exponential saturates, the
    inverse logarithm does not).

    Parameters
    ----------
    t, rho, sigma
        As for :func:`fit_compaction`.
    laws : sequence of str or Law
        At least two compaction laws.
    fixed : mapping, optional
        law name -> parameters held for that law.
    packing_fraction : bool

    Returns
    -------
    granex.fit.Comparison
    """
    tt, r, s = check_compaction_data(t, rho, sigma, packing_fraction=packing_fraction)
    lws, fixed = check_law_list(laws, compaction_law, fixed)
    fits: dict[str, FitResult] = {}
    errors: dict[str, str] = {}
    for lw in lws:
        fx = check_fixed(lw, fixed.get(lw.name))
        try:
            fits[lw.name] = fit_compaction_arrays(tt, r, s, lw, fx, None,
                                                  packing_fraction=packing_fraction,
                                                  profile=False)
        except FitError as exc:
            errors[lw.name] = str(exc)
    return rank_fits(fits, errors, tt.size, who="compare_compaction",
                     checks=lambda f: compaction_checks(f, tt, r, s))


#: A compaction time tau beyond this many times the data's last time is far outside the data.
TAU_BEYOND_DATA = 100.0
#: An asymptote this many standard errors short of the density already reached is passed.
PASSED_ASYMPTOTE_Z = 3.0


def compaction_checks(res: FitResult, t: NDArray, rho: NDArray, sigma: NDArray | None
                      ) -> list[str]:
    """Why a compaction fit cannot carry a verdict on its data (empty when it can).

    * ``tau`` beyond :data:`TAU_BEYOND_DATA` times the last time of the data: the law's own
      time scale lies far outside what was measured;
    * an asymptote ``rho_inf`` the data have already passed (compaction that goes up and a
      ``rho_inf`` more than :data:`PASSED_ASYMPTOTE_Z` combined standard errors below the
      density reached over the last 5 % of the points, or the mirror image going down).
    """
    out = []
    p, e = dict(res.params), dict(res.stderr)
    t_max = float(np.max(t))
    if "tau" in p and p["tau"] > TAU_BEYOND_DATA * t_max:
        out.append(f"tau = {p['tau']:.3g} lies far outside the data (last time {t_max:.3g}, "
                   f"{p['tau'] / t_max:.3g} times beyond)")
    if "rho_inf" in p and "rho_0" in p:
        k = max(1, int(math.ceil(0.05 * t.size)))
        reached = float(np.mean(rho[-k:]))
        se_reached = (float(np.sqrt(np.mean(sigma[-k:] ** 2) / k)) if sigma is not None
                      else 0.0)
        se = math.hypot(float(e.get("rho_inf", math.nan)), se_reached)
        up = p["rho_inf"] >= p["rho_0"]
        short = (reached - p["rho_inf"]) if up else (p["rho_inf"] - reached)
        if math.isfinite(se) and se > 0 and short > PASSED_ASYMPTOTE_Z * se:
            out.append(f"rho_inf = {p['rho_inf']:.4g} lies {short / se:.3g} standard errors "
                       f"{'below' if up else 'above'} the density already reached "
                       f"({reached:.4g}): an asymptote the data have passed")
    return out


def compaction_discrimination(law_a: str | _laws.Law, params_a: Mapping[str, float],
                              law_b: str | _laws.Law, t_grid: ArrayLike,
                              noise: float | ArrayLike, *,
                              vary: Literal["upper", "lower"] = "upper",
                              method: Literal["expected", "monte_carlo"] = "expected",
                              n_mc: int = 50, seed: int | np.random.SeedSequence | None = None,
                              min_points: int | None = None,
                              packing_fraction: bool = True) -> Discrimination:
    """How long one must tap (or how small the error bars) before two compaction laws part.

    The counterpart of :func:`granex.fit.discrimination` for rho(t): data are law A with
    ``params_a`` on sub-ranges of ``t_grid`` with absolute error ``noise`` on rho (known sigma,
    ``AIC = chi^2 + 2k``); for each position of the moving end the expected
    ``delta AIC = AIC_B - AIC_A`` is the chi-square of law B fitted to the noise-free curve of
    A plus ``k_B - k_A`` (method "expected"), or the mean over seeded noisy replicates
    ("monte_carlo", with the fraction beyond 10 as ``power``). ``vary="upper"`` (default):
    points ``t_grid[0] .. end``, i.e. how many taps are needed.

    Parameters
    ----------
    law_a, law_b : str or Law
        The true compaction law and the competitor.
    params_a : mapping
        Parameters of law A.
    t_grid : array_like, shape (N,)
        Measurement times or tap numbers (sorted here), >= 0.
    noise : float or array_like, shape (N,)
        Absolute error of rho, > 0.
    vary : {"upper", "lower"}
    method : {"expected", "monte_carlo"}
    n_mc : int
    seed : int or SeedSequence, optional
    min_points : int, optional
        Smallest sub-range (default: parameters of B + 2).
    packing_fraction : bool
        As for :func:`fit_compaction`.

    Returns
    -------
    granex.fit.Discrimination
        ``ends`` are times (or tap numbers).
    """
    la, lb = compaction_law(law_a), compaction_law(law_b)
    check_choice("vary", vary, ("upper", "lower"))
    check_choice("method", method, ("expected", "monte_carlo"))
    grid, sig = sorted_grid("t_grid", t_grid, noise)
    if grid.size and grid[0] < 0:
        raise ValueError(f"t_grid must be >= 0, got {float(grid[0])!r}")
    if (np.diff(grid) <= 0).any():
        raise ValueError("t_grid must not repeat a time")
    y_true = np.asarray(la(grid, **dict(params_a)), dtype=np.float64)

    def fit(law: _laws.Law, x: NDArray, y: NDArray, s_: NDArray, start: Any) -> CompactionFit:
        return fit_compaction_arrays(x, y, s_, law, {}, None, packing_fraction=packing_fraction,
                                     profile=False, start=start)

    return discriminate(la, lb, params_a, grid, sig, y_true, fit, grid_name="t_grid",
                        vary=vary, method=method, n_mc=n_mc, seed=seed, min_points=min_points)
