"""The one set of result records: granex results -> JSON-ready dicts.

Used by the command line (``fit.json``, ``analysis.json``, ``model.json``) and by ``reproduce``
(``summary.json``). Every number is a Python float or int (NaN where a standard
error is undefined), so :func:`granex.io.write_json` writes them as they are.

- :func:`fit_record`: a :class:`granex.fit.FitResult` (parameters with standard errors and
  criteria), optionally next to reference values (``z`` = |fitted - reference| / s.e., and the
  joint Mahalanobis distance).
- :func:`comparison_record`: a :class:`granex.fit.Comparison` (ranked table, verdict, fits);
  :func:`ranked_fit_records`: its fits in ranking order with rms, p-value and references.
- :func:`collapse_record`: a collapse fit; :func:`collapse_truth_record`: the same next to the
  collapse fitted to exact data.
- :func:`analysis_record`: the scalars of :func:`granex.analysis.summarize`.
- :func:`material_record`: the parameters of an ExtremeEventModel.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy import stats

from granex.model import ExtremeEventModel
from granex.workflows._support import ln_tau_of

__all__ = ["fit_record", "joint_distance", "comparison_record", "ranked_fit_records",
           "collapse_record", "collapse_truth_record", "analysis_record", "material_record"]


def fit_record(res: Any, law: str | None = None, reference: Mapping[str, float] | None = None,
               key: str = "truth", ln_a_extra_var: float = 0.0) -> dict[str, Any]:
    """A FitResult as a JSON-ready dict: parameters with standard errors and criteria.

    Parameters
    ----------
    res : granex.fit.FitResult
        The fit.
    law : str, optional
        The name recorded (default ``res.law``).
    reference : mapping, optional
        Reference values of (some of) the parameters: each parameter then carries them under
        ``key`` and ``z`` = |fitted - reference| / stderr (None when the error is not finite),
        and the record the joint distance of :func:`joint_distance`.
    key : str
        Name of the reference values ("truth", "paper", ...).
    ln_a_extra_var : float
        A variance of ln A common to every point that the fit cannot see (a calibration's:
        tau = 1/(C level) scales with 1/C), added to A's in ``z`` and the joint distance.
    """
    params: dict[str, Any] = {}
    for name, value in dict(res.params).items():
        err = float(dict(res.stderr).get(name, math.nan))
        par: dict[str, Any] = {"value": float(value), "stderr": err,
                               "fixed": name in res.fixed, "at_bound": name in res.at_bounds}
        if reference is not None and name in reference:
            ref = float(reference[name])
            par[key] = ref
            zerr = (math.hypot(err, float(value) * math.sqrt(ln_a_extra_var)) if name == "A"
                    else err)
            par["z"] = (abs(float(value) - ref) / zerr if zerr > 0 and math.isfinite(zerr)
                        else None)
        params[name] = par
    rec: dict[str, Any] = {"law": res.law if law is None else law, "params": params,
                           "free": list(res.free), "at_bounds": list(res.at_bounds)}
    if reference is not None:
        rec.update(joint_distance(res, reference, ln_a_extra_var))
    rec.update(chisqr=float(res.chisqr), aic=float(res.aic), aicc=float(res.aicc),
               bic=float(res.bic), ndata=int(res.ndata), success=bool(res.success))
    return rec


def joint_distance(res: Any, reference: Mapping[str, float],
                   ln_a_extra_var: float = 0.0) -> dict[str, Any]:
    """Mahalanobis distance of the fitted parameters from ``reference`` with the fit covariance.

    ``A`` enters as ln A (it is fitted in logs). ``d2`` follows a chi-square law with as many
    degrees of freedom as parameters compared when the errors are right; ``p_joint`` is its
    upper tail probability. Empty when no parameter is compared or there is no covariance.
    ``ln_a_extra_var`` is added to the variance of ln A (see :func:`fit_record`).
    """
    free = list(res.free)
    names = [k for k in free if k in reference]
    if not names or res.covariance is None:
        return {}
    idx = [free.index(k) for k in names]
    cov = np.asarray(res.covariance, dtype=float)[np.ix_(idx, idx)].copy()
    delta = np.empty(len(names))
    for j, k in enumerate(names):
        fitted, ref = float(res.params[k]), float(reference[k])
        if k == "A" and fitted > 0 and ref > 0:
            delta[j] = math.log(fitted) - math.log(ref)
            cov[j, :] /= fitted
            cov[:, j] /= fitted
            cov[j, j] += ln_a_extra_var
        else:
            delta[j] = fitted - ref
    try:
        d2 = float(delta @ np.linalg.solve(cov, delta))
    except np.linalg.LinAlgError:
        return {"d2": None, "p_joint": None, "joint_dof": len(names)}
    if not (math.isfinite(d2) and d2 >= 0):
        return {"d2": None, "p_joint": None, "joint_dof": len(names)}
    return {"d2": d2, "p_joint": float(stats.chi2.sf(d2, len(names))), "joint_dof": len(names)}


def comparison_record(comparison: Any) -> dict[str, Any]:
    """A fit.Comparison as a JSON-ready dict (ranked table, verdict, each law's fit)."""
    rows = [dataclasses.asdict(r) for r in comparison.table]
    fits = [fit_record(comparison.fits[r["law"]]) for r in rows if r["law"] in comparison.fits]
    return {"table": rows, "best": comparison.best, "verdict": comparison.verdict,
            "fits": fits}


def ranked_fit_records(comparison: Any, upsilon: np.ndarray, ln_tau: np.ndarray,
                       references: Mapping[str, Mapping[str, float]], key: str,
                       ln_a_extra_var: float = 0.0) -> list[dict[str, Any]]:
    """One record per law of a fit.Comparison, in its ranking order.

    Each is :func:`fit_record` against ``references[law]`` (when given) plus the ranking
    (``delta_aicc``, ``weight``, ``delta_bic``), the rms and the largest absolute deviation
    (``max_deviation``) of ln tau about the data ``(upsilon [m^1/2], ln_tau [ln s])``, the
    degrees of freedom and the chi-square p-value (None without error bars). A failed fit is
    listed with its message and no numbers.
    """
    records = []
    for row in comparison.table:
        law = row.law
        if law not in comparison.fits:
            records.append({"law": law, "params": {}, "failed": row.message})
            continue
        res = comparison.fits[law]
        rec = fit_record(res, law, references.get(law), key, ln_a_extra_var)
        rec.update(delta_aicc=float(row.delta_aicc), weight=float(row.weight),
                   delta_bic=float(row.delta_bic))
        r = ln_tau_of(law, upsilon, res.params) - ln_tau
        finite = bool(np.all(np.isfinite(r)))
        rec["rms"] = float(np.sqrt(np.mean(r**2))) if finite else math.inf
        rec["max_deviation"] = float(np.max(np.abs(r))) if finite else math.inf
        dof = int(res.ndata) - int(res.nvarys)
        rec["dof"] = dof
        rec["p_fit"] = (float(stats.chi2.sf(res.chisqr, dof))
                        if res.sigma is not None and dof > 0 else None)
        records.append(rec)
    return records


def collapse_record(coll: Any) -> dict[str, Any]:
    """A fit.CollapseResult as a JSON-ready dict (its fit, mu/lambda and the spreads)."""
    rec = fit_record(coll)
    rec.update(f_ref=coll.f_ref, mu_over_lambda=coll.mu_over_lambda,
               mu_over_lambda_stderr=coll.mu_over_lambda_stderr, spread=coll.spread,
               spread_upsilon=coll.spread_upsilon, spread_gamma=coll.spread_gamma,
               delta_aicc_gamma_minus_upsilon=coll.delta_aicc)
    return rec


def collapse_truth_record(coll: Any, coll_true: Any) -> dict[str, Any]:
    """A collapse fit next to its ground truth: the same collapse fitted to the exact tau_x.

    (The model itself says mu = 0, and kappa = 0 for a fixed attempt time, 1 for one attempt
    per cycle; the exact-data
    fit shows how far the flexible law g moves them on these amplitudes.)
    """
    truth = {k: float(v) for k, v in dict(coll_true.params).items()}
    rec = fit_record(coll, "collapse", truth, key="truth")
    keep = ("lambda", "mu", "kappa")
    params = {k: v for k, v in rec["params"].items() if k in keep}
    ratio = {"value": coll.mu_over_lambda, "stderr": coll.mu_over_lambda_stderr,
             "truth": coll_true.mu_over_lambda}
    ratio["z"] = (abs(ratio["value"] - ratio["truth"]) / ratio["stderr"]
                  if ratio["stderr"] > 0 else None)
    params["mu/lambda"] = ratio
    return {
        "params": params,
        "law_params": {k: v for k, v in rec["params"].items() if k not in keep},
        "law": coll.law,
        "f_ref": coll.f_ref,
        "quality": {"free collapse": coll.spread, "Upsilon (mu/lambda = 0)": coll.spread_upsilon,
                    "Gamma (mu/lambda = 2)": coll.spread_gamma},
        "delta_aicc_gamma_minus_upsilon": coll.delta_aicc,
        "chisqr": rec.get("chisqr"),
    }


def analysis_record(summary: Any, input_units: str | None = None) -> dict[str, Any]:
    """The scalar results of :func:`granex.analysis.summarize` as a JSON-ready dict.

    ``input_units``: the unit the file's angles were in (the reader converts to rad); default
    the summary's own (the unit of the array it was given). ``warnings`` lists the
    AnalysisWarnings as ``{"code", "message"}``; ``calibration`` says where C came from. The
    scalars are the summary's :meth:`~granex.analysis.AnalysisSummary.scalars` (those of its
    Dataset; None for a NaN: a result that does not exist), in SI units.
    """
    jumps, res = summary.jumps, summary.resonance
    return {
        "sample_rate": summary.sample_rate, "n_samples": summary.n_samples,
        "input_units": input_units or summary.units, "n_missing": summary.n_missing,
        **{k: None if math.isnan(v) else v for k, (v, _, _) in summary.scalars().items()},
        "slope_band": list(summary.fit.band), "band": list(summary.band),
        "band_limit": summary.band_limit, "amplitude_units": "rad^2/s",
        "noise_level_units": summary.noise.units, "C_units": summary.C_units,
        "calibration": summary.calibration,
        "diffusion_lag_range": list(summary.diffusion.lag_range),
        "jump_kurtosis_source": None if jumps is None else jumps.kurtosis_source,
        # n_jumps is 3 N_eff at k_4's detection limit, not a count (the jumps_unresolved warning)
        "jump_count_is_bound": None if jumps is None else bool(jumps.count_is_bound),
        "resonance_frequency": None if res is None else res.frequency,
        "ring_down": None if res is None else res.ring_down,
        "line_frequencies": [] if summary.lines is None else list(summary.lines.frequencies),
        "warnings": [{"code": getattr(w, "code", type(w).__name__), "message": str(w)}
                     for w in summary.warnings],
    }


def material_record(m: ExtremeEventModel) -> dict[str, Any]:
    """An ExtremeEventModel's parameters as a JSON-ready dict (parent shape as ``parent_*``)."""
    rec = {"a0": m.a0, "theta_el": m.theta_el, "theta_f": m.theta_f, "n": m.n,
           "parent": m.parent.name}
    rec.update({f"parent_{k}": v for k, v in dict(m.parent.params).items()})
    rec.update(coupling=m.coupling, attempt=m.attempt, gamma_f=m.gamma_f)
    return rec
