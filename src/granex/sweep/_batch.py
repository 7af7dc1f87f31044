"""One batch of a sweep, on a worker: reuse what is stored, compute the rest, write the chunk.

A :class:`BatchPlan` (sent once to every worker) describes the grid, the kind, the store and
the earlier groups whose points may be reused; :func:`run_batch` does one batch (one chunk of
the grid) and returns a small :class:`BatchReport` -- the results themselves go to the store,
never back to the client, so the client's memory does not grow with the sweep.
"""

from __future__ import annotations

import math
import time
import traceback as tb_module
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from granex.sweep._chunks import block_stored, write_block
from granex.sweep._reuse import copy_from
from granex.sweep._spec import RESERVED_NAMES, point_spawn_key
from granex.sweep._store import STRING_VARIABLES, batch_block
from granex.sweep.points import get_point_kind

__all__ = ["MAX_REPORTED_FAILURES", "BatchPlan", "BatchReport", "ProbeReport", "Source",
           "evaluate_point", "merge_probes", "probe", "run_batch", "schema_of"]

#: Failure lines a batch report carries (the store has every failure).
MAX_REPORTED_FAILURES = 50
#: Points the probe evaluates: a vectorised kind in one call; a per-point kind one after
#: another until the first success.
PROBE_VECTOR = 64
PROBE_POINTS = 16


@dataclass(frozen=True)
class Source:
    """A group whose stored points a batch may reuse: how new grid indices map onto it.

    ``dims``: one entry per dimension of the source group, ``(k, table)``: its index is
    ``table[new index along new dimension k]`` (-1: no such point there), or ``(None, i)``:
    a constant index ``i`` (a parameter fixed now that was an axis there). ``constraints``:
    ``(k, table)`` for an axis now that was fixed there: only new indices ``j`` with
    ``table[j] >= 0`` (the old fixed value) are there.
    """

    name: str
    shape: tuple[int, ...]
    dims: tuple[tuple[int | None, Any], ...]
    constraints: tuple[tuple[int, Any], ...]
    schema: tuple[tuple[str, str, tuple[int, ...]], ...]


@dataclass(frozen=True)
class BatchPlan:
    """Everything a worker needs to run any batch of a sweep (picklable, sent once)."""

    store: str
    group: str
    kind_ref: str | bytes
    kind_id: str
    axes: dict[str, tuple]
    fixed: dict[str, Any]
    root_seed: int
    shape: tuple[int, ...]
    chunks: tuple[int, ...]
    schema: tuple[tuple[str, str, tuple[int, ...]], ...]
    sources: tuple[Source, ...] = ()
    retry_failed: bool = False
    retries: int = 0
    precomputed: dict[int, tuple] = field(default_factory=dict)


@dataclass(frozen=True)
class BatchReport:
    """What one batch did (returned to the client).

    Attributes
    ----------
    index : int
        The batch number.
    points : int
        Points of the batch.
    done, failed : int
        Points evaluated now, stored as done / as failed.
    kept : int
        Points of this batch already stored and kept (a batch run again for retry_failed, or
        an attempt run again after an earlier one committed the batch and lost its worker).
    kept_failed : int
        Those of them stored as failed.
    reused : int
        Points copied from an earlier grid's group instead of evaluated.
    failures : list of (str, str)
        (where, ``Type: message``) of the first failed points computed now.
    n_failures : int
        Failed points computed now.
    seconds : float
        Wall time on the worker.
    """

    index: int
    points: int
    done: int
    failed: int
    kept: int
    reused: int
    failures: list[tuple[str, str]]
    n_failures: int
    seconds: float
    kept_failed: int = 0


@dataclass(frozen=True)
class ProbeReport:
    """The first points of a sweep evaluated before its store exists.

    ``schema``: ``(name, dtype, per-point shape)`` of each result of the first successful
    point in grid order (empty when none of the probed points succeeded);
    ``seconds_per_point``: their evaluation time; ``outcomes``: flat grid index -> outcome.
    """

    schema: tuple[tuple[str, str, tuple[int, ...]], ...]
    seconds_per_point: float
    outcomes: dict[int, tuple]


