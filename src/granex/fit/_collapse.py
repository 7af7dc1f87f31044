"""The control-parameter test: tau = f_s^-kappa g(a_s^lambda omega_s^mu) across frequencies."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex import laws as _laws
from granex._validation import check_positive, check_scalar
from granex.errors import FitError
from granex.fit._checks import (
    ONE_SIGMA,
    bound_pair,
    check_bounds,
    check_confidence,
    check_mapping,
)
from granex.fit._least_squares import Problem, solve
from granex.fit._linear_grid import linear_grid
from granex.fit._result import FitResult, finish
from granex.fit._starts import nonlinear_grid

__all__ = ["CollapseResult", "collapse"]

_EXPONENTS = ("lambda", "mu", "kappa")


@dataclass(frozen=True, eq=False)
class CollapseResult(FitResult):
    """A :class:`FitResult` of a collapse fit, with the Upsilon and Gamma collapses beside it.

    Attributes
    ----------
    f_ref : float
        Reference frequency [Hz] (geometric mean of the data's f_s): the law's parameters are
        those of the collapsed curve at ``omega_s = 2 pi f_ref``.
    mu_over_lambda, mu_over_lambda_stderr : float
        The scale-free result: 0 for the Upsilon (amplitude) collapse, 2 for Gamma.
    spread : float
        rms of the residuals of ln tau about the free collapse.
    spread_upsilon, spread_gamma : float
        The same with ``mu/lambda`` held at 0 (Upsilon) and at 2 (Gamma).
    fit_upsilon, fit_gamma : FitResult
        Those two constrained fits.
    delta_aicc : float
        ``fit_gamma.aicc - fit_upsilon.aicc`` (> 10: Upsilon decisively better).
    """

    f_ref: float = 1.0
    mu_over_lambda: float = 0.0
    mu_over_lambda_stderr: float = 0.0
    spread: float = 0.0
    spread_upsilon: float = 0.0
    spread_gamma: float = 0.0
    fit_upsilon: FitResult | None = None
    fit_gamma: FitResult | None = None
    delta_aicc: float = 0.0

    def _extra_rows(self) -> list:
        return [("mu/lambda", self.mu_over_lambda, self.mu_over_lambda_stderr, "1"),
                ("rms ln tau, free", self.spread, None, "1"),
                ("rms ln tau, Upsilon", self.spread_upsilon, None, "1"),
                ("rms ln tau, Gamma", self.spread_gamma, None, "1"),
                ("AICc(Gamma) - AICc(Upsilon)", self.delta_aicc, None, "1")]

    def report(self) -> str:
        """The fit's report followed by the side-by-side collapse quality."""
        lines = [
            FitResult.report(self),
            "[[Collapse]]",
            f"    mu/lambda = {self.mu_over_lambda:.4g} +/- {self.mu_over_lambda_stderr:.2g} "
            "(0: Upsilon = sqrt(a_s); 2: Gamma = a_s omega^2/g)",
            f"    rms residual of ln tau: free {self.spread:.4g}, Upsilon {self.spread_upsilon:.4g}"
            f", Gamma {self.spread_gamma:.4g}",
            f"    AICc(Gamma) - AICc(Upsilon) = {self.delta_aicc:.4g}",
        ]
        return "\n".join(lines)


def _check_collapse_data(a_s, f_s, tau, sigma):
    a = check_positive("a_s", a_s)
    f = check_positive("f_s", f_s)
    t = check_positive("tau", tau)
    try:
        a, f, t = np.broadcast_arrays(a, f, t)
    except ValueError as exc:
        raise ValueError(f"a_s, f_s and tau must broadcast together, got shapes "
                         f"{np.shape(a_s)}, {np.shape(f_s)}, {np.shape(tau)}") from exc
    a, f, t = (np.ascontiguousarray(v, dtype=np.float64).ravel() for v in (a, f, t))
    s = None
    if sigma is not None:
        s = check_positive("sigma", sigma)
        s = np.broadcast_to(s, t.shape).astype(np.float64) if s.ndim == 0 else s.ravel()
        if s.shape != t.shape:
            raise ValueError(f"sigma must be a scalar or have the shape of tau {t.shape}")
    return a, f, np.log(t), s


class _CollapseModel:
    """ln tau = law(exp(lambda ln a_s + mu ln(f/f_ref))) - kappa ln(f/f_ref)."""

    def __init__(self, law: _laws.Law, f_ref: float):
        self.law = law
        self.f_ref = f_ref

    def ln_x(self, a: NDArray, f: NDArray, lam: float, mu: float) -> NDArray:
        return lam * np.log(a) + mu * np.log(f / self.f_ref)

    def __call__(self, x: NDArray, params: Mapping[str, float]) -> NDArray:
        a, f = x[:, 0], x[:, 1]
        with np.errstate(over="ignore"):
            xx = np.exp(self.ln_x(a, f, params["lambda"], params["mu"]))
        return self.law.evaluate(xx, params) - params["kappa"] * np.log(f / self.f_ref)


def _collapse_fit(a: NDArray, f: NDArray, y: NDArray, sigma: NDArray | None, law: _laws.Law,
                  fixed: dict[str, float], bounds_user, profile, confidence: float,
                  start: Mapping[str, float] | None = None) -> FitResult:
    f_ref = float(np.exp(np.mean(np.log(f))))
    model = _CollapseModel(law, f_ref)
    x = np.column_stack([a, f])
    names = (*_EXPONENTS, *law.param_names)
    lb = {k: v for k, v in dict(bounds_user or {}).items() if k in law.param_names}
    bounds = check_bounds(law, lb)
    for k in _EXPONENTS:
        bounds[k] = tuple(dict(bounds_user or {}).get(k, (-20.0, 20.0)))
    bounds["lambda"] = tuple(dict(bounds_user or {}).get("lambda", (1e-3, 20.0)))
    free = [k for k in names if k not in fixed]
    n, k = y.size, len(free)
    if n <= k:
        raise ValueError(f"fewer points ({n}) than free parameters plus one ({k + 1}) of the "
                         "collapse fit")
    s = np.ones_like(y) if sigma is None else sigma
    w = 1.0 / s**2
    lnf = np.log(f / f_ref)

    if start is None:
        lam_axis = [fixed["lambda"]] if "lambda" in fixed else [0.25, 0.5, 1.0, 2.0]
        best = None
        for lam in lam_axis:
            mu_axis = ([fixed["mu"]] if "mu" in fixed
                       else (lam * np.linspace(-2.0, 4.0, 13)).tolist())
            for mu in mu_axis:
                xx = np.exp(model.ln_x(a, f, lam, mu))
                bnd = dict(bounds)
                if "upsilon0" in law.param_names:
                    lo0, hi0 = bnd["upsilon0"]
                    bnd["upsilon0"] = (lo0, min(hi0, float(xx.min()) * (1 - 1e-9)))
                # a coarser grid than fit_law's: the joint refinement does the rest
                axes = [[fixed[kk]] if kk in fixed
                        else nonlinear_grid(kk, xx, bnd)[::2].tolist()
                        for kk in law.nonlinear]
                combos = [dict(zip(law.nonlinear, c, strict=True))
                          for c in itertools.product(*axes)] or [{}]
                with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
                    g = np.array([law.basis(xx, **c) for c in combos])
                yy = y if "kappa" not in fixed else y + fixed["kappa"] * lnf
                extra = None if "kappa" in fixed else -lnf[:, None]
                chi2, la, bb, cc = linear_grid(
                    yy, w, g, ln_a=math.log(fixed["A"]) if "A" in fixed else None,
                    b=fixed.get("B"), extra=extra, b_min=max(bounds["B"][0], 0.0))
                j = int(np.argmin(chi2))
                if np.isfinite(chi2[j]) and (best is None or chi2[j] < best[0]):
                    kap = fixed["kappa"] if "kappa" in fixed else float(cc[j, 0])
                    best = (float(chi2[j]), {**combos[j], "A": math.exp(la[j]),
                                             "B": float(bb[j]), "lambda": lam, "mu": mu,
                                             "kappa": kap})
        if best is None:
            raise FitError("collapse: no starting point gives a finite chi-square")
        start = best[1]
    start = {**dict(start), **fixed}
    umag = float(np.max(np.abs(np.exp(model.ln_x(a, f, start["lambda"], start["mu"])))))
    scales = {"lambda": 1.0, "mu": 1.0, "kappa": 1.0, "A": 1.0,
              "B": abs(start["B"]) or 1.0, "upsilon0": umag, "p": 1.0, "beta": 1.0}
    problem = Problem(names=names, bounds=bounds, log_params=frozenset({"A"}),
                      scales={kk: scales.get(kk, 1.0) for kk in names},
                      predict=lambda p: model(x, p), y=y, sigma=s,
                      sigma_given=sigma is not None)
    params, res = solve(problem, start, free)
    prof = (["mu"] if "mu" in free else []) if profile is True else (
        [] if profile is False else list(profile))

    def refit(xn: NDArray, yn: NDArray, sn: NDArray | None) -> FitResult:
        return _collapse_fit(xn[:, 0], xn[:, 1], yn, sn, law, fixed, bounds_user, False,
                             confidence, start=params)

    formula = (f"tau = (f_s/f_ref)^-kappa g(a_s^lambda (omega_s/omega_ref)^mu), g: "
               f"{law.formula}; f_ref = {f_ref:.6g} Hz")
    return finish(problem, law=f"collapse[{law.name}]", formula=formula, params=params,
                  res=res, free=free, fixed=list(fixed), profile=prof, confidence=confidence,
                  x=x, predict=model, refit=refit, order=names)


def collapse(a_s: ArrayLike, f_s: ArrayLike, tau: ArrayLike, sigma: ArrayLike | None = None, *,
             law: str | _laws.Law = "vft_p", fit_kappa: bool = False,
             fixed: Mapping[str, float] | None = None,
             bounds: Mapping[str, tuple[float, float]] | None = None,
             profile: bool | Sequence[str] = True, confidence: float = ONE_SIGMA
             ) -> CollapseResult:
    """Which combination of amplitude and frequency controls tau? Fit a collapse.

    ``ln tau = -kappa ln(f_s/f_ref) + ln g(X)``, ``X = a_s^lambda (omega_s/omega_ref)^mu``,
    with ``g`` a flexible monotone law (default the VFT-p of :mod:`granex.laws`), by weighted
    least squares in ln tau as in :func:`granex.fit.fit_law`.

    Scale degeneracy: the law's own parameters absorb an overall power of ``X`` (exactly for
    ``upsilon0 = 0``, nearly otherwise), so ``lambda`` and ``mu`` are determined only up to a
    common factor: by default ``lambda`` is held at 1/2 (then ``mu = 0`` is the paper's
    Upsilon = sqrt(a_s), and ``mu = 1`` is sqrt(Gamma)), and the result to quote is
    ``mu/lambda`` (0: Upsilon collapse; 2: Gamma = a_s omega_s^2/g). Pass ``fixed={"mu": 0}``
    to fit ``lambda`` instead, or ``fixed={"lambda": 1}`` to read ``mu`` directly as the
    exponent of Gamma-like scaling. ``kappa`` (attempt time per cycle: ``kappa = 1``) is held
    at 0 unless ``fit_kappa`` (or ``fixed={"kappa": ...}``).

    With ``lambda`` free (``mu`` held) and a law with its own free power (``vft_p``'s ``p``)
    the problem is nearly degenerate and may not converge (:class:`granex.errors.FitError`):
    prefer ``law="vft"`` there.

    Starting values: a grid over ``mu/lambda`` from -2 to 4 with the law's own grid
    (``ln A``, ``B`` and ``kappa`` exactly linear), then a joint refinement. The collapse
    quality is reported side by side: the rms residual of ln tau with ``mu/lambda`` held at 0
    (Upsilon) and at 2 (Gamma), and the AICc difference of those two fits.

    Parameters
    ----------
    a_s : array_like
        Shaking amplitudes [m], > 0.
    f_s : array_like
        Shaking frequencies [Hz], > 0, at least two distinct values; broadcast with ``a_s``.
    tau : array_like
        Relaxation times [s], > 0, broadcast with ``a_s``.
    sigma : float or array_like, optional
        Error of ln tau.
    law : str or Law
        A law with a linear basis ("vft_p", "vft", "sqrt_vft", "arrhenius").
    fit_kappa : bool
        Fit the attempt-time exponent ``kappa``.
    fixed, bounds : mapping, optional
        As in :func:`granex.fit.fit_law`, also for "lambda", "mu", "kappa".
    profile : bool or sequence of str
        Profile-likelihood intervals (True: ``mu``).
    confidence : float

    Returns
    -------
    CollapseResult
        Parameters "lambda", "mu", "kappa" and the law's.
    """
    lw = _laws.get_law(law)
    if lw.basis is None:
        raise ValueError(f"collapse needs a law of the form ln A + B g(X) (vft, vft_p, sqrt_vft, "
                         f"arrhenius), got {lw.name!r}")
    a, f, y, s = _check_collapse_data(a_s, f_s, tau, sigma)
    if np.unique(f).size < 2:
        raise ValueError("collapse needs at least two distinct f_s: with one frequency mu is "
                         "not determined")
    conf = check_confidence(confidence)
    fx = {"lambda": 0.5}
    if not fit_kappa:
        fx["kappa"] = 0.0
    user = check_mapping("fixed", fixed)
    names = (*_EXPONENTS, *lw.param_names)
    for k_, b in check_mapping("bounds", bounds).items():
        if k_ not in names:
            raise ValueError(f"bounds: the collapse has no parameter {k_!r}; its parameters "
                             f"are {', '.join(names)}")
        if k_ in _EXPONENTS:
            bound_pair(k_, b)
    for k_, v in user.items():
        if k_ not in names:
            raise ValueError(f"fixed: the collapse has no parameter {k_!r}; its parameters are "
                             f"{', '.join(names)}")
        user[k_] = check_scalar(f"fixed[{k_!r}]", v)
    if "mu" in user and "lambda" not in user:
        fx.pop("lambda")
    if "kappa" in user and fit_kappa:
        raise ValueError("fit_kappa=True contradicts a fixed kappa")
    fx.update(user)
    main = _collapse_fit(a, f, y, s, lw, fx, bounds, profile, conf)
    lam_ref = fx.get("lambda", 0.5)
    ref = {k_: v for k_, v in fx.items() if k_ not in ("lambda", "mu")}
    fit_u = _collapse_fit(a, f, y, s, lw, {**ref, "lambda": lam_ref, "mu": 0.0}, bounds,
                          False, conf)
    fit_g = _collapse_fit(a, f, y, s, lw, {**ref, "lambda": lam_ref, "mu": 2.0 * lam_ref},
                          bounds, False, conf)
    lam, mu = main.params["lambda"], main.params["mu"]
    ratio = mu / lam
    if "lambda" in main.free and "mu" in main.free:
        i, j = main.free.index("lambda"), main.free.index("mu")
        c = main.covariance
        grad = np.array([-mu / lam**2, 1.0 / lam])
        sub = np.array([[c[i, i], c[i, j]], [c[j, i], c[j, j]]])
        var = float(grad @ sub @ grad)
        ratio_se = math.sqrt(var) if math.isfinite(var) and var >= 0 else math.inf
    elif "mu" in main.free:
        ratio_se = main.stderr["mu"] / lam
    elif "lambda" in main.free:
        # mu held: at mu = 0 the ratio is exactly 0 whatever lambda (no 0 * inf)
        ratio_se = 0.0 if mu == 0 else abs(mu) * main.stderr["lambda"] / lam**2
    else:
        ratio_se = 0.0

    def rms(r: FitResult) -> float:
        return float(np.sqrt(np.mean(r.residual**2)))

    base = {fl.name: getattr(main, fl.name) for fl in fields(FitResult)}
    return CollapseResult(
        **base,
        f_ref=float(np.exp(np.mean(np.log(f)))),
        mu_over_lambda=float(ratio),
        mu_over_lambda_stderr=float(ratio_se),
        spread=rms(main),
        spread_upsilon=rms(fit_u),
        spread_gamma=rms(fit_g),
        fit_upsilon=fit_u,
        fit_gamma=fit_g,
        delta_aicc=float(fit_g.aicc - fit_u.aicc),
    )

