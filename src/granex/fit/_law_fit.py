"""fit_law (weighted least squares of a relaxation law in ln tau) and bootstrap."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex import laws as _laws
from granex._repr import short_repr
from granex._validation import as_float_array, check_choice, check_positive, check_scalar
from granex.errors import FitError
from granex.fit._engine import Problem, solve
from granex.fit._linear_grid import linear_grid
from granex.fit._result import FitResult, finish

__all__ = [
    "BootstrapResult",
    "bootstrap",
    "bound_pair",
    "check_bounds",
    "check_confidence",
    "check_data",
    "check_fixed",
    "check_mapping",
    "check_sigma",
    "profile_names",
    "fit_law",
    "fit_law_logs",
    "fit_vft_p",
    "nonlinear_grid",
    "tau_law",
]

#: Level of the profile-likelihood intervals by default (one sigma).
ONE_SIGMA = 0.682689492137086


# ------------------------------------------------------------------------------ validation


def tau_law(law: str | _laws.Law) -> _laws.Law:
    """The registered relaxation-time law ``law``; a law of another observable is a ValueError."""
    lw = _laws.get_law(law)
    if lw.observable != "tau":
        where = {"rho": "granex.fit.fit_compaction / compare_compaction",
                 "D": "granex.fit.fit_diffusion"}.get(lw.observable, "its own fit")
        raise ValueError(f"law {lw.name!r} is a law of {lw.observable} against {lw.variable}, "
                         f"not of tau against upsilon; fit it with {where}")
    return lw


def check_data(upsilon: ArrayLike, tau: ArrayLike, sigma: ArrayLike | None,
               x_name: str = "upsilon") -> tuple[NDArray, NDArray, NDArray | None]:
    """(u, ln tau, sigma) as float arrays of one shape (N,), or a ValueError naming the problem."""
    u = as_float_array(x_name, upsilon)
    t = as_float_array("tau", tau, allow_inf=True)
    if u.ndim != 1:
        raise ValueError(f"{x_name} must be one-dimensional, got shape {u.shape}")
    if t.shape != u.shape:
        raise ValueError(f"tau must have the shape of {x_name} {u.shape}, got {t.shape}")
    if np.isinf(t).any():
        raise ValueError("tau must be finite (an infinite relaxation time cannot be fitted), got "
                         f"{int(np.isinf(t).sum())} infinite value(s)")
    if (t <= 0).any():
        bad = t[t <= 0]
        raise ValueError(f"tau must be > 0 (it is fitted in ln tau), got {bad[:3].tolist()!r}"
                         f" ({bad.size} non-positive value(s))")
    return u, np.log(t), check_sigma(sigma, u.shape, x_name)


def check_sigma(sigma: ArrayLike | None, shape: tuple[int, ...], x_name: str
                ) -> NDArray[np.float64] | None:
    """Errors of the data: None, or > 0 and a scalar (broadcast to ``shape``) or of ``shape``
    (that of ``x_name``)."""
    if sigma is None:
        return None
    s = check_positive("sigma", sigma)
    if s.ndim == 0:
        return np.full(shape, float(s))
    if s.shape != shape:
        raise ValueError(f"sigma must be a scalar or have the shape of {x_name} {shape}, "
                         f"got {s.shape}")
    return s


def check_confidence(confidence: object) -> float:
    """``confidence`` as a float in (0, 1), or a ValueError naming it."""
    conf = check_scalar("confidence", confidence)
    if not 0 < conf < 1:
        raise ValueError(f"confidence must be in (0, 1), got {conf!r}")
    return conf


def check_mapping(name: str, value: object) -> dict:
    """``value`` (None or a mapping) as a dict; anything else is a ValueError naming ``name``."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ValueError(f"{name} must be a mapping from parameter name to value, got {value!r}")
    return dict(value)


def check_fixed(law: _laws.Law, fixed: Mapping[str, float] | None) -> dict[str, float]:
    out: dict[str, float] = {}
    for k, v in check_mapping("fixed", fixed).items():
        if k not in law.param_names:
            raise ValueError(f"fixed: law {law.name!r} has no parameter {k!r}; its parameters "
                             f"are {', '.join(law.param_names)}")
        out[k] = check_scalar(f"fixed[{k!r}]", v, positive=(k == "A"))
    return out


