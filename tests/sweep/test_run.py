"""Running sweeps on a local Dask cluster: batches, resume, reproducibility, faults.

The reference for every stored result is the point function evaluated in this process with
the point's own seed: a sweep must reproduce it bit for bit however it was batched or
scheduled.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import warnings

import cloudpickle
import numpy as np
import pytest
import xarray as xr

from granex.sweep import Sweep, evaluate_point, open_results, run_sweep

cloudpickle.register_pickle_by_value(sys.modules[__name__])


def noisy(params, seed):
    """A seeded random point: fails for mu above fail_above, sleeps `sleep`, logs its key."""
    if params.get("log"):
        with open(params["log"], "a") as f:
            f.write(f"{params['mu']} {params.get('tag', '')}\n")
    if params.get("sleep"):
        time.sleep(params["sleep"])
    if params["mu"] > params.get("fail_above", np.inf):
        raise ValueError(f"mu too large: {params['mu']}")
    rng = np.random.default_rng(seed)
    return {"x": rng.normal(params["mu"], 1.0), "v": params["mu"] * rng.standard_normal(3),
            "count": int(rng.integers(0, 1000)), "label": f"mu={params['mu']}"}


def reference(sweep, point):
    results, _ = evaluate_point(cloudpickle.dumps(sweep.kind), point.params, point.entropy,
                                point.spawn_key)
    return results


def store_bytes(path):
    """Every file of a store but its lock: relative path -> bytes."""
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*"))
            if p.is_file() and p.name != ".lock"}


def chunk_files(path):
    return {name for name in store_bytes(path) if "/status_code/c/" in name}


def assert_same_store(a, b):
    files_a, files_b = store_bytes(a), store_bytes(b)
    assert sorted(files_a) == sorted(files_b)
    for name in files_a:
        assert files_a[name] == files_b[name], name
    xr.testing.assert_identical(open_results(a).load(), open_results(b).load())


def wait_idle(client, timeout=60.0):
    """Wait until the scheduler runs no task (those of a stopped client may still run)."""
    deadline = time.monotonic() + timeout
    time.sleep(0.2)
    while any(client.processing().values()) and time.monotonic() < deadline:
        time.sleep(0.05)


def make_sweep(mus=(0.0, 1.0, 2.0), replicates=2, **fixed):
    return Sweep(kind=noisy, axes={"mu": list(mus), "tag": ["a", "b"]}, fixed=fixed,
                 replicates=replicates, root_seed=20011011)


def test_results_equal_the_point_function_run_here(client, tmp_path):
    sweep = make_sweep()
    summary = run_sweep(sweep, client, out=tmp_path, progress=False)
    assert (summary.total, summary.done, summary.failed, summary.skipped) == (12, 12, 0, 0)
    assert summary.complete and "12 done" in str(summary)
    ds = open_results(tmp_path)
    assert ds.sizes == {"mu": 3, "tag": 2, "replicate": 2, "v_dim_0": 3}
    assert ds.x.dims == ("mu", "tag", "replicate")
    assert ds.v.dims == ("mu", "tag", "replicate", "v_dim_0")
    assert ds["count"].dtype == np.int64
    np.testing.assert_array_equal(ds.tag, ["a", "b"])
    assert (ds.status == "done").all() and (ds.error == "").all()
    assert ds.attrs["kind"] == f"python:{__name__}.noisy" and ds.attrs["n_done"] == 12
    assert ds.x.chunks is not None  # lazy: Dask-backed
    for point in sweep.points():
        expected = reference(sweep, point)
        at = ds.isel(dict(zip(sweep.dims, point.index, strict=True)))
        for name, value in expected.items():
            np.testing.assert_array_equal(at[name].values, value, err_msg=name)
    assert len(np.unique(ds.x)) == 12


def test_rerun_skips_and_changed_grid_computes_only_new_points(client, tmp_path):
    log = tmp_path / "calls.log"
    store = tmp_path / "store"
    sweep = make_sweep(log=str(log))
    run_sweep(sweep, client, out=store, progress=False)
    assert len(log.read_text().splitlines()) == 12  # the probe's point is not run twice
    before = {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in store.rglob("*")
              if p.is_file() and p.name != ".lock"}
    summary = run_sweep(sweep, client, out=store, progress=False)
    assert (summary.done, summary.skipped, summary.batches) == (0, 12, 0)
    assert len(log.read_text().splitlines()) == 12
    assert {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in store.rglob("*")
            if p.is_file() and p.name != ".lock"} == before
    old = open_results(store).load()

    grown = make_sweep(mus=(0.0, 0.5, 1.0, 2.0), replicates=3, log=str(log))
    summary = run_sweep(grown, client, out=store, progress=False)
    assert (summary.total, summary.done, summary.skipped) == (24, 12, 12)
    calls = log.read_text().splitlines()
    assert len(calls) == 24  # 12 old + 12 new, none twice
    new = open_results(store).load()
    assert new.sizes["mu"] == 4 and new.sizes["replicate"] == 3
    names = ["x", "v", "count", "label", "status"]
    xr.testing.assert_equal(new[names].sel(mu=[0.0, 1.0, 2.0], replicate=[0, 1]), old[names])
    assert len([p for p in store.iterdir() if p.suffix == ".zarr"]) == 1  # old grid deleted
    # an axis that was fixed: only its new values are computed
    wider = Sweep(kind=noisy, axes={"mu": [0.0, 0.5, 1.0, 2.0], "tag": ["a", "b"],
                                    "log": [str(log), str(tmp_path / "other.log")]},
                  replicates=3, root_seed=20011011)
    summary = run_sweep(wider, client, out=store, progress=False)
    assert (summary.total, summary.done, summary.skipped) == (48, 24, 24)
    assert len(log.read_text().splitlines()) == 24
    assert len((tmp_path / "other.log").read_text().splitlines()) == 24
    xr.testing.assert_equal(open_results(store)[names].sel(log=str(log)).drop_vars("log").load(),
                            new[names])


def test_a_failing_point_is_recorded_and_the_others_complete(client, tmp_path):
    sweep = make_sweep(replicates=1, fail_above=1.5)
    summary = run_sweep(sweep, client, out=tmp_path, progress=False, retries=0)
    assert (summary.done, summary.failed, summary.skipped, summary.lost) == (4, 2, 0, 0)
    ds = open_results(tmp_path)
    failed = ds.sel(mu=2.0)
    assert (failed.status == "failed").all()
    assert (failed.error == "ValueError: mu too large: 2.0").all()
    assert np.isnan(failed.x).all() and np.isnan(failed.v).all()
    assert (failed.label == "").all()
    assert ds["count"].dtype == np.float64 and np.isnan(failed["count"]).all()
    done = ds.sel(mu=[0.0, 1.0])
    assert (done.status == "done").all() and np.isfinite(done.x).all()
    trace = failed.traceback.values[0, 0]
    assert "ValueError: mu too large: 2.0" in trace and "noisy" in trace
    error = "ValueError: mu too large: 2.0"
    assert sorted(summary.failures) == [("mu=2.0, tag='a', replicate=0", error),
                                        ("mu=2.0, tag='b', replicate=0", error)]

    again = run_sweep(sweep, client, out=tmp_path, progress=False, retries=0)
    assert (again.done, again.failed, again.skipped) == (0, 0, 6)
    retried = run_sweep(sweep, client, out=tmp_path, progress=False, retries=0,
                        retry_failed=True)
    assert (retried.done, retried.failed, retried.skipped) == (0, 2, 4)
    fixed = Sweep(kind=noisy, axes={"mu": [0.0, 1.0, 2.0], "tag": ["a", "b"]},
                  fixed={"fail_above": 5.0}, root_seed=20011011)
    with pytest.raises(ValueError, match="holds 6 computed points, 6 of which this sweep "
                                         "would delete"):
        run_sweep(fixed, client, out=tmp_path, progress=False)  # new params: none shared
    assert run_sweep(fixed, client, out=tmp_path, progress=False, replace=True).done == 6


def test_interrupted_run_resumes_to_the_uninterrupted_store(client, tmp_path):
    log = tmp_path / "calls.log"
    sweep = make_sweep(mus=(0.0, 1.0, 2.0, 3.0), replicates=2, sleep=0.02, log=str(log))
    reference_store = tmp_path / "whole"
    run_sweep(sweep, client, out=reference_store, progress=False, batch_size=2)
    log.unlink()

    stopped = tmp_path / "stopped"
    seen = []

    def stop_after_three(outcome):
        seen.append(outcome.index)
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, client, out=stopped, progress=False, callback=stop_after_three,
                  batch_size=2, window=2)
    wait_idle(client)  # a batch cancelled while running may still commit (identical bytes)
    stored_first = chunk_files(stopped)
    assert 3 <= len(stored_first) < 8
    partial = open_results(stopped)
    assert int((partial.status == "done").sum()) == 2 * len(stored_first)
    assert int((partial.status == "missing").sum()) == 16 - 2 * len(stored_first)

    resumed = []
    summary = run_sweep(sweep, client, out=stopped, progress=False, batch_size=2,
                        callback=lambda o: resumed.append(o.index))
    assert summary.skipped == 2 * len(stored_first)
    assert summary.done == 16 - 2 * len(stored_first)
    assert len(resumed) == 8 - len(stored_first)  # nothing stored was computed again
    assert_same_store(stopped, reference_store)


@pytest.mark.slow
def test_one_worker_and_two_workers_store_the_same_bytes(client, tmp_path):
    sweep = make_sweep(mus=(0.0, 1.0, 2.0, 3.0), replicates=2, fail_above=2.5)
    two = run_sweep(sweep, client, out=tmp_path / "two", progress=False, retries=0)
    messages = []
    one = run_sweep(sweep, None, n_workers=1, memory_limit="1GiB", out=tmp_path / "one",
                    progress=False, retries=0, announce=messages.append)
    assert (two.done, two.failed) == (one.done, one.failed) == (12, 4)
    assert_same_store(tmp_path / "one", tmp_path / "two")
    # the cluster's start-up is said (issue 28: seconds a short sweep cannot amortise)
    assert len(messages) == 2 and messages[1].startswith("dask dashboard: ")
    assert re.match(r"started a local Dask cluster of 1 worker\(s\) in \d+\.\d s", messages[0])
    if one.dashboard is not None:
        assert one.dashboard.startswith("http://127.0.0.1:")


def environment(params, seed):
    return {name.lower(): os.environ.get(name, "unset")
            for name in ("MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS")}


@pytest.mark.slow
def test_local_workers_keep_glibc_dynamic_malloc(tmp_path, monkeypatch):
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")  # as a Dask nanny leaves it
    sweep = Sweep(kind=environment, axes={"i": [0]})
    run_sweep(sweep, None, n_workers=1, memory_limit="1GiB", out=tmp_path, progress=False)
    assert os.environ["MALLOC_TRIM_THRESHOLD_"] == "65536"  # restored here
    ds = open_results(tmp_path).load()
    assert ds.malloc_trim_threshold_.item() == "unset"
    assert ds.omp_num_threads.item() == "1"  # Dask's one-thread-per-worker setting stays


@pytest.mark.slow
def test_a_local_cluster_table_gets_the_same_worker_settings(tmp_path, monkeypatch):
    # issue 28: the cluster a [cluster] table starts ran its points with Dask's malloc
    # setting, 4-5x slower than those of the cluster granex starts for itself
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")  # as a Dask nanny leaves it
    sweep = Sweep(kind=environment, axes={"i": [0]},
                  cluster={"kind": "local", "jobs": 1, "memory": "1GiB"})
    run_sweep(sweep, out=tmp_path, progress=False)
    assert os.environ["MALLOC_TRIM_THRESHOLD_"] == "65536"  # restored here
    ds = open_results(tmp_path).load()
    assert ds.malloc_trim_threshold_.item() == "unset"
    assert ds.omp_num_threads.item() == "1"


def test_scheduler_address_string(client, tmp_path):
    sweep = make_sweep(mus=(5.0,), replicates=1)
    summary = run_sweep(sweep, client.scheduler.address, out=tmp_path / "a", progress=False)
    assert summary.done == 2
    run_sweep(sweep, client, out=tmp_path / "b", progress=False)
    assert_same_store(tmp_path / "a", tmp_path / "b")


@pytest.mark.slow  # several sweeps / its own cluster
def test_killing_a_worker_mid_sweep_loses_no_point(client, tmp_path):
    client.wait_for_workers(2, timeout=60)
    pids = client.run(os.getpid)
    victim = sorted(pids.values())[0]
    sweep = make_sweep(mus=tuple(float(m) for m in range(4)), replicates=2, sleep=0.12)
    outcomes = []

    def kill_one(outcome):
        outcomes.append(outcome)
        if len(outcomes) == 2:
            os.kill(victim, signal.SIGKILL)

    summary = run_sweep(sweep, client, out=tmp_path / "killed", progress=False,
                        callback=kill_one, batch_size=2)
    assert (summary.done, summary.failed, summary.lost) == (16, 0, 0)
    # every batch reported once, stored: none lost, none duplicated
    assert sorted(o.index for o in outcomes) == list(range(8))
    assert {o.status for o in outcomes} == {"stored"}
    assert sum(o.report.done for o in outcomes) == 16
    assert victim not in client.run(os.getpid).values()
    ds = open_results(tmp_path / "killed")
    assert (ds.status == "done").all()
    for point in list(sweep.points())[::3]:
        at = ds.isel(dict(zip(sweep.dims, point.index, strict=True)))
        np.testing.assert_array_equal(at.x.values, reference(sweep, point)["x"])
    client.wait_for_workers(2, timeout=60)
    run_sweep(sweep, client, out=tmp_path / "calm", progress=False, batch_size=2)
    assert_same_store(tmp_path / "killed", tmp_path / "calm")


def dies_writing_a_chunk(params, seed):
    """Point mu = 3 kills its worker once (in a batch, once the store's group exists: not
    while the sweep probes its first points), as SIGKILL would mid-way through Zarr's write
    of a chunk: it leaves what that write leaves, the chunk's temporary (``<key>.<uuid4
    hex>.partial``) in the store, then the process dies."""
    from pathlib import Path

    marker = Path(params["marker"])
    groups = list(Path(params["store"]).glob("grid-*.zarr"))
    if params["mu"] == 3.0 and groups and not marker.exists():
        marker.write_text("died once")
        chunks = groups[0] / "x" / "c"
        chunks.mkdir(parents=True, exist_ok=True)
        (chunks / f"0.{os.urandom(16).hex()}.partial").write_bytes(b"\x28\xb5\x2f")
        os._exit(1)
    return {"x": params["mu"]}


@pytest.mark.slow  # a worker dies and is restarted
def test_a_worker_killed_writing_a_chunk_leaves_no_temporary(client, tmp_path):
    # the kill test's rare failure: a worker killed inside Zarr's atomic chunk write leaves
    # the write's temporary; the batch is redone elsewhere, and the run must not leave it
    client.wait_for_workers(2, timeout=60)
    store = tmp_path / "store"
    sweep = Sweep(kind=dies_writing_a_chunk, axes={"mu": [0.0, 1.0, 2.0, 3.0]},
                  fixed={"store": str(store), "marker": str(tmp_path / "died")})
    summary = run_sweep(sweep, client, out=store, progress=False, batch_size=1)
    assert (tmp_path / "died").exists()  # the worker did die
    assert (summary.done, summary.failed, summary.lost) == (4, 0, 0)
    assert not list(store.rglob("*.partial"))
    np.testing.assert_array_equal(open_results(store).x.values.ravel(), [0.0, 1.0, 2.0, 3.0])
    client.wait_for_workers(2, timeout=60)


def test_bad_arguments(client, tmp_path):
    sweep = make_sweep()
    with pytest.raises(ValueError, match="no store directory"):
        run_sweep(sweep, client, progress=False)
    with pytest.raises(ValueError, match="retries must be an integer >= 0"):
        run_sweep(sweep, client, out=tmp_path, retries=-1)
    with pytest.raises(ValueError, match="scheduler must be None, an address string"):
        run_sweep(sweep, 42, out=tmp_path, progress=False)
    with pytest.raises(ValueError, match="n_workers must be an integer >= 1"):
        run_sweep(sweep, None, n_workers=0, out=tmp_path / "n", progress=False)
    with pytest.raises(ValueError, match="sweep must be a Sweep"):
        run_sweep({"kind": "model"}, client, out=tmp_path)
    with pytest.raises(ValueError, match="batch_size must be an integer >= 1"):
        run_sweep(sweep, client, out=tmp_path / "b", batch_size=0)
    with pytest.raises(ValueError, match="target_seconds must be a number > 0"):
        run_sweep(sweep, client, out=tmp_path / "b", target_seconds=float("nan"))
    with pytest.raises(ValueError, match="memory_limit must be 'auto', a size"):
        run_sweep(sweep, None, out=tmp_path / "b", memory_limit="banana")
    with pytest.raises(ValueError, match="is not a sweep store"):
        open_results(tmp_path / "nowhere")
    assert not (tmp_path / "b").exists() and not (tmp_path / "n").exists()


def bad_result(params, seed):
    if params["mu"] > 1:
        return {"mu": 1.0}
    return {"status": 1.0} if params["mu"] > 0 else {"o": [object()]}


def test_invalid_results_are_recorded_as_failures(client, tmp_path):
    sweep = Sweep(kind=bad_result, axes={"mu": [0.0, 1.0, 2.0]})
    summary = run_sweep(sweep, client, out=tmp_path, progress=False, retries=0)
    assert summary.failed == 3
    ds = open_results(tmp_path).load()
    assert ds.error.sel(mu=2.0).item() == ("ValueError: result name(s) ['mu'] are also axes "
                                           "of the sweep")
    assert ds.error.sel(mu=1.0).item().startswith("ValueError: result name 'status'")
    assert ds.error.sel(mu=0.0).item().startswith("TypeError: result 'o' must be numeric")


def warner(params, seed):
    for _ in range(3):
        warnings.warn(f"careful at mu={params['mu']}", UserWarning, stacklevel=1)
    if params["mu"] > 0:
        warnings.warn("and more", RuntimeWarning, stacklevel=1)
    return {"x": params["mu"]}


def test_warnings_of_a_point_are_stored_once_each(client, tmp_path):
    sweep = Sweep(kind=warner, axes={"mu": [0.0, 1.0]})
    run_sweep(sweep, client, out=tmp_path, progress=False)
    ds = open_results(tmp_path).load()
    assert ds.warnings.sel(mu=0.0).item() == "UserWarning: careful at mu=0.0"
    assert ds.warnings.sel(mu=1.0).item() == ("UserWarning: careful at mu=1.0\n"
                                              "RuntimeWarning: and more")


def test_workers_with_another_granex_are_refused(client, tmp_path):
    def pretend_other_version():
        import granex

        granex.__version__, old = "0.0.0-other", granex.__version__
        return old

    old = client.run(pretend_other_version)
    try:
        with pytest.raises(RuntimeError, match=r"run granex 0.0.0-other .* this client granex"):
            run_sweep(make_sweep(), client, out=tmp_path, progress=False)
    finally:
        client.run(lambda: setattr(__import__("granex"), "__version__", next(iter(old.values()))))
    assert not list(tmp_path.iterdir())  # refused before anything was written
    assert run_sweep(make_sweep(), client, out=tmp_path, progress=False).done == 12


@pytest.mark.slow  # starts a second Python process as the client
def test_killed_client_resumes_to_the_uninterrupted_store(client, tmp_path):
    import subprocess

    spec = tmp_path / "sim.toml"
    spec.write_text('kind = "simulate"\nroot_seed = 4\nreplicates = 2\n'
                    '[fixed]\nf_s = 113.0\nduration = 1000.0\nsample_rate = 50.0\n'
                    '[axes]\na_s = { start = 3e-7, stop = 1e-6, num = 8, log = true }\n')
    sweep = Sweep.from_toml(spec)
    # one point per batch (these points are too cheap for the rule to split them): 16
    # batches, so that the client is killed with some stored and some not
    run_sweep(sweep, client, out=tmp_path / "whole", progress=False, batch_size=1)

    store = tmp_path / "killed"
    code = ("import sys\nfrom granex.sweep import load_sweep, run_sweep\n"
            "run_sweep(load_sweep(sys.argv[1]), sys.argv[2], out=sys.argv[3], progress=False,"
            " batch_size=1)\n")
    proc = subprocess.Popen([sys.executable, "-c", code, str(spec), client.scheduler.address,
                             str(store)])
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if store.exists() and len(chunk_files(store)) >= 3:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the client finished before it could be killed"
    finally:
        proc.kill()
        proc.wait()
    wait_idle(client)  # batches in flight finish on the workers (or not)
    stored = chunk_files(store)
    assert 3 <= len(stored) < 16
    dead = store / f".sweep.json.{proc.pid}.{'f' * 16}.tmp"
    dead.write_bytes(b'{"format":"granex-sweep-3","gran')  # a manifest cut by the kill
    live = store / f".sweep.json.{os.getpid()}.{'e' * 16}.tmp"
    live.write_bytes(b'{"format":"granex-sweep-3"')  # its writer (this process) runs

    summary = run_sweep(sweep, client, out=store, progress=False)
    # (a batch the killed client had started may still be committed by its worker meanwhile)
    assert summary.skipped >= len(stored) and summary.done + summary.skipped == 16
    assert not dead.exists() and live.exists()
    live.unlink()
    assert_same_store(store, tmp_path / "whole")


def shapes(params, seed):
    k = params["k"]
    return {"ramp": np.arange(k, dtype=np.int64), "flag": k > 1, "grid": np.ones((k, 2))}


def test_array_results_keep_their_shape_and_a_point_of_another_shape_fails(client, tmp_path):
    sweep = Sweep(kind=shapes, axes={"k": [2, 3, 4]})
    run_sweep(sweep, client, out=tmp_path / "a", progress=False)
    ds = open_results(tmp_path / "a").load()
    assert ds.ramp.dims == ("k", "replicate", "ramp_dim_0") and ds.sizes["ramp_dim_0"] == 2
    np.testing.assert_array_equal(ds.ramp.sel(k=2, replicate=0), [0.0, 1.0])
    np.testing.assert_array_equal(ds.grid.sel(k=2, replicate=0), [[1.0, 1.0], [1.0, 1.0]])
    assert ds.status.sel(k=2).item() == "done"
    for k in (3, 4):  # the schema is the first point's (in grid order): others fail, said why
        assert ds.status.sel(k=k).item() == "failed"
        assert ds.error.sel(k=k).item() == (
            f"ValueError: result 'ramp' has shape ({k},) here but (2,) in the sweep's schema "
            "(set by its first successful point in grid order): a result must have one shape "
            "over the sweep")
    same = Sweep(kind=shapes, axes={"k": [2]}, replicates=3)
    run_sweep(same, client, out=tmp_path / "b", progress=False)
    ds = open_results(tmp_path / "b")
    assert ds.ramp.dtype == np.int64 and ds.flag.dtype == bool  # complete: dtypes kept
    np.testing.assert_array_equal(ds.flag, [[True, True, True]])


def crash(params, seed):
    if params["mu"] > 0:
        os._exit(1)  # the worker process dies, as on a segfault or the OOM killer
    return {"x": params["mu"]}


@pytest.mark.slow
def test_a_point_that_kills_its_workers_is_lost_not_stored(tmp_path):
    import dask
    import distributed

    sweep = Sweep(kind=crash, axes={"mu": [0.0, 1.0]})
    # no retries, so the crashing point is lost at once; one task per worker thread at a
    # time (no queue on the worker), so the healthy batch is never sent to the worker the
    # crasher kills (with a queue there it would die with it: KilledWorker, a lost batch)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          "distributed.scheduler.worker-saturation": 1.0}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                                     dashboard_address="127.0.0.1:0", memory_limit="1GiB",
                                     silence_logs=50) as cluster, \
            distributed.Client(cluster) as c:
        first_kills = Sweep(kind=crash, axes={"mu": [1.0, 2.0]})  # every probe kills
        with pytest.raises(RuntimeError, match="the first points of the sweep could not be "
                                               "run on the workers: KilledWorker"):
            run_sweep(first_kills, c, out=tmp_path / "probe", progress=False)
        assert not (tmp_path / "probe").exists()  # a failed start leaves nothing
        c.wait_for_workers(2, timeout=60)
        outcomes = []
        # a point that kills its worker takes its batch with it: one point per batch here
        summary = run_sweep(sweep, c, out=tmp_path / "s", progress=False,
                            callback=outcomes.append, batch_size=1)
    assert (summary.done, summary.failed, summary.lost) == (1, 0, 1), outcomes
    assert not summary.complete and "1 lost (rerun to compute them)" in str(summary)
    lost = [o for o in outcomes if o.status == "lost"]
    assert len(lost) == 1 and lost[0].error.startswith("KilledWorker")
    assert lost[0].index == 1 and lost[0].points == 1
    ds = open_results(tmp_path / "s").load()
    assert ds.status.sel(mu=1.0).item() == "missing"
    assert ds.status.sel(mu=0.0).item() == "done"


def test_a_second_run_on_a_store_in_use_is_refused(client, tmp_path):
    from granex.sweep import Store

    sweep = make_sweep(mus=(0.0,), replicates=1)
    store = tmp_path / "store"
    Store(store).create()
    with Store(store).lock():  # another run holds the store
        with pytest.raises(ValueError, match="is in use by another sweep run"):
            run_sweep(sweep, client, out=store, progress=False)
        assert [p.name for p in store.iterdir()] == [".lock"]
    # the lock goes with its holder: now the run goes through, and a rerun after it too
    assert run_sweep(sweep, client, out=store, progress=False).done == 2
    assert run_sweep(sweep, client, out=store, progress=False).skipped == 2


MODEL_AXES = {"a_s": {"start": 1e-8, "stop": 3e-6, "num": 13, "log": True},
              "f_s": [60.0, 113.0], "parent": ["gaussian", "laplace"]}


@pytest.mark.slow  # several sweeps / its own cluster
def test_batch_size_does_not_change_the_data(client, tmp_path):
    """Batches of 1, 7 and 1000 points: identical data, vectorised (model) or per point."""
    model_sweep = Sweep(kind="model", axes=MODEL_AXES)
    random_sweep = make_sweep(mus=(0.0, 1.0, 2.0, 3.0, 4.0), replicates=3)
    for name, sweep in (("model", model_sweep), ("noisy", random_sweep)):
        opened = []
        for size in (1, 7, 1000):
            summary = run_sweep(sweep, client, out=tmp_path / f"{name}{size}", progress=False,
                                batch_size=size)
            assert summary.done == len(sweep)
            assert summary.batch_size <= size
            opened.append(open_results(tmp_path / f"{name}{size}").load())
        for other in opened[1:]:
            xr.testing.assert_identical(other, opened[0])
    # the model kind against the core called once on arrays, material from the one builder
    from granex.workflows.materials import build_model

    ds = open_results(tmp_path / "model1000").load()
    m = build_model({"parent": "gaussian"})
    a_s = ds.a_s.values
    np.testing.assert_array_equal(ds.log_tau.sel(parent="gaussian", f_s=113.0, replicate=0),
                                  m.log_tau(a_s, 113.0))
    np.testing.assert_array_equal(ds.regime.sel(parent="gaussian", f_s=60.0,
                                                          replicate=0), m.regime(a_s, 60.0))
    for point in list(random_sweep.points())[::4]:  # seeds from the point, not the batch
        at = opened[0].isel(dict(zip(random_sweep.dims, point.index, strict=True)))
        np.testing.assert_array_equal(at.x.values, reference(random_sweep, point)["x"])


def test_a_failing_point_in_a_vectorised_batch_keeps_its_neighbours(client, tmp_path):
    sweep = Sweep(kind="model", axes={"a_s": [2e-7, 5e-7, 1e-6], "nu": [5.0, 1.5, 8.0]},
                  fixed={"f_s": 113.0, "parent": "student_t"})
    summary = run_sweep(sweep, client, out=tmp_path / "one", progress=False, batch_size=1000)
    assert summary.batches == 1 and (summary.done, summary.failed) == (6, 3)
    ds = open_results(tmp_path / "one").load()
    bad = ds.sel(nu=1.5)
    assert (bad.status == "failed").all() and np.isnan(bad.log_tau).all()
    assert all("nu" in e for e in bad.error.values.ravel())
    run_sweep(sweep, client, out=tmp_path / "single", progress=False, batch_size=1)
    xr.testing.assert_identical(open_results(tmp_path / "single").load(), ds)
    from granex.workflows.materials import build_model

    m = build_model({"parent": "student_t", "nu": 8.0})
    np.testing.assert_array_equal(ds.log_tau.sel(nu=8.0, replicate=0),
                                  m.log_tau(np.array([2e-7, 5e-7, 1e-6]), 113.0))


def test_the_model_kind_evaluates_a_batch_in_one_call(model_batch_calls):
    from granex.sweep import _batch, kinds

    calls = model_batch_calls
    sweep = Sweep(kind="model", axes={"a_s": list(np.geomspace(2e-8, 1e-6, 50)),
                                      "parent": ["gaussian", "laplace"]},
                  fixed={"f_s": 113.0})
    plan = _batch.BatchPlan(store="", group="", kind_ref="model", kind_id="model",
                            axes=dict(sweep.axes), fixed=dict(sweep.fixed), root_seed=0,
                            shape=sweep.shape, chunks=sweep.shape, schema=())
    idx = list(np.unravel_index(np.arange(100), sweep.shape))
    outcomes = _batch._Evaluator(plan).evaluate(idx)
    assert calls == [100] and all(o[0] == "done" for o in outcomes)
    for point, outcome in zip(sweep.points(), outcomes, strict=True):
        ref = kinds.model_point(point.params, point.seed_sequence())
        assert outcome[1]["log_tau"] == ref["log_tau"] and outcome[1]["regime"] == ref["regime"]
    calls.clear()
    bad = dict(plan.fixed, method="magic")
    plan = _batch.BatchPlan(**{**plan.__dict__, "fixed": bad})
    outcomes = _batch._Evaluator(plan).evaluate([a[:5] for a in idx])
    assert calls == [5, 2, 1, 1, 3, 1, 2, 1, 1]  # the batch, then its halves, down to points
    assert all(o[0] == "failed" and "method" in o[2] for o in outcomes)
    calls.clear()  # one failing point among 64: its halves, not 64 calls
    plan = _batch.BatchPlan(**{**plan.__dict__, "fixed": {"f_s": 113.0,
                                                          "parent": "student_t"},
                               "axes": {"a_s": plan.axes["a_s"][:1],
                                        "nu": tuple(5.0 + 0.01 * i for i in range(63))
                                        + (1.5,)},
                               "shape": (1, 64, 1), "chunks": (1, 64, 1)})
    idx = list(np.unravel_index(np.arange(64), (1, 64, 1)))
    outcomes = _batch._Evaluator(plan).evaluate(idx)
    assert [o[0] for o in outcomes] == ["done"] * 63 + ["failed"]
    assert len(calls) == 1 + 2 * 6 and calls[:3] == [64, 32, 32]


@pytest.mark.slow  # several sweeps / its own cluster
def test_a_cluster_table_starts_its_cluster(tmp_path):
    """``[cluster]`` with kind = "local": the stand-in of a batch system."""
    spec = tmp_path / "s.toml"
    spec.write_text('kind = "model"\noutput = "st"\n[fixed]\nf_s = 113.0\n'
                    '[axes]\na_s = [1e-7, 3e-7, 1e-6]\n'
                    '[cluster]\nkind = "local"\njobs = 1\nmemory = "1GiB"\n')
    sweep = Sweep.from_toml(spec)
    assert sweep.cluster == {"kind": "local", "jobs": 1, "memory": "1GiB"}
    assert "cluster" not in sweep.spec()  # not part of the points' identity
    messages = []
    summary = run_sweep(sweep, progress=False, announce=messages.append)
    assert summary.done == 3
    assert messages[0].startswith("started the [cluster] table's local cluster in ")
    assert messages[1].startswith("dask dashboard: http://127.0.0.1:")
    with pytest.raises(ValueError, match=r"\[cluster\] kind must be one of slurm, pbs"):
        Sweep(kind="model", axes={"a_s": [1e-7]}, fixed={"f_s": 1.0}, cluster={"kind": "k8s"})
    with pytest.raises(ValueError, match=r"\[cluster\] jobs must be an integer >= 1"):
        Sweep(kind="model", axes={"a_s": [1e-7]}, fixed={"f_s": 1.0},
              cluster={"kind": "slurm", "jobs": 0})


def test_a_slurm_table_builds_its_job_script():
    pytest.importorskip("dask_jobqueue")
    from granex.sweep import cluster_from_config

    cluster = cluster_from_config({"kind": "slurm", "jobs": 2, "cores": 4, "memory": "8GiB",
                                   "walltime": "01:30:00", "queue": "short"}, scale=False)
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    for line in ("#SBATCH -p short", "#SBATCH -t 01:30:00", "#SBATCH --cpus-per-task=4"):
        assert line in script, script
    # issue 28: the jobs' workers start without Dask's malloc setting, as local ones do:
    # what a nanny started under the script's line would set in its workers' environment
    line = next(x for x in script.splitlines() if "PRE_SPAWN_ENVIRON" in x)
    name, value = line.removeprefix("export ").split("=", 1)
    probe = ("import json, distributed.nanny as n; print(json.dumps("
             "n._get_env_variables('distributed.nanny.pre-spawn-environ')))")
    env = {k: v for k, v in os.environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}
    out = subprocess.run([sys.executable, "-c", probe], env={**env, name: value.strip("'")},
                         capture_output=True, text=True, check=True).stdout
    environ = json.loads(out.strip().splitlines()[-1])
    assert "MALLOC_TRIM_THRESHOLD_" not in environ and environ["OMP_NUM_THREADS"] == "1", line


def _malloc_variable():
    return os.environ.get("MALLOC_TRIM_THRESHOLD_", "unset")


@pytest.mark.slow
def test_a_local_cluster_table_s_restarted_workers_keep_the_settings(monkeypatch):
    # the [cluster] table's local cluster had granex's malloc setting only while it started:
    # a worker the nanny starts again (after a restart, a memory kill) ran with Dask's
    from granex.sweep._run import _client

    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")  # as a Dask nanny leaves it
    config = {"kind": "local", "jobs": 1, "memory": "1GiB"}
    with _client(None, 1, "1GiB", config, lambda c: None) as client:
        assert set(client.run(_malloc_variable).values()) == {"unset"}
        client.restart()
        assert set(client.run(_malloc_variable).values()) == {"unset"}
    assert os.environ["MALLOC_TRIM_THRESHOLD_"] == "65536"  # restored here
