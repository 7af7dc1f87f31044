"""The optimiser of :func:`granex.evt.fit_block_maxima`: the GEV likelihood on standardised data.

The negative log-likelihood in (loc, ln scale, shape) with its analytic gradient and Hessian, a
damped Newton method, Nelder-Mead, the L-moment and Gumbel starting points, the profile
likelihood of the shape, and the multi-start search with its verification (see
:mod:`granex.evt.block_maxima`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import optimize, special

from granex.errors import FitError
from granex.evt.gev import expm1_ratio, nllh_terms

__all__ = [
    "SHAPE_CAP",
    "SHAPE_FLOOR",
    "SHAPE_STARTS",
    "Profile",
    "at_edge",
    "fit_gev",
    "gumbel_mle",
    "lmoment_start",
    "newton",
    "profile_bound",
    "restricted",
    "theta_objective",
]

#: the shape is kept above this: for shape < -1 the GEV likelihood is unbounded
SHAPE_FLOOR = -1.0
#: and below this: on few maxima the likelihood can keep growing with the shape
SHAPE_CAP = 10.0
#: shapes from which the optimiser also starts (with L-moment location and scale)
SHAPE_STARTS = (-0.6, -0.3, -0.1, 0.1, 0.3, 0.6, 0.9)
_EULER = float(np.euler_gamma)
LN2 = math.log(2.0)


# ---------------------------------------------------------------- numerics (standardised)


def theta_objective(x: NDArray[np.float64]) -> Callable:
    """nllh, gradient and Hessian in theta = (loc, ln scale, shape); +inf where undefined.

    ``fun(theta, order)`` returns ``(f, g, H)`` as :func:`granex.evt.gev.nllh_terms`, with
    the chain rule for ln scale: ``d/dln s = s d/ds``, ``d2/dln s2 = s^2 d2/ds2 + s d/ds``.
    """

    def fun(theta, order=2):
        loc, log_scale, shape = theta
        if not (SHAPE_FLOOR < shape < SHAPE_CAP and -300.0 < log_scale < 300.0):
            return np.inf, None, None
        scale = math.exp(log_scale)
        f, g, H = nllh_terms(x, loc, scale, shape, order=order)
        if g is not None:
            J = np.array([1.0, scale, 1.0])
            if H is not None:
                H = H * np.outer(J, J)
                H[1, 1] += scale * g[1]
            g = g * J
        return f, g, H

    return fun


def restricted(fun: Callable, free: NDArray[np.bool_], fixed_theta: NDArray[np.float64]):
    """``fun`` of the free coordinates only, the others held at ``fixed_theta``."""

    def fun_free(p, order=2):
        theta = fixed_theta.copy()
        theta[free] = p
        f, g, H = fun(theta, order)
        return f, (None if g is None else g[free]), (None if H is None else H[np.ix_(free, free)])

    return fun_free


def newton(fun: Callable, p0: NDArray[np.float64], tol: float = 1e-14,
            max_iter: int = 60):
    """Damped (Levenberg-Marquardt) Newton minimisation with the analytic Hessian.

    A step that leaves the support (infinite objective) or does not decrease the objective
    enough (Armijo) is halved. Returns ``(p, f, decrement, converged)``, with the Newton
    decrement ``g^T H^-1 g`` at the last point (twice the expected distance to the minimum in
    objective units); converged means a positive-definite Hessian and decrement < ``tol``, or
    below 1e-8 where rounding stops the objective from decreasing further.
    """
    p = np.asarray(p0, dtype=float).copy()
    f, g, H = fun(p)
    if H is None:
        return p, f, np.inf, False
    decrement = np.inf
    for _ in range(max_iter):
        lam = 0.0
        diag = max(float(np.max(np.abs(np.diag(H)))), 1e-300)
        while True:
            try:
                c = np.linalg.cholesky(H + lam * np.eye(p.size))
                break
            except np.linalg.LinAlgError:
                lam = max(4 * lam, 1e-10 * diag)
                if lam > 1e12 * diag:
                    return p, f, np.inf, False
        step = -np.linalg.solve(c.T, np.linalg.solve(c, g))
        decrement = float(-g @ step)
        if lam == 0.0 and decrement < tol:
            return p, f, decrement, True
        t = 1.0
        accepted = False
        # near the minimum (decrement < 1e-6) the full Newton step converges quadratically and
        # the decrease it brings is below the rounding of f: accept it unless f rises
        noise = 1e-12 * (1.0 + abs(f)) if lam == 0.0 and decrement < 1e-6 else None
        while t > 1e-10:
            p_new = p + t * step
            f_new, g_new, H_new = fun(p_new)
            if H_new is not None and (f_new <= f - 1e-4 * t * decrement
                                      or (noise is not None and f_new <= f + noise)):
                accepted = True
                break
            t /= 2
        if not accepted:
            # no decrease is measurable: at the rounding floor of the objective
            return p, f, decrement, lam == 0.0 and decrement < 1e-8
        p, f, g, H = p_new, f_new, g_new, H_new
    return p, f, decrement, False


def _nelder_mead(fun: Callable, p0: NDArray[np.float64], size: NDArray[np.float64],
                 xatol: float = 1e-8, fatol: float = 1e-10, maxiter: int = 3000):
    simplex = np.vstack([p0, p0 + np.diag(size)])
    res = optimize.minimize(lambda p: fun(p, 0)[0], p0, method="Nelder-Mead",
                            options={"initial_simplex": simplex, "xatol": xatol,
                                     "fatol": fatol, "maxiter": maxiter,
                                     "maxfev": 2 * maxiter})
    return res.x, float(res.fun)


def lmoment_start(x_sorted: NDArray[np.float64], shape: float | None):
    """(loc, scale, shape) from sample L-moments (Hosking, Wallis & Wood 1985).

    With ``shape=None`` the shape too comes from the L-skewness (Hosking's approximation);
    otherwise loc and scale match the first two L-moments at the given shape (< 1).
    """
    n = x_sorted.size
    i = np.arange(n)
    b0 = x_sorted.mean()
    b1 = np.sum(i * x_sorted) / (n * (n - 1))
    b2 = np.sum(i * (i - 1) * x_sorted) / (n * (n - 1) * (n - 2)) if n > 2 else b1
    l1, l2, l3 = b0, 2 * b1 - b0, 6 * b2 - 6 * b1 + b0
    if shape is None:
        t3 = float(np.clip(l3 / l2, -0.9, 0.9))
        c = 2.0 / (3.0 + t3) - LN2 / math.log(3.0)
        shape = float(np.clip(-(7.8590 * c + 2.9554 * c * c), -0.9, 0.9))
    k = -shape
    g = special.gammaln(1.0 + k)
    # (1 - 2^-k)/k and (1 - Gamma(1+k))/k, both smooth at k = 0 (ln 2 and Euler's gamma)
    a2 = LN2 * float(expm1_ratio(np.array(-k * LN2)))
    a1 = -float(g) * float(expm1_ratio(np.array(g))) / k if abs(k) > 1e-8 else _EULER
    scale = l2 / (a2 * math.exp(g))
    loc = l1 - scale * a1
    return np.array([loc, math.log(scale), shape])


def _make_feasible(fun: Callable, theta: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """Widen the scale until every maximum lies inside the support (and t does not overflow)."""
    theta = theta.copy()
    for _ in range(200):
        if fun(theta, 2)[2] is not None:
            return theta
        theta[1] += math.log(1.5)
    return None


def gumbel_mle(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Gumbel MLE (loc, ln scale) of standardised data by its one-dimensional score equation.

    ``scale = mean(x) - sum(x w)/sum(w)`` with ``w = exp(-x/scale)``; then
    ``loc = -scale ln mean(w)``. Weights are shifted by min(x) to avoid overflow.
    """
    xmin = float(x.min())
    xs = x - xmin

    def score(s):
        w = np.exp(-xs / s)
        return s - xs.mean() + np.sum(xs * w) / np.sum(w)

    spread = float(xs.max())
    lo, hi = spread * 1e-6, spread * 10.0
    s = optimize.brentq(score, lo, hi, xtol=1e-15, rtol=1e-15, maxiter=500)
    loc = xmin - s * math.log(np.mean(np.exp(-xs / s)))
    return np.array([loc, math.log(s)])


@dataclass
class Profile:
    """Profile negative log-likelihood of the shape, warm-started from the nearest solution."""

    x: NDArray[np.float64]
    x_sorted: NDArray[np.float64]
    fun: Callable
    solutions: dict = field(default_factory=dict)

    def __call__(self, shape: float) -> float:
        shape = float(shape)
        if shape in self.solutions:
            return self.solutions[shape][1]
        starts = []
        if self.solutions:
            nearest = min(self.solutions, key=lambda s: abs(s - shape))
            starts.append(self.solutions[nearest][0])
        if shape < 1.0:
            starts.append(lmoment_start(self.x_sorted, shape)[:2])
        free = np.array([True, True, False])
        fun2 = restricted(self.fun, free, np.array([0.0, 0.0, shape]))
        best = (None, np.inf)
        for st in starts:
            theta = _make_feasible(self.fun, np.array([st[0], st[1], shape]))
            if theta is None:
                continue
            p, f, _, ok = newton(fun2, theta[:2])
            if not ok:
                p, f = _nelder_mead(fun2, theta[:2], np.array([0.1, 0.1]), maxiter=600)
                p, f, _, ok = newton(fun2, p)
            if f < best[1]:
                best = (p, f)
            if ok:
                # a converged warm start: the profile is unimodal in (loc, ln scale) in
                # practice, so the other start would cost time for nothing
                break
        if best[0] is None:
            raise FitError(f"the profile likelihood at shape {shape!r} could not be evaluated")
        self.solutions[shape] = best
        return best[1]


def profile_bound(profile: Profile, shape_hat: float, nllh: float, crit: float,
                   step: float, direction: int, limit: float) -> float:
    """Shape where the profile deviance reaches ``crit``, searching from the MLE outwards."""

    def excess(s):
        return 2.0 * (profile(s) - nllh) - crit

    inside = shape_hat
    while True:
        trial = inside + direction * step
        if (trial - limit) * direction >= 0:
            trial = limit - direction * 1e-9
            if excess(trial) <= 0:
                return float(limit)
            return float(optimize.brentq(excess, min(inside, trial), max(inside, trial),
                                         xtol=1e-7))
        if excess(trial) > 0:
            return float(optimize.brentq(excess, min(inside, trial), max(inside, trial),
                                         xtol=1e-7))
        inside = trial
        step *= 1.5


# ------------------------------------------------------------------- the multi-start search


def at_edge(shape: float) -> bool:
    """Whether a shape sits at a degenerate edge of the searched range (-1, 10)."""
    return shape < SHAPE_FLOOR + 1e-3 or shape > SHAPE_CAP - 1e-3


def fit_gev(fun: Callable, starts: list, f_gum: float, m: int):
    """Nelder-Mead from every start, Newton from the best ones, and verification.

    Candidates are tried from the lowest objective up; the first whose Newton polish converges
    (positive-definite Hessian, tiny decrement) away from the degenerate edges, is not above
    the Gumbel optimum and survives a Nelder-Mead restart around it is returned.

    Returns
    -------
    theta : ndarray, shape (3,)
        (loc, ln scale, shape) in standardised units.
    f : float
        Objective there.
    f_other : float
        Lowest objective met at an edge or an unverified point, +inf if none was below ``f``.
    """
    simplex_size = np.array([0.2, 0.2, 0.1])
    results = []
    for st in starts:
        theta = _make_feasible(fun, st)
        if theta is None:
            continue
        p, f = _nelder_mead(fun, theta, simplex_size, xatol=1e-6, fatol=1e-8)
        results.append((f, p))
    if not results:
        raise FitError("no starting point inside the support of the GEV could be found")
    results.sort(key=lambda r: r[0])
    f_other = math.inf
    tried: list[NDArray[np.float64]] = []
    for f0, p0 in results:
        if at_edge(p0[2]):
            f_other = min(f_other, f0)
            continue
        if any(np.max(np.abs(p0 - q)) < 1e-3 for q in tried):
            continue
        tried.append(p0)
        p, f, dec, ok = newton(fun, p0)
        for _ in range(3):
            if not ok or at_edge(p[2]):
                break
            se_theta = np.sqrt(np.diag(np.linalg.inv(fun(p)[2])))
            # a restart around the optimum, a few standard errors wide, must not find better
            p2, f2 = _nelder_mead(fun, p, 3 * se_theta, xatol=1e-8, fatol=1e-10)
            if f2 >= f - 1e-8:
                break
            p, f, dec, ok = newton(fun, p2)
        # (the Gumbel fit is a GEV with shape 0: a maximum below it is a minor local one)
        if ok and not at_edge(p[2]) and f <= f_gum + 1e-8:
            return p, f, (f_other if f_other < f - 1e-8 else math.inf)
        f_other = min(f_other, f)
    best_shape = results[0][1][2]
    if best_shape < 0:
        raise FitError(
            f"the GEV shape went to its floor -1 (best {best_shape:.4g}) and no regular local "
            "maximum was found: the likelihood grows towards shape -1, as for maxima of a "
            "bounded parent piled up at its endpoint")
    raise FitError(
        f"the GEV likelihood has no verified interior maximum with -1 < shape < "
        f"{SHAPE_CAP:g} (best shape {best_shape:.4g}); with {m} maxima it may keep growing "
        "along the shape")
