"""Running a sweep on Dask: batches of points as tasks, each written by its worker."""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import math
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import granex
from granex._repr import result_html
from granex.sweep._batch import (
    PROBE_POINTS,
    BatchPlan,
    Source,
    merge_probes,
    probe,
)
from granex.sweep._cluster import cluster_from_config, plain_malloc
from granex.sweep._loop import BatchOutcome, run_batches
from granex.sweep._manifest import Grid, Manifest, group_name
from granex.sweep._reuse import lost_points, source_map
from granex.sweep._spec import Sweep, canonical_json
from granex.sweep._store import STRING_VARIABLES, Store, batch_chunks
from granex.sweep._workers import explained_start
from granex.sweep.points import get_point_kind

__all__ = ["CHUNK_SECONDS", "DEFAULT_TARGET_SECONDS", "MAX_BATCH", "MIN_BATCHES",
           "OVERHEAD_SHARE", "TASK_SECONDS", "BatchOutcome", "SweepSummary",
           "batch_bookkeeping", "choose_batch_size", "run_sweep"]


#: Seconds one batch task should take: long enough that scheduling (a few ms per task) is
#: negligible, short enough that a lost worker or an interruption loses little.
DEFAULT_TARGET_SECONDS = 2.0
#: Largest batch (points): bounds a worker's memory for a batch (a few MB for the model).
MAX_BATCH = 65536
#: A sweep of many points has at least this many batches, so that workers share it and the
#: progress bar moves. (A constant, not the number of workers: the layout, hence the bytes
#: of the store, must not depend on the cluster.)
MIN_BATCHES = 32
#: A batch's bookkeeping on a worker [s] (:func:`batch_bookkeeping`; measured on this
#: project's shared 2-core machine by benchmarks/bench_sweep.py): the task's round trip and
#: fixed costs, and writing one chunk file (encoded, written, renamed) per array.
TASK_SECONDS = 0.003
CHUNK_SECONDS = 0.0004
#: The largest share of a batch's time its bookkeeping may take (:func:`choose_batch_size`).
OVERHEAD_SHARE = 0.01
#: Seconds to wait for a scheduler given by address.
CONNECT_TIMEOUT = 10.0


@dataclass(frozen=True)
class SweepSummary:
    """Counts of a run of :func:`run_sweep`.

    Attributes
    ----------
    total : int
        Points in the sweep.
    done, failed : int
        Points evaluated in this run, stored as done / as failed.
    skipped : int
        Points already in the store (done, or failed unless ``retry_failed``), or copied from
        an earlier grid's results.
    lost : int
        Points of batches the scheduler gave up (not stored: the next run computes them).
    store : str
        The store directory.
    dashboard : str or None
        The Dask dashboard address, when the scheduler serves one.
    batch_size : int
        Points per batch of the store's layout.
    batches : int
        Batch tasks run.
    """

    total: int
    done: int
    failed: int
    skipped: int
    lost: int
    store: str
    dashboard: str | None = None
    batch_size: int = 0
    batches: int = 0
    failures: list[tuple[str, str]] = field(default_factory=list, repr=False)

    @property
    def complete(self) -> bool:
        """Whether every point of the sweep is now in the store (done or failed)."""
        return self.done + self.failed + self.skipped == self.total

    def _repr_html_(self) -> str:
        """The counts, the store and the first failures."""
        rows = [(k, getattr(self, k)) for k in ("total", "done", "failed", "skipped", "lost")]
        return result_html(f"SweepSummary: {self.store}", ("points", "count"), rows,
                           [f"failed {where}: {err}" for where, err in self.failures[:5]]
                           + ([f"dashboard: {self.dashboard}"] if self.dashboard else []))

    def __str__(self) -> str:
        text = (f"{self.total} points: {self.done} done, {self.failed} failed, "
                f"{self.skipped} skipped")
        if self.lost:
            text += f", {self.lost} lost (rerun to compute them)"
        return f"{text} -> {self.store}"


