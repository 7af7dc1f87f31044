"""Parameter sweeps on Dask: batched tasks, a chunked Zarr store, any scheduler.

A sweep maps a registered point kind (the model curve, a simulation with its analysis, a
fit, ... see :data:`POINT_KINDS`) over a grid of parameters times replicates, on Dask's
distributed scheduler: a ``LocalCluster`` by default, a running scheduler
(``--scheduler ADDRESS``), or an HPC batch system through dask-jobqueue (a ``[cluster]``
table in the sweep file, see :mod:`granex.sweep._cluster`).

- The grid is split into batches (blocks of neighbouring points; ``batch_size`` overrides
  :func:`choose_batch_size`: about ``target_seconds`` of work, at least 32 batches where
  points are costly, and never so small that a batch's bookkeeping -- its task, one chunk
  file per array, the commit -- exceeds 1 % of its work). One Dask task evaluates one
  batch: a kind with a vectorised evaluator (``model``) in one array call, others point
  after point. A failing point is recorded with its message and traceback; its neighbours
  are kept (a point that kills its worker process loses its batch, recomputed next run).
- Results go to a Zarr store, one chunk per batch written by its worker, committed by its
  status chunk (a batch is all there or absent). :func:`open_results` is one lazy
  ``xarray.open_zarr`` with the grid as coordinates.
- Rerunning computes only the batches not stored; a changed grid copies the points it
  shares with the old one (same parameters) and computes only the new ones.
- Each point's seed is ``SeedSequence(root_seed, spawn_key=<words of SHA-256 of the point's
  kind, parameters and replicate>)``: results are bit-identical whatever the batch size,
  the number of workers, the order of completion or an interruption; equal results give
  identical store bytes for a given batch layout.
- The client holds one status byte per point and a few batch reports, never the results:
  a sweep of 1e6 points runs in a few hundred MB of client memory. Sweeps are limited to
  :data:`MAX_POINTS` points (refused before anything is allocated).

Stores written by granex 0.1 (one netCDF file per point) are neither read nor extended:
rerun those sweeps into a new directory.

Example
-------
>>> from granex.sweep import Sweep, run_sweep, open_results
>>> sweep = Sweep(kind="model", axes={"a_s": {"start": 2e-8, "stop": 1e-6, "num": 20,
...               "log": True}, "f_s": [60.0, 113.0]}, output="fig1b")  # doctest: +SKIP
>>> run_sweep(sweep)                                                      # doctest: +SKIP
>>> open_results("fig1b").log_tau                                         # doctest: +SKIP

This is an edge module: it needs ``dask[distributed]`` and ``zarr`` (the ``sweep`` extra) to
run, and ``dask-jobqueue`` (the ``hpc`` extra) for batch systems.
"""

from __future__ import annotations

from granex.sweep import kinds as _kinds  # noqa: F401  (registers the built-in kinds)
from granex.sweep._batch import BatchReport, evaluate_point
from granex.sweep._cluster import cluster_from_config
from granex.sweep._loop import BatchOutcome
from granex.sweep._run import SweepSummary, choose_batch_size, run_sweep
from granex.sweep._spec import MAX_POINTS, Point, Sweep, canonical_json, expand_axis, load_sweep
from granex.sweep._store import Store, open_results
from granex.sweep.command import sweep_command
from granex.sweep.points import POINT_KINDS, PointKind, get_point_kind, register_point

__all__ = [
    "MAX_POINTS",
    "POINT_KINDS",
    "BatchOutcome",
    "BatchReport",
    "Point",
    "PointKind",
    "Store",
    "Sweep",
    "SweepSummary",
    "canonical_json",
    "choose_batch_size",
    "cluster_from_config",
    "evaluate_point",
    "expand_axis",
    "get_point_kind",
    "load_sweep",
    "open_results",
    "register_point",
    "run_sweep",
    "sweep_command",
]
