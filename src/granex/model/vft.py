"""The closed form of the extreme-event model.

The closed form's parameters (:meth:`ExtremeEventModel.vft_parameters`) and the material behind a
closed form (:meth:`ExtremeEventModel.from_vft_parameters`); the class methods delegate here. The
VFT-p law fitted to the exact curve is :func:`granex.fit.effective_vft` (fit sits above the
model).
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from scipy import optimize

from granex import evt
from granex._validation import check_scalar, scalar_or_array
from granex.evt.parents import check_parent
from granex.model.results import VFTParameters
from granex.units import G

__all__ = ["norming_kind_of", "vft_parameters", "from_vft_parameters"]


def norming_kind_of(parent: evt.Parent) -> Literal["galambos", "quantile"]:
    """Galambos' closed forms for the Gaussian parent (the paper's), else the quantile ones."""
    return "galambos" if isinstance(parent, evt.Gaussian) else "quantile"


def vft_parameters(model: Any, f_s: Any = None) -> VFTParameters:
    """:meth:`granex.model.ExtremeEventModel.vft_parameters` (see there)."""
    if model.coupling != "fixed":
        raise ValueError(
            f"vft_parameters needs coupling 'fixed': with {model.coupling!r} n varies with "
            "the shaking and tau has no closed form"
        )
    if model.n <= 1.0:
        raise ValueError(f"vft_parameters needs n > 1 (the norming constants diverge at "
                         f"n = 1), got n={model.n}")
    f = None if f_s is None else model._frequency(f_s)
    per_cycle = f is None and model.attempt == "cycle"
    log_tau0 = 0.0 if per_cycle else model._log_tau0(f)
    c_n, d_n = _norming(model, model.n)
    A = np.exp(log_tau0 - c_n / d_n)
    B = (model.theta_f / model.theta_el) * model.upsilon0 / d_n
    A_out = float(A) if f_s is None else scalar_or_array(A, f_s)
    return VFTParameters(A=A_out, B=float(B), upsilon0=model.upsilon0,
                         time_unit="cycle" if per_cycle else "s")


def _norming(model: Any, n: float) -> tuple[float, float]:
    c_n, d_n = evt.norming_constants(n, model.parent, kind=model.norming_kind)
    return float(c_n), float(d_n)


def from_vft_parameters(cls: Any, A: float, B: float, upsilon0: float, n: float | None = None,
                        *, f_s: float | None = None, theta_el: float = 5.0e-5,
                        parent: evt.Parent | None = None, gamma_f: float = 1.0,
                        g: float = G) -> Any:
    """:meth:`granex.model.ExtremeEventModel.from_vft_parameters` (see there)."""
    A = check_scalar("A", A, positive=True)
    B = check_scalar("B", B, positive=True)
    upsilon0 = check_scalar("upsilon0", upsilon0, positive=True)
    theta_el = check_scalar("theta_el", theta_el, positive=True)
    parent = evt.Gaussian() if parent is None else check_parent(parent)
    if n is not None:
        n = check_scalar("n", n, minimum=1.0, exclusive=True)

    kind = norming_kind_of(parent)

    def ratio_c_d(nn):
        c, d = evt.norming_constants(nn, parent, kind=kind)
        return np.asarray(c) / np.asarray(d)

    if f_s is None:
        if n is None:
            raise ValueError(
                "without f_s (attempt 'cycle') n must be given: A then fixes the attempt "
                "time tau_0 = A exp(c_n/d_n)"
            )
        attempt: Literal["cycle"] | float = float(A * np.exp(ratio_c_d(n)))
    else:
        f_s = check_scalar("f_s", f_s, positive=True)
        target = -math.log(A * f_s)  # c_n/d_n = ln(tau_0/A)
        n_solved = _solve_n(ratio_c_d, target)
        if n_solved is None:
            raise ValueError(
                f"no n > 1 gives A = {A!r} s at f_s = {f_s!r} Hz with attempt 'cycle' "
                f"(need c_n/d_n = ln(1/(A f_s)) = {target:.4g}); pass n without f_s to use "
                "a fixed attempt time instead"
            )
        if n is not None and not math.isclose(n, n_solved, rel_tol=1e-6):
            raise ValueError(
                f"n={n!r} is inconsistent with A = {A!r} s at f_s = {f_s!r} Hz "
                f"(attempt 'cycle' needs n = {n_solved:.6g}); omit n or omit f_s"
            )
        n = n_solved
        attempt = "cycle"
    _, d_n = evt.norming_constants(n, parent, kind=kind)
    theta_f = B * float(d_n) * theta_el / upsilon0
    return cls(a0=upsilon0**2, theta_el=theta_el, theta_f=theta_f, n=n, parent=parent,
               coupling="fixed", attempt=attempt, gamma_f=gamma_f, g=g)




def _solve_n(ratio_c_d, target: float) -> float | None:
    """``n > 1`` with ``c_n/d_n = target`` on the branch where ``c_n/d_n`` increases."""
    log_n = np.linspace(math.log(1.0 + 1e-6), 690.0, 4001)
    values = ratio_c_d(np.exp(log_n))
    i_min = int(np.argmin(values))
    if values[-1] < target or values[i_min] > target:
        return None
    # the first grid point right of the minimum that reaches the target brackets the root
    j = i_min + int(np.argmax(values[i_min:] >= target))
    if j == i_min:
        return float(np.exp(log_n[i_min]))
    root = optimize.brentq(
        lambda ln: float(ratio_c_d(np.exp(ln))) - target, log_n[j - 1], log_n[j],
        xtol=1e-14, rtol=1e-14,
    )
    return float(np.exp(root))