def check_bounds(law: _laws.Law, bounds: Mapping[str, tuple[float, float]] | None
                  ) -> dict[str, tuple[float, float]]:
    out = {k: (float(lo), float(hi)) for k, (lo, hi) in law.bounds.items()}
    for k, b in check_mapping("bounds", bounds).items():
        if k not in law.param_names:
            raise ValueError(f"bounds: law {law.name!r} has no parameter {k!r}; its parameters "
                             f"are {', '.join(law.param_names)}")
        lo, hi = bound_pair(k, b)
        if k == "A" and lo < 0:
            raise ValueError(f"bounds['A'] must be >= 0 (A > 0), got {b!r}")
        out[k] = (lo, hi)
    return out


def bound_pair(name: str, b: object) -> tuple[float, float]:
    """``bounds[name]`` as a pair of floats ``(low, high)`` with ``low < high``."""
    try:
        lo, hi = (float(v) for v in b)  # type: ignore[union-attr]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"bounds[{name!r}] must be a pair (low, high), got {b!r}") from exc
    if math.isnan(lo) or math.isnan(hi) or not lo < hi:
        raise ValueError(f"bounds[{name!r}] must satisfy low < high, got {b!r}")
    return lo, hi


def _threshold_checks(law: _laws.Law, u: NDArray, fixed: dict[str, float],
                      bounds: dict[str, tuple[float, float]]) -> None:
    """Points at or below upsilon0 have tau = inf: refuse them with a clear message."""
    umin = float(u.min())
    if "upsilon0" in law.param_names:
        if "upsilon0" in fixed:
            u0 = fixed["upsilon0"]
            below = int((u <= u0).sum())
            if below == u.size:
                raise ValueError(f"all points lie at or below upsilon0 = {u0!r} (tau = inf "
                                 "there): nothing to fit")
            if below:
                raise ValueError(f"{below} point(s) lie at or below upsilon0 = {u0!r}, where the "
                                 "law's tau is infinite; drop them or lower upsilon0")
        else:
            lo, hi = bounds["upsilon0"]
            if lo >= umin:
                raise ValueError(
                    f"all points lie at or below upsilon0: its lower bound {lo!r} is not below "
                    f"the smallest upsilon {umin!r}")
            bounds["upsilon0"] = (lo, min(hi, umin - 1e-9 * max(abs(umin), 1e-300)))
    elif law.name == "arrhenius" and umin <= 0:
        raise ValueError(f"arrhenius needs upsilon > 0, got a smallest upsilon of {umin!r}")


# ------------------------------------------------------------------------- starting values


def nonlinear_grid(name: str, u: NDArray, bounds: dict[str, tuple[float, float]]) -> NDArray:
    lo, hi = bounds[name]
    if name == "upsilon0":
        umin, umax = float(u.min()), float(u.max())
        hi_e = hi
        lo_e = lo if math.isfinite(lo) else hi_e - 10.0 * (umax - umin) - abs(hi_e)
        q = np.geomspace(1e-4, 1.0, 48)
        return hi_e - (hi_e - lo_e) * q
    if name == "p":
        vals = np.geomspace(max(lo, 0.1), min(hi, 10.0), 31)
        if lo <= 1.0 <= hi:
            vals = np.union1d(vals, [1.0])
        return vals
    if name == "beta":
        vals = np.array([0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0])
        vals = vals[(vals >= lo) & (vals <= hi)]
        return vals if vals.size else np.array([0.5 * (lo + hi)])
    lo_e = lo if math.isfinite(lo) else -10.0
    hi_e = hi if math.isfinite(hi) else 10.0
    return np.linspace(lo_e, hi_e, 21)[1:-1]


