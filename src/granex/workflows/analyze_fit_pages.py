"""The report pages of ``granex analyze``, ``granex fit`` and ``granex model``:
:func:`analysis_html`, :func:`fit_html` and :func:`model_html` (see
:mod:`granex.workflows.report`), on the template of :mod:`granex.workflows.page`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from granex.workflows.page import (
    SYMBOL,
    Cell,
    Section,
    details_html,
    esc,
    figure_html,
    figures_html,
    fmt,
    html_table,
    page,
    param_cell,
    param_table,
    upsilon0_note,
    warnings_html,
)

__all__ = ["ANALYSIS_FIGURES", "FIT_FIGURES", "MODEL_FIGURES", "analysis_html", "fit_html",
           "model_html"]

#: the figures of each page, by file stem (the pages show those that exist)
ANALYSIS_FIGURES = ("series", "spectrum", "structure_factor")
FIT_FIGURES = ("tau_upsilon", "fits_by_frequency", "collapse_upsilon", "collapse_gamma",
               "compaction", "diffusion")


# --------------------------------------------------------------------------- analyze and fit


def _unit(text: Any) -> str:
    """A unit string of a record in the page's notation (rad^2/Hz -> rad²/Hz)."""
    return str(text or "").replace("^-2", "⁻²").replace("^2", "²")


def _d_systematic(r: Mapping[str, Any]) -> str:
    """D's one-sided systematic (a corner too slow to detect), where one is stated."""
    up, relaxation = r.get("D_systematic_up"), r.get("D_systematic_relaxation")
    if not up or relaxation is None:
        return ""
    return (f" +{fmt(up)} one-sided systematic (upward only: a bound probe's corner too slow "
            f"to detect, relaxation time ≥ {fmt(relaxation)} s, would "
            "read D low by up to this)")


