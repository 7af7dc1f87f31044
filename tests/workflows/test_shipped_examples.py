"""Issue 22: the shipped examples name the material they were made from, and a granex file's
own calibration is used (and said) by ``granex analyze``."""

from __future__ import annotations

import json
import math
import shutil
from importlib import resources

import numpy as np
import pytest
from click.testing import CliRunner

from granex import cli, model

DATA = resources.files("granex") / "data"


def _copy(name, d):
    with resources.as_file(DATA / name) as src:
        shutil.copy(src, d / name)
    return d / name


def _header(path):
    """The '# key: value' lines of a file's header, read here without granex."""
    out = {}
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        key, _, value = line[1:].partition(":")
        out[key.strip()] = value.strip()
    return out


def test_the_examples_name_the_material_they_were_made_from(tmp_path):
    series, tau = _copy("example_series.csv", tmp_path), _copy("example_tau.csv", tmp_path)
    for p in (series, tau):
        head = "".join(line for line in p.read_text().splitlines(keepends=True)
                       if line.startswith("#"))
        assert "paper material (granex.model.paper_material" in head
        assert "default material" not in head
    # the table's tau are the paper material's exact tau with 5 % scatter (the default
    # material's would be off by orders of magnitude)
    a_s, f_s, t, _ = np.loadtxt(tau, delimiter=",", comments="#", skiprows=3).T
    m = model.paper_material()
    ln_r = np.log(t / np.array([float(m.tau(a, f)) for a, f in zip(a_s, f_s, strict=True)]))
    assert abs(ln_r.mean()) < 3 * 0.05 / math.sqrt(ln_r.size) and 0.03 < ln_r.std() < 0.07
    h = _header(series)
    assert float(h["jump"].split()[0]) == pytest.approx(float(m.theta_f), rel=1e-12)


def test_analyze_uses_the_calibration_a_granex_file_states(tmp_path):
    # issue 22: analyze gave tau_x = 0.0034 s against the file's stated 0.719 s, silently
    series = _copy("example_series.csv", tmp_path)
    h = _header(series)
    res = CliRunner().invoke(cli.main, ["analyze", str(series), "--out", str(tmp_path / "a")],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "a" / "analysis.json").read_text())
    assert "the file's stated jump" in rec["calibration"]
    assert "the file's stated jump" in res.output
    tau_true = float(h["tau_x"].split()[0])
    assert abs(rec["tau_x"] - tau_true) < 3 * rec["tau_x_stderr"], (rec["tau_x"], tau_true)
    assert not any(w["code"] == "sampling" for w in rec["warnings"])


def test_a_tau_shorter_than_the_sampling_interval_is_a_warning(tmp_path):
    series = _copy("example_series.csv", tmp_path)
    # the paper's C (for a 46 urad jump) on this 0.76 mrad-jump series: tau_x ~ 3 ms, shorter
    # than the 88 ms between samples
    res = CliRunner().invoke(cli.main, ["analyze", str(series), "--C", "9424.8", "--out",
                                        str(tmp_path / "a")], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "a" / "analysis.json").read_text())
    fs = 11.3
    assert rec["tau_x"] < 1 / fs
    assert [w["code"] for w in rec["warnings"]].count("sampling") == 1
    assert "shorter than the sampling interval" in res.output


def test_stated_jump_reads_granex_files_only(tmp_path):
    from granex.workflows.analyze import stated_jump

    other = tmp_path / "other.csv"
    other.write_text("# jump: 0.001 rad\ntime,theta\n0,0\n")
    assert stated_jump(other) is None
    bad = tmp_path / "bad.csv"
    bad.write_text("# granex: x\n# jump: -1 rad\ntime,theta\n0,0\n")
    with pytest.raises(ValueError, match="stated jump"):
        stated_jump(bad)
    good = tmp_path / "good.csv"
    good.write_text("# granex: x\n# a_s: 1e-6 m\n# jump: 0.00076 rad\ntime,theta\n0,0\n")
    assert stated_jump(good) == 0.00076
