"""Compaction laws rho(t): ``kww`` (Philippe & Bideau 2002) and ``knight_log`` (Knight et al. 1995).

Both share the form ``rho(t) = rho_inf + (rho_0 - rho_inf) phi(t)`` with a relaxation function
``phi(0) = 1``, ``phi(inf) = 0``; rho is returned as is, not in logs (see :mod:`granex.laws`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex._validation import as_float_array, check_scalar, scalar_or_array

__all__ = ["knight_log", "kww"]


# --------------------------------------------------------------------------------------------
# Compaction laws rho(t)
# --------------------------------------------------------------------------------------------


def kww_relaxation(t: NDArray, tau: float, beta: float) -> NDArray:
    """exp[-(t/tau)^beta] on t >= 0 (unvalidated)."""
    with np.errstate(over="ignore", under="ignore", divide="ignore"):
        return np.exp(-np.power(t / tau, beta))


def knight_relaxation(t: NDArray, B: float, tau: float) -> NDArray:
    """1 / [1 + B ln(1 + t/tau)] on t >= 0 (unvalidated)."""
    return 1.0 / (1.0 + B * np.log1p(t / tau))


def _check_time(t: ArrayLike) -> NDArray:
    tt = as_float_array("t", t)
    if (tt < 0).any():
        raise ValueError(f"t must be >= 0 (time or tap number since the start), got "
                         f"{tt[tt < 0][:3].tolist()!r}")
    return tt


def kww(t: ArrayLike, rho_inf: float, rho_0: float, tau: float, beta: float
        ) -> NDArray | float:
    """Stretched-exponential compaction, rho = rho_inf - (rho_inf - rho_0) exp[-(t/tau)^beta].

    The law of Philippe & Bideau (Europhys. Lett. 60, 677 (2002)) for tapping above a threshold,
    where the packing reaches a stationary density ``rho_inf``.

    Parameters
    ----------
    t : array_like
        Time or tap number (>= 0), any shape; ``tau`` has its unit.
    rho_inf : float
        Stationary density (packing fraction, or a density in any unit).
    rho_0 : float
        Density at ``t = 0``, unit of ``rho_inf``.
    tau : float
        Relaxation time (> 0), unit of ``t``.
    beta : float
        Stretching exponent (> 0); 1 is a simple exponential.

    Returns
    -------
    rho : ndarray or float
        Same shape as ``t``, unit of ``rho_inf``.
    """
    tt = _check_time(t)
    ri = check_scalar("rho_inf", rho_inf)
    r0 = check_scalar("rho_0", rho_0)
    ta = check_scalar("tau", tau, positive=True)
    bt = check_scalar("beta", beta, positive=True)
    return scalar_or_array(ri + (r0 - ri) * kww_relaxation(tt, ta, bt), t)


def knight_log(t: ArrayLike, rho_inf: float, rho_0: float, B: float, tau: float
               ) -> NDArray | float:
    """Inverse-logarithmic compaction, rho = rho_inf - (rho_inf - rho_0) / [1 + B ln(1 + t/tau)].

    The law of Knight, Fandrich, Lau, Jaeger & Nagel (Phys. Rev. E 51, 3957 (1995)),
    ``rho(t) = rho_f - Delta rho_inf / [1 + B ln(1 + t/tau)]``, with ``rho_f = rho_inf`` and
    ``Delta rho_inf = rho_inf - rho_0``; at long times ``rho_inf - rho ~ 1/ln t``.

    Parameters
    ----------
    t : array_like
        Time or tap number (>= 0), any shape.
    rho_inf : float
        Final density (Knight's rho_f).
    rho_0 : float
        Density at ``t = 0``.
    B : float
        Dimensionless rate (>= 0).
    tau : float
        Time scale (> 0), unit of ``t``.

    Returns
    -------
    rho : ndarray or float
        Same shape as ``t``.
    """
    tt = _check_time(t)
    ri = check_scalar("rho_inf", rho_inf)
    r0 = check_scalar("rho_0", rho_0)
    b = check_scalar("B", B, minimum=0.0)
    ta = check_scalar("tau", tau, positive=True)
    return scalar_or_array(ri + (r0 - ri) * knight_relaxation(tt, b, ta), t)


def compaction_kernel(phi: Callable[..., NDArray], nonlinear: tuple[str, ...]):
    def kernel(t: NDArray, params: Mapping[str, float],
               options: Mapping[str, object]) -> NDArray:
        f = phi(t, **{k: float(params[k]) for k in nonlinear})
        return params["rho_inf"] + (params["rho_0"] - params["rho_inf"]) * f
    return kernel

