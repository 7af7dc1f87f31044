"""fit_law (weighted least squares of a relaxation law in ln tau) and fit_vft_p."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import optimize

from granex import laws as _laws
from granex._validation import as_float_array, check_positive, check_scalar
from granex.errors import FitError
from granex.fit._checks import (
    ONE_SIGMA,
    check_bounds,
    check_confidence,
    check_data,
    check_fixed,
    profile_names,
    tau_law,
    threshold_checks,
    warn_at_bounds,
    warn_data,
)
from granex.fit._least_squares import LOG_RANGE, PENALTY, Problem, at_optimum, solve
from granex.fit._linear_grid import linear_grid
from granex.fit._result import FitResult, finish
from granex.fit._starts import basis_candidates, model_candidates, nonlinear_grid

__all__ = ["fit_law", "fit_law_logs", "fit_vft_p"]


# ----------------------------------------------------------------------------- fit_law


def _linear_part(law: _laws.Law, u: NDArray, y: NDArray, w: NDArray, fixed: dict[str, float],
                 bounds: dict[str, tuple[float, float]], nl: Mapping[str, float]
                 ) -> tuple[float, float, NDArray] | None:
    """(ln A, B, basis) solved exactly for the nonlinear parameters ``nl``."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        g = law.basis(u, **{k: nl[k] for k in law.nonlinear})
        if "A" not in fixed and "B" not in fixed:
            # linear_grid's closed form (weighted, centred), written out for one basis
            sw = float(w.sum())
            ym = float(w @ y) / sw
            gm = float(g @ w) / sw
            dg = g - gm
            sgg = float((dg * dg) @ w)
            bb = max(float(dg @ (w * (y - ym))) / sgg if sgg > 0 else 0.0,
                     max(bounds["B"][0], 0.0))
            la = ym - bb * gm
            if not (math.isfinite(gm) and math.isfinite(bb) and abs(la) < LOG_RANGE):
                return None
            return la, min(bb, bounds["B"][1]), g
    ln_a = math.log(fixed["A"]) if "A" in fixed else None
    chi2, la, bb, _ = linear_grid(y, w, g[None, :], ln_a=ln_a, b=fixed.get("B"),
                                  b_min=max(bounds["B"][0], 0.0))
    if not np.isfinite(chi2[0]):
        return None
    return float(la[0]), float(min(bb[0], bounds["B"][1])), g


def _profile_chi2(law: _laws.Law, u: NDArray, y: NDArray, w: NDArray,
                  fixed: dict[str, float], bounds: dict[str, tuple[float, float]],
                  nl: Mapping[str, float], key: str):
    """v -> the exact profile chi^2 with the nonlinear parameter ``key`` at v (the others at
    ``nl``): :func:`_linear_part`'s result, the same operations in the same order, with the
    sums of the data taken once (Brent's minimum and the profile intervals evaluate it
    dozens of times). Call it inside ``np.errstate(all="ignore")``."""
    if "A" in fixed or "B" in fixed:
        def general(v: float) -> float:
            lin = _linear_part(law, u, y, w, fixed, bounds, {**nl, key: v})
            if lin is None:
                return math.inf
            la, bb, g = lin
            r = y - la - bb * g
            c2 = float(w @ (r * r))
            return c2 if math.isfinite(c2) else math.inf
        return general
    kw = {k: nl[k] for k in law.nonlinear}
    basis = law.basis
    sw = float(w.sum())
    ym = float(w @ y) / sw
    wy = w * (y - ym)
    b_lo, b_hi = max(bounds["B"][0], 0.0), bounds["B"][1]

    def chi2(v: float) -> float:
        kw[key] = v
        g = basis(u, **kw)
        gm = float(g @ w) / sw
        dg = g - gm
        sgg = float((dg * dg) @ w)
        bb = max(float(dg @ wy) / sgg if sgg > 0 else 0.0, b_lo)
        la = ym - bb * gm
        if not (math.isfinite(gm) and math.isfinite(bb) and abs(la) < LOG_RANGE):
            return math.inf
        r = y - la - min(bb, b_hi) * g
        c2 = float(w @ (r * r))
        return c2 if math.isfinite(c2) else math.inf

    return chi2


