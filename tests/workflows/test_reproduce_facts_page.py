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
                             "inside_published": i} for n, i in zip(NAMES, inside, strict=True)}}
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
            "113 Hz, 200 Hz (assumed). The EPL states 113 Hz;") in text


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
    assert "30 Hz (assumed)" in output
