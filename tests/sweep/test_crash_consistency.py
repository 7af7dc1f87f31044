"""Issue 29's crash-consistency test: ``granex analyze`` and ``granex sweep`` killed with
SIGKILL at random points (20 kills each, seeded delays over 1.3 times the run's measured
length, raised when a run outlives it), real processes. After each kill the folder (or
store) holds the old or the new complete result -- never a mix -- and a rerun makes the new
result byte for byte.

The runs are forked from one helper process that imported granex once, and the modules the
commands import lazily (matplotlib, zarr, netCDF4, distributed: a start of Python and granex
costs seconds on the shared test machine, and each forked run imported these again, 330
modules for a sweep; a fork costs milliseconds), so the kills land inside the work, not in
start-up. In that helper a figure's bytes are a PNG signature and the
figure's titles instead of its drawing (drawing is 93 % of an analysis of the example,
profiled; what is under test is how the files are committed, and the analysis writes the
same 9 files). The sweeps run on the session's Dask cluster; after each kill the test waits
for its workers to finish the batches they had started.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow

SERIES = str(files("granex") / "data" / "example_series.csv")
SRC = str(Path(__file__).resolve().parents[2] / "src")
KILLS = 20

#: the helper: reads JSON commands on stdin; {"run": argv} forks a child running
#: ``granex ARGV`` (prints its pid), {"wait": pid} reaps it (prints its exit status, -9 for
#: SIGKILL)
_ZYGOTE = r"""
import json, os, sys
import granex.cli, granex.sweep, granex.workflows.analyze, granex.plots  # imported once
import granex.cli.data_commands, granex.workflows.sweep_page  # and what the commands import
import distributed, matplotlib.pyplot, netCDF4, xarray.backends.zarr, zarr  # lazily
from granex import cli

def figure_bytes(fig, fmt="png", dpi=None):  # see the module's docstring
    titles = [ax.get_title() + ax.get_xlabel() + ax.get_ylabel() for ax in fig.axes]
    return b"\x89PNG\r\n\x1a\n" + json.dumps([fmt, titles]).encode()

granex.plots.figure_bytes = figure_bytes
for line in sys.stdin:
    cmd = json.loads(line)
    if "run" in cmd:
        pid = os.fork()
        if pid == 0:
            null = os.open(os.devnull, os.O_RDWR)
            os.dup2(null, 1)
            os.dup2(null, 2)
            try:
                code = cli.main(cmd["run"], standalone_mode=False) or 0
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 1
            except BaseException:
                code = 3
            os._exit(code)
        print(pid, flush=True)
    else:
        _, status = os.waitpid(cmd["wait"], 0)
        print(os.waitstatus_to_exitcode(status), flush=True)
