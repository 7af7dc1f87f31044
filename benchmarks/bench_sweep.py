"""Sweep throughput on a local Dask cluster of 2 workers: batches and the chunked store.

1. ``model`` sweep, marginal cost per point: t(N2) - t(N1) over N2 - N1 for two grid sizes
   timed in this run (what one more point costs, start-up and probe excluded); target
   <= 50 us per point. Beside it: the same points as one in-process array call of the model.
2. ``open_results`` of a 1e5-point store (lazy open; then loading one variable); target
   <= 2 s for the open. Timed warm (the first call of a process also imports zarr and dask).
3. CPU-bound points: the ``simulate`` kind (a synthetic experiment plus its analysis) on 1
   and on 2 workers. Parallel efficiency = (T_1 worker / T_2 workers) / 2, printed beside
   the machine's ceiling now: the same points on 1 and 2 plain processes
   (concurrent.futures). Scheduling overhead per point: (sweep on 2 workers - plain pool
   of 2) / points; target <= 2 ms.
   Beside it the marginal overhead: the same from POINTS and 4 x POINTS points, start-up
   (probe, store creation) excluded.
4. Bookkeeping per batch: a worker's own time per batch of one trivial point with 23
   results (the figure behind the batch-size rule's TASK_SECONDS and CHUNK_SECONDS); and the
   client's pace: trivial points, one per batch, N and 2N of them on 2 workers,
   (t(2N) - t(N)) / N per batch.
5. A 1e6-point ``model`` sweep in a fresh Python process (its own 2-worker cluster): wall
   time of ``run_sweep`` and the client process's peak resident memory (ru_maxrss).

Each timing is the best of REPEATS runs into fresh store directories, the compared runs taking
turns (round-robin); cluster start-up is not timed. The machine may be shared: compare
ratios, and rerun when the load is high.

    python benchmarks/bench_sweep.py [--points 64] [--samples 5e5] [--repeats 2] [--million]
"""

from __future__ import annotations

import os

# The serial baseline runs like a Dask worker: one thread for BLAS/OpenMP (set before numpy)
for _name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import logging  # noqa: E402
import math  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import warnings  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from _timing import best_time, interleaved_best  # noqa: E402


def trivial(params, seed):
    return {"x": float(params["i"])}


def wide(params, seed):
    """A trivial point with as many results as the ``simulate`` kind (23 floats)."""
    return {f"r{k}": float(params["i"] + k) for k in range(23)}


def _warm():
    from granex.sweep import POINT_KINDS, Sweep

    sweep = Sweep(kind="simulate", axes={"a_s": [4e-7]},
                  fixed={"f_s": 113.0, "duration": 200.0, "sample_rate": 50.0})
    p = next(sweep.points())
    POINT_KINDS["simulate"].function(p.params, p.seed_sequence())
    return os.getpid()


def _simulate_point(args):
    from granex.sweep import POINT_KINDS

    params, entropy, spawn_key = args
    seed = np.random.SeedSequence(entropy, spawn_key=spawn_key)
    POINT_KINDS["simulate"].function(params, seed)


def _simulate_points(jobs):
    for job in jobs:
        _simulate_point(job)


def model_sweep(n_amplitudes: int):
    from granex.sweep import Sweep

    return Sweep(kind="model", axes={
        "a_s": {"start": 1e-8, "stop": 3e-6, "num": n_amplitudes, "log": True},
        "f_s": [40.0, 60.0, 113.0, 200.0, 300.0]})


MILLION = """
import json, os, resource, sys, time
from granex.sweep import Sweep, run_sweep
if __name__ == "__main__":
    from distributed import Client, LocalCluster
    sweep = Sweep(kind="model", axes={"a_s": {"start": 1e-8, "stop": 3e-6, "num": 200000,
                  "log": True}, "f_s": [40.0, 60.0, 113.0, 200.0, 300.0]})
    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0", memory_limit="2GiB",
                      silence_logs=40) as cluster, Client(cluster) as client:
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        t0 = time.perf_counter()
        summary = run_sweep(sweep, client, out=sys.argv[1], progress=False)
        wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"wall": wall, "peak_kib": peak, "before_kib": before,
                      "done": summary.done, "batches": summary.batches,
                      "batch_size": summary.batch_size}))
"""