def _profile_slope(law: _laws.Law, u: NDArray, y: NDArray, w: NDArray,
                   fixed: dict[str, float], bounds: dict[str, tuple[float, float]]):
    """v -> d chi^2 / d upsilon0 of the exact profile (a law of one nonlinear parameter,
    ``upsilon0``, with ``basis_slope``, A and B free; else None): at the profile's optimum
    (ln A, B) the chi^2 is stationary in them, so only upsilon0's own term remains,
    ``-2 B sum_i w_i r_i dg_i/d upsilon0``. Call it inside ``np.errstate(all="ignore")``."""
    if (law.basis_slope is None or law.nonlinear != ("upsilon0",) or "A" in fixed
            or "B" in fixed):
        return None
    basis, slope = law.basis, law.basis_slope
    sw = float(w.sum())
    ym = float(w @ y) / sw
    wy = w * (y - ym)
    b_lo, b_hi = max(bounds["B"][0], 0.0), bounds["B"][1]

    def d_chi2(v: float) -> float:
        g = basis(u, upsilon0=v)
        gm = float(g @ w) / sw
        dg = g - gm
        sgg = float((dg * dg) @ w)
        bb = min(max(float(dg @ wy) / sgg if sgg > 0 else 0.0, b_lo), b_hi)
        r = y - (ym - bb * gm) - bb * g
        d = -2.0 * bb * float((w * r) @ slope(u, g, upsilon0=v)[0])
        return d if math.isfinite(d) else math.nan

    return d_chi2


#: :func:`_varpro_1d`'s answer for a start that cannot beat a better one
_BEATEN = object()


class _Joined(Exception):
    """A start's search has entered a better start's basin (:func:`_varpro_solve`)."""


def _varpro_solve(law: _laws.Law, u: NDArray, y: NDArray, s: NDArray, w: NDArray,
                  fixed: dict[str, float], bounds: dict[str, tuple[float, float]],
                  start: Mapping[str, float], beat: float = math.inf,
                  better: Mapping[str, float] | None = None
                  ) -> tuple[dict[str, float], float, str] | None:
    """Minimise chi^2 over the free nonlinear parameters with (ln A, B) profiled out exactly:
    (parameters, chi^2, the solver's message); None where it fails, or where this start
    cannot give a chi^2 below ``beat`` (another start's, see :func:`_varpro_1d`), or where its
    least-squares search enters the basin of ``better`` (that start's optimum, of chi^2
    ``beat``): a point within 3 % of it in each parameter's scale (:func:`_scales`: the
    largest |upsilon| for upsilon0, |p| for p), chi^2 within 1 % of ``beat``, from which
    Levenberg-Marquardt steps reach it to 1e-6 of those scales (assumed: the search would
    have ended at that minimum too)."""
    free_nl = [k for k in law.nonlinear if k not in fixed]
    tries = [3]

    def predict(params: Mapping[str, float]) -> NDArray:
        lin = _linear_part(law, u, y, w, fixed, bounds, params)
        if lin is None:
            return np.full(u.shape, np.inf)
        la, bb, g = lin
        with np.errstate(invalid="ignore", over="ignore"):
            fit = la + bb * g
        if better is not None and tries[0] > 0:
            _check_joined(params, fit)
        return fit

    sc = _scales(law, u, better) if better is not None else {}

    def _check_joined(params: Mapping[str, float], fit: NDArray) -> None:
        near = all(abs(params[k] - better[k]) <= 0.03 * sc[k] for k in free_nl)
        if not near or not float(w @ (y - fit) ** 2) <= 1.01 * beat:
            return
        tries[0] -= 1
        lm = _varpro_gauss_newton(law, u, y, w, fixed, bounds, params)
        if lm is not None and all(abs(lm[0][k] - better[k]) <= 1e-6 * sc[k] for k in free_nl):
            raise _Joined

    nl_start = {k: start[k] for k in law.nonlinear}
    one = _varpro_1d(law, u, y, w, fixed, bounds, nl_start, free_nl, beat)
    if one is _BEATEN:
        return None
    if one is None and len(free_nl) > 1:
        one = _varpro_gauss_newton(law, u, y, w, fixed, bounds, nl_start)
    if one is not None:
        nl, message = one
    elif free_nl:
        problem = Problem(names=tuple(law.nonlinear), bounds=bounds, log_params=frozenset(),
                          scales=_scales(law, u, start), predict=predict, y=y, sigma=s,
                          sigma_given=True)

        def rows(z: NDArray) -> NDArray:
            """Problem.residuals at many points: the basis and (ln A, B) of each in one go."""
            vals = {k: np.full((z.shape[0], 1), float(nl_start[k])) for k in law.nonlinear}
            for i, k in enumerate(free_nl):
                vals[k] = (z[:, i] * problem.scales[k])[:, None]
            with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
                g = law.basis(u[None, :], **vals)
                chi2, la, bb, _ = linear_grid(y, w, g, ln_a=None, b=None,
                                              b_min=max(bounds["B"][0], 0.0))
                r = (la[:, None] + np.minimum(bb, bounds["B"][1])[:, None] * g - y) / s
            r[~np.isfinite(chi2)] = np.inf
            return np.where(np.isfinite(r), r, PENALTY)

        try:
            nl, res = solve(problem, nl_start, free_nl, max_nfev=400 * (len(free_nl) + 1),
                            rows=None if "A" in fixed or "B" in fixed else rows)
        except _Joined:
            return None
        if res.status <= 0 or not np.isfinite(res.cost):
            return None
        message = str(res.message)
    else:
        nl, message = nl_start, "linear parameters solved exactly"
    lin = _linear_part(law, u, y, w, fixed, bounds, nl)
    if lin is None:
        return None
    la, bb, g = lin
    r = (y - la - bb * g) / s
    out = {**nl, "A": math.exp(la), "B": bb, **fixed}
    return out, float(r @ r), message



