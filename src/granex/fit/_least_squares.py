"""The weighted least squares behind every fit of granex.fit: the problem, its solution
and the statistics at the optimum (criteria, covariance, profile-likelihood intervals).

A fit minimises ``chi^2 = sum_i [(m_i(theta) - y_i) / sigma_i]^2`` with ``y = ln tau`` and
``m`` the model's ln tau, by :func:`scipy.optimize.least_squares` (trust-region reflective,
central-difference Jacobian) in internal coordinates of order one: ``ln A`` for positive
prefactors, ``theta / scale`` for the others. :class:`~granex.fit._result.FitResult` (built by
:func:`~granex.fit._result.finish`) holds the outcome; :mod:`granex.fit._linear_grid` solves
the linear parameters exactly.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import optimize

from granex.errors import ConvergenceWarning

# residual used where the model is +inf (a point at or below upsilon0 during the search)
PENALTY = 1e8
# |ln A| beyond this would under/overflow A = exp(ln A)
LOG_RANGE = 700.0

__all__ = [
    "Problem",
    "at_optimum",
    "stencil_jacobian",
    "covariance",
    "information_criteria",
    "profile_interval",
    "solve",
]


@dataclass
class Problem:
    """A least-squares problem: data, model and parameter space (mutable, internal)."""

    names: tuple[str, ...]
    bounds: dict[str, tuple[float, float]]
    log_params: frozenset[str]
    scales: dict[str, float]
    predict: Callable[[Mapping[str, float]], NDArray]
    y: NDArray
    sigma: NDArray
    sigma_given: bool
    #: (name, value) -> chi^2 minimised exactly over the other free parameters with ``name``
    #: held at ``value``, or None where it has no such closed form (then it is searched)
    profiled: Callable[[str, float], float | None] | None = None

    # ---------------------------------------------------------------- coordinates
    def to_internal(self, name: str, value: float) -> float:
        if name in self.log_params:
            return math.log(value) if value > 0 else -math.inf
        return value / self.scales[name]

    def to_natural(self, name: str, z: float) -> float:
        if name in self.log_params:
            return math.exp(z)
        return z * self.scales[name]

    def internal_bounds(self, name: str) -> tuple[float, float]:
        lo, hi = self.bounds[name]
        zlo, zhi = self.to_internal(name, lo), self.to_internal(name, hi)
        if name in self.log_params:  # keep exp(z) a normal float: A in [1e-304, 1e304]
            zlo, zhi = max(zlo, -LOG_RANGE), min(zhi, LOG_RANGE)
        return zlo, zhi

    def residuals(self, params: Mapping[str, float]) -> NDArray:
        with np.errstate(invalid="ignore", over="ignore"):
            r = (self.predict(params) - self.y) / self.sigma
        return np.where(np.isfinite(r), r, PENALTY)

    def chisqr(self, params: Mapping[str, float]) -> float:
        r = self.residuals(params)
        return float(r @ r)


def solve(problem: Problem, start: Mapping[str, float], free: Sequence[str], *,
          max_nfev: int | None = None,
          rows: Callable[[NDArray], NDArray] | None = None,
          ) -> tuple[dict[str, float], optimize.OptimizeResult]:
    """Minimise chi^2 over the ``free`` parameters from ``start`` (others held at ``start``).

    ``rows``, when given, maps internal coordinates (M, len(free)) to the residuals (M, N) of
    all M points at once: the central-difference Jacobian is then one call per iteration
    (:func:`stencil_jacobian`) instead of 2 len(free) calls of the residuals."""
    params = dict(start)
    free = list(free)
    if not free:
        r = problem.residuals(params)
        res = optimize.OptimizeResult(x=np.array([]), fun=r, cost=0.5 * float(r @ r),
                                      jac=np.zeros((r.size, 0)), status=1, nfev=1,
                                      message="nothing to optimise")
        return params, res
    lo = np.empty(len(free))
    hi = np.empty(len(free))
    z0 = np.empty(len(free))
    for i, k in enumerate(free):
        lo[i], hi[i] = problem.internal_bounds(k)
        z0[i] = problem.to_internal(k, params[k])
    # strictly inside the box, as trf needs
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    z0 = np.clip(z0, lo + 1e-10 * span, hi - 1e-10 * span)

    def fun(z: NDArray) -> NDArray:
        for i, k in enumerate(free):
            params[k] = problem.to_natural(k, float(z[i]))
        return problem.residuals(params)

    jac = "3-point" if rows is None else (
        lambda z: stencil_jacobian(z, lo, hi, fun(z), rows))
    res = optimize.least_squares(
        fun, z0, jac=jac, bounds=(lo, hi), method="trf", x_scale="jac",
        ftol=1e-12, xtol=1e-12, gtol=1e-12, diff_step=1e-6,
        max_nfev=max_nfev or 200 * (len(free) + 1),
    )
    for i, k in enumerate(free):
        params[k] = problem.to_natural(k, float(res.x[i]))
    res.fun = problem.residuals(params)
    res.cost = 0.5 * float(res.fun @ res.fun)
    return params, res


def stencil_jacobian(z: NDArray, lo: NDArray, hi: NDArray, f0: NDArray,
                     rows: Callable[[NDArray], NDArray]) -> NDArray:
    """The central-difference Jacobian ``least_squares`` computes (relative step 1e-6, the
    step rounded to a representable one, one-sided second order next to a bound), its points
    evaluated in one call of ``rows`` (internal coordinates (M, k) -> residuals (M, N))."""
    k = z.size
    h = 1e-6 * np.where(z >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(z))
    h = (z + h) - z
    central = (lo <= z - np.abs(h)) & (z + np.abs(h) <= hi)
    h = np.where(central, h, np.where(z + 2.0 * np.abs(h) <= hi, np.abs(h), -np.abs(h)))
    pts = np.repeat(z[None, :], 2 * k, axis=0)
    for i in range(k):
        pts[2 * i, i] = z[i] - h[i] if central[i] else z[i] + h[i]
        pts[2 * i + 1, i] = z[i] + h[i] if central[i] else z[i] + 2.0 * h[i]
    r = rows(pts)
    jac = np.empty((f0.size, k))
    for i in range(k):
        a, b = r[2 * i], r[2 * i + 1]
        jac[:, i] = (b - a) / (2.0 * h[i]) if central[i] else (-3.0 * f0 + 4.0 * a - b) / (
            2.0 * h[i])
    return jac


def at_optimum(problem: Problem, params: Mapping[str, float], free: Sequence[str],
               message: str) -> optimize.OptimizeResult:
    """What :func:`solve` returns at an optimum found otherwise (the variable projection of
    :func:`granex.fit.fit_law`), without iterating: the residuals and the Jacobian in internal
    coordinates by the central differences ``least_squares`` uses (relative step 1e-6, the
    step rounded to a representable one, one-sided second order next to a bound)."""
    free = list(free)
    p = dict(params)
    z0 = np.array([problem.to_internal(k, p[k]) for k in free])
    bounds = [problem.internal_bounds(k) for k in free]
    f0 = problem.residuals(p)
    jac = np.empty((f0.size, len(free)))

    def f(i: int, z: float) -> NDArray:
        q = dict(p)
        q[free[i]] = problem.to_natural(free[i], z)
        return problem.residuals(q)

    for i, z in enumerate(z0):
        h = 1e-6 * (1.0 if z >= 0 else -1.0) * max(1.0, abs(z))
        h = (z + h) - z
        lo, hi = bounds[i]
        if lo <= z - abs(h) and z + abs(h) <= hi:
            jac[:, i] = (f(i, z + h) - f(i, z - h)) / (2.0 * h)
        else:  # one-sided, into the box
            h = abs(h) if z + 2.0 * abs(h) <= hi else -abs(h)
            jac[:, i] = (-3.0 * f0 + 4.0 * f(i, z + h) - f(i, z + 2.0 * h)) / (2.0 * h)
    return optimize.OptimizeResult(x=z0, fun=f0, cost=0.5 * float(f0 @ f0), jac=jac, status=1,
                                   nfev=1 + 2 * len(free), message=message)


# -------------------------------------------------------------------------------- statistics


def information_criteria(chisqr: float, ndata: int, nvarys: int, sigma_given: bool,
                         y_scale: float) -> tuple[float, float, float, int]:
    """(aic, aicc, bic, K) of a Gaussian least-squares fit; see :class:`FitResult`."""
    if sigma_given:
        m2ll = chisqr
        K = nvarys
    else:
        floor = ndata * (1e-15 * max(1.0, y_scale)) ** 2  # rounding level: no -inf for exact data
        m2ll = ndata * math.log(max(chisqr, floor) / ndata)
        K = nvarys + 1  # the noise variance is estimated too
    aic = m2ll + 2.0 * K
    bic = m2ll + K * math.log(ndata)
    aicc = aic + 2.0 * K * (K + 1) / (ndata - K - 1) if ndata - K - 1 > 0 else math.inf
    return aic, aicc, bic, K


def covariance(problem: Problem, params: Mapping[str, float], free: Sequence[str],
               jac: NDArray, scale: float) -> NDArray:
    """Covariance of the free parameters (natural units) from the Jacobian in internal units.

    Directions the data do not determine (singular values below 1e-9 of the largest) get
    infinite variance: the rows and columns of the parameters involved are +inf.
    """
    k = len(free)
    if k == 0:
        return np.zeros((0, 0))
    _, s, vt = np.linalg.svd(jac, full_matrices=False)
    keep = s > (s[0] if s.size else 0.0) * 1e-9
    if s.size == 0 or s[0] == 0:
        return np.full((k, k), np.inf)
    v = vt[keep]
    cov_z = (v.T / s[keep] ** 2) @ v * scale
    null = vt[~keep]
    undetermined = (null**2).sum(axis=0) > 1e-8 if null.size else np.zeros(k, bool)
    d = np.array([params[n] if n in problem.log_params else problem.scales[n] for n in free])
    cov = cov_z * np.outer(d, d)
    cov[undetermined, :] = np.inf
    cov[:, undetermined] = np.inf
    return cov


def profile_interval(problem: Problem, best: Mapping[str, float], free: Sequence[str],
                     name: str, chisqr_min: float, delta: float, stderr: float,
                     ) -> tuple[tuple[float, float], tuple[bool, bool]]:
    """Profile-likelihood interval of ``name``: where the profiled chi^2 rises by ``delta``.

    Returns the interval and, per side, whether it is open (the profile stayed below the
    threshold up to the parameter's bound, which is then the end point returned).
    """
    others = [k for k in free if k != name]
    lo_b, hi_b = problem.bounds[name]
    target = chisqr_min + delta
    best_v = float(best[name])
    scale = problem.scales.get(name, abs(best_v) or 1.0)
    if math.isfinite(stderr) and stderr > 0:
        step0 = stderr
    else:
        step0 = 0.1 * (abs(best_v) + scale)
    ends: list[float] = []
    opened: list[bool] = []
    for side in (-1.0, 1.0):
        current = dict(best)

        def prof(v: float, current: dict = current) -> float:
            exact = None if problem.profiled is None else problem.profiled(name, v)
            if exact is not None:
                return exact - target
            start = {**current, name: v}
            p, res = solve(problem, start, others, max_nfev=100 * (len(others) + 1))
            if 2.0 * res.cost < target + 10 * delta:
                current.update(p)  # warm start for the next point on this side
            return 2.0 * res.cost - target

        bound = lo_b if side < 0 else hi_b
        v_prev, f_prev = best_v, chisqr_min - target
        end, is_open = bound, True
        for k in range(60):
            v = best_v + side * step0 * 0.5 * 2.0**k
            at_bound = (v <= lo_b) if side < 0 else (v >= hi_b)
            if at_bound:
                if not math.isfinite(bound):
                    break
                v = bound - side * 1e-9 * max(abs(bound), scale)
                if (side < 0 and v <= v_prev) or (side > 0 and v >= v_prev):
                    break
            f = prof(v)
            if f > 0:
                root = _illinois(prof, v_prev, f_prev, v, f, xtol=1e-8 * max(step0, 1e-300))
                end, is_open = float(root), False
                break
            v_prev, f_prev = v, f
            if at_bound:
                break
        ends.append(end)
        opened.append(is_open)
    return (ends[0], ends[1]), (opened[0], opened[1])


def _illinois(f: Callable[[float], float], a: float, fa: float, b: float, fb: float, *,
              xtol: float, maxiter: int = 60) -> float:
    """Root of ``f`` between ``a`` (fa < 0) and ``b`` (fb > 0) by the Illinois false position.

    The end values are taken as given, never re-evaluated: the profile is an inner
    optimisation whose value may differ slightly between calls (warm starts), which would
    break a bracketing solver that evaluates the ends again.
    """
    side = 0
    for _ in range(maxiter):
        c = (a * fb - b * fa) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not (min(a, b) < c < max(a, b)):
            c = 0.5 * (a + b)
        fc = f(c)
        if fc > 0:
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
        if abs(b - a) <= xtol + 1e-10 * abs(c):
            break
    else:
        warnings.warn(
            f"a profile-likelihood interval end did not converge in {maxiter} iterations "
            f"(bracket [{min(a, b):.6g}, {max(a, b):.6g}]): its midpoint is returned; treat "
            "that interval end as approximate", ConvergenceWarning, stacklevel=4)
    return 0.5 * (a + b)
