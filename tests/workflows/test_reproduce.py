"""``granex reproduce --quick``: every file, report tables = summary.json, truth recovered."""

from __future__ import annotations

import html.parser
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from scipy import stats

from granex import cli, io, laws, units
from granex.workflows import reproduce as rep
from granex.workflows.page import LAW_PARAMETERS, fmt

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def results(quick_results):
    return quick_results


def test_every_listed_file_and_nothing_else(results):
    out, summary, output = results
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted([*rep.FILES, io.OUTPUT_MARKER])
    assert sorted(summary["files"]) == sorted(rep.FILES)
    for name in names:
        assert (out / name).stat().st_size > 0, name
    assert [p.name for p in out.parent.iterdir()] == ["granex-results"]  # no temporaries
    assert f"wrote {len(rep.FILES)} files" in output


def test_data_files_hold_the_summary_numbers(results):
    out, summary, _ = results
    pts = summary["synthetic"]["points"]
    import csv

    import xarray as xr

    with open(out / "synthetic_points.csv", newline="") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    assert [r["regime"] for r in rows] == [p["regime"] for p in pts]
    np.testing.assert_allclose([float(r["tau_true"]) for r in rows],
                               [p["tau_true"] for p in pts], rtol=1e-15, atol=0)

    ds = xr.load_dataset(out / "synthetic.nc")
    np.testing.assert_allclose(ds["tau_noise"].values, [p["tau_noise"] for p in pts],
                               rtol=1e-15, atol=0)
    np.testing.assert_allclose(ds["a_s"].values, [p["a_s"] for p in pts], rtol=1e-15, atol=0)
    assert ds["tau_true"].attrs["units"] == "s"
    theta = io.read_series(out / "fig1a_series.nc")
    assert theta.attrs["sample_rate"] == pytest.approx(113.0, rel=1e-12)
    paper = io.read_table(out / "paper_curve.csv")
    np.testing.assert_allclose(paper["ln_tau_paper"],
                               laws.vft_p(paper["upsilon"], **laws.PAPER_FIG1B), rtol=1e-13)


class _Tables(html.parser.HTMLParser):
    """Collect the text of every cell of every <table id=...>."""

    def __init__(self):
        super().__init__()
        self.tables: dict[str, list[list[str]]] = {}
        self._id = None
        self._row = None
        self._cell = None
        self.images = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._id = a.get("id")
            self.tables[self._id] = []
        elif tag == "tr" and self._id is not None:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = ""
        elif tag == "img" and a.get("src", "").startswith("data:image/png;base64,"):
            self.images += 1

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append(self._cell)
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.tables[self._id].append(self._row)
            self._row = None
        elif tag == "table":
            self._id = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data


def _parse(path):
    p = _Tables()
    p.feed(path.read_text(encoding="utf-8"))
    return p


def test_report_tables_hold_the_json_numbers(results):
    out, summary, _ = results
    page = _parse(out / "report.html")
    assert page.images == len(rep.FIGURES)   # every figure inline, nothing fetched
    assert "http" not in (out / "report.html").read_text().split("<body>")[1].split(
        "D'Anna")[0]

    def rows(table_id):
        return page.tables[table_id][1:]

    # the paper's parameters and Upsilon0 as a displacement
    cells = {r[0]: r[1] for r in rows("paper-parameters")}
    assert cells["A [s]"] == fmt(summary["paper"]["parameters"]["A"])
    assert cells["a0 = Υ₀² [nm]"] == fmt(summary["paper"]["upsilon0_displacement_nm"])
    # the synthetic points, cell by cell
    pts = summary["synthetic"]["points"]
    body = rows("synthetic-points")
    assert len(body) == len(pts)
    # a frequency the paper record's Gamma = 1 rows mark unstated is flagged "assumed"
    stated = {r["f_s"]: r.get("stated") for r in summary["paper"].get("gamma1", [])}
    for row, pt in zip(body, pts, strict=True):
        f_s = fmt(pt["f_s"]) + (" assumed" if stated.get(pt["f_s"]) is False else "")
        assert row[0] == f_s and row[7] == fmt(pt["tau_true"])
        assert row[8] == fmt(pt["tau_noise"]) and row[9] == fmt(pt["sigma_ln_tau"])
    # the law fits: value, error, truth for every parameter, in order
    def label(law, name):  # the parameter's symbol and unit, as the page names it
        unit = LAW_PARAMETERS[law][name]
        sym = "Υ₀" if name == "upsilon0" else name
        return f"{sym} [{unit}]" if unit else sym

    def stderr(p):  # "fixed" for a held parameter; a parameter at a bound is flagged
        if p["fixed"]:
            return "fixed"
        return fmt(p["stderr"]) + (" at a bound" if p["at_bound"] else "")

    expected = [[f["law"], label(f["law"], name), fmt(p["value"]), stderr(p),
                 fmt(p.get("truth")), fmt(p.get("z"))]
                for f in summary["synthetic"]["law_fits"] for name, p in f["params"].items()]
    assert rows("synthetic-law-params") == expected
    ranking = rows("synthetic-ranking")
    assert [r[0] for r in ranking] == [f["law"] for f in summary["synthetic"]["law_fits"]]
    assert [r[4] for r in ranking] == [fmt(f["aicc"]) for f in summary["synthetic"]["law_fits"]]
    col = summary["synthetic"]["collapse"]["params"]
    greek = {"lambda": "λ", "mu": "μ", "kappa": "κ", "mu/lambda": "μ/λ"}
    assert rows("collapse-params") == [[greek[k], fmt(v["value"]),
                                        "fixed" if v.get("fixed") else fmt(v["stderr"]),
                                        fmt(v.get("truth")), fmt(v.get("z"))]
                                       for k, v in col.items()]
    assert "fixed" in [r[2] for r in rows("collapse-params")]   # lambda is held
    # `granex report DIR` rebuilds the same page
    before = (out / "report.html").read_text()
    res = CliRunner().invoke(cli.main, ["report", str(out)], catch_exceptions=False)
    assert res.exit_code == 0
    assert (out / "report.html").read_text() == before


