"""Reading a long CSV series: granex.io.read_series against numpy.loadtxt and pandas.read_csv.

Writes a ``time,theta`` CSV of ``--rows`` rows (default 1e7, ~220 MB) to a temporary folder and
reads it in a fresh process per reader and run, so that each peak resident memory is its own:
granex's typed, chunked reader (``read_series``, with its checks and the DataArray), the floor
``pandas.read_csv(path, engine="c")`` (pandas' default: its parallel C reader on a file this
size) and, with ``--loadtxt``, ``numpy.loadtxt(dtype=float64)``. The readers take turns
(``--repeats`` rounds). Prints each reader's best wall and CPU time and its peak resident memory
above the interpreter's (in bytes per row; 16 bytes per row is the two float64 columns
themselves; a reader that maps the file counts its pages), and granex's ratios to the others.

Then, in this process (issue 28: interleaved, best of ``--repeats``, with the load average):
``read_series`` against ``pandas.read_csv`` and against granex's parse alone (``read_columns``,
pandas' C reader on chunks in threads): the rest is the checks (time grid, NaN, units).

Run: ``python benchmarks/bench_read.py [--rows N] [--repeats R] [--loadtxt]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

_CHILD = r"""
import json, resource, sys, time
path, which = sys.argv[1], sys.argv[2]
import numpy as np
if which == "granex":
    import xarray as xr
    from granex import io
    xr.DataArray(np.zeros(2), dims="t")  # xarray imports its duck-array modules on first use
    read = lambda: io.read_series(path)
elif which == "loadtxt":
    read = lambda: np.loadtxt(path, delimiter=",", skiprows=1, dtype=np.float64)
else:
    import pandas as pd
    read = lambda: pd.read_csv(path, engine="c")
def rss():
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * resource.getpagesize()
before = rss()
t0, c0 = time.perf_counter(), time.process_time()
out = read()
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"wall": wall, "cpu": cpu, "peak": peak - before, "held": rss() - before}))
"""


def write_series(path: Path, rows: int, chunk: int = 1_000_000) -> None:
    """A random walk sampled at 1 kHz, time in s and theta in mrad, in chunks."""
    rng = np.random.default_rng(2024)
    level = 0.0
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("time [s],theta [mrad]\n")
        for start in range(0, rows, chunk):
            n = min(chunk, rows - start)
            t = (start + np.arange(n)) * 1e-3
            x = level + np.cumsum(rng.normal(scale=1e-3, size=n))
            level = float(x[-1])
            np.savetxt(fh, np.column_stack([t, x]), fmt=("%.3f", "%.6e"), delimiter=",")


def measure(path: Path, which: str) -> dict[str, float]:
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[1] / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    res = subprocess.run([sys.executable, "-c", _CHILD, str(path), which], check=True,
                         capture_output=True, text=True, env=env)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=10_000_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--loadtxt", action="store_true", help="time numpy.loadtxt too (slow)")
    args = ap.parse_args()
    readers = ["granex", "pandas"] + (["loadtxt"] if args.loadtxt else [])
    best: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "series.csv"
        write_series(path, args.rows)
        size = path.stat().st_size
        print(f"{args.rows:.3g} rows, {size / 1e6:.0f} MB of CSV, {args.repeats} rounds")
        for _ in range(args.repeats):
            for w in readers:
                got = measure(path, w)
                old = best.setdefault(w, dict(got))
                for k in got:
                    old[k] = min(old[k], got[k])
        print(f"{'reader':>8} {'wall [s]':>9} {'cpu [s]':>8} {'peak [B/row]':>13} "
              f"{'held [B/row]':>13}")
        for w, r in best.items():
            print(f"{w:>8} {r['wall']:>9.3f} {r['cpu']:>8.3f} {r['peak'] / args.rows:>13.1f} "
                  f"{r['held'] / args.rows:>13.1f}")
        g = best["granex"]
        for w in readers[1:]:
            print(f"granex / {w}: wall {g['wall'] / best[w]['wall']:.2f}x, cpu "
                  f"{g['cpu'] / best[w]['cpu']:.2f}x, peak memory "
                  f"{g['peak'] / best[w]['peak']:.2f}x")
        in_process(path, args.repeats)


def in_process(path: Path, repeats: int) -> None:
    """Issue 28's row: the readers timed in turns in this process."""
    import pandas as pd
    import xarray as xr
    from _timing import interleaved_best

    from granex import io
    from granex.io.read.delimited import inspect_layout, read_columns

    xr.DataArray(np.zeros(2), dims="t")  # xarray's first-use imports, untimed
    wall, cpu = interleaved_best(
        [lambda: io.read_series(path), lambda: pd.read_csv(path, engine="c"),
         lambda: read_columns(inspect_layout(path), [1, 0])], repeats)
    print(f"in one process (load average {os.getloadavg()[0]:.1f}, interleaved best of "
          f"{repeats}): read_series / pandas.read_csv wall {wall[0] / wall[1]:.2f}x, cpu "
          f"{cpu[0] / cpu[1]:.2f}x (goal <= 1.2); granex's parse alone (read_columns) "
          f"{wall[2] / wall[1]:.2f}x wall, {cpu[2] / cpu[1]:.2f}x cpu")


if __name__ == "__main__":
    main()
