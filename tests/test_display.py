"""Results that display themselves: ``_repr_html_`` (read back against the objects' own
numbers) and ``.plot()`` (drawing the objects' own data and laws, through granex.plots)."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from granex import analysis, fit, laws, plots

plots.use_file_backend()
SRC = Path(__file__).resolve().parents[1] / "src" / "granex"


class _Table(HTMLParser):
    """The caption, header, rows (cell texts) and notes of a result's HTML."""

    def __init__(self, text: str):
        super().__init__()
        self.caption, self.header, self.rows, self.notes = "", [], [], []
        self._tag, self._cells = None, None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        self._tag = tag
        if tag == "tr":
            self._cells = []
        if tag in ("td", "th", "li"):
            self._text = ""

    def handle_data(self, data):
        if self._tag == "caption":
            self.caption += data
        elif self._tag in ("td", "th", "li"):
            self._text += data

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self._cells.append(self._text)
        elif tag == "li":
            self.notes.append(self._text)
        elif tag == "tr":
            if self.header:
                self.rows.append(self._cells)
            else:
                self.header = self._cells
        self._tag = None


def _num(text: str) -> float:
    return float(text) if text else math.nan


def _close(text: str, value: float) -> bool:
    """A cell shows ``value`` to its 4 significant digits."""
    return (math.isnan(value) and text in ("nan", "")) or _num(text) == pytest.approx(
        value, rel=6e-4, abs=0)


@pytest.fixture(scope="module")
def vft_data():
    """tau = A exp(B / (Upsilon - Upsilon0)) with 5 % scatter in ln tau, written here."""
    rng = np.random.default_rng(7)
    u = np.linspace(0.75e-3, 1.05e-3, 14)
    ln_tau = math.log(2e-3) + 1.2e-3 / (u - 0.5e-3) + rng.normal(0, 0.05, u.size)
    return u, np.exp(ln_tau), np.full(u.size, 0.05)


def test_fit_result_html_reads_back_its_parameters_errors_and_units(vft_data):
    u, tau, sigma = vft_data
    res = fit.fit_law(u, tau, "vft", sigma=sigma)
    t = _Table(res._repr_html_())
    assert t.header == ["quantity", "value", "± error", "unit"]
    assert "vft" in t.caption
    shown = {r[0]: r for r in t.rows}
    assert set(shown) == set(res.params)
    for name, value in res.params.items():
        assert _close(shown[name][1], value)
        assert _close(shown[name][2], res.stderr[name])
        assert shown[name][3] == laws.LAWS["vft"].units[name]
    assert any(f"{res.ndata} points" in n for n in t.notes)


def test_fixed_parameter_and_comparison_rows(vft_data):
    u, tau, sigma = vft_data
    res = fit.fit_law(u, tau, "vft", sigma=sigma, fixed={"upsilon0": 0.5e-3})
    assert {r[0]: r[2] for r in _Table(res._repr_html_()).rows}["upsilon0"] == "fixed"
    comp = fit.compare_laws(u, tau, laws=("vft", "arrhenius", "vft_p"), sigma=sigma)
    t = _Table(comp._repr_html_())
    assert [r[0] for r in t.rows] == [r.law for r in comp.table]
    for cells, row in zip(t.rows, comp.table, strict=True):
        assert int(cells[1]) == row.nvarys
        assert _close(cells[4], row.delta_aicc) and _close(cells[5], row.weight)
    assert comp.best in t.caption and comp.verdict in t.caption


def test_collapse_and_compaction_add_their_own_rows():
    rng = np.random.default_rng(3)
    a = np.tile(np.linspace(0.7e-6, 1.1e-6, 8), 3)
    f = np.repeat([30.0, 60.0, 113.0], 8)
    tau = np.exp(math.log(1e-3) + 1.5e-3 / (np.sqrt(a) - 0.5e-3) + rng.normal(0, 0.05, a.size))
    coll = fit.collapse(a, f, tau, sigma=0.05, law="vft")
    shown = {r[0]: r for r in _Table(coll._repr_html_()).rows}
    assert _close(shown["mu/lambda"][1], coll.mu_over_lambda)
    assert _close(shown["mu/lambda"][2], coll.mu_over_lambda_stderr)
    assert _close(shown["AICc(Gamma) - AICc(Upsilon)"][1], coll.delta_aicc)
    # the law at each frequency, against Upsilon and against Gamma = a_s (2 pi f_s)^2 / g
    for variable, to_x in (("upsilon", lambda a, fs: np.sqrt(a)),
                           ("gamma", lambda a, fs: a * (2 * np.pi * fs) ** 2 / 9.81)):
        curves = plots.fit_curves(coll.fit_gamma, "law", variable=variable)
        assert [c[3]["group"] for c in curves] == [30.0, 60.0, 113.0]
        for _, xs, ts, style in curves:
            a_grid = np.geomspace(a.min(), a.max(), 100)
            np.testing.assert_allclose(xs, to_x(a_grid, style["group"]), rtol=1e-12)
            ln = coll.fit_gamma.predict(np.column_stack([a_grid, np.full(100, style["group"])]))
            np.testing.assert_allclose(np.log(ts), ln, rtol=1e-12)
    # KWW compaction rho(t) = rho_inf - (rho_inf - rho_0) exp(-(t/tau)^beta), written here
    t = np.geomspace(1, 1e4, 40)
    rho = 0.64 - 0.06 * np.exp(-(t / 300.0) ** 0.6) + rng.normal(0, 5e-4, t.size)
    comp = fit.fit_compaction(t, rho, "kww", sigma=5e-4)
    shown = {r[0]: r for r in _Table(comp._repr_html_()).rows}
    for name, value in comp.derived.items():
        assert _close(shown[name][1], value) and _close(shown[name][2], comp.derived_stderr[name])


