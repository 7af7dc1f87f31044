"""Issue 29 item 16: the console's first line of ``granex analyze`` names the unit the input
was in (the shipped example's column is theta_mrad), as analysis.json does; it said "rad",
the unit the reader converted it to."""

from __future__ import annotations

import json
from importlib.resources import files

import numpy as np
from click.testing import CliRunner

from granex import cli

SERIES = str(files("granex") / "data" / "example_series.csv")


def test_an_mrad_column_is_reported_as_input_in_mrad(tmp_path):
    res = CliRunner().invoke(cli.main, ["analyze", SERIES, "--out", str(tmp_path / "a")])
    assert res.exit_code == 0, res.output
    first = res.stdout.splitlines()[0]
    assert first.endswith("input in mrad"), first
    assert json.loads((tmp_path / "a" / "analysis.json").read_text())["input_units"] == "mrad"


def test_a_series_in_rad_is_reported_in_rad(tmp_path):
    rng = np.random.default_rng(4)
    np.save(tmp_path / "s.npy", np.cumsum(rng.normal(0, 1e-5, 4000)))  # a random walk, rad
    res = CliRunner().invoke(cli.main, ["analyze", str(tmp_path / "s.npy"), "--sample-rate",
                                        "10Hz", "--units", "rad", "--out", str(tmp_path / "a")])
    assert res.exit_code == 0, res.output
    assert res.stdout.splitlines()[0].endswith("input in rad"), res.stdout
