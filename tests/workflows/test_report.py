"""report.html as a physicist reads it: built from small hand-made records (fast, no run).

Each check names a complaint of issue 14 §2: no fit statistics on the noise-free paper curve,
"fixed" for a held parameter, a parameter at a bound flagged, the Υ₀ explained, names with units,
long series flagged, a table of contents whose links resolve, every table in a scrolling
container, bulky tables folded, and the same template for analyze and fit.
"""

from __future__ import annotations

import html
import html.parser
import re

import pytest

from granex.workflows import page as template
from granex.workflows import report as rep


class _Page(html.parser.HTMLParser):
    """ids, TOC links, tables (cell texts), tables outside a .scroll div, <details> contents."""

    def __init__(self):
        super().__init__()
        self.ids: set[str] = set()
        self.toc: list[str] = []
        self.tables: dict[str, list[list[str]]] = {}
        self.unwrapped: list[str] = []
        self.folded: list[str] = []
        self._stack: list[tuple[str, dict]] = []
        self.html_table = None
        self._row = None
        self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        in_nav = any(t == "nav" for t, _ in self._stack)
        if tag == "a" and in_nav:
            self.toc.append(a["href"])
        if tag == "table":
            self.html_table = a.get("id")
            self.tables[self.html_table] = []
            parent = self._stack[-1] if self._stack else ("", {})
            if not (parent[0] == "div" and parent[1].get("class") == "scroll"):
                self.unwrapped.append(self.html_table)
            if any(t == "details" for t, _ in self._stack):
                self.folded.append(self.html_table)
        elif tag == "tr" and self.html_table is not None:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = ""
        if tag not in ("img", "meta", "br"):
            self._stack.append((tag, a))

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append(" ".join(self._cell.split()))
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.tables[self.html_table].append(self._row)
            self._row = None
        elif tag == "table":
            self.html_table = None
        while self._stack:
            t, _ = self._stack.pop()
            if t == tag:
                break

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data


def _parse(text: str) -> _Page:
    p = _Page()
    p.feed(text)
    return p


def _par(value, stderr, *, fixed=False, at_bound=False, **extra):
    return {"value": value, "stderr": stderr, "fixed": fixed, "at_bound": at_bound, **extra}


SUMMARY = {
    "meta": {"granex_version": "0", "seed": 1, "quick": True, "elapsed_s": 1.0},
    "paper": {
        "parameters": {"A": 6.5e-4, "B": 0.0072, "p": 0.95, "upsilon0": 1.37e-4},
        "upsilon0_displacement_nm": 18.77, "upsilon_range": [5e-4, 2e-3], "n_points": 25,
        "gamma1": [{"f_s": 113.0, "a_s_um": 19.46, "upsilon": 4.411e-3}],
        "law_fits": [
            {"law": "vft_p", "rms": 2.6e-15, "max_deviation": 6e-15, "aicc": -2608.0,
             "params": {"A": _par(6.5e-4, 1.4e-17), "B": _par(0.0072, 3e-16),
                        "upsilon0": _par(1.37e-4, 2e-17), "p": _par(0.95, 6e-15)}},
            {"law": "vft", "rms": 0.0042, "max_deviation": 0.0084, "aicc": -263.6,
             "params": {"A": _par(7.6e-4, 3.7e-6), "B": _par(0.005, 8e-6),
                        "upsilon0": _par(1.19e-4, 5e-7)}},
        ],
        "verdict": "decisive", "best": "vft_p",
        "discrimination": {
            "noise_ln_tau": 0.1, "tau_max": 1e4, "upsilon_min": 4.4e-4,
            "point_spacing": 6.25e-5,
            "laws": [{"law": "vft", "delta_aic_paper_range": -0.96,
                      "delta_aic_full_range": -0.9, "decisive_below_upsilon": None,
                      "tau_at_decisive_end": None, "noise_for_decisive_full_range": 0.0096},
                     {"law": "arrhenius", "delta_aic_paper_range": 66.5,
                      "delta_aic_full_range": 162.7, "decisive_below_upsilon": 6.25e-4,
                      "tau_at_decisive_end": 15.46, "noise_for_decisive_full_range": 0.37}]},
    },
    "material": {"a0": 1.8769e-8, "theta_el": 5e-5, "theta_f": 7.6e-4, "n": 3.0,
                 "parent": "gaussian", "coupling": "fixed", "attempt": "cycle", "gamma_f": 1.0},
    "synthetic": {
        "truth": {"description": "truth", "paper_form_A": 0.00365, "effective_p": 1.455},
        "points": [
            {"f_s": 113.0, "a_s_um": 0.35, "upsilon": 5.9e-4, "gamma": 0.0013,
             "duration": 1.5e7, "n_fractures": 1340, "slope": 2.1, "tau_true": 75.3,
             "tau_noise": 65.4, "sigma_ln_tau": 0.083, "z_tau": -1.7, "tau_D": 70.0,
             "z_tau_D": -0.5},
            {"f_s": 113.0, "a_s_um": 1.87, "upsilon": 1.37e-3, "gamma": 0.0067,
             "duration": 2185.0, "n_fractures": 11523, "slope": 1.95, "tau_true": 0.19,
             "tau_noise": 0.19, "sigma_ln_tau": 0.05, "z_tau": 0.5, "tau_D": 0.2,
             "z_tau_D": 0.3}],
        "law_frequency": 113.0, "verdict": "weak", "best": "vft",
        "law_fits": [
            {"law": "vft_p", "rms": 0.06, "chisqr": 3.8, "p_fit": 0.28, "aicc": 31.8,
             "delta_aicc": 13.9, "weight": 6e-4, "delta_bic": 1.8, "at_bounds": ["p"],
             "d2": 1.5e5, "p_joint": 0.0,
             "params": {"A": _par(0.007, 0.008, truth=0.01, z=0.4),
                        "p": _par(0.0, 0.3, at_bound=True, truth=1.7, z=3.1)}}],
        "collapse": {"params": {"lambda": _par(0.5, 0.0, fixed=True, truth=0.5, z=None),
                                "mu": _par(-0.012, 0.007, truth=3e-5, z=1.7)},
                     "quality": {"Upsilon (mu/lambda = 0)": 0.08,
                                 "Gamma (mu/lambda = 2)": 0.58}},
        "warnings": [],
    },
    "figures": [{"stem": "fig1b_paper", "title": "Fig. 1b", "caption": "c"}],
    "files": ["summary.json", "report.html"],
}


