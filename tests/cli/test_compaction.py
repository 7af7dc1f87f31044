"""``granex fit`` on a compaction table and on a diffusion table (through workflows.fit_table).

The tables are written here from the published formulas with seeded noise (our own generator,
independent of granex.laws and granex.fit).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from granex import cli

KWW = {"rho_inf": 0.640, "rho_0": 0.580, "tau": 300.0, "beta": 0.6}


def _compaction_csv(path, seed=1, sigma_column=True):
    rng = np.random.default_rng(seed)
    tap = np.unique(np.round(np.geomspace(1, 1e4, 60)))
    rho = KWW["rho_inf"] - (KWW["rho_inf"] - KWW["rho_0"]) * np.exp(
        -((tap / KWW["tau"]) ** KWW["beta"]))
    rho = rho + 1e-3 * rng.standard_normal(tap.size)
    lines = ["tap,rho,sigma" if sigma_column else "tap,rho"]
    lines += [f"{t:g},{r:.6f}" + (",0.001" if sigma_column else "")
              for t, r in zip(tap, rho, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def _diffusion_csv(path, seed=2):
    rng = np.random.default_rng(seed)
    u = np.linspace(5e-4, 2e-3, 12)
    d = 2e-3 * np.exp(-4e-3 / u + 0.05 * rng.standard_normal(u.size))
    path.write_text("upsilon,D,sigma_ln_D\n" + "".join(f"{a:.6g},{b:.6g},0.05\n"
                                                      for a, b in zip(u, d, strict=True)))
    return path


def test_fit_compaction_table(tmp_path):
    f = _compaction_csv(tmp_path / "comp.csv")
    res = CliRunner().invoke(cli.main, ["fit", str(f), "--out", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    assert "compaction table:" in res.output and "best: kww" in res.output
    rec = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert rec["kind"] == "compaction" and rec["variable"] == "tap"
    assert rec["packing_fraction"] is True
    assert rec["comparison"]["best"] == "kww" and rec["comparison"]["verdict"] == "decisive"
    kww = next(r for r in rec["fits"] if r["law"] == "kww")
    for k, v in KWW.items():
        p = kww["params"][k]
        assert abs(p["value"] - v) < 3 * p["stderr"], k
    assert set(kww["intervals"]) == {"rho_inf", "tau", "beta"}
    assert "delta_rho" in kww["derived"] and "mean_tau" in kww["derived"]
    assert (tmp_path / "o" / "compaction.png").exists()


def test_fit_compaction_table_one_law_and_scatter_errors(tmp_path):
    f = _compaction_csv(tmp_path / "comp.csv", sigma_column=False)
    res = CliRunner().invoke(cli.main, ["fit", str(f), "--laws", "knight_log",
                                        "--out", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    assert "[[Fit of knight_log]]" in res.output
    assert "estimated from the scatter" in res.output
    rec = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert [r["law"] for r in rec["fits"]] == ["knight_log"] and "comparison" not in rec


def test_fit_diffusion_table(tmp_path):
    f = _diffusion_csv(tmp_path / "diff.csv")
    res = CliRunner().invoke(cli.main, ["fit", str(f), "--out", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    assert "diffusion table:" in res.output and "D = D0 exp(-B / upsilon)" in res.output
    rec = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert rec["kind"] == "diffusion" and rec["n_points"] == 12
    p = rec["fits"][0]["params"]
    assert abs(p["B"]["value"] - 4e-3) < 3 * p["B"]["stderr"]
    assert abs(p["D0"]["value"] - 2e-3) < 3 * p["D0"]["stderr"]
    assert (tmp_path / "o" / "diffusion.png").exists()


@pytest.mark.parametrize(("text", "argv", "expected"), [
    ("tap,rho\n0,0.6\n10,0.61\n5,0.62\n", [], "'tap' must be strictly increasing"),
    ("tap,rho\n0,1.6\n10,1.61\n20,1.62\n30,1.63\n40,1.64\n50,1.65\n60,1.66\n", ["--laws",
                                                                                 "vft"],
     "law(s) 'vft' do not fit a compaction table"),
    ("tap,rho\n0,0.6\n1,0.61\n2,0.62\n", [], "too few points"),
    ("upsilon,D\n1e-3,1e-6\n2e-3,-1e-6\n", [], "column 'd' must be > 0"),
    ("upsilon,D\n1e-3,1e-6\n2e-3,2e-6\n3e-3,3e-6\n", ["--laws", "kww"],
     "do not fit a diffusion table"),
    ("upsilon,tau\n1e-3,10\n2e-3,1\n3e-3,0.5\n4e-3,0.3\n5e-3,0.2\n", ["--laws", "kww,knight_log"],
     "do not fit a tau table"),
])
def test_bad_tables_are_one_error_line(tmp_path, text, argv, expected):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    res = CliRunner().invoke(cli.main, ["fit", str(f), *argv, "--out", str(tmp_path / "o")])
    assert res.exit_code == 2, (res.output, res.exception)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("granex: error: "), res.stderr
    assert expected in lines[0]
    assert not (tmp_path / "o").exists()
