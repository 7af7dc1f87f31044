"""The command line as a new user meets it (issue 14 §2): each complaint, one test.

Where outputs go by default, warnings as one line, unit strings for --upsilon-range, one angle
unit story in simulate's CSV, defaults in --help, the --n-fluctuations option, commands that do
not import what they do not need, and short reprs of the result objects.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from importlib.resources import as_file, files
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from granex import cli

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _run(*args: str):
    return CliRunner().invoke(cli.main, list(args))


def _python(code: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg",
           "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=300)


# --------------------------------------------------------------------------- output location


def test_the_shipped_example_is_analysed_into_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    data = files("granex") / "data"
    before = sorted(p.name for p in data.iterdir())
    with as_file(data / "example_series.csv") as src:
        res = _run("analyze", str(src), "--jump", "0.76mrad")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in data.iterdir()) == before     # nothing in the package
    out = tmp_path / "example_series-analysis"
    assert (out / "analysis.json").exists() and (out / "report.html").exists()
    assert "wrote example_series-analysis/analysis.json" in res.output


def test_default_output_next_to_the_input_only_where_writable(tmp_path, monkeypatch):
    from granex.workflows import _support

    inp = tmp_path / "data" / "tau.csv"
    inp.parent.mkdir()
    inp.write_text("x")
    assert _support.default_output_dir(inp, "-fit") == tmp_path / "data" / "tau-fit"
    # a folder the user cannot write to (simulated: the tests may run as root): the working
    # directory instead
    real = os.access
    monkeypatch.setattr(_support.os, "access",
                        lambda p, mode: False if Path(p) == inp.parent else real(p, mode))
    assert _support.default_output_dir(inp, "-fit") == Path("tau-fit")


# --------------------------------------------------------------------------- warnings


def test_a_warning_is_one_granex_line_without_a_source_path(tmp_path):
    code = ("from granex import cli; cli.main(['simulate', '-a', '30um', '-f', '113Hz', '-d', "
            f"'1s', '--seed', '1', '--allow-fluid', '-o', {str(tmp_path / 's.nc')!r}])")
    done = _python(code, tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("granex: warning: a_s=3e-05 m at f_s=113.0 Hz is in the fluid "
                               "regime (Gamma > gamma_f)")
    assert ".py" not in done.stderr and "FluidRegimeWarning" not in done.stderr
    assert done.stdout.startswith("wrote ")


def test_a_foreign_warning_keeps_its_category():
    import warnings

    from granex.errors import GranexWarning

    class Probe(GranexWarning):
        pass

    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        import click

        real = click.echo
        try:
            click.echo = lambda text, err=False: out.append(text)
            cli.group._show_warning(RuntimeWarning("overflow\n in exp"), RuntimeWarning, "x.py", 1)
            cli.group._show_warning(Probe("the band is short"), Probe, "y.py", 2)
        finally:
            click.echo = real
    assert out == ["granex: warning: RuntimeWarning: overflow in exp",
                   "granex: warning: the band is short"]


# --------------------------------------------------------------------------- options


def test_upsilon_range_accepts_unit_strings(tmp_path):
    res = _run("model", "--upsilon-range", "0.3e-3m^1/2", "2.5e-3 m^0.5", "--points", "5",
               "-f", "113Hz", "--out", str(tmp_path / "a"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "a" / "model.json").read_text())
    assert rec["upsilon_range"] == pytest.approx([3e-4, 2.5e-3], rel=1e-15)
    # a prefixed root unit: 0.4 mm^1/2 = 0.4 sqrt(1e-3 m)
    res = _run("model", "--upsilon-range", "0.4e-2 mm^1/2", "2e-3", "--points", "5",
               "-f", "113Hz", "--out", str(tmp_path / "b"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "b" / "model.json").read_text())
    assert rec["upsilon_range"][0] == pytest.approx(0.4e-2 * math.sqrt(1e-3), rel=1e-14)
    res = _run("model", "--upsilon-range", "3e-4 Hz", "1e-3", "--out", str(tmp_path / "c"))
    assert res.exit_code == 2
    assert "'3e-4 Hz' is not an Upsilon" in res.stderr and "m^1/2" in res.stderr
    res = _run("model", "--upsilon-range", "3e-4qm^1/2", "1e-3", "--out", str(tmp_path / "c"))
    assert res.exit_code == 2 and "unknown length prefix 'q'" in res.stderr
    assert not (tmp_path / "c").exists()


def test_help_shows_the_defaults():
    def helptext(cmd):
        return " ".join(_run(cmd, "--help").output.split())

    assert "[default: fit-kappa]" in helptext("fit")
    out = helptext("model")
    assert "[default: 200;" in out and "[default: granex-model]" in out
    assert "[default: event]" in helptext("simulate")
    assert "[default: 20030101" in helptext("reproduce")  # (click adds the range: x>=0)


def test_n_fluctuations_is_the_option_name(tmp_path):
    import xarray as xr

    out = tmp_path / "s.nc"
    res = _run("simulate", "-a", "0.6um", "-f", "113Hz", "-d", "1s", "--seed", "1",
               "--n-fluctuations", "5", "-o", str(out))
    assert res.exit_code == 0, res.output
    assert xr.load_dataset(out).attrs["model_n"] == 5.0
    res = _run("simulate", "-a", "0.6um", "-f", "113Hz", "-d", "1s", "--n", "5", "-o", str(out))
    assert res.exit_code == 2 and "No such option '--n'" in res.stderr
    assert "--n-fluctuations FLOAT" in _run("model", "--help").output


def test_simulate_csv_states_every_unit_consistently(tmp_path):
    import xarray as xr

    from granex.workflows.simulate_file import CSV_ATTRIBUTE_UNITS

    args = ["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "5s", "--seed", "3"]
    assert _run(*args, "-o", str(tmp_path / "s.csv")).exit_code == 0
    assert _run(*args, "-o", str(tmp_path / "s.nc")).exit_code == 0
    lines = (tmp_path / "s.csv").read_text().splitlines()
    comments = [ln[2:] for ln in lines if ln.startswith("# ")]
    assert comments[0].startswith("granex: simulate")
    assert "column theta_mrad in mrad" in comments[0] and "angles in rad" in comments[0]
    meta = dict(c.split(": ", 1) for c in comments[1:])
    ds = xr.load_dataset(tmp_path / "s.nc")
    # each scalar with a unit says it, and its number is the netCDF's (SI, angles in rad)
    for key, unit in CSV_ATTRIBUTE_UNITS.items():
        if key in meta:
            number, _, written_unit = meta[key].partition(" ")
            assert written_unit == unit, key
            assert float(number) == pytest.approx(float(ds.attrs[key]), rel=1e-15), key
    assert meta["jump"] == f"{float(ds.attrs['jump'])!r} rad"
    assert meta["model_theta_f"].endswith(" rad")
    assert meta["model_attempt"].endswith(" s")  # the default material's attempt time
    header = next(ln for ln in lines if not ln.startswith("#"))
    assert header == "time,theta_mrad"
    data = np.loadtxt(tmp_path / "s.csv", delimiter=",", skiprows=lines.index(header) + 1)
    np.testing.assert_allclose(data[:, 1], ds["theta"].values * 1e3, rtol=1e-12, atol=0)


# --------------------------------------------------------------------------- start-up


@pytest.mark.parametrize("argv", [["--help"], ["--version"], ["nosuchcommand"]])
def test_group_help_and_usage_errors_import_no_heavy_module(argv, tmp_path):
    # the commands are lazy (granex.cli.group.COMMANDS): a command's module and its workflow
    # are imported when it runs (its --help included), the group's help imports none
    heavy = ("numpy", "scipy", "xarray", "matplotlib", "granex.workflows.analyze", "granex.io",
             "granex.cli.data_commands", "granex.cli.model_commands", "dask")
    code = ("import sys\nfrom granex import cli\n"
            f"rc = cli.main({argv!r}, standalone_mode=False)\n"
            f"heavy = sorted(m for m in {heavy!r} if m in sys.modules)\n"
            "print('HEAVY', heavy)\n")
    done = _python(code, tmp_path)
    assert "HEAVY []" in done.stdout, (done.stdout, done.stderr)


# --------------------------------------------------------------------------- reprs


def test_result_reprs_are_short():
    from granex import analysis, fit, laws, model, simulate

    u = np.linspace(5e-4, 2e-3, 40)
    rng = np.random.default_rng(7)
    tau = np.exp(laws.vft(u, A=1e-3, B=4e-3, upsilon0=1.5e-4) + 0.05 * rng.standard_normal(40))
    res = fit.fit_law(u, tau, "vft", sigma=np.full(40, 0.05))
    comp = fit.compare_laws(u, tau, laws=("vft", "arrhenius"), sigma=np.full(40, 0.05))
    theta = simulate.vibration(model.default_material(), 0.6e-6, 113.0, 600.0,
                               sample_rate=11.3, seed=1)
    summ = analysis.summarize(theta)
    for obj in (res, comp, summ, summ.spectrum, summ.fit, summ.diffusion):
        text = repr(obj)
        assert len(text) < 400, (type(obj).__name__, len(text), text)
        assert "array([" not in text and "\n" not in text, text
        assert text.startswith(type(obj).__name__ + "(")
    assert f"chisqr={res.chisqr:.4g}" in repr(res) and "law='vft'" in repr(res)
    assert f"best='{comp.best}'" in repr(comp)
    assert f"tau_x={summ.tau_x:.4g}" in repr(summ)
    assert "n_frequencies=" in repr(summ.spectrum)
    # the detail is one call away
    assert len(res.report().splitlines()) > 5
