"""``granex explore``'s command line: its errors are one line, before any server starts."""

from __future__ import annotations

import socket

import pytest
from click.testing import CliRunner

from granex import cli

pytest.importorskip("bokeh")


def _run(*args):
    return CliRunner().invoke(cli.main, ["explore", *args])


def test_a_missing_record_is_one_error_line():
    res = _run("/no/such/record.csv", "--no-browser")
    assert res.exit_code == 2
    assert res.output.strip().splitlines() == [
        "granex: error: no such file: '/no/such/record.csv' (check the path)"]


def test_a_taken_port_is_one_error_line_naming_it():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        res = _run("--no-browser", "--port", str(port))
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert lines[-1].startswith(f"granex: error: cannot serve on 127.0.0.1:{port}")
    assert lines[-1].endswith("(give another --port)") and "Traceback" not in res.output


def test_a_bad_port_is_refused_by_click():
    res = _run("--port", "0", "--no-browser")
    assert res.exit_code == 2 and "--port" in res.output