# -- evaluating points ------------------------------------------------------------------
def _resolve(kind_ref: str | bytes):
    """(point function, vectorised evaluator or None) of a kind reference."""
    if isinstance(kind_ref, bytes):
        import cloudpickle

        return cloudpickle.loads(kind_ref), None
    kind = get_point_kind(kind_ref)
    return kind.function, kind.batch


def _error_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _traceback(exc: BaseException) -> str:
    """The traceback from the first frame outside this module: the point function's own
    (the sweep's frames depend on how the batch was split, so they would make equal
    failures differ from one batch size to another)."""
    tb = exc.__traceback__
    while tb is not None and tb.tb_frame.f_code.co_filename == __file__:
        tb = tb.tb_next
    return "".join(tb_module.format_exception(type(exc), exc, tb))


def _messages(caught) -> str:
    out: list[str] = []
    for w in caught:
        text = f"{w.category.__name__}: {w.message}"
        if text not in out:
            out.append(text)
    return "\n".join(out)


def _check_names(out: Any, axes: Mapping[str, Any]) -> None:
    if not isinstance(out, Mapping):
        raise TypeError(f"a point function must return a dict of results, got "
                        f"{type(out).__name__}")
    for name in out:
        if not isinstance(name, str) or not name.isidentifier() or name in RESERVED_NAMES:
            raise ValueError(f"result name {name!r} must be an identifier other than "
                             f"{', '.join(RESERVED_NAMES)}")
    clash = sorted(set(axes) & set(out))
    if clash:
        raise ValueError(f"result name(s) {clash} are also axes of the sweep")


def _as_result(name: str, value: Any) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind not in "biufcUS":
        raise TypeError(f"result {name!r} must be numeric, boolean or a string, got "
                        f"{type(value).__name__} of dtype {arr.dtype}")
    return arr


def schema_of(results: Mapping[str, np.ndarray]) -> tuple:
    """``(name, dtype string, per-point shape)`` of each result of one point."""
    out = []
    for name, arr in results.items():
        if arr.dtype.kind in "US" and arr.ndim:
            raise TypeError(f"result {name!r}: string results must be scalars, got shape "
                            f"{arr.shape}")
        dtype = "<U0" if arr.dtype.kind in "US" else arr.dtype.str
        out.append((name, dtype, tuple(int(n) for n in arr.shape)))
    return tuple(out)


def _conform(results: Mapping[str, np.ndarray], schema) -> dict[str, np.ndarray]:
    """One point's results in the sweep's schema, or a ValueError saying how they differ."""
    names = [s[0] for s in schema]
    if list(results) != names and set(results) != set(names):
        raise ValueError(f"results {sorted(results)} differ from the sweep's "
                         f"{sorted(names)} (set by its first successful point in grid order)")
    out = {}
    for name, dtype, extra in schema:
        arr = results[name]
        want = np.dtype(dtype)
        if tuple(arr.shape) != tuple(extra):
            raise ValueError(f"result {name!r} has shape {arr.shape} here but {tuple(extra)} "
                             "in the sweep's schema (set by its first successful point in grid "
                             "order): a result must have one shape over the sweep")
        if want.kind in "US":
            if arr.dtype.kind not in "US":
                raise ValueError(f"result {name!r} is {arr.dtype} here but a string in the "
                                 "sweep's schema")
        elif not np.can_cast(arr.dtype, want, "same_kind"):
            raise ValueError(f"result {name!r} is {arr.dtype} here but {want} in the sweep's "
                             "schema (set by its first successful point in grid order)")
        out[name] = arr
    return out


def _conform_columns(arrays: Mapping[str, np.ndarray], schema) -> None:
    """Check a vectorised call's result arrays (n, ...) against the schema: a ValueError.

    One dtype and one element shape per array, so its first point stands for all."""
    _conform({k: v[0] for k, v in arrays.items()}, schema)


