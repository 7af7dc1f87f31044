"""Issue 29 item 12: ``granex report`` inlines a figure only up to a stated size (and only a
PNG); a larger or foreign file is left out of the page with a ``granex: warning:`` naming it,
so that a doctored 300 MB "png" cannot make a page of 400 MB (and a peak of gigabytes)."""

from __future__ import annotations

import shutil

from click.testing import CliRunner

from granex import cli
from granex.workflows.report import MAX_FIGURE_BYTES


def test_report_leaves_out_a_figure_over_the_limit_with_a_warning(example_outputs, tmp_path):
    ana = tmp_path / "ana"
    shutil.copytree(example_outputs[0], ana)
    good = (ana / "spectrum.png").read_bytes()
    with (ana / "series.png").open("wb") as fh:  # a PNG's header, then 9 MiB
        fh.write(good[:16])
        fh.truncate(MAX_FIGURE_BYTES + 2**20)
    (ana / "structure_factor.png").write_bytes(b"<html>not a png</html>")
    res = CliRunner().invoke(cli.main, ["report", str(ana)])
    assert res.exit_code == 0, res.output
    warned = [line for line in res.stderr.splitlines() if line.startswith("granex: warning: ")]
    assert len(warned) == 2, res.stderr
    assert str(ana / "series.png") in warned[0] and "9 MiB, more than the 8 MiB" in warned[0]
    assert str(ana / "structure_factor.png") in warned[1] and "is not a PNG" in warned[1]
    page = (ana / "report.html").read_bytes()
    assert len(page) < 2 * 2**20  # the spectrum alone inlined (about 0.1 MB)
    assert b"not a png" not in page
