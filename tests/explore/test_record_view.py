"""The record view is ``granex analyze``'s analysis: the same tau_x, the same analysis.json.

The calibration from a jump is checked against the formula C = 2 pi^2 f_ref^2 / jump^2 written
out here; the band against the summary's own.
"""

from __future__ import annotations

import base64
import json
import math

import pytest

from granex.errors import InputFileError
from granex.explore import record_view as rv
from granex.explore.texts import error_line
from granex.workflows.analyze import analyze_file

EXAMPLE = rv.example_path()


@pytest.fixture(scope="module")
def analyzed(tmp_path_factory):
    """``granex analyze``'s folder of the shipped example (its defaults)."""
    out = tmp_path_factory.mktemp("analyze") / "a"
    return analyze_file(EXAMPLE, out=out)


@pytest.fixture(scope="module")
def shown():
    return rv.record_view(EXAMPLE)


def test_the_example_ships_and_is_a_granex_record():
    assert EXAMPLE.is_file() and EXAMPLE.name == rv.EXAMPLE


def test_the_shown_tau_x_is_granex_analyzes(analyzed, shown):
    assert shown.tau_x == analyzed.summary.tau_x
    assert shown.tau_x == analyzed.record["tau_x"]
    assert shown.record == {**analyzed.record}


def test_export_writes_the_analysis_json_of_granex_analyze(analyzed, tmp_path):
    out = tmp_path / "exported"
    res = rv.export(EXAMPLE, out)
    mine = json.loads((out / "analysis.json").read_text())
    theirs = json.loads((analyzed.out / "analysis.json").read_text())
    assert mine == theirs
    assert {p.name for p in out.iterdir()} == {p.name for p in analyzed.out.iterdir()}
    assert res.record["tau_x"] == analyzed.record["tau_x"]


def test_export_never_writes_into_a_folder_granex_did_not_make(tmp_path):
    (tmp_path / "mine.txt").write_text("keep")
    with pytest.raises(InputFileError, match="not a granex output folder"):
        rv.export(EXAMPLE, tmp_path)
    assert (tmp_path / "mine.txt").read_text() == "keep"


def test_the_jump_calibration_is_two_pi_squared_over_jump_squared(shown):
    jump = 1e-3  # rad
    v = rv.record_view(EXAMPLE, calibration=rv.calibration_arguments("jump", jump=jump))
    C = 2 * math.pi**2 * 1.0**2 / jump**2  # rad^-2 s at f_ref = 1 Hz
    assert v.tau_x == pytest.approx(1 / (C * v.summary.noise.value), rel=1e-12)
    assert v.summary.noise.value == shown.summary.noise.value  # C does not change the level


def test_the_paper_and_your_value_of_c(shown):
    paper = rv.record_view(EXAMPLE, calibration=rv.calibration_arguments("paper"))
    assert paper.summary.C == pytest.approx(2 * math.pi * 1500, rel=1e-12)
    mine = rv.record_view(EXAMPLE, calibration=rv.calibration_arguments("value", C=100.0))
    assert mine.tau_x == pytest.approx(paper.tau_x * 2 * math.pi * 1500 / 100.0, rel=1e-12)


@pytest.mark.parametrize("choice, kw, match", [("jump", {}, "jump must be"),
                                               ("value", {"C": -1.0}, "C must be"),
                                               ("nope", {}, "calibration must be")])
def test_a_bad_calibration_names_the_value(choice, kw, match):
    with pytest.raises(ValueError, match=match):
        rv.calibration_arguments(choice, **kw)


def test_an_edited_band_is_the_band_fitted(shown):
    lo, hi = shown.summary.band
    band = (lo * 0.6, hi)
    v = rv.record_view(EXAMPLE, band=band)
    assert v.summary.band[0] == pytest.approx(band[0], rel=0.2)
    assert v.record["band"] == list(v.summary.band)
    assert v.tau_x != shown.tau_x
    with pytest.raises(ValueError, match="band must satisfy"):
        rv.record_view(EXAMPLE, band=(0.5, 0.1))


def test_the_curves_are_the_summarys(shown):
    s = shown.summary
    assert (shown.spectrum["f"] == s.spectrum.f[1:]).all()
    lo, hi = s.fit.band
    assert shown.fit_line["f"][0] == pytest.approx(lo) and shown.fit_line["f"][-1] == \
        pytest.approx(hi)
    t = shown.diffusion_line["lag"]
    assert t[0] == s.diffusion.lag_range[0] and t[-1] == s.diffusion.lag_range[1]


def test_an_upload_is_saved_under_its_own_name(tmp_path):
    data = EXAMPLE.read_bytes()
    path = rv.save_upload("C:\\data\\theta.csv", base64.b64encode(data).decode(), tmp_path)
    assert path == tmp_path / "theta.csv" and path.read_bytes() == data
    with pytest.raises(InputFileError, match="could not be decoded"):
        rv.save_upload("x.csv", "not base64 !!", tmp_path)
    with pytest.raises(InputFileError, match="is empty"):
        rv.save_upload("x.csv", "", tmp_path)


def test_a_bad_file_is_one_line_of_granex_text(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,theta\n0,1\nfoo,bar\n")
    with pytest.raises(ValueError) as info:
        rv.record_view(bad)
    line = error_line(info.value)
    assert line.startswith("error: ") and "\n" not in line and "Traceback" not in line
    assert "bad.csv" in line