def batch_bookkeeping(n_arrays: int) -> float:
    """Seconds of a worker's time one batch costs besides its points: the task's round trip
    (:data:`TASK_SECONDS`) and one chunk file per array (:data:`CHUNK_SECONDS` each)."""
    return TASK_SECONDS + n_arrays * CHUNK_SECONDS


def choose_batch_size(n_points: int, seconds_per_point: float,
                      target_seconds: float = DEFAULT_TARGET_SECONDS, *,
                      n_arrays: int = 1) -> int:
    """Points per batch, a power of two (so that a slightly different cost estimate gives the
    same layout), at most :data:`MAX_BATCH`.

    ``target_seconds`` of work, but no more than ``n_points / MIN_BATCHES`` (so that workers
    share a sweep and its progress shows), and no less than what keeps a batch's bookkeeping
    (:func:`batch_bookkeeping` of the ``n_arrays`` arrays a batch writes: results, messages,
    status) at most :data:`OVERHEAD_SHARE` of its work -- this last rule wins: batches of
    cheap points must not spend the sweep on bookkeeping.
    """
    cost = max(float(seconds_per_point), 1e-9)
    size = min(target_seconds / cost, math.ceil(n_points / MIN_BATCHES))
    size = max(size, batch_bookkeeping(n_arrays) / (OVERHEAD_SHARE * cost))
    size = max(1, int(min(size, MAX_BATCH, max(1, n_points))))
    return 1 << (size.bit_length() - 1)


def _check_memory_limit(memory_limit: Any) -> None:
    if memory_limit is None or memory_limit == "auto":
        return
    if isinstance(memory_limit, bool):
        raise ValueError(f"memory_limit must be 'auto', a size such as '2GiB' or a number of "
                         f"bytes, got {memory_limit!r}")
    if isinstance(memory_limit, int | float):
        if not (math.isfinite(memory_limit) and memory_limit > 0):
            raise ValueError(f"memory_limit must be > 0 bytes, got {memory_limit!r}")
        return
    from dask.utils import parse_bytes

    try:
        value = parse_bytes(memory_limit)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"memory_limit must be 'auto', a size such as '2GiB' or a number of "
                         f"bytes, got {memory_limit!r}") from exc
    if value <= 0:
        raise ValueError(f"memory_limit must be > 0 bytes, got {memory_limit!r}")


@contextlib.contextmanager
def _client(scheduler, n_workers: int, memory_limit, cluster_config,
            check: Callable[[Any], None],
            say: Callable[[str], None] = lambda message: None) -> Iterator[Any]:
    """A client of the scheduler the sweep runs on, ``check`` passed on its workers first.
    A cluster started here has its start-up said (its workers start fresh interpreters:
    seconds that a short sweep cannot amortise).

    A local cluster's start and ``check`` are watched (:func:`explained_start`): a worker
    process dying there is an error naming what happened, not Dask's "Nanny failed to
    start"."""
    from distributed import Client, LocalCluster

    if isinstance(scheduler, Client):
        check(scheduler)
        yield scheduler
        return
    if isinstance(scheduler, str):
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ValueError(f"cannot connect to the Dask scheduler at {scheduler!r}: "
                               f"{type(exc).__name__}: {exc}") from None
        with client:
            check(client)
            yield client
        return
    local = cluster_config is None or cluster_config.get("kind") == "local"
    if cluster_config is not None and local:
        memory_limit = cluster_config.get("memory", "auto")

    def watch():
        return explained_start(memory_limit) if local else contextlib.nullcontext()

    # plain malloc for a local cluster's life (a [cluster] table's too), so that restarted
    # workers start the same way
    with plain_malloc() if local else contextlib.nullcontext():
        t0 = time.perf_counter()
        with watch():
            cluster = (cluster_from_config(cluster_config) if cluster_config is not None else
                       LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                    host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                    memory_limit=memory_limit, silence_logs=40))
        what = (f"a local Dask cluster of {n_workers} worker(s)" if cluster_config is None
                else f"the [cluster] table's {cluster_config['kind']} cluster")
        say(f"started {what} in {time.perf_counter() - t0:.1f} s (closed at the end; a "
            "running cluster, given as the scheduler, saves this for short sweeps)")
        try:
            with Client(cluster) as client:
                with watch():
                    check(client)
                yield client
        finally:
            cluster.close()