def _varpro_1d(law: _laws.Law, u: NDArray, y: NDArray, w: NDArray, fixed: dict[str, float],
               bounds: dict[str, tuple[float, float]], nl_start: Mapping[str, float],
               free_nl: Sequence[str], beat: float = math.inf):
    """One free nonlinear parameter: the minimum of the exact profile chi^2 between the
    start's neighbours on the starting grid (the root of its derivative, else Brent's bounded
    minimum); None (search with least squares) for more parameters, or where the minimum lies
    at an end of that bracket; ``_BEATEN`` where the derivative shows no minimum inside the
    bracket and chi^2 at its three nodes exceeds ``beat`` (a better start's chi^2: this one
    cannot win, short of structure finer than the grid, which the grid search assumes
    away)."""
    if len(free_nl) != 1:
        return None
    key = free_nl[0]
    v0 = float(nl_start[key])
    lo_b, hi_b = bounds[key]
    grid = np.sort(nonlinear_grid(key, u, bounds))
    below, above = grid[grid < v0], grid[grid > v0]
    a = float(below[-1]) if below.size else lo_b
    b = float(above[0]) if above.size else hi_b
    if not (math.isfinite(a) and math.isfinite(b) and a < v0 < b):
        return None
    nl = dict(nl_start)
    chi2 = _profile_chi2(law, u, y, w, fixed, bounds, nl, key)
    scale = max(abs(v0), float(np.max(np.abs(u))) or 1.0)
    edge = 1e-6 * (b - a)
    with np.errstate(all="ignore"):
        d_chi2 = _profile_slope(law, u, y, w, fixed, bounds)
        inside = d_chi2 is not None and d_chi2(a) < 0.0 < d_chi2(b)
        if (d_chi2 is not None and not inside and math.isfinite(beat)
                and min(chi2(a), chi2(v0), chi2(b)) > beat):
            return _BEATEN
        root = _slope_root(d_chi2, chi2, a, v0, b, 1e-12 * scale, edge) if inside else None
        if root is not None:
            nl[key] = root[0]
            return nl, (f"root of the profile chi-square's derivative ({root[1]} evaluations "
                        "of each)")
        res = optimize.minimize_scalar(chi2, bounds=(a, b), method="bounded",
                                       options={"xatol": 1e-12 * scale, "maxiter": 200})
    v = float(res.x)
    if not res.success or not math.isfinite(res.fun) or v - a <= edge or b - v <= edge:
        return None
    nl[key] = v
    return nl, f"Brent's bounded minimum of the profile chi-square ({res.nfev} evaluations)"


