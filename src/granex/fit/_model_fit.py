"""fit_model: the exact extreme-event model fitted to tau(Upsilon); effective_vft: a VFT-p law
fitted to the model's own curve."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from granex import evt
from granex import laws as _laws
from granex._validation import as_float_array, check_choice, check_scalar
from granex.fit._checks import (
    ONE_SIGMA,
    check_confidence,
    check_data,
    check_fixed,
)
from granex.fit._law_fit import fit_law_logs, fit_vft_p
from granex.fit._result import FitResult
from granex.model import EffectiveVFT, ExtremeEventModel
from granex.model.fracture import Method

__all__ = ["ModelFit", "fit_model", "effective_vft"]


@dataclass(frozen=True, eq=False)
class ModelFit(FitResult):
    """A :class:`FitResult` of the ``model`` law, with the material parameters for its ``n``.

    The identifiable combinations are the fit's parameters ``A`` [s], ``B`` [m^1/2],
    ``upsilon0`` [m^1/2] (and ``beta`` for the stretched parent); with ``Upsilon = sqrt(a_s)``
    and the chosen ``n`` they give the material:

    - ``a0 = upsilon0^2`` [m],
    - ``theta_f/theta_el = B / (upsilon0 sqrt(2 ln n))`` (theta_el itself is not identifiable),
    - ``tau0 = A n^2 / sqrt(4 pi ln n)`` [s], the attempt time.

    Attributes
    ----------
    n : float
        Fluctuations per cycle, held fixed in the fit.
    parent : str
        "gaussian" or "stretched".
    material, material_stderr : mapping
        "a0", "theta_ratio", "tau0" -> value and standard error (delta method from the
        covariance); with ``f_s`` given also "tau0_cycles" = tau0 f_s (1 for attempt "cycle").
    """

    n: float = _laws.MODEL_N
    parent: str = "gaussian"
    material: Mapping[str, float] = field(default_factory=dict)
    material_stderr: Mapping[str, float] = field(default_factory=dict)

    def to_model(self, theta_el: float = 5.0e-5, **kwargs):
        """An :class:`granex.model.ExtremeEventModel` with this material (attempt = tau0 s).

        ``theta_el`` [rad] is not identifiable from tau: only ``theta_f/theta_el`` is.
        Further keyword arguments go to the model (``gamma_f``, ``g``).
        """
        beta = self.params["beta"]
        parent = evt.Gaussian() if beta == 2.0 else evt.StretchedExponential(beta)
        theta_el = check_scalar("theta_el", theta_el, positive=True)
        return ExtremeEventModel(a0=self.material["a0"], theta_el=theta_el,
                                 theta_f=self.material["theta_ratio"] * theta_el, n=self.n,
                                 parent=parent, coupling="fixed", attempt=self.material["tau0"],
                                 **kwargs)

    def report(self) -> str:
        """The fit's report followed by the material parameters."""
        lines = [FitResult.report(self), f"[[Material for n = {self.n:g}]]"]
        for k, v in self.material.items():
            lines.append(f"    {k:>12} = {v:.6g} +/- {self.material_stderr[k]:.3g}")
        return "\n".join(lines)


def fit_model(upsilon: ArrayLike, tau: ArrayLike,
              parent: Literal["gaussian", "stretched"] = "gaussian",
              sigma: ArrayLike | None = None, *, n: float = _laws.MODEL_N,
              fixed: Mapping[str, float] | None = None,
              bounds: Mapping[str, tuple[float, float]] | None = None,
              profile: bool | Sequence[str] = True, confidence: float = ONE_SIGMA,
              f_s: float | None = None) -> ModelFit:
    """Fit the exact extreme-event model (law ``"model"`` of :mod:`granex.laws`) to tau(Upsilon).

    ``tau = tau0 / [1 - F_beta(x_f)^n]`` with ``x_f = B / [sqrt(2 ln n) sqrt(Upsilon^2 -
    Upsilon0^2)]``: the parent is Gaussian (``beta = 2`` held) or a stretched exponential of
    free shape ``beta``. ``n`` is held fixed: it trades off with theta_f/theta_el, and enters
    the curve's shape only weakly (near saturation, where tau approaches tau0); compare the
    ``chisqr`` of fits at several ``n`` to test it. Fitting as :func:`granex.fit.fit_law`
    (weighted least squares in ln tau, automatic start, covariance errors, profile intervals
    for ``upsilon0`` and ``beta``).

    Parameters
    ----------
    upsilon : array_like, shape (N,)
        Upsilon = sqrt(a_s) [m^1/2].
    tau : array_like, shape (N,)
        Relaxation times [s], > 0.
    parent : {"gaussian", "stretched"}
    sigma : float or array_like, optional
        Error of ln tau.
    n : float
        Fluctuations per cycle (> 1), default :data:`granex.laws.MODEL_N`.
    fixed, bounds, profile, confidence
        As in :func:`granex.fit.fit_law`.
    f_s : float, optional
        Shaking frequency [Hz]: adds ``tau0_cycles = tau0 f_s`` to the material.

    Returns
    -------
    ModelFit
    """
    check_choice("parent", parent, ("gaussian", "stretched"))
    nn = check_scalar("n", n, minimum=1.0, exclusive=True)
    law = replace(_laws.get_law("model"), options=MappingProxyType({"n": nn}))
    u, y, s = check_data(upsilon, tau, sigma)
    fx = check_fixed(law, fixed)
    if parent == "gaussian":
        if "beta" in fx and fx["beta"] != 2.0:
            raise ValueError(f"parent 'gaussian' is beta = 2; got fixed beta = {fx['beta']!r} "
                             "(use parent='stretched')")
        fx["beta"] = 2.0
    conf = check_confidence(confidence)
    res = fit_law_logs(u, y, s, law, fx, bounds, profile=profile, confidence=conf)
    p = res.params
    c = math.sqrt(2.0 * math.log(nn))
    var_of = res.delta_variance

    u0, b, a = p["upsilon0"], p["B"], p["A"]
    tau0 = a * nn**2 / math.sqrt(4.0 * math.pi * math.log(nn))
    material = {"a0": u0**2, "theta_ratio": b / (u0 * c) if u0 > 0 else math.inf, "tau0": tau0}
    mse = {
        "a0": math.sqrt(var_of({"upsilon0": 2.0 * u0})),
        "theta_ratio": (math.sqrt(var_of({"B": 1.0 / (u0 * c), "upsilon0": -b / (u0**2 * c)}))
                        if u0 > 0 else math.inf),
        "tau0": math.sqrt(var_of({"A": tau0 / a})),
    }
    if f_s is not None:
        fs = check_scalar("f_s", f_s, positive=True)
        material["tau0_cycles"] = tau0 * fs
        mse["tau0_cycles"] = mse["tau0"] * fs
    base = {fl.name: getattr(res, fl.name) for fl in fields(FitResult)}
    return ModelFit(**base, n=nn, parent=parent, material=MappingProxyType(material),
                    material_stderr=MappingProxyType(mse))