def test_paper_side(results):
    _, summary, _ = results
    paper = summary["paper"]
    assert paper["upsilon0_displacement_nm"] == pytest.approx(1.37e-4**2 * 1e9, rel=1e-12)
    assert paper["upsilon0_displacement_nm"] == pytest.approx(18.8, abs=0.05)
    g113 = next(g for g in paper["gamma1"] if g["f_s"] == 113.0)
    assert g113["a_s"] == pytest.approx(9.81 / (2 * math.pi * 113.0) ** 2, rel=1e-12)
    assert g113["a_s_um"] == pytest.approx(19.5, abs=0.05)
    # the paper states 113 Hz only; the plan's other frequencies are assumptions
    assert g113["stated"] and not any(g["stated"] for g in paper["gamma1"] if g is not g113)
    vft_p = next(f for f in paper["law_fits"] if f["law"] == "vft_p")
    for name, value in laws.PAPER_FIG1B.items():
        assert vft_p["params"][name]["value"] == pytest.approx(value, rel=1e-6)
    assert paper["best"] == "vft_p"
    # the competitors stay within a few tenths in ln tau of the paper's curve
    rms = {f["law"]: f["rms"] for f in paper["law_fits"]}
    assert rms["vft"] < 0.05 and rms["sqrt_vft"] < 0.05 and rms["arrhenius"] < 0.5


def test_paper_discrimination(results):
    from granex import fit

    out, summary, output = results
    disc = summary["paper"]["discrimination"]
    rows = {r["law"]: r for r in disc["laws"]}
    p = laws.PAPER_FIG1B
    # the lowest end is where the paper's law reaches tau_max
    assert math.exp(laws.vft_p(disc["upsilon_min"], **p)) <= disc["tau_max"]
    assert math.exp(laws.vft_p(disc["upsilon_min"] - disc["point_spacing"], **p)) > \
        disc["tau_max"]
    # 10 % errors: Arrhenius is told apart on the paper's own range, VFT and sqrt-VFT never
    assert rows["arrhenius"]["delta_aic_paper_range"] > fit.DECISIVE
    for name in ("vft", "sqrt_vft"):
        assert rows[name]["decisive_below_upsilon"] is None
        assert rows[name]["delta_aic_full_range"] < 2
    # independent check of the 1/noise^2 scaling: with the error bar it names, the full
    # measurable range gives delta-AIC = 10
    lo, hi = laws.PAPER_FIG1B_UPSILON_RANGE
    grid = np.arange(hi, disc["upsilon_min"] - 0.5 * disc["point_spacing"],
                     -disc["point_spacing"])[::-1]
    for name in ("vft", "sqrt_vft"):
        d = fit.discrimination("vft_p", p, name, grid,
                               rows[name]["noise_for_decisive_full_range"], vary="lower")
        assert d.delta_aic[-1] == pytest.approx(fit.DECISIVE, rel=1e-3)
    # the report shows the same numbers
    page = _parse(out / "report.html")
    body = page.tables["paper-discrimination"][1:]
    assert [[r[0], r[1], r[5]] for r in body] == [
        [r["law"], fmt(r["delta_aic_paper_range"]), fmt(r["noise_for_decisive_full_range"])]
        for r in disc["laws"]]
    assert "paper's open question" in output