@pytest.fixture(scope="module")
def summary():
    """A random walk with Gaussian jumps at Poisson times, written here (not granex.simulate)."""
    rng = np.random.default_rng(11)
    n, rate = 40_000, 100.0
    steps = np.where(rng.random(n) < 2.0 / rate, rng.normal(0, 1e-3, n), 0.0)
    theta = np.cumsum(steps) + rng.normal(0, 2e-6, n)
    return analysis.summarize(theta, rate, C=100.0, warn=False)


def test_analysis_summary_html_reads_back_its_scalars(summary):
    t = _Table(summary._repr_html_())
    shown = {r[0]: r for r in t.rows}
    scalars = summary.scalars()
    assert set(shown) == {k for k in scalars if not k.endswith("_stderr")}
    for name, (value, unit, _) in scalars.items():
        if name.endswith("_stderr"):
            assert _close(shown[name.removesuffix("_stderr")][2], value)
        else:
            assert _close(shown[name][1], value) and shown[name][3] == unit
    assert str(summary.n_samples) in t.caption


def test_text_is_escaped(summary):
    bad = dataclasses.replace(summary, calibration="<script>alert(1)</script> & co")
    text = bad._repr_html_()
    assert "<script>" not in text
    assert "&lt;script&gt;alert(1)&lt;/script&gt; &amp; co" in text
    assert any("<script>alert(1)</script> & co" in n for n in _Table(text).notes)


def test_analysis_plot_draws_the_summary_spectrum_and_structure(summary):
    fig, (a1, a2) = summary.plot()
    psd = summary.spectrum.psd[(summary.spectrum.f > 0) & (summary.spectrum.psd > 0)]
    np.testing.assert_allclose(a1.lines[0].get_ydata(), psd * 1e6, rtol=1e-12)
    d = summary.diffusion
    fitted = a2.lines[1]
    x = fitted.get_xdata()
    np.testing.assert_allclose(fitted.get_ydata(), (d.offset + 2 * d.D * x) * 1e6, rtol=1e-12)
    assert a1.get_xlabel() == "frequency f [Hz]" and "[s]" in a2.get_xlabel()
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_fit_and_comparison_plots_draw_the_data_and_the_laws(vft_data):
    import matplotlib.pyplot as plt

    u, tau, sigma = vft_data
    res = fit.fit_law(u, tau, "vft", sigma=sigma)
    fig, ax = res.plot()
    np.testing.assert_allclose(ax.containers[0].lines[0].get_ydata(), tau, rtol=1e-12)
    line = ax.lines[-1]
    expected = math.log(res.params["A"]) + res.params["B"] / (line.get_xdata()
                                                              - res.params["upsilon0"])
    np.testing.assert_allclose(np.log(line.get_ydata()), expected, rtol=1e-9)
    assert ax.get_ylabel() == r"$\tau_x$ [s]"
    comp = fit.compare_laws(u, tau, laws=("vft", "arrhenius"), sigma=sigma)
    fig2, ax2 = comp.plot()
    labels = [ln.get_label() for ln in ax2.lines]
    assert {"vft fit", "arrhenius fit"} <= set(labels)
    best = ax2.lines[labels.index(f"{comp.best} fit")]
    assert best.get_color() == "black" and best.get_linewidth() > 2
    plt.close(fig)
    plt.close(fig2)


def test_import_granex_pulls_in_no_matplotlib_and_the_core_reaches_plots_only_by_draw():
    code = ("import sys, granex, granex.fit, granex.analysis; "
            "print('matplotlib' in sys.modules, 'granex.plots' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.split() == ["False", "False"]
    core = [p for p in SRC.rglob("*.py")
            if p.relative_to(SRC).parts[0] not in ("workflows", "cli", "sweep", "plots.py")]
    named = [p.relative_to(SRC).as_posix() for p in core if '"granex.plots"' in p.read_text()]
    assert named == ["_repr.py"]


def test_png_reads_on_a_laptop(tmp_path):
    """A default figure is saved at 160 dpi: 800 x 576 px (the PNG header's size), + SVG."""
    import struct

    fig, _ = plots.plot_spectrum(np.geomspace(0.1, 10, 20), np.geomspace(1, 1e-4, 20))
    png, svg = plots.save_figure(fig, tmp_path / "f")
    width, height = struct.unpack(">II", png.read_bytes()[16:24])
    assert (width, height) == (800, 576) and svg.suffix == ".svg"


def test_sweep_summary_html_shows_its_counts_escaped():
    from granex.sweep import SweepSummary

    s = SweepSummary(total=12, done=9, failed=1, skipped=2, lost=0, store="/x/<s>",
                     failures=[("a_s=1e-07", "ValueError: <bad> & worse")])
    t = _Table(s._repr_html_())
    assert {r[0]: int(r[1]) for r in t.rows} == {"total": 12, "done": 9, "failed": 1,
                                                 "skipped": 2, "lost": 0}
    assert "/x/<s>" in t.caption and "ValueError: <bad> & worse" in t.notes[0]
    assert "<bad>" not in s._repr_html_()
