"""Issue 22: the report's default-material criterion, PRE 64 exponents and assumed frequencies.

Each test builds a summary's records here (a seeded generator, verdict flags set by hand), renders
the page and reads each claim back out of the HTML: the numbers shown equal the records', the
verdict words appear only where the records' flags say so, and every frequency the paper does not
state is flagged as an assumption.
"""

from __future__ import annotations

import html
from html.parser import HTMLParser

import numpy as np
import pytest

from granex.workflows import facts as facts_mod
from granex.workflows.figures import flag_assumed
from granex.workflows.plan import Plan, plan
from granex.workflows.reproduce_page import build_html

FREQS = [50.0, 113.0, 200.0]
NAMES = ("default_material", "rate_material", "paper_material")


class _Tables(HTMLParser):
    """Every table of a page by id: header texts and rows of cell texts (flags included)."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: dict[str, dict[str, list]] = {}
        self._id = None
        self._cell: list[str] | None = None
        self._row: list[str] = []

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self._id = dict(attrs).get("id")
            self.tables[self._id] = {"head": [], "rows": []}
        elif tag in ("td", "th") and self._id:
            self._cell = []
        elif tag == "tr":
            self._row = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            text = " ".join("".join(self._cell).split())
            (self.tables[self._id]["head"] if tag == "th" else self._row).append(text)
            self._cell = None
        elif tag == "tr" and self._id and self._row:
            self.tables[self._id]["rows"].append(self._row)
        elif tag == "table":
            self._id = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _tables(page: str) -> dict[str, dict[str, list]]:
    p = _Tables()
    p.feed(page)
    return p.tables


def _records(follows, inside, seed=3):
    """Criterion and PRE 64 records of the shape facts.material_criterion / pre64_exponents give."""
    rng = np.random.default_rng(seed)
    crit = {n: {"frequencies": FREQS, "stated": [113.0], "upsilon_range": [5e-4, 1.02e-3],
                "n_points": 100, "rms_ln_tau": rng.uniform(1e-3, 1.0, 3).tolist(),
                "max_abs_ln_tau": rng.uniform(1e-3, 2.0, 3).tolist(), "rms_all": 0.1,
                "threshold": 0.1, "follows": f} for n, f in zip(NAMES, follows, strict=True)}
    pre = {"published": [0.5, 0.6], "source": "D'Anna & Gremaud, PRE 64, 011306 (2001)",
           "frequencies": FREQS, "upsilon_range": [5e-4, 1.02e-3],
           "materials": {n: {"n": float(rng.uniform(0.4, 0.7)),
                             "rms_ln_tau": float(rng.uniform(1e-3, 0.5)),
                             "rms_at_published": rng.uniform(1e-3, 2.0, 2).tolist(),
                             "inside_published": i, "collapses": i}
                         for n, i in zip(NAMES, inside, strict=True)}}
    return crit, pre


def _page(follows=(True, True, False), inside=(True, True, True), sentences=()):
    crit, pre = _records(follows, inside)
    per_f = [{"f_s": f, "stated": f == 113.0, "n_points": 10, "rms_ln_tau": 0.01,
              "max_abs_ln_tau": 0.02} for f in (30.0, 60.0, 113.0)]
    summary = {
        "paper": {"gamma1": [{"f_s": f, "stated": f == 113.0, "a_s_um": 1.0, "upsilon": 1e-3}
                             for f in (30.0, 60.0, 113.0)]},
        "synthetic": {"points": [{"f_s": f, "a_s_um": 1.0} for f in (30.0, 60.0, 113.0, 60.0)]},
        "facts": {"upsilon_range": [5e-4, 2e-3], "frequencies": [30.0, 60.0, 113.0],
                  "materials": {"default_material": {"attempt": 1e-3, "parent": "stretched",
                                                     "per_frequency": per_f}},
                  "criterion": crit, "pre64": pre, "criterion_sentences": list(sentences)},
    }
    page = build_html(summary, {})
    return page, _tables(page), crit, pre


def test_the_criterion_and_pre64_tables_show_the_records_numbers():
    page, tables, crit, pre = _page()
    rows = tables["facts-criterion"]["rows"]
    assert len(rows) == len(crit)
    for row, rec in zip(rows, crit.values(), strict=True):
        shown = [float(c) for c in row[1:6]]
        want = [*rec["rms_ln_tau"], max(rec["max_abs_ln_tau"]), rec["threshold"]]
        assert shown == pytest.approx(want, rel=1e-3)
        assert row[6] == ("yes" if rec["follows"] else "no")
    rows = tables["facts-pre64"]["rows"]
    assert len(rows) == len(pre["materials"])
    for row, rec in zip(rows, pre["materials"].values(), strict=True):
        shown = [float(c) for c in row[1:5]]
        assert shown == pytest.approx([rec["n"], rec["rms_ln_tau"], *rec["rms_at_published"]],
                                      rel=1e-3)
        assert row[5] == ("yes" if rec["inside_published"] else "no")
        assert row[6] == ("yes" if rec["collapses"] else "no")
    assert "inside 0.5–0.6" in tables["facts-pre64"]["head"]
    assert "published n = 0.5–0.6" in html.unescape(page)


@pytest.mark.parametrize("follows, words", [
    ((True, True, False), "all follow the paper's law by this criterion, which therefore does "
                          "not choose between them"),
    ((True, False, False), "Only default material (granex.model.default_material) follows"),
    ((False, True, False), "The default material does not follow the paper's law"),
])
def test_the_criterion_verdict_follows_the_records_flags(follows, words):
    page = html.unescape(_page(follows=follows)[0])
    claims = ["all follow the paper's law by this criterion", "Only default material",
              "The default material does not follow the paper's law"]
    for c in claims:
        assert (c in page) == words.startswith(c), c
    assert words in page


def test_the_records_sentences_are_printed_as_they_are():
    s = ["Criterion: default_material follows (rms 0.0035) & paper_material does not <follow>.",
         "PRE 64's collapse exponent n: none inside the published range."]
    page = _page(sentences=s)[0]
    for t in s:
        assert html.escape(t, quote=True) in page


def test_every_frequency_the_paper_does_not_state_is_flagged_assumed():
    page, tables, _, _ = _page()
    for tid, col in (("gamma1", 0), ("synthetic-points", 0), ("facts-materials", 2)):
        rows = tables[tid]["rows"]
        assert rows, tid
        for row in rows:
            f, *flag = row[col].split()
            assert flag == ([] if f == "113" else ["assumed"]), (tid, row[col])
    head = tables["facts-criterion"]["head"]
    assert head[1:4] == ["rms ln τ, 50 Hz (assumed)", "rms ln τ, 113 Hz",
                         "rms ln τ, 200 Hz (assumed)"]
    text = html.unescape(page)
    assert "at 50 Hz (assumed), 113 Hz, 200 Hz (assumed)" in text
    assert ("use 30 Hz (assumed), 60 Hz (assumed), 113 Hz, the criterion 50 Hz (assumed), "
            "113 Hz, 200 Hz (assumed). The EPL states 113 Hz; every other frequency is an "
            "assumption") in text


@pytest.mark.slow
def test_reproduce_reports_the_criterion_and_pre64_records(quick_results):
    out, summary, output = quick_results
    facts = summary["facts"]
    tables = _tables((out / "report.html").read_text())
    for row, rec in zip(tables["facts-pre64"]["rows"], facts["pre64"]["materials"].values(),
                        strict=True):
        assert float(row[1]) == pytest.approx(rec["n"], rel=1e-3)
    for row, rec in zip(tables["facts-criterion"]["rows"], facts["criterion"].values(),
                        strict=True):
        assert row[-1] == ("yes" if rec["follows"] else "no")
    for s in facts["criterion_sentences"]:
        assert s in output
    assert "50 Hz (assumed)" in output and "200 Hz (assumed)" in output
    assert "30 Hz" not in output and "60 Hz" not in output
    # the plan's frequencies are the criterion's: no note on different frequencies
    assert summary["meta"]["plan"]["frequencies"] == list(facts_mod.CRITERION_FREQUENCIES)
    assert "The table above and the synthetic experiment use" not in html.unescape(
        (out / "report.html").read_text())


def test_the_plan_shakes_at_the_stated_113_hz_and_pre64s_assumed_range():
    # the EPL states 113 Hz; 50 and 200 Hz are PRE 64's range (D'Anna & Gremaud 2001)
    for pl in (Plan(), plan(quick=True)):
        assert pl.frequencies == facts_mod.CRITERION_FREQUENCIES == (50.0, 113.0, 200.0)
        assert sorted(pl.n_amplitudes) == list(pl.frequencies)
        assert pl.law_frequency in facts_mod.CRITERION_STATED


def test_legends_flag_each_unstated_frequency_once():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    for label in ("50 Hz", "model, exact (200 Hz)", "113 Hz", "150 Hz", "1.5 Hz",
                  "200 Hz (assumed)"):
        ax.plot([1.0], [1.0], label=label)
    ax.legend()
    flag_assumed(fig, [50.0, 200.0])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "50 Hz (assumed)", "model, exact (200 Hz (assumed))", "113 Hz", "150 Hz", "1.5 Hz",
        "200 Hz (assumed)"]
    plt.close(fig)


@pytest.mark.parametrize("spreads, words", [
    ((0.0, 0.0, 0.6, 0.0), ("its curves at these frequencies coincide (largest spread 0",
                            "the curves fan out (spread up to 0.6", "τ f_s coincide")),
    ((0.3, 0.0, 0.6, 0.5), ("its curves at these frequencies fan out (spread up to 0.3",
                            "the curves fan out (spread up to 0.6",
                            "τ f_s fan out (spread up to 0.5")),
])
def test_the_facts_captions_follow_the_spreads_of_their_curves(spreads, words):
    d, df, p, pf = spreads
    summary = {"frequencies": FREQS, "materials": {
        "default_material": {"spread_ln_tau": d, "spread_ln_tau_f_s": df,
                             "per_frequency": [{"rms_ln_tau": 0.004}] * 3},
        "paper_material": {"spread_ln_tau": p, "spread_ln_tau_f_s": pf}}}
    caps = facts_mod.facts_captions(summary)
    text = caps["fig1b_frequencies"][1] + " " + caps["collapse_attempt"][1]
    for w in words:
        assert w in text, w
    assert "at 50 Hz (assumed), 113 Hz, 200 Hz (assumed)" in text
    assert "follows it within an rms of 0.004 in ln τ at every frequency" in text


def test_the_facts_records_spreads_are_those_of_their_curves():
    summary, curves = facts_mod.frequency_facts(FREQS, n_points=60)
    for name, rec in summary["materials"].items():
        both = np.array([curves[f"ln_tau_{name}_{f:g}"] for f in FREQS])
        ok = np.all(np.isfinite(both), axis=0)
        assert rec["spread_ln_tau"] == pytest.approx(
            np.max(both[:, ok].max(0) - both[:, ok].min(0)))
    # a fixed attempt time: one curve; one attempt per cycle: ln tau spreads by ln(200/50)
    assert summary["materials"]["default_material"]["spread_ln_tau"] < 1e-9
    assert summary["materials"]["paper_material"]["spread_ln_tau"] == pytest.approx(
        np.log(4.0), rel=1e-6)
    assert summary["materials"]["paper_material"]["spread_ln_tau_f_s"] < 1e-9


def test_a_degenerate_compaction_fits_rho_inf_is_flagged_not_quoted():
    # issue 22: at Gamma = 6 the best fit's rho_inf (s.e. 0.0003) was tabled like a
    # measurement beside a verdict its degeneracy had made 'weak'
    runs = [{"gamma": g, "n_taps": 10000, "replicas": 4, "rho_end": 0.839, "best": "knight_log",
             "verdict": v, "delta_aicc": 59.0, "replicas_agreeing": 4, "rho_inf": 0.8325,
             "rho_inf_stderr": 0.00028, "caveats": c, "degenerate": bool(c)}
            for g, v, c in ((3.0, "decisive", []),
                            (6.0, "weak", ["knight_log: the standard error of tau is inf"]))]
    page = build_html({"compaction": {"runs": runs, "lines": []}}, {})
    rows = _tables(page)["compaction-runs"]["rows"]
    assert rows[0][-2:] == ["0.8325", "0.00028"]
    assert rows[1][-2:] == ["0.8325 degenerate fit: no result", "0.00028 degenerate fit: no result"]
