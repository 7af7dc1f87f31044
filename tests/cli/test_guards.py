"""Issue 29 items 11-13: what would not fit or would not end is refused before any work,
in one ``granex: error:`` line naming the cost and the remedy, with nothing written."""

from __future__ import annotations

from importlib.resources import files

import numpy as np
import pytest

import granex._validation as validation
from granex import io
from granex.workflows import analyze

SERIES = str(files("granex") / "data" / "example_series.csv")


def test_analyze_refuses_a_series_over_80_percent_of_the_memory_before_reading(
        cli_error, tmp_path, monkeypatch):
    monkeypatch.setattr(validation, "available_memory", lambda: 10**5)  # a 100 kB machine
    read = []
    monkeypatch.setattr(io, "read_series", lambda *a, **k: read.append(a))
    line = cli_error("analyze", SERIES, "--out", tmp_path / "o")
    assert "holds about 4" in line and "samples; analysing them (100 bytes per sample)" in line
    assert "80% of the 0.0001 GB available" in line and "split the file" in line
    assert read == [] and not (tmp_path / "o").exists()


def test_the_sample_estimate_of_a_csv_is_close_to_its_rows(tmp_path, monkeypatch):
    # the estimate (size over the mean line length of the first 64 kB) against the rows read
    n = io.read_series(SERIES).size
    seen = []
    monkeypatch.setattr(analyze, "check_memory", lambda need, what, fix: seen.append(need))
    analyze.check_analyze_footprint(SERIES)
    assert seen[0] / analyze.ANALYZE_BYTES_PER_SAMPLE == pytest.approx(n, rel=0.05)
    npy = tmp_path / "s.npy"
    np.save(npy, np.zeros(12345))
    analyze.check_analyze_footprint(npy)
    assert seen[1] == 12345 * analyze.ANALYZE_BYTES_PER_SAMPLE


def test_dem_refuses_a_box_wider_than_its_grains_at_once(tmp_path):
    """``granex dem --width 1e9`` searched for the grains such a bed needs without bound
    (a loop over ~1e10 counts): now refused before any bed is built."""
    import subprocess
    import sys

    pytest.importorskip("lammps")
    out = tmp_path / "d.nc"
    run = subprocess.run([sys.executable, "-m", "granex.cli", "dem", "-a", "300nm", "-f", "800Hz",
                          "--cycles", "4", "--width", "1e9", "-o", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, run.stderr
    line = run.stderr.strip()
    assert line.count("\n") == 0 and line.startswith("granex: error: width=1000000000.0 grain "
                                                     "diameters is wider than n_grains=150")
    assert "at most n_grains" in line and not out.exists()


def _dem(tmp_path, *args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "granex.cli", "dem", "-f", "800Hz",
                           "-o", str(tmp_path / "d.nc"), *args],
                          capture_output=True, text=True, timeout=120)


def test_dem_estimates_its_cost_and_refuses_one_above_the_bound(tmp_path):
    """``granex dem --grains 100000`` settled a bed for ~20 CPU hours: now the estimate
    (atom-steps at the rate measured in docs/dem.md) is refused before any bed is built,
    naming the arguments and the most grains within --max-cpu-hours."""
    import re

    from granex.dem import Bed
    from granex.dem.cost import run_cost

    run = _dem(tmp_path, "-a", "300nm", "--grains", "100000")
    assert run.returncode == 2, run.stderr
    line = run.stderr.strip()
    assert line.count("\n") == 0 and "--grains 100000" in line and "--max-cpu-hours 1" in line
    assert "atom-steps" in line and "docs/dem.md" in line
    assert not (tmp_path / "d.nc").exists()
    most = int(re.search(r"give at most --grains (\d+)", line).group(1))
    # that many fit in the hour, one more does not (the CLI's box: width 12)
    hours = [run_cost(Bed(n, width=12.0), 800.0, 100).cpu_seconds / 3600 for n in (most,
                                                                                   most + 1)]
    assert hours[0] <= 1.0 < hours[1]
    run = _dem(tmp_path, "-a", "300nm", "--cycles", "100000")
    assert run.returncode == 2 and "give at most --cycles " in run.stderr, run.stderr


def test_dem_says_its_estimate_before_a_long_run(tmp_path):
    """A run of more than a minute says its estimate on stderr first (here Gamma >= 1 then
    stops it before any bed is built)."""
    from click.testing import CliRunner

    from granex.cli import main

    def dem(*args):
        return CliRunner().invoke(main, ["dem", "-f", "800Hz", "-o", str(tmp_path / "d.nc"),
                                         *args])

    run = dem("-a", "100um", "--grains", "2000", "--cycles", "300")
    assert run.exit_code == 2, run.stderr
    first, error = run.stderr.strip().splitlines()
    assert first.startswith("granex: dem: about ") and "minutes of CPU" in first
    assert "Gamma" in error
    run = dem("-a", "100um")  # a short run says nothing of its cost
    assert run.exit_code == 2 and "granex: dem:" not in run.stderr