class _Seeds(Sequence):
    """The SeedSequences of a batch's points, each built when asked for."""

    def __init__(self, params_of: Callable[[int], tuple[dict, int]], kind_id: str,
                 root_seed: int, n: int) -> None:
        self._params_of, self._kind, self._root, self._n = params_of, kind_id, root_seed, n

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self._n))]
        params, replicate = self._params_of(i)
        return np.random.SeedSequence(self._root,
                                      spawn_key=point_spawn_key(self._kind, params, replicate))


class _HadWarnings(Exception):
    pass


class _Evaluator:
    """Evaluates points given by their grid indices (arrays, one per dimension)."""

    def __init__(self, plan: BatchPlan) -> None:
        self.plan = plan
        self.function, self.vector = _resolve(plan.kind_ref)
        self.names = list(plan.axes)
        self.columns = {n: np.asarray(v) for n, v in plan.axes.items()}

    def params(self, idx: Sequence[np.ndarray], i: int) -> tuple[dict, int]:
        coords = {n: self.plan.axes[n][int(idx[d][i])] for d, n in enumerate(self.names)}
        return {**self.plan.fixed, **coords}, int(idx[-1][i])

    def evaluate(self, idx: Sequence[np.ndarray]) -> list[tuple]:
        """Outcomes ``(status, results, error, traceback, warnings)`` of the points."""
        out: list[tuple] = []
        for start, stop, payload in self.pieces(idx):
            if isinstance(payload, dict):
                texts = payload.get("warnings")
                out.extend(("done", {k: v[i] for k, v in payload.items() if k != "warnings"},
                            "", "", "" if texts is None else texts[i])
                           for i in range(stop - start))
            else:
                out.append(payload)
        return out

    def pieces(self, idx: Sequence[np.ndarray]) -> list[tuple[int, int, Any]]:
        """``(start, stop, payload)`` covering the points in order: ``payload`` is a dict
        of result arrays of ``stop - start`` points, all done (a vectorised call; without
        warnings, or with each point's own in ``"warnings"`` where the evaluator attributes
        them), or one point's outcome tuple (``stop = start + 1``)."""
        n = len(idx[-1])
        if self.vector is not None:
            return self._bisect(idx, 0, n)
        return [(i, i + 1, self._guarded(lambda i=i: self._point(idx, i))) for i in range(n)]

    def _bisect(self, idx: Sequence[np.ndarray], start: int, stop: int) -> list[tuple]:
        """One vectorised call; if it raises or warns, each half again, down to single
        points (so a failing point, or one that warns, costs about log2(n) extra calls and
        its neighbours keep their values: the evaluator is elementwise)."""
        sub = [a[start:stop] for a in idx]
        if stop - start == 1:
            return [(start, stop, self._guarded(lambda: self._vector_one(sub)))]
        try:
            return [(start, stop, self._vector(sub, stop - start))]
        except Exception:
            pass  # split outside the handler: a point's own error must not chain to this one
        half = (start + stop) // 2
        return self._bisect(idx, start, half) + self._bisect(idx, half, stop)

    def _call_vector(self, idx, n) -> tuple[dict[str, np.ndarray], list]:
        columns: dict[str, Any] = dict(self.plan.fixed)
        for d, name in enumerate(self.names):
            columns[name] = self.columns[name][idx[d]]
        seeds = _Seeds(lambda i: self.params(idx, i), self.plan.kind_id, self.plan.root_seed, n)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            out = self.vector(columns, seeds)
        # a vectorised evaluator may attribute its warnings itself: each point's own text
        texts = out.get("warnings") if isinstance(out, Mapping) else None
        if texts is not None:
            out = {k: v for k, v in out.items() if k != "warnings"}
            texts = np.asarray(texts, dtype=object)
            if texts.shape != (n,) or not all(isinstance(t, str) for t in texts):
                raise ValueError(f"the vectorised evaluator returned 'warnings' of shape "
                                 f"{texts.shape} for {n} points (one string per point)")
        _check_names(out, self.plan.axes)
        arrays = {name: _as_result(name, v) for name, v in out.items()}
        for name, arr in arrays.items():
            if arr.ndim == 0 or arr.shape[0] != n:
                raise ValueError(f"the vectorised evaluator returned {name!r} of shape "
                                 f"{arr.shape} for {n} points")
        if texts is not None:
            arrays["warnings"] = texts
        return arrays, list(caught)

    def _vector(self, idx, n) -> dict[str, np.ndarray]:
        """Result arrays of a vectorised call without warnings of its own (those it
        attributes to its points are in ``"warnings"``); _HadWarnings otherwise."""
        arrays, caught = self._call_vector(idx, n)
        if caught:
            raise _HadWarnings
        return arrays

    def _vector_one(self, idx) -> tuple:
        arrays, caught = self._call_vector(idx, 1)
        own = arrays.pop("warnings", None)
        text = "\n".join(t for t in (_messages(caught), "" if own is None else own[0]) if t)
        return ("done", {k: v[0] for k, v in arrays.items()}, "", "", text)

    def _point(self, idx, i) -> tuple:
        params, replicate = self.params(idx, i)
        seed = np.random.SeedSequence(
            self.plan.root_seed, spawn_key=point_spawn_key(self.plan.kind_id, params, replicate))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            out = self.function(dict(params), seed)
        _check_names(out, self.plan.axes)
        results = {name: _as_result(name, v) for name, v in out.items()}
        return ("done", results, "", "", _messages(caught))

    def _guarded(self, call) -> tuple:
        for attempt in range(self.plan.retries + 1):
            try:
                return call()
            except Exception as exc:
                if attempt == self.plan.retries:
                    trace = _traceback(exc)
                    return ("failed", {}, _error_text(exc), trace, "")
        raise AssertionError("unreachable")