def test_series_recover_the_ground_truth(results):
    from granex import model

    _, summary, _ = results
    m = model.default_material()
    pts = summary["synthetic"]["points"]
    assert all(p["regime"] == "extreme" and p["gamma"] < 1 for p in pts)
    assert min(p["n_fractures"] for p in pts) >= 500
    # tau_x from the noise level: z = (ln tau_recovered - ln tau_true) / its error,
    # chi-square with one degree of freedom per series
    z = np.array([p["z_tau"] for p in pts])
    assert float(np.sum(z**2)) < stats.chi2.ppf(0.999, z.size), z
    # tau_x from D: unbiased (t-test on the residuals; the batch-means error of D alone is
    # not used here, it scatters too much with ~20 blocks to calibrate a chi-square)
    r = np.log([p["tau_D"] / p["tau_true"] for p in pts])
    t = r.mean() / (r.std(ddof=1) / math.sqrt(r.size))
    assert abs(t) < stats.t.ppf(0.9995, r.size - 1), r
    assert float(np.sqrt(np.mean(r**2))) < 0.15
    slopes = np.array([(p["slope"] - 2) / p["slope_err"] for p in pts])
    assert float(np.sum(slopes**2)) < stats.chi2.ppf(0.999, slopes.size)
    taus = [p["tau_true"] for p in pts if p["f_s"] == 113.0]
    assert max(taus) / min(taus) > 50   # the recovered tau_x span the figure's decades
    for p in pts:
        assert p["tau_true"] == pytest.approx(float(m.tau(p["a_s"], p["f_s"])), rel=1e-12)
        assert p["gamma"] == pytest.approx(float(units.gamma(p["a_s"], p["f_s"])), rel=1e-12)


def test_law_parameters_within_their_errors_of_the_truth(results):
    _, summary, _ = results
    tested = []
    for f in summary["synthetic"]["law_fits"]:
        # vft_p has 4 parameters on 7 amplitudes: A and p trade off and its linearised
        # errors are not meaningful; a law the data reject (p of chi-square < 0.001) has no
        # meaningful errors either
        if f["law"] == "vft_p" or f["at_bounds"] or f["p_fit"] < 1e-3:
            continue
        tested.append(f["law"])
        assert f["p_joint"] > 1e-3, f          # whole parameter vector, chi-square
        for name, p in f["params"].items():
            assert p["z"] < 3.5, (f["law"], name, p)
    assert {"vft", "sqrt_vft"} <= set(tested)


def test_collapse_on_upsilon_not_gamma(results):
    _, summary, _ = results
    col = summary["synthetic"]["collapse"]
    for name in ("mu", "kappa", "mu/lambda"):
        p = col["params"][name]
        assert abs(p["value"] - p["truth"]) < 3 * p["stderr"], (name, p)
    assert col["params"]["mu"]["truth"] == pytest.approx(0.0, abs=1e-3)
    # the default material's attempt time is fixed: tau itself collapses, kappa = 0
    assert col["params"]["kappa"]["truth"] == pytest.approx(0.0, abs=1e-3)
    q = col["quality"]
    assert q["Gamma (mu/lambda = 2)"] > 3 * q["Upsilon (mu/lambda = 0)"]
    assert col["delta_aicc_gamma_minus_upsilon"] > 10


def test_fracture_probability_exact_vs_asymptotic(results):
    from granex import model

    _, summary, _ = results
    m = model.paper_material()  # the paper's asymptotics belong to its Gaussian reading
    for row in summary["fracture"]["samples"]:
        a = row["upsilon"] ** 2
        assert row["log10_exact"] == pytest.approx(
            float(m.log_fracture_probability(a)) / math.log(10), rel=1e-12)
    # n = 3: the asymptotic forms overstate the far tail by tens of decades
    far = summary["fracture"]["samples"][0]
    assert far["log10_gumbel"] - far["log10_exact"] > 10


def test_a_failed_run_leaves_nothing(tmp_path, monkeypatch):
    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(io, "write_netcdf", fail)
    out = tmp_path / "res"
    res = CliRunner().invoke(cli.main, ["reproduce", "--quick", "--out", str(out)])
    assert res.exit_code == 2
    # one line naming the problem and what to do (the OSError's wording is granex.errors')
    assert res.stderr.strip() == ("granex: error: writing failed: no space is left on the "
                                  "device; free space there, or write elsewhere")
    assert list(tmp_path.iterdir()) == []


