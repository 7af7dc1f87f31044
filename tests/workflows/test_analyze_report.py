"""The analyze report shows what the analysis measured: the band alpha was fitted over, the
slope it found, theta(t), the resonance, lines, jump count and D from the spectrum."""

from __future__ import annotations

import html
import json

import numpy as np
import scipy.signal
from click.testing import CliRunner

from granex import cli, plots


def _record(seed=71, fs=250.0, duration=300.0):
    """A walk of Gaussian jumps (rate 1/2 s) through a quality-15 resonance at 40 Hz, a
    113-Hz line and white noise: numpy and scipy only."""
    rng = np.random.default_rng(seed)
    n = int(duration * fs)
    steps = np.zeros(n)
    k = rng.poisson(duration / 2.0)
    np.add.at(steps, rng.integers(1, n, k), rng.normal(0.0, 1e-3, k))
    w0, zeta, dt = 2 * np.pi * 40.0, 1 / 30, 1 / fs
    r = np.exp(-zeta * w0 * dt)
    a1, a2 = -2 * r * np.cos(w0 * np.sqrt(1 - zeta**2) * dt), r * r
    theta = scipy.signal.lfilter([1 + a1 + a2], [1, a1, a2],
                                 np.cumsum(steps) + 7e-5 * rng.standard_normal(n))
    return theta + 2e-4 * np.sin(2 * np.pi * 113.0 * np.arange(n) * dt)


def test_report_shows_the_slope_fit_and_the_blind_choices(tmp_path, monkeypatch):
    np.save(tmp_path / "rec.npy", _record())
    seen = {}
    original = plots.plot_spectrum

    def spy(*args, **kwargs):
        seen.update(kwargs)
        return original(*args, **kwargs)

    monkeypatch.setattr(plots, "plot_spectrum", spy)
    res = CliRunner().invoke(cli.main, ["analyze", str(tmp_path / "rec.npy"), "--sample-rate",
                                        "250Hz", "--C", "9000", "--out", str(tmp_path / "a")],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "a" / "analysis.json").read_text())
    # the line drawn is the free fit, over the band its slope was fitted on
    assert seen["fit"]["slope"] == rec["alpha"] and list(seen["band"]) == rec["slope_band"]
    page = (tmp_path / "a" / "report.html").read_text()
    assert (tmp_path / "a" / "series.png").is_file() and "The record θ(t)" in page
    assert "band of the slope fit (α, K)" in page and "band of the level fit" in page
    assert rec["resonance_frequency"] is not None and abs(rec["resonance_frequency"] - 40) < 2
    for text in ("D from the spectrum, π² K₂", "jumps in the record", "ring-down",
                 "lines masked", f"{rec['resonance_frequency']:.4g} Hz"):
        assert text in page, text
    assert any(abs(f - 113.0) < 0.1 for f in rec["line_frequencies"])
    # each warning shown as its message, not as the record's dict
    assert "{&#x27;code&#x27;" not in page and "{'code'" not in page


def test_report_text_is_escaped_once(tmp_path):
    """The calibration, band and kurtosis cells were escaped twice: the shipped example's
    "the file's stated jump" read "the file&#x27;s" on the page."""
    from importlib.resources import files

    src = files("granex") / "data" / "example_series.csv"
    res = CliRunner().invoke(cli.main, ["analyze", str(src), "--out", str(tmp_path / "a")],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "a" / "analysis.json").read_text())
    assert "'" in rec["calibration"]
    page = (tmp_path / "a" / "report.html").read_text()
    assert "&amp;#" not in page and "&amp;quot;" not in page
    assert html.escape(rec["calibration"], quote=True) in page
