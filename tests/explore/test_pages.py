"""The pages' callbacks on a bokeh Document without a server (they compute at once then):
what a control change shows is the library's value; a bad value is one line in the status."""

from __future__ import annotations

import html
import math
import re

import numpy as np
import pytest

pytest.importorskip("bokeh")

from bokeh.document import Document  # noqa: E402

from granex import model  # noqa: E402
from granex.explore.app import make_document  # noqa: E402
from granex.explore.record_view import example_path  # noqa: E402
from granex.explore.texts import format_value, rows_html  # noqa: E402
from granex.workflows.analyze import analyze_series  # noqa: E402


@pytest.fixture(scope="module")
def pages():
    return make_document(Document())


def _shown(html: str, key: str) -> str:
    m = re.search(rf'data-key="{key}" data-value="([^"]*)"', html)
    assert m, key
    return m.group(1)


def test_typing_an_amplitude_shows_the_models_tau(pages):
    page = pages["model"]
    page.controls["preset"].value = "paper_material"
    page.controls["a_s"].value = "1000"
    m = model.paper_material()
    assert float(_shown(page.numbers.text, "tau_x_exact")) == m.tau(1e-6, page.f_s)
    assert page.controls["a_slider"].value == pytest.approx(3.0)
    assert float(page.controls["gamma"].value) == pytest.approx(
        float(m.gamma(1e-6, page.f_s)), rel=1e-5)
    assert "ready" in page.status.text


def test_gamma_sets_the_amplitude_and_the_slider_too(pages):
    page = pages["model"]
    page.controls["f_s"].value = "60"
    page.controls["gamma"].value = "0.2"
    assert page.a_s == pytest.approx(0.2 * 9.81 / (2 * math.pi * 60) ** 2, rel=1e-3)
    slider = page.controls["a_slider"]
    slider.value = 2.5  # what the browser sends on release: the value, then value_throttled
    slider.trigger("value_throttled", None, 2.5)
    assert page.a_s == pytest.approx(10**2.5 / 1e9, rel=1e-15)
    assert float(_shown(page.numbers.text, "a_s")) == page.a_s


def test_a_preset_fills_the_controls_with_its_values(pages):
    page = pages["model"]
    page.controls["preset"].value = "rate_material"
    m = model.rate_material()
    c = page.controls
    assert c["coupling"].value == "rate" and c["n"].disabled and not c["rate"].disabled
    assert float(c["rate"].value) == pytest.approx(m.rate, rel=1e-5)
    assert float(c["a0"].value) == pytest.approx(m.a0 * 1e9, rel=1e-5)
    assert page.view.value("tau_x_exact") == m.tau(page.a_s, page.f_s)  # the preset itself
    c["theta_f"].value = "0.05"  # an edit makes the material custom
    assert c["preset"].value == "custom"


@pytest.mark.parametrize("key, text, match", [("a0", "abc", "a0 \\[nm\\] must be a number"),
                                              ("a_s", "-3", "a_s must be > 0"),
                                              ("n", "0.5", "n")])
def test_a_bad_value_is_one_error_line_and_the_plots_stay(pages, key, text, match):
    page = pages["model"]
    page.controls["preset"].value = "paper_material"
    before = page.numbers.text
    page.controls[key].value = text
    status = html.unescape(page.status.text)
    assert 'data-kind="error"' in status and re.search(match, status), status
    assert "Traceback" not in status and page.numbers.text == before
    page.controls["preset"].value = "default_material"  # back to a good state
    page.controls["a_s"].value = "640"
    assert 'data-kind="info"' in page.status.text


def test_the_record_page_shows_granex_analyzes_tau(pages):
    page = pages["record"]
    page._on_example()  # the button's on_click callback
    summary = analyze_series(example_path())[0]
    assert float(_shown(page.numbers.text, "tau_x")) == summary.tau_x
    assert page.controls["fmin"].value == f"{summary.band[0]:.6g}"


