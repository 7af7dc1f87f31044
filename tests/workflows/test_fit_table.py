"""``granex fit`` (granex.workflows.fit_table), run as a user runs it."""

from __future__ import annotations

import json

import numpy as np
import pytest


@pytest.mark.slow
def test_fit_the_shipped_tau_table(run_cli, copy_data, listing, tmp_path):
    from granex import fit

    table = copy_data("example_tau.csv", tmp_path)
    res = run_cli("fit", str(table), "--fit-kappa")
    assert res.exit_code == 0, res.output
    out = tmp_path / "example_tau-fit"
    assert listing(out) == [".granex-output", "collapse_gamma.png", "collapse_gamma.svg",
                          "collapse_upsilon.png", "collapse_upsilon.svg", "fit.json",
                          "fits_by_frequency.png", "fits_by_frequency.svg", "report.html",
                          "tau_upsilon.png", "tau_upsilon.svg"]
    rec = json.loads((out / "fit.json").read_text())
    raw = np.loadtxt(table, delimiter=",", comments="#", skiprows=3)
    a_s, f_s, tau, tau_err = raw.T
    ref = fit.compare_laws(np.sqrt(a_s), tau, sigma=tau_err / tau)
    assert rec["comparison"]["best"] == ref.best
    assert rec["comparison"]["verdict"] == ref.verdict
    best = next(f for f in rec["comparison"]["fits"] if f["law"] == ref.best)
    for name, value in ref.fits[ref.best].params.items():
        assert best["params"][name]["value"] == pytest.approx(value, rel=1e-9)
    # the shipped table comes from the paper material: tau ~ 1/f_s at fixed a_s, and the
    # collapse finds the amplitude (mu = 0) and kappa = 1 within 3 standard errors
    col = rec["collapse"]
    assert abs(col["mu_over_lambda"]) < 3 * col["mu_over_lambda_stderr"]
    assert abs(col["params"]["kappa"]["value"] - 1) < 3 * col["params"]["kappa"]["stderr"]
    assert col["spread_gamma"] > 3 * col["spread_upsilon"]
    assert "best:" in res.output


@pytest.mark.slow
def test_fit_compares_the_laws_at_each_frequency_and_fits_kappa_by_default(run_cli, copy_data,
                                                                          tmp_path):
    from granex import fit

    table = copy_data("example_tau.csv", tmp_path)
    res = run_cli("fit", str(table), "--out", str(tmp_path / "o"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "o" / "fit.json").read_text())
    raw = np.loadtxt(table, delimiter=",", comments="#", skiprows=3)
    a_s, f_s, tau, tau_err = raw.T
    per = rec["comparison_by_frequency"]
    assert [p["f_s"] for p in per] == sorted(set(f_s.tolist()))
    for p in per:
        sel = f_s == p["f_s"]
        ref = fit.compare_laws(np.sqrt(a_s[sel]), tau[sel], sigma=tau_err[sel] / tau[sel])
        assert (p["best"], p["verdict"]) == (ref.best, ref.verdict)
    # at one frequency the exact model's curve is fitted within its 5 % scatter
    assert all(min(f["chisqr"] / (f["ndata"] - len(f["free"])) for f in p["fits"]) < 3
               for p in per)
    assert "kappa" in rec["collapse"]["free"]
    assert abs(rec["collapse"]["params"]["kappa"]["value"] - 1) < 0.2
    assert "f_s = 113 Hz (7 points): best" in res.output
    held = run_cli("fit", str(table), "--no-fit-kappa", "--out", str(tmp_path / "h"))
    assert held.exit_code == 0, held.output
    rec_held = json.loads((tmp_path / "h" / "fit.json").read_text())
    assert "kappa" not in rec_held["collapse"]["free"]