@pytest.fixture(scope="module")
def page():
    text = rep.build_html(SUMMARY, {"fig1b_paper": b"\x89PNG fake"})
    return text, _parse(text)


def test_table_of_contents_resolves_and_tables_scroll(page):
    text, p = page
    assert p.toc == ["#paper", "#synthetic", "#fracture", "#collapse", "#files"]
    assert all(link[1:] in p.ids for link in p.toc)
    assert p.unwrapped == []            # every table in its own scrolling container
    assert '<meta name="viewport"' in text
    # the bulky tables are folded away
    assert {"synthetic-points", "synthetic-law-params", "model-truth"} <= set(p.folded)
    assert "paper-competitors" not in p.folded and "synthetic-ranking" not in p.folded


def test_paper_curve_carries_no_fit_statistics(page):
    text, p = page
    section = text.split('<section id="paper">')[1].split("</section>")[0]
    for word in ("AICc", "-2608", "1.4e-17", "decisive, never", "p (χ²)"):
        assert word not in section, word
    rows = p.tables["paper-competitors"]
    assert rows[0] == ["law", "fitted parameters", "rms deviation from the paper's curve (ln τ)",
                       "largest deviation (ln τ)"]
    assert rows[2] == ["vft", "A = 0.00076 s, B = 0.005 m^1/2, Υ₀ = 0.000119 m^1/2", "0.0042",
                       "0.0084"]
    # the discrimination answer is the verdict, in words
    verdict = html.unescape(re.search(r'<p class="verdict"><b>Verdict</b>(.*?)</p>',
                                      section).group(1))
    assert "vft cannot be told apart from VFT-p even down to τ = 1e+04 s" in verdict
    assert "arrhenius is ruled out on the paper's own range (ΔAIC = 66.5)" in verdict
    assert "Which Υ₀?" in section and "√a0 = 0.000137 m^1/2" in section


def test_fixed_reads_fixed_and_bounds_are_flagged(page):
    _, p = page
    col = {r[0]: r for r in p.tables["collapse-params"][1:]}
    assert col["λ"][2] == "fixed" and col["μ"][2] == template.fmt(0.007)
    params = p.tables["synthetic-law-params"][1:]
    assert params[1][:4] == ["vft_p", "p", "0", "0.3 at a bound"]
    assert params[0][:4] == ["vft_p", "A [s]", "0.007", "0.008"]
    ranking = p.tables["synthetic-ranking"][1:]
    assert ranking[0][8] == "p errors not meaningful"
    quality = [r[0] for r in p.tables["collapse-quality"][1:]]
    assert quality == ["Υ (μ/λ = 0)", "Γ (μ/λ = 2)"]


def test_names_carry_units_and_long_series_are_flagged(page):
    text, p = page
    material = {r[0]: r[1:] for r in p.tables["material"][1:]}
    assert material["θ_f, fracture threshold"] == ["0.00076", "rad"]
    assert material["a0, elastic threshold (Υ₀ = √a0)"] == ["1.877e-08", "m"]
    truth = {r[0]: r[1:] for r in p.tables["model-truth"][1:]}
    assert truth["A of the model's closed (paper) form"] == ["0.00365", "s"]
    assert "paper_form_A" not in text
    params = {r[0]: r[1] for r in p.tables["paper-parameters"][1:]}
    assert params["B [(m^1/2)^p]"] == "0.0072"
    pts = p.tables["synthetic-points"]
    assert pts[0][4] == "duration"
    assert pts[1][4] == "174 d > 1 day" and pts[2][4] == "36.4 min"
    assert "1 of the 2 series last longer than a day (up to 174 d)" in text


