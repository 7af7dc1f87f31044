"""Running a sweep's batches on Dask: submitting, collecting, counting what became of each.

A window of batch tasks is kept in flight; each finished task's small report is counted and
released (the results are in the store, never here). A batch's task can end four ways:
stored (its report), stored but its report gone with its worker (read back from the store's
status), lost (its workers kept dying, or it could not be written: the next run computes it),
or cancelled before it ran (the scattered plan it waits on died with its workers: scatter the
plan again and resubmit).
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from granex.errors import WRITE_STOPPERS, os_error_text
from granex.sweep._batch import MAX_REPORTED_FAILURES, BatchPlan, BatchReport, run_batch
from granex.sweep._store import batch_block

__all__ = ["MAX_RESUBMIT", "BatchOutcome", "run_batches"]

#: Times a batch cancelled by the scheduler (the plan it waits on died with its workers) is
#: submitted again, with the plan scattered anew, before it counts as lost.
MAX_RESUBMIT = 3


@dataclass(frozen=True)
class BatchOutcome:
    """What happened to one batch in a run (passed to ``run_sweep``'s ``callback``).

    Attributes
    ----------
    index : int
        The batch number (C order of the grid's chunks).
    status : {"stored", "lost"}
        ``"stored"``: the batch's chunk is written (its points done or failed);
        ``"lost"``: the scheduler gave up on it (its workers kept dying) or it could not be
        written; nothing is stored, so the next run computes it.
    points : int
        Points of the batch.
    report : BatchReport or None
        The worker's report of a stored batch (done, failed, failures, ...); rebuilt from the
        store's status (no failure messages, ``seconds`` NaN) when the worker's report died
        with it after the commit.
    error : str
        ``Type: message`` of a lost batch.
    """

    index: int
    status: Literal["stored", "lost"]
    points: int
    report: BatchReport | None = None
    error: str = ""


def _batch_points(index: int, shape, chunks) -> int:
    return math.prod(s.stop - s.start for s in batch_block(index, shape, chunks))


def _report_from_store(plan: BatchPlan, index: int) -> BatchReport | None:
    """The report of a batch whose own report is gone (its worker died after the commit),
    rebuilt from its status in the store; None if the batch is not committed there (or, under
    ``retry_failed``, still holds failed points: it may not have run). Its points count as
    computed now (under ``retry_failed`` that includes the points it kept)."""
    import zarr

    block = batch_block(index, plan.shape, plan.chunks)
    status = np.asarray(zarr.open_array(Path(plan.store) / plan.group / "status_code",
                                        mode="r")[block])
    failed = int(np.count_nonzero(status == 2))
    if not status.all() or (plan.retry_failed and failed):
        return None
    return BatchReport(index=index, points=int(status.size), done=int(status.size) - failed,
                       failed=failed, kept=0, reused=0, failures=[], n_failures=failed,
                       seconds=math.nan)


def _fetch(client, futures: list) -> dict:
    """The reports of finished batch tasks, ``future -> report or exception``: one gather for
    all of them (a round trip per report would keep the workers waiting on this loop); if one
    report is gone with its worker, each is fetched on its own to tell which."""
    if not futures:
        return {}
    try:
        return dict(zip(futures, client.gather(futures), strict=True))
    except Exception:  # noqa: BLE001 - some report is gone: find which
        fetched = {}
        for future in futures:
            try:
                fetched[future] = future.result()
            except Exception as exc:  # noqa: BLE001 - its report lost with its worker
                fetched[future] = exc
        return fetched


def _outcome(future, fetched, plan: BatchPlan, index: int, points: int, killed_worker
             ) -> BatchOutcome | None:
    """What became of a batch's task: stored (its report, or its commit in the store when
    the report died with its worker), lost, or None: cancelled before it was committed.
    ``fetched``: the report of a finished task, or the exception fetching it raised."""
    if future.status == "finished":
        if isinstance(fetched, BatchReport):
            if fetched.kept and not plan.retry_failed:
                # a pending batch held nothing when the run began: what this attempt kept,
                # an earlier attempt of this run committed before its worker died
                fetched = dataclasses.replace(
                    fetched, done=fetched.done + fetched.kept - fetched.kept_failed,
                    failed=fetched.failed + fetched.kept_failed, kept=0, kept_failed=0)
            return BatchOutcome(index, "stored", points, report=fetched)
        error = f"{type(fetched).__name__}: {fetched}"  # its report lost with its worker
    elif future.status == "cancelled":
        error = None
    else:
        exc = future.exception() if future.status == "error" else None
        error = f"{type(exc).__name__}: {exc}" if exc is not None else f"task {future.status}"
        if isinstance(exc, OSError):
            error = f"the batch could not be written: {os_error_text(exc)}"
        elif exc is not None and not isinstance(exc, killed_worker):
            error = f"the batch could not be computed or written: {error}"
    report = _report_from_store(plan, index)
    if report is not None:
        return BatchOutcome(index, "stored", points, report=report)
    return None if error is None else BatchOutcome(index, "lost", points, error=error)


def _write_refused(future, outcome: BatchOutcome | None) -> OSError | None:
    """The operating system's refusal (a full disk, a file-size limit, a read-only store:
    :data:`granex.errors.WRITE_STOPPERS`) that lost a batch, else None."""
    if outcome is None or outcome.status != "lost" or future.status != "error":
        return None
    exc = future.exception()
    return exc if isinstance(exc, OSError) and exc.errno in WRITE_STOPPERS else None


def run_batches(client, plan, pending, shape, chunks, present, total, progress, callback,
                window, as_completed, killed_worker) -> dict:
    """Run the ``pending`` batches (indices) of ``plan`` on ``client``, ``window`` at a time;
    the counts of what became of them (done, failed, lost and reused points, the first
    failures). ``as_completed`` and ``killed_worker`` are distributed's (passed in: this module
    imports no Dask)."""
    counts = {"done": 0, "failed": 0, "lost": 0, "reused": 0, "failures": []}
    if not len(pending):
        return counts
    bar = None
    if progress:
        from tqdm.auto import tqdm

        # on stderr, and only on a terminal (disable=None): never in a pipe or a log
        bar = tqdm(total=total, initial=present, unit="point", desc="sweep", dynamic_ncols=True,
                   disable=None, file=sys.stderr)
    if window is None:
        window = max(8, 4 * max(1, len(client.scheduler_info().get("workers", {}))))
    # the plan is scattered to every worker there now; a worker started later gets it from
    # another; if every copy dies with its workers, the batches waiting on it are cancelled:
    # scatter it again (once per loss) and resubmit them (they are not lost: none of them ran)
    plans = [client.scatter(plan, broadcast=True, hash=False)]
    remaining = iter(int(i) for i in pending)
    in_flight: dict[Any, tuple[int, int]] = {}
    resubmitted: dict[int, int] = {}
    queue = as_completed()

    def submit(index: int) -> None:
        future = client.submit(run_batch, plans[-1], index, pure=False, retries=0,
                               key=f"granex-batch-{index}-{os.urandom(4).hex()}")
        in_flight[future] = (index, len(plans) - 1)
        queue.add(future)

    def submit_next() -> None:
        index = next(remaining, None)
        if index is not None:
            submit(index)

    try:
        for _ in range(window):
            submit_next()
        for done in queue.batches():  # every task finished since the last look, at once
            fetched = _fetch(client, [f for f in done if f.status == "finished"])
            for future in done:
                index, generation = in_flight.pop(future)
                points = _batch_points(index, shape, chunks)
                outcome = _outcome(future, fetched.get(future), plan, index, points,
                                   killed_worker)
                stop = _write_refused(future, outcome)
                future.release()
                if outcome is None and resubmitted.get(index, 0) < MAX_RESUBMIT:
                    # cancelled before it ran: the plan it waits on is lost, say
                    if generation == len(plans) - 1:
                        plans.append(client.scatter(plan, broadcast=True, hash=False))
                    resubmitted[index] = resubmitted.get(index, 0) + 1
                    submit(index)
                    continue
                if outcome is None:
                    outcome = BatchOutcome(index, "lost", points,
                                           error=f"task cancelled {MAX_RESUBMIT + 1} times")
                if outcome.report is not None:
                    r = outcome.report
                    counts["done"] += r.done
                    counts["failed"] += r.failed
                    counts["reused"] += r.reused
                    room = max(0, MAX_REPORTED_FAILURES - len(counts["failures"]))
                    counts["failures"].extend(r.failures[:room])
                    if bar is not None:
                        bar.update(r.done + r.failed + r.reused)
                else:
                    counts["lost"] += points
                if callback is not None:
                    callback(outcome)
                if stop is not None:  # every other batch would fail so too: stop now
                    raise RuntimeError(
                        f"the sweep stopped: {os_error_text(stop)}; the batches stored "
                        f"({counts['done'] + counts['failed'] + present} points in all) are "
                        "kept, and a rerun computes the rest") from stop
                submit_next()
    finally:
        for future in in_flight:
            future.cancel()
        if bar is not None:
            bar.close()
    return counts
