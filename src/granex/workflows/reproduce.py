"""The paper reproduced end to end: ``granex reproduce`` as a library function.

:func:`reproduce` runs three parts on embedded defaults, offline, and writes a results folder:

1. **The paper's analytic side.** Its Fig. 1b law ``tau_x = A exp[B/(Upsilon - Upsilon0)^p]``
   (:data:`granex.laws.PAPER_FIG1B`), with the VFT, Arrhenius and sqrt-VFT forms fitted to it
   (:func:`granex.fit.compare_laws`); Upsilon0 as a displacement (a0 = Upsilon0^2, about 19 nm);
   the Gamma = 1 limit of the amplitude for each forcing frequency.
2. **A synthetic experiment with known ground truth.** The default material
   (:func:`granex.model.default_material`), shaken at 50, 113 and 200 Hz (113 Hz the paper's,
   50 and 200 Hz an assumption: PRE 64's range) at amplitudes with
   Gamma < 1 whose relaxation times span the figure's range; each series theta(t) is simulated
   (:func:`granex.simulate.vibration`) and analysed as a measurement (spectrum, Whittle fit of
   the 1/f^2 law, noise level, tau_x = 1/(C |theta(f)|^2), structure factor, diffusion
   coefficient D); the laws are fitted to the recovered tau_x and compared
   (:func:`granex.fit.compare_laws`), the collapse on Upsilon vs Gamma is tested
   (:func:`granex.fit.collapse`), and everything is set next to the simulation's ground truth.
3. **Exact vs asymptotic.** The fracture probability per cycle of the default material: exact
   ``1 - F^n``, the Gumbel limit and the paper's exponential tail.

Sampling plan (why the run is fast and the noise level accurate): each series lasts
``target_fractures * tau_x`` (so the noise level averages over that many fractures) and is
sampled about ``samples_per_tau`` times per relaxation time (stroboscopically, once every k
cycles; never faster than once per cycle). The event-driven simulator costs about one random
number per sample, so a series costs ``target_fractures * samples_per_tau`` samples whatever
tau_x. The planned tau sets only this plan: each series is analysed by the blind pipeline of
``granex analyze`` (:func:`granex.analysis.summarize` with its defaults: band, segments and lag
window from the data alone).

Calibration: the simulator's fracture jumps (rms ``jump``) make theta a compound-Poisson walk,
whose spectrum is ``P(f) = jump^2 / (2 pi^2 f^2 tau_x)``; at the reference frequency f_ref
(:data:`granex.analysis.REFERENCE_FREQUENCY`, 1 Hz) where the level is read, the calibration
constant is ``C = 2 pi^2 f_ref^2 / jump^2`` [rad^-2 s convention of
:func:`granex.analysis.relaxation_time`]. In the experiment C comes from the loss peak of the
susceptibility; :func:`granex.workflows.synthetic.synthetic_experiment` takes it as an explicit
``calibration``; without one it uses each series' jump attribute (the instrument's calibration,
not the answer: tau_x is not used), and the report says which.

The parts live in their own modules: :mod:`~granex.workflows.paper` (1),
:mod:`~granex.workflows.synthetic` (2), :mod:`~granex.workflows.fracture` (3),
:mod:`~granex.workflows.figures` (the figures and their captions) and
:mod:`~granex.workflows.report` (``report.html``), the plan in :mod:`~granex.workflows.plan`;
this module runs the parts (:func:`compute`), writes the folder (:func:`reproduce`) and prints
the summary (:func:`summary_text`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from granex import __version__, fit, io, model, plots, simulate
from granex.workflows import report as rep
from granex.workflows._support import (
    close_all,
    progress_bar,
    quiet,
    rare_event_range,
    upsilon_for_tau,
)
from granex.workflows.calibration import instrument_calibration
from granex.workflows.compaction import compaction_record, compaction_section
from granex.workflows.facts import (
    DEGENERACY_GRIDS,
    DEGENERACY_GRIDS_QUICK,
    FACTS_FIGURES,
    degeneracy_profiles,
    degeneracy_sentence,
    facts_captions,
    facts_figures,
    frequency_facts,
)
from granex.workflows.figures import FIGURES as SERIES_FIGURES
from granex.workflows.figures import figure_captions, figures
from granex.workflows.fracture import fracture_side
from granex.workflows.page import REPORT_NAME, SUMMARY_NAME
from granex.workflows.paper import paper_side
from granex.workflows.plan import Plan, plan
from granex.workflows.records import material_record
from granex.workflows.reproduce_page import tau_check_text
from granex.workflows.synthetic import synthetic_experiment

__all__ = ["Plan", "plan", "ReproduceResult", "compute", "reproduce", "summary_text",
           "FILES", "DATA_FILES", "FIGURES"]

#: The files :func:`reproduce` writes: these data files and each of
#: :data:`FIGURES` as both .png and .svg.
DATA_FILES: tuple[str, ...] = ("synthetic_points.csv", "synthetic.nc", "paper_curve.csv",
                               "fracture_probability.csv", "fracture_probability.nc",
                               "fig1a_series.nc", "summary.json", "report.html")
#: Every figure stem :func:`reproduce` draws.
FIGURES: tuple[str, ...] = (*SERIES_FIGURES, *FACTS_FIGURES)
FILES: tuple[str, ...] = (*DATA_FILES, *(f"{s}.{ext}" for s in FIGURES for ext in ("png", "svg")))


@dataclass(frozen=True)
class ReproduceResult:
    """What :func:`reproduce` produced.

    Attributes
    ----------
    out : Path
        The results folder.
    summary : dict
        The content of ``summary.json``.
    files : tuple of str
        The files written, relative to ``out``.
    replaced : tuple of str
        The files of a previous granex output in ``out`` that were replaced.
    """

    out: Path
    summary: dict[str, Any]
    files: tuple[str, ...]
    replaced: tuple[str, ...] = ()


# --------------------------------------------------------------------------- the pipeline


def compute(pl: Plan, seed: int, progress: bool = False) -> dict[str, Any]:
    """Run the pipeline without writing anything.

    Returns a dict with ``summary`` (JSON-ready), ``tables`` (name -> columns), ``datasets``
    (name -> xarray.Dataset) and ``figures`` (stem -> matplotlib figure).
    """
    t0 = time.perf_counter()
    quick = pl != Plan()
    m = model.default_material()
    n_series = sum(int(pl.n_amplitudes[f]) for f in pl.frequencies)
    bar = progress_bar(n_series + 4, progress)
    try:
        bar.set_description("paper's Fig. 1b")
        paper, paper_curve = paper_side(pl.paper_points, pl.frequencies)
        facts, facts_curve = frequency_facts(pl.frequencies, pl.paper_points)
        # how little the paper's curve pins down the default's constants (--quick: coarser)
        deg = degeneracy_profiles(DEGENERACY_GRIDS_QUICK if quick else DEGENERACY_GRIDS)
        facts["degeneracy"] = {**deg, "grid": "quick" if quick else "full",
                               "sentence": degeneracy_sentence(deg)}
        bar.update(1)
        bar.set_description("calibration (loss-peak scan)")
        # C as the paper measured it: a simulated susceptibility scan of the same material
        calibration = instrument_calibration(m, pl.law_frequency,
                                             np.random.SeedSequence([seed, 1]),
                                             quick=quick)
        # (a scan whose peak lies outside it is not used: the series' jump calibration is)
        used = calibration["used"]
        synth = synthetic_experiment(
            m, pl, seed, bar,
            calibration=calibration["C"] * 1e6 if used else None,  # -> rad^-2 s
            calibration_rel_err=calibration["C_stderr"] / calibration["C"] if used else 0.0)
        bar.set_description("beyond Gamma_f")
        pts = synth["points"]
        section, warn = quiet(compaction_section, [p["upsilon"] for p in pts],
                              [p["D"] for p in pts], [p["D_err"] / p["D"] for p in pts],
                              model=m, f_s=pl.law_frequency,
                              n_taps=pl.compaction_taps, seed=seed)
        compaction = compaction_record(section, warn)
        # the D's errors checked against the truth: tells a failing law from bad error bars
        z_d = np.array([p["z_D"] for p in pts], dtype=float)
        compaction["diffusion_test"]["rms_z_D_truth"] = float(np.sqrt(np.mean(z_d**2)))
        # the paper's asymptotics are those of its Gaussian reading
        fracture, fracture_curve = fracture_side(model.paper_material(), pl.law_frequency)
        bar.update(1)

        bar.set_description("figures")
        u_fig = upsilon_for_tau(m, 3.0, pl.law_frequency)
        fig1a, _ = quiet(simulate.vibration, m, u_fig**2, pl.law_frequency, 60.0,
                         seed=synth["_seed_fig1a"])
        eff, _ = quiet(fit.effective_vft, m, rare_event_range(m, pl.law_frequency),
                       pl.law_frequency, "exact")
        A, B, y0 = m.vft_parameters(pl.law_frequency)
        truth = {
            "description": (
                "Ground truth of the synthetic experiment: the model's closed-form "
                f"(paper-form) parameters at {pl.law_frequency:g} Hz, and, for orientation "
                "only, the VFT-p law fitted to the model's exact curve over its whole "
                "rare-event range (granex.fit.effective_vft). The laws' comparisons below use "
                "another reference: each law fitted to the model's exact tau_x at the measured "
                "amplitudes, with the same weights."),
            "paper_form_A": float(A), "paper_form_B": float(B),
            "paper_form_upsilon0": float(y0),
            "effective_A": eff.A, "effective_B": eff.B, "effective_upsilon0": eff.upsilon0,
            "effective_p": eff.p, "effective_rms": eff.rms,
        }
        summary: dict[str, Any] = {
            "meta": {"granex_version": __version__, "seed": seed, "quick": quick,
                     "plan": {"frequencies": list(pl.frequencies),
                              "law_frequency": pl.law_frequency,
                              "n_amplitudes": {f"{k:g}": v for k, v in pl.n_amplitudes.items()},
                              "tau_range": list(pl.tau_range),
                              "target_fractures": pl.target_fractures,
                              "samples_per_tau": pl.samples_per_tau}},
            "paper": paper,
            "facts": facts,
            "calibration": calibration,
            "material": material_record(m),
            "synthetic": {k: v for k, v in synth.items() if not k.startswith("_")},
            "fracture": fracture,
            "compaction": compaction,
        }
        summary["synthetic"]["truth"] = truth
        # every part's warnings in one list: the page's, summary.json's and the CLI's
        summary["warnings"] = sorted({w for part in (paper, synth, calibration, compaction,
                                                     facts["degeneracy"])
                                      for w in (part or {}).get("warnings", [])})
        summary["alerts"] = alerts(summary)
        curves = {"paper": paper_curve, "fracture": fracture_curve}
        plots.use_file_backend()
        figs = figures(summary, curves, synth, m, fig1a)
        figs.update(facts_figures(facts_curve, pl.frequencies))
        captions = {**figure_captions(summary["figure_checks"]), **facts_captions(facts)}
        summary["figures"] = [{"stem": s, "title": captions[s][0], "caption": captions[s][1]}
                              for s in FIGURES]
        bar.update(1)
    except BaseException:
        bar.close()
        close_all()
        raise
    bar.close()

    pts = synth["points"]
    point_cols = [k for k in pts[0] if not isinstance(pts[0][k], (dict, list))]
    tables = {
        "synthetic_points.csv": {k: [p[k] for p in pts] for k in point_cols},
        "paper_curve.csv": paper_curve,
        "fracture_probability.csv": fracture_curve,
    }
    ds_points = xr.Dataset(
        {k: ("series", np.asarray([p[k] for p in pts])) for k in point_cols
         if k not in ("f_s", "a_s")},
        coords={"f_s": ("series", np.array([p["f_s"] for p in pts]), {"units": "Hz"}),
                "a_s": ("series", np.array([p["a_s"] for p in pts]), {"units": "m"})},
        attrs={"title": "granex synthetic experiment", "granex_version": __version__,
               "seed": seed})
    for name, unit in (("tau_true", "s"), ("tau_noise", "s"), ("tau_D", "s"), ("D", "rad^2/s"),
                       ("D_true", "rad^2/s"), ("duration", "s"), ("sample_rate", "Hz"),
                       ("upsilon", "m^1/2"), ("noise_level", "rad^2/Hz")):
        ds_points[name].attrs["units"] = unit
    ds_fr = xr.Dataset(
        {k: ("upsilon", v) for k, v in fracture_curve.items() if k != "upsilon"},
        coords={"upsilon": ("upsilon", fracture_curve["upsilon"], {"units": "m^1/2"})},
        attrs={"long_name": "ln of the fracture probability per cycle by method"})
    ds_fig1a = fig1a.copy()
    ds_fig1a.attrs = {k: v for k, v in fig1a.attrs.items() if k != "fracture_time"}
    ds_fig1a = ds_fig1a.to_dataset(name="theta")
    ds_fig1a["fracture_time"] = ("fracture", np.asarray(fig1a.attrs["fracture_time"]),
                                 {"units": "s"})
    datasets = {"synthetic.nc": ds_points, "fracture_probability.nc": ds_fr,
                "fig1a_series.nc": ds_fig1a}
    summary["meta"]["elapsed_s"] = time.perf_counter() - t0
    return {"summary": summary, "tables": tables, "datasets": datasets, "figures": figs}


#: The warnings that qualify a headline result (a verdict, a law, the calibration): at the
#: top of the report, not only in the list of all warnings (the terminal prints them all).
ALERT_CATEGORIES: tuple[str, ...] = ("DegenerateFitWarning", "PoorFitWarning",
                                     "CalibrationRegimeWarning", "UnstableVerdictWarning")


def alerts(summary: Mapping[str, Any]) -> list[str]:
    """The warnings of :data:`ALERT_CATEGORIES` among the calibration's, the synthetic
    experiment's and the compaction section's (each "Category: message")."""
    seen = [*summary.get("calibration", {}).get("warnings", []),
            *summary.get("synthetic", {}).get("warnings", []),
            *summary.get("compaction", {}).get("warnings", [])]
    return sorted({w for w in seen if w.split(":", 1)[0] in ALERT_CATEGORIES})


def reproduce(out: str | Path = "granex-results", *, quick: bool = False, seed: int = 20030101,
              progress: bool = False, force: bool = False) -> ReproduceResult:
    """Run the whole pipeline and write the results folder ``out``.

    Everything is built in a temporary sibling folder and moved into place at the end
    (:func:`granex.io.output_directory`), so a failed run leaves nothing partial.

    Parameters
    ----------
    out : path-like
        Results folder (created; in a folder granex wrote before, its files of the same names
        are replaced; any other non-empty folder only with ``force``, and a file granex did
        not write is never replaced: :func:`granex.io.check_output_directory`).
    quick : bool
        The quick plan (fewer, shorter series; for tests and a first look).
    seed : int
        Root seed; the same seed gives the same numbers.
    progress : bool
        Show a tqdm progress bar on stderr.
    force : bool
        Allow an existing non-empty folder that granex did not create (the folder rules are
        :func:`granex.io.check_output_directory`'s).

    Returns
    -------
    ReproduceResult
    """
    io.check_output_directory(out, force=force, names=FILES)
    pl = plan(quick)
    result = compute(pl, seed, progress)
    summary = result["summary"]
    summary["files"] = list(FILES)
    out = Path(out)
    written = []
    bar = progress_bar(len(result["figures"]) + 2, progress)
    try:
        with io.output_directory(out, force=force, command="reproduce") as tmp:
            bar.set_description("writing data")
            for name, cols in result["tables"].items():
                io.write_csv(tmp / name, cols)
                written.append(name)
            for name, ds in result["datasets"].items():
                io.write_netcdf(tmp / name, ds)
                written.append(name)
            bar.update(1)
            for stem, fig in result["figures"].items():
                bar.set_description(f"figure {stem}")
                paths = plots.save_figure(fig, tmp / stem)
                written += [p.name for p in paths]
                bar.update(1)
            bar.set_description("report")
            io.write_json(tmp / SUMMARY_NAME, summary)
            written.append(SUMMARY_NAME)
            rep.write_report(tmp)
            written.append(REPORT_NAME)
            bar.update(1)
            missing = set(FILES) - set(written)
            if missing:  # a programming error: the listed files are the folder's contract
                # (raised inside the staged folder, so that nothing partial is moved into place)
                raise RuntimeError(f"reproduce did not write {sorted(missing)}")
    finally:
        bar.close()
        close_all()
    return ReproduceResult(out=out, summary=io.to_jsonable(summary), files=tuple(written),
                           replaced=tuple(tmp.replaced))


def summary_text(summary: Mapping[str, Any]) -> str:
    """A few lines for the terminal."""
    paper = summary["paper"]
    synth = summary["synthetic"]
    lines = [
        f"paper: Upsilon0 = {paper['parameters']['upsilon0']:.3g} m^1/2 = a0 of "
        f"{paper['upsilon0_displacement_nm']:.3g} nm; Gamma = 1 at " + ", ".join(
            f"{g['f_s']:g} Hz{'' if g.get('stated', True) else ' (assumed)'}: a_s = "
            f"{g['a_s_um']:.3g} um" for g in paper["gamma1"]),
        "paper curve (no noise): the competitors fitted to it stay within an rms of " + ", ".join(
            f"{f['law']} {f['rms']:.2g}" for f in paper["law_fits"] if f["law"] != "vft_p")
        + " in ln tau",
        "paper's open question, 10 % errors on tau down to tau = "
        f"{paper['discrimination']['tau_max']:g} s: " + "; ".join(
            f"{r['law']} " + ("never decisive, needs errors of "
                              f"{r['noise_for_decisive_full_range']:.2g} in ln tau"
                              if r["decisive_below_upsilon"] is None else
                              f"decisive from Upsilon <= {r['decisive_below_upsilon']:.3g}")
            for r in paper["discrimination"]["laws"]),
    ]
    facts = summary.get("facts", {})
    for name, rec in facts.get("materials", {}).items():
        lines.append(f"{name} against the paper's curve, rms ln tau at " + ", ".join(
            f"{r['f_s']:g} Hz{'' if r.get('stated', True) else ' (assumed)'} "
            f"{r['rms_ln_tau']:.2g}" for r in rec["per_frequency"]))
    lines += facts.get("criterion_sentences", [])
    if facts.get("degeneracy"):
        lines.append(facts["degeneracy"]["sentence"])
    cal = summary.get("calibration")
    if cal:
        lines.append(f"calibration from a simulated loss-peak scan: C = {cal['C']:.4g} +- "
                     f"{cal['C_stderr']:.2g} mrad^-2 s at {cal['reference_frequency']:g} Hz "
                     f"(oscillator model {cal['C_predicted']:.4g}, paper {cal['C_paper']:.4g})")
    pts = synth["points"]
    lines.append(f"synthetic: {len(pts)} series, tau_x from the noise level: "
                 + tau_check_text(synth["tau_check"]))
    lines.append(f"laws on recovered tau_x: verdict '{synth['verdict']}' (best {synth['best']})"
                 + "".join(f"; {c}" for c in synth.get("verdict_caveats", [])))
    col = synth.get("collapse", {}).get("params", {})
    if col:
        lines.append("collapse: " + ", ".join(
            f"{k} = {v['value']:.3g} (fixed)" if v.get("fixed") else
            f"{k} = {v['value']:.3g} +- {v['stderr']:.2g}" for k, v in col.items()))
    comp = summary.get("compaction")
    if comp:
        lines += comp.get("lines", [])
    return "\n".join(lines)
