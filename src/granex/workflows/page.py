"""The page template of every ``report.html``: formatting, tables, figures, sections.

:func:`page` lays out a title, a table of contents and numbered :class:`Section` s; the
helpers format numbers (:func:`fmt`, 4 significant digits, so a page and its JSON cannot
disagree), tables in scrolling containers, folded ``<details>`` and inlined figures, with
the paper's names and units (:data:`LAW_PARAMETERS`). The pages themselves are in
:mod:`granex.workflows.report`.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from granex import laws

__all__ = ["fmt", "fmt_duration", "Cell", "Section", "page", "REPORT_NAME", "SUMMARY_NAME",
           "LAB_DURATION_S", "LAW_PARAMETERS"]

REPORT_NAME = "report.html"
SUMMARY_NAME = "summary.json"
#: a series longer than this [s] (one day) is flagged as unrealistic for a laboratory run
LAB_DURATION_S = 86400.0

_CSS = """
*, *::before, *::after { box-sizing: border-box; }
body { font-family: -apple-system, 'Segoe UI', Helvetica, Arial, sans-serif; max-width: 74em;
       margin: 1.5em auto; padding: 0 1em; color: #222; line-height: 1.45;
       overflow-wrap: break-word; }
h1 { font-size: 1.55em; } h2 { font-size: 1.25em; margin-top: 2em; border-bottom: 1px solid #ccc; }
h3 { font-size: 1.05em; margin-top: 1.4em; }
nav.toc { background: #f7f7f7; border: 1px solid #ddd; padding: 0.5em 1.2em; margin: 1em 0; }
nav.toc h2 { margin: 0.3em 0; border: none; font-size: 1.05em; }
nav.toc ol { margin: 0.3em 0; padding-left: 1.4em; }
.scroll { max-width: 100%; overflow-x: auto; margin: 0.8em 0; }
table { border-collapse: collapse; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; vertical-align: top; }
th { background: #f3f3f3; } td.name, th.name { text-align: left; }
td.text { text-align: left; min-width: 14em; }
p, figcaption, ul { max-width: 52em; }
.figures { display: grid; grid-template-columns: repeat(auto-fill, minmax(min(100%, 31em), 1fr));
           gap: 0 1.5em; align-items: start; }
figure { margin: 1.2em 0; min-width: 0; }
figure img { max-width: 100%; max-height: 20em; width: auto; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.92em; color: #444; max-width: 50em; }
details { margin: 0.8em 0; } summary { cursor: pointer; color: #0b57a0; }
.verdict { background: #eef6ee; border-left: 4px solid #1a7f37; padding: 0.4em 0.8em; }
.flag { color: #b3261e; font-weight: 600; white-space: nowrap; }
.warn { color: #b3261e; font-weight: 600; }
th.text { text-align: left; }
.note { color: #555; font-size: 0.92em; }
code { background: #f5f5f5; padding: 0 0.2em; overflow-wrap: anywhere; }
@media (max-width: 50em) { body { margin: 0.8em auto; } table { font-size: 0.85em; } }
"""


# --------------------------------------------------------------------------- formatting


def fmt(value: Any, digits: int = 4) -> str:
    """A number as printed in the report: ``digits`` significant digits, or the text as is."""
    if isinstance(value, bool) or value is None:
        return "" if value is None else ("yes" if value else "no")
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return f"{value:.{digits}g}"
    return str(value)


def fmt_duration(seconds: float) -> str:
    """A duration [s] in the largest sensible unit: "45 s", "12 min", "3.2 h", "174 d"."""
    if not isinstance(seconds, (int, float)) or not math.isfinite(seconds):
        return fmt(seconds)
    for unit, size in (("d", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


@dataclass(frozen=True)
class Cell:
    """A table cell: its text and an optional flag drawn after it (e.g. "at a bound")."""

    text: str
    flag: str = ""


def esc(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _cell_html(cell: Any) -> str:
    if isinstance(cell, Cell):
        flag = f' <span class="flag">{esc(cell.flag)}</span>' if cell.flag else ""
        return esc(cell.text) + flag
    return esc(fmt(cell))


def html_table(headers: Sequence[str], rows: Iterable[Sequence[Any]], table_id: str,
           name_columns: int = 1, text_columns: Sequence[int] = ()) -> str:
    """A table in a horizontally scrolling container (it never widens the page)."""
    out = [f'<div class="scroll"><table id="{esc(table_id)}">', "<thead><tr>"]
    for j, h in enumerate(headers):
        cls = (' class="name"' if j < name_columns else
               ' class="text"' if j in text_columns else "")
        out.append(f"<th{cls}>{esc(h)}</th>")
    out.append("</tr></thead><tbody>")
    for row in rows:
        out.append("<tr>")
        for j, cell in enumerate(row):
            cls = (' class="name"' if j < name_columns else
                   ' class="text"' if j in text_columns else "")
            out.append(f"<td{cls}>{_cell_html(cell)}</td>")
        out.append("</tr>")
    out.append("</tbody></table></div>")
    return "".join(out)


def details_html(label: str, inner: str, open_: bool = False) -> str:
    return (f"<details{' open' if open_ else ''}><summary>{esc(label)}</summary>{inner}"
            "</details>")


def figures_html(*figures: str) -> str:
    """Figures side by side where the window is wide enough (one column when narrow)."""
    inner = "".join(f for f in figures if f)
    return f'<div class="figures">{inner}</div>' if inner else ""


def get(mapping: Mapping[str, Any] | None, *keys: str, default: Any = None) -> Any:
    cur: Any = mapping
    for key in keys:
        if not isinstance(cur, Mapping) or key not in cur:
            return default
        cur = cur[key]
    return cur


def figure_html(stem: str, title: str, caption: str, images: Mapping[str, bytes]) -> str:
    data = images.get(stem)
    if data is None:
        return (f'<p class="note">Figure <code>{esc(stem)}</code> is missing from the results '
                "folder.</p>")
    b64 = base64.b64encode(data).decode("ascii")
    return (f'<figure id="fig-{esc(stem)}"><img alt="{esc(title)}" '
            f'src="data:image/png;base64,{b64}"><figcaption><b>{esc(title)}.</b> '
            f"{esc(caption)} <span class=\"note\">(files: {esc(stem)}.png, "
            f"{esc(stem)}.svg)</span></figcaption></figure>")


# --------------------------------------------------------------------------- the template


@dataclass(frozen=True)
class Section:
    """One numbered section of a page: its anchor, heading and HTML body."""

    anchor: str
    heading: str
    body: str


def page(title: str, intro: str, sections: Sequence[Section]) -> str:
    """The report template: title, intro (HTML), table of contents, numbered sections.

    Every table of contents entry links to its section's ``id``.
    """
    toc = "".join(f'<li><a href="#{esc(s.anchor)}">{esc(s.heading)}</a></li>'
                  for s in sections)
    parts = ["<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">",
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>{esc(title)}</title>", f"<style>{_CSS}</style></head><body>",
             f"<h1>{esc(title)}</h1>", intro,
             f'<nav class="toc" id="contents"><h2>Contents</h2><ol>{toc}</ol></nav>']
    for i, s in enumerate(sections, 1):
        parts.append(f'<section id="{esc(s.anchor)}"><h2>{i}. {esc(s.heading)}</h2>'
                     f"{s.body}</section>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


# --------------------------------------------------------------------------- names and units

#: unit of each parameter of the tau laws compared (:attr:`granex.laws.Law.units`: tau in s,
#: Upsilon in m^1/2; B is in (m^1/2)^p so that B/(Υ - Υ0)^p is a number)
LAW_PARAMETERS: Mapping[str, Mapping[str, str]] = {
    name: laws.LAWS[name].units for name in laws.DEFAULT_LAWS["tau"]}
SYMBOL = {"upsilon0": "Υ₀", "lambda": "λ", "mu": "μ", "kappa": "κ", "mu/lambda": "μ/λ",
           "beta": "β", "nu": "ν"}


def greek(text: str) -> str:
    """A record's ASCII label in the page's notation (Upsilon -> Υ, mu/lambda -> μ/λ, ...)."""
    for a, b in (("Upsilon", "Υ"), ("Gamma", "Γ"), ("mu/lambda", "μ/λ"), ("theta", "θ"),
                 ("tau", "τ")):
        text = text.replace(a, b)
    return text


def _param_label(law: str, name: str) -> str:
    unit = get(LAW_PARAMETERS, law, name, default="")
    sym = SYMBOL.get(name, name)
    return f"{sym} [{unit}]" if unit else sym


MATERIAL = {  # key -> (label, unit)
    "a0": ("a0, elastic threshold (Υ₀ = √a0)", "m"),
    "theta_el": ("θ_el, elementary rotation", "rad"),
    "theta_f": ("θ_f, fracture threshold", "rad"),
    "n": ("n, fluctuations per cycle", ""),
    "parent": ("parent distribution", ""),
    "parent_beta": ("β, stretched-exponential shape", ""),
    "parent_nu": ("ν, Student-t degrees of freedom", ""),
    "coupling": ("coupling of n to a_s", ""),
    "attempt": ("attempt time", ""),
    "gamma_f": ("Γ_f, fluid limit", ""),
}

TRUTH = {  # key -> (label, unit)
    "paper_form_A": ("A of the model's closed (paper) form", "s"),
    "paper_form_B": ("B of the closed form", "m^1/2"),
    "paper_form_upsilon0": ("Υ₀ of the closed form (= √a0)", "m^1/2"),
    "effective_A": ("A of the VFT-p law fitted to the exact curve over the whole rare-event "
                    "range (orientation only, not the comparisons' reference)", "s"),
    "effective_B": ("B of that VFT-p fit", "(m^1/2)^p"),
    "effective_upsilon0": ("Υ₀ of that VFT-p fit", "m^1/2"),
    "effective_p": ("p of that VFT-p fit", ""),
    "effective_rms": ("rms misfit of that VFT-p fit", "ln s"),
}


def named_rows(record: Mapping[str, Any], names: Mapping[str, tuple[str, str]]) -> list[list]:
    rows = []
    for key, value in record.items():
        if key == "description" or isinstance(value, (dict, list)):
            continue
        label, unit = names.get(key, (key, ""))
        if key == "attempt":  # a fixed attempt time [s], or "cycle"
            unit = "s" if isinstance(value, (int, float)) else ""
            value = "one per shaking cycle" if value == "cycle" else value
        rows.append([label, value, unit])
    return rows


def param_cell(par: Mapping[str, Any]) -> Cell:
    """The standard error of a parameter: "fixed" for a held one, flagged at a bound."""
    if par.get("fixed"):
        return Cell("fixed")
    return Cell(fmt(par.get("stderr")), "at a bound" if par.get("at_bound") else "")


def upsilon0_note(paper_y0: Any, model_y0: Any, fits: Sequence[Mapping[str, Any]] = ()) -> str:
    """The sentence that tells the different Υ₀ apart, where they appear."""
    laws = [f"{f['law']}: {fmt(get(f, 'params', 'upsilon0', 'value'))}" for f in fits
            if get(f, "params", "upsilon0") is not None]
    text = ("<p class=\"note\"><b>Which Υ₀?</b> Three different quantities carry the name. "
            + (f"The paper's Υ₀ = {esc(fmt(paper_y0))} m^1/2 is a fit parameter of its VFT-p "
               "law to the measured τ_x. " if paper_y0 is not None else "")
            + "The model's Υ₀ = √a0"
            + (f" = {esc(fmt(model_y0))} m^1/2" if model_y0 is not None else "")
            + " is a property of the material: the amplitude below which no fluctuation can "
            "reach the fracture threshold (the elastic limit). Each fitted law has its own Υ₀, "
            "a fit parameter that absorbs the curvature of ln τ over the fitted range and need "
            "not equal either")
    if laws:
        text += " (here " + esc("; ".join(laws)) + " m^1/2)"
    return text + ".</p>"


def ranking_table(fits: Sequence[Mapping[str, Any]], table_id: str, *,
                   joint: bool = False) -> str:
    headers = ["law", "rms ln τ", "χ²", "p (χ²)", "AICc", "ΔAICc", "Akaike weight", "ΔBIC",
               "at a bound"]
    if joint:
        headers += ["joint distance d² to truth", "p (d²)"]
    rows = []
    for f in fits:
        bounds = ", ".join(f.get("at_bounds", []))
        row = [f["law"], f.get("rms"), f.get("chisqr"), f.get("p_fit"), f.get("aicc"),
               f.get("delta_aicc"), f.get("weight"), f.get("delta_bic"),
               Cell(bounds, "errors not meaningful") if bounds else "-"]
        if joint:
            row += [f.get("d2"), f.get("p_joint")]
        rows.append(row)
    return html_table(headers, rows, table_id)


def param_table(fits: Sequence[Mapping[str, Any]], table_id: str, *,
                 reference: str | None = None, reference_label: str = "") -> str:
    """One row per (law, parameter): value, s.e. ("fixed"; flagged at a bound), reference, z."""
    headers = ["law", "parameter", "fitted", "std. error"]
    if reference:
        headers += [reference_label, "|fitted − ref| / s.e."]
    rows = []
    for fit in fits:
        for name, par in fit.get("params", {}).items():
            row = [fit["law"], _param_label(fit["law"], name), par.get("value"),
                   param_cell(par)]
            if reference:
                row += [par.get(reference), par.get("z")]
            rows.append(row)
    return html_table(headers, rows, table_id, name_columns=2)


def params_text(law: str, params: Mapping[str, Mapping[str, Any]]) -> str:
    out = []
    for name, par in params.items():
        unit = get(LAW_PARAMETERS, law, name, default="")
        out.append(f"{SYMBOL.get(name, name)} = {fmt(par.get('value'))}"
                   + (f" {unit}" if unit else ""))
    return ", ".join(out)


def warnings_html(warnings: Sequence[str]) -> str:
    if not warnings:
        return ""
    return ("<p class=\"warn\">Warnings:</p><ul>" + "".join(
        f"<li>{esc(w)}</li>" for w in warnings) + "</ul>")


