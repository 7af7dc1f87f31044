"""fit_diffusion: the laws of the paper's Fig. 1b inset, D = D0 exp(-B / x), in ln D.

``ln D = ln D0 - B g(x)`` with ``g = 1/upsilon`` (law ``"diffusion"``) or ``g = 1/sqrt(Gamma)``
(``"diffusion_gamma"``) is, in ``-ln D = ln(1/D0) + B g``, a relaxation-time law of the
linear-basis kind: it is fitted as :func:`granex.fit.fit_law` (``(ln A, B)``
exact, ``B >= 0``), with ``A = 1/D0``, and the result is mapped back to ``D0``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex import laws as _laws
from granex._validation import as_float_array, check_positive, check_scalar
from granex.fit._checks import ONE_SIGMA, check_confidence, check_mapping
from granex.fit._law_fit import fit_law_logs
from granex.fit._result import FitResult

__all__ = ["diffusion_law", "fit_diffusion"]


def _inverse(x: NDArray) -> NDArray:
    out = np.full(x.shape, np.inf)
    ok = x > 0
    out[ok] = 1.0 / x[ok]
    return out


def _inverse_sqrt(x: NDArray) -> NDArray:
    out = np.full(x.shape, np.inf)
    ok = x > 0
    out[ok] = 1.0 / np.sqrt(x[ok])
    return out


_BASES = {"diffusion": _inverse, "diffusion_gamma": _inverse_sqrt}


def diffusion_law(law: str | _laws.Law) -> _laws.Law:
    """The registered diffusion law ``law``; a law of another observable is a ValueError."""
    lw = _laws.get_law(law)
    if lw.observable != "D" or lw.name not in _BASES:
        raise ValueError(f"law {lw.name!r} is not a diffusion law (it gives {lw.observable} "
                         f"against {lw.variable}); diffusion laws: "
                         f"{', '.join(_laws.laws_for('D'))}")
    return lw


def _tau_form(lw: _laws.Law) -> _laws.Law:
    """The law as 1/D = A exp(B g(x)), A = 1/D0: a linear-basis law of the tau machinery."""
    return _laws.Law(name=lw.name, function=lw.function, param_names=("A", "B"),
                     bounds=MappingProxyType({"A": (0.0, math.inf), "B": (0.0, math.inf)}),
                     formula=lw.formula, basis=_BASES[lw.name], nonlinear=())


def _from_tau_form(res: FitResult, lw: _laws.Law, refit) -> FitResult:
    """Map a fit of 1/D = A exp(B g) to D = D0 exp(-B g): D0 = 1/A, ln D = -ln(1/D)."""
    a = res.params["A"]
    d0 = 1.0 / a
    free = tuple("D0" if k == "A" else k for k in res.free)
    fixed = tuple("D0" if k == "A" else k for k in res.fixed)
    # d D0 / d A = -D0 / A: the covariance transforms with that Jacobian
    jac = np.array([(-d0 / a) if k == "A" else 1.0 for k in res.free])
    cov = res.covariance * np.outer(jac, jac)
    se_a = res.stderr["A"]
    stderr = {"D0": d0 * se_a / a if math.isfinite(se_a) else math.inf, "B": res.stderr["B"]}
    return replace(
        res, law=lw.name, formula=lw.formula,
        params=MappingProxyType({"D0": d0, "B": res.params["B"]}),
        stderr=MappingProxyType(stderr), free=free, fixed=fixed, covariance=cov,
        y=-res.y, residual=-res.residual, observable="ln D",
        at_bounds=tuple("D0" if k == "A" else k for k in res.at_bounds),
        _predict=lambda x, p: lw.evaluate(np.asarray(x, dtype=np.float64), p),
        _refit=refit,
    )


def fit_diffusion(x: ArrayLike, D: ArrayLike, law: str | _laws.Law = "diffusion",
                  sigma: ArrayLike | None = None, fixed: Mapping[str, float] | None = None, *,
                  profile: bool | Sequence[str] = True,
                  confidence: float = ONE_SIGMA) -> FitResult:
    """Fit the inset's diffusion law D = D0 exp(-B / upsilon) (or exp(-B / sqrt(Gamma))).

    Weighted least squares in ln D: ``chi^2 = sum_i [(ln D_law(x_i) - ln D_i) / sigma_i]^2``
    (``sigma`` the relative error of D), solved exactly (the law is linear in ``ln D0`` and
    ``B``, with ``B >= 0``), covariance errors (scaled by the reduced chi-square without
    ``sigma``) and a profile-likelihood interval for ``B``, as :func:`granex.fit.fit_law`.

    Parameters
    ----------
    x : array_like, shape (N,)
        Upsilon = sqrt(a_s) [m^1/2] for ``"diffusion"``, Gamma for ``"diffusion_gamma"``; > 0.
    D : array_like, shape (N,)
        Diffusion coefficients (> 0), e.g. from :func:`granex.analysis.diffusion_coefficient`
        [rad^2/s].
    law : {"diffusion", "diffusion_gamma"} or granex.laws.Law
    sigma : float or array_like, shape (N,), optional
        Error of ln D.
    fixed : mapping, optional
        ``{"D0": ...}`` or ``{"B": ...}`` held.
    profile : bool or sequence of str
        True: a profile interval for ``B``.
    confidence : float
        Level of the interval.

    Returns
    -------
    granex.fit.FitResult
        ``params`` ``D0`` [unit of D] and ``B`` [unit of x, or dimensionless for Gamma]; its
        ``y`` holds ln D and ``observable`` is "ln D".

    Raises
    ------
    ValueError
        Non-positive or non-finite x or D, shapes that differ, too few points.
    granex.errors.FitError
        The fit did not converge.
    """
    lw = diffusion_law(law)
    xx = as_float_array(lw.variable, x)
    if xx.ndim != 1:
        raise ValueError(f"{lw.variable} must be one-dimensional, got shape {xx.shape}")
    if (xx <= 0).any():
        raise ValueError(f"{lw.variable} must be > 0, got {xx[xx <= 0][:3].tolist()!r}")
    d = check_positive("D", D)
    if d.shape != xx.shape:
        raise ValueError(f"D must have the shape of {lw.variable} {xx.shape}, got {d.shape}")
    s = None
    if sigma is not None:
        s = check_positive("sigma", sigma)
        s = np.full(xx.shape, float(s)) if s.ndim == 0 else s
        if s.shape != xx.shape:
            raise ValueError(f"sigma must be a scalar or have the shape of {lw.variable} "
                             f"{xx.shape}, got {s.shape}")
    conf = check_confidence(confidence)
    fx: dict[str, float] = {}
    for k, v in check_mapping("fixed", fixed).items():
        if k not in lw.param_names:
            raise ValueError(f"fixed: law {lw.name!r} has no parameter {k!r}; its parameters "
                             f"are {', '.join(lw.param_names)}")
        fx["A" if k == "D0" else k] = (1.0 / check_scalar("fixed['D0']", v, positive=True)
                                       if k == "D0" else check_scalar(f"fixed[{k!r}]", v,
                                                                      minimum=0.0))
    tau_law = _tau_form(lw)
    if profile is True:
        prof: list[str] = ["B"] if "B" not in fx else []
    elif profile is False:
        prof = []
    else:
        prof = ["A" if k == "D0" else k for k in profile]

    def run(xv: NDArray, ln_d: NDArray, sig: NDArray | None, pr: list[str],
            start: Mapping[str, float] | None = None) -> FitResult:
        res = fit_law_logs(xv, -ln_d, sig, tau_law, fx, None, profile=pr, confidence=conf,
                           start=start)

        def refit(xr: NDArray, yr: NDArray, sr: NDArray | None, start_: Mapping | None = None
                  ) -> FitResult:
            st = dict(res.params) if start_ is None else {
                ("A" if k == "D0" else k): (1.0 / v if k == "D0" else v)
                for k, v in start_.items()}
            return run(xr, yr, sr, [], st)

        return _from_tau_form(res, lw, refit)

    return run(xx, np.log(d), s, prof)