def _basis_candidates(law: _laws.Law, u: NDArray, y: NDArray, w: NDArray,
                      fixed: dict[str, float], bounds: dict[str, tuple[float, float]]
                      ) -> list[dict[str, float]]:
    """Starting points from an exact profile: (ln A, B) linear for each (upsilon0, p) node."""
    axes = []
    for k in law.nonlinear:
        axes.append([fixed[k]] if k in fixed else nonlinear_grid(k, u, bounds).tolist())
    combos = [dict(zip(law.nonlinear, c, strict=True)) for c in itertools.product(*axes)]
    if not combos:
        combos = [{}]
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        g = np.array([law.basis(u, **c) for c in combos])
    ln_a = math.log(fixed["A"]) if "A" in fixed else None
    b = fixed.get("B")
    chi2, la, bb, _ = linear_grid(y, w, g, ln_a=ln_a, b=b, b_min=max(bounds["B"][0], 0.0))
    finite = np.isfinite(chi2)
    if not finite.any():
        return []
    order = np.argsort(chi2)
    picks = [int(order[0])]
    # also the best node in each half of the first free nonlinear axis (another basin)
    free_nl = [k for k in law.nonlinear if k not in fixed]
    if free_nl:
        key = free_nl[0]
        vals = np.array([c[key] for c in combos])
        mid = np.median(np.unique(vals))
        for half in (vals < mid, vals >= mid):
            idx = np.flatnonzero(half & finite)
            if idx.size:
                j = int(idx[np.argmin(chi2[idx])])
                if j not in picks:
                    picks.append(j)
    out = []
    for j in picks:
        c = {**combos[j], "A": math.exp(la[j]), "B": float(bb[j])}
        out.append({**c, **fixed})
    return out


def _model_candidates(law: _laws.Law, u: NDArray, y: NDArray, w: NDArray,
                      fixed: dict[str, float], bounds: dict[str, tuple[float, float]]
                      ) -> list[dict[str, float]]:
    """Starting points for the exact model: a (upsilon0, B) grid with ln A profiled out."""
    n = float(law.options.get("n", _laws.MODEL_N))
    beta0 = fixed.get("beta", 2.0)
    umin = float(u.min())
    u0s = [fixed["upsilon0"]] if "upsilon0" in fixed else nonlinear_grid(
        "upsilon0", u, bounds)[::2].tolist()
    sw = w / w.sum()
    best: tuple[float, dict[str, float]] | None = None
    for u0 in u0s:
        gmin = 1.0 / math.sqrt((umin - u0) * (umin + u0))
        if "B" in fixed:
            bs = [fixed["B"]]
        else:
            bs = (np.geomspace(0.3, 60.0, 25) * math.sqrt(2.0 * math.log(n)) / gmin).tolist()
        for b in bs:
            f0 = _laws.model_ln_tau(u, 0.0, b, u0, beta0, n)
            if not np.all(np.isfinite(f0)):
                continue
            la = math.log(fixed["A"]) if "A" in fixed else float(sw @ (y - f0))
            c2 = float(w @ (y - f0 - la) ** 2)
            if best is None or c2 < best[0]:
                best = (c2, {"A": math.exp(la), "B": b, "upsilon0": u0, "beta": beta0})
    if best is None:
        return []
    start = {**best[1], **fixed}
    out = [start]
    if "beta" not in fixed:
        lo, hi = bounds["beta"]
        for bt in (1.0, 4.0):
            if lo < bt < hi:
                out.append({**start, "beta": bt})
    return out


# ----------------------------------------------------------------------------- fit_law