def _varpro_gauss_newton(law: _laws.Law, u: NDArray, y: NDArray, w: NDArray,
                         fixed: dict[str, float], bounds: dict[str, tuple[float, float]],
                         nl_start: Mapping[str, float], max_iter: int = 100):
    """All nonlinear parameters free, (ln A, B) free: Levenberg-Marquardt steps on the
    profiled residual with its exact Jacobian (Golub & Pereyra's, from the law's
    ``basis_slope``), each step's (ln A, B) in closed form: (parameters, message), or None
    (search with least squares) where a step leaves the bounds, B reaches its bound 0, or
    the steps do not settle in ``max_iter`` (2 x 2 solves in place of least_squares' calls,
    the same minimum: stationary to rounding, checked by the caller's tests)."""
    keys = law.nonlinear
    if (law.basis_slope is None or len(keys) < 2 or any(k in fixed for k in keys)
            or "A" in fixed or "B" in fixed or bounds["B"] != (0.0, math.inf)):
        return None
    basis, slope = law.basis, law.basis_slope
    lo = np.array([bounds[k][0] for k in keys])
    hi = np.array([bounds[k][1] for k in keys])
    sw = float(w.sum())
    ym = float(w @ y) / sw
    wy = w * (y - ym)
    rw = np.sqrt(w)

    def project(theta: NDArray):
        """(chi^2, g, B, residual) at ``theta``; None where B <= 0 or g is not finite."""
        g = basis(u, **dict(zip(keys, theta.tolist(), strict=True)))
        gm = float(g @ w) / sw
        dg = g - gm
        sgg = float((dg * dg) @ w)
        if not (math.isfinite(sgg) and sgg > 0):
            return None
        bb = float(dg @ wy) / sgg
        r = y - (ym - bb * gm) - bb * g
        c2 = float(w @ (r * r))
        if not (bb > 0 and math.isfinite(c2) and abs(ym - bb * gm) < LOG_RANGE):
            return None
        return c2, g, bb, r, dg, sgg

    theta = np.array([float(nl_start[k]) for k in keys])
    scale = np.maximum(np.abs(theta), np.array(
        [float(np.max(np.abs(u))) or 1.0 if k == "upsilon0" else 1e-3 for k in keys]))
    with np.errstate(all="ignore"):
        cur = project(theta)
        if cur is None:
            return None
        lam = 1e-3
        for steps in range(1, max_iter + 1):  # noqa: B007 (named in the message)
            c2, g, bb, r, dg, sgg = cur
            jac = np.empty((u.size, len(keys)))
            for i, x in enumerate(slope(u, g, **dict(zip(keys, theta.tolist(), strict=True)))):
                # d(residual)/d theta_i with (ln A, B) re-solved (Golub & Pereyra): the
                # projection of B dg/dtheta off the span of (1, g), and B's own response
                xc = x - float(x @ w) / sw
                jac[:, i] = -rw * (bb * (xc - float(dg @ (w * xc)) / sgg * dg)
                                   + float(x @ (w * r)) / sgg * dg)
            e = rw * r
            jtj = jac.T @ jac
            grad = jac.T @ e
            if not (np.all(np.isfinite(jtj)) and np.all(np.isfinite(grad))):
                return None
            diag = np.diag(jtj).copy()
            done = False
            while True:
                try:
                    step = np.linalg.solve(jtj + lam * np.diag(diag), -grad)
                except np.linalg.LinAlgError:
                    return None
                # settled: a step of nearly Gauss-Newton's length (not one damped to nothing
                # against a bound) that would move the parameters by rounding only
                done = lam <= 1.0 and bool(np.all(np.abs(step) <= 1e-10 * scale))
                trial = theta + step
                if not (np.all(trial > lo) and np.all(trial < hi)):
                    return None  # towards a bound: least squares' reflective steps
                new = project(trial)
                if new is not None and new[0] <= c2:
                    theta, cur = trial, new
                    lam = max(lam / 3.0, 1e-12)
                    break
                if done:
                    break
                lam *= 4.0
                if lam > 1e12:
                    return None
            if done:
                break
        else:
            return None
    return (dict(zip(keys, theta.tolist(), strict=True)),
            f"Levenberg-Marquardt on the profiled residual ({steps} steps)")


def _slope_root(d_chi2, chi2, a: float, v0: float, b: float, xtol: float, edge: float
                ) -> tuple[float, int] | None:
    """The profile's minimum in (a, b) as the root of its analytic derivative ``d_chi2``
    (Brent's root finder, about ten evaluations where the bounded minimiser needs 10-25),
    given that it changes sign from - at ``a`` to + at ``b``: the root if it lies clear of
    both ends, is a minimum (the derivative's sign just around it) and is no worse than the
    start ``v0``; else None (the caller minimises chi^2 itself)."""
    v, info = optimize.brentq(d_chi2, a, b, xtol=xtol, rtol=4 * np.finfo(float).eps,
                              full_output=True, disp=False)
    h = 1e-7 * (b - a)
    if (not info.converged or v - a <= edge or b - v <= edge or not chi2(v) <= chi2(v0)
            or not d_chi2(v - h) < 0.0 < d_chi2(v + h)):
        return None
    return float(v), info.function_calls + 2