def issue28_model_batch(repeats: int) -> None:
    """Issue 28: a worker's cost per point of ``model`` batches (10^4 points: 2000 amplitudes
    x 5 frequencies) on a grid whose top corner is fluid (30 points warn) against the same
    grid stopped short of it (none warn), evaluated in this process by run_batch's evaluator
    (its pieces; storing them, where the attributed warnings go, is not timed here)."""
    from granex.sweep._batch import BatchPlan, _Evaluator

    def batch(a_hi: float):
        a = tuple(np.geomspace(1e-8, a_hi, 2000).tolist())
        f = (40.0, 60.0, 113.0, 200.0, 300.0)
        plan = BatchPlan(store="", group="", kind_ref="model", kind_id="model",
                         axes={"a_s": a, "f_s": f}, fixed={}, root_seed=0,
                         shape=(len(a), len(f)), chunks=(len(a), len(f)), schema=())
        ii, jj = np.meshgrid(np.arange(len(a)), np.arange(len(f)), indexing="ij")
        return _Evaluator(plan), [ii.ravel(), jj.ravel(), np.zeros(ii.size, int)]

    (e_fluid, i_fluid), (e_none, i_none) = batch(3e-6), batch(2.7e-6)  # max Gamma 1.09 / 0.98
    warned = sum(1 for o in e_fluid.evaluate(i_fluid) if o[4])
    t_fluid, t_none = interleaved_best([lambda: e_fluid.pieces(i_fluid),
                                        lambda: e_none.pieces(i_none)], repeats)[0]
    n = len(i_fluid[0])
    print(f"issue 28, model kind (load average {os.getloadavg()[0]:.1f}, best of {repeats}, "
          f"interleaved): {n} points with a fluid corner ({warned} warn) "
          f"{t_fluid / n * 1e6:.2f} us per point, without it {t_none / n * 1e6:.2f} us "
          f"(ratio {t_fluid / t_none:.2f}; goal <= 5 us per point)")


