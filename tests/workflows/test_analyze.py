"""``granex analyze`` (granex.workflows.analyze), run as a user runs it."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from granex import cli, io


def test_analyze_the_shipped_series(run_cli, copy_data, listing, tmp_path):
    from granex import analysis

    series = copy_data("example_series.csv", tmp_path)
    out = tmp_path / "ana"
    res = run_cli("analyze", str(series), "--out", str(out))
    assert res.exit_code == 0, res.output
    assert listing(out) == [".granex-output", "analysis.json", "analysis.nc", "report.html",
                          "series.png", "series.svg", "spectrum.png",
                          "spectrum.svg", "structure_factor.png", "structure_factor.svg"]
    rec = json.loads((out / "analysis.json").read_text())
    # an independent reading of the file: numpy, mrad -> rad by hand; the calibration is the
    # jump its header states (2 pi^2 f_ref^2 / J^2 at f_ref = 1 Hz, written out)
    rows = [ln for ln in series.read_text().splitlines() if not ln.startswith("#")][1:]
    raw = np.array([[float(x) for x in ln.split(",")] for ln in rows])
    t, theta = raw[:, 0], raw[:, 1] * 1e-3
    fs = (t.size - 1) / (t[-1] - t[0])
    jump = next(float(ln.split(":")[1].split()[0]) for ln in series.read_text().splitlines()
                if ln.startswith("# jump:"))
    ref = analysis.summarize(theta, fs, C=2 * np.pi**2 / jump**2, C_units="rad^-2 s")
    assert rec["n_samples"] == 4000
    assert rec["sample_rate"] == pytest.approx(11.3, rel=1e-6)
    for key, value in (("tau_x", ref.tau_x), ("D", ref.diffusion.D), ("alpha", ref.fit.alpha),
                       ("noise_level", ref.noise.value)):
        assert rec[key] == pytest.approx(value, rel=1e-6), key
    assert "tau_x = 1/(C |theta(f)|^2)" in res.output
    # D's one-sided systematic (a corner too slow to detect), where D's error is shown
    assert rec["D_systematic_up"] == pytest.approx(ref.diffusion.systematic_up, rel=1e-6)
    # stated here (docs/tutorials/own_record.md: +48 % of D, the window starting at 10 samples)
    assert rec["D_systematic_up"] / rec["D"] == pytest.approx(0.48, abs=0.005)
    assert "one-sided systematic" in res.output
    assert "one-sided systematic" in (out / "report.html").read_text()


def test_analyze_npy_needs_and_uses_sample_rate(run_cli, listing, tmp_path):
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.normal(size=4096)) * 1e-3   # mrad
    np.save(tmp_path / "w.npy", x)
    res = CliRunner().invoke(cli.main, ["analyze", str(tmp_path / "w.npy")])
    assert res.exit_code == 2
    assert "has no time axis" in res.stderr and "--sample-rate" in res.stderr
    assert listing(tmp_path) == ["w.npy"]
    res = run_cli("analyze", str(tmp_path / "w.npy"), "--sample-rate", "100Hz", "--units", "mrad")
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "w-analysis" / "analysis.json").read_text())
    assert rec["sample_rate"] == 100.0
    # unit steps of 1e-3 mrad = 1e-6 rad per sample at 100 Hz: D = 1e-12 * 100 / 2
    # (the blind lag window, 10..64 samples on 4096, is wider than the old fixed 2..25, so
    # within its own error rather than 10 %)
    assert abs(rec["D"] - 5e-11) < 3 * rec["D_stderr"]
    assert rec["D"] == pytest.approx(5e-11, rel=0.3)
    assert rec["input_units"] == "mrad"




def test_simulate_then_analyze_the_netcdf(run_cli, tmp_path):
    nc = tmp_path / "s.nc"
    res = run_cli("simulate", "-a", "0.7um", "-f", "113Hz", "-d", "20min", "--sample-rate",
                  "11.3Hz", "--jump", "1mrad", "--sensor-noise", "0.001mrad", "--seed", "11",
                  "-o", str(nc))
    assert res.exit_code == 0, res.output
    theta = io.read_series(nc)
    assert theta.attrs["jump"] == pytest.approx(1e-3, rel=1e-15)
    assert theta.attrs["sensor_noise"] == pytest.approx(1e-6, rel=1e-15)
    assert theta.attrs["sample_rate"] == pytest.approx(11.3, rel=1e-12)
    res = run_cli("analyze", str(nc), "--out", str(tmp_path / "a"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "a" / "analysis.json").read_text())
    # D of the jump walk, jump^2 / (2 tau_x), from the structure factor; against the model's
    # D the realisation adds the scatter of the sum of N squared Gaussian jumps, 3 / N
    d_true = theta.attrs["D"]
    n_expected = theta.attrs["duration"] / theta.attrs["tau_x"]
    err = math.sqrt(rec["D_stderr"] ** 2 + 3.0 / n_expected * d_true**2)
    assert abs(rec["D"] - d_true) < 3 * err
    assert rec["alpha"] == pytest.approx(2.0, abs=4 * rec["alpha_stderr"])


def test_analyze_with_a_jump_calibration_recovers_the_shipped_truth(cli_error, run_cli, copy_data,
                                                                   tmp_path):
    import re

    series = copy_data("example_series.csv", tmp_path)
    header = series.read_text()
    tau_true = float(re.search(r"^# tau_x: ([0-9.eE+-]+) s$", header, re.M).group(1))
    jump = float(re.search(r"^# jump: ([0-9.eE+-]+) rad$", header, re.M).group(1))
    res = run_cli("analyze", str(series), "--jump", f"{jump * 1e3!r}mrad", "--out",
                  str(tmp_path / "a"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "a" / "analysis.json").read_text())
    # C in the one unit of every granex analyze run (the paper's, --C's): mrad^-2 s
    assert rec["C_units"] == "mrad^-2 s"
    assert rec["C"] == pytest.approx(2 * math.pi**2 * rec["noise_frequency"] ** 2 / jump**2
                                     * 1e-6, rel=1e-12)
    assert f"C = {rec['C']:.5g} mrad^-2 s" in res.stdout
    # error of ln tau: the spectral fit's, and the 3/N scatter of N Gaussian jumps
    n = rec["n_samples"] / rec["sample_rate"] / tau_true
    err = math.sqrt((rec["tau_x_stderr"] / rec["tau_x"]) ** 2 + 3.0 / n)
    assert abs(math.log(rec["tau_x"] / tau_true)) < 3 * err
    line = cli_error("analyze", str(series), "--jump", "1mrad", "--C", "9000")
    assert "--C or --jump" in line


def test_simulate_then_analyze_with_defaults_recovers_tau(run_cli, tmp_path):
    # the first case: defaults end to end, C from the file's jump attribute
    nc = tmp_path / "series.nc"
    res = run_cli("simulate", "-a", "0.64um", "-f", "113Hz", "-d", "10min", "--seed", "3",
                  "-o", str(nc))
    assert res.exit_code == 0, res.output
    theta = io.read_series(nc)
    res = run_cli("analyze", str(nc), "--out", str(tmp_path / "a"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "a" / "analysis.json").read_text())
    assert "jump attribute" in rec["calibration"]
    assert rec["noise_frequency"] == 1.0
    rel = rec["tau_x_stderr"] / rec["tau_x"]
    assert abs(math.log(rec["tau_x"] / theta.attrs["tau_x"])) < 3 * rel
    assert rec["n_jumps"] > 0 and rec["input_units"] == "rad"


def test_analysis_warnings_are_one_line_each_and_in_the_json(run_cli, tmp_path):
    x = np.random.default_rng(8).normal(0.0, 1e-4, 2**15)  # white noise: no 1/f^2 walk
    np.save(tmp_path / "white.npy", x)
    res = run_cli("analyze", str(tmp_path / "white.npy"), "--sample-rate", "1kHz")
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "white-analysis" / "analysis.json").read_text())
    codes = [w["code"] for w in rec["warnings"]]
    assert "alpha" in codes
    # the one warning channel: each on stderr as granex: warning: ..., none on stdout
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("granex: warning: ")]
    assert len(lines) == len(rec["warnings"])
    for line, w in zip(lines, rec["warnings"], strict=True):
        assert line == "granex: warning: " + w["message"]
    assert "WARNING" not in res.stdout
    assert "AnalysisWarning" not in res.output and "warnings.warn" not in res.output
    assert "AnalysisWarning" not in res.stderr
