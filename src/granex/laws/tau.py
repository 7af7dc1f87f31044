"""The relaxation-time laws tau(upsilon), returned as ln tau, and the paper's Fig. 1b fit.

``vft``, ``vft_p``, ``arrhenius``, ``sqrt_vft`` and ``model`` (the exact extreme-event model); see
:mod:`granex.laws` for the table of the laws, their units and the ``model`` law's parameters.
The unvalidated kernels here (the bases ``g`` of ln tau = ln A + B g, and :func:`model_ln_tau`)
are the fast paths of :meth:`granex.laws.Law.evaluate` inside fits.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex import evt
from granex._validation import as_float_array, check_scalar, scalar_or_array

__all__ = [
    "MODEL_N",
    "PAPER_FIG1B",
    "PAPER_FIG1B_UPSILON_RANGE",
    "arrhenius",
    "model_law",
    "model_ln_tau",
    "sqrt_vft",
    "vft",
    "vft_p",
]


#: The paper's fit of its Fig. 1b (D'Anna et al. 2003): tau_x = A exp[B/(Upsilon - Upsilon0)^p].
#: A in s, Upsilon0 in m^1/2 (a displacement Upsilon0^2 of about 19 nm), B in m^(p/2).
PAPER_FIG1B: Mapping[str, float] = MappingProxyType(
    {"A": 6.5e-4, "B": 0.0072, "p": 0.95, "upsilon0": 1.37e-4}
)

#: The Upsilon range [m^1/2] over which the law of :data:`PAPER_FIG1B` spans the decades of
#: the figure's ordinate (tau from about 1e-2 s to a few 1e2 s); an approximate reading of the
#: figure's abscissa, used to generate synthetic data "over the figure's range".
PAPER_FIG1B_UPSILON_RANGE: tuple[float, float] = (5.0e-4, 2.0e-3)

#: Fluctuations per cycle held fixed in the ``model`` law (it trades off with theta_f/theta_el);
#: the value of :func:`granex.model.default_material`.
MODEL_N: float = 3.0


# --------------------------------------------------------------------------------------------
# Unvalidated kernels (used by the fitting code in tight loops). Arrays in, float64 arrays out.
# --------------------------------------------------------------------------------------------


def power_gap_basis(u: NDArray, upsilon0: float | NDArray, p: float | NDArray) -> NDArray:
    """(u - upsilon0)^-p, +inf where u <= upsilon0 (the arguments broadcast: a grid of
    upsilon0 and p against the points in one call)."""
    d = u - upsilon0
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        g = d ** np.negative(p)  # a scalar p = 1 is numpy's reciprocal, exactly rounded
    bad = d <= 0
    if bad.any():
        g = np.where(bad, np.inf, g)
    return g


def vft_basis(u: NDArray, upsilon0: float) -> NDArray:
    return power_gap_basis(u, upsilon0, 1.0)


def arrhenius_basis(u: NDArray) -> NDArray:
    return power_gap_basis(u, 0.0, 1.0)


def sqrt_vft_basis(u: NDArray, upsilon0: float | NDArray) -> NDArray:
    """1/sqrt(u^2 - upsilon0^2), +inf where u <= upsilon0; computed as (u-u0)(u+u0) (the
    arguments broadcast)."""
    d = u - upsilon0
    ok = d > 0
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        g = np.exp(-0.5 * (np.log(np.where(ok, d, 1.0)) + np.log(np.where(ok, u + upsilon0, 1.0))))
    return np.where(ok, g, np.inf)


def vft_basis_slope(u: NDArray, g: NDArray, upsilon0: float) -> tuple[NDArray]:
    """d/d upsilon0 of :func:`vft_basis`, given its value ``g``: (g^2,)."""
    return (g * g,)


def power_gap_basis_slope(u: NDArray, g: NDArray, upsilon0: float, p: float
                          ) -> tuple[NDArray, NDArray]:
    """(d/d upsilon0, d/d p) of :func:`power_gap_basis`, given its value ``g``:
    (p g / (u - upsilon0), -ln(u - upsilon0) g)."""
    d = u - upsilon0
    return p * g / d, -np.log(d) * g


def sqrt_vft_basis_slope(u: NDArray, g: NDArray, upsilon0: float) -> tuple[NDArray]:
    """d/d upsilon0 of :func:`sqrt_vft_basis`, given its value ``g``: (upsilon0 g^3,)."""
    return (upsilon0 * g * g * g,)


def linear_in_basis(ln_a: float, b: float, g: NDArray, u: NDArray, upsilon0: float) -> NDArray:
    """ln A + B g above ``upsilon0``, +inf at and below it (B = 0 gives ln A, never 0 * inf)."""
    out = np.full(g.shape, np.inf)
    above = u > upsilon0
    out[above] = ln_a + b * g[above] if b != 0 else ln_a
    return out


# --------------------------------------------------------------------------------------------
# Public laws
# --------------------------------------------------------------------------------------------


def _check_common(upsilon: ArrayLike, A: float, B: float) -> tuple[NDArray, float, float]:
    u = as_float_array("upsilon", upsilon)
    a = check_scalar("A", A, positive=True)
    b = check_scalar("B", B, minimum=0.0)
    return u, a, b


def vft(upsilon: ArrayLike, A: float, B: float, upsilon0: float) -> NDArray | float:
    """Vogel-Fulcher-Tammann law, ln of tau = A exp[B / (upsilon - upsilon0)].

    Parameters
    ----------
    upsilon : array_like
        Control variable, any shape (Upsilon [m^1/2], or a temperature [K], ...).
    A : float
        Prefactor (> 0), unit of tau (s).
    B : float
        Activation scale (>= 0), unit of ``upsilon``.
    upsilon0 : float
        Divergence point, unit of ``upsilon``.

    Returns
    -------
    ln_tau : ndarray or float
        ln tau, same shape as ``upsilon``; ``+inf`` where ``upsilon <= upsilon0``.
    """
    u, a, b = _check_common(upsilon, A, B)
    u0 = check_scalar("upsilon0", upsilon0)
    return scalar_or_array(linear_in_basis(np.log(a), b, vft_basis(u, u0), u, u0), upsilon)


def vft_p(upsilon: ArrayLike, A: float, B: float, upsilon0: float, p: float) -> NDArray | float:
    """Generalised VFT law of the paper, ln of tau = A exp[B / (upsilon - upsilon0)^p].

    Parameters
    ----------
    upsilon : array_like
        Control variable, any shape.
    A : float
        Prefactor (> 0), unit of tau (s).
    B : float
        Activation scale (>= 0), unit of ``upsilon`` to the power ``p``.
    upsilon0 : float
        Divergence point, unit of ``upsilon``.
    p : float
        Exponent (> 0); ``p = 1`` is :func:`vft`. The paper finds p = 0.95.

    Returns
    -------
    ln_tau : ndarray or float
        ln tau, same shape as ``upsilon``; ``+inf`` where ``upsilon <= upsilon0``.
    """
    u, a, b = _check_common(upsilon, A, B)
    u0 = check_scalar("upsilon0", upsilon0)
    pp = check_scalar("p", p, positive=True)
    g = power_gap_basis(u, u0, pp)
    return scalar_or_array(linear_in_basis(np.log(a), b, g, u, u0), upsilon)


def arrhenius(upsilon: ArrayLike, A: float, B: float) -> NDArray | float:
    """Arrhenius law, ln of tau = A exp(B / upsilon).

    Parameters
    ----------
    upsilon : array_like
        Control variable, any shape; ``+inf`` is returned where ``upsilon <= 0``.
    A : float
        Prefactor (> 0), unit of tau (s).
    B : float
        Activation scale (>= 0), unit of ``upsilon``.

    Returns
    -------
    ln_tau : ndarray or float
        ln tau, same shape as ``upsilon``.
    """
    u, a, b = _check_common(upsilon, A, B)
    return scalar_or_array(linear_in_basis(np.log(a), b, arrhenius_basis(u), u, 0.0), upsilon)


def sqrt_vft(upsilon: ArrayLike, A: float, B: float, upsilon0: float) -> NDArray | float:
    """The paper's asymptotic law, ln of tau = A exp[B / sqrt(upsilon^2 - upsilon0^2)].

    The closed form of the extreme-event model with a Gaussian parent in its exponential-tail
    limit: ``upsilon0 = sqrt(a0)``, ``B = (theta_f/theta_el) upsilon0 sqrt(2 ln n)``,
    ``A = tau0 sqrt(4 pi ln n) / n^2``.

    Parameters
    ----------
    upsilon : array_like
        Control variable, any shape.
    A : float
        Prefactor (> 0), unit of tau (s).
    B : float
        Activation scale (>= 0), unit of ``upsilon``.
    upsilon0 : float
        Divergence point (>= 0), unit of ``upsilon``.

    Returns
    -------
    ln_tau : ndarray or float
        ln tau, same shape as ``upsilon``; ``+inf`` where ``upsilon <= upsilon0``.
    """
    u, a, b = _check_common(upsilon, A, B)
    u0 = check_scalar("upsilon0", upsilon0, minimum=0.0)
    return scalar_or_array(linear_in_basis(np.log(a), b, sqrt_vft_basis(u, u0), u, u0), upsilon)


def model_ln_tau(u: NDArray, ln_a: float, b: float, upsilon0: float, beta: float,
                  n: float) -> NDArray:
    """Unvalidated kernel of :func:`model_law`."""
    parent = evt.Gaussian() if beta == 2.0 else evt.StretchedExponential(beta)
    ln_n = np.log(n)
    ln_tau0 = ln_a + 2.0 * ln_n - 0.5 * np.log(4.0 * np.pi * ln_n)
    g = sqrt_vft_basis(u, upsilon0)
    out = np.full(u.shape, np.inf)
    x = np.full(u.shape, np.inf)
    fin = np.isfinite(g)
    with np.errstate(over="ignore"):
        x[fin] = (b / np.sqrt(2.0 * ln_n)) * g[fin]
    ok = np.isfinite(x)
    if ok.any():
        log_s = np.asarray(evt.log_exceedance(x[ok], n, parent), dtype=np.float64)
        out[ok] = ln_tau0 - log_s
    return out


def model_kernel(u: NDArray, params: Mapping[str, float],
                  options: Mapping[str, object]) -> NDArray:
    """:meth:`Law.evaluate` of the "model" law: :func:`model_ln_tau` from named parameters."""
    return model_ln_tau(u, float(np.log(params["A"])), float(params["B"]),
                         float(params["upsilon0"]), float(params["beta"]),
                         float(options.get("n", MODEL_N)))


def model_law(upsilon: ArrayLike, A: float, B: float, upsilon0: float, beta: float = 2.0, *,
              n: float = MODEL_N) -> NDArray | float:
    """The exact extreme-event model as a law, ln tau = ln tau0 - ln S_n(x_f).

    ``x_f = B / [sqrt(2 ln n) sqrt(upsilon^2 - upsilon0^2)]``, ``S_n(x) = 1 - F(x)^n`` with
    ``F`` the stretched-exponential parent of shape ``beta`` standardised to unit variance
    (``beta = 2``: Gaussian), and ``tau0 = A n^2 / sqrt(4 pi ln n)``. ``A``, ``B`` and
    ``upsilon0`` mean what they mean in :func:`sqrt_vft`, the model's far-tail asymptote for
    a Gaussian parent. Material parameters for the chosen ``n``: ``a0 = upsilon0^2`` (with
    Upsilon = sqrt(a_s)), ``theta_f/theta_el = B / (upsilon0 sqrt(2 ln n))``.

    Parameters
    ----------
    upsilon : array_like
        Control variable, any shape (Upsilon [m^1/2]).
    A : float
        Prefactor (> 0) [s].
    B : float
        Activation scale (>= 0), unit of ``upsilon``.
    upsilon0 : float
        Elastic threshold (>= 0), unit of ``upsilon``.
    beta : float, optional
        Parent shape (> 0); 2 is the Gaussian.
    n : float, optional
        Fluctuations per cycle (> 1), held fixed (default :data:`MODEL_N`).

    Returns
    -------
    ln_tau : ndarray or float
        ln tau [ln s], same shape as ``upsilon``; ``+inf`` where ``upsilon <= upsilon0``.
    """
    u, a, b = _check_common(upsilon, A, B)
    u0 = check_scalar("upsilon0", upsilon0, minimum=0.0)
    bt = check_scalar("beta", beta, positive=True)
    nn = check_scalar("n", n, minimum=1.0, exclusive=True)
    return scalar_or_array(model_ln_tau(u, float(np.log(a)), b, u0, bt, nn), upsilon)