def _fill(dtype: np.dtype):
    if dtype.kind in "fc":
        return np.nan
    if dtype.kind in "US":
        return ""
    return 0


def _reuse_sources(plan: BatchPlan, idx: list[np.ndarray], todo: np.ndarray, out: dict,
                   statuses: np.ndarray, strings: dict, keep) -> None:
    """Copy the points still to do that an earlier group (``plan.sources``) holds; clear them
    in ``todo``."""
    import zarr

    for source in plan.sources:
        if not todo.any():
            break
        candidates = np.flatnonzero(todo)
        sel, valid = [], np.ones(len(candidates), dtype=bool)
        for k, table in source.dims:
            if k is None:
                sel.append(np.full(len(candidates), table, dtype=np.int64))
            else:
                col = np.asarray(table)[idx[k][candidates]]
                valid &= col >= 0
                sel.append(col)
        for k, table in source.constraints:
            valid &= np.asarray(table)[idx[k][candidates]] >= 0
        if not valid.any():
            continue
        compatible = {s[0]: s for s in source.schema}
        if any(compatible.get(s[0]) != s for s in plan.schema):
            continue  # other results there: compute anew
        old = zarr.open_group(Path(plan.store) / source.name, mode="r")
        copied = copy_from(old, plan.schema, [c[valid] for c in sel], candidates[valid], out,
                            statuses, strings, keep)
        todo[copied] = False