def test_the_record_page_shows_a_bad_upload_as_one_line(pages):
    page = pages["record"]
    upload = page.controls["file"]  # its properties are the browser's: set as the browser does
    upload.set_from_json("filename", "broken.csv")
    upload.set_from_json("value", "dGltZSx0aGV0YQowLDEKZm9vLGJhcgo=")  # time,theta\n0,1\nfoo,bar
    status = page.status.text
    assert 'data-kind="error"' in status and "broken.csv" in status
    assert status.count("error:") == 1 and "Traceback" not in status


def test_numbers_show_their_units():
    assert format_value(6.4e-7, "m") == "640 nm"
    assert format_value(2.877e-4, "rad") == "0.2877 mrad"
    assert format_value(math.inf, "s") == "∞ s"
    assert format_value(None, "s") == "—"
    assert format_value(3.2e-8, "rad^2/Hz").startswith("3.2·10<sup>-8</sup> rad^2/Hz")
    from granex.explore.model_view import Row

    table = rows_html([Row("tau", "tau_x", 0.5, "s")])
    assert 'data-key="tau" data-value="0.5">0.5 s<' in table


def test_an_update_in_a_session_says_computing_first_then_computes_on_the_next_tick():
    from granex.explore.model_page import ModelPage

    doc = Document()
    page = ModelPage(doc)
    doc._session_context = lambda: object()  # as in a server session: callbacks are deferred
    before = page.view
    page.controls["a_s"].value = "900"
    assert "computing" in page.status.text and page.view is before  # shown before the work
    (tick,) = doc.session_callbacks
    tick.callback()
    assert page.view is not before and "ready: 900 nm" in page.status.text
    assert page.view.value("tau_x_exact") == model.paper_material().tau(9e-7, 113.0)


def test_the_page_exports_the_folder_granex_analyze_writes(tmp_path):
    import json

    from granex.explore.record_page import RecordPage
    from granex.workflows.analyze import analyze_file

    page = RecordPage(Document(), example_path())
    page.controls["out"].value = str(tmp_path / "page")
    page._on_export()  # the export button's on_click callback
    assert "wrote" in page.status.text, page.status.text
    theirs = analyze_file(example_path(), out=tmp_path / "cli").record
    mine = json.loads((tmp_path / "page" / "analysis.json").read_text())
    assert mine == json.loads((tmp_path / "cli" / "analysis.json").read_text())
    assert mine["tau_x"] == theirs["tau_x"] == float(_shown(page.numbers.text, "tau_x"))


def test_a_detected_line_and_the_warnings_are_shown(tmp_path):
    # a seeded random walk plus a 3 Hz sinusoid (numpy only): the line is found, marked in
    # the spectrum and listed; the paper's C taken by default is among the warnings shown
    from granex.explore.record_page import RecordPage

    rng = np.random.default_rng(3)
    t = np.arange(40000) / 20.0
    theta = np.cumsum(rng.normal(0, 1e-4, t.size)) + 2e-4 * np.sin(2 * np.pi * 3.0 * t)
    path = tmp_path / "line.csv"
    np.savetxt(path, np.c_[t, theta], delimiter=",", header="time,theta", comments="")
    page = RecordPage(Document(), path)
    lines = page.lines_src.data["x0"]
    assert len(lines) == 1 and lines[0] == pytest.approx(3.0, abs=0.01)
    assert "3 Hz" in _shown(page.numbers.text, "lines")
    assert "tau_x uses the paper's calibration C" in html.unescape(page.notes.text)
    assert page.view.warnings == tuple(" ".join(w["message"].split())
                                       for w in page.view.record["warnings"])


def test_drawing_a_band_on_the_spectrum_refits_over_it(pages):
    from bokeh.events import SelectionGeometry

    page = pages["record"]
    page._on_example()
    fig = page.fig_spec
    fig._trigger_event(SelectionGeometry(fig, geometry={"type": "rect", "x0": 0.3,
                                                        "x1": 0.08, "y0": 0, "y1": 1},
                                         final=True))
    assert page.band == (0.08, 0.3)
    assert (page.controls["fmin"].value, page.controls["fmax"].value) == ("0.08", "0.3")
    expected = analyze_series(example_path(), band=(0.08, 0.3))[0]
    assert float(_shown(page.numbers.text, "tau_x")) == expected.tau_x