def _linear_part(law: _laws.Law, u: NDArray, y: NDArray, w: NDArray, fixed: dict[str, float],
                 bounds: dict[str, tuple[float, float]], nl: Mapping[str, float]
                 ) -> tuple[float, float, NDArray] | None:
    """(ln A, B, basis) solved exactly for the nonlinear parameters ``nl``."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        g = law.basis(u, **{k: nl[k] for k in law.nonlinear})
    ln_a = math.log(fixed["A"]) if "A" in fixed else None
    chi2, la, bb, _ = linear_grid(y, w, g[None, :], ln_a=ln_a, b=fixed.get("B"),
                                  b_min=max(bounds["B"][0], 0.0))
    if not np.isfinite(chi2[0]):
        return None
    return float(la[0]), float(min(bb[0], bounds["B"][1])), g


def _varpro_solve(law: _laws.Law, u: NDArray, y: NDArray, s: NDArray, w: NDArray,
                  fixed: dict[str, float], bounds: dict[str, tuple[float, float]],
                  start: Mapping[str, float]) -> tuple[dict[str, float], float] | None:
    """Minimise chi^2 over the free nonlinear parameters with (ln A, B) profiled out exactly."""
    free_nl = [k for k in law.nonlinear if k not in fixed]

    def predict(params: Mapping[str, float]) -> NDArray:
        lin = _linear_part(law, u, y, w, fixed, bounds, params)
        if lin is None:
            return np.full(u.shape, np.inf)
        la, bb, g = lin
        with np.errstate(invalid="ignore", over="ignore"):
            return la + bb * g

    nl_start = {k: start[k] for k in law.nonlinear}
    if free_nl:
        problem = Problem(names=tuple(law.nonlinear), bounds=bounds, log_params=frozenset(),
                          scales=_scales(law, u, start), predict=predict, y=y, sigma=s,
                          sigma_given=True)
        nl, res = solve(problem, nl_start, free_nl, max_nfev=400 * (len(free_nl) + 1))
        if not np.isfinite(res.cost):
            return None
    else:
        nl = nl_start
    lin = _linear_part(law, u, y, w, fixed, bounds, nl)
    if lin is None:
        return None
    la, bb, g = lin
    r = (y - la - bb * g) / s
    out = {**nl, "A": math.exp(la), "B": bb, **fixed}
    return out, float(r @ r)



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


def profile_names(profile: bool | Sequence[str], default: Sequence[str],
                  free: Sequence[str]) -> list[str]:
    """The parameters to profile: ``default`` (those free) for True, none for False, else the
    names given, each of which must be free."""
    if profile is True:
        return [kk for kk in default if kk in free]
    if profile is False:
        return []
    prof = list(profile)
    bad = [kk for kk in prof if kk not in free]
    if bad:
        raise ValueError(f"profile: {', '.join(bad)} not among the free parameters "
                         f"({', '.join(free)})")
    return prof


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
    _threshold_checks(law, u, fixed, bounds)
    s = np.ones_like(y) if sigma is None else sigma
    w = 1.0 / s**2
    if start is not None:
        missing = [kk for kk in free if kk not in start]
        if missing:
            raise ValueError(f"start: no value for {', '.join(missing)}")
        cands = [{**dict(start), **fixed}]
        for kk in free:
            lo, hi = bounds[kk]
            cands[0][kk] = float(np.clip(cands[0][kk], lo, hi))
    elif law.basis is not None:
        cands = _basis_candidates(law, u, y, w, fixed, bounds)
    elif law.name == "model":
        cands = _model_candidates(law, u, y, w, fixed, bounds)
    else:
        mid = {kk: 0.5 * (lo + hi) if math.isfinite(lo + hi) else 1.0
               for kk, (lo, hi) in bounds.items()}
        cands = [{**mid, **fixed}]
    if not cands:
        raise FitError(f"fit of {law.name}: no starting point gives a finite chi-square")

    def predict_data(params: Mapping[str, float]) -> NDArray:
        return law.evaluate(u, params)

    best = None
    if law.basis is not None and start is None:
        # variable projection: only the nonlinear parameters are searched, (ln A, B) exact
        for c in cands:
            vp = _varpro_solve(law, u, y, s, w, fixed, bounds, c)
            if vp is not None and (best is None or vp[1] < best[1]):
                best = vp
        cands = [] if best is None else [best[0]]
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
    towards the data; ``p`` from 0.1 to 10), and the best nodes start the nonlinear refinement
    (scipy's ``least_squares``, trust-region reflective, bounds of :data:`granex.laws.LAWS`).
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
    return fit_law_logs(u, y, s, lw, check_fixed(lw, fixed), bounds, start=start,
                        profile=profile, confidence=conf)


# -------------------------------------------------------------------------------- bootstrap


def fit_vft_p(upsilon: ArrayLike, ln_tau: ArrayLike) -> FitResult:
    """The VFT-p fit of :func:`fit_law`, in logs: ``ln tau = ln A + B/(Upsilon - Upsilon0)^p``.

    All four parameters free within the law's bounds, no ``sigma`` (unweighted least squares in
    ``ln tau``), no profile intervals: what ``fit_law(upsilon, tau, "vft_p", profile=False)``
    computes, from ``ln tau`` (which may exceed ln of the largest double). It is the one VFT-p
    fitter of granex; :meth:`granex.model.ExtremeEventModel.effective_vft` fits the model's own
    curve with it.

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