@contextlib.contextmanager
def _locked(store: Store) -> Iterator[None]:
    """Hold the store's lock; on an error, remove the store directory if this run created it
    (under the lock) and it never got a manifest: a failed start leaves nothing. A directory
    another run created, or whose lock another run holds, is never removed."""
    with store.lock() as created:
        try:
            yield
        except BaseException:
            if created and not store.manifest_path.exists():
                store.discard()
            raise


def _dashboard(client) -> str | None:
    try:
        import bokeh  # noqa: F401  (the dashboard is served only when bokeh is installed)
    except ImportError:
        return None
    try:
        return client.dashboard_link
    except Exception:  # a remote scheduler may not expose one
        return None


def worker_version() -> str:
    """granex's version where this runs (called on every worker before a sweep)."""
    return granex.__version__


def _sees(path: str) -> bool:
    return os.path.isfile(path)


def _check_workers(client, version: str) -> None:
    """Fail early, with the reason, when the workers cannot run this granex."""
    try:
        versions = client.run(worker_version)
    except Exception as exc:
        raise RuntimeError(f"the Dask workers cannot run granex.sweep: "
                           f"{type(exc).__name__}: {exc}") from exc
    other = {w: v for w, v in versions.items() if v != version}
    if other:
        worker, v = next(iter(other.items()))
        raise RuntimeError(f"{len(other)} Dask worker(s) run granex {v} (e.g. {worker}), this "
                           f"client granex {version}: install the same version everywhere")


def _kind_ref(sweep: Sweep) -> str | bytes:
    if isinstance(sweep.kind, str):
        return sweep.kind
    import cloudpickle

    return cloudpickle.dumps(sweep.kind)


