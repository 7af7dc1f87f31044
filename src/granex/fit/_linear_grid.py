"""Exact weighted least squares of the linear parameters (ln A, B, extra columns) of a law for
every node of a grid over its nonlinear parameters: :func:`linear_grid` (starting values, and
the variable projection of :func:`granex.fit.fit_law`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from granex.fit._least_squares import LOG_RANGE

__all__ = ["linear_grid"]


# ------------------------------------------------------------------- linear profiling grid


def linear_grid(y: NDArray, w: NDArray, g: NDArray, *, ln_a: float | None, b: float | None,
                extra: NDArray | None = None, b_min: float = 0.0
                ) -> tuple[NDArray, NDArray, NDArray, NDArray | None]:
    """Exact weighted least squares of ``y ~ ln A + B g_j + extra @ c`` for every row ``g_j``.

    Parameters
    ----------
    y, w : ndarray, shape (N,)
        Data (ln tau) and weights 1/sigma^2.
    g : ndarray, shape (M, N)
        One basis per candidate of the nonlinear parameters (non-finite rows are skipped).
    ln_a, b : float or None
        Held values (None: fitted). ``B`` is constrained to ``>= b_min``.
    extra : ndarray, shape (N, E), optional
        Further linear columns (always fitted).

    Returns
    -------
    chi2 : ndarray, shape (M,)
        Minimum chi-square per candidate (``inf`` where the basis is not finite).
    ln_a, b : ndarray, shape (M,)
    coef : ndarray, shape (M, E) or None
    """
    if extra is None:
        return _linear_grid_2(y, w, g, ln_a=ln_a, b=b, b_min=b_min)
    m, n = g.shape
    sw = np.sqrt(w)
    ex = np.asarray(extra, dtype=np.float64)
    ok = np.all(np.isfinite(g), axis=1)
    chi2 = np.full(m, np.inf)
    out_a = np.full(m, np.nan if ln_a is None else ln_a)
    out_b = np.full(m, np.nan if b is None else b)
    out_c = np.full((m, ex.shape[1]), np.nan)
    if not ok.any():
        return chi2, out_a, out_b, out_c
    gg = g[ok]

    idx = np.flatnonzero(ok)
    rows = np.arange(gg.shape[0])
    with np.errstate(invalid="ignore", over="ignore"):
        c2, coef, _ = _solve_stack(y, sw, ex, gg, ln_a, b, rows)
    col = 0
    a_fit = b_fit = None
    if ln_a is None:
        a_fit = coef[:, col]
        col += 1
    if b is None:
        b_fit = coef[:, col]
        col += 1
    c_fit = coef[:, col:] if ex.shape[1] else np.zeros((rows.size, 0))
    if b is None:
        neg = ~(b_fit >= b_min)
        if neg.any():
            c2n, coefn, _ = _solve_stack(y, sw, ex, gg, ln_a, b_min, rows[neg])
            c2 = c2.copy()
            c2[neg] = c2n
            b_fit = b_fit.copy()
            b_fit[neg] = b_min
            if ln_a is None:
                a_fit = a_fit.copy()
                a_fit[neg] = coefn[:, 0]
            if ex.shape[1]:
                c_fit = c_fit.copy()
                c_fit[neg] = coefn[:, (1 if ln_a is None else 0):]
    chi2[idx] = c2
    if a_fit is not None:
        out_a[idx] = a_fit
    if b_fit is not None:
        out_b[idx] = b_fit
    if ex.shape[1]:
        out_c[idx] = c_fit
    bad = ~np.isfinite(out_a) | ~np.isfinite(out_b) | ~(np.abs(out_a) < LOG_RANGE)
    chi2[bad] = np.inf
    return chi2, out_a, out_b, out_c


def _solve_stack(y: NDArray, sw: NDArray, ex: NDArray, gg: NDArray, ln_a: float | None,
                 b_fixed: float | None, rows: NDArray) -> tuple:
    """Weighted least squares of the rows ``rows`` of ``gg`` with B held at ``b_fixed``
    (None: fitted): (chi2, coefficients (ln A?, B?, extra), b_fixed)."""
    gr = gg[rows]
    yy = np.broadcast_to(y, gr.shape).copy()
    if ln_a is not None:
        yy -= ln_a
    if b_fixed is not None:
        yy -= b_fixed * gr
    cols = []
    if ln_a is None:
        cols.append(np.ones_like(gr))
    if b_fixed is None:
        cols.append(gr)
    for j in range(ex.shape[1]):
        cols.append(np.broadcast_to(ex[:, j], gr.shape))
    yw = yy * sw
    if not cols:
        return (yw**2).sum(axis=1), [], None
    d = np.stack(cols, axis=2) * sw[None, :, None]  # (M, N, C)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        norm = np.sqrt((d**2).sum(axis=1))  # (M, C)
        norm = np.where(norm > 0, norm, 1.0)
        dn = d / norm[:, None, :]
        coef = np.einsum("mcn,mn->mc", np.linalg.pinv(dn), yw) / norm
        fitted = np.einsum("mnc,mc->mn", d, coef)
        c2 = ((yw - fitted) ** 2).sum(axis=1)
    return np.where(np.isfinite(c2), c2, np.inf), coef, b_fixed


def _linear_grid_2(y: NDArray, w: NDArray, g: NDArray, *, ln_a: float | None, b: float | None,
                   b_min: float) -> tuple[NDArray, NDArray, NDArray, None]:
    """:func:`linear_grid` without extra columns, in closed form (weighted, centred)."""
    m = g.shape[0]
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        ok = np.all(np.isfinite(g), axis=1)
        gg = np.where(ok[:, None], g, 0.0)
        sw = w.sum()
        if ln_a is None and b is None:
            gm = (gg @ w) / sw
            ym = float(w @ y) / sw
            dg = gg - gm[:, None]
            sgg = (dg**2) @ w
            sgy = dg @ (w * (y - ym))
            bb = np.where(sgg > 0, sgy / np.where(sgg > 0, sgg, 1.0), 0.0)
            bb = np.maximum(bb, b_min)
            la = ym - bb * gm
        elif ln_a is None:
            bb = np.full(m, float(b))
            la = ((y[None, :] - bb[:, None] * gg) @ w) / sw
        elif b is None:
            yy = y - ln_a
            sgg = (gg**2) @ w
            bb = np.where(sgg > 0, (gg @ (w * yy)) / np.where(sgg > 0, sgg, 1.0), 0.0)
            bb = np.maximum(bb, b_min)
            la = np.full(m, float(ln_a))
        else:
            bb = np.full(m, float(b))
            la = np.full(m, float(ln_a))
        r = y[None, :] - la[:, None] - bb[:, None] * gg
        chi2 = (r**2) @ w
    good = ok & np.isfinite(chi2) & np.isfinite(bb) & (np.abs(la) < LOG_RANGE)
    return np.where(good, chi2, np.inf), la, bb, None
