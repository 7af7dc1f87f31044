"""Results folders, all or nothing: :func:`output_directory` and its rules (see :mod:`granex.io`).

:func:`check_output_directory` refuses a folder granex must not write into before any work is
done; :func:`output_directory` builds the folder in a temporary sibling and moves it into place,
with :data:`OUTPUT_MARKER` listing granex's files in it.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from granex import __version__
from granex.errors import InputFileError
from granex.io.write._commit import (
    JOURNAL,
    journal_record,
    lock_folder,
    move_in,
    recover,
    safe_relative,
    signals_deferred,
)
from granex.io.write._registry import register
from granex.io.write.files import write_bytes
from granex.io.write.temporaries import clean_once, current_umask, unwritable

__all__ = ["OUTPUT_MARKER", "OutputDirectory", "check_output_directory", "check_output_name",
           "output_directory"]

#: bytes a temporary's name adds to its destination's (``.NAME.<pid>.<8 random>.tmp``)
TEMPORARY_EXTRA = 22


def check_output_name(path: str | os.PathLike, what: str = "output") -> None:
    """Refuse, before any work, an output path that cannot be written as given.

    Its text must be UTF-8 (it is written into granex's JSON records), its last name short
    enough for the folder's file system with granex's temporary (:data:`TEMPORARY_EXTRA`
    bytes more), and it must not be a symbolic link (a dangling one included): granex
    replaces its outputs by renaming, which would replace the link, not what it points to.

    Raises
    ------
    granex.errors.InputFileError
        Naming the path, the problem and what to give instead.
    """
    dest = Path(path)
    try:
        str(dest).encode("utf-8")
    except UnicodeEncodeError:
        raise InputFileError(f"the {what} path {os.fsencode(dest)!r} is not UTF-8 text",
                             "give a name in UTF-8 characters") from None
    parent = dest.parent if str(dest.parent) else Path(".")
    try:
        limit = os.pathconf(parent, "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    size = len(os.fsencode(dest.name))
    if size + TEMPORARY_EXTRA > limit:
        raise InputFileError(
            f"the {what} name {dest.name[:24]!r}... is {size} bytes; with the "
            f"{TEMPORARY_EXTRA} bytes of granex's temporary it exceeds the {limit} a name may "
            f"have in {str(parent)!r}", f"give a name of at most {limit - TEMPORARY_EXTRA} "
            "bytes")
    if dest.is_symlink():
        target = os.readlink(dest)
        if dest.exists():
            raise InputFileError(f"the {what} {str(dest)!r} is a symbolic link (to {target!r})",
                                 f"give what it points to ({str(dest.resolve())!r}) or another "
                                 "name: granex replaces its outputs, not the links to them")
        raise InputFileError(f"the {what} {str(dest)!r} is a symbolic link to {target!r}, "
                             "which does not exist", f"remove the link, or give another {what}")


# --------------------------------------------------------------------------- output folders

#: the file granex writes into every results folder it creates: JSON listing granex's files
OUTPUT_MARKER = ".granex-output"
_MARKER_FORMAT = "granex-output/1"


def _read_marker(dest: Path) -> set[str] | None:
    """The files granex lists as its own in ``dest``'s marker, or None (no valid marker)."""
    try:
        rec = json.loads((dest / OUTPUT_MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or rec.get("format") != _MARKER_FORMAT or \
            not isinstance(rec.get("files"), list):
        return None
    return {f for f in rec["files"] if isinstance(f, str) and safe_relative(f)}


def _is_root(dest: Path) -> bool:
    resolved = dest.resolve()
    return resolved == Path(resolved.anchor)


def _entries(dest: Path) -> set[str]:
    """The entries of an existing folder, granex's bookkeeping files left out."""
    return set(os.listdir(dest)) - {OUTPUT_MARKER, JOURNAL}


def check_output_directory(path: str | os.PathLike, *, force: bool = False,
                           names: Iterable[str] = ()) -> None:
    """Refuse an output folder granex must not write into, before any work is done.

    The rules (the same for ``granex reproduce``, ``analyze``, ``fit`` and ``model``):

    - never the file system root;
    - the parent folder must exist (granex creates the last component only);
    - a new or empty folder is used as is; a folder written by granex (it holds
      :data:`OUTPUT_MARKER`) gets the new files, replacing granex's files of the same names;
    - any other non-empty folder is refused unless ``force``; with ``force`` granex's files are
      added to it;
    - a file granex did not write is never replaced, with or without ``force``.

    Parameters
    ----------
    path : path-like
        The output folder.
    force : bool
        Allow a non-empty folder granex did not create.
    names : sequence of str, optional
        Names of the files the command will write (checked against the user's files now,
        rather than after the computation).

    Raises
    ------
    granex.errors.InputFileError
        A folder that is refused, with the reason and what to do.
    FileExistsError
        ``path`` is an existing file.
    FileNotFoundError
        The parent folder does not exist.
    """
    dest = Path(path)
    if _is_root(dest):
        raise InputFileError(f"refusing to write results into the file system root "
                             f"{str(dest.resolve())!r}",
                             "give a folder for them, e.g. --out results")
    check_output_name(dest, "output folder")
    if dest.exists() and not dest.is_dir():
        raise FileExistsError(f"{str(dest)!r} exists and is not a directory")
    parent = dest.parent if str(dest.parent) else Path(".")
    if not parent.is_dir():
        raise FileNotFoundError(f"parent directory {str(parent)!r} of the output does not "
                                "exist (granex creates the output folder, not its parents)")
    if not dest.is_dir():
        return
    entries = _entries(dest)
    if not entries:
        return
    owned = _read_marker(dest)
    if owned is None and not force:
        shown = ", ".join(sorted(entries)[:3]) + (", ..." if len(entries) > 3 else "")
        raise InputFileError(
            f"{str(dest)!r} is not empty ({shown}) and is not a granex output folder (no "
            f"{OUTPUT_MARKER})", "give a new or empty folder, or --force to add granex's files "
            "to it; a file of yours is never replaced")
    folders = sorted(n for n in (owned or ()) if (dest / n).is_dir())
    if folders:  # the commit would stop half way at it
        raise InputFileError(f"{str(dest / folders[0])!r} is a folder where granex's file of "
                             "that name was", "move it away (granex replaces its own files, "
                             "never a folder of yours), or choose another output folder")
    clash = sorted(n for n in names if os.path.lexists(dest / n) and n not in (owned or set()))
    if clash:
        raise InputFileError(f"{str(dest)!r} holds files granex did not write that the output "
                             f"would replace: {', '.join(clash)}",
                             "move them away, or choose another output folder")


class OutputDirectory:
    """The staging folder of :func:`output_directory`; ``stage / "name"`` is a path in it.

    After the ``with`` block, :attr:`replaced` lists the files of a previous granex output
    that the new ones replaced, and :attr:`path` is the final folder.
    """

    def __init__(self, tmp: Path, dest: Path) -> None:
        self.tmp = tmp
        self.path = dest
        self.replaced: list[str] = []
        self.recovered = False

    def __truediv__(self, other: str | os.PathLike) -> Path:
        return self.tmp / other

    def __fspath__(self) -> str:
        return os.fspath(self.tmp)

    def __str__(self) -> str:
        return str(self.tmp)

    def __repr__(self) -> str:
        return f"OutputDirectory({str(self.path)!r}, staged in {self.tmp.name!r})"


def _files_under(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if not p.is_dir())


def _write_marker(folder: Path, files: set[str], command: str) -> None:
    rec = {"format": _MARKER_FORMAT, "command": command, "granex_version": __version__,
           "files": sorted(files)}
    (folder / OUTPUT_MARKER).write_text(json.dumps(rec, indent=1) + "\n", encoding="utf-8")


@contextlib.contextmanager
def output_directory(path: str | os.PathLike, *, force: bool = False,
                     command: str = "granex") -> Iterator[OutputDirectory]:
    """Build a results folder in a temporary sibling, then move it into place, all or nothing.

    The folder rules are those of :func:`check_output_directory` (never the root, the parent
    must exist, a non-empty folder not written by granex only with ``force``, a user's file
    never replaced). The folder gets :data:`OUTPUT_MARKER`, the list of granex's files in it.

    A new (or empty) folder is one rename of the staged folder. Into an existing folder, the
    new files are renamed in one after another with SIGINT/SIGTERM/SIGHUP held until the last
    one, after a journal listing them is written; if the process is killed outright in that
    window, the next output into the same folder finishes the commit first. The user's files
    in the folder stay where they are. If the body raises, nothing in ``path`` changes and the
    staged folder is removed.

    Parameters
    ----------
    path : path-like
        The results folder.
    force : bool
        Allow a non-empty folder that granex did not create.
    command : str
        The command recorded in the marker.

    Yields
    ------
    OutputDirectory
        ``stage / "name"`` is where to write ``name``; after the block, ``stage.replaced``
        lists the previous granex files that were replaced.
    """
    clean_once()
    dest = Path(path)
    recovered = dest.is_dir() and recover(dest)
    check_output_directory(dest, force=force)
    parent = dest.parent if str(dest.parent) else Path(".")
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.{os.getpid()}.", suffix=".tmp",
                                    dir=parent))
    except OSError as exc:
        raise unwritable(dest, parent, exc) from exc
    register(tmp)
    os.chmod(tmp, 0o777 & ~current_umask())
    stage = OutputDirectory(tmp, dest)
    stage.recovered = recovered
    try:
        yield stage
        new = set(_files_under(tmp)) - {OUTPUT_MARKER, JOURNAL}
        if dest.is_dir() and not _entries(dest) and not os.path.lexists(dest / JOURNAL):
            with contextlib.suppress(FileNotFoundError):
                (dest / OUTPUT_MARKER).unlink()
            dest.rmdir()
        if not dest.exists():
            _write_marker(tmp, new, command)
            os.rename(tmp, dest)
            return
        check_output_directory(dest, force=force, names=sorted(new))
        owned = _read_marker(dest) or set()
        stage.replaced = sorted(n for n in new if n in owned and os.path.lexists(dest / n))
        _write_marker(tmp, owned | new, command)
        files = sorted(new) + [OUTPUT_MARKER]
        lock = lock_folder(dest)  # one commit into a folder at a time: another one waits
        try:
            # written in the staged folder and renamed in: a kill while it is written leaves
            # no temporary in ``dest`` (only the staged folder, which the next run cleans)
            write_bytes(tmp / JOURNAL, json.dumps(journal_record(tmp, files)).encode(),
                        fsync=True)
            os.replace(tmp / JOURNAL, dest / JOURNAL)
        except BaseException:
            os.close(lock)
            raise
    except OSError as exc:  # a refusal while staging names the output, not the staged copy
        shutil.rmtree(tmp, ignore_errors=True)
        inside = exc.filename is not None and Path(exc.filename).is_relative_to(tmp)
        if not inside:
            raise
        raise OSError(exc.errno, exc.strerror,
                      str(dest / Path(exc.filename).relative_to(tmp))) from exc
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    # from here on the commit goes forward: a failure leaves the journal and the staged folder
    # for the next output into ``dest`` to finish (:func:`recover`), never a mixed folder
    # with nothing to say so; the folder's lock, held to the end, says the writer is alive
    try:
        with signals_deferred():
            move_in(tmp, dest, files)
            (dest / JOURNAL).unlink()
    finally:
        os.close(lock)
    shutil.rmtree(tmp, ignore_errors=True)
