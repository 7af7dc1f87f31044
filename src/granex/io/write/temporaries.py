"""Atomic files: a temporary next to the destination, renamed into place (see :mod:`granex.io`).

:func:`atomic_path` (one file), :func:`staged_outputs` (a group of files: all appear, or none)
and :func:`clean_stale_temporaries` (the temporaries of writers that were killed).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from granex.io.write._commit import finish_commit_of
from granex.io.write._registry import (
    TMP_NAME,
    pid_alive,
    register,
    registry_state,
    state_dir,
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
    """Remove the temporaries of granex writers that are no longer running.

    Only files (and staged folders) recorded by a dead granex process, still at the recorded
    path with the recorded inode and named ``.<name>.<pid>.<random>.tmp``, are removed; the
    staged folder of an interrupted commit is moved in instead (the commit is finished).
    Called by every output granex writes (at most once a second); callable at any time.

    Returns
    -------
    list of Path
        The temporaries removed.
    """
    removed: list[Path] = []
    d = state_dir()
    try:
        lists = sorted(d.glob("*.tmplist"))
    except OSError:
        return removed
    for lst in lists:
        try:
            pid = int(lst.name.split(".", 1)[0])
        except ValueError:
            continue
        if pid == os.getpid() or pid_alive(pid):
            continue
        try:
            lines = lst.read_text(encoding="utf-8").splitlines()
        except OSError:
            continue
        for line in lines:
            try:
                rec = json.loads(line)
                path = Path(rec["path"])
                dev, ino = int(rec["dev"]), int(rec["ino"])
            except (ValueError, KeyError, TypeError):
                continue
            m = TMP_NAME.match(path.name)
            if m is None or int(m.group(1)) != pid:
                continue
            try:
                st = os.lstat(path)
            except OSError:
                continue
            if (st.st_dev, st.st_ino) != (dev, ino):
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