def effective_vft(model: ExtremeEventModel, upsilon_range: tuple[float, float], f_s: float,
                  method: Method = "exact", n_points: int = 200,
                  max_probability: float = 0.1) -> EffectiveVFT:
    """Fit ``tau = A exp[B/(Upsilon - Upsilon0)^p]`` to a model's own ``tau_x``.

    Which exponent ``p`` does the model predict for a given parent? The model's
    ``ln tau_x`` on ``n_points`` equally spaced ``Upsilon = sqrt(a_s)`` is fitted by least
    squares in ``ln tau`` with all four parameters free (``0 <= Upsilon0 <`` the lower end
    of the range, ``0.05 <= p <= 20``) by :func:`fit_vft_p`, the fitter of
    ``fit_law(..., "vft_p")`` (variable projection from a grid of starts).

    For the :func:`granex.model.paper_material` with its parent swapped (113 Hz, method
    "exact", ``Upsilon = 4e-4 .. 1e-3 m^1/2``) it gives p = 1.60 (Gaussian), 0.95 (Laplace) and
    0.91 (stretched exponential, beta = 0.95): the exact Gaussian model is *not* a VFT law. The
    whole table, and how ``p`` depends on the window: the README's "Which VFT exponent does the
    exact model predict?" (the three exponents are checked in tests/model/test_vft.py).

    Parameters
    ----------
    model : granex.model.ExtremeEventModel
    upsilon_range : (float, float)
        ``(low, high)`` [m^1/2], ``sqrt(a0) < low < high``.
    f_s : float
        Frequency [Hz].
    method : {"exact", "gumbel", "paper"}
        The model curve to fit.
    n_points : int
        Points of the grid, >= 5.
    max_probability : float
        Largest fracture probability per cycle allowed in the range (the fit is meant for
        rare events); a ValueError names the value when it is exceeded.

    Returns
    -------
    granex.model.EffectiveVFT
        ``A, B, upsilon0, p``, the rms and largest residual in ``ln tau``, and the fitted
        grid and curve.
    """
    lo_hi = as_float_array("upsilon_range", upsilon_range)
    if lo_hi.shape != (2,):
        raise ValueError(f"upsilon_range must be (low, high), got shape {lo_hi.shape}")
    u_lo, u_hi = (float(v) for v in lo_hi)
    if not u_lo > model.upsilon0:
        raise ValueError(
            f"upsilon_range must start above Upsilon0 = sqrt(a0) = {model.upsilon0:.6g}, "
            f"got {u_lo!r} (tau is infinite at and below it)"
        )
    if not u_hi > u_lo:
        raise ValueError(f"upsilon_range must be increasing, got ({u_lo!r}, {u_hi!r})")
    f = check_scalar("f_s", f_s, positive=True)
    n_points = int(check_scalar("n_points", n_points, minimum=5.0))
    max_probability = check_scalar("max_probability", max_probability, positive=True)
    u = np.linspace(u_lo, u_hi, n_points)
    a_s = u**2
    log_s = model.log_fracture_probability(a_s, "exact", f_s=f)
    if float(log_s.max()) > math.log(max_probability):
        raise ValueError(
            f"the fracture probability per cycle reaches {math.exp(float(log_s.max())):.3g} > "
            f"max_probability = {max_probability:g} at Upsilon = {u_hi:.4g}: the range is not "
            "one of rare events; lower its upper end"
        )
    y = model.log_tau(a_s, f, method)
    best = fit_vft_p(u, y).params
    b, u0, p = float(best["B"]), float(best["upsilon0"]), float(best["p"])
    ln_a = math.log(best["A"])
    res = ln_a + b / (u - u0) ** p - y
    return EffectiveVFT(A=math.exp(ln_a), B=b, upsilon0=u0, p=p,
                        rms=float(np.sqrt(np.mean(res**2))), max_abs=float(np.abs(res).max()),
                        upsilon=u, log_tau=y, method=method, f_s=f)