def _linear_profile(law: _laws.Law, u: NDArray, y: NDArray, w: NDArray,
                    fixed: dict[str, float], bounds: dict[str, tuple[float, float]],
                    params: Mapping[str, float], free: Sequence[str]):
    """The exact profile chi^2 of a law's one free nonlinear parameter: with it held, only
    (ln A, B) remain, solved in closed form (where A and B have the registry's bounds, which
    that solution honours); None for any other case."""
    nl_free = [k for k in law.nonlinear if k in free]
    if (len(nl_free) != 1 or "A" in fixed or "B" in fixed or bounds["A"] != (0.0, math.inf)
            or bounds["B"][1] != math.inf):
        return None
    chi2 = _profile_chi2(law, u, y, w, fixed, bounds, dict(params), nl_free[0])

    def profiled(name: str, v: float) -> float | None:
        if name != nl_free[0]:
            return None
        with np.errstate(all="ignore"):
            c2 = chi2(v)
        return c2 if math.isfinite(c2) else None

    return profiled


def _inside(params: Mapping[str, float], bounds: dict[str, tuple[float, float]],
            free: Sequence[str], law: _laws.Law, u: NDArray) -> bool:
    """Whether every free parameter lies clear of its bounds (by more than the 1e-6 of
    :func:`~granex.fit._result.finish`'s at-bound test, in the fit's own scales)."""
    sc = _scales(law, u, params)
    for k in free:
        lo, hi = bounds[k]
        v = params[k]
        tol = 1e-5 * (abs(v) if k == "A" else max(abs(v), sc[k]))
        if not (math.isfinite(v) and v - lo > tol and hi - v > tol):
            return False
    return True


def _scales(law: _laws.Law, u: NDArray, start: Mapping[str, float]) -> dict[str, float]:
    sc = {}
    umag = float(np.max(np.abs(u))) or 1.0
    for k in law.param_names:
        if k == "upsilon0":
            sc[k] = umag
        elif k == "B":
            sc[k] = abs(start.get("B", 0.0)) or 1.0
        else:
            sc[k] = max(abs(start.get(k, 1.0)), 1e-3) if k != "A" else 1.0
    return sc


def _starts(law: _laws.Law, u: NDArray, y: NDArray, w: NDArray, fixed: dict[str, float],
            bounds: Mapping[str, tuple[float, float]], free: list[str],
            start: Mapping[str, float] | None) -> list[dict[str, float]]:
    """The starting points of a fit: ``start`` (within the bounds), else the law's own."""
    if start is not None:
        missing = [kk for kk in free if kk not in start]
        if missing:
            raise ValueError(f"start: no value for {', '.join(missing)}")
        cand = {**dict(start), **fixed}
        for kk in free:
            lo, hi = bounds[kk]
            cand[kk] = float(np.clip(cand[kk], lo, hi))
        return [cand]
    if law.basis is not None:
        return basis_candidates(law, u, y, w, fixed, bounds)
    if law.name == "model":
        return model_candidates(law, u, y, w, fixed, bounds)
    mid = {kk: 0.5 * (lo + hi) if math.isfinite(lo + hi) else 1.0
           for kk, (lo, hi) in bounds.items()}
    return [{**mid, **fixed}]


