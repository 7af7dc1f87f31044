"""granex.plots: each function draws the data it is given and returns (fig, ax)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from granex import plots

plots.use_file_backend()


@pytest.fixture
def ax():
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    yield ax
    plt.close(fig)


def test_series_is_drawn_in_mrad_and_decimated_keeping_extremes(ax):
    t = np.arange(100_000) / 113.0
    theta = np.where(t > 300, 2e-3, 0.0) + 1e-5 * np.sin(t)
    da = xr.DataArray(theta, dims="time", coords={"time": t})
    fig, out = plots.plot_series(da, ax=ax, events=[300.0], max_points=2000)
    assert out is ax and fig is ax.figure
    line = ax.lines[0]
    y = line.get_ydata()
    assert y.size <= 2000
    # min/max decimation keeps the extremes of the trace
    assert y.max() == pytest.approx(theta.max() * 1e3, rel=1e-12)
    assert y.min() == pytest.approx(theta.min() * 1e3, rel=1e-12)
    assert ax.lines[1].get_xdata()[0] == 300.0
    with pytest.raises(ValueError, match="needs time="):
        plots.plot_series(theta)


def test_spectrum_and_structure_factor_lines(ax):
    f = np.linspace(0.1, 10, 100)
    psd = 3e-7 / f**2
    plots.plot_spectrum(f, psd, ax=ax, fit={"level": 3e-7, "slope": 2.0}, band=(0.2, 5))
    data, fitted = ax.lines
    np.testing.assert_allclose(data.get_ydata(), psd * 1e6, rtol=1e-12)
    xf = fitted.get_xdata()
    np.testing.assert_allclose(fitted.get_ydata(), 3e-7 / xf**2 * 1e6, rtol=1e-12)
    assert xf[0] == pytest.approx(0.2) and xf[-1] == pytest.approx(5)
    fig, ax2 = plots.plot_structure_factor(np.arange(50) / 10, 1e-7 + 2e-7 * np.arange(50) / 10,
                                           D=1e-7, offset=1e-7)
    tt = ax2.lines[1].get_xdata()
    np.testing.assert_allclose(ax2.lines[1].get_ydata(), (1e-7 + 2e-7 * tt) * 1e6, rtol=1e-12)
    assert ax2.lines[0].get_xdata()[0] == pytest.approx(0.1)  # lag 0 is not drawn (log axis)


def test_tau_upsilon_groups_errorbars_and_curves(ax):
    u = np.array([1e-3, 2e-3, 1e-3, 2e-3])
    tau = np.array([10.0, 1.0, 20.0, 2.0])
    sig = np.array([0.1, 0.2, 0.1, 0.2])
    groups = np.array([113.0, 113.0, 30.0, 30.0])
    plots.plot_tau_upsilon(u, tau, ax=ax, sigma=sig, groups=groups,
                           curves=[("law", u[:2], tau[:2])], upsilon0=5e-4)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "30 Hz" in labels and "113 Hz" in labels and "law" in labels
    assert ax.get_yscale() == "log"
    # the error bars are tau * exp(+-sigma)
    caps = [c for c in ax.collections if c.get_segments()]
    seg = np.array(caps[0].get_segments()[0])
    lo, hi = sorted(seg[:, 1])
    assert lo == pytest.approx(20.0 * np.exp(-0.1), rel=1e-12)
    assert hi == pytest.approx(20.0 * np.exp(0.1), rel=1e-12)


def test_vft_linearised_is_a_line_for_a_vft_law(ax):
    from granex import laws

    u = np.linspace(4e-4, 2e-3, 30)
    tau = np.exp(laws.vft(u, A=1e-3, B=5e-3, upsilon0=2e-4))
    grid = np.linspace(1e-4, 2e-3, 50)  # points below upsilon0 are left out
    plots.plot_vft_linearised(u, tau, 2e-4, ax=ax,
                              curves=[("vft", grid, np.exp(laws.vft(grid, A=1e-3, B=5e-3,
                                                                    upsilon0=2e-4)))])
    line = ax.lines[-1]
    x, y = line.get_xdata(), line.get_ydata()
    assert np.all(x > 0)
    slope, icpt = np.polyfit(x, y, 1)
    assert slope == pytest.approx(5e-3, rel=1e-9)
    assert icpt == pytest.approx(np.log(1e-3), rel=1e-9)


def test_fracture_probability_in_log10_leaves_out_minus_inf(ax):
    x = np.linspace(0, 1, 5)
    lp = np.array([-np.inf, -2.0, -1.0, 0.0, 0.5])
    plots.plot_fracture_probability(x, {"exact": lp}, ax=ax)
    line = ax.lines[0]
    np.testing.assert_allclose(line.get_ydata(), lp[1:] / np.log(10), rtol=1e-12)


def test_collapse_axes(ax):
    a = np.array([1e-6, 2e-6, 1e-6, 2e-6])
    f = np.array([30.0, 30.0, 113.0, 113.0])
    tau = np.array([3.0, 1.0, 1.0, 0.3])
    plots.plot_collapse(a, f, tau, ax=ax, variable="gamma")
    xs = np.concatenate([ln.get_xdata() for ln in ax.lines])
    expected = a * (2 * np.pi * f) ** 2 / 9.81
    np.testing.assert_allclose(np.sort(xs), np.sort(expected), rtol=1e-12)
    assert ax.get_xscale() == "log"
    with pytest.raises(ValueError, match="variable must be"):
        plots.plot_collapse(a, f, tau, variable="acceleration")


def test_model_curves_shade_regimes_and_clip(ax):
    u = np.linspace(0, 1, 11)
    lt = np.array([np.inf, np.inf, 80.0, 10.0, 5.0, 3.0, 2.0, 1.0, 0.5, 0.2, 0.1])
    reg = np.array(["elastic"] * 2 + ["extreme"] * 7 + ["fluid"] * 2)
    plots.plot_model_curves(u, {"exact": lt}, ax=ax, regimes=reg, tau_max=1e12)
    np.testing.assert_allclose(ax.lines[0].get_ydata(), np.exp(lt[3:]), rtol=1e-12)
    assert len(ax.patches) == 2


def test_save_figure_writes_png_and_svg_atomically(tmp_path):
    fig, ax = plots.plot_fracture_probability([0, 1], {"a": [-1.0, -2.0]})
    paths = plots.save_figure(fig, tmp_path / "fp")
    assert [p.name for p in paths] == ["fp.png", "fp.svg"]
    assert (tmp_path / "fp.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in (tmp_path / "fp.svg").read_bytes()[:500]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fp.png", "fp.svg"]


def test_a_group_and_its_curve_share_one_colour_and_the_best_fit_is_on_top(ax):
    from matplotlib.colors import to_rgba

    u = np.array([1e-3, 2e-3, 1e-3, 2e-3])
    tau = np.array([10.0, 1.0, 20.0, 2.0])
    groups = np.array([113.0, 113.0, 30.0, 30.0])
    plots.plot_tau_upsilon(u, tau, ax=ax, groups=groups,
                           curves=[("model 30", u[2:], tau[2:], {"group": 30.0}),
                                   ("model 113", u[:2], tau[:2], {"group": 113.0}),
                                   ("best", u[:2], tau[:2], {"highlight": True})])
    by_label = {ln.get_label(): ln for ln in ax.lines}
    for g, curve in (("30 Hz", "model 30"), ("113 Hz", "model 113")):
        assert to_rgba(by_label[g].get_color()) == to_rgba(by_label[curve].get_color())
    assert to_rgba(by_label["30 Hz"].get_color()) != to_rgba(by_label["113 Hz"].get_color())
    best = by_label["best"]
    assert to_rgba(best.get_color()) == to_rgba("black") and best.get_linewidth() > 2
    assert best.get_zorder() > max(ln.get_zorder() for ln in ax.lines if ln is not best)


def test_upsilon_axes_have_a_unit_and_no_offset_label(ax):
    u = np.linspace(5e-4, 2e-3, 5)
    fig, _ = plots.plot_tau_upsilon(u, np.exp(1 / u / 1e3), ax=ax)
    fig.canvas.draw()
    assert "10^{-3}" in ax.get_xlabel() and r"\Upsilon" in ax.get_xlabel()
    assert ax.xaxis.get_offset_text().get_text() == ""
    fmt = ax.xaxis.get_major_formatter()
    assert fmt(1.5e-3, 0) == "1.5" and fmt(5e-4, 0) == "0.5"
    # the data stay in m^1/2
    np.testing.assert_allclose(ax.lines[0].get_xdata(), u, rtol=0, atol=0)


def test_the_spectrum_marks_where_the_level_is_read_and_the_line_names_its_offset(ax):
    f = np.linspace(0.1, 10, 100)
    plots.plot_spectrum(f, 3e-7 / f**2, ax=ax, fit={"level": 3e-7, "slope": 2.0},
                        band=(0.2, 5), read_at=(0.7, 3e-7 / 0.49))
    mark = next(ln for ln in ax.lines if "read at" in ln.get_label())
    assert mark.get_xdata()[0] == 0.7
    assert mark.get_ydata()[0] == pytest.approx(3e-7 / 0.49 * 1e6, rel=1e-12)
    assert "f = 0.7 Hz" in mark.get_label()
    fig, ax2 = plots.plot_structure_factor(np.arange(50) / 10, 1e-7 + 2e-7 * np.arange(50) / 10,
                                           D=1e-7, offset=1e-7)
    assert ax2.lines[1].get_label().startswith(r"offset + $2D\tau$")


def test_the_same_figure_gives_the_same_svg_bytes(tmp_path):
    """Same seed, same bytes: matplotlib salts SVG ids at random unless svg.hashsalt is set."""
    svgs = []
    for run in ("a", "b"):
        fig, _ = plots.plot_fracture_probability([0.0, 1.0], {"exact": [-1.0, -2.0]})
        (tmp_path / run).mkdir()
        plots.save_figure(fig, tmp_path / run / "f")
        svgs.append((tmp_path / run / "f.svg").read_bytes())
    assert b"clip-path" in svgs[0] and svgs[0] == svgs[1]
