"""``granex report`` and ``granex simulate -o FILE`` never replace a file granex did not write.

The folders' rule (:func:`granex.io.check_output_directory`): a granex output folder's marker
lists granex's files; any other file is the user's. For a single output file, granex's own is
recognised by what it writes first (the CSV's ``# granex: simulate`` line, the netCDF's
``granex_version`` attribute).
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import xarray as xr

from granex import io


def _error_line(res) -> str:
    lines = res.stderr.strip().splitlines()
    assert res.exit_code != 0 and len(lines) == 1, res.output
    assert "Traceback" not in res.output
    return lines[0]


def test_report_keeps_a_page_granex_did_not_write(run_cli, example_outputs, tmp_path):
    folder = tmp_path / "ana"
    shutil.copytree(example_outputs[0], folder)
    marker = folder / io.OUTPUT_MARKER
    granex_page = (folder / "report.html").read_bytes()
    assert run_cli("report", folder).exit_code == 0  # granex's page, listed: rebuilt
    assert (folder / "report.html").read_bytes() == granex_page

    listed = json.loads(marker.read_text())
    listed["files"].remove("report.html")  # a marker that does not list the page
    marker.write_text(json.dumps(listed))
    (folder / "report.html").write_text("my notes")
    line = _error_line(run_cli("report", folder))
    assert "report.html" in line and "did not write" in line
    assert (folder / "report.html").read_text() == "my notes"

    marker.unlink()  # a folder without a marker
    line = _error_line(run_cli("report", folder))
    assert (folder / "report.html").read_text() == "my notes"

    (folder / "report.html").unlink()  # no page: written, and listed as granex's
    assert run_cli("report", folder).exit_code == 0
    assert (folder / "report.html").read_bytes() == granex_page
    assert "report.html" in json.loads(marker.read_text())["files"]
    assert run_cli("report", folder).exit_code == 0  # and rebuilt again


SIM = ("simulate", "-a", "0.64um", "-f", "113Hz", "-d", "5s", "--seed", "7", "-o")


def test_simulate_keeps_an_output_file_granex_did_not_write(run_cli, tmp_path):
    mine = tmp_path / "s.csv"
    mine.write_text("time,theta_mrad\n0,1\n")
    line = _error_line(run_cli(*SIM, mine))
    assert "s.csv" in line and "not written by granex" in line
    assert mine.read_text() == "time,theta_mrad\n0,1\n"

    nc = tmp_path / "s.nc"
    xr.Dataset({"x": ("t", np.arange(3.0))}).to_netcdf(nc)
    before = nc.read_bytes()
    _error_line(run_cli(*SIM, nc))
    assert nc.read_bytes() == before
    (tmp_path / "d.nc").mkdir()
    assert "is a directory" in _error_line(run_cli(*SIM, tmp_path / "d.nc"))
    assert "does not exist" in _error_line(run_cli(*SIM, tmp_path / "no" / "s.nc"))

    for out in (tmp_path / "g.csv", tmp_path / "g.nc"):  # granex's own: replaced
        assert run_cli(*SIM, out).exit_code == 0
        first = out.read_bytes()
        assert run_cli(*SIM, out).exit_code == 0
        assert out.read_bytes() == first


_KILLED_MID_COMMIT = """
import json, os, sys
from granex.io import write
replace = os.replace
def dying(src, dst):
    replace(src, dst)
    if str(dst).endswith("a.png"):
        os._exit(9)          # killed after the figure, before summary.json
with write.output_directory(sys.argv[1]) as stage:
    (stage / "a.png").write_bytes(b"new figure")
    (stage / "summary.json").write_text(json.dumps(
        {"paper": {"upsilon0_displacement_nm": 22.5}}))
    os.replace = dying
"""


def test_report_finishes_an_interrupted_commit_before_reading(run_cli, tmp_path, monkeypatch):
    """One run's numbers with another's figures is never a page: the journaled commit is
    finished first (issue 29, item 7)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    state = tmp_path / "_state"
    monkeypatch.setenv("GRANEX_STATE_DIR", str(state))
    out = tmp_path / "res"
    with io.output_directory(out) as stage:
        (stage / "a.png").write_bytes(b"old figure")
        (stage / "summary.json").write_text(json.dumps(
            {"paper": {"upsilon0_displacement_nm": 18.769}}))
    src = str(Path(__file__).resolve().parents[2] / "src")
    done = subprocess.run([sys.executable, "-c", _KILLED_MID_COMMIT, str(out)],
                          env={**os.environ, "PYTHONPATH": src}, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 9, done.stderr
    assert (out / ".granex-commit").exists()
    assert json.loads((out / "summary.json").read_text())["paper"][
        "upsilon0_displacement_nm"] == 18.769  # the mixed folder the kill left
    res = run_cli("report", out)
    assert res.exit_code == 0, res.output
    page = (out / "report.html").read_text()
    assert "<td>22.5</td>" in page and "18.77" not in page
    assert not (out / ".granex-commit").exists()
