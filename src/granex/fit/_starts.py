"""Starting values of :func:`granex.fit.fit_law`: grids over the nonlinear parameters with the
linear ones solved exactly (:func:`granex.fit._linear_grid.linear_grid`)."""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

from granex import laws as _laws
from granex.fit._linear_grid import linear_grid

__all__ = ["nonlinear_grid"]


# ------------------------------------------------------------------------- starting values

#: the steps of the upsilon0 grid below its upper bound, in units of its range
_GAP_STEPS = np.geomspace(1e-4, 1.0, 48)


@functools.lru_cache(maxsize=16)
def _p_grid(lo: float, hi: float) -> NDArray:
    vals = np.geomspace(max(lo, 0.1), min(hi, 10.0), 31)
    if lo <= 1.0 <= hi:
        vals = np.union1d(vals, [1.0])
    return vals


def nonlinear_grid(name: str, u: NDArray, bounds: dict[str, tuple[float, float]]) -> NDArray:
    lo, hi = bounds[name]
    if name == "upsilon0":
        umin, umax = float(u.min()), float(u.max())
        hi_e = hi
        lo_e = lo if math.isfinite(lo) else hi_e - 10.0 * (umax - umin) - abs(hi_e)
        return hi_e - (hi_e - lo_e) * _GAP_STEPS
    if name == "p":
        return _p_grid(lo, hi).copy()
    if name == "beta":
        vals = np.array([0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0])
        vals = vals[(vals >= lo) & (vals <= hi)]
        return vals if vals.size else np.array([0.5 * (lo + hi)])
    lo_e = lo if math.isfinite(lo) else -10.0
    hi_e = hi if math.isfinite(hi) else 10.0
    return np.linspace(lo_e, hi_e, 21)[1:-1]


def basis_candidates(law: _laws.Law, u: NDArray, y: NDArray, w: NDArray,
                      fixed: dict[str, float], bounds: dict[str, tuple[float, float]]
                      ) -> list[dict[str, float]]:
    """Starting points from an exact profile: (ln A, B) linear for each (upsilon0, p) node."""
    axes = []
    for k in law.nonlinear:
        axes.append([fixed[k]] if k in fixed else nonlinear_grid(k, u, bounds).tolist())
    # the nodes: one array of values per nonlinear parameter (their product, in order)
    nodes = {k: a.ravel() for k, a in zip(law.nonlinear, np.meshgrid(*axes, indexing="ij"),
                                          strict=True)}
    m = next(iter(nodes.values())).size if nodes else 1
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        # every node in one call: the nonlinear values as columns against the points
        g = np.broadcast_to(law.basis(u[None, :], **{k: a[:, None] for k, a in nodes.items()}),
                            (m, u.size))
    ln_a = math.log(fixed["A"]) if "A" in fixed else None
    b = fixed.get("B")
    chi2, la, bb, _ = linear_grid(y, w, g, ln_a=ln_a, b=b, b_min=max(bounds["B"][0], 0.0))
    finite = np.isfinite(chi2)
    if not finite.any():
        return []
    order = np.argsort(chi2)
    picks = [int(order[0])]
    # also the best node in each half of the first free nonlinear axis (another basin)
    free_nl = [k for k in law.nonlinear if k not in fixed]
    if free_nl:
        key = free_nl[0]
        vals = nodes[key]
        mid = np.median(np.unique(vals))
        for half in (vals < mid, vals >= mid):
            idx = np.flatnonzero(half & finite)
            if idx.size:
                j = int(idx[np.argmin(chi2[idx])])
                if j not in picks:
                    picks.append(j)
    out = []
    for j in picks:
        c = {**{k: float(a[j]) for k, a in nodes.items()}, "A": math.exp(la[j]),
             "B": float(bb[j])}
        out.append({**c, **fixed})
    return out


def model_candidates(law: _laws.Law, u: NDArray, y: NDArray, w: NDArray,
                      fixed: dict[str, float], bounds: dict[str, tuple[float, float]]
                      ) -> list[dict[str, float]]:
    """Starting points for the exact model: a (upsilon0, B) grid with ln A profiled out."""
    n = float(law.options.get("n", _laws.MODEL_N))
    beta0 = fixed.get("beta", 2.0)
    umin = float(u.min())
    u0s = [fixed["upsilon0"]] if "upsilon0" in fixed else nonlinear_grid(
        "upsilon0", u, bounds)[::2].tolist()
    sw = w / w.sum()
    best: tuple[float, dict[str, float]] | None = None
    for u0 in u0s:
        gmin = 1.0 / math.sqrt((umin - u0) * (umin + u0))
        if "B" in fixed:
            bs = [fixed["B"]]
        else:
            bs = (np.geomspace(0.3, 60.0, 25) * math.sqrt(2.0 * math.log(n)) / gmin).tolist()
        for b in bs:
            f0 = _laws.model_ln_tau(u, 0.0, b, u0, beta0, n)
            if not np.all(np.isfinite(f0)):
                continue
            la = math.log(fixed["A"]) if "A" in fixed else float(sw @ (y - f0))
            c2 = float(w @ (y - f0 - la) ** 2)
            if best is None or c2 < best[0]:
                best = (c2, {"A": math.exp(la), "B": b, "upsilon0": u0, "beta": beta0})
    if best is None:
        return []
    start = {**best[1], **fixed}
    out = [start]
    if "beta" not in fixed:
        lo, hi = bounds["beta"]
        for bt in (1.0, 4.0):
            if lo < bt < hi:
                out.append({**start, "beta": bt})
    return out
