"""The diffusion laws of the inset of Fig. 1b of D'Anna et al. (2003), returned as ln D.

``diffusion`` (Upsilon -> D) and ``diffusion_gamma`` (Gamma -> D): at fixed f_s the two are one
law in two variables (see :mod:`granex.laws`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex._validation import as_float_array, check_scalar, scalar_or_array
from granex.laws.tau import arrhenius_basis

__all__ = ["diffusion", "diffusion_gamma"]


# --------------------------------------------------------------------------------------------
# The diffusion laws of the paper's Fig. 1b inset
# --------------------------------------------------------------------------------------------


def inverse_sqrt_basis(x: NDArray) -> NDArray:
    """1/sqrt(x), +inf where x <= 0."""
    out = np.full(x.shape, np.inf)
    ok = x > 0
    out[ok] = 1.0 / np.sqrt(x[ok])
    return out


def _diffusion_ln(x: NDArray, d0: float, b: float, g: NDArray) -> NDArray:
    """ln D0 - B g, -inf where g is infinite (x <= 0: nothing diffuses)."""
    out = np.full(x.shape, -np.inf)
    fin = np.isfinite(g)
    out[fin] = np.log(d0) - b * g[fin] if b != 0 else np.log(d0)
    return out


def diffusion(upsilon: ArrayLike, D0: float, B: float) -> NDArray | float:
    """The diffusion law of the paper's Fig. 1b inset, ln of D = D0 exp(-B / upsilon).

    Parameters
    ----------
    upsilon : array_like
        Upsilon = sqrt(a_s) [m^1/2], any shape; ``-inf`` is returned where ``upsilon <= 0``.
    D0 : float
        Prefactor (> 0), unit of D (rad^2/s for the oscillator's angle).
    B : float
        Activation scale (>= 0), unit of ``upsilon``.

    Returns
    -------
    ln_D : ndarray or float
        ln D, same shape as ``upsilon``.
    """
    u = as_float_array("upsilon", upsilon)
    d0 = check_scalar("D0", D0, positive=True)
    b = check_scalar("B", B, minimum=0.0)
    return scalar_or_array(_diffusion_ln(u, d0, b, arrhenius_basis(u)), upsilon)


def diffusion_gamma(gamma: ArrayLike, D0: float, B: float) -> NDArray | float:
    """The inset's law at fixed f_s in Gamma, ln of D = D0 exp(-B / sqrt(Gamma)).

    Parameters
    ----------
    gamma : array_like
        Reduced peak acceleration Gamma (dimensionless), any shape; ``-inf`` where
        ``gamma <= 0``.
    D0 : float
        Prefactor (> 0), unit of D.
    B : float
        Activation scale (>= 0, dimensionless).

    Returns
    -------
    ln_D : ndarray or float
        ln D, same shape as ``gamma``.
    """
    x = as_float_array("gamma", gamma)
    d0 = check_scalar("D0", D0, positive=True)
    b = check_scalar("B", B, minimum=0.0)
    return scalar_or_array(_diffusion_ln(x, d0, b, inverse_sqrt_basis(x)), gamma)


def diffusion_kernel(basis: Callable[[NDArray], NDArray]):
    def kernel(x: NDArray, params: Mapping[str, float],
               options: Mapping[str, object]) -> NDArray:
        return _diffusion_ln(x, float(params["D0"]), float(params["B"]), basis(x))
    return kernel