def fit_law_logs(u: NDArray, y: NDArray, sigma: NDArray | None, law: _laws.Law,
                 fixed: dict[str, float], bounds_user: Mapping | None, *,
                 start: Mapping[str, float] | None = None, profile: bool | Sequence[str] = True,
                 confidence: float = ONE_SIGMA) -> FitResult:
    """fit_law on validated arrays with ln tau given (internal entry point, also for refits)."""
    bounds = check_bounds(law, bounds_user)
    free = [k for k in law.param_names if k not in fixed]
    n, k = u.size, len(free)
    if n < k:
        raise ValueError(f"fewer points ({n}) than free parameters ({k}: {', '.join(free)}) "
                         f"of law {law.name!r}")
    if sigma is None and n <= k:
        raise ValueError(f"{n} points for {k} free parameters of law {law.name!r}: without "
                         "sigma the error must be estimated from the scatter, which needs more "
                         "points than parameters")
    threshold_checks(law, u, fixed, bounds)
    s = np.ones_like(y) if sigma is None else sigma
    w = 1.0 / s**2
    cands = _starts(law, u, y, w, fixed, bounds, free, start)
    if not cands:
        raise FitError(f"fit of {law.name}: no starting point gives a finite chi-square")

    def predict_data(params: Mapping[str, float]) -> NDArray:
        return law.evaluate(u, params)

    best = None
    if law.basis is not None and start is None:
        # variable projection: only the nonlinear parameters are searched, (ln A, B) exact
        for c in cands:  # the best node first: its chi^2 lets the others be dismissed
            vp = _varpro_solve(law, u, y, s, w, fixed, bounds, c,
                               math.inf if best is None else best[1],
                               None if best is None else best[0])
            if vp is not None and (best is None or vp[1] < best[1]):
                best = vp
        cands = [] if best is None else [best[0]]
        if best is not None and _inside(best[0], bounds, free, law, u):
            # an interior optimum of the projection is the optimum of the full problem: its
            # covariance needs only the Jacobian there (no second search over all parameters)
            params = best[0]
            problem = Problem(
                names=law.param_names, bounds=bounds, log_params=frozenset({"A"}),
                scales=_scales(law, u, params), predict=predict_data, y=y, sigma=s,
                sigma_given=sigma is not None,
                profiled=_linear_profile(law, u, y, w, fixed, bounds, params, free),
            )
            cands, best = [], (problem, params, at_optimum(problem, params, free, best[2]))
        else:
            best = None
    for c in cands:
        problem = Problem(
            names=law.param_names, bounds=bounds, log_params=frozenset({"A"}),
            scales=_scales(law, u, c), predict=predict_data, y=y, sigma=s,
            sigma_given=sigma is not None,
        )
        params, res = solve(problem, c, free)
        if res.status > 0 and (best is None or res.cost < best[2].cost):
            best = (problem, params, res)
    if best is None:
        raise FitError(f"fit of {law.name} did not converge from any starting point")
    problem, params, res = best
    if cands:
        # re-centre the scales on the optimum and polish (better-conditioned covariance)
        problem.scales = _scales(law, u, params)
        params, res = solve(problem, params, free)
    prof = profile_names(profile, law.nonlinear, free)

    def refit(x: NDArray, ln_tau: NDArray, sig: NDArray | None, start_: Mapping | None = None
              ) -> FitResult:
        return fit_law_logs(x, ln_tau, sig, law, fixed, bounds_user,
                            start=params if start_ is None else start_, profile=False,
                            confidence=confidence)

    return finish(problem, law=law.name, formula=law.formula, params=params, res=res,
                  free=free, fixed=list(fixed), profile=prof, confidence=confidence, x=u,
                  predict=lambda x, p: law.evaluate(np.asarray(x, dtype=np.float64), p),
                  refit=refit, order=law.param_names)