def analysis_html(record: Mapping[str, Any], images: Mapping[str, bytes]) -> str:
    """The report page of ``granex analyze`` (from ``analysis.json`` and its figures)."""
    r = record
    band = r.get("band") or [None, None]
    slope_band = r.get("slope_band") or band
    lags = r.get("diffusion_lag_range") or [None, None]
    lines = r.get("line_frequencies") or []
    rows = [
        ["sample rate", r.get("sample_rate"), "Hz"],
        ["samples", r.get("n_samples"), ""],
        ["angles in the input", r.get("input_units"), ""],
        ["PSD slope α of K f^-α", Cell(f"{fmt(r.get('alpha'))} ± {fmt(r.get('alpha_stderr'))}"),
         ""],
        ["band of the slope fit (α, K)", Cell(f"{fmt(slope_band[0])} .. {fmt(slope_band[1])}"),
         "Hz"],
        ["K (level at 1 Hz)", Cell(f"{fmt(r.get('K'))} ± {fmt(r.get('K_stderr'))}"),
         "rad²/Hz"],
        ["band of the level fit K₂/f² + W", Cell(f"{fmt(band[0])} .. {fmt(band[1])}"
                                                 f" ({r.get('band_limit', '?')})"), "Hz"],
        ["1/f² amplitude K₂", Cell(f"{fmt(r.get('amplitude'))} ± "
                                   f"{fmt(r.get('amplitude_stderr'))}"), "rad²/s"],
        ["f where |θ(f)|² is read", r.get("noise_frequency"), "Hz"],
        ["noise level |θ(f)|²", Cell(f"{fmt(r.get('noise_level'))} ± "
                                      f"{fmt(r.get('noise_level_stderr'))}"),
         _unit(r.get("noise_level_units"))],
        ["calibration C", Cell(f"{fmt(r.get('C'))} ({r.get('calibration', '?')})"),
         _unit(r.get("C_units"))],
        ["τ_x = 1/(C |θ(f)|²)", Cell(f"{fmt(r.get('tau_x'))} ± {fmt(r.get('tau_x_stderr'))}"),
         "s"],
        ["diffusion coefficient D", Cell(f"{fmt(r.get('D'))} ± {fmt(r.get('D_stderr'))}"
                                         + _d_systematic(r)),
         "rad²/s"],
        ["offset of S(τ)", Cell(f"{fmt(r.get('offset'))} ± {fmt(r.get('offset_stderr'))}"),
         "rad²"],
        ["lag window of the D fit", Cell(f"{fmt(lags[0])} .. {fmt(lags[1])}"), "s"],
        ["D from the spectrum, π² K₂", Cell(f"{fmt(r.get('D_spectrum'))} ± "
                                           f"{fmt(r.get('D_spectrum_stderr'))}"), "rad²/s"],
        ["jumps in the record", Cell(
            f"not resolved (3 N_eff = {fmt(r.get('n_jumps'))} at the detection limit, not a "
            "count)" if r.get("jump_count_is_bound") else
            f"about {fmt(r.get('n_jumps'))} (N_eff = {fmt(r.get('n_eff'))}, "
            f"{r.get('jump_kurtosis_source') or '?'})"), ""],
        ["resonance", Cell("none seen" if r.get("resonance_frequency") is None else
                           f"{fmt(r.get('resonance_frequency'))} Hz, ring-down "
                           f"{fmt(r.get('ring_down'))} s"), ""],
        ["lines masked", Cell(", ".join(fmt(v) for v in lines) if lines else "none"),
         "Hz" if lines else ""],
    ]
    intro = (f"<p class=\"note\">granex analyze of <code>{esc(r.get('source', '?'))}</code>. "
             "All numbers are those of <code>analysis.json</code>.</p>")
    sections = [
        Section("results", "Noise level, τ_x and D",
                html_table(["quantity", "value", "unit"], rows, "analysis-results")
                # analysis.json holds each warning as {"code", "message"}: the message shown
                + warnings_html([w.get("message", str(w)) if isinstance(w, Mapping) else w
                                 for w in r.get("warnings", [])])),
        Section("figures", "The record, its noise spectrum and structure factor", figures_html(
            figure_html("series", "The record θ(t)", "The angle as read (gaps left blank).",
                        images),
            figure_html("spectrum", "Noise spectrum", "Welch PSD with the free power law K "
                    "f^-α over the band α was fitted on (shaded); the circle marks where "
                    "|θ(f)|² is read from the 1/f² law.", images),
            figure_html("structure_factor", "Structure factor S(τ)", "S(τ) = <(θ(t+τ) − θ(t))²> "
                    "with the fitted line offset + 2Dτ over its lag window.", images))),
    ]
    return page("granex analyze: noise level and relaxation time", intro, sections)


def _comparison_html(comp: Mapping[str, Any], table_id: str) -> str:
    fits = {f["law"]: f for f in comp.get("fits", [])}
    rows = []
    for t in comp.get("table", []):
        f = fits.get(t["law"], {})
        bounds = ", ".join(f.get("at_bounds", []))
        rows.append([t["law"], t.get("nvarys"), t.get("chisqr"), t.get("aicc"),
                     t.get("delta_aicc"), t.get("weight"), t.get("delta_bic"),
                     Cell(bounds, "errors not meaningful") if bounds else "-"])
    out = [f'<p class="verdict">Best: <b>{esc(comp.get("best", ""))}</b>; verdict against '
           f"the runner-up: <b>{esc(comp.get('verdict', ''))}</b> (ΔAICc &gt; 10 decisive, "
           "2..10 weak, &lt; 2 indistinguishable).</p>",
           html_table(["law", "free parameters", "χ²", "AICc", "ΔAICc", "Akaike weight", "ΔBIC",
                   "at a bound"], rows, f"{table_id}-ranking")]
    out.append(param_table(list(fits.values()), f"{table_id}-params"))
    return "".join(out)