"""


class Zygote:
    def __init__(self, state_dir: Path):
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([SRC, *sys.path]),
               "GRANEX_STATE_DIR": str(state_dir), "MPLBACKEND": "Agg"}
        self.proc = subprocess.Popen([sys.executable, "-c", _ZYGOTE], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True, env=env)

    def _ask(self, cmd) -> int:
        self.proc.stdin.write(json.dumps(cmd) + "\n")
        self.proc.stdin.flush()
        return int(self.proc.stdout.readline())

    def run(self, args, kill_after: float | None = None) -> int:
        """Run ``granex ARGS``; SIGKILL it after ``kill_after`` seconds (if still running)."""
        pid = self._ask({"run": [str(a) for a in args]})
        if kill_after is not None:
            time.sleep(kill_after)
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        return self._ask({"wait": pid})

    def timed(self, args) -> float:
        t0 = time.perf_counter()
        assert self.run(args) == 0
        return time.perf_counter() - t0

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


@pytest.fixture
def zygote(tmp_path):
    state = tmp_path / "state"
    state.mkdir()
    z = Zygote(state)
    yield z
    z.close()


class Delay:
    """One run's kill delay [s]; ``code``: the run's exit status (-9: it was killed)."""

    def __init__(self, seconds: float):
        self.seconds, self.code = seconds, None

    def __repr__(self) -> str:
        return f"Delay({self.seconds:.3f} s, exit {self.code})"


def killing_delays(seed: int, length: float):
    """Seeded delays over 1.3 times a run's measured ``length``, until :data:`KILLS` runs were
    killed (a delay past a run's end kills nothing: its run counts as finished, not as a
    kill). A run's length varies by tens of percent on the loaded machine, and more when
    another test starts beside it: a run still going when killed past ``length`` raises
    ``length`` to that delay, so the kills keep reaching the commit at the run's end (with
    the one measured length only, all 20 kills of one run on a loaded machine landed before
    it)."""
    rng = np.random.default_rng(seed)
    kills = 0
    for _ in range(3 * KILLS):
        delay = Delay(float(rng.uniform(0.0, 1.3 * length)))
        yield delay
        kills += delay.code == -9
        if delay.code == -9:
            length = max(length, delay.seconds)
        if kills == KILLS:
            return
    raise AssertionError(f"only {kills} of {3 * KILLS} runs were killed")


def tree(path: Path, skip=(".lock",)) -> dict[str, bytes]:
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*"))
            if p.is_file() and p.name not in skip}


def test_analyze_killed_anywhere_leaves_the_old_or_the_new_result(zygote, tmp_path):
    from granex.io.write._commit import recover

    old_args = ["analyze", SERIES, "--force"]
    new_args = ["analyze", SERIES, "--jump", "0.76mrad", "--force"]
    refs = {}
    for name, args in (("old", old_args), ("new", new_args)):
        refs[name] = tmp_path / f"ref_{name}"
        assert zygote.run([*args, "--out", refs[name]]) == 0
    length = zygote.timed([*new_args, "--out", tmp_path / "timing"])
    old, new = tree(refs["old"]), tree(refs["new"])
    assert old != new
    work = tmp_path / "work"
    work.mkdir()
    out = work / "out"
    seen = {"old": 0, "new": 0}
    for delay in killing_delays(29, length):
        shutil.rmtree(out, ignore_errors=True)
        shutil.copytree(refs["old"], out)
        delay.code = zygote.run([*new_args, "--out", out], kill_after=delay.seconds)
        recover(out)  # what the next granex output there does first
        now = tree(out)
        assert now in (old, new), (delay, sorted(set(now) ^ set(new)))
        seen["old" if now == old else "new"] += 1
        assert zygote.run([*new_args, "--out", out]) == 0  # the rerun
        assert tree(out) == new, delay
        assert sorted(p.name for p in work.iterdir()) == ["out"], delay  # no temporaries
    assert seen["old"] and seen["new"], seen  # the kills landed before and after the commit


SWEEP = """\
kind = "model"
root_seed = 1
[fixed]
f_s = 113.0
[axes]
a_s = {{ start = 1e-8, stop = 2e-6, num = {num}, log = true }}
parent = ["gaussian", "laplace"]
"""


def _wait_idle(client, timeout=30.0):
    """Until no worker runs a task (those a killed sweep had started finish their batch)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        busy = client.run(lambda dask_worker: len(dask_worker.state.executing))
        if not any(busy.values()) and not client.run_on_scheduler(
                lambda dask_scheduler: len(dask_scheduler.tasks)):
            return
        time.sleep(0.05)
    raise AssertionError("the workers kept running after the sweep was killed")


def test_a_sweep_killed_anywhere_keeps_each_stored_batch_and_a_rerun_completes_it(
        zygote, client, tmp_path):
    import dask

    from granex.sweep import open_results

    old_spec, new_spec = tmp_path / "old.toml", tmp_path / "new.toml"
    old_spec.write_text(SWEEP.format(num=6))
    new_spec.write_text(SWEEP.format(num=11))  # the old 6 amplitudes and 5 between them
    opts = ["--scheduler", client.scheduler.address, "--no-progress", "--batch-size", "2"]
    ref_old, ref_new = tmp_path / "ref_old", tmp_path / "ref_new"
    assert zygote.run(["sweep", old_spec, "--out", ref_old, *opts]) == 0
    shutil.copytree(ref_old, ref_new)
    t0 = time.perf_counter()
    assert zygote.run(["sweep", new_spec, "--out", ref_new, *opts]) == 0
    length = time.perf_counter() - t0
    new = tree(ref_new)
    values = {"old": open_results(ref_old).log_tau.values,
              "new": open_results(ref_new).log_tau.values}
    store = tmp_path / "store"
    grids = set()
    for delay in killing_delays(2029, length):
        shutil.rmtree(store, ignore_errors=True)
        shutil.copytree(ref_old, store)
        delay.code = zygote.run(["sweep", new_spec, "--out", store, *opts],
                                kill_after=delay.seconds)
        _wait_idle(client)
        with dask.config.set(scheduler="synchronous"):  # a small store: no round trips
            ds = open_results(store).load()  # readable: the manifest and the group it names
        grid = "old" if ds.sizes["a_s"] == 6 else "new"
        grids.add((grid, ds.attrs["n_done"] == ds.status.size))
        done = ds.status.values == "done"
        assert ds.attrs["n_done"] >= (12 if grid == "old" else 0)
        np.testing.assert_array_equal(ds.log_tau.values[done], values[grid][done])
        assert np.isnan(ds.log_tau.values[~done]).all()
        assert zygote.run(["sweep", new_spec, "--out", store, *opts]) == 0  # the rerun
        assert tree(store) == new, delay
    assert ("old", True) in grids and ("new", True) in grids, grids
