"""The state directory's records decide nothing they cannot prove (issue 29, item 2 of the
adversarial round): a live writer in another PID namespace or on another host keeps its
temporaries and its commit; foreign lists and forged records are never followed; a relative
``XDG_CACHE_HOME`` is not used. Real processes throughout; "another host" and "another PID
namespace" are made with ``unshare`` (skipped where it is not allowed).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from click.testing import CliRunner

from granex import cli, io

SRC = str(Path(__file__).resolve().parents[2] / "src")


@pytest.fixture
def state(tmp_path, monkeypatch):
    d = tmp_path / "_state"
    monkeypatch.setenv("GRANEX_STATE_DIR", str(d))
    return d


def _env(state):
    return {**os.environ, "PYTHONPATH": SRC, "GRANEX_STATE_DIR": str(state)}


def _unshare(*options) -> list[str]:
    """argv prefix of a command in new namespaces, or skip where unshare is not allowed."""
    exe = shutil.which("unshare")
    if exe is None or subprocess.run([exe, *options, "true"], capture_output=True,
                                     timeout=30).returncode != 0:
        pytest.skip(f"unshare {' '.join(options)} is not allowed here")
    return [exe, *options]


def _far_pid_shell(script: str) -> list[str]:
    """A shell that starts Python in its new PID namespace at a pid near pid_max (no process
    of this namespace has it: the old check took the writer for dead)."""
    top = int(Path("/proc/sys/kernel/pid_max").read_text()) - 8
    return ["sh", "-c", f"echo {top} > /proc/sys/kernel/ns_last_pid; "
                        f"{sys.executable} -c {_quote(script)} \"$@\"", "sh"]


def _quote(text: str) -> str:
    return "'" + text.replace("'", "'\\''") + "'"


_LIVE_WRITER = textwrap.dedent("""
    import os, sys
    from granex import io
    with io.atomic_path(sys.argv[1]) as tmp:
        tmp.write_bytes(b"half")
        print(tmp, os.getpid(), flush=True)
        sys.stdin.readline()   # alive, writing, until told to go on
        tmp.write_bytes(b"whole")
    print("done", flush=True)