def fit_html(record: Mapping[str, Any], images: Mapping[str, bytes],
             paper_upsilon0: float | None = None) -> str:
    """The report page of ``granex fit`` (from ``fit.json`` and its figures).

    A tau table gets the law comparison, the comparisons at each frequency and the collapse;
    a compaction or diffusion table (``record["kind"]``) its fitted laws.

    ``paper_upsilon0`` [m^1/2]: the paper's Υ₀ (:data:`granex.laws.PAPER_FIG1B`), named in
    the sentence that tells the Υ₀ apart.
    """
    intro = (f"<p class=\"note\">granex fit of <code>{esc(record.get('source', '?'))}</code> "
             f"({esc(fmt(record.get('n_points')))} points). All numbers are those of "
             "<code>fit.json</code>.</p>")
    sections = []
    kind = record.get("kind", "tau")
    comp = record.get("comparison")
    figure = {"tau": ("tau_upsilon", "τ_x against Υ with the fitted laws"),
              "compaction": ("compaction", "The compaction curve with the fitted laws"),
              "diffusion": ("diffusion", "D against 1/Υ with the fitted law")}.get(
                  kind, ("tau_upsilon", "The data with the fitted laws"))
    fig_html = figures_html(figure_html(figure[0], figure[1],
                                "Points with their errors and each fitted law.", images))
    body = ""
    if comp:
        body += _comparison_html(comp, "all")
    elif record.get("fits"):
        body += param_table(record["fits"], "all-params")
    if kind == "tau":
        body += upsilon0_note(paper_upsilon0, None, (comp or {}).get("fits", []))
    heading = {"tau": "Laws compared on all points", "compaction": "Compaction laws",
               "diffusion": "The diffusion law"}.get(kind, "Laws")
    sections.append(Section("laws", heading, body + fig_html))
    by_f = record.get("comparison_by_frequency", [])
    if by_f:
        verdicts = "; ".join(f"{fmt(c['f_s'])} Hz: {c.get('best')}, {c.get('verdict')}"
                             for c in by_f)
        body = figures_html(figure_html(
            "fits_by_frequency", "The law ranked first at each frequency", "τ_x at each "
            "frequency with the law of smallest AICc there, drawn in that frequency's colour "
            f"(verdict against the runner-up: {verdicts}).", images))
        body += "".join(details_html(f"f_s = {fmt(c['f_s'])} Hz: best {c.get('best')}, "
                                     f"verdict {c.get('verdict')}",
                                     _comparison_html(c, f"f{fmt(c['f_s'])}")) for c in by_f)
        sections.append(Section("by-frequency", "Laws compared at each frequency", body))
    col = record.get("collapse")
    if col:
        rows = [[SYMBOL.get(k, k), v.get("value"), param_cell(v)]
                for k, v in col.get("params", {}).items()]
        rows.append(["μ/λ", col.get("mu_over_lambda"), col.get("mu_over_lambda_stderr")])
        at = [SYMBOL.get(k, k) for k, v in col.get("params", {}).items() if v.get("at_bound")]
        bound = (f" (its {', '.join(at)} at a bound of the fit: the curve describes the "
                 "points, it does not estimate that parameter)" if at else "")
        body = ("<p>Fit of τ_x = g(a_s<sup>λ</sup> ω_s<sup>μ</sup>) f_s<sup>−κ</sup>: μ/λ = 0 "
                "if Υ = √a_s is the control parameter, 2 if Γ is; κ = 1 for one attempt per "
                "cycle.</p>"
                + html_table(["parameter", "fitted", "std. error"], rows, "collapse-params")
                + html_table(["collapse variable", "residual spread (ln τ)"],
                         [["free collapse", col.get("spread")],
                          ["Υ (μ/λ = 0)", col.get("spread_upsilon")],
                          ["Γ (μ/λ = 2)", col.get("spread_gamma")]], "collapse-quality")
                + figures_html(figure_html("collapse_upsilon", "Collapse against Υ", "τ_x of every "
                                   "frequency against Υ = √a_s, with the free collapse's law "
                                   "at each frequency" + bound + ".", images),
                           figure_html("collapse_gamma", "The same data against Γ", "τ_x of every "
                                   "frequency against Γ = a_s ω² / g, with the law of the "
                                   "collapse held at μ/λ = 2 (Γ) at each frequency.", images)))
        sections.append(Section("collapse", "Υ or Γ: the collapse test", body))
    return page("granex fit: relaxation laws and the collapse test", intro, sections)


