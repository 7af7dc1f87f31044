"""The ``granex`` command, run as a user runs it (click's CliRunner and a real subprocess)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from granex import cli


@pytest.mark.parametrize("command", ["reproduce", "simulate", "analyze", "fit", "model",
                                     "report", "sweep"])
def test_help_of_each_command_has_an_example(run_cli, command):
    res = run_cli(command, "--help")
    assert res.exit_code == 0, res.output
    assert "Example" in res.output
    assert f"granex {command}" in res.output


def test_version_and_group_help(run_cli):
    res = run_cli("--version")
    assert res.exit_code == 0 and "0.1.0" in res.output
    res = run_cli("--help")
    for command in ("reproduce", "simulate", "analyze", "fit", "model", "report", "sweep"):
        assert command in res.output


# --------------------------------------------------------------------------- errors


def test_error_missing_file(cli_error, listing, tmp_path):
    line = cli_error("analyze", str(tmp_path / "nothere.csv"))
    assert "no such file" in line and "nothere.csv" in line and "(check the path)" in line
    line = cli_error("fit", str(tmp_path / "nothere.csv"))
    assert "no such file" in line
    line = cli_error("report", str(tmp_path / "nodir"))
    assert "nodir" in line
    assert listing(tmp_path) == []


def test_error_malformed_file(cli_error, listing, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,theta\n0,1\n0.1,x\n")
    line = cli_error("analyze", str(bad))
    assert "line 3" in line and "'x' is not a number" in line
    nc = tmp_path / "bad.nc"
    nc.write_bytes(b"\x89HDF garbage")
    line = cli_error("analyze", str(nc))
    assert "not a readable netCDF file" in line
    toml = tmp_path / "m.toml"
    toml.write_text("[material\na0 = 1")
    line = cli_error("simulate", "--material", str(toml), "-o", str(tmp_path / "x.nc"))
    assert "not valid TOML" in line
    assert listing(tmp_path) == ["bad.csv", "bad.nc", "m.toml"]


def test_error_wrong_column(cli_error, listing, tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("a_s,f_s,taux\n1e-6,113,2\n2e-6,113,1\n")
    line = cli_error("fit", str(p))
    # an unknown column is ignored, so a misspelt tau column is a missing one, named
    assert "has no 'tau' column (columns: a_s, f_s, taux)" in line and "--tau-column" in line
    s = tmp_path / "s.csv"
    s.write_text("time,theta\n0,1\n1,2\n2,3\n")
    line = cli_error("analyze", str(s), "--column", "phi")
    assert "no column 'phi'" in line
    assert listing(tmp_path) == ["s.csv", "t.csv"]


def test_error_unknown_unit_and_out_of_domain(cli_error, copy_data, listing, tmp_path):
    out = tmp_path / "x.nc"
    line = cli_error("simulate", "-a", "20xx", "-f", "113Hz", "-d", "1s", "-o", str(out))
    assert "unknown unit 'xx'" in line and "--amplitude" in line
    line = cli_error("simulate", "-a", "1um", "-f", "113s", "-d", "1s", "-o", str(out))
    assert "is a time" in line
    line = cli_error("simulate", "-a", "-1um", "-f", "113Hz", "-d", "1s", "-o", str(out))
    assert "must be >= 0" in line
    line = cli_error("simulate", "-a", "1um", "-f", "113Hz", "-d", "1s", "--n-fluctuations", "0",
                     "-o", str(out))
    assert line.startswith("granex: error: ") and "n" in line
    line = cli_error("simulate", "-a", "1um", "-f", "113Hz", "-d", "1s", "-o",
                     str(tmp_path / "x.txt"))
    assert ".nc or .csv" in line
    line = cli_error("model", "--upsilon-range", "2e-3", "1e-3", "--out", str(tmp_path / "m"))
    assert "upsilon range" in line
    line = cli_error("analyze", str(copy_data("example_series.csv", tmp_path)), "--units",
                     "furlong")
    assert "furlong" in line
    assert listing(tmp_path) == ["example_series.csv"]


def test_debug_shows_the_traceback(tmp_path):
    res = CliRunner().invoke(cli.main, ["--debug", "analyze", str(tmp_path / "none.csv")])
    assert res.exit_code == 2
    assert "Traceback" in res.stderr and "granex: error: no such file" in res.stderr


def _granex_command() -> list[str]:
    exe = shutil.which("granex", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "granex.cli"]


def test_real_subprocess(copy_data, tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    cmd = _granex_command()
    done = subprocess.run([*cmd, "analyze", str(tmp_path / "missing.csv")], capture_output=True,
                          text=True, env=env, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip() == (f"granex: error: no such file: "
                                   f"{str(tmp_path / 'missing.csv')!r} (check the path)")
    assert done.stdout == ""
    table = copy_data("example_tau.csv", tmp_path)
    done = subprocess.run([*cmd, "fit", str(table), "--out", str(tmp_path / "f")],
                          capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "f" / "fit.json").exists()
    assert "best:" in done.stdout


def test_report_errors_and_rebuild(cli_error, run_cli, listing, tmp_path):
    line = cli_error("report", str(tmp_path))
    assert "has no summary.json" in line and "granex reproduce" in line
    (tmp_path / "summary.json").write_text("{not json")
    line = cli_error("report", str(tmp_path))
    assert "not valid JSON" in line
    assert listing(tmp_path) == ["summary.json"]
    # a minimal summary with one figure: the page inlines it and tabulates the numbers
    from granex import plots

    fig, _ = plots.plot_fracture_probability([0.0, 1.0], {"exact": [-1.0, -2.0]})
    plots.save_figure(fig, tmp_path / "fracture_probability")
    summary = {"meta": {"granex_version": "0.1.0", "seed": 5},
               "paper": {"parameters": {"A": 6.5e-4, "B": 0.0072, "p": 0.95,
                                        "upsilon0": 1.37e-4},
                         "upsilon0_displacement_nm": 18.769},
               "figures": [{"stem": "fracture_probability", "title": "T", "caption": "C"}]}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    res = run_cli("report", str(tmp_path))
    assert res.exit_code == 0, res.output
    page = (tmp_path / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 1
    assert "<td>18.77</td>" in page and "<td>0.00065</td>" in page


def test_the_command_works_without_dask(copy_data, listing, tmp_path):
    # a user without the sweep extra: every command but sweep works, sweep says what to install
    code = (
        "import sys\n"
        "for name in ('dask', 'distributed'):\n"
        "    sys.modules[name] = None\n"
        "from granex.cli import main\n"
        "main(sys.argv[1:])\n"
    )
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run([sys.executable, "-c", code, "--help"], capture_output=True,
                          text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "sweep" in done.stdout and "reproduce" in done.stdout
    spec = copy_data("example_sweep.toml", tmp_path)
    done = subprocess.run([sys.executable, "-c", code, "sweep", str(spec), "--out",
                           str(tmp_path / "store")],
                          capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 2
    assert done.stderr.startswith("granex: error: ") and done.stderr.count("\n") == 1
    assert "pip install 'granex[sweep]'" in done.stderr
    assert listing(tmp_path) == ["example_sweep.toml"]
