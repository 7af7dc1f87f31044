"""PRE 64's collapse: the exponent n for which tau is one function of tau_v = Gamma^n/(2 pi f_s).

D'Anna & Gremaud (Phys. Rev. E 64, 011306, 2001) collapse their loss-peak relaxation times,
measured at f_s = 50-200 Hz, on the variable ``tau_v = Gamma^n / (2 pi f_s)`` with
``n = 0.5-0.6``. :func:`collapse_exponent` finds the ``n`` that best collapses any set of
``tau(a_s, f_s)`` (measured, or a model's curves), so a material can be set beside that
published number.

What to expect. Write ``ln tau = G(ln a_s) - kappa ln f_s`` locally, with
``G' = d ln tau / d ln a_s`` at fixed ``f_s`` and ``kappa`` the exponent of ``tau ~ f_s^-kappa``
at fixed ``a_s``. ``ln tau_v = n ln a_s + (2n - 1) ln(2 pi f_s) - n ln g``, and tau is constant
along the lines of constant ``tau_v`` when ``n = G' / (2 G' + kappa) = 1 / (2 + kappa/G')``:

- a fixed attempt time (``kappa = 0``): ``n = 1/2`` exactly, since ``Gamma^(1/2)/omega_s =
  sqrt(a_s/g)`` is Upsilon up to a constant;
- one attempt per shaking cycle (``kappa = 1``, ``G' < 0``): ``n = 1/(2 - 1/|G'|)``, a little
  above 1/2, the more so where tau falls less steeply (on the paper's Fig. 1b law ``|G'|``
  falls from about 9 at Upsilon = 5e-4 to 3 at 1e-3 m^1/2: 0.53 to 0.59);
- a power law ``tau = c a_s^-m f_s^-kappa`` collapses exactly, with ``n = m / (2 m - kappa)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PchipInterpolator
from scipy.optimize import minimize_scalar

from granex import units
from granex._validation import check_positive
from granex.errors import FitError

__all__ = ["PRE64_EXPONENT_RANGE", "CollapseExponent", "collapse_exponent"]

#: the published exponents of D'Anna & Gremaud, PRE 64, 011306 (2001), over f_s = 50-200 Hz
PRE64_EXPONENT_RANGE: tuple[float, float] = (0.5, 0.6)


@dataclass(frozen=True)
class CollapseExponent:
    """The exponent that best collapses ``ln tau`` on ``ln tau_v = ln[Gamma^n / (2 pi f_s)]``.

    Attributes
    ----------
    n : float
        The best exponent.
    rms : float
        rms of ``ln tau`` of one frequency's points about another frequency's curve at the same
        ``tau_v`` (all ordered pairs of frequencies, points inside the other curve's range), at
        ``n``: 0 for an exact collapse.
    n_grid, rms_grid : ndarray
        That quality on a grid of ``n`` (NaN where the curves do not overlap).
    frequencies : tuple of float
        The distinct ``f_s`` [Hz] of the data.
    """

    n: float
    rms: float
    n_grid: NDArray[np.float64]
    rms_grid: NDArray[np.float64]
    frequencies: tuple[float, ...]

    def rms_at(self, n: float) -> float:
        """The collapse quality at another exponent (e.g. a published one)."""
        return float(_quality(n, self._curves))

    #: the per-frequency (ln Gamma, ln omega_s, ln tau), kept for :meth:`rms_at`
    _curves: tuple = field(default=(), repr=False, compare=False)


def _quality(n: float, curves: tuple) -> float:
    """rms of ln tau about the other frequencies' interpolated curves at the same ln tau_v."""
    splines = []
    xs = []
    for ln_gamma, ln_w, y in curves:
        x = n * ln_gamma - ln_w
        order = np.argsort(x)
        x, yy = x[order], y[order]
        if np.any(np.diff(x) <= 0.0):
            return np.nan
        splines.append(PchipInterpolator(x, yy, extrapolate=False))
        xs.append((x, yy))
    res = []
    for i, spline in enumerate(splines):
        for j, (x, y) in enumerate(xs):
            if i != j:
                inside = (x >= xs[i][0][0]) & (x <= xs[i][0][-1])
                res.append(y[inside] - spline(x[inside]))
    r = np.concatenate(res)
    return float(np.sqrt(np.mean(r**2))) if r.size else np.nan


def collapse_exponent(a_s: ArrayLike, f_s: ArrayLike, tau: ArrayLike, *,
                      n_range: tuple[float, float] = (0.2, 1.2),
                      n_grid: int = 51) -> CollapseExponent:
    """The exponent ``n`` for which ``tau`` is one function of ``tau_v = Gamma^n / (2 pi f_s)``.

    The collapse test of D'Anna & Gremaud, PRE 64, 011306 (2001) (published: ``n = 0.5-0.6``
    over ``f_s = 50-200 Hz``). For each ``n`` every frequency's ``ln tau`` is interpolated
    (monotone cubic, PCHIP) against ``ln tau_v``; the quality is the rms difference of each
    frequency's points from every other frequency's curve where the ranges overlap. ``n`` is
    its minimum: a grid scan over ``n_range`` then a bounded scalar minimisation around the best
    grid point. Exact collapses give ``rms`` at interpolation error: a fixed attempt time gives
    ``n = 1/2``, a power law ``c a_s^-m f_s^-kappa`` gives ``m / (2 m - kappa)``.

    Parameters
    ----------
    a_s, f_s, tau : array_like
        Shaking amplitude [m], frequency [Hz] and relaxation time [s], positive and finite,
        broadcast together; at least two distinct frequencies with three distinct amplitudes
        each (repeated amplitudes of a frequency enter with their mean ln tau).
    n_range : (float, float)
        The exponents searched, ``0 < lo < hi``.
    n_grid : int
        Grid points of the scan (>= 3).

    Returns
    -------
    CollapseExponent

    Raises
    ------
    ValueError
        Bad input (naming the argument).
    FitError
        No exponent in ``n_range`` makes the frequencies' ranges of ``tau_v`` overlap.
    """
    a = check_positive("a_s", a_s)
    f = check_positive("f_s", f_s)
    t = check_positive("tau", tau)
    try:
        a, f, t = (np.ascontiguousarray(v, dtype=np.float64).ravel()
                   for v in np.broadcast_arrays(a, f, t))
    except ValueError as exc:
        raise ValueError(f"a_s, f_s and tau must broadcast together, got shapes "
                         f"{np.shape(a_s)}, {np.shape(f_s)}, {np.shape(tau)}") from exc
    lo, hi = (float(v) for v in n_range)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 < lo < hi):
        raise ValueError(f"n_range must be (lo, hi) with 0 < lo < hi, got {n_range!r}")
    if int(n_grid) < 3:
        raise ValueError(f"n_grid must be >= 3, got {n_grid!r}")
    freqs = np.unique(f)
    if freqs.size < 2:
        raise ValueError(f"f_s must hold at least two distinct frequencies, got {freqs.tolist()}")
    curves = []
    for fr in freqs:
        sel = f == fr
        # repeated amplitudes: their mean ln tau (the interpolant needs distinct points)
        aa, inverse = np.unique(a[sel], return_inverse=True)
        if aa.size < 3:
            raise ValueError(f"each frequency needs at least three distinct a_s; f_s = {fr:g} Hz "
                             f"has {aa.size}")
        yy = np.bincount(inverse, weights=np.log(t[sel])) / np.bincount(inverse)
        curves.append((np.log(np.asarray(units.gamma(aa, fr), dtype=float)),
                       np.full(aa.size, np.log(2.0 * np.pi * fr)), yy))
    curves = tuple(curves)
    grid = np.linspace(lo, hi, int(n_grid))
    q = np.array([_quality(n, curves) for n in grid])
    if not np.any(np.isfinite(q)):
        raise FitError(f"no exponent in n_range {n_range!r} makes the frequencies' ranges of "
                       "tau_v overlap; give amplitudes whose tau ranges overlap")
    k = int(np.nanargmin(q))
    a_lo, a_hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    best = minimize_scalar(lambda n: _quality(n, curves) if np.isfinite(
        _quality(n, curves)) else np.inf, bounds=(a_lo, a_hi), method="bounded",
        options={"xatol": 1e-7})
    n_best, q_best = (float(best.x), float(best.fun)) if best.fun <= q[k] else (
        float(grid[k]), float(q[k]))
    return CollapseExponent(n=n_best, rms=q_best, n_grid=grid, rms_grid=q,
                            frequencies=tuple(float(v) for v in freqs), _curves=curves)
