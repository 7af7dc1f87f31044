"""The material behind a closed form (:meth:`ExtremeEventModel.from_vft_parameters`) and the
kind of the norming constants; the VFT-p law of the exact curve is :func:`granex.fit.effective_vft`.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from scipy import optimize

from granex import evt
from granex._validation import check_scalar
from granex.evt.parents import check_parent

__all__ = ["norming_kind_of", "vft_material"]


def norming_kind_of(parent: evt.Parent) -> Literal["galambos", "quantile"]:
    """Galambos' closed forms for the Gaussian parent (the paper's), else the quantile ones."""
    return "galambos" if isinstance(parent, evt.Gaussian) else "quantile"


def vft_material(A: float, B: float, upsilon0: float, n: float | None = None, *,
                 f_s: float | None = None, theta_el: float = 5.0e-5,
                 parent: evt.Parent | None = None) -> dict[str, object]:
    """The material fields (``a0``, ``theta_el``, ``theta_f``, ``n``, ``parent``, ``coupling``,
    ``attempt``) of :meth:`granex.model.ExtremeEventModel.from_vft_parameters` (see there)."""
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
    return dict(a0=upsilon0**2, theta_el=theta_el, theta_f=theta_f, n=n, parent=parent,
                coupling="fixed", attempt=attempt)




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
