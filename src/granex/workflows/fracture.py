"""Exact vs asymptotic fracture probability per cycle (part 3 of ``granex reproduce``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from granex.model import ExtremeEventModel
from granex.workflows._support import quiet

__all__ = ["fracture_side"]


def fracture_side(m: ExtremeEventModel, f_s: float, n_grid: int = 300
                  ) -> tuple[dict[str, Any], dict]:
    """Exact vs Gumbel vs exponential-tail fracture probability per cycle."""
    y0 = math.sqrt(m.a0)
    u = np.linspace(1.5 * y0, 2.0e-3, n_grid)
    a = u * u
    curves = {"upsilon": u}
    warn: list[str] = []
    for method in ("exact", "gumbel", "paper"):
        lp, w = quiet(m.log_fracture_probability, a, method=method)
        curves[f"ln_S_{method}"] = np.asarray(lp, dtype=float)
        warn += w
    samples = []
    for us in (2.0e-4, 3.0e-4, 5.0e-4, 7.0e-4, 1.0e-3, 1.5e-3):
        row = {"upsilon": us}
        for method, key in (("exact", "log10_exact"), ("gumbel", "log10_gumbel"),
                            ("paper", "log10_paper")):
            lp, _ = quiet(m.log_fracture_probability, us * us, method=method)
            row[key] = float(lp) / math.log(10)
        samples.append(row)
    return {"samples": samples, "f_s": f_s, "n": float(m.n), "parent": m.parent.name,
            "warnings": sorted(set(warn))}, curves
