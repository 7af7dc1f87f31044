"""Atomic files: a temporary next to the destination, renamed into place (see :mod:`granex.io`).

:func:`atomic_path` (one file), :func:`staged_outputs` (a group of files: all appear, or none)
and :func:`clean_stale_temporaries` (the temporaries of writers that were killed).
"""

from __future__ import annotations

import contextlib
import hmac
import json
import os
import shutil
import stat
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from granex.io.write._commit import finish_commit_of
from granex.io.write._registry import (
    LIST_FORMAT,
    LIST_NAME,
    TMP_NAME,
    record_mac,
    register,
    registry_state,
    state_dir,
    state_key,
    try_lock,
    writer_dead,
)

__all__ = ["atomic_path", "clean_stale_temporaries", "staged_outputs"]


def current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def unwritable(dest: Path, parent: Path, exc: OSError) -> OSError:
    """The error for an output that cannot be created: it names the output, not the temporary."""
    reason = exc.strerror or type(exc).__name__
    return OSError(f"cannot write {str(dest)!r}: {str(parent)!r} is not writable ({reason}); "
                   "choose a writable location")


def clean_stale_temporaries() -> list[Path]:
    """Remove the temporaries of granex writers that are known to be dead.

    Only granex's own records of this host are followed (see :mod:`granex.io.write._registry`):
    a list of this user whose header names this host, whose writer's boot is over or whose
    lock is free; each record's HMAC checked; a file (or staged folder) removed only when it
    is still at the recorded path with the recorded inode, is this user's, and is named
    ``.<name>.<pid>.<random>.tmp`` with the writer's pid. The staged folder of an interrupted
    commit is moved in instead (the commit is finished). Anything else stays, lists of
    another host included. Called by every output granex writes (at most once a second);
    callable at any time.

    Returns
    -------
    list of Path
        The temporaries removed.
    """
    removed: list[Path] = []
    key = state_key(create=False)
    try:
        names = sorted(os.listdir(state_dir()))
    except OSError:
        return removed
    if key is None:
        return removed
    for name in names:
        m = LIST_NAME.match(name)
        if m is None or int(m.group(1)) == os.getpid():
            continue
        lst = state_dir() / name
        try:
            fd = os.open(lst, os.O_RDWR | getattr(os, "O_NOFOLLOW", 0))
        except OSError:
            continue
        with os.fdopen(fd, "r", encoding="utf-8") as fh:
            st = os.fstat(fd)
            if not stat.S_ISREG(st.st_mode) or st.st_uid != os.getuid():
                continue
            free = try_lock(fd)
            try:
                lines = fh.read().splitlines()
                header = json.loads(lines[0]) if lines else None
            except (OSError, ValueError):
                continue
            if not isinstance(header, dict) or header.get("format") != LIST_FORMAT or \
                    header.get("pid") != int(m.group(1)) or not writer_dead(header, free):
                continue
            for line in lines[1:]:
                path = _stale_temporary(line, key, header["pid"])
                if path is None:
                    continue
                try:
                    if path.is_dir() and not path.is_symlink() and finish_commit_of(path):
                        removed.append(path)
                    elif path.is_dir() and not path.is_symlink():
                        shutil.rmtree(path)
                    else:
                        path.unlink()
                    removed.append(path)
                except OSError:
                    continue
            with contextlib.suppress(OSError):
                lst.unlink()
    return removed


def _stale_temporary(line: str, key: bytes, pid: int) -> Path | None:
    """The temporary a list's record names, if granex recorded it and it is still there."""
    try:
        rec = json.loads(line)
        path, dev, ino, mac = Path(rec["path"]), int(rec["dev"]), int(rec["ino"]), rec["mac"]
    except (ValueError, KeyError, TypeError):
        return None
    m = TMP_NAME.match(path.name)
    if m is None or int(m.group(1)) != pid or not isinstance(mac, str) or \
            not hmac.compare_digest(mac, record_mac(key, str(path), dev, ino)):
        return None
    try:
        st = os.lstat(path)
    except OSError:
        return None
    if (st.st_dev, st.st_ino) != (dev, ino) or st.st_uid != os.getuid():
        return None
    return path


def clean_once() -> None:
    """:func:`clean_stale_temporaries` when a writer started since the last time, else at most
    once a second (a sweep writes many files)."""
    now = time.monotonic()
    try:  # a new writer's list changes the folder's mtime: then clean at once
        stamp = os.stat(state_dir()).st_mtime_ns
    except OSError:
        return
    if now - registry_state["cleaned"] >= 1.0 or stamp != registry_state.get("stamp"):
        registry_state["cleaned"] = now
        registry_state["stamp"] = stamp
        clean_stale_temporaries()


def _mkstemp_next_to(dest: Path) -> Path:
    """A new empty file next to ``dest`` with the permissions a plain ``open`` would give.

    Named ``.<name>.<pid>.<random>.tmp`` and recorded for :func:`clean_stale_temporaries`.
    """
    clean_once()
    parent = dest.parent if str(dest.parent) else Path(".")
    if not parent.is_dir():
        raise FileNotFoundError(f"output directory {str(parent)!r} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.{os.getpid()}.", suffix=".tmp",
                                   dir=parent)
    except OSError as exc:
        raise unwritable(dest, parent, exc) from exc
    os.close(fd)
    register(Path(tmp))
    os.chmod(tmp, 0o666 & ~current_umask())
    return Path(tmp)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success move it onto ``path``.

    The temporary file lives in the destination directory (so ``os.replace`` is an atomic
    rename on the same file system). If the body raises, the temporary file is removed and
    ``path`` is left as it was.
    """
    dest = Path(path)
    tmp_path = _mkstemp_next_to(dest)
    try:
        yield tmp_path
        os.replace(tmp_path, dest)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


class _Stage:
    def __init__(self) -> None:
        self.pending: list[tuple[Path, Path]] = []

    def path(self, dest: str | os.PathLike) -> Path:
        """A temporary path that becomes ``dest`` when the stage commits."""
        dest = Path(dest)
        tmp = _mkstemp_next_to(dest)
        self.pending.append((tmp, dest))
        return tmp


@contextlib.contextmanager
def staged_outputs() -> Iterator[_Stage]:
    """Group several output files so that all of them appear, or none.

    Examples
    --------
    >>> with staged_outputs() as stage:                      # doctest: +SKIP
    ...     write_json(stage.path("out.json"), summary)
    ...     fig.savefig(stage.path("spectrum.png"), format="png")
    """
    stage = _Stage()
    try:
        yield stage
        for tmp, dest in stage.pending:
            os.replace(tmp, dest)
    except BaseException:
        # a failed rename (say, the destination turned into a directory) leaves no temporary
        for tmp, _ in stage.pending:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        raise