def _compute(plan: BatchPlan, idx: list[np.ndarray], computed: np.ndarray, out: dict,
             statuses: np.ndarray, strings: dict) -> tuple[int, list[tuple[str, str]]]:
    """Compute the points ``computed`` (or take them from ``plan.precomputed``) into the
    batch's arrays: the number of failures and the first few, described."""
    failures: list[tuple[str, str]] = []
    n_failures = 0
    if not len(computed):
        return n_failures, failures
    evaluator = _Evaluator(plan)

    def _record(p: int, outcome: tuple) -> int:
        """Store one point's outcome in the batch's arrays; 1 if it failed."""
        status, results, error, trace, warns = outcome
        if status == "done":
            try:
                results = _conform(results, plan.schema)
            except ValueError as exc:
                status, error, trace = "failed", _error_text(exc), ""
        strings["warnings"][p] = warns
        if status == "done":
            statuses[p] = 1
            for name, value in results.items():
                out[name][p] = value
            return 0
        statuses[p] = 2
        strings["error"][p] = error
        strings["traceback"][p] = trace
        if len(failures) < MAX_REPORTED_FAILURES:
            params, replicate = evaluator.params(idx, int(p))
            where = ", ".join(f"{k}={params[k]!r}" for k in plan.axes)
            failures.append((f"{where}{', ' if where else ''}replicate={replicate}", error))
        return 1

    flat = np.ravel_multi_index(idx, plan.shape)
    pending = computed if not plan.precomputed else np.array(
        [p for p in computed if int(flat[p]) not in plan.precomputed], dtype=np.int64)
    pieces = evaluator.pieces([a[pending] for a in idx]) if len(pending) else []
    for p in computed:
        if int(flat[p]) in plan.precomputed:
            pieces.append((p, None, plan.precomputed[int(flat[p])]))
    for start, stop, payload in pieces:
        if isinstance(payload, dict):  # a vectorised call: whole columns at once
            where = pending[start:stop]
            try:  # the results only: "warnings" is the evaluator's own attribution
                _conform_columns({k: v for k, v in payload.items() if k != "warnings"},
                                 plan.schema)
            except ValueError as exc:
                payload = ("failed", {}, _error_text(exc), "", "")
                for p in where:
                    n_failures += _record(p, payload)
                continue
            statuses[where] = 1
            for name in out:
                out[name][where] = payload[name]
            if "warnings" in payload:  # the evaluator's own attribution
                strings["warnings"][where] = payload["warnings"]
            continue
        p = pending[start] if stop is not None else start
        n_failures += _record(p, payload)
    return n_failures, failures


def run_batch(plan: BatchPlan, index: int) -> BatchReport:
    """Compute (or reuse) every point of batch ``index`` and write its chunk, status last."""
    import zarr

    t0 = time.perf_counter()
    block = batch_block(index, plan.shape, plan.chunks)
    sizes = tuple(s.stop - s.start for s in block)
    n = math.prod(sizes)
    idx = [a.ravel() for a in np.meshgrid(*(np.arange(s.start, s.stop) for s in block),
                                          indexing="ij")]
    path = Path(plan.store) / plan.group

    out = {}
    for name, dtype, extra in plan.schema:
        dt = np.dtype(object) if np.dtype(dtype).kind in "US" else np.dtype(dtype)
        out[name] = np.full((n, *extra), _fill(np.dtype(dtype)), dtype=dt)
    strings = {name: np.full(n, "", dtype=object) for name in STRING_VARIABLES}
    statuses = np.zeros(n, dtype=np.int8)
    todo = np.ones(n, dtype=bool)

    def keep(codes):
        return (codes == 1) | ((codes == 2) & (not plan.retry_failed))

    rewrite = block_stored(path, "status_code", block)
    if rewrite:  # a stored batch run again (retry_failed): keep its points that stay
        group = zarr.open_group(path, mode="r+")
        copied = copy_from(group, plan.schema, list(idx), np.arange(n), out, statuses,
                            strings, keep)
        todo[copied] = False
    kept = int((~todo).sum())
    kept_failed = int(np.count_nonzero(statuses[~todo] == 2))
    _reuse_sources(plan, idx, todo, out, statuses, strings, keep)
    reused = int((~todo).sum()) - kept

    computed = np.flatnonzero(todo)
    n_failures, failures = _compute(plan, idx, computed, out, statuses, strings)

    if rewrite:  # uncommit first: an interruption now leaves the batch absent, not mixed
        group["status_code"][block] = np.zeros(sizes, dtype=np.int8)
    data = {name: out[name].reshape(*sizes, *extra) for name, _, extra in plan.schema}
    data.update({name: strings[name].reshape(sizes) for name in STRING_VARIABLES})
    write_block(path, block, data, statuses.reshape(sizes))
    return BatchReport(index=index, points=n, done=len(computed) - n_failures,
                       failed=n_failures, kept=kept, kept_failed=kept_failed,
                       reused=reused, failures=failures,
                       n_failures=n_failures, seconds=time.perf_counter() - t0)


