"""The synthetic experiment of ``granex reproduce``: series with known truth, analysed blind.

The default material is shaken at each (f_s, a_s) of the plan; each series theta(t) is
simulated (:func:`granex.simulate.vibration`) and analysed as a measurement (spectrum, Whittle
fit of the 1/f^2 law, noise level, tau_x = 1/(C |theta(f)|^2), structure factor, diffusion
coefficient D); the laws are fitted to the recovered tau_x and compared
(:func:`granex.fit.compare_laws`), the collapse on Upsilon vs Gamma is tested
(:func:`granex.fit.collapse`), and everything is set next to the simulation's ground truth.

The analysis is exactly the blind pipeline of ``granex analyze``
(:func:`granex.analysis.summarize` with its defaults): every band and window comes from the
data; the planned tau sets only the sampling plan (duration and sample rate, as an
experimenter plans a run). The calibration C is an explicit input (``calibration=``, the
instrument's; see :mod:`granex.workflows.reproduce`); without it, each series' ``jump``
attribute gives ``C = 2 pi^2 f_ref^2 / jump^2``, and every point says which it used.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import xarray as xr
from scipy import stats

from granex import analysis, fit, simulate, units
from granex.errors import FitError
from granex.model import ExtremeEventModel
from granex.workflows._support import ln_tau_of, quiet, upsilon_for_tau
from granex.workflows.paper import LAW_NAMES
from granex.workflows.plan import Plan
from granex.workflows.records import collapse_truth_record, ranked_fit_records

__all__ = ["synthetic_grid", "series_plan", "analyse_series", "synthetic_experiment", "tau_check",
           "likelihood_ratio_distance"]


def synthetic_grid(m: ExtremeEventModel, pl: Plan) -> list[tuple[float, float]]:
    """(f_s, a_s) of the series: common Upsilon values, log-spaced in tau at law_frequency."""
    u_hi = upsilon_for_tau(m, pl.tau_range[0], pl.law_frequency)
    u_lo = upsilon_for_tau(m, pl.tau_range[1], pl.law_frequency)
    grid = []
    for f in pl.frequencies:
        k = int(pl.n_amplitudes[f])
        # equal steps in ln tau at the law frequency, mapped back to Upsilon
        taus = np.geomspace(pl.tau_range[1], pl.tau_range[0], k)
        if k == 1:
            us = [0.5 * (u_lo + u_hi)]
        else:
            us = [upsilon_for_tau(m, t, pl.law_frequency) for t in taus]
        grid += [(float(f), float(u * u)) for u in us]
    return grid


def series_plan(m: ExtremeEventModel, a_s: float, f_s: float, pl: Plan
                ) -> tuple[float, float, float]:
    """(tau_plan, duration, sample_rate) of one series."""
    tau = float(m.tau(a_s, f_s))
    cycles_per_sample = max(1, int(math.floor(tau * f_s / pl.samples_per_tau)))
    rate = f_s / cycles_per_sample
    duration = max(pl.target_fractures * tau, pl.min_samples / rate)
    return tau, duration, rate


def analyse_series(theta: xr.DataArray, calibration: float | None = None) -> dict[str, Any]:
    """The measurement side on one series: :func:`granex.analysis.summarize`, blind.

    Parameters
    ----------
    theta : xarray.DataArray
        A simulated series (its ``jump`` attr is the calibration when ``calibration`` is None).
    calibration : float, optional
        C [rad^-2 s convention of :func:`granex.analysis.relaxation_time`, at the reference
        frequency :data:`granex.analysis.REFERENCE_FREQUENCY`].

    The standard error of ln tau_x is the summary's: the spectral estimate's and the
    finite-jump term ``(1 + v) / N_eff`` with N_eff estimated from the data
    (:mod:`granex.analysis.jumps`). ``tau_D = pi^2 f_ref^2 / (C D)`` is tau_x through D and
    the same calibration (``jump^2 / (2 D)`` for a compound-Poisson walk).

    Returns the numbers (a flat dict) and, under ``"_objects"``, the summary for the figures.
    """
    kw: dict[str, Any] = {} if calibration is None else {"C": calibration}
    s = analysis.summarize(theta, C_units="rad^-2 s", warn=False, **kw)
    dif = s.diffusion
    rel = s.tau_x_stderr / s.tau_x
    rel_spec = math.sqrt(s.walk_fit.log_amplitude_var)
    f_ref = s.noise.frequency
    tau_D = math.pi**2 * f_ref**2 / (s.C * dif.D) if dif.D > 0 else math.inf
    return {
        "slope": s.fit.alpha, "slope_err": s.fit.alpha_stderr,
        "band_lo": s.band[0], "band_hi": s.band[1],
        "noise_frequency": f_ref, "noise_level": s.noise.value,
        "noise_level_err": s.noise.stderr, "C": s.C,
        "tau_noise": s.tau_x, "sigma_ln_tau_spectral": rel_spec,
        "sigma_ln_tau": rel,
        "D": dif.D, "D_err": dif.stderr, "D_offset": dif.offset,
        "tau_D": tau_D, "sigma_ln_tau_D": dif.stderr / dif.D if dif.D > 0 else math.inf,
        "n_jumps_estimated": s.jumps.n_jumps, "n_eff": s.jumps.n_eff,
        "n_analysis_warnings": len(s.warnings),
        "_objects": {"summary": s},
    }


def tau_check(points: list[dict[str, Any]]) -> dict[str, Any]:
    """tau_x from the noise against the truth: the common calibration offset, and the rest.

    Every point's tau_x = 1/(C level) shares one C, so its error moves every point by the same
    ``-ln(C / C_true)``: a common offset, not scatter. The record gives that offset with its
    error (the calibration's), the points' scatter around it in their own errors
    (``z_tau_scatter``: max and median of |z|, chi-square for N points), and the total
    ``z_tau`` (each point's error including the calibration's) with the mean of
    ``ln(tau / tau_true)``.
    """
    off = [p["ln_calibration_offset"] for p in points]
    zs = np.array([p["z_tau_scatter"] for p in points])
    zt = np.array([p["z_tau"] for p in points])
    rel = float(points[0]["sigma_ln_tau_calibration"])
    offset = float(np.mean(off))
    return {
        "n": len(points),
        "calibration_offset": offset,  # ln(C / C_true), the same for every point
        "calibration_offset_stderr": rel,
        "calibration_offset_z": offset / rel if rel > 0 else (0.0 if offset == 0 else math.inf),
        "mean_ln_ratio": float(np.mean([math.log(p["tau_noise"] / p["tau_true"])
                                        for p in points])),
        "scatter_max_abs_z": float(np.max(np.abs(zs))),
        "scatter_median_abs_z": float(np.median(np.abs(zs))),
        "scatter_chi2": float(np.sum(zs**2)),
        "total_max_abs_z": float(np.max(np.abs(zt))),
        "total_median_abs_z": float(np.median(np.abs(zt))),
    }


def likelihood_ratio_distance(law: str, upsilon: np.ndarray, ln_tau: np.ndarray,
                              sigma: np.ndarray, truth: dict[str, float], chisqr_fit: float,
                              ln_a_extra_sd: float, dof: int) -> dict[str, Any]:
    """The distance of the ground-truth parameters from the fit, in the data's own likelihood.

    ``d2 = min_c [chi2(truth, ln A + c) + c^2 / s_C^2] - chi2(fit)``: the chi-square of the
    data about the law at the true parameters, with the calibration's common offset c of ln
    tau (standard error ``s_C``) as a Gaussian nuisance, minus the fit's. Under the truth it
    follows a chi-square law with as many degrees of freedom as free parameters (Wilks), with
    no covariance matrix to invert: the Mahalanobis form is meaningless where the parameters
    are nearly degenerate (VFT-p: d2 ~ 1e4 with every parameter within 2 s.e. of its truth).
    """
    r = ln_tau - ln_tau_of(law, upsilon, truth)
    w = 1.0 / np.asarray(sigma, dtype=float) ** 2
    if not np.all(np.isfinite(r)):
        return {"d2": None, "p_joint": None, "joint_dof": dof, "joint_method": "likelihood ratio"}
    prior = 1.0 / ln_a_extra_sd**2 if ln_a_extra_sd > 0 else math.inf
    c = float(np.sum(w * r) / (np.sum(w) + prior)) if math.isfinite(prior) else 0.0
    chi2_truth = float(np.sum(w * (r - c) ** 2) + (c * c * prior if math.isfinite(prior)
                                                    else 0.0))
    d2 = max(chi2_truth - float(chisqr_fit), 0.0)
    return {"d2": d2, "p_joint": float(stats.chi2.sf(d2, dof)), "joint_dof": dof,
            "joint_method": "likelihood ratio"}


def synthetic_experiment(m: ExtremeEventModel, pl: Plan, seed: int, bar: Any,
                         calibration: float | None = None,
                         calibration_rel_err: float = 0.0) -> dict[str, Any]:
    """Simulate and analyse every series of the plan; fit the laws and the collapse.

    ``calibration``: C [rad^-2 s] for every series (the instrument's), else each series'
    jump attribute (:func:`analyse_series`). ``calibration_rel_err``: the relative standard
    error of that C, common to every series: it enters the comparisons with the truth
    (``z_tau``, ``z_tau_D``, and the laws' A, which a common factor alone moves) but not the
    fits' weights.
    """
    grid = synthetic_grid(m, pl)
    ss = np.random.SeedSequence(seed)
    seeds = ss.spawn(len(grid) + 1)
    points = []
    example = None
    warn: list[str] = []
    for i, (f_s, a_s) in enumerate(grid):
        bar.set_description(f"series {i + 1}/{len(grid)} ({f_s:g} Hz)")
        tau_plan, duration, rate = series_plan(m, a_s, f_s, pl)
        theta, w = quiet(simulate.vibration, m, a_s, f_s, duration, sample_rate=rate,
                         seed=seeds[i])
        warn += w
        res = analyse_series(theta, calibration)
        objs = res.pop("_objects")
        warn += [f"series {i + 1} ({f_s:g} Hz, a_s = {a_s:.3g} m): {w}"
                 for w in objs["summary"].warnings]
        calibration_source = objs["summary"].calibration
        tau_true = float(theta.attrs["tau_x"])
        D_true = float(theta.attrs["D"])
        pt = {
            "f_s": f_s, "a_s": a_s, "a_s_um": a_s * 1e6, "upsilon": math.sqrt(a_s),
            "gamma": float(units.gamma(a_s, f_s)), "regime": str(theta.attrs["regime"]),
            "duration": float(theta.attrs["duration"]), "sample_rate": rate,
            "n_samples": int(theta.size), "n_fractures": int(theta.attrs["n_fractures"]),
            "tau_true": tau_true, "D_true": D_true, "sigma": float(theta.attrs["sigma"]),
            **res,
        }
        # the calibration's error is common to every point: it is in each point's total
        # error (z_tau), and apart from it the offset it makes is the same for every point
        # (ln(C / C_true), C_true the series' own jump calibration, known in a simulation):
        # z_tau_scatter is the point's distance from the truth once that offset is removed,
        # in its own (statistical) error
        c_true = analysis.calibration_from_jump(float(theta.attrs["jump"]))
        pt["sigma_ln_tau_calibration"] = calibration_rel_err
        pt["sigma_ln_tau_total"] = math.hypot(pt["sigma_ln_tau"], calibration_rel_err)
        pt["ln_calibration_offset"] = math.log(pt["C"] / c_true)
        ln_ratio = math.log(pt["tau_noise"]) - math.log(tau_true)
        pt["z_tau"] = ln_ratio / pt["sigma_ln_tau_total"]
        pt["z_tau_scatter"] = (ln_ratio + pt["ln_calibration_offset"]) / pt["sigma_ln_tau"]
        pt["z_tau_D"] = ((math.log(pt["tau_D"]) - math.log(tau_true))
                         / math.hypot(pt["sigma_ln_tau_D"], calibration_rel_err)
                         if math.isfinite(pt["tau_D"]) else math.inf)
        pt["z_D"] = (pt["D"] - D_true) / pt["D_err"] if pt["D_err"] > 0 else math.inf
        points.append(pt)
        # the example spectrum: the law-frequency series closest to tau = 1 s
        if f_s == pl.law_frequency and (example is None or abs(math.log(tau_true)) < abs(
                math.log(example["tau_true"]))):
            example = {"tau_true": tau_true, "f_s": f_s, "a_s": a_s, **objs}
        bar.update(1)

    bar.set_description("fitting laws and collapse")
    sel = [p for p in points if p["f_s"] == pl.law_frequency]
    u = np.array([p["upsilon"] for p in sel])
    tau = np.array([p["tau_noise"] for p in sel])
    sig = np.array([p["sigma_ln_tau"] for p in sel])
    ln_true = np.log([p["tau_true"] for p in sel])
    comparison, w = quiet(fit.compare_laws, u, tau, laws=LAW_NAMES, sigma=sig)
    warn += w
    truth_fits = {}
    for law in LAW_NAMES:
        res, w = quiet(fit.fit_law, u, np.exp(ln_true), law, sigma=sig, profile=False)
        warn += w
        truth_fits[law] = {k: float(v) for k, v in dict(res.params).items()}
    # the calibration's error is common to every tau: it moves A alone
    law_records = ranked_fit_records(comparison, u, np.log(tau), truth_fits, key="truth",
                                     ln_a_extra_var=calibration_rel_err**2)
    for rec in law_records:
        a = rec.get("params", {}).get("A")
        if a is not None:  # A's error with the calibration's common one (tau scales as 1/C)
            a["stderr_with_calibration"] = math.hypot(a["stderr"],
                                                      a["value"] * calibration_rel_err)
        if rec["law"] in truth_fits and "chisqr" in rec:
            rec.update(likelihood_ratio_distance(rec["law"], u, np.log(tau), sig,
                                                 truth_fits[rec["law"]], rec["chisqr"],
                                                 calibration_rel_err, len(rec["free"])))

    a_all = np.array([p["a_s"] for p in points])
    f_all = np.array([p["f_s"] for p in points])
    tau_all = np.array([p["tau_noise"] for p in points])
    sig_all = np.array([p["sigma_ln_tau"] for p in points])
    coll, w = quiet(fit.collapse, a_all, f_all, tau_all, sigma=sig_all, fit_kappa=True,
                    profile=False)
    warn += w
    tau_true_all = np.array([p["tau_true"] for p in points])
    try:
        coll_true, w = quiet(fit.collapse, a_all, f_all, tau_true_all, sigma=sig_all,
                             fit_kappa=True, profile=False)
    except FitError as exc:
        # the reference fit on the exact (noise-free) tau: the errors are only weights there
        coll_true, w = quiet(fit.collapse, a_all, f_all, tau_true_all, fit_kappa=True,
                             profile=False)
        w = [*w, f"the collapse on the true tau_x did not converge with the measured errors "
                 f"as weights ({exc}); refitted with equal weights"]
    warn += w
    collapse = collapse_truth_record(coll, coll_true)
    bar.update(1)
    return {
        "points": points, "tau_check": tau_check(points), "law_frequency": pl.law_frequency,
        "law_fits": law_records,
        "verdict": str(comparison.verdict), "best": comparison.best,
        "verdict_caveats": list(comparison.caveats),
        "truth_fits": truth_fits, "collapse": collapse, "warnings": sorted(set(warn)),
        "analysis": ("blind: granex.analysis.summarize with its defaults (every band and "
                     "window from the data); calibration: "
                     + (f"given, C = {calibration * 1e-6:.4g} +- "
                        f"{calibration_rel_err * calibration * 1e-6:.2g} mrad^-2 s"
                        if calibration is not None
                        else calibration_source)),
        "_example": example, "_comparison": comparison,
        "_seed_fig1a": seeds[-1],
    }

