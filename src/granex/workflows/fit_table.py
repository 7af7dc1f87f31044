"""What ``granex fit`` runs: a table -> law comparison(s) (and collapse), to a folder.

Three kinds of table, told apart by their columns (:func:`granex.io.table_kind`): relaxation
times tau(Upsilon) (law comparison, per-frequency comparisons, collapse), a compaction curve
rho(t) (the compaction laws compared, :func:`granex.fit.compare_compaction`), and diffusion
coefficients D(Upsilon) (the inset's law, :func:`granex.fit.fit_diffusion`).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from granex import fit, io, laws, plots
from granex.errors import GranexWarning, InputFileError, PoorFitWarning
from granex.workflows import report as rep
from granex.workflows._support import default_output_dir, replaced_note
from granex.workflows.records import collapse_record, comparison_record, fit_record

__all__ = ["DEFAULT_LAWS", "MIN_POINTS_PER_FREQUENCY", "POOR_FIT_P", "FitTableResult",
           "check_law_names", "fit_table"]

#: the fewest points at one frequency for a law comparison of its own (vft_p has 4 parameters)
MIN_POINTS_PER_FREQUENCY = 5

#: below this chi-square p-value the best law does not fit the data within their error bars
#: (:class:`granex.errors.PoorFitWarning`)
POOR_FIT_P = 1e-3

#: The laws fitted when none are named, per kind of table (:data:`granex.laws.DEFAULT_LAWS`).
_OBSERVABLE = {"tau": "tau", "compaction": "rho", "diffusion": "D"}
DEFAULT_LAWS: dict[str, tuple[str, ...]] = {kind: laws.DEFAULT_LAWS[observable]
                                            for kind, observable in _OBSERVABLE.items()}


@dataclass(frozen=True)
class FitTableResult:
    """What :func:`fit_table` wrote.

    Attributes
    ----------
    comparison : granex.fit.Comparison or None
        All points together (None for a diffusion table with one law).
    by_frequency : dict of float -> granex.fit.Comparison
        Each frequency with at least :data:`MIN_POINTS_PER_FREQUENCY` points, on its own
        (empty with fewer than two frequencies).
    record : dict
        The content of ``fit.json``.
    out : Path
        The output folder.
    kind : {"tau", "compaction", "diffusion"}
        The kind of table.
    fits : dict of str -> granex.fit.FitResult
        Every law fitted, by name.
    """

    comparison: Any
    by_frequency: dict[float, Any]
    record: dict[str, Any]
    out: Path
    replaced: tuple[str, ...] = ()
    kind: str = "tau"
    fits: dict[str, Any] = field(default_factory=dict)

    def text(self) -> str:
        """The lines ``granex fit`` prints."""
        rec = self.record
        lines = [_columns_line(rec)] if self.kind == "tau" else [f"{self.kind} table:"]
        if self.by_frequency:
            lines.append("all frequencies together:")
        if self.comparison is not None:
            lines.append(self.comparison.report())
        else:
            lines.extend(f.report() for f in self.fits.values())
        if "comparison" in rec:
            lines += _law_lines(rec["comparison"])
        for per in rec.get("comparison_by_frequency", []):
            lines.append(f"f_s = {per['f_s']:g} Hz ({per['n_points']} points): best "
                         f"{per['best']}{'' if per['best_fits'] else ' (no law fits)'}, "
                         f"verdict {per['verdict']!r}")
            lines += _law_lines(per)
        c = rec.get("collapse")
        if c is not None:
            lines.append(f"collapse: mu/lambda = {c['mu_over_lambda']:.3g} +- "
                         f"{c['mu_over_lambda_stderr']:.2g} (0: Upsilon, 2: Gamma); rms ln tau "
                         f"Upsilon {c['spread_upsilon']:.3g} vs Gamma {c['spread_gamma']:.3g}")
            if "kappa" in c["free"]:
                k = c["params"]["kappa"]
                lines.append(f"collapse: kappa = {k['value']:.3g} +- {k['stderr']:.2g} "
                             "(tau ~ f_s^-kappa; 1: one attempt per cycle)")
        lines.append(f"wrote {self.out}/fit.json, figures and {self.out}/report.html")
        note = replaced_note(self.out, self.replaced)
        if note:
            lines.append(note)
        return "\n".join(lines)


def _columns_line(rec: dict[str, Any]) -> str:
    used = ", ".join(f"{role} <- {head!r} [{rec['units'][role]}]"
                     for role, head in rec["columns"].items())
    text = f"read {rec['n_points']} points: {used}"
    if rec["ignored_columns"]:
        text += f"; ignored: {', '.join(rec['ignored_columns'])}"
    return text


def _law_lines(comp: dict[str, Any]) -> list[str]:
    """One line per fitted law: parameters, chi-square per degree of freedom, bounds hit."""
    lines = []
    for f in comp["fits"]:
        params = ", ".join(f"{k} = {v['value']:.4g} (fixed)" if v.get("fixed") else
                           f"{k} = {v['value']:.4g} +- {v['stderr']:.2g}"
                           + (" (at a bound)" if k in f["at_bounds"] else "")
                           for k, v in f["params"].items())
        dof = f["ndata"] - len(f["free"])
        extra = f"; chi2/dof = {f['chisqr'] / dof:.3g}" if dof > 0 else ""
        lines.append(f"  {f['law']}: {params}{extra}")
    return lines


def _checks(comp: Any, rec: dict[str, Any], label: str, has_sigma: bool,
            note: str = "") -> list[str]:
    """Whether the best law fits (chi-square with error bars), and parameters at bounds;
    ``rec`` (the comparison's record) gets ``best_fits`` and ``p_best``."""
    msgs = []
    best = comp.fits.get(comp.best)
    rec["best_fits"] = True
    rec["p_best"] = None
    if best is None:
        return msgs
    dof = int(best.ndata) - int(best.nvarys)
    if has_sigma and dof > 0:
        p = float(stats.chi2.sf(best.chisqr, dof))
        rec["p_best"] = p
        if p < POOR_FIT_P:
            rec["best_fits"] = False
            msgs.append(f"{label}: no law fits within the error bars: the best, {comp.best}, has "
                        f"chi2/dof = {best.chisqr / dof:.3g} (p = {p:.2g}); 'best' is only the "
                        f"least bad: check the error column, or try other laws{note}")
    for name, res in comp.fits.items():
        if res.at_bounds:
            msgs.append(f"{label}: {name}'s {', '.join(res.at_bounds)} "
                        f"{'is' if len(res.at_bounds) == 1 else 'are'} at a bound of the fit: "
                        "the value is a limit, not an estimate (its error is not meaningful)")
    return msgs


def check_law_names(law_names: Sequence[str], kind: str | None = None) -> tuple[str, ...]:
    """The law names as a tuple; ValueError naming an unknown one and the known ones.

    With ``kind`` ("tau", "compaction", "diffusion"), also a ValueError for a law of another
    observable, naming the laws that fit that kind of table.
    """
    names = tuple(law_names)
    for name in names:
        if name not in laws.LAWS:
            raise ValueError(f"unknown law {name!r}; known: {', '.join(laws.LAWS)}")
    if kind is not None:
        fitting = laws.laws_for(_OBSERVABLE[kind])
        wrong = [n for n in names if n not in fitting]
        if wrong:
            raise ValueError(f"law(s) {', '.join(map(repr, wrong))} do not fit a {kind} table; "
                             f"its laws: {', '.join(fitting)}")
    return names


def fit_table(file: str | os.PathLike, law_names: Sequence[str] | None = None, *,
              fit_kappa: bool = True, out: str | os.PathLike | None = None,
              tau_column: str | None = None, error_column: str | None = None,
              force: bool = False) -> FitTableResult:
    """Fit and compare laws on a table: tau (with the collapse test), compaction or diffusion.

    Parameters
    ----------
    file : path-like
        A tau table (:func:`granex.io.read_tau_table`): a_s [m] or upsilon [m^1/2], tau [s],
        optional f_s [Hz] and errors, units in the header converted, other columns ignored;
        or a compaction table (:func:`granex.io.read_compaction_table`: t or tap, rho,
        optional sigma), written to ``fit.json`` and a ``compaction`` figure; or a diffusion
        table
        (:func:`granex.io.read_diffusion_table`: a_s or upsilon, D, optional D_err or
        sigma_ln_D), written to ``fit.json`` and a ``diffusion`` figure.
    law_names : sequence of str, optional
        Laws of :data:`granex.laws.LAWS` to compare (default :data:`DEFAULT_LAWS` of the
        table's kind).
    fit_kappa : bool
        Collapse: also fit the attempt-time exponent kappa (tau ~ f_s^-kappa), else hold it
        at 0.
    out : path-like, optional
        Output folder (default: the file's name + ``-fit``, next to it where that is writable
        and not inside the installed package, else in the working directory). Gets
        ``fit.json``, ``report.html``, ``tau_upsilon`` and, with frequencies,
        ``collapse_upsilon``/``collapse_gamma`` figures.
    tau_column, error_column : str, optional
        Passed to :func:`granex.io.read_tau_table` (a tau table).
    force : bool
        Allow an existing non-empty folder that granex did not create (the folder rules are
        :func:`granex.io.check_output_directory`'s).

    Returns
    -------
    FitTableResult
        For a tau table, ``record["warnings"]`` (also printed, and emitted as
        :class:`~granex.errors.PoorFitWarning`): a best law whose chi-square p-value is below
        :data:`POOR_FIT_P` (with error bars), parameters at a bound of their fit.

    Raises
    ------
    ValueError
        An unknown law name, or one of another kind of table (:func:`check_law_names`).
    InputFileError
        The table cannot be read, or (tau) all its rows share one amplitude.
    """
    kind = io.table_kind(file, tau_column=tau_column)
    names = check_law_names(DEFAULT_LAWS[kind] if law_names is None else law_names, kind)
    out_dir = Path(out) if out else default_output_dir(file, "-fit")
    io.check_output_directory(out_dir, force=force)
    if kind == "compaction":
        return _fit_compaction_table(file, names, out_dir, force)
    if kind == "diffusion":
        return _fit_diffusion_table(file, names, out_dir, force)
    table = io.read_tau_table(file, tau_column=tau_column, error_column=error_column)
    if np.unique(table.a_s).size < 2:
        raise InputFileError(f"{str(file)!r}: every row has the same amplitude "
                             f"(a_s = {table.a_s[0]:.6g} m)",
                             "tau(Upsilon) needs points at several amplitudes")
    has_sigma = table.sigma is not None
    with warnings.catch_warnings(record=True) as caught:  # the fit's own, for the JSON too
        warnings.simplefilter("always")
        comparison = fit.compare_laws(table.upsilon, table.tau, laws=names, sigma=table.sigma)
    for w in caught:
        warnings.warn(w.message, stacklevel=2)
    data_warnings = [{"code": w.category.__name__, "message": str(w.message)} for w in caught
                     if issubclass(w.category, GranexWarning)]
    record: dict[str, Any] = {"source": str(file), "n_points": len(table),
                              "columns": dict(table.columns), "units": dict(table.units),
                              "ignored_columns": list(table.ignored),
                              "comparison": comparison_record(comparison)}
    several = table.f_s is not None and len(set(table.f_s.tolist())) >= 2
    msgs = _checks(comparison, record["comparison"], "all points", has_sigma,
                   " (several frequencies lie on different curves: see each one's comparison)"
                   if several else "")
    by_frequency = {}
    if several:
        per_records = []
        for freq in sorted(set(table.f_s.tolist())):
            sel = table.f_s == freq
            if sel.sum() >= MIN_POINTS_PER_FREQUENCY and np.unique(table.a_s[sel]).size >= 2:
                comp = fit.compare_laws(
                    table.upsilon[sel], table.tau[sel], laws=names,
                    sigma=None if table.sigma is None else table.sigma[sel])
                by_frequency[freq] = comp
                per = {"f_s": freq, "n_points": int(sel.sum()), **comparison_record(comp)}
                msgs += _checks(comp, per, f"f_s = {freq:g} Hz", has_sigma)
                per_records.append(per)
        record["comparison_by_frequency"] = per_records
        coll = fit.collapse(table.a_s, table.f_s, table.tau, sigma=table.sigma,
                            fit_kappa=fit_kappa)
        record["collapse"] = collapse_record(coll)
    record["warnings"] = data_warnings + [{"code": "PoorFitWarning", "message": m}
                                          for m in msgs]
    for msg in msgs:
        warnings.warn(PoorFitWarning(msg), stacklevel=2)
    plots.use_file_backend()
    with io.output_directory(out_dir, force=force, command="fit") as tmp:
        io.write_json(tmp / "fit.json", record)
        plots.save_figure(plots.plot_comparison(comparison, groups=table.f_s)[0],
                          tmp / "tau_upsilon")
        if by_frequency:  # each frequency's best law, in its colour
            curves = [c for f, comp in by_frequency.items() for c in plots.fit_curves(
                comp.fits[comp.best], f"{f:g} Hz: {comp.best}", group=f)]
            fig, _ = plots.plot_tau_upsilon(table.upsilon, table.tau, sigma=table.sigma,
                                            groups=table.f_s, curves=curves)
            plots.save_figure(fig, tmp / "fits_by_frequency")
        if several:
            plots.save_figure(plots.plot_fit(coll)[0], tmp / "collapse_upsilon")
            fig, _ = plots.plot_collapse(table.a_s, table.f_s, table.tau, variable="gamma",
                                         sigma=table.sigma, curves=plots.fit_curves(
                                             coll.fit_gamma, "Γ collapse (μ/λ = 2) fit",
                                             variable="gamma"))
            plots.save_figure(fig, tmp / "collapse_gamma")
        rep.write_page(tmp, rep.fit_html(record, rep.read_images(tmp, rep.FIT_FIGURES),
                                         laws.PAPER_FIG1B["upsilon0"]))
    return FitTableResult(comparison=comparison, by_frequency=by_frequency, record=record,
                          out=out_dir, kind="tau", fits=dict(comparison.fits),
                          replaced=tuple(tmp.replaced))


def _fit_compaction_table(file: str | os.PathLike, names: tuple[str, ...], out_dir: Path,
                          force: bool = False) -> FitTableResult:
    """Compaction laws fitted (one) or compared (several) on rho(t)."""
    table = io.read_compaction_table(file)
    # a packing fraction lies in (0, 1); anything else is taken as a density in other units
    frac = bool(np.all((table.rho > 0) & (table.rho < 1)))
    record: dict[str, Any] = {"source": str(file), "kind": "compaction", "n_points": len(table),
                              "variable": table.variable, "packing_fraction": frac}
    comparison = None
    if len(names) >= 2:
        comparison = fit.compare_compaction(table.t, table.rho, laws=names, sigma=table.sigma,
                                            packing_fraction=frac)
        record["comparison"] = comparison_record(comparison)
    # each law once more with its profile-likelihood intervals (the comparison has none)
    fits = {name: fit.fit_compaction(table.t, table.rho, name, sigma=table.sigma,
                                     packing_fraction=frac)
            for name in (comparison.fits if comparison is not None else names)}
    record["fits"] = [_compaction_fit_record(f) for f in fits.values()]
    curves = [c for name, f in fits.items() for c in plots.fit_curves(f, name)]
    plots.use_file_backend()
    with io.output_directory(out_dir, force=force, command="fit") as tmp:
        io.write_json(tmp / "fit.json", record)
        fig, _ = plots.plot_compaction(table.t, table.rho, sigma=table.sigma, curves=curves,
                                       xlabel="tap number" if table.variable == "tap"
                                       else "t")
        plots.save_figure(fig, tmp / "compaction")
        rep.write_page(tmp, rep.fit_html(record, rep.read_images(tmp, ("compaction",))))
    return FitTableResult(comparison=comparison, by_frequency={}, record=record, out=out_dir,
                          kind="compaction", fits=fits, replaced=tuple(tmp.replaced))


def _compaction_fit_record(res: Any) -> dict[str, Any]:
    rec = fit_record(res)
    rec["intervals"] = {k: [float(lo), float(hi)] for k, (lo, hi) in res.intervals.items()}
    rec["derived"] = {k: {"value": float(v), "stderr": float(res.derived_stderr[k])}
                      for k, v in res.derived.items()}
    return rec


def _fit_diffusion_table(file: str | os.PathLike, names: tuple[str, ...], out_dir: Path,
                         force: bool = False) -> FitTableResult:
    """The inset's law D = D0 exp(-B / Upsilon) fitted on D(Upsilon)."""
    table = io.read_diffusion_table(file)
    fits = {name: fit.fit_diffusion(table.upsilon, table.D, name, sigma=table.sigma)
            for name in names}
    record: dict[str, Any] = {"source": str(file), "kind": "diffusion", "n_points": len(table),
                              "fits": [fit_record(f) for f in fits.values()]}
    curves = [c for name, f in fits.items() for c in plots.fit_curves(f, name)]
    plots.use_file_backend()
    with io.output_directory(out_dir, force=force, command="fit") as tmp:
        io.write_json(tmp / "fit.json", record)
        fig, _ = plots.plot_diffusion(table.upsilon, table.D, sigma=table.sigma, curves=curves)
        plots.save_figure(fig, tmp / "diffusion")
        rep.write_page(tmp, rep.fit_html(record, rep.read_images(tmp, ("diffusion",))))
    return FitTableResult(comparison=None, by_frequency={}, record=record, out=out_dir,
                          kind="diffusion", fits=fits, replaced=tuple(tmp.replaced))