def test_fit_without_frequencies_skips_the_collapse(run_cli, listing, tmp_path):
    p = tmp_path / "u.csv"
    u = np.linspace(5e-4, 1.5e-3, 12)
    from granex import laws

    tau = np.exp(laws.vft(u, A=1e-3, B=4e-3, upsilon0=1.5e-4))
    p.write_text("upsilon,tau\n" + "".join(f"{a:.17g},{b:.17g}\n" for a, b in zip(u, tau,
                                                                          strict=True)))
    res = run_cli("fit", str(p), "--laws", "vft,arrhenius", "--out", str(tmp_path / "o"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert "collapse" not in rec
    vft = next(f for f in rec["comparison"]["fits"] if f["law"] == "vft")
    assert vft["params"]["upsilon0"]["value"] == pytest.approx(1.5e-4, rel=1e-6)
    assert listing(tmp_path / "o") == [".granex-output", "fit.json", "report.html",
                                       "tau_upsilon.png", "tau_upsilon.svg"]


# --------------------------------------------------------------------------- user tables


def _vft_table(n=12, seed=3, noise=0.03):
    """a_s [m], tau [s], sigma_ln_tau of a VFT law (A = 0.0236 s) with seeded log scatter."""
    from granex import laws

    u = np.linspace(5e-4, 1.5e-3, n)
    ln_tau = laws.vft(u, A=0.0236, B=2e-3, upsilon0=2e-4)
    ln_tau = ln_tau + np.random.default_rng(seed).normal(scale=noise, size=n)
    return u**2, np.exp(ln_tau), np.full(n, noise)


def _law(comparison, name):
    return next(f for f in comparison["fits"] if f["law"] == name)


def _table(path, header, columns):
    path.write_text(header + "\n" + "".join(
        ",".join(repr(float(v)) if not isinstance(v, str) else v for v in row) + "\n"
        for row in zip(*columns, strict=True)))
    return path


@pytest.mark.parametrize(
    ("header", "convert"),
    [
        ("a_s [um],tau [ms],sigma_ln_tau", lambda a, t, s: (a * 1e6, t * 1e3, s)),
        ("a_s_um,tau_ms,sigma_ln_tau", lambda a, t, s: (a * 1e6, t * 1e3, s)),
        ("upsilon [m^1/2],tau [s],sigma_ln_tau", lambda a, t, s: (np.sqrt(a), t, s)),
        ("upsilon (mm^1/2),tau (min),sigma_ln_tau",
         lambda a, t, s: (np.sqrt(a * 1e3), t / 60, s)),
        ("a_s [nm],tau [ms],tau_err", lambda a, t, s: (a * 1e9, t * 1e3, s * t * 1e3)),
        ("a_s [nm],tau [ms],tau_err [s]", lambda a, t, s: (a * 1e9, t * 1e3, s * t)),
    ],
)
def test_fit_converts_units_in_the_header(run_cli, tmp_path, header, convert):
    # issue 17 C: 'a_s [um], tau [ms]' gave A = 23.6 instead of 0.0236 s
    a_s, tau, sig = _vft_table()
    si = _table(tmp_path / "si.csv", "a_s,tau,sigma_ln_tau", [a_s, tau, sig])
    lab = _table(tmp_path / "lab.csv", header, list(convert(a_s, tau, sig)))
    res = run_cli("fit", str(si), "--laws", "vft,arrhenius", "--out", str(tmp_path / "a"))
    assert res.exit_code == 0, res.output
    res = run_cli("fit", str(lab), "--laws", "vft,arrhenius", "--out", str(tmp_path / "b"))
    assert res.exit_code == 0, res.output
    a = _law(json.loads((tmp_path / "a" / "fit.json").read_text())["comparison"], "vft")
    b_rec = json.loads((tmp_path / "b" / "fit.json").read_text())
    b = _law(b_rec["comparison"], "vft")
    for name in ("A", "B", "upsilon0"):
        assert b["params"][name]["value"] == pytest.approx(a["params"][name]["value"],
                                                           rel=1e-6), name
    assert b["params"]["A"]["value"] == pytest.approx(0.0236, rel=0.2)
    assert b_rec["columns"]["tau"] == header.split(",")[1]
    assert f"[{b_rec['units']['tau']}]" in res.output


def test_fit_ignores_extra_columns_and_says_which(run_cli, tmp_path):
    a_s, tau, sig = _vft_table()
    n = a_s.size
    p = _table(tmp_path / "x.csv", "run,a_s,note,tau,temperature [K],sigma_ln_tau",
               [[str(k) for k in range(n)], a_s, ["ok"] * n, tau, np.full(n, 293.0), sig])
    res = run_cli("fit", str(p), "--laws", "vft,arrhenius", "--out", str(tmp_path / "o"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert rec["ignored_columns"] == ["run", "note", "temperature [K]"]
    assert "ignored: run, note, temperature [K]" in res.output
    assert rec["n_points"] == n


def test_fit_chooses_columns_and_can_drop_the_errors(cli_error, run_cli, tmp_path):
    from granex import fit

    a_s, tau, sig = _vft_table()
    p = _table(tmp_path / "c.csv", "a_s,tau_fit,tau_true,err",
               [a_s, tau, tau * 2, sig])
    line = cli_error("fit", str(p))
    assert "no 'tau' column" in line and "--tau-column" in line
    res = run_cli("fit", str(p), "--laws", "vft,arrhenius", "--tau-column", "tau_fit",
                  "--error-column", "none", "--out", str(tmp_path / "o"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "o" / "fit.json").read_text())
    ref = fit.compare_laws(np.sqrt(a_s), tau, laws=("vft", "arrhenius"))
    assert _law(rec["comparison"], "vft")["params"]["A"]["value"] == pytest.approx(
        ref.fits["vft"].params["A"], rel=1e-9)
    assert "sigma_ln_tau" not in rec["columns"] and "tau_err" not in rec["columns"]


def test_fit_refuses_a_single_amplitude(cli_error, tmp_path):
    # issue 17 C: rows sharing one a_s reported success with every error infinite
    p = _table(tmp_path / "one.csv", "a_s,f_s,tau", [[1e-6] * 4, [30, 60, 90, 113],
                                                     [4.0, 2.0, 1.3, 1.0]])
    line = cli_error("fit", str(p), "--out", str(tmp_path / "o"))
    assert "every row has the same amplitude" in line
    assert not (tmp_path / "o").exists()


def test_fit_that_fits_nothing_is_not_called_best_silently(run_cli, tmp_path):
    from granex import fit
    from granex.errors import PoorFitWarning

    a_s, tau, _ = _vft_table(noise=0.0)
    wiggle = 0.6 * np.sin(np.arange(a_s.size) * 2.1)   # no law has this shape
    sig = np.full(a_s.size, 0.02)
    bad = _table(tmp_path / "bad.csv", "a_s,tau,sigma_ln_tau", [a_s, tau * np.exp(wiggle), sig])
    res = run_cli("fit", str(bad), "--laws", "vft,arrhenius", "--out", str(tmp_path / "o"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "o" / "fit.json").read_text())
    comp = rec["comparison"]
    ref = fit.compare_laws(np.sqrt(a_s), tau * np.exp(wiggle), laws=("vft", "arrhenius"),
                           sigma=sig)
    best = ref.fits[ref.best]
    p_ref = stats_sf(best.chisqr, best.ndata - best.nvarys)
    assert p_ref < 1e-3
    assert comp["best_fits"] is False and comp["p_best"] == pytest.approx(p_ref, rel=1e-9)
    assert any("no law fits within the error bars" in w["message"] for w in rec["warnings"])
    assert {w["code"] for w in rec["warnings"]} == {"PoorFitWarning"}
    assert [ln for ln in res.stderr.splitlines()
            if ln.startswith("granex: warning: all points: no law fits")]
    assert "PoorFitWarning" not in res.output + res.stderr
    with pytest.warns(PoorFitWarning, match=f"the best, {ref.best}, has chi2/dof"):
        wf_fit_table(bad, ("vft", "arrhenius"), out=tmp_path / "api")
    # the same law with its own scatter fits: no warning
    a_s, tau, sig = _vft_table(noise=0.03)
    good = _table(tmp_path / "good.csv", "a_s,tau,sigma_ln_tau", [a_s, tau, sig])
    res = run_cli("fit", str(good), "--laws", "vft,arrhenius", "--out", str(tmp_path / "g"))
    rec = json.loads((tmp_path / "g" / "fit.json").read_text())
    assert rec["comparison"]["best_fits"] is True and rec["comparison"]["p_best"] > 1e-3
    assert "no law fits" not in res.output


def stats_sf(chisqr, dof):
    from scipy import stats

    return float(stats.chi2.sf(chisqr, dof))


def wf_fit_table(*args, **kwargs):
    from granex.workflows.fit_table import fit_table

    return fit_table(*args, **kwargs)


@pytest.mark.slow
def test_fit_flags_bounds_and_prints_each_frequency_with_its_parameters(run_cli, copy_data,
                                                                        tmp_path):
    table = copy_data("example_tau.csv", tmp_path)
    res = run_cli("fit", str(table), "--out", str(tmp_path / "o"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "o" / "fit.json").read_text())
    lines = res.output.splitlines()
    blocks = [("all points", rec["comparison"])] + [
        (f"f_s = {p['f_s']:g} Hz", p) for p in rec["comparison_by_frequency"]]
    n_bound = 0
    for label, comp in blocks:
        for f in comp["fits"]:
            # the printed line of this law carries every parameter's value
            line = next(ln for ln in lines[lines.index(next(
                ln for ln in lines if ln.startswith(label) or label == "all points")):]
                if ln.startswith(f"  {f['law']}: "))
            for name, par in f["params"].items():
                assert f"{name} = {par['value']:.4g}" in line
            for name in f["at_bounds"]:
                n_bound += 1
                assert f"{name} = {f['params'][name]['value']:.4g} +- " in line
                assert "(at a bound)" in line
                assert any(w["message"].startswith(f"{label}: {f['law']}'s")
                           and name in w["message"] for w in rec["warnings"])
    assert n_bound > 0   # vft_p's upsilon0 runs to its bound on this table
    for p in rec["comparison_by_frequency"]:
        assert f"f_s = {p['f_s']:g} Hz ({p['n_points']} points): best {p['best']}" in res.output