def evaluate_point(kind_ref: str | bytes, params: Mapping[str, Any], entropy: int,
                   spawn_key: Sequence[int]) -> tuple[dict[str, np.ndarray], list[str]]:
    """Run one point's function here: (results, warning messages); its exception propagates.

    ``kind_ref``: a registered kind's name, or a cloudpickled function. The reference a
    sweep's stored results must equal, bit for bit (for a vectorised kind, the batch
    evaluator on this one point).
    """
    function, vector = _resolve(kind_ref)
    seed = np.random.SeedSequence(entropy, spawn_key=tuple(spawn_key))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if vector is not None:
            columns = {k: (np.asarray([v]) if not isinstance(v, list) else v)
                       for k, v in params.items()}
            out = {k: np.asarray(v)[0] for k, v in vector(columns, [seed]).items()}
        else:
            out = function(dict(params), seed)
    _check_names(out, {})
    results = {name: _as_result(name, v) for name, v in out.items()}
    text = _messages(caught)
    return results, text.split("\n") if text else []


def probe(plan: BatchPlan, total: int, first: int = 0, limit: int | None = None
          ) -> ProbeReport:
    """Evaluate points in grid order from ``first`` until one succeeds (:class:`ProbeReport`).

    At most ``limit`` points (default :data:`PROBE_VECTOR` in one call for a vectorised
    kind, :data:`PROBE_POINTS` one after another for others). Several probes of one point
    each may run at once (one per worker); :func:`merge_probes` combines them.
    """
    evaluator = _Evaluator(plan)
    vector = evaluator.vector is not None
    if limit is None:
        limit = PROBE_VECTOR if vector else PROBE_POINTS
    stop = min(total, first + limit)
    outcomes: dict[int, tuple] = {}
    t0 = time.perf_counter()
    schema: tuple = ()
    start = first
    while start < stop and not schema:
        flat = np.arange(start, stop if vector else start + 1)
        idx = list(np.unravel_index(flat, plan.shape))
        for f, outcome in zip(flat, evaluator.evaluate(idx), strict=True):
            outcomes[int(f)] = outcome
            if outcome[0] == "done" and not schema:
                try:
                    schema = schema_of(outcome[1])
                except TypeError as exc:
                    outcomes[int(f)] = ("failed", {}, _error_text(exc), "", outcome[4])
        start = int(flat[-1]) + 1
    seconds = (time.perf_counter() - t0) / max(1, len(outcomes))
    if vector:
        outcomes = {}  # cheap to compute again; nothing to carry
    return ProbeReport(schema=schema, seconds_per_point=seconds, outcomes=outcomes)


def merge_probes(reports: Sequence[ProbeReport]) -> ProbeReport:
    """Probes of consecutive points combined: the schema of the first successful point in
    grid order, the mean time per point, every outcome."""
    outcomes: dict[int, tuple] = {}
    for report in reports:
        outcomes.update(report.outcomes)
    schema: tuple = ()
    for f in sorted(outcomes):
        if outcomes[f][0] == "done":
            schema = next(r.schema for r in reports if f in r.outcomes)
            break
    if not outcomes:  # vectorised probes carry no outcomes: the first with a schema
        schema = next((r.schema for r in reports if r.schema), ())
    seconds = float(np.mean([r.seconds_per_point for r in reports]))
    return ProbeReport(schema=schema, seconds_per_point=seconds, outcomes=outcomes)
