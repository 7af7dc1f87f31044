"""``granex model`` (granex.workflows.model_curves), run as a user runs it."""

from __future__ import annotations

import json
import math

import pytest


def test_model_curves_match_the_model(run_cli, listing, tmp_path):
    from granex import model

    out = tmp_path / "mod"
    res = run_cli("model", "-f", "60Hz,113Hz", "--points", "50", "--out", str(out))
    assert res.exit_code == 0, res.output
    assert listing(out) == [".granex-output", "model.json",
                          "model_curves.csv", "model_frequencies.png",
                          "model_frequencies.svg", "model_methods.png", "model_methods.svg",
                          "report.html"]
    table = (out / "model_curves.csv").read_text().splitlines()
    header = table[0].split(",")
    rows = [dict(zip(header, line.split(","), strict=True)) for line in table[1:]]
    assert len(rows) == 100
    m = model.default_material()
    for row in rows[::7]:
        a, f = float(row["a_s"]), float(row["f_s"])
        assert row["regime"] == str(m.regime(a, f))
        exact = float(row["ln_tau_exact"])
        expected = float(m.log_tau(a, f)) if row["regime"] != "fluid" else exact
        if math.isinf(expected):
            assert math.isinf(exact)
        else:
            assert exact == pytest.approx(expected, rel=1e-12)
    rec = json.loads((out / "model.json").read_text())
    A, B, u0 = m.vft_parameters(113.0)
    assert rec["vft_parameters"]["A"] == pytest.approx(A, rel=1e-12)
    assert rec["vft_parameters"]["upsilon0"] == pytest.approx(u0, rel=1e-12)
    assert "A = " in res.output


def test_model_with_a_stretched_parent(run_cli, tmp_path):
    res = run_cli("model", "--parent", "stretched_exponential", "--beta", "0.95", "-f", "113Hz",
                  "--out", str(tmp_path / "se"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "se" / "model.json").read_text())
    assert rec["material"]["parent"] == "stretched_exponential"
    assert rec["material"]["parent_beta"] == 0.95


def test_the_methods_figure_spans_the_papers_range(tmp_path):
    """The paper's Fig. 1b range fills most of the methods plot (it was a fifth of it)."""
    from granex import laws, model
    from granex.workflows.model_curves import model_curves

    _, _, figs = model_curves(model.default_material(), (30.0, 113.0), points=60)
    lo, hi = laws.PAPER_FIG1B_UPSILON_RANGE
    for stem in ("model_methods", "model_frequencies"):
        ax = figs[stem].axes[0]
        x0, x1 = ax.get_xlim()
        assert x0 <= lo and hi <= x1
        assert (hi - lo) / (x1 - x0) > 0.6, (stem, x0, x1)
        assert any(p.get_label() == "paper's Fig. 1b range" for p in ax.patches)
    import matplotlib.pyplot as plt

    plt.close("all")


def test_model_page_shows_the_record_and_a_true_caption(run_cli, copy_data, tmp_path):
    """report.html of ``granex model``: the template's tables read back against model.json,
    the by-frequency caption's spread against the CSV's curves, rebuilt by ``granex report``."""
    import re

    import numpy as np

    from granex.workflows import report as rep

    def table(text, table_id):
        body = text.split(f'<table id="{table_id}">', 1)[1].split("</table>", 1)[0]
        return {cells[0]: cells[1:] for cells in (
            re.findall(r"<td[^>]*>(.*?)</td>", row) for row in body.split("<tr>")) if cells}

    # the paper material (one attempt per cycle: tau depends on f_s) and the default one
    for material, out in ((str(copy_data("example_material.toml", tmp_path)), tmp_path / "cycle"),
                          (None, tmp_path / "fixed")):
        res = run_cli("model", "-f", "60Hz,113Hz", "--points", "40", "--out", str(out),
                      *(("--material", material) if material else ()))
        assert res.exit_code == 0, res.output
        rec = json.loads((out / "model.json").read_text())
        text = (out / "report.html").read_text(encoding="utf-8")
        assert all(f'id="{a}"' in text for a in ("material", "paper-form", "figures"))
        mat = table(text, "model-material")
        assert float(mat["elastic threshold a0"][0]) == pytest.approx(rec["material"]["a0"],
                                                                      rel=6e-4)
        form = table(text, "model-paper-form")
        assert float(form["113 Hz"][0]) == pytest.approx(
            rec["vft_parameters_by_frequency"]["113"]["A"], rel=6e-4)
        # the spread, from the CSV (not from the record)
        rows = [line.split(",") for line in (out / "model_curves.csv").read_text().splitlines()]
        head = rows[0]
        cols = {k: np.array([r[head.index(k)] for r in rows[1:]], dtype=float)
                for k in ("f_s", "ln_tau_exact")}
        c = np.array([cols["ln_tau_exact"][cols["f_s"] == f] for f in (60.0, 113.0)])
        ok = np.isfinite(c).all(axis=0)
        spread = float(np.ptp(c[:, ok], axis=0).max())
        assert rec["frequency_spread"] == pytest.approx(spread, rel=1e-9, abs=1e-12)
        assert ("they coincide" in text) == (spread < 0.01)
        assert text.count('src="data:image/png;base64,') == 2
        (out / "report.html").unlink()
        rep.write_report(out)
        assert (out / "report.html").read_text(encoding="utf-8") == text


def test_model_curves_display_and_plot_their_numbers():
    """``ModelCurves``: its HTML reads back the record, ``.plot()`` draws the table's curves."""
    import re

    import matplotlib.pyplot as plt
    import numpy as np

    from granex import model, plots
    from granex.workflows.model_curves import model_curves

    plots.use_file_backend()
    m = model.default_material()
    curves = model_curves(m, (60.0, 113.0), points=40)
    text = curves._repr_html_()
    rows = [re.findall(r"<td>(.*?)</td>", r) for r in text.split("<tr>")[2:]]
    A, B, u0 = m.vft_parameters(113.0)
    assert rows[1][0] == "113 Hz" and float(rows[1][1]) == pytest.approx(A, rel=6e-4)
    assert float(rows[1][3]) == pytest.approx(u0, rel=6e-4)
    fig, ax = curves.plot(which="frequencies")
    table = curves.table
    f = np.asarray(table["f_s"])
    for line, freq in zip(ax.lines, (60.0, 113.0), strict=True):
        lt = np.asarray(table["ln_tau_exact"])[f == freq]
        u = np.asarray(table["upsilon"])[f == freq]
        keep = np.isfinite(lt) & (lt <= math.log(1e12))
        np.testing.assert_allclose(line.get_xdata(), u[keep])
        np.testing.assert_allclose(np.log(line.get_ydata()), lt[keep], rtol=1e-12)
    rec, _, figs = curves  # unpacks as before
    assert rec is curves.record and set(figs) == {"model_methods", "model_frequencies"}
    plt.close("all")
