"""The record of the temporaries a granex process creates, so that a later run can clean them.

Every temporary granex writes is recorded, with its device and inode, in a per-process list
under the state directory; :func:`granex.io.write.temporaries.clean_stale_temporaries` reads
the lists of writers that are no longer running (see the comment below).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import hmac
import json
import math
import os
import re
import stat
import threading
from pathlib import Path
from typing import Any

__all__ = ["LIST_FORMAT", "LIST_NAME", "TMP_NAME", "identity", "state_key", "record_mac",
           "pid_alive", "register", "registry_state", "state_dir", "try_lock", "writer_dead"]


# --------------------------------------------------------------------------- temporaries
#
# Every temporary granex writes is named ``.<name>.<pid>.<random>.tmp`` AND recorded, with its
# device and inode, in a per-process list under the state directory
# (``$GRANEX_STATE_DIR``, else ``$XDG_CACHE_HOME/granex/writers``, else
# ``~/.cache/granex/writers``; a relative value of either variable is ignored, as the XDG
# specification says). A later run removes the temporaries of writers that are no longer
# running (killed by SIGKILL, a power cut). A writer is known dead only by evidence that holds
# across hosts sharing $HOME and across PID namespaces: its list starts with a header naming
# its host, boot and PID namespace (:func:`identity`), and the live writer holds an ``flock``
# on its list for its whole life. A list is cleaned only when it is a regular file of this
# user, its header is granex's and of this host, and either its boot is over or its lock is
# free; each record carries an HMAC under the state directory's key (a file of this user,
# mode 0600), so that only records granex wrote are followed; a file is removed only when its
# name has the pattern with the writer's pid, it is this user's and its inode is the recorded
# one. A list of another host is never touched (its writer may run there).

#: the name of a granex temporary: ``.<name>.<pid>.<random>.tmp``
TMP_NAME = re.compile(r"^\..+\.(\d+)\.[A-Za-z0-9_]+\.tmp$")
#: the name of a writer's list: ``<pid>.<16 hex>.tmplist``
LIST_NAME = re.compile(r"^(\d+)\.[0-9a-f]{16}\.tmplist$")
LIST_FORMAT = "granex-tmplist/2"
_KEY_FILE = ".key"
_registry_lock = threading.Lock()
registry_state: dict[str, Any] = {"cleaned": -math.inf, "atexit": False}


def state_dir() -> Path:
    env = os.environ.get("GRANEX_STATE_DIR")
    if env and os.path.isabs(env):
        return Path(env)
    cache = os.environ.get("XDG_CACHE_HOME")
    if not (cache and os.path.isabs(cache)):
        cache = os.path.join(os.path.expanduser("~"), ".cache")
    return Path(cache) / "granex" / "writers"


def identity() -> dict[str, Any]:
    """This process's host, boot and PID namespace: where its pid means something."""
    def read(path: str) -> str:
        try:
            with open(path, encoding="ascii") as f:
                return f.read().strip()
        except OSError:
            return ""

    try:
        namespace = os.stat("/proc/self/ns/pid").st_ino
    except OSError:
        namespace = 0
    return {"host": os.uname().nodename, "boot": read("/proc/sys/kernel/random/boot_id"),
            "pidns": namespace}


def writer_dead(record: Any, lock_free: bool | None) -> bool | None:
    """Whether the writer of a record (a list's header, a journal) is known to be dead.

    ``lock_free``: whether its lock could be taken now (None: the file system has no locks).
    True or False where the evidence says so; None where nothing can tell (another host).
    """
    if not isinstance(record, dict):
        return None
    here = identity()
    if record.get("host") != here["host"] or not here["boot"]:
        return None
    if record.get("boot") != here["boot"]:
        return True  # the machine rebooted since: no process of that boot runs
    if lock_free is not None:
        return lock_free  # the kernel's own lock: true across PID namespaces
    if record.get("pidns") == here["pidns"] and isinstance(record.get("pid"), int):
        return not pid_alive(record["pid"])
    return None


def try_lock(fd: int) -> bool | None:
    """Take an exclusive ``flock`` on ``fd`` if free: True, False (held), None (no locks)."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError:
        return None
    return True


def state_key(create: bool) -> bytes | None:
    """The state directory's HMAC key (this user's, mode 0600), made when ``create``."""
    path = state_dir() / _KEY_FILE
    if create and not path.exists():  # written whole beside it, then linked: never half a key
        tmp = path.with_name(f"{_KEY_FILE}.{os.getpid()}.{os.urandom(8).hex()}")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "wb") as f:
                f.write(os.urandom(32))
            with contextlib.suppress(FileExistsError):
                os.link(tmp, path)
        except OSError:
            pass
        finally:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        key = f.read(64)
    if not stat.S_ISREG(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o077 \
            or len(key) != 32:
        return None
    return key


def record_mac(key: bytes, path: str, dev: int, ino: int) -> str:
    return hmac.new(key, f"{path}\0{dev}\0{ino}".encode(), hashlib.sha256).hexdigest()


def _forget_own_list() -> None:  # at exit: every temporary of this process is gone by now
    own = registry_state.get("list")
    if own is not None and own[0] == os.getpid():
        with contextlib.suppress(OSError):
            os.unlink(own[1])
        with contextlib.suppress(OSError):
            os.close(own[2])


def _own_list() -> tuple[int, bytes] | None:
    """This process's list (its fd, held locked for the process's life) and the key."""
    own = registry_state.get("list")
    if own is not None and own[0] == os.getpid():
        return own[2], own[3]
    d = state_dir()
    d.mkdir(parents=True, exist_ok=True)
    key = state_key(create=True)
    if key is None:
        return None
    path = d / f"{os.getpid()}.{os.urandom(8).hex()}.tmplist"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND, 0o600)
    try_lock(fd)
    header = {"format": LIST_FORMAT, **identity(), "pid": os.getpid()}
    os.write(fd, (json.dumps(header) + "\n").encode())
    registry_state["list"] = (os.getpid(), str(path), fd, key)
    return fd, key


def register(path: Path) -> None:
    """Record a temporary this process created (path, device, inode); best effort."""
    import atexit

    try:
        st = os.lstat(path)
        name = os.path.abspath(path)
        with _registry_lock:
            own = _own_list()
            if own is None:
                return  # no key of this user: the temporary is just not cleanable later
            fd, key = own
            os.write(fd, (json.dumps({"path": name, "dev": st.st_dev, "ino": st.st_ino,
                                      "mac": record_mac(key, name, st.st_dev, st.st_ino)})
                          + "\n").encode())
            if not registry_state["atexit"]:
                atexit.register(_forget_own_list)
                registry_state["atexit"] = True
    except OSError:  # no writable state directory: the temporary is just not cleanable later
        pass


def pid_alive(pid: int) -> bool:
    if pid <= 0 or os.name == "nt":
        # not a pid a writer can have; on Windows os.kill(pid, 0) would end the process
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True
