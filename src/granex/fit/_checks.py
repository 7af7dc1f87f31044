"""The checks of a fit's arguments, shared by every fit of granex.fit.

The data (:func:`check_data`, :func:`check_sigma`), the law (:func:`tau_law`), the fixed
parameters, bounds, profiled parameters and confidence level, each a ValueError naming the
argument and the problem; :data:`ONE_SIGMA`, the default confidence.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex import laws as _laws
from granex._validation import as_float_array, check_positive, check_scalar
from granex.errors import DegenerateFitWarning, DuplicateRowsWarning

__all__ = [
    "ONE_SIGMA",
    "bound_pair",
    "check_bounds",
    "check_confidence",
    "check_data",
    "check_fixed",
    "check_mapping",
    "check_sigma",
    "profile_names",
    "tau_law",
    "warn_at_bounds",
    "warn_data",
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


def threshold_checks(law: _laws.Law, u: NDArray, fixed: dict[str, float],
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


def warn_data(who: str, u: NDArray, y: NDArray, n_params: int, x_name: str = "upsilon"
              ) -> None:
    """Warn about data that cannot carry a fit of ``n_params`` free parameters as given:
    rows repeated exactly (:class:`~granex.errors.DuplicateRowsWarning`), fewer distinct
    ``x_name`` values than parameters (:class:`~granex.errors.DegenerateFitWarning`).
    ``y``: ln tau (or the fitted quantity)."""
    # rows in (u, y) order (np.unique(axis=0)'s order, at a fraction of its cost)
    order = np.lexsort((y, u))
    su, sy = u[order], y[order]
    same_u = su[1:] == su[:-1]
    repeat = same_u & (sy[1:] == sy[:-1])
    extra = int(repeat.sum())
    if extra:
        first = (su[np.argmax(repeat)], sy[np.argmax(repeat)])
        warnings.warn(DuplicateRowsWarning(
            f"{who}: {extra} of the {u.size} points repeat another exactly (e.g. {x_name} = "
            f"{first[0]:.6g}, ln tau = {first[1]:.6g}): each copy counts as a measurement and "
            "shrinks the errors (by sqrt(2) when every row is doubled); remove the repeated "
            "rows unless they are independent measurements"), stacklevel=3)
    distinct = u.size - int(same_u.sum())
    if distinct < n_params:
        warnings.warn(DegenerateFitWarning(
            f"{who}: the {u.size} points have {distinct} distinct {x_name} value(s) "
            f"({', '.join(f'{v:.6g}' for v in np.unique(u)[:3])}), fewer than the "
            f"{n_params} free parameters of the law(s) fitted: the data do not determine "
            f"the fit, and a ranking of laws on them means nothing; measure at more values "
            f"of {x_name}"),
            stacklevel=3)


def warn_at_bounds(who: str, law: str, res) -> None:
    """Warn (:class:`~granex.errors.DegenerateFitWarning`) when fit ``res`` of ``law`` ended
    with a parameter at a bound: its value is the bound's, not the data's, and its error is
    not an error bar."""
    if res.at_bounds:
        values = dict(res.params)
        warnings.warn(DegenerateFitWarning(
            f"{who}: the fit of {law} ended at a bound of "
            + ", ".join(f"{k} ({k} = {values[k]:.6g})" for k in res.at_bounds)
            + ": that value is the bound's, not the data's, and its error is not an error "
            "bar; widen the bounds, fix the parameter, or add data that constrain it"),
            stacklevel=3)
