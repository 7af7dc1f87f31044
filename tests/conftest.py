"""Fixtures shared by every test folder: granex's CLI run in-process, the shipped data files."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

import pytest
from click.testing import CliRunner

from granex import cli

DATA = files("granex") / "data"


@pytest.fixture(scope="session")
def run_cli():
    """``run_cli(*args)``: ``granex ARGS`` in-process, click's Result (stderr kept apart from
    stdout by click >= 8.2; exceptions propagate)."""
    def run(*args):
        return CliRunner().invoke(cli.main, [str(a) for a in args], catch_exceptions=False)

    return run


@pytest.fixture(scope="session")
def copy_data():
    """``copy_data(name, dest)``: the shipped data file ``name`` copied into folder ``dest``."""
    def copy(name: str, dest: Path) -> Path:
        target = dest / name
        target.write_bytes((DATA / name).read_bytes())
        return target

    return copy


@pytest.fixture(scope="session")
def listing():
    """``listing(folder)``: the sorted names of what ``folder`` holds."""
    return lambda directory: sorted(p.name for p in Path(directory).iterdir())


@pytest.fixture(scope="session")
def cli_error():
    """``cli_error(*args)``: the one line ``granex ARGS`` prints on stderr for a bad input (exit
    status 2, ``granex: error: ...``, no traceback)."""
    def error(*args) -> str:
        res = CliRunner().invoke(cli.main, [str(a) for a in args])
        assert res.exit_code == 2, (res.output, res.exception)
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1, res.stderr
        assert lines[0].startswith("granex: error: ")
        assert "Traceback" not in res.output
        return lines[0]

    return error