def fit_law(upsilon: ArrayLike, tau: ArrayLike, law: str | _laws.Law,
            sigma: ArrayLike | None = None, fixed: Mapping[str, float] | None = None,
            bounds: Mapping[str, tuple[float, float]] | None = None, *,
            profile: bool | Sequence[str] = True, confidence: float = ONE_SIGMA,
            start: Mapping[str, float] | None = None, n: float | None = None) -> FitResult:
    """Fit a relaxation law to tau(upsilon) by weighted least squares in ln tau.

    Minimises ``chi^2 = sum_i [(ln tau_law(upsilon_i) - ln tau_i) / sigma_i]^2``: relative
    errors of tau, ``sigma`` being the error of ln tau.

    Starting values are automatic. For the laws ``ln tau = ln A + B g(upsilon; upsilon0, p)``
    (``vft``, ``vft_p``, ``arrhenius``, ``sqrt_vft``) ``(ln A, B)`` are linear: they are solved
    exactly (``B >= 0``) at every node of a grid over the nonlinear parameters (``upsilon0``
    from just below the smallest ``upsilon`` down to its lower bound, geometrically spaced
    towards the data; ``p`` from 0.1 to 10), and the best nodes start the refinement of the
    nonlinear parameters with ``(ln A, B)`` still solved exactly (Brent's bounded minimum
    between the neighbouring nodes for one nonlinear parameter, else scipy's
    ``least_squares``, trust-region reflective, bounds of :data:`granex.laws.LAWS`); an
    optimum clear of the bounds is the fit's, otherwise all parameters are refined together.
    For the ``model`` law, a grid over ``(upsilon0, B)`` with ``ln A`` profiled out, and
    ``beta`` started at 1, 2 and 4.

    Standard errors come from the covariance ``(J^T J)^-1`` at the optimum (central-difference
    Jacobian). If ``sigma`` is not given, the errors are estimated from the scatter: the
    covariance is scaled by the reduced chi-square (``FitResult.scale_covar``).
    Profile-likelihood intervals (``FitResult.intervals``) are computed for the nonlinear
    parameters (``upsilon0``, ``p``, ``beta``): the values where the chi-square minimised over
    the other parameters rises by ``chi2.ppf(confidence, 1)`` (sigma given), or by
    ``chisqr_min F(confidence; 1, N - k) / (N - k)`` (sigma estimated; the F test of lmfit's
    ``conf_interval``).

    Parameters
    ----------
    upsilon : array_like, shape (N,)
        Control variable (Upsilon [m^1/2], or a temperature, ...), finite.
    tau : array_like, shape (N,)
        Relaxation times (or any positive quantity, e.g. a viscosity), > 0.
    law : str or granex.laws.Law
        A name of :data:`granex.laws.LAWS` ("vft", "vft_p", "arrhenius", "sqrt_vft", "model").
    sigma : float or array_like, shape (N,), optional
        Error of ln tau (the relative error of tau), > 0.
    fixed : mapping, optional
        Parameters held at given values, e.g. ``{"p": 1.0}``.
    bounds : mapping, optional
        name -> (low, high), replacing the registry's bounds. ``upsilon0`` is in any case kept
        below the smallest ``upsilon``.
    profile : bool or sequence of str
        Which parameters get profile-likelihood intervals (True: the nonlinear ones).
    confidence : float
        Level of those intervals (default 0.6827, one sigma).
    start : mapping, optional
        Starting values (skips the automatic search).
    n : float, optional
        For the ``model`` law: fluctuations per cycle held fixed (default
        :data:`granex.laws.MODEL_N`).

    Returns
    -------
    FitResult

    Raises
    ------
    ValueError
        Non-positive or non-finite tau, non-finite upsilon, shapes that differ, fewer points
        than free parameters, all (or some) points at or below a fixed ``upsilon0``.
    granex.errors.FitError
        The fit did not converge.
    """
    lw = tau_law(law)
    if n is not None:
        if lw.name != "model":
            raise ValueError(f"n applies to the 'model' law only, not {lw.name!r}")
        lw = replace(lw, options=MappingProxyType({"n": check_scalar("n", n, minimum=1.0,
                                                                     exclusive=True)}))
    u, y, s = check_data(upsilon, tau, sigma)
    conf = check_confidence(confidence)
    held = check_fixed(lw, fixed)
    warn_data("fit_law", u, y, len(lw.param_names) - len(held))
    res = fit_law_logs(u, y, s, lw, held, bounds, start=start, profile=profile,
                       confidence=conf)
    warn_at_bounds("fit_law", lw.name, res)
    return res


def fit_vft_p(upsilon: ArrayLike, ln_tau: ArrayLike) -> FitResult:
    """The VFT-p fit of :func:`fit_law`, in logs: ``ln tau = ln A + B/(Upsilon - Upsilon0)^p``.

    All four parameters free within the law's bounds, no ``sigma`` (unweighted least squares in
    ``ln tau``), no profile intervals: what ``fit_law(upsilon, tau, "vft_p", profile=False)``
    computes, from ``ln tau`` (which may exceed ln of the largest double). It is the one VFT-p
    fitter of granex; :func:`effective_vft` fits a model's own curve with it.

    Parameters
    ----------
    upsilon : array_like, shape (N,)
        Upsilon [m^1/2], > 0.
    ln_tau : array_like, shape (N,)
        ln of the relaxation time [ln s], finite.

    Returns
    -------
    FitResult
        As :func:`fit_law` with ``profile=False``.
    """
    u = as_float_array("upsilon", upsilon)
    y = as_float_array("ln_tau", ln_tau)
    if u.ndim != 1 or u.shape != y.shape:
        raise ValueError(f"upsilon and ln_tau must be 1-D of the same length, got shapes "
                         f"{u.shape} and {y.shape}")
    check_positive("upsilon", u)
    return fit_law_logs(u, y, None, _laws.get_law("vft_p"), {}, None, profile=False)