@dataclass(frozen=True, eq=False)
class BootstrapResult:
    """Bootstrap distributions of the free parameters of a fit.

    Attributes
    ----------
    samples : mapping
        name -> ndarray, shape (n_ok,): refitted values, one per successful resample.
    mean, std : mapping
        name -> mean and standard deviation (ddof=1) of the samples.
    intervals : mapping
        name -> (low, high) percentile interval at level ``confidence``.
    confidence : float
    n_boot, n_failed : int
        Resamples drawn, and resamples whose refit failed (left out of ``samples``).
    kind : str
        "residual" or "case".
    seed : int, SeedSequence or None
        The seed given.
    """

    samples: Mapping[str, NDArray]
    mean: Mapping[str, float]
    std: Mapping[str, float]
    intervals: Mapping[str, tuple[float, float]]
    confidence: float
    n_boot: int
    n_failed: int
    kind: str
    seed: object


    def __repr__(self) -> str:
        """The headline numbers only, no arrays (``.report()``: the detail)."""
        return short_repr(self, kind=self.kind, n_boot=self.n_boot, n_failed=self.n_failed,
                          mean=dict(self.mean), std=dict(self.std))


def bootstrap(result: FitResult, n_boot: int = 200, kind: Literal["residual", "case"] = "residual",
              seed: int | np.random.SeedSequence | None = None, confidence: float = 0.95
              ) -> BootstrapResult:
    """Residual or case bootstrap of a fit from :func:`fit_law` (or collapse / fit_model).

    ``"residual"``: new data ``ln tau*_i = m_i + sigma_i r*_i``, with ``m`` the fitted curve and
    ``r*`` drawn with replacement from the standardised residuals ``(ln tau_i - m_i)/sigma_i``
    (sigma_i = 1 without sigma), centred and inflated by ``sqrt(N/(N - k))`` for the degrees of
    freedom the fit used. ``"case"``: the N points are drawn with replacement (resamples with
    no more distinct points than parameters count as failed). Each resample is refitted from
    the original optimum with the same law, fixed parameters, bounds and sigma convention.

    Parameters
    ----------
    result : FitResult
    n_boot : int
        Number of resamples (>= 2).
    kind : {"residual", "case"}
    seed : int or numpy.random.SeedSequence, optional
        Seed of ``numpy.random.default_rng``.
    confidence : float
        Level of the percentile intervals.

    Returns
    -------
    BootstrapResult
    """
    check_choice("kind", kind, ("residual", "case"))
    nb = int(check_scalar("n_boot", n_boot, minimum=2))
    confidence = check_confidence(confidence)
    if result._refit is None:
        raise ValueError("this result cannot be refitted (no refit recipe)")
    rng = np.random.default_rng(seed)
    n, k = result.ndata, result.nvarys
    s = np.ones(n) if result.sigma is None else result.sigma
    model = result.ln_tau + result.residual
    r = -result.residual / s
    r = (r - r.mean()) * math.sqrt(n / (n - k)) if n > k else r - r.mean()
    draws = {name: [] for name in result.free}
    failed = 0
    for _ in range(nb):
        if kind == "residual":
            x, y, sig = result.x, model + s * r[rng.integers(0, n, n)], result.sigma
        else:
            idx = rng.integers(0, n, n)
            if np.unique(idx).size <= k:
                failed += 1
                continue
            x, y = result.x[idx], result.ln_tau[idx]
            sig = None if result.sigma is None else result.sigma[idx]
        try:
            fit = result._refit(x, y, sig)
        except (FitError, ValueError):
            failed += 1
            continue
        for name in result.free:
            draws[name].append(fit.params[name])
    samples = {name: np.asarray(v) for name, v in draws.items()}
    if min((v.size for v in samples.values()), default=0) < 2:
        raise FitError(f"bootstrap: only {nb - failed} of {nb} resamples could be refitted")
    q = 100 * (1 - confidence) / 2
    return BootstrapResult(
        samples=MappingProxyType(samples),
        mean=MappingProxyType({kk: float(v.mean()) for kk, v in samples.items()}),
        std=MappingProxyType({kk: float(v.std(ddof=1)) for kk, v in samples.items()}),
        intervals=MappingProxyType({kk: (float(np.percentile(v, q)),
                                         float(np.percentile(v, 100 - q)))
                                    for kk, v in samples.items()}),
        confidence=confidence,
        n_boot=nb,
        n_failed=failed,
        kind=kind,
        seed=seed,
    )