def test_fmt_duration():
    assert template.fmt_duration(45.0) == "45 s"
    assert template.fmt_duration(1.5e7) == "174 d"
    assert template.fmt_duration(3 * 3600.0) == "3 h"
    assert template.fmt_duration(float("inf")) == "inf"


def test_analysis_and_fit_pages_use_the_template():
    rec = {"source": "s.csv", "sample_rate": 11.3, "n_samples": 4000, "alpha": 2.01,
           "alpha_stderr": 0.03, "tau_x": 0.72, "tau_x_stderr": 0.04, "band": [0.01, 0.3],
           "noise_frequency": 0.05, "C": 9425.0, "C_units": "mrad^-2 s",
           "warnings": ["SomeWarning: the band is short"]}
    text = rep.analysis_html(rec, {})
    p = _parse(text)
    assert p.toc == ["#results", "#figures"] and all(t[1:] in p.ids for t in p.toc)
    rows = {r[0]: r[1:] for r in p.tables["analysis-results"][1:]}
    assert rows["τ_x = 1/(C |θ(f)|²)"] == ["0.72 ± 0.04", "s"]
    assert rows["band of the level fit K₂/f² + W"] == ["0.01 .. 0.3 (?)", "Hz"]
    # the slope's band is the level's where the record states no other
    assert rows["band of the slope fit (α, K)"] == ["0.01 .. 0.3", "Hz"]
    assert "the band is short" in text and "Figure <code>spectrum</code> is missing" in text
    fit_rec = {"source": "t.csv", "n_points": 3, "comparison": {
        "best": "vft", "verdict": "weak",
        "table": [{"law": "vft", "nvarys": 3, "chisqr": 1.0, "aicc": 5.0, "delta_aicc": 0.0,
                   "weight": 0.9, "delta_bic": 0.0}],
        "fits": [{"law": "vft", "at_bounds": [], "params": {
            "upsilon0": _par(1.2e-4, 1e-5), "B": _par(4e-3, 0.0, fixed=True)}}]},
        "collapse": {"params": {"lambda": _par(0.5, 0.0, fixed=True)}, "mu_over_lambda": 0.01,
                     "mu_over_lambda_stderr": 0.02, "spread": 0.1, "spread_upsilon": 0.1,
                     "spread_gamma": 0.5}}
    p = _parse(rep.fit_html(fit_rec, {}, paper_upsilon0=1.37e-4))
    assert p.toc == ["#laws", "#collapse"] and all(t[1:] in p.ids for t in p.toc)
    assert p.tables["all-params"][1:] == [["vft", "Υ₀ [m^1/2]", "0.00012", "1e-05"],
                                          ["vft", "B [m^1/2]", "0.004", "fixed"]]
    assert p.tables["collapse-params"][1] == ["λ", "0.5", "fixed"]
    assert p.unwrapped == []


def test_write_report_rebuilds_analysis_and_fit_folders(example_outputs):
    for folder in example_outputs:
        before = (folder / "report.html").read_text(encoding="utf-8")
        (folder / "report.html").unlink()
        rep.write_report(folder)
        assert (folder / "report.html").read_text(encoding="utf-8") == before
        assert before.count('src="data:image/png;base64,') >= 2


def test_the_frequency_facts_section():
    facts = {"upsilon_range": [5e-4, 2e-3], "frequencies": [30.0, 113.0], "materials": {
        "default_material": {"attempt": 0.0125, "parent": "stretched_exponential", "kappa": 0.0,
                             "per_frequency": [{"f_s": 30.0, "n_points": 40,
                                                "rms_ln_tau": 0.003, "max_abs_ln_tau": 0.006}]},
        "paper_material": {"attempt": "cycle", "parent": "gaussian", "kappa": 1.0,
                           "per_frequency": [{"f_s": 30.0, "n_points": 40, "rms_ln_tau": 1.43,
                                              "max_abs_ln_tau": 2.1}]}},
        "attempt_discrimination": {"ratio": 3.767, "noise_ln_tau": 0.1, "n_per_frequency": 10,
                                   "delta_aic": 880.0, "ratio_decisive": 1.15,
                                   "noise_decisive": 0.93}}
    text = rep.build_html({**SUMMARY, "facts": facts}, {})
    p = _parse(text)
    assert p.toc[1] == "#facts" and "facts" in p.ids
    rows = p.tables["facts-materials"][1:]
    assert rows[0][1:] == ["stretched_exponential, fixed, 0.0125 s", "30", "0.003", "0.006", "40"]
    assert rows[1][1:3] == ["gaussian, one per cycle", "30"] and rows[1][3] == "1.43"
    # a power calculation on data not taken: said so, and 'expected'
    assert "(a power calculation" in html.unescape(text)
    assert "would be rejected by an expected ΔAIC = 880" in html.unescape(text)
