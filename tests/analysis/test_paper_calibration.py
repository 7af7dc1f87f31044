"""The paper's C, taken when no calibration is given, is said to be the paper's instrument's."""

from __future__ import annotations

import json
import warnings

import numpy as np
import xarray as xr
from click.testing import CliRunner

from granex import analysis, cli
from granex.errors import AnalysisWarning


def _codes(s):
    return {w.code for w in s.warnings}


def test_the_default_C_is_named_with_the_way_to_ones_own(lab_record):
    x, truth = lab_record(300.0, sample_rate=250.0, tau=2.0, seed=61)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnalysisWarning)
        s = analysis.summarize(x, 250.0)
        given = analysis.summarize(x, 250.0, C=9000.0)
        asked = analysis.summarize(x, 250.0, calibration="paper")
        da = xr.DataArray(x, dims="time", coords={"time": np.arange(x.size) / 250.0},
                          attrs={"jump": truth["jump"]})
        own = analysis.summarize(da)
    (w,) = [w for w in s.warnings if w.code == "paper_C"]
    for part in ("2 pi 1500 mrad^-2 s", "D'Anna", "granex chi", "--C", "--jump"):
        assert part in str(w), part
    assert s.calibration.startswith("paper")
    assert "paper_C" not in _codes(given) | _codes(asked) | _codes(own)


def test_the_cli_says_so_in_its_output_the_json_and_the_report(lab_record, tmp_path):
    x, _ = lab_record(300.0, sample_rate=250.0, tau=2.0, seed=62)
    np.save(tmp_path / "rec.npy", x)
    res = CliRunner().invoke(cli.main, ["analyze", str(tmp_path / "rec.npy"), "--sample-rate",
                                        "250Hz", "--out", str(tmp_path / "a")],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    # analyze prints its warnings, one a line (stdout and stderr together here)
    assert "tau_x uses the paper's calibration" in res.output
    rec = json.loads((tmp_path / "a" / "analysis.json").read_text())
    assert "paper_C" in {w["code"] for w in rec["warnings"]}
    assert "granex chi" in (tmp_path / "a" / "report.html").read_text()
    quiet = CliRunner().invoke(cli.main, ["analyze", str(tmp_path / "rec.npy"),
                                          "--sample-rate", "250Hz", "--C", "9000", "--out",
                                          str(tmp_path / "b")], catch_exceptions=False)
    assert "paper's calibration" not in quiet.output
