"""The ``granex`` command with broken input, as a user meets it: one stderr line, exit 2, no
traceback, no partial output. (The happy paths and the first error cases are in test_cli.py.)"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from importlib.resources import files
from pathlib import Path

import pytest
from click.testing import CliRunner

from granex import cli

DATA = files("granex") / "data"
SERIES = str(DATA / "example_series.csv")
TAU = str(DATA / "example_tau.csv")

FILES = {
    "empty.csv": "",
    "header_only.csv": "time,theta\n",
    "text.csv": "time,theta\n0,1\n0.1,abc\n0.2,3\n",
    "tau_text.csv": "a_s,f_s,tau\n1e-7,30,abc\n",
    "tau_neg_a.csv": "a_s,f_s,tau\n-1e-7,30,5\n3e-7,30,2\n4e-7,30,1\n5e-7,30,0.5\n",
    "tau_neg_tau.csv": "a_s,f_s,tau\n3e-7,30,5\n4e-7,30,-2\n5e-7,30,1\n6e-7,30,0.5\n",
    "tau_wrong_col.csv": "foo,bar\n1,2\n",
    "bad_seed.toml": '[shaking]\nseed = "x"\n',
    "bad_nu.toml": '[material]\nparent = "student_t"\nnu = "abc"\n',
}

# (argv with {d} for the scratch directory, text the one error line must contain)
CASES = [
    (["analyze", "{d}/missing.csv", "--out", "{d}/o"], "no such file"),
    (["analyze", "{d}/empty.csv", "--out", "{d}/o"], "holds no data"),
    (["analyze", "{d}/header_only.csv", "--out", "{d}/o"], "no data rows"),
    (["analyze", "{d}/text.csv", "--out", "{d}/o"], "'abc' is not a number"),
    (["analyze", SERIES, "--column", "nope", "--out", "{d}/o"], "no column 'nope'"),
    (["analyze", SERIES, "--sample-rate", "20parsec", "--out", "{d}/o"], "unknown unit 'parsec'"),
    (["analyze", SERIES, "--C", "-5", "--out", "{d}/o"], "C must be > 0"),
    (["analyze", SERIES, "--C", "nan", "--out", "{d}/o"], "C contains NaN"),
    (["analyze", SERIES, "--jump", "-1mrad", "--out", "{d}/o"], "must be >= 0"),
    (["analyze", SERIES, "--C", "1", "--jump", "1mrad", "--out", "{d}/o"], "not both"),
    (["analyze", SERIES, "--out", "{d}/empty.csv/sub"], "does not exist"),
    (["fit", "{d}/empty.csv", "--out", "{d}/o"], "holds no data"),
    (["fit", "{d}/tau_text.csv", "--out", "{d}/o"], "'abc' is not a number"),
    (["fit", "{d}/tau_neg_a.csv", "--out", "{d}/o"], "column 'a_s' must be > 0"),
    (["fit", "{d}/tau_neg_tau.csv", "--out", "{d}/o"], "column 'tau' must be > 0"),
    (["fit", "{d}/tau_wrong_col.csv", "--out", "{d}/o"], "no 'tau' column (columns: foo, bar)"),
    (["fit", TAU, "--laws", "vft,nope", "--out", "{d}/o"], "unknown law 'nope'"),
    (["simulate", "-a", "20parsec", "-f", "113Hz", "-d", "1s", "-o", "{d}/o.nc"],
     "unknown unit 'parsec'"),
    (["simulate", "-a", "-1um", "-f", "113Hz", "-d", "1s", "-o", "{d}/o.nc"], "must be >= 0"),
    (["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "0s", "-o", "{d}/o.nc"],
     "duration must be > 0"),
    (["simulate", "--material", "{d}/bad_seed.toml", "-a", "0.6um", "-f", "113Hz", "-d", "1s",
      "-o", "{d}/o.nc"], "seed must be an integer, got 'x'"),
    (["model", "--material", "{d}/bad_nu.toml", "--out", "{d}/o"], "nu must be a number"),
    (["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "1s", "--n-fluctuations", "-3", "-o",
      "{d}/o.nc"],
     "n must be >= 1"),
    (["simulate", "--material", "{d}/missing.toml", "-o", "{d}/o.nc"], "no such file"),
    (["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "1s", "-o", "{d}/empty.csv/o.csv"],
     "does not exist"),
    # an absurd duration fails at once instead of filling the memory event by event
    (["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "1e15s", "-o", "{d}/o.nc"],
     "of memory"),
    (["model", "--a0", "-5nm", "--out", "{d}/o"], "must be >= 0"),
    (["model", "-f", "20parsec", "--out", "{d}/o"], "unknown unit 'parsec'"),
    (["model", "--upsilon-range", "1", "0", "--out", "{d}/o"], "upsilon range"),
    (["report", "{d}/missing_dir"], "no such file"),
    (["report", "{d}"], "has no summary.json"),
]


def _scratch(tmp_path: Path) -> Path:
    for name, text in FILES.items():
        (tmp_path / name).write_text(text)
    return tmp_path


@pytest.mark.parametrize(("argv", "expected"), CASES,
                         ids=[f"{a[0]}-{i}" for i, (a, _) in enumerate(CASES)])
def test_broken_input_is_one_line_exit_2_and_no_output(tmp_path, argv, expected):
    d = _scratch(tmp_path)
    args = [a.format(d=d) for a in argv]
    res = CliRunner().invoke(cli.main, args)
    assert res.exit_code == 2, (res.output, res.exception)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("granex: error: ")
    assert expected in lines[0]
    assert "Traceback" not in res.output
    assert sorted(p.name for p in d.iterdir()) == sorted(FILES)  # nothing written, no temporary


@pytest.mark.parametrize("argv", [
    ["analyze", SERIES, "--out", "{out}"],
    ["fit", TAU, "--out", "{out}"],
    ["model", "--out", "{out}"],
    ["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "1s", "-o", "{out}.nc"],
], ids=["analyze", "fit", "model", "simulate"])
def test_unwritable_output_names_the_output_not_a_temporary(tmp_path, monkeypatch, argv):
    # A read-only directory, the same for root (who may write anywhere) as for a user.
    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(tmp_path / ".out.x1y2.tmp"))

    monkeypatch.setattr(tempfile, "mkdtemp", refuse)
    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    args = [a.format(out=tmp_path / "out") for a in argv]
    out = args[-1]
    res = CliRunner().invoke(cli.main, args)
    assert res.exit_code == 2, (res.output, res.exception)
    line = res.stderr.strip()
    assert "\n" not in line and "Traceback" not in res.output
    assert line.startswith(f"granex: error: cannot write {out!r}")
    assert "is not writable (Permission denied)" in line and ".tmp" not in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs /proc")
def test_unwritable_output_in_a_real_subprocess(tmp_path):
    exe = shutil.which("granex", path=str(Path(sys.executable).parent))
    cmd = [exe] if exe else [sys.executable, "-m", "granex.cli"]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run([*cmd, "model", "--out", "/proc/granex-qa-out"], capture_output=True,
                          text=True, env=env, timeout=300)
    assert done.returncode == 2
    assert done.stderr.strip() == ("granex: error: cannot write '/proc/granex-qa-out': '/proc' "
                                   "is not writable (No such file or directory); choose a "
                                   "writable location")
    assert done.stdout == ""


def test_analyze_C_is_in_mrad_units(tmp_path):
    # --C is read in mrad^-2 s, summarize's default C_units: the paper's 2 pi 1500 given
    # explicitly reproduces the default, and tau_x = 1/(C level[mrad^2/Hz]). (The series
    # without its header, whose stated jump would otherwise be the default calibration.)
    plain = tmp_path / "plain.csv"
    plain.write_text("".join(ln for ln in open(SERIES).readlines() if not ln.startswith("#")))
    runs = {}
    for name, extra in (("default", []), ("paper", ["--C", repr(2 * math.pi * 1500)])):
        out = tmp_path / name
        res = CliRunner().invoke(cli.main, ["analyze", str(plain), "--out", str(out), *extra])
        assert res.exit_code == 0, res.output
        runs[name] = json.loads((out / "analysis.json").read_text())
    paper, default = runs["paper"], runs["default"]
    assert paper["C_units"] == default["C_units"] == "mrad^-2 s"
    assert paper["tau_x"] == pytest.approx(default["tau_x"], rel=1e-12)
    level_mrad2 = paper["noise_level"] * (1e6 if paper["noise_level_units"] == "rad^2/Hz" else 1)
    assert paper["tau_x"] == pytest.approx(1 / (2 * math.pi * 1500 * level_mrad2), rel=1e-12)