""")


@pytest.mark.parametrize("options", [("--pid", "--fork"), ("--pid", "--fork", "--uts")])
def test_a_live_writer_in_another_namespace_keeps_its_temporary(tmp_path, state, options):
    prefix = _unshare(*options)
    argv = [*prefix, *(_far_pid_shell("import socket; socket.sethostname('othernode'); "
                                      "exec(open(__import__('sys').argv[1]).read())")
                       if "--uts" in options else _far_pid_shell(
                           "exec(open(__import__('sys').argv[1]).read())"))]
    script = tmp_path / "writer.py"
    script.write_text(_LIVE_WRITER.replace("sys.argv[1]", "sys.argv[2]"))
    out = tmp_path / "out.nc"
    writer = subprocess.Popen([*argv, str(script), str(out)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=_env(state))
    try:
        tmp, pid = writer.stdout.readline().split()
        assert int(pid) > 1000 and Path(tmp).exists(), writer.stderr.read()
        io.clean_stale_temporaries()  # what every other granex output does first
        assert Path(tmp).exists()  # the live writer's temporary stays
        stdout, stderr = writer.communicate("\n", timeout=60)
    finally:
        writer.kill()
    assert writer.returncode == 0 and "done" in stdout, stderr
    assert out.read_bytes() == b"whole"


_KILLED = textwrap.dedent("""
    import os, signal, sys
    from granex import io
    with io.atomic_path(sys.argv[1]) as tmp:
        print(tmp, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
""")


def test_a_dead_writer_of_another_host_is_left_alone_and_of_this_one_cleaned(tmp_path, state):
    prefix = _unshare("--uts")
    other = subprocess.run([*prefix, sys.executable, "-c",
                            "import socket, sys; socket.sethostname('othernode'); "
                            f"exec({_KILLED!r})", str(tmp_path / "a.nc")],
                           capture_output=True, text=True, env=_env(state), timeout=120)
    here = subprocess.run([sys.executable, "-c", _KILLED, str(tmp_path / "b.nc")],
                          capture_output=True, text=True, env=_env(state), timeout=120)
    theirs, ours = Path(other.stdout.strip()), Path(here.stdout.strip())
    assert theirs.exists() and ours.exists(), (other.stderr, here.stderr)
    assert io.clean_stale_temporaries() == [ours]  # its writer may still run on othernode
    assert theirs.exists() and not ours.exists()


def test_foreign_lists_and_forged_records_are_not_followed(tmp_path, state):
    done = subprocess.run([sys.executable, "-c", _KILLED, str(tmp_path / "k.nc")],
                          capture_output=True, text=True, env=_env(state), timeout=120)
    left = Path(done.stdout.strip())
    pid = int(left.name.split(".")[3])
    (lst,) = state.glob("*.tmplist")
    header = lst.read_text().splitlines()[0]
    mine = tmp_path / f".notes.txt.{pid}.abc.tmp"  # named like a temporary of the dead writer
    mine.write_text("mine")
    st = os.stat(mine)
    record = {"path": str(mine), "dev": st.st_dev, "ino": st.st_ino}
    # a list of the old format and a forged one of the new (no valid HMAC), and a user's
    # file named like an old list in a state directory set to the wrong folder
    (state / f"{pid}.tmplist").write_text(json.dumps(record) + "\n")
    (state / f"{pid}.0123456789abcdef.tmplist").write_text(
        header + "\n" + json.dumps({**record, "mac": "0" * 64}) + "\n")
    (state / "12345.tmplist").write_text("a user's file\n")
    assert io.clean_stale_temporaries() == [left]
    assert mine.read_text() == "mine"
    assert (state / "12345.tmplist").read_text() == "a user's file\n"


def test_a_relative_xdg_cache_home_is_not_used(tmp_path):
    work, home = tmp_path / "work", tmp_path / "home"
    work.mkdir()
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "GRANEX_STATE_DIR"}
    env.update(PYTHONPATH=SRC, XDG_CACHE_HOME="cache", HOME=str(home))
    done = subprocess.run([sys.executable, "-c", "from granex import io; "
                           "io.write_text('out.txt', 'x')"], cwd=work, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in work.iterdir()) == ["out.txt"]
    assert (home / ".cache" / "granex" / "writers").is_dir()


_PAUSED_COMMIT = textwrap.dedent("""
    import os, sys
    from granex.io import write
    replace = os.replace
    def paused(src, dst):
        replace(src, dst)
        if str(dst).endswith("a.txt"):
            print("moving", flush=True)
            sys.stdin.readline()      # alive, mid-commit, until told to go on
    with write.output_directory(sys.argv[2]) as stage:
        for name in ("a.txt", "b.txt"):
            (stage / name).write_text("new " + name)
        os.replace = paused
    os.replace = replace
    print("done", flush=True)
""")


def test_a_live_commit_in_another_pid_namespace_is_not_finished_by_another_run(tmp_path,
                                                                               state):
    prefix = _unshare("--pid", "--fork")
    out = tmp_path / "out"
    with io.output_directory(out) as stage:
        for name in ("a.txt", "b.txt"):
            (stage / name).write_text("old " + name)
    script = tmp_path / "commit.py"
    script.write_text(_PAUSED_COMMIT)
    writer = subprocess.Popen([*prefix, *_far_pid_shell(
        "exec(open(__import__('sys').argv[1]).read())"), str(script), str(out)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=_env(state))
    try:
        assert writer.stdout.readline().strip() == "moving", writer.stderr.read()
        res = CliRunner().invoke(cli.main, ["model", "--points", "5", "-f", "113Hz",
                                            "--out", str(out)])
        assert res.exit_code != 0 and "being written by another granex process" in res.stderr
        stdout, stderr = writer.communicate("\n", timeout=60)
    finally:
        writer.kill()
    assert writer.returncode == 0 and "done" in stdout, stderr
    assert [(out / n).read_text() for n in ("a.txt", "b.txt")] == ["new a.txt", "new b.txt"]
    assert not (out / ".granex-commit").exists()


def test_writers_started_together_share_one_whole_key(tmp_path, state):
    state.mkdir()
    code = ("from granex.io.write import _registry; "
            "print(_registry.state_key(create=True).hex())")
    runs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                             text=True, env=_env(state)) for _ in range(6)]
    keys = {r.communicate(timeout=120)[0].strip() for r in runs}
    assert len(keys) == 1 and len(bytes.fromhex(keys.pop())) == 32
    assert sorted(p.name for p in state.iterdir()) == [".key"]
    assert (state / ".key").stat().st_mode & 0o777 == 0o600


def test_a_second_commit_into_a_folder_being_committed_is_refused_and_leaves_nothing(
        tmp_path, state):
    """Issue 29 item 8: two commits into one folder at once. A real writer is paused half way
    through its commit (holding the folder's lock); a second granex output into that folder
    is refused naming the other writer, its staged folder is removed, and the first one's
    commit completes with its own files."""
    out = tmp_path / "out"
    with io.output_directory(out) as stage:
        for name in ("a.txt", "b.txt"):
            (stage / name).write_text("old " + name)
    script = tmp_path / "commit.py"
    script.write_text(_PAUSED_COMMIT)
    writer = subprocess.Popen([sys.executable, "-c",
                               "exec(open(__import__('sys').argv[1]).read())", str(script),
                               str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=_env(state))
    try:
        assert writer.stdout.readline().strip() == "moving", writer.stderr.read()
        before = sorted(p.name for p in tmp_path.iterdir())
        res = CliRunner().invoke(cli.main, ["model", "--points", "5", "-f", "113Hz",
                                            "--out", str(out)])
        assert res.exit_code != 0 and "being written by another granex process" in res.stderr
        assert sorted(p.name for p in tmp_path.iterdir()) == before  # no staged folder left
        stdout, stderr = writer.communicate("\n", timeout=60)
    finally:
        writer.kill()
    assert writer.returncode == 0 and "done" in stdout, stderr
    assert [(out / n).read_text() for n in ("a.txt", "b.txt")] == ["new a.txt", "new b.txt"]
    assert not (out / "model.json").exists() and not (out / ".granex-commit").exists()


def test_a_journal_whose_pid_is_reused_by_a_live_process_is_finished(tmp_path, state):
    """Issue 29 item 15: a commit killed half way whose pid now belongs to another live
    process (a pid reused, after a reboot or not) no longer refuses the folder for ever: the
    folder's lock is free, so the next output finishes the commit, then writes its own."""
    import signal

    out = tmp_path / "out"
    with io.output_directory(out) as stage:
        for name in ("a.txt", "b.txt"):
            (stage / name).write_text("old " + name)
    script = tmp_path / "commit.py"
    script.write_text(_PAUSED_COMMIT)
    writer = subprocess.Popen([sys.executable, "-c",
                               "exec(open(__import__('sys').argv[1]).read())", str(script),
                               str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=_env(state))
    assert writer.stdout.readline().strip() == "moving", writer.stderr.read()
    writer.send_signal(signal.SIGKILL)  # half committed: a.txt new, b.txt old
    writer.wait(timeout=30)
    journal = json.loads((out / ".granex-commit").read_text())
    live = os.getpid()  # the dead writer's pid, now this live process's
    staged = tmp_path / journal["staged"]
    reused = journal["staged"].replace(f".{journal['pid']}.", f".{live}.")
    staged.rename(tmp_path / reused)
    (out / ".granex-commit").write_text(json.dumps({**journal, "pid": live,
                                                    "staged": reused}))
    res = CliRunner().invoke(cli.main, ["model", "--points", "5", "-f", "113Hz", "--force",
                                        "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert [(out / n).read_text() for n in ("a.txt", "b.txt")] == ["new a.txt", "new b.txt"]
    assert (out / "model.json").is_file() and not (out / ".granex-commit").exists()
    assert not (tmp_path / reused).exists()
