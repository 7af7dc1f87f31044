"""The paper's analytic side of ``granex reproduce``, and its open question answered.

:func:`paper_side`: the paper's Fig. 1b law ``tau_x = A exp[B/(Upsilon - Upsilon0)^p]``
(:data:`granex.laws.PAPER_FIG1B`) with the VFT, Arrhenius and sqrt-VFT forms fitted to it
(:func:`granex.fit.compare_laws`); Upsilon0 as a displacement (a0 = Upsilon0^2, about 19 nm); the
Gamma = 1 limit of the amplitude for each forcing frequency. :func:`paper_discrimination`: how
far down the range must go, with 10 % errors on tau, before the forms can be told apart
(:func:`granex.fit.discrimination`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from granex import fit, laws, units
from granex.workflows._support import ln_tau_of, quiet
from granex.workflows.facts import CRITERION_STATED
from granex.workflows.records import ranked_fit_records

__all__ = ["LAW_NAMES", "DISCRIMINATION_NOISE", "DISCRIMINATION_TAU_MAX", "paper_side",
           "paper_discrimination"]

#: Law names compared throughout (:data:`granex.laws.DEFAULT_LAWS` of tau).
LAW_NAMES: tuple[str, ...] = laws.DEFAULT_LAWS["tau"]


def paper_side(n_points: int, frequencies: Sequence[float]) -> tuple[dict[str, Any], dict]:
    """The paper's Fig. 1b law, the competing forms fitted to it, Upsilon0 and Gamma = 1.

    The Gamma = 1 rows say whether the paper states their frequency (``stated``: 113 Hz only).
    """
    p = dict(laws.PAPER_FIG1B)
    lo, hi = laws.PAPER_FIG1B_UPSILON_RANGE
    u = np.linspace(lo, hi, n_points)
    ln_tau = np.asarray(laws.vft_p(u, **p), dtype=float)
    comparison, warn = quiet(fit.compare_laws, u, np.exp(ln_tau), laws=LAW_NAMES)
    references = {"vft_p": p}
    records = ranked_fit_records(comparison, u, ln_tau, references, key="paper")
    gamma1 = []
    for f in frequencies:
        a = float(units.amplitude(1.0, f))
        gamma1.append({"f_s": float(f), "stated": float(f) in CRITERION_STATED,
                       "a_s": a, "a_s_um": a * 1e6,
                       "upsilon": float(units.upsilon(a))})
    summary = {
        "parameters": p,
        "upsilon0_displacement_m": float(units.amplitude_from_upsilon(p["upsilon0"])),
        "upsilon0_displacement_nm": float(units.amplitude_from_upsilon(p["upsilon0"])) * 1e9,
        "gamma1": gamma1,
        "upsilon_range": [lo, hi],
        "n_points": n_points,
        "law_fits": records,
        "verdict": str(comparison.verdict),
        "best": comparison.best,
        "warnings": warn,
    }
    summary["discrimination"] = paper_discrimination(n_points)
    curve = {"upsilon": u, "ln_tau_paper": ln_tau}
    for rec in records:
        curve[f"ln_tau_{rec['law']}"] = ln_tau_of(
            rec["law"], u, {k: v["value"] for k, v in rec["params"].items()})
    return summary, curve


#: error of ln tau assumed for the discrimination question (10 % error bars on tau)
DISCRIMINATION_NOISE = 0.1
#: the longest relaxation time one can measure [s] (a few hours), the lowest end of the range
DISCRIMINATION_TAU_MAX = 1e4


def paper_discrimination(n_points: int) -> dict[str, Any]:
    """The paper's open question, answered: how far down must the range go to tell the forms apart?

    Data: the paper's VFT-p curve with 10 % errors on tau, points as dense as on the paper's
    range, the range's lower end moving down from the paper's to where tau reaches
    ``DISCRIMINATION_TAU_MAX``. For each competing form, the expected delta-AIC over the
    paper's range and the lower end (and its tau) where it reaches 10 (decisive), from
    :func:`granex.fit.discrimination`.
    """
    p = dict(laws.PAPER_FIG1B)
    lo, hi = laws.PAPER_FIG1B_UPSILON_RANGE
    # lowest Upsilon with tau <= tau_max: B/(U - U0)^p = ln(tau_max/A)
    u_min = p["upsilon0"] + (p["B"] / math.log(DISCRIMINATION_TAU_MAX / p["A"])) ** (1 / p["p"])
    spacing = (hi - lo) / (n_points - 1)
    grid = np.arange(hi, u_min - 0.5 * spacing, -spacing)[::-1]
    grid = grid[grid >= u_min]
    n_paper = int((grid >= lo - 1e-12 * hi).sum())
    rows = []
    for other in ("vft", "sqrt_vft", "arrhenius"):
        d, _ = quiet(fit.discrimination, "vft_p", p, other, grid, DISCRIMINATION_NOISE,
                     vary="lower")
        at_paper = d.delta_aic[d.n_points == n_paper]
        end = d.end_decisive
        # delta-AIC = lambda + k_B - k_A with lambda (noise-free chi-square) ~ 1/noise^2: the
        # error bar at which the whole measurable range becomes decisive
        dk = len(laws.get_law(other).param_names) - len(laws.get_law("vft_p").param_names)
        lam_full = float(d.delta_aic[-1]) - dk
        noise_needed = (DISCRIMINATION_NOISE * math.sqrt(lam_full / (fit.DECISIVE - dk))
                        if lam_full > 0 else 0.0)
        rows.append({
            "law": other,
            "delta_aic_paper_range": float(at_paper[0]) if at_paper.size else None,
            "delta_aic_full_range": float(d.delta_aic[-1]),
            "decisive_below_upsilon": None if end is None else float(end),
            "tau_at_decisive_end": None if end is None else float(
                np.exp(laws.vft_p(end, **p))),
            "noise_for_decisive_full_range": noise_needed,
        })
    return {"true_law": "vft_p", "noise_ln_tau": DISCRIMINATION_NOISE,
            "tau_max": DISCRIMINATION_TAU_MAX, "upsilon_min": float(grid[0]),
            "point_spacing": float(spacing), "laws": rows}