def _pending_batches(codes: np.ndarray, chunks: tuple[int, ...], retry_failed: bool
                     ) -> np.ndarray:
    """Indices of the batches with a point to compute (C order), from the status codes."""
    todo = (codes == 0) | ((codes == 2) if retry_failed else False)
    grid = [-(-n // c) for n, c in zip(codes.shape, chunks, strict=True)]
    padded = np.zeros([g * c for g, c in zip(grid, chunks, strict=True)], dtype=bool)
    padded[tuple(slice(0, n) for n in codes.shape)] = todo
    blocks = padded.reshape([x for g, c in zip(grid, chunks, strict=True) for x in (g, c)])
    need = blocks.any(axis=tuple(range(1, 2 * len(grid), 2)))
    return np.flatnonzero(need.ravel())


def _probe(client, plan: BatchPlan, total: int, sweep: Sweep):
    """The first points evaluated before the store exists (their schema, their time).

    A per-point kind's first points run one per worker at once, so that no worker idles
    while the first results are awaited; if none succeeds, the next ones in turn."""
    vector = False
    if isinstance(sweep.kind, str):
        vector = get_point_kind(sweep.kind).batch is not None
    if vector:
        return client.submit(probe, plan, total, pure=False).result()
    workers = max(1, len(client.scheduler_info().get("workers", {})))
    width = min(total, workers, PROBE_POINTS)
    futures = [client.submit(probe, plan, total, i, 1, pure=False) for i in range(width)]
    reports, errors = [], []
    for future in futures:
        try:
            reports.append(future.result())
        except Exception as exc:  # a point that kills its worker: lost in its batch later
            errors.append(exc)
    if not reports:
        raise errors[0]
    report = merge_probes(reports)
    if not report.schema and width < min(total, PROBE_POINTS):
        rest = client.submit(probe, plan, total, width, PROBE_POINTS - width,
                             pure=False).result()
        report = merge_probes([*reports, rest])
    return report


def _stored_codes(store: Store, manifest: Manifest) -> list[tuple[Grid, np.ndarray]]:
    """Each grid of the store whose group exists, with its status codes.

    A group whose status array is missing, unreadable or not of its manifest entry's shape
    (a group half deleted, or a manifest another granex wrote) is refused naming it: its
    points would be read at the manifest's indices, out of range or from the wrong place."""
    out = []
    for g in manifest.grids:
        if not (store.group_path(g.name) / "zarr.json").is_file():
            continue
        try:
            codes = store.read_status(g.name)
            found = f"status codes of shape {codes.shape}"
        except (OSError, ValueError, KeyError, TypeError) as exc:
            codes, found = None, f"no readable status codes ({type(exc).__name__})"
        if codes is None or codes.shape != g.shape:
            raise ValueError(f"the store {str(store.path)!r} holds a group {g.name!r} with "
                             f"{found}, but its manifest entry is a grid of shape {g.shape}: "
                             "the store is damaged or was written by another granex; rerun "
                             "the sweep into a new directory (or delete that group and its "
                             "manifest entry)")
        out.append((g, codes))
    return out


def _check_replace(store: Store, manifest: Manifest | None, spec, version: str,
                   replace: bool) -> None:
    """Refuse a grid that would delete stored points it does not share, unless ``replace``
    (and, replace or not, a group unlike its manifest entry: :func:`_stored_codes`)."""
    if manifest is None:
        return
    grids = _stored_codes(store, manifest)
    if replace:
        return
    lost, stored = lost_points(spec, version, [(g.sweep, g.granex_version, codes)
                                                for g, codes in grids])
    if not lost:
        return
    why = "this sweep does not include them"
    if all(g.sweep["kind"] != spec["kind"] for g, _ in grids):
        why = f"they are of kind {manifest.current.sweep['kind']!r}, this sweep of {spec['kind']!r}"
    elif all(g.granex_version != version for g, _ in grids):
        why = (f"they were computed by granex {manifest.current.granex_version}, this is "
               f"granex {version}")
    raise ValueError(f"the store {str(store.path)!r} holds {stored} computed points, {lost} of "
                     f"which this sweep would delete ({why}): pass --replace (replace=True) "
                     "to replace them, or give another output directory")


def _already_complete(store: Store, spec, version: str, retry_failed: bool, total: int,
                      replace: bool) -> int | None:
    """The batch size of a store that already holds every point of this sweep, else None.

    Also refuses, before any cluster starts, a sweep that would delete stored points."""
    if not store.manifest_path.is_file():
        return None
    with store.lock():
        manifest = store.read_manifest()
        store.clean_temporaries([g.name for g in manifest.grids])
        _check_replace(store, manifest, spec, version, replace)
        group = manifest.current
        if (canonical_json(group.sweep) != canonical_json(spec) or manifest.previous
                or group.granex_version != version
                or not (store.group_path(group.name) / "zarr.json").is_file()):
            return None
        codes = store.read_status(group.name)
        if codes.size != total or not codes.all() or (retry_failed and (codes == 2).any()):
            return None
        store.verify(group.name)
        return group.batch_size


def _seconds_per_point(sweep: Sweep, version: str, measured: float) -> float:
    """The kind's declared cost at the first point (deterministic), else the probe's time."""
    if isinstance(sweep.kind, str):
        try:
            estimate = get_point_kind(sweep.kind).seconds_per_point(
                next(sweep.points(version)).params)
        except (KeyError, TypeError, ValueError):  # a parameter the estimate cannot read
            estimate = None
        if estimate is not None and math.isfinite(estimate) and estimate > 0:
            return estimate
    return measured


def run_sweep(sweep: Sweep, scheduler=None, *, out: str | os.PathLike | None = None,
              n_workers: int = 2, memory_limit: str | float | None = "auto",
              retries: int = 0, retry_failed: bool = False, progress: bool = True,
              callback: Callable[[BatchOutcome], None] | None = None,
              announce: Callable[[str], None] | None = None,
              batch_size: int | None = None,
              target_seconds: float = DEFAULT_TARGET_SECONDS,
              window: int | None = None, replace: bool = False) -> SweepSummary:
    """Compute every point of ``sweep`` not yet in its store, in batches on a Dask cluster.

    The grid is split into batches (blocks of neighbouring points, one chunk of the store);
    one task evaluates one batch -- a vectorised kind in one call, others point after
    point -- and its worker writes the batch's chunk, so an interrupted run loses only the
    batches in flight and a rerun computes only what is missing. Arguments are checked, and
    the scheduler reached, before anything is written.

    Parameters
    ----------
    sweep : Sweep
        The sweep.
    scheduler : None, str or distributed.Client, optional
        ``None`` (default): the sweep's ``cluster`` (its file's ``[cluster]`` table: a
        dask-jobqueue cluster, see :mod:`granex.sweep._cluster`), else a ``LocalCluster`` of
        ``n_workers`` single-threaded worker processes bound to 127.0.0.1, closed at the end.
        A string: the address of a running scheduler (``"tcp://10.0.0.5:8786"``). A
        ``Client``: used as is and left open. Workers other than local ones must see the
        store at the same path (a shared filesystem).
    out : str or path, optional
        The store directory; default ``sweep.output``. Its parent must exist; an existing
        non-empty directory must be a granex sweep store.
    n_workers : int, optional
        Worker processes of the local cluster. Default 2.
    memory_limit : str or float, optional
        Memory limit of each local worker ("auto", or e.g. "2GiB").
    retries : int, optional
        Times a point whose function raised is evaluated again before it is recorded as
        failed. Default 0 (point functions are pure: a failure is reproducible).
    retry_failed : bool, optional
        Recompute points stored as failed. Default False.
    progress : bool, optional
        Show a tqdm progress bar (points) on stderr. Default True.
    callback : callable, optional
        Called with a :class:`BatchOutcome` after each batch is stored (or lost).
    announce : callable, optional
        Called with one-line messages for the user (the dashboard address, the layout).
    batch_size : int, optional
        Points per batch of a new store (a block of the grid of at most this many points).
        Default: from ``target_seconds`` and the kind's cost estimate (or a timed probe),
        see :func:`choose_batch_size`. An existing store keeps its layout.
    target_seconds : float, optional
        Wall time one batch task should take. Default :data:`DEFAULT_TARGET_SECONDS`.
    window : int, optional
        Batch tasks kept submitted at once. Default 4 per worker, at least 8.
    replace : bool, optional
        Let a changed grid (another kind, fewer values, another granex version) delete the
        stored points it does not share. Default False: such a run is refused, with the
        number of points it would delete, before anything is computed.

    Returns
    -------
    SweepSummary
        Counts of done / failed / skipped / lost points.

    Raises
    ------
    ValueError
        If an argument is invalid, the output is not for a store (a missing parent, a
        directory that is not a granex store, a granex 0.1 store, a damaged manifest), the
        grid would delete stored points and ``replace`` is False, or no scheduler answers
        at the address given.
    RuntimeError
        If dask.distributed is not installed, or the workers cannot run this granex or see
        the store.
    KeyboardInterrupt
        Propagated after cancelling the batches in flight; the batches stored stay.
    """
    target = out if out is not None else getattr(sweep, "output", None)
    _check_arguments(sweep, scheduler, target, n_workers, memory_limit, retries, batch_size,
                     target_seconds, window)
    from distributed import KilledWorker, as_completed

    store = Store(target)
    store.check_target()
    version = granex.__version__
    spec = sweep.spec()
    total = len(sweep)
    say = announce if announce is not None else (lambda message: None)

    done_already = _already_complete(store, spec, version, retry_failed, total, replace)
    if done_already is not None:  # nothing to compute: no cluster to start
        return SweepSummary(total=total, done=0, failed=0, skipped=total, lost=0,
                            store=str(Path(target)), batch_size=done_already)
    store.check_writable()  # points to compute: before a cluster starts
    with _client(scheduler, n_workers, memory_limit, sweep.cluster,
                 lambda c: _check_workers(c, version), say) as client:
        dashboard = _dashboard(client)
        say(f"dask dashboard: {dashboard}" if dashboard else
            "dask dashboard: not available (install bokeh to serve it)")
        # one run at a time per store: a second one would compute the same batches again
        with _locked(store):
            manifest = store.read_manifest() if store.manifest_path.is_file() else None
            if manifest is not None:
                store.clean_temporaries([g.name for g in manifest.grids])
            manifest, outcomes = _grid_for(store, manifest, sweep, client, version,
                                           retry_failed, replace, batch_size,
                                           target_seconds, say)
            plan = _plan(store, manifest, sweep, version, retry_failed, retries, outcomes)
            _check_workers_see(client, plan)
            group = manifest.current
            codes = store.read_status(group.name)
            present = int(np.count_nonzero((codes == 1) | ((codes == 2) & (not retry_failed))))
            pending = _pending_batches(codes, plan.chunks, retry_failed)
            del codes
            summary = run_batches(client, plan, pending, sweep.shape, plan.chunks, present,
                                  total, progress, callback, window, as_completed, KilledWorker)
            # a worker killed in a chunk's write left its temporary; the batch was redone
            store.clean_temporaries([group.name])
            if not summary["lost"]:
                _drop_earlier(store, manifest)
    return SweepSummary(total=total, done=summary["done"], failed=summary["failed"],
                        skipped=total - summary["done"] - summary["failed"] - summary["lost"],
                        lost=summary["lost"],
                        store=str(Path(target)), dashboard=dashboard,
                        batch_size=group.batch_size, batches=len(pending),
                        failures=summary["failures"])


def _check_arguments(sweep, scheduler, target, n_workers, memory_limit, retries, batch_size,
                     target_seconds, window) -> None:
    """Refuse :func:`run_sweep`'s bad arguments (ValueError), or a missing Dask (RuntimeError)."""
    if not isinstance(sweep, Sweep):
        raise ValueError(f"sweep must be a Sweep, got {type(sweep).__name__}")
    if target is None:
        raise ValueError("no store directory: give out= or set the sweep's output")
    for name, value, low in (("retries", retries, 0), ("batch_size", batch_size, 1),
                             ("window", window, 1)):
        if value is None and name != "retries":
            continue
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    if isinstance(target_seconds, bool) or not isinstance(target_seconds, int | float) or not (
            math.isfinite(target_seconds) and target_seconds > 0):
        raise ValueError(f"target_seconds must be a number > 0, got {target_seconds!r}")
    try:
        from distributed import Client
    except ImportError as exc:
        raise RuntimeError("granex sweeps run on Dask: pip install 'granex[sweep]' "
                           f"({exc})") from exc
    if not (scheduler is None or isinstance(scheduler, str | Client)):
        raise ValueError(f"scheduler must be None, an address string or a distributed.Client, "
                         f"got {scheduler!r}")
    if scheduler is None and (isinstance(n_workers, bool) or not isinstance(n_workers, int)
                              or n_workers < 1):
        raise ValueError(f"n_workers must be an integer >= 1, got {n_workers!r}")
    _check_memory_limit(memory_limit)


def _grid_for(store: Store, manifest: Manifest | None, sweep: Sweep, client, version: str,
              retry_failed: bool, replace: bool, batch_size: int | None,
              target_seconds: float, say) -> tuple[Manifest, dict[int, tuple]]:
    """The manifest whose current grid is this sweep's, with the outcomes of the probe.

    The store's current group when it is this sweep's; else a new group (after
    :func:`_check_replace`), the earlier grids kept as sources of the points they share."""
    spec = sweep.spec()
    current = None if manifest is None else manifest.current
    if (current is not None and canonical_json(current.sweep) == canonical_json(spec)
            and current.granex_version == version
            and (store.group_path(current.name) / "zarr.json").is_file()
            and not (retry_failed and not current.schema)):
        if batch_size is not None and batch_size != current.batch_size:
            say(f"the store keeps its batches of {current.batch_size} points")
        store.verify(current.name)  # the stored batches read back, before more are added
        return manifest, {}
    _check_replace(store, manifest, spec, version, replace)
    previous = [g for g, _ in (_stored_codes(store, manifest) if manifest is not None else ())]
    earlier = next((g for g in previous if g.schema and g.sweep["kind"] == spec["kind"]
                    and g.granex_version == version), None)
    outcomes: dict[int, tuple] = {}
    if earlier is not None:
        # the same kind computed these results already: its schema, and its batch size
        # (no probe, which would compute a point it may share)
        schema, size = earlier.schema, batch_size or earlier.batch_size
    else:
        probe_plan = BatchPlan(store="", group="", chunks=sweep.shape, schema=(),
                               **_plan_args(sweep))
        try:
            report = _probe(client, probe_plan, len(sweep), sweep)
        except Exception as exc:  # its worker died, say: nothing is written yet
            raise RuntimeError(f"the first points of the sweep could not be run on the "
                               f"workers: {type(exc).__name__}: {exc}") from exc
        outcomes, schema, size = report.outcomes, report.schema, batch_size
        if size is None:
            size = choose_batch_size(len(sweep), _seconds_per_point(
                sweep, version, report.seconds_per_point), target_seconds,
                n_arrays=len(schema) + len(STRING_VARIABLES) + 1)
    chunks = batch_chunks(sweep.shape, size)
    schema = tuple((n, d, tuple(e)) for n, d, e in schema)
    schema_json = [[n, d, list(e)] for n, d, e in schema]
    digest = hashlib.sha256(canonical_json(
        {"sweep": spec, "granex": version, "chunks": list(chunks),
         "schema": schema_json}).encode()).hexdigest()
    grid = Grid(name=group_name(digest), sweep=spec, granex_version=version, schema=schema,
                batch_size=int(math.prod(chunks)), chunks=chunks)
    previous = [dataclasses.replace(g, chunks=()) for g in previous if g.name != grid.name]
    store.create_group(grid.name, spec, chunks, schema_json, version)
    manifest = Manifest(current=grid, previous=tuple(previous))
    store.write_manifest(manifest)
    return manifest, outcomes


def _plan_args(sweep: Sweep) -> dict[str, Any]:
    return dict(kind_ref=_kind_ref(sweep), kind_id=sweep.kind_id, axes=dict(sweep.axes),
                fixed=dict(sweep.fixed), root_seed=sweep.root_seed, shape=sweep.shape)


def _plan(store: Store, manifest: Manifest, sweep: Sweep, version: str, retry_failed: bool,
          retries: int, outcomes: dict[int, tuple]) -> BatchPlan:
    """The workers' plan: the current group, and the earlier groups it copies points from."""
    spec = sweep.spec()
    sources = []
    for p in manifest.previous:
        mapping = source_map(spec, p.sweep)
        if mapping is None or p.granex_version != version:
            continue
        sources.append(Source(name=p.name, shape=p.shape, dims=mapping[0],
                              constraints=mapping[1], schema=p.schema))
    group = manifest.current
    return BatchPlan(store=str(store.path.resolve()), group=group.name, chunks=group.chunks,
                     schema=group.schema, sources=tuple(sources), retry_failed=retry_failed,
                     retries=retries, precomputed=outcomes, **_plan_args(sweep))


def _check_workers_see(client, plan: BatchPlan) -> None:
    seen = client.run(_sees, str(Path(plan.store) / plan.group / "zarr.json"))
    blind = [w for w, ok in seen.items() if not ok]
    if blind:
        raise RuntimeError(f"{len(blind)} Dask worker(s) (e.g. {blind[0]}) do not see the "
                           f"store {plan.store!r}: put it on a filesystem shared by the "
                           "client and every worker")


def _drop_earlier(store: Store, manifest: Manifest) -> None:
    """Once the current grid is complete, the earlier grids are no longer needed.

    Their groups go first, then the manifest that names them: a run killed in between leaves
    a manifest naming groups (partly) gone, which the next run drops again -- never a group
    no manifest names, kept for ever."""
    if manifest.previous and store.read_status(manifest.current.name).all():
        for p in manifest.previous:
            store.delete_group(p.name)
        store.write_manifest(Manifest(current=manifest.current))
