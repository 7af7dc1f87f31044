"""Clusters from a sweep file's ``[cluster]`` table: an HPC batch system through dask-jobqueue.

When no scheduler is given, a sweep whose file has a ``[cluster]`` table starts that cluster
instead of a ``LocalCluster``::

    [cluster]
    kind = "slurm"          # slurm, pbs, sge, lsf, htcondor (dask-jobqueue), or local
    jobs = 4                # batch jobs to start (each runs `processes` workers)
    cores = 8               # every other key goes to the dask-jobqueue class as is
    memory = "16GiB"
    processes = 8
    walltime = "02:00:00"
    queue = "normal"
    account = "granular"

``kind = "local"`` starts a ``LocalCluster`` of ``jobs`` single-threaded worker processes (the
test suite's stand-in for a batch system). The store must be on a filesystem that the
client and every worker see (``/scratch``, ``$WORK``): the workers write their batches
directly. dask-jobqueue is an optional dependency: ``pip install 'granex[hpc]'``.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator, Mapping
from typing import Any

__all__ = ["CLUSTER_KINDS", "check_cluster_config", "cluster_from_config", "plain_malloc"]

MALLOC_VARIABLE = "MALLOC_TRIM_THRESHOLD_"
LOCAL_ENVIRON_KEY = f"distributed.nanny.pre-spawn-environ.{MALLOC_VARIABLE}"
#: the line of a batch job's script that does for its workers what plain_malloc does locally
#: (Dask reads its config from DASK_* variables; None unsets an entry of pre-spawn-environ)
JOB_MALLOC_LINE = ("export DASK_DISTRIBUTED__NANNY__PRE_SPAWN_ENVIRON="
                   f"'{{\"{MALLOC_VARIABLE}\": None}}'")


@contextlib.contextmanager
def plain_malloc() -> Iterator[None]:
    """Local Dask workers started inside this keep glibc's dynamic mmap threshold.

    Dask starts workers with MALLOC_TRIM_THRESHOLD_=65536 (and leaves it in this process's
    environment, which workers inherit); setting it at all disables glibc's dynamic mmap
    threshold, so every large temporary array is mmap'ed and page-faulted afresh: numpy-heavy
    points ran 1.6-2x slower than in a plain process. Both are off inside (Dask's one thread
    per worker, OMP_NUM_THREADS=1 and the like, stays); the variable is restored after.
    """
    import dask

    saved = os.environ.pop(MALLOC_VARIABLE, None)
    try:
        with dask.config.set({LOCAL_ENVIRON_KEY: None}):
            yield
    finally:
        if saved is not None:
            os.environ[MALLOC_VARIABLE] = saved

#: ``kind`` -> the dask-jobqueue class name (``local``: distributed.LocalCluster).
CLUSTER_KINDS = {"slurm": "SLURMCluster", "pbs": "PBSCluster", "sge": "SGECluster",
                 "lsf": "LSFCluster", "htcondor": "HTCondorCluster", "local": "LocalCluster"}

_SCALARS = (str, int, float, bool)


def check_cluster_config(config: Any) -> dict[str, Any]:
    """The ``[cluster]`` table validated: a plain dict with ``kind`` and ``jobs``.

    Raises
    ------
    ValueError
        If it is not a table, ``kind`` is unknown, ``jobs`` is not an integer >= 1, or a
        value is not a string, number, boolean or list of those.
    """
    if not isinstance(config, Mapping):
        raise ValueError(f"[cluster] must be a table, got {config!r}")
    config = dict(config)
    kind = config.get("kind")
    if kind not in CLUSTER_KINDS:
        raise ValueError(f"[cluster] kind must be one of {', '.join(CLUSTER_KINDS)}, "
                         f"got {kind!r}")
    jobs = config.get("jobs", 1)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"[cluster] jobs must be an integer >= 1, got {jobs!r}")
    config["jobs"] = jobs
    for key, value in config.items():
        items = value if isinstance(value, list) else [value]
        if not all(isinstance(v, _SCALARS) for v in items) or (
                isinstance(value, float) and not math.isfinite(value)):
            raise ValueError(f"[cluster] {key} must be a string, a number, a boolean or a "
                             f"list of those, got {value!r}")
    if kind == "local":
        unknown = sorted(set(config) - {"kind", "jobs", "memory"})
        if unknown:
            raise ValueError(f"[cluster] kind = \"local\" takes only jobs and memory, got "
                             f"{unknown}")
    return config


def cluster_from_config(config: Mapping[str, Any], scale: bool = True):
    """Start the cluster a ``[cluster]`` table describes, scaled to its ``jobs``.

    ``scale=False`` builds a batch-system cluster without submitting its jobs (to inspect
    ``cluster.job_script()``).

    Returns
    -------
    distributed.deploy.Cluster
        A dask-jobqueue cluster (``kind`` slurm, pbs, ...) or a ``LocalCluster`` (``kind =
        "local"``); the caller closes it.

    Raises
    ------
    RuntimeError
        If dask-jobqueue is needed and not installed.
    """
    config = check_cluster_config(config)
    options = {k: v for k, v in config.items() if k not in ("kind", "jobs")}
    if config["kind"] == "local":
        from distributed import LocalCluster

        with plain_malloc():  # the workers, spawned here, keep the settings of a plain run
            return LocalCluster(n_workers=config["jobs"], threads_per_worker=1,
                                processes=True, host="127.0.0.1",
                                dashboard_address="127.0.0.1:0",
                                memory_limit=options.get("memory", "auto"), silence_logs=40)
    try:
        import dask_jobqueue
    except ImportError as exc:
        raise RuntimeError(f"[cluster] kind = {config['kind']!r} needs dask-jobqueue: "
                           f"pip install 'granex[hpc]' ({exc})") from exc
    cls = getattr(dask_jobqueue, CLUSTER_KINDS[config["kind"]])
    # the batch jobs' nannies start their workers as plain_malloc does here (their
    # pre-spawn-environ from the job's Dask config: MALLOC_TRIM_THRESHOLD_ unset, Dask's
    # one thread per worker kept), before any prologue the table gives
    prologue = options.get("job_script_prologue", [])
    options["job_script_prologue"] = [JOB_MALLOC_LINE, *(
        [prologue] if isinstance(prologue, str) else prologue)]
    cluster = cls(**options)
    if scale:
        cluster.scale(jobs=config["jobs"])
    return cluster
