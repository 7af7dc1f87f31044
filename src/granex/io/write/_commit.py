"""The commit journal of a results folder: finishing a commit that a killed writer left.

:func:`granex.io.write.folders.output_directory` moves the files of a new output into an
existing folder one after another; the journal (``.granex-commit`` in the folder) lists them
while it does, so that the next output into the folder, or
:func:`granex.io.write.temporaries.clean_stale_temporaries`, can finish the commit.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
from collections.abc import Iterator
from pathlib import Path

from granex.io.write._registry import (
    TMP_NAME,
    identity,
    pid_alive,
    try_lock,
    writer_dead,
)

__all__ = ["JOURNAL", "finish_commit_of", "journal_record", "lock_folder", "move_in",
           "recover", "safe_relative", "signals_deferred"]


#: the commit journal: present only while (or if interrupted while) files are moved in
JOURNAL = ".granex-commit"


def safe_relative(name: str) -> bool:
    parts = Path(name).parts
    return bool(parts) and not Path(name).is_absolute() and ".." not in parts


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP while a commit renames files (delivered after it)."""
    sigs = {signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", signal.SIGTERM)}
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def move_in(staged: Path, dest: Path, files: list[str]) -> None:
    for rel in files:
        src = staged / rel
        if not os.path.lexists(src):
            continue  # moved before an interruption
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(src, target)


def lock_folder(dest: Path) -> int:
    """Take the commit lock of a results folder (an ``flock`` on the folder itself); its fd.

    Where the file system has no locks the fd is returned unlocked (the journal's host, boot
    and pid then decide, :func:`granex.io.write._registry.writer_dead`).

    Raises
    ------
    OSError
        Another granex process is committing into ``dest``.
    """
    fd = os.open(dest, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    if try_lock(fd) is False:
        os.close(fd)
        raise OSError(f"{str(dest)!r} is being written by another granex process: wait for it "
                      "to finish, or choose another output folder")
    return fd


def journal_record(staged: Path, files: list[str]) -> dict:
    """The journal of a commit: the staged folder, the files, and where its writer runs."""
    return {"staged": staged.name, "files": files, **identity(), "pid": os.getpid()}


def recover(dest: Path) -> bool:
    """Finish a commit into ``dest`` that was interrupted (its journal is still there).

    Its writer must be known dead: the folder's commit lock is free (or, without locks, its
    pid is gone on this host and boot), or the machine rebooted since. A journal of another
    host is not finished here (its writer may still run there).
    """
    journal = dest / JOURNAL
    try:
        rec = json.loads(journal.read_text(encoding="utf-8"))
        staged_name, pid, files = rec["staged"], int(rec["pid"]), list(rec["files"])
    except FileNotFoundError:
        return False
    except (OSError, ValueError, KeyError, TypeError):
        return False  # not a journal granex wrote: leave it alone
    m = TMP_NAME.match(staged_name) if isinstance(staged_name, str) else None
    if m is None or "/" in staged_name or int(m.group(1)) != pid or \
            not all(isinstance(f, str) and safe_relative(f) for f in files):
        return False
    fd = os.open(dest, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        free = try_lock(fd)
        dead = writer_dead(rec, free) if "host" in rec else (
            free if free is not None else pid == os.getpid() or not pid_alive(pid))
        if dead is False:
            raise OSError(f"{str(dest)!r} is being written by another granex process "
                          f"(pid {pid}): wait for it to finish, or choose another output folder")
        if dead is None:
            raise OSError(f"{str(dest)!r} holds a commit granex left unfinished on host "
                          f"{rec.get('host')!r}: run any granex output there to finish it "
                          "(its writer may still be running there)")
        staged = dest.parent / staged_name
        with signals_deferred():
            if staged.is_dir():
                move_in(staged, dest, files)
            journal.unlink()
    finally:
        os.close(fd)
    shutil.rmtree(staged, ignore_errors=True)
    return True


def finish_commit_of(staged: Path) -> bool:
    """If ``staged`` is the staged folder of an interrupted commit, finish that commit."""
    m = TMP_NAME.match(staged.name)
    suffix = f".{m.group(1)}." if m else None
    if suffix is None or suffix not in staged.name:
        return False
    dest = staged.parent / staged.name[1:staged.name.rindex(suffix)]
    try:
        rec = json.loads((dest / JOURNAL).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(rec, dict) and rec.get("staged") == staged.name and recover(dest)
