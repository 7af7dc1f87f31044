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
from click.testing import CliRunner

from granex import cli, io


def _run(*args):
    return CliRunner().invoke(cli.main, [str(a) for a in args], catch_exceptions=False)


def _error_line(res) -> str:
    lines = res.stderr.strip().splitlines()
    assert res.exit_code != 0 and len(lines) == 1, res.output
    assert "Traceback" not in res.output
    return lines[0]


def test_report_keeps_a_page_granex_did_not_write(example_outputs, tmp_path):
    folder = tmp_path / "ana"
    shutil.copytree(example_outputs[0], folder)
    marker = folder / io.OUTPUT_MARKER
    granex_page = (folder / "report.html").read_bytes()
    assert _run("report", folder).exit_code == 0  # granex's page, listed: rebuilt
    assert (folder / "report.html").read_bytes() == granex_page

    listed = json.loads(marker.read_text())
    listed["files"].remove("report.html")  # a marker that does not list the page
    marker.write_text(json.dumps(listed))
    (folder / "report.html").write_text("my notes")
    line = _error_line(_run("report", folder))
    assert "report.html" in line and "did not write" in line
    assert (folder / "report.html").read_text() == "my notes"

    marker.unlink()  # a folder without a marker
    line = _error_line(_run("report", folder))
    assert (folder / "report.html").read_text() == "my notes"

    (folder / "report.html").unlink()  # no page: written, and listed as granex's
    assert _run("report", folder).exit_code == 0
    assert (folder / "report.html").read_bytes() == granex_page
    assert "report.html" in json.loads(marker.read_text())["files"]
    assert _run("report", folder).exit_code == 0  # and rebuilt again


SIM = ("simulate", "-a", "0.64um", "-f", "113Hz", "-d", "5s", "--seed", "7", "-o")


def test_simulate_keeps_an_output_file_granex_did_not_write(tmp_path):
    mine = tmp_path / "s.csv"
    mine.write_text("time,theta_mrad\n0,1\n")
    line = _error_line(_run(*SIM, mine))
    assert "s.csv" in line and "not written by granex" in line
    assert mine.read_text() == "time,theta_mrad\n0,1\n"

    nc = tmp_path / "s.nc"
    xr.Dataset({"x": ("t", np.arange(3.0))}).to_netcdf(nc)
    before = nc.read_bytes()
    _error_line(_run(*SIM, nc))
    assert nc.read_bytes() == before
    (tmp_path / "d.nc").mkdir()
    assert "is a directory" in _error_line(_run(*SIM, tmp_path / "d.nc"))
    assert "does not exist" in _error_line(_run(*SIM, tmp_path / "no" / "s.nc"))

    for out in (tmp_path / "g.csv", tmp_path / "g.nc"):  # granex's own: replaced
        assert _run(*SIM, out).exit_code == 0
        first = out.read_bytes()
        assert _run(*SIM, out).exit_code == 0
        assert out.read_bytes() == first
