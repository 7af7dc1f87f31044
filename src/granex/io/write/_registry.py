"""The record of the temporaries a granex process creates, so that a later run can clean them.

Every temporary granex writes is recorded, with its device and inode, in a per-process list
under the state directory; :func:`granex.io.write.temporaries.clean_stale_temporaries` reads
the lists of writers that are no longer running (see the comment below).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import threading
from pathlib import Path
from typing import Any

__all__ = ["TMP_NAME", "pid_alive", "register", "registry_state", "state_dir"]


# --------------------------------------------------------------------------- temporaries
#
# Every temporary granex writes is named ``.<name>.<pid>.<random>.tmp`` AND recorded, with its
# device and inode, in a per-process list under the state directory
# (``$GRANEX_STATE_DIR``, else ``$XDG_CACHE_HOME/granex/writers``, else
# ``~/.cache/granex/writers``). A later run removes the temporaries of writers that are no
# longer running (killed by SIGKILL, a power cut): a file is removed only when its path is in a
# dead writer's list, its name has the pattern and its inode is the recorded one, so that a
# user's file named like a temporary is never touched.

#: the name of a granex temporary: ``.<name>.<pid>.<random>.tmp``
TMP_NAME = re.compile(r"^\..+\.(\d+)\.[A-Za-z0-9_]+\.tmp$")
_registry_lock = threading.Lock()
registry_state: dict[str, Any] = {"cleaned": -math.inf, "atexit": False}


def state_dir() -> Path:
    env = os.environ.get("GRANEX_STATE_DIR")
    if env:
        return Path(env)
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(cache) / "granex" / "writers"


def _own_list() -> Path:
    return state_dir() / f"{os.getpid()}.tmplist"


def _forget_own_list() -> None:  # at exit: every temporary of this process is gone by now
    with contextlib.suppress(OSError):
        _own_list().unlink()


def register(path: Path) -> None:
    """Record a temporary this process created (path, device, inode); best effort."""
    import atexit

    try:
        st = os.lstat(path)
        line = json.dumps({"path": os.path.abspath(path), "dev": st.st_dev,
                           "ino": st.st_ino}) + "\n"
        with _registry_lock:
            d = state_dir()
            d.mkdir(parents=True, exist_ok=True)
            with open(_own_list(), "a", encoding="utf-8") as fh:
                fh.write(line)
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
