"""Issue 17 B (and issue 14's ``reproduce --out X``): granex never writes where a user did not
mean and never loses a user's file. Output folders, the commit of a staged folder, stale
temporaries of dead writers, SIGTERM during a write, and figures of ``granex report``.

Each test reproduces the reported case through the command line (click's CliRunner, or a real
subprocess where a signal or a killed process is the point).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from importlib.resources import files
from pathlib import Path

import pytest
from click.testing import CliRunner

from granex import cli, io

DATA = files("granex") / "data"
SERIES = str(DATA / "example_series.csv")
TAU = str(DATA / "example_tau.csv")
SRC = str(Path(__file__).resolve().parents[1] / "src")


@pytest.fixture(autouse=True)
def _state_dir(tmp_path, monkeypatch):
    """A private record of temporaries per test (granex's default is ~/.cache/granex)."""
    state = tmp_path / "_state"
    monkeypatch.setenv("GRANEX_STATE_DIR", str(state))
    return state


def _run(args):
    res = CliRunner().invoke(cli.main, [str(a) for a in args])
    assert "Traceback" not in res.output, res.output
    return res


def _error(args, match):
    res = _run(args)
    assert res.exit_code == 2, (res.output, res.exception)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("granex: error: "), res.stderr
    assert match in lines[0], lines[0]
    return lines[0]


def _cmd(command, out):
    """argv of a command writing the results folder ``out``, on the shipped example data."""
    return {"analyze": ["analyze", SERIES, "--out", out],
            "fit": ["fit", TAU, "--out", out],
            "model": ["model", "--points", "20", "-f", "113Hz", "--out", out],
            "reproduce": ["reproduce", "--quick", "--out", out],
            # (the folder is checked before the inputs are read: these need none)
            "teff": ["teff", SERIES, "--chi", "no-such-chi.csv", "--out", out],
            "chi": ["chi", "no-such-table.csv", "--out", out]}[command]


COMMANDS = ["analyze", "fit", "model", "reproduce", "teff", "chi"]


def _listing(folder: Path) -> list[str]:
    """The entries of ``folder``, hidden ones included (the test's state folder left out)."""
    return sorted(p.name for p in folder.iterdir() if p.name != "_state")


# --------------------------------------------------------------------------- folder rules

@pytest.mark.parametrize("command", COMMANDS)
def test_the_file_system_root_is_refused(command):
    # `granex fit example_tau.csv --out /` wrote 7 files into /
    _error(_cmd(command, "/"), "refusing to write results into the file system root")


@pytest.mark.parametrize("command", COMMANDS)
def test_a_foreign_non_empty_folder_is_refused_before_any_work(tmp_path, command):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("my notes")
    line = _error(_cmd(command, folder), "is not a granex output folder")
    assert "--force" in line
    assert _listing(folder) == ["notes.txt"]
    assert (folder / "notes.txt").read_text() == "my notes"
    assert _listing(tmp_path) == ["mine"]  # no temporary left


@pytest.mark.parametrize("command", COMMANDS)
def test_a_missing_parent_is_refused_by_every_command(tmp_path, command):
    # the one rule: granex creates the output folder, never its parents
    _error(_cmd(command, tmp_path / "a" / "b" / "c"), "does not exist")
    assert not (tmp_path / "a").exists()


@pytest.mark.parametrize("command", ["analyze", "fit", "model"])
def test_force_adds_granex_files_and_keeps_the_users(tmp_path, command):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("my notes")
    res = _run([*_cmd(command, folder), "--force"])
    assert res.exit_code == 0, res.output
    assert (folder / "notes.txt").read_text() == "my notes"
    marker = json.loads((folder / io.OUTPUT_MARKER).read_text())
    assert marker["command"] == command
    assert "notes.txt" not in marker["files"]
    assert sorted(marker["files"]) == sorted(set(_listing(folder)) - {"notes.txt",
                                                                      io.OUTPUT_MARKER})


@pytest.mark.parametrize("command", ["analyze", "reproduce"])
def test_a_users_file_is_never_replaced_even_with_force(tmp_path, command):
    folder = tmp_path / "mine"
    folder.mkdir()
    own = "analysis.json" if command == "analyze" else "summary.json"
    (folder / own).write_text("mine")
    _error([*_cmd(command, folder), "--force"], "holds files granex did not write")
    assert (folder / own).read_text() == "mine"
    assert _listing(folder) == [own]


@pytest.mark.slow
def test_rerun_into_a_granex_folder_says_what_it_replaced(tmp_path):
    out = tmp_path / "out"
    assert _run(_cmd("analyze", out)).exit_code == 0
    # every result file of the first run (not its .granex-output marker) is replaced by the second
    written = len([n for n in _listing(out) if not n.startswith(".")])
    assert written == 9  # analysis.json/.nc, report.html, series, spectrum, S(tau) png/svg
    (out / "notes.txt").write_text("added by the user")
    res = _run(_cmd("analyze", out))
    assert res.exit_code == 0, res.output
    assert f"replaced {written} file(s) of the previous granex output" in res.stdout
    assert "analysis.json" in res.stdout
    assert (out / "notes.txt").read_text() == "added by the user"
    assert _listing(tmp_path) == ["out"]


@pytest.mark.slow
def test_a_granex_folder_from_another_command_keeps_its_files(tmp_path):
    out = tmp_path / "out"
    assert _run(_cmd("analyze", out)).exit_code == 0
    assert _run(_cmd("fit", out)).exit_code == 0
    names = set(_listing(out))
    assert {"analysis.json", "fit.json"} <= names
    marker = json.loads((out / io.OUTPUT_MARKER).read_text())
    assert {"analysis.json", "fit.json"} <= set(marker["files"])


# --------------------------------------------------------------------------- the commit

_KILL_MID_COMMIT = textwrap.dedent("""
    import os, sys
    from granex.io import write
    out = sys.argv[1]
    real, moved = os.replace, []
    def replace(src, dst):
        real(src, dst)
        if "granex-commit" not in os.path.basename(src):  # a file of the output, not the journal
            moved.append(dst)
        if len(moved) == 2:  # two of the three files moved in, then killed, like SIGKILL
            os._exit(9)
    with write.output_directory(out) as stage:
        for name in ("a.txt", "b.txt", "c.txt"):
            (stage / name).write_text("new " + name)
        os.replace = replace
""")


def test_a_commit_killed_half_way_is_finished_by_the_next_run(tmp_path, _state_dir):
    out = tmp_path / "out"
    with io.output_directory(out) as stage:
        for name in ("a.txt", "b.txt", "c.txt"):
            (stage / name).write_text("old " + name)
    (out / "notes.txt").write_text("mine")
    env = {**os.environ, "PYTHONPATH": SRC, "GRANEX_STATE_DIR": str(_state_dir)}
    done = subprocess.run([sys.executable, "-c", _KILL_MID_COMMIT, str(out)], env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 9, done.stderr
    texts = sorted((out / n).read_text() for n in ("a.txt", "b.txt", "c.txt"))
    assert texts == ["new a.txt", "new b.txt", "old c.txt"]  # the reported mixed state
    assert (out / ".granex-commit").exists()                 # ... but it says so
    # the next granex output anywhere finishes the commit (the dead writer's staged folder)
    assert _run(["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "2s", "--seed", "1",
                 "-o", tmp_path / "s.nc"]).exit_code == 0
    assert [(out / n).read_text() for n in ("a.txt", "b.txt", "c.txt")] == \
        ["new a.txt", "new b.txt", "new c.txt"]
    assert (out / "notes.txt").read_text() == "mine"
    assert _listing(tmp_path) == ["out", "s.nc"]
    assert _listing(out) == [io.OUTPUT_MARKER, "a.txt", "b.txt", "c.txt", "notes.txt"]


_KILL_WRITING_THE_JOURNAL = textwrap.dedent("""
    import os, sys
    from granex.io import write
    real = os.fsync
    def fsync(fd):
        if "granex-commit" in os.readlink(f"/proc/self/fd/{fd}"):  # the journal's data
            os._exit(9)                                             # killed, like SIGKILL
        real(fd)
    with write.output_directory(sys.argv[1]) as stage:
        for name in ("a.txt", "b.txt"):
            (stage / name).write_text("new " + name)
        os.fsync = fsync
""")


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc/self/fd")
def test_a_commit_killed_writing_its_journal_leaves_the_old_folder_alone(tmp_path, _state_dir):
    # the crash-consistency test's kill at 0.865 s (a loaded machine): the journal's
    # temporary was left in the results folder, beside the old output
    out = tmp_path / "out"
    with io.output_directory(out) as stage:
        for name in ("a.txt", "b.txt"):
            (stage / name).write_text("old " + name)
    before = {n: (out / n).read_bytes() for n in _listing(out)}
    env = {**os.environ, "PYTHONPATH": SRC, "GRANEX_STATE_DIR": str(_state_dir)}
    done = subprocess.run([sys.executable, "-c", _KILL_WRITING_THE_JOURNAL, str(out)],
                          env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 9, done.stderr
    assert {n: (out / n).read_bytes() for n in _listing(out)} == before  # the old, alone
    # the next granex output cleans the dead writer's staged folder
    assert _run(["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "2s", "--seed", "1",
                 "-o", tmp_path / "s.nc"]).exit_code == 0
    assert _listing(tmp_path) == ["out", "s.nc"]
    assert {n: (out / n).read_bytes() for n in _listing(out)} == before


def test_a_new_folder_appears_whole_or_not_at_all(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="boom"), io.output_directory(out) as stage:
        (stage / "a.txt").write_text("a")
        raise RuntimeError("boom")
    assert _listing(tmp_path) == []


# --------------------------------------------------------------------------- temporaries

_KILLED_WRITER = textwrap.dedent("""
    import os, signal, sys
    from granex import io
    with io.atomic_path(sys.argv[1]) as tmp:
        tmp.write_bytes(b"x" * 100000)
        print(tmp, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
""")


def test_temporaries_of_a_killed_writer_are_cleaned_and_a_users_lookalike_is_not(
        tmp_path, _state_dir):
    env = {**os.environ, "PYTHONPATH": SRC, "GRANEX_STATE_DIR": str(_state_dir)}
    done = subprocess.run([sys.executable, "-c", _KILLED_WRITER, str(tmp_path / "k.nc")],
                          env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == -signal.SIGKILL
    left = Path(done.stdout.strip())
    assert left.exists() and left.name.startswith(".k.nc.") and left.name.endswith(".tmp")
    dead_pid = left.name.split(".")[3]
    # a user's files named like temporaries, one even with the dead writer's pid
    lookalikes = [tmp_path / ".notes.txt.99998.x.tmp",
                  tmp_path / f".mine.nc.{dead_pid}.abc123.tmp"]
    for p in lookalikes:
        p.write_text("mine")
    assert _run(["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "2s", "--seed", "1",
                 "-o", tmp_path / "s.nc"]).exit_code == 0
    assert not left.exists()
    assert all(p.read_text() == "mine" for p in lookalikes)


def test_a_recorded_temporary_replaced_by_a_users_file_is_kept(tmp_path, _state_dir):
    env = {**os.environ, "PYTHONPATH": SRC, "GRANEX_STATE_DIR": str(_state_dir)}
    done = subprocess.run([sys.executable, "-c", _KILLED_WRITER, str(tmp_path / "k.nc")],
                          env=env, capture_output=True, text=True, timeout=120)
    left = Path(done.stdout.strip())
    mine = tmp_path / "mine"
    mine.write_text("a user's file that happens to reuse the name")  # another inode ...
    os.replace(mine, left)  # ... (created while the temporary still held its own)
    assert io.clean_stale_temporaries() == []
    assert left.exists()


_SIGTERM_DURING_WRITE = textwrap.dedent("""
    import os, signal, sys, time
    import xarray as xr
    from granex import cli
    real = xr.Dataset.to_netcdf
    def slow(self, *args, **kwargs):
        out = real(self, *args, **kwargs)
        os.kill(os.getpid(), signal.SIGTERM)   # SIGTERM while the temporary is being written
        time.sleep(30)
        return out
    xr.Dataset.to_netcdf = slow
    cli.main(["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "60s", "--seed", "1",
              "-o", sys.argv[1]])
""")


def test_sigterm_during_the_write_leaves_no_temporary(tmp_path, _state_dir):
    env = {**os.environ, "PYTHONPATH": SRC, "GRANEX_STATE_DIR": str(_state_dir)}
    done = subprocess.run([sys.executable, "-c", _SIGTERM_DURING_WRITE, str(tmp_path / "k.nc")],
                          env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 128 + signal.SIGTERM, done.stderr
    assert "granex: terminated" in done.stderr and "Traceback" not in done.stderr
    assert _listing(tmp_path) == []


# --------------------------------------------------------------------------- report figures

def _results(tmp_path: Path, figures) -> Path:
    d = tmp_path / "results"
    d.mkdir()
    (d / "summary.json").write_text(json.dumps({"figures": figures}))
    return d


def test_report_refuses_a_figure_outside_its_folder(tmp_path):
    (tmp_path / "secret.png").write_bytes(b"\x89PNG secret")
    d = _results(tmp_path, [{"stem": "../secret", "title": "t", "caption": "c"}])
    _error(["report", d], "a figure outside the results folder: '../secret'")
    assert not (d / "report.html").exists()


def test_report_refuses_a_figure_linked_outside_its_folder(tmp_path):
    (tmp_path / "secret.png").write_bytes(b"\x89PNG secret")
    d = _results(tmp_path, [{"stem": "fig", "title": "t", "caption": "c"}])
    (d / "fig.png").symlink_to(tmp_path / "secret.png")
    _error(["report", d], "a figure outside the results folder: 'fig'")


def test_report_inlines_a_figure_inside_its_folder(tmp_path):
    d = _results(tmp_path, [{"stem": "fig", "title": "t", "caption": "c"}])
    (d / "fig.png").write_bytes(b"\x89PNG\r\n\x1a\n inside")  # a PNG signature
    assert _run(["report", d]).exit_code == 0
    assert "data:image/png;base64," in (d / "report.html").read_text()
