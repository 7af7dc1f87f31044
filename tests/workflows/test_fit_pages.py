"""The fit page's captions for the figures this branch added: written from the record."""

from __future__ import annotations

import re

from granex.workflows import report as rep

PNG = b"\x89PNG\r\n\x1a\n"


def _captions(record):
    images = {stem: PNG for stem in rep.FIT_FIGURES}
    text = rep.fit_html(record, images, paper_upsilon0=1.37e-4)
    return dict(re.findall(r'<figure id="fig-([a-z_]+)">.*?<figcaption>(.*?)<span', text))


def _record(at_bound: bool):
    comp = {"best": "vft", "verdict": "weak", "table": [], "fits": []}
    return {"source": "t.csv", "n_points": 10, "comparison": comp,
            "comparison_by_frequency": [{"f_s": 30.0, **comp, "best": "arrhenius",
                                         "verdict": "decisive"},
                                        {"f_s": 113.0, **comp}],
            "collapse": {"params": {"upsilon0": {"value": 1e-4, "stderr": 1e-5,
                                                 "at_bound": at_bound}},
                         "mu_over_lambda": 0.0, "mu_over_lambda_stderr": 0.1}}


def test_by_frequency_caption_names_each_frequencys_law_and_verdict():
    caption = _captions(_record(False))["fits_by_frequency"]
    assert "30 Hz: arrhenius, decisive; 113 Hz: vft, weak" in caption
    assert "smallest AICc" in caption and "best" not in caption


def test_collapse_caption_says_when_its_fit_is_at_a_bound():
    assert "at a bound" not in _captions(_record(False))["collapse_upsilon"]
    assert "its Υ₀ at a bound of the fit" in _captions(_record(True))["collapse_upsilon"]
