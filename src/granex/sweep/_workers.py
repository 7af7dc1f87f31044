"""Why a local Dask cluster's workers died as it started, in words, with the remedy.

A local cluster's nannies run in this process and log what became of the worker processes
they spawn ("Worker process 4934 exited with status 3", "... was killed by signal 9",
"... exceeded 95% memory budget"); Dask itself then raises "Nanny failed to start." or a
closed connection, which names neither. :func:`explained_start` listens to those records
while the cluster starts and its workers are first reached, and turns such a failure into
one message naming what happened and what to do.
"""

from __future__ import annotations

import contextlib
import logging
import re
import signal
from collections.abc import Iterator

__all__ = ["explained_start"]

_EXITED = re.compile(r"Worker process (\d+) (exited with status (-?\d+)|was killed by signal "
                     r"(\d+))")
_MEMORY = re.compile(r"exceeded \d+% memory budget")


class _Deaths(logging.Handler):
    """The nanny's records of worker processes ending, kept in order."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.exits: list[str] = []
        self.memory = 0

    def emit(self, record: logging.LogRecord) -> None:
        text = record.getMessage()
        if _MEMORY.search(text):
            self.memory += 1
            return
        found = _EXITED.search(text)
        if found is None:
            return
        if found.group(4) is not None:
            number = int(found.group(4))
            try:
                name = signal.Signals(number).name
            except ValueError:
                name = f"signal {number}"
            self.exits.append(f"worker process {found.group(1)} was killed by {name}")
        else:
            self.exits.append(f"worker process {found.group(1)} exited with status "
                              f"{found.group(3)}")


def _innermost(exc: BaseException) -> BaseException:
    while (exc.__cause__ or exc.__context__) is not None:
        exc = exc.__cause__ or exc.__context__
    return exc


def _preloads() -> list[str]:
    import dask

    value = dask.config.get("distributed.worker.preload", default=[]) or []
    return [value] if isinstance(value, str) else list(value)


def _explain(deaths: _Deaths, exc: BaseException, memory_limit) -> str | None:
    """The message for a failed start, or None when no worker is known to have died."""
    if deaths.memory:
        return (f"the local Dask cluster's workers were stopped as they started: each went "
                f"over 95 % of its memory limit ({memory_limit!r}; {deaths.memory} times): "
                "give --memory-limit (memory_limit) more, e.g. '2GiB', or leave it 'auto'")
    cause = _innermost(exc)
    nanny = "Nanny failed to start" in str(exc) or "Nanny failed to start" in str(cause)
    if not deaths.exits and not nanny:
        return None
    what = "; ".join(dict.fromkeys(deaths.exits)) or "a worker process failed to start"
    if cause is not exc and not str(cause).startswith("Nanny failed"):
        what = f"a worker process raised {type(cause).__name__}: {cause} ({what})"
    preloads = _preloads()
    where = (f"the workers' preloads {preloads} (dask config distributed.worker.preload, or "
             "DASK_DISTRIBUTED__WORKER__PRELOAD)" if preloads else
             "a worker preload (DASK_DISTRIBUTED__WORKER__PRELOAD), a sitecustomize module")
    return (f"the local Dask cluster could not start: {what}. A worker process is this Python "
            f"with this environment: look for what ends it in {where} or PYTHONPATH (python -c "
            "'import distributed, granex.sweep' shows an import that fails), or start a "
            "cluster yourself and pass --scheduler")


@contextlib.contextmanager
def explained_start(memory_limit) -> Iterator[None]:
    """Start a local cluster (and first reach its workers) inside this.

    A failure during which a worker process died (or Dask's nanny reports that one could
    not start) is raised again as a :class:`RuntimeError` naming what happened (its exit
    status, signal, the memory limit it went over, or the error it raised) and the remedy;
    any other error is raised unchanged.
    """
    deaths = _Deaths()
    logger = logging.getLogger("distributed.nanny")
    logger.addHandler(deaths)
    try:
        yield
    except Exception as exc:
        message = _explain(deaths, exc, memory_limit)
        if message is None:
            raise
        raise RuntimeError(message) from exc
    finally:
        logger.removeHandler(deaths)