#: the figures of the ``granex model`` page
MODEL_FIGURES = ("model_methods", "model_frequencies")

#: a material's parameters on the model page: record key -> (name, unit)
_MATERIAL = {"a0": ("elastic threshold a0", "m"), "theta_el": ("θ_el", "rad"),
             "theta_f": ("fracture threshold θ_f", "rad"), "n": ("fluctuations per cycle n", ""),
             "gamma_f": ("fluidisation Γ_f", ""), "parent": ("parent distribution", ""),
             "coupling": ("coupling", ""), "attempt": ("attempt time τ₀", "s")}


def model_html(record: Mapping[str, Any], images: Mapping[str, bytes]) -> str:
    """The report page of ``granex model`` (from ``model.json`` and its figures)."""
    r = record
    mat = r.get("material", {})
    rows = [[name, Cell(str(mat[k])) if isinstance(mat.get(k), str) else mat.get(k),
             "" if isinstance(mat.get(k), str) else unit]
            for k, (name, unit) in _MATERIAL.items() if k in mat]
    rows += [[f"parent {k.removeprefix('parent_')}", v, ""] for k, v in mat.items()
             if k.startswith("parent_")]
    by_f = r.get("vft_parameters_by_frequency", {})
    limits = r.get("gamma1_upsilon", {})
    form = [[f"{f} Hz", v.get("A"), v.get("B"), v.get("upsilon0"), limits.get(f),
             Cell(v.get("note", ""))] for f, v in by_f.items()]
    eff = r.get("effective_vft", {})
    eff_text = (f"<p>The exact curve at {fmt(eff.get('f_s'))} Hz fitted by ln τ = ln A + "
                f"B/(Υ − Υ₀)^p over its rare-event range: A = {fmt(eff.get('A'))} s, "
                f"B = {fmt(eff.get('B'))}, Υ₀ = {fmt(eff.get('upsilon0'))} m^1/2, "
                f"p = {fmt(eff.get('p'))} (rms {fmt(eff.get('rms'))} in ln τ).</p>"
                if "error" not in eff else
                f"<p class=\"note\">No effective VFT-p: {esc(eff.get('error'))}</p>")
    top = fmt(max(r.get("frequencies", [0])))
    spread = r.get("frequency_spread")
    apart = ("One curve per forcing frequency" if spread is None else
             f"One curve per forcing frequency; they differ by at most {fmt(spread)} in ln τ "
             "where all are finite" + (" (they coincide: τ_x does not depend on f_s here)"
                                       if spread < 0.01 else ""))
    sections = [
        Section("material", "The material", html_table(["parameter", "value", "unit"], rows,
                                                       "model-material")),
        Section("paper-form", "The paper's closed form at each frequency", html_table(
            ["f_s", "A [s]", "B [m^1/2]", "Υ₀ [m^1/2]", "Γ = 1 at Υ [m^1/2]", "note"], form,
            "model-paper-form", text_columns=(5,)) + eff_text
            + warnings_html(r.get("warnings", []))),
        Section("figures", "τ_x(Υ) by method and by frequency", figures_html(
            figure_html("model_methods", f"τ_x by method at {top} Hz", "The exact "
                        "1 − Fⁿ, its Gumbel limit and the paper's exponential-tail form; "
                        "shaded: the paper's Fig. 1b range of Υ and the regimes "
                        "(elastic, fluid) the axis reaches.", images),
            figure_html("model_frequencies", "The exact τ_x at each frequency",
                        f"{apart}; shaded: the paper's Fig. 1b range.",
                        images))),
    ]
    intro = ("<p class=\"note\">granex model: the extreme-event model's relaxation time. "
             "All numbers are those of <code>model.json</code>; the curves are in "
             "<code>model_curves.csv</code>.</p>")
    return page("granex model: τ_x(Υ) of the extreme-event model", intro, sections)