def issue28_short_points(repeats: int, n_points: int = 16) -> None:
    """Issue 28: ``n_points`` ``simulate`` points of ~0.1 s each (the kind's estimate). (a) On a
    running 2-worker cluster (granex's own settings: plain_malloc, one thread per worker)
    against the plain loop in one clean process: efficiency = loop / (2 x sweep), beside
    the machine's ceiling now (the same points on 2 plain processes). (b) ``run_sweep(...,
    scheduler=None)``, which starts (and closes) its own cluster, against the same loop, and
    that cluster's start and close alone (the cost a sweep this short cannot amortise)."""
    import time

    from distributed import Client, LocalCluster

    from granex.sweep import Sweep, run_sweep
    from granex.sweep._cluster import plain_malloc

    sweep = Sweep(kind="simulate", axes={"a_s": list(np.geomspace(3e-7, 1e-6, n_points))},
                  fixed={"f_s": 113.0, "duration": 6700.0, "sample_rate": 50.0,
                         "band": [0.01, 5.0]})
    jobs = [(p.params, p.entropy, p.spawn_key) for p in sweep.points()]
    halves = [jobs[0::2], jobs[1::2]]
    scratch = Path(tempfile.mkdtemp(prefix="bench_sweep28_"))
    counter = iter(range(10**6))

    def fresh() -> Path:
        return scratch / f"store{next(counter)}"

    def start_close():
        with plain_malloc():
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              host="127.0.0.1", dashboard_address="127.0.0.1:0",
                              silence_logs=logging.ERROR) as cluster, Client(cluster):
                pass

    try:
        with contextlib.ExitStack() as stack:
            pools = {n: stack.enter_context(ProcessPoolExecutor(n)) for n in (1, 2)}
            for n, executor in pools.items():
                list(executor.map(_simulate_points, halves[:n]))
            stack.enter_context(plain_malloc())
            cluster = stack.enter_context(LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR))
            client = stack.enter_context(Client(cluster))
            client.run(_warm)
            run_sweep(sweep, client, out=fresh(), progress=False)  # warm
            t_loop, t_two, t_sweep = interleaved_best(
                [lambda: pools[1].submit(_simulate_points, jobs).result(),
                 lambda: list(pools[2].map(_simulate_points, halves)),
                 lambda: run_sweep(sweep, client, out=fresh(), progress=False)],
                repeats)[0]
            summary = run_sweep(sweep, client, out=fresh(), progress=False)
        print(f"issue 28, {n_points} simulate points (load average {os.getloadavg()[0]:.1f}, "
              f"best of {repeats}, interleaved): loop in one plain process {t_loop:.3f} s "
              f"({t_loop / n_points * 1e3:.0f} ms per point); sweep on a running 2-worker "
              f"cluster {t_sweep:.3f} s ({summary.batches} batches of {summary.batch_size}): "
              f"efficiency {t_loop / (2 * t_sweep):.2f} (goal >= 0.8); 2 plain processes "
              f"{t_two:.3f} s: the machine's ceiling now {t_loop / (2 * t_two):.2f}")
        t_own, t_cluster = math.inf, math.inf
        for _ in range(max(1, repeats // 2)):
            t0 = time.perf_counter()
            run_sweep(sweep, None, out=fresh(), progress=False)
            t_own = min(t_own, time.perf_counter() - t0)
            t0 = time.perf_counter()
            start_close()
            t_cluster = min(t_cluster, time.perf_counter() - t0)
        print(f"   run_sweep(scheduler=None) {t_own:.2f} s, of which its 2-worker cluster's "
              f"start and close alone {t_cluster:.2f} s (efficiency {t_loop / (2 * t_own):.2f};"
              f" {t_loop / (2 * max(t_own - t_cluster, 1e-9)):.2f} without that start-up)")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=64)
    parser.add_argument("--samples", type=float, default=5e5)
    parser.add_argument("--trivial", type=int, default=400)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--sizes", type=int, nargs=2, default=(4000, 40000),
                        help="amplitudes of the two model sweeps (times 5 frequencies)")
    parser.add_argument("--million", action="store_true", help="run section 5")
    parser.add_argument("--issue28", action="store_true",
                        help="only issue 28's rows (model batches, short points, start-up)")
    args = parser.parse_args()
    if args.issue28:
        issue28_model_batch(max(args.repeats, 5))
        issue28_short_points(args.repeats)
        return

    import dask
    from distributed import Client, LocalCluster

    from granex import model
    from granex.sweep import POINT_KINDS, Sweep, evaluate_point, open_results, run_sweep
    from granex.sweep._run import LOCAL_ENVIRON_KEY, batch_bookkeeping

    sample_rate = 50.0
    def cpu_sweep(n: int):
        return Sweep(kind="simulate", axes={"a_s": list(np.geomspace(3e-7, 1e-6, n))},
                     fixed={"f_s": 113.0, "duration": args.samples / sample_rate,
                            "sample_rate": sample_rate, "band": [0.01, 5.0]})

    cpu, cpu_big = cpu_sweep(args.points), cpu_sweep(4 * args.points)
    tiny = Sweep(kind=trivial, axes={"i": list(range(args.trivial))})
    tiny_big = Sweep(kind=trivial, axes={"i": list(range(2 * args.trivial))})
    scratch = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    counter = iter(range(10**6))

    def fresh() -> Path:
        return scratch / f"store{next(counter)}"

    out: dict = {}
    try:
        _warm()
        simulate = POINT_KINDS["simulate"].function
        points = list(cpu.points())
        jobs = [(p.params, p.entropy, p.spawn_key) for p in points]
        jobs_big = [(p.params, p.entropy, p.spawn_key) for p in cpu_big.points()]
        # Both pools and both clusters stay up and take turns (round-robin), so that a burst
        # of load from other jobs hits them alike; pools are started first, while this
        # process's environment is clean (a Dask nanny leaves MALLOC_TRIM_THRESHOLD_ in it)
        saved = os.environ.pop("MALLOC_TRIM_THRESHOLD_", None)
        with contextlib.ExitStack() as stack:
            pools = {n: stack.enter_context(ProcessPoolExecutor(n)) for n in (1, 2)}
            for n, executor in pools.items():
                list(executor.map(_simulate_point, jobs[:n]))
            stack.enter_context(dask.config.set({LOCAL_ENVIRON_KEY: None}))
            clients = {}
            for n_workers in (1, 2):
                cluster = stack.enter_context(LocalCluster(
                    n_workers=n_workers, threads_per_worker=1, processes=True,
                    host="127.0.0.1", dashboard_address="127.0.0.1:0", memory_limit="2GiB",
                    silence_logs=logging.ERROR))
                clients[n_workers] = stack.enter_context(Client(cluster))
                clients[n_workers].run(_warm)
            walls = interleaved_best(
                [lambda: list(pools[1].map(_simulate_point, jobs)),
                 lambda: list(pools[2].map(_simulate_point, jobs)),
                 lambda: run_sweep(cpu, clients[1], out=fresh(), progress=False),
                 lambda: run_sweep(cpu, clients[2], out=fresh(), progress=False),
                 lambda: list(pools[2].map(_simulate_point, jobs_big)),
                 lambda: run_sweep(cpu_big, clients[2], out=fresh(), progress=False)],
                args.repeats)[0]
            pool = {1: walls[0], 2: walls[1], "big": walls[4]}
            sweeps = {1: walls[2], 2: walls[3], "big": walls[5]}
            client = clients[2]
            n1, n2 = (5 * n for n in args.sizes)
            small, large = model_sweep(args.sizes[0]), model_sweep(args.sizes[1])
            run_sweep(model_sweep(200), client, out=fresh(), progress=False)  # warm
            out["t1"], out["t2"] = interleaved_best(
                [lambda: run_sweep(small, client, out=fresh(), progress=False),
                 lambda: run_sweep(large, client, out=fresh(), progress=False)],
                args.repeats)[0]
            out["n1"], out["n2"] = n1, n2
            hundred_k = fresh()
            summary = run_sweep(model_sweep(20000), client, out=hundred_k, progress=False)
            out["batch_100k"] = summary.batch_size
            out["t_tiny"], out["t_tiny_big"] = interleaved_best(
                [lambda: run_sweep(tiny, client, out=fresh(), progress=False, batch_size=1),
                 lambda: run_sweep(tiny_big, client, out=fresh(), progress=False,
                                   batch_size=1)], args.repeats)[0]
            out["batch_tiny"] = run_sweep(tiny, client, out=fresh(), progress=False).batch_size
            # a worker's own time per batch (run_batch's clock: reuse checks, the point,
            # writing 27 chunk files, the commit), median over the batches
            seconds = []
            run_sweep(Sweep(kind=wide, axes={"i": list(range(args.trivial))}), client,
                      out=fresh(), progress=False, batch_size=1,
                      callback=lambda o: seconds.append(o.report.seconds) if o.report else None)
            out["worker_batch"] = float(np.median(seconds))
        if saved is not None:
            os.environ["MALLOC_TRIM_THRESHOLD_"] = saved
        m = model.default_material()
        a_s = np.geomspace(1e-8, 3e-6, args.sizes[1])[:, None]
        f_s = np.array([40.0, 60.0, 113.0, 200.0, 300.0])
        with warnings.catch_warnings():  # the grid's top corner is fluid (Gamma up to 1.09)
            warnings.simplefilter("ignore")
            out["t_array"] = best_time(lambda: m.log_tau(a_s, f_s), args.repeats)
        # open_results of 1e5 points, warm (imports done by the first call)
        open_results(hundred_k)
        out["t_open"] = best_time(lambda: open_results(hundred_k), args.repeats)
        out["t_load"] = best_time(lambda: open_results(hundred_k).log_tau.values,
                                  args.repeats)
        out["t_load_all"] = best_time(lambda: open_results(hundred_k).load(), 1)

        import cloudpickle

        ref = cloudpickle.dumps(trivial)
        tiny_points = list(tiny.points())
        out["t_direct"] = best_time(
            lambda: [evaluate_point(ref, p.params, p.entropy, p.spawn_key)
                     for p in tiny_points], args.repeats)
        t_serial = best_time(lambda: [simulate(p.params, p.seed_sequence()) for p in points],
                             1)
        if args.million:
            done = subprocess.run([sys.executable, "-c", MILLION, str(fresh())],
                                  capture_output=True, text=True, check=True,
                                  env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
            out["million"] = json.loads(done.stdout.strip().splitlines()[-1])
    finally:
        shutil.rmtree(scratch, ignore_errors=True)

    load = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores, load average {load[0]:.2f} {load[1]:.2f} "
          f"{load[2]:.2f} (shared with other jobs: wall times are upper bounds)")
    marginal = (out["t2"] - out["t1"]) / (out["n2"] - out["n1"])
    print(f"1. model sweep on 2 workers: t({out['n1']}) = {out['t1']:.3f} s, "
          f"t({out['n2']}) = {out['t2']:.3f} s, best of {args.repeats}")
    print(f"   marginal cost per point : {marginal * 1e6:8.2f} us  (target <= 50 us: "
          f"{'met' if marginal <= 50e-6 else 'NOT met'}; ratio to target "
          f"{marginal / 50e-6:.3f}); 0.1: ~26000 us")
    print(f"   one in-process array call of log_tau: {out['t_array'] / out['n2'] * 1e6:.2f} us "
          "per point")
    print(f"2. open_results, 1e5 points (batches of {out['batch_100k']}): open "
          f"{out['t_open']:.3f} s (target <= 2 s: "
          f"{'met' if out['t_open'] <= 2 else 'NOT met'}); load log_tau "
          f"{out['t_load']:.3f} s; load all {out['t_load_all']:.3f} s")
    speedup = sweeps[1] / sweeps[2]
    ceiling = pool[1] / pool[2]
    efficiency = speedup / 2
    overhead = (sweeps[2] - pool[2]) / args.points
    print(f"3. simulate + analysis: {args.points} points x {args.samples:.0e} samples, "
          f"best of {args.repeats}")
    print(f"   serial in-process       : {t_serial:8.3f} s "
          f"({t_serial / args.points * 1e3:.0f} ms per point)")
    print(f"   sweep, 1 / 2 workers     : {sweeps[1]:.3f} s / {sweeps[2]:.3f} s")
    print(f"   plain processes, 1 / 2   : {pool[1]:.3f} s / {pool[2]:.3f} s")
    print(f"   parallel efficiency      : {efficiency:.3f}  (target >= 0.85: "
          f"{'met' if efficiency >= 0.85 else 'NOT met'}); plain-process ceiling now "
          f"{ceiling / 2:.3f}; share of the ceiling {speedup / ceiling:.3f}")
    marginal_overhead = ((sweeps["big"] - sweeps[2]) - (pool["big"] - pool[2])) / (
        3 * args.points)
    print(f"   scheduling overhead      : {overhead * 1e3:.2f} ms per point (sweep on 2 "
          f"workers minus the plain pool of 2, start-up included; target <= 2 ms: "
          f"{'met' if overhead <= 2e-3 else 'NOT met'})")
    print(f"   marginal overhead        : {marginal_overhead * 1e3:.2f} ms per point (from "
          f"{args.points} and {4 * args.points} points, start-up excluded: sweep "
          f"{sweeps[2]:.3f} / {sweeps['big']:.3f} s, pool {pool[2]:.3f} / {pool['big']:.3f} s;"
          f" target <= 2 ms: {'met' if marginal_overhead <= 2e-3 else 'NOT met'})")
    per_batch = (out["t_tiny_big"] - out["t_tiny"]) / args.trivial
    print(f"4. bookkeeping per batch: a worker's own time per batch of one trivial point with "
          f"23 results (median): {out['worker_batch'] * 1e3:.2f} ms; the batch-size rule "
          f"assumes {batch_bookkeeping(27) * 1e3:.1f} ms for its 27 arrays, the Dask round "
          "trip included (TASK_SECONDS + 27 CHUNK_SECONDS)")
    print(f"   the client's pace with one-point batches ({args.trivial} and "
          f"{2 * args.trivial} trivial points on 2 workers): {per_batch * 1e3:.2f} ms per "
          f"batch ({1 / per_batch:.0f} batches/s: what one client can feed); in-process eval "
          f"{out['t_direct'] / args.trivial * 1e3:.4f} ms per point; the rule puts these "
          f"{args.trivial} points in batches of {out['batch_tiny']}")
    if "million" in out:
        r = out["million"]
        print(f"5. 1e6-point model sweep on 2 workers: {r['wall']:.1f} s wall "
              f"({r['wall']:.2e} s = {r['wall'] / 1e6 * 1e6:.1f} us per point, "
              f"{r['batches']} batches of {r['batch_size']}); client peak RSS "
              f"{r['peak_kib'] / 2**20:.2f} GiB ({r['before_kib'] / 2**20:.2f} GiB before the "
              "run; target well under 2 GiB)")


if __name__ == "__main__":
    main()