def test_granex_fit_loads_its_own_synthetic_points(results, tmp_path):
    # issue 12: the extra columns of synthetic_points.csv (text, truth, diagnostics) are
    # ignored; the measured tau (tau_noise) with its sigma_ln_tau is what gets fitted
    from granex import fit

    out, summary, _ = results
    res = CliRunner().invoke(cli.main, ["fit", str(out / "synthetic_points.csv"), "--laws",
                                        "vft,arrhenius", "--out", str(tmp_path / "f")],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "f" / "fit.json").read_text())
    assert rec["columns"]["tau"] == "tau_noise"
    assert rec["columns"]["sigma_ln_tau"] == "sigma_ln_tau"
    assert "regime" in rec["ignored_columns"] and "tau_true" in rec["ignored_columns"]
    pts = summary["synthetic"]["points"]
    assert rec["n_points"] == len(pts)
    ref = fit.compare_laws(np.sqrt([p["a_s"] for p in pts]), [p["tau_noise"] for p in pts],
                           laws=("vft", "arrhenius"), sigma=[p["sigma_ln_tau"] for p in pts])
    assert rec["comparison"]["best"] == ref.best
    got = next(f for f in rec["comparison"]["fits"] if f["law"] == ref.best)
    for name, value in ref.fits[ref.best].params.items():
        assert got["params"][name]["value"] == pytest.approx(value, rel=1e-9)


def test_calibration_is_measured_by_a_loss_peak_scan(results):
    # The C the synthetic series are analysed with comes from a simulated susceptibility scan
    # (not from the truth); it agrees with the oscillator model's prediction within its error,
    # and the default material sits at the paper's C by construction.
    out, summary, _ = results
    cal = summary["calibration"]
    assert abs(cal["C"] - cal["C_predicted"]) < 3 * cal["C_stderr"], cal
    assert cal["C_predicted"] == pytest.approx(cal["C_paper"], rel=1e-6)
    assert cal["C_jump"] == pytest.approx(cal["C_paper"], rel=1e-12)
    # the loss peak: omega_p tau = (1 + Delta)^(-1/2), Delta = 0.5 set, fitted from tan(phi)
    f_p = cal["scan"]["drive_frequency"]
    tau_p = 1 / (2 * math.pi * f_p * math.sqrt(1 + cal["delta"]))
    assert abs(cal["tau_peak"] - tau_p) < 3 * cal["tau_peak_stderr"] + 0.01 * tau_p
    assert cal["delta_fitted"] == pytest.approx(cal["delta"], rel=0.05)
    C_rad = cal["C"] * 1e6
    assert all(p["C"] == pytest.approx(C_rad, rel=1e-12) for p in summary["synthetic"]["points"])
    assert "calibration: given" in summary["synthetic"]["analysis"]
    html = (out / "report.html").read_text()
    assert 'id="calibration"' in html and 'id="beyond"' in html and 'id="facts"' in html


def test_beyond_gamma_f_section(results):
    _, summary, output = results
    comp = summary["compaction"]
    d = comp["diffusion_fit"]
    assert d["law"] == "diffusion" and d["params"]["B"]["value"] > 0
    # the inset's law on the synthetic D: D decreases toward small Upsilon
    assert d["ndata"] == len(summary["synthetic"]["points"])
    assert [r["gamma"] for r in comp["runs"]] == [3.0, 6.0]
    assert all(r["gamma"] > comp["gamma_f"] for r in comp["runs"])
    assert {r["best"] for r in comp["runs"]} <= {"kww", "knight_log"}
    assert comp["crossover"]["limit"] in ("rare_events", "gamma_f")
    assert "inset D law" in output


def test_warnings_are_one_list_in_the_json_and_on_stderr(results):
    # the one warning channel: summary.json's list is every part's, each printed on stderr as
    # 'granex: warning: ...', none on stdout as 'WARNING:'
    out, summary, output = results
    parts = sorted({w for part in (*(summary.get(k) for k in ("paper", "synthetic",
                                                               "calibration", "compaction")),
                                   summary["facts"]["degeneracy"])
                    for w in (part or {}).get("warnings", [])})
    assert summary["warnings"] == parts
    for w in parts:
        assert f"granex: warning: {' '.join(w.split())}" in output
    assert "WARNING:" not in output
