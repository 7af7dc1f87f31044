"""A local cluster whose worker processes die as it starts: the error says what happened.

Real processes: ``granex sweep`` run as a program, starting its own local cluster, whose
workers are ended by a worker preload (Dask's ``DASK_DISTRIBUTED__WORKER__PRELOAD``) that
exits or raises, or stopped by Dask's nanny for a memory limit a worker cannot start in.
It used to be "Nanny failed to start." or "the Dask workers cannot run granex.sweep:
CommClosedError", naming neither the cause nor the remedy.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytest.importorskip("distributed")

SPEC = """\
kind = "model"
root_seed = 1
output = "store"
[fixed]
f_s = 113.0
[axes]
a_s = [1e-7, 1e-6]
"""


def sweep(tmp_path, *args, preload: str | None = None) -> subprocess.CompletedProcess:
    (tmp_path / "s.toml").write_text(SPEC)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    if preload is not None:
        (tmp_path / "ender.py").write_text(preload)
        env["DASK_DISTRIBUTED__WORKER__PRELOAD"] = '["ender"]'
    return subprocess.run([sys.executable, "-m", "granex.cli", "sweep", "s.toml",
                           "--no-progress", "--workers", "1", *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)


def error_line(result) -> str:
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = [x for x in result.stderr.splitlines() if x.startswith("granex: error:")]
    assert len(lines) == 1, result.stderr
    return lines[0]


def test_a_worker_exiting_at_start_is_named_with_its_status_and_the_preload(tmp_path):
    line = error_line(sweep(tmp_path, preload="import os\nos._exit(3)\n"))
    assert "the local Dask cluster could not start" in line
    assert "exited with status 3" in line
    assert "['ender']" in line and "DASK_DISTRIBUTED__WORKER__PRELOAD" in line
    assert "Nanny failed" not in line
    assert not (tmp_path / "store").exists()  # a failed start leaves nothing


@pytest.mark.slow  # a third cluster start
def test_a_worker_raising_at_start_is_named_with_its_error(tmp_path):
    line = error_line(sweep(tmp_path, preload="raise RuntimeError('no licence server')\n"))
    assert "a worker process raised RuntimeError: no licence server" in line
    assert "['ender']" in line
    assert not (tmp_path / "store").exists()


@pytest.mark.slow  # the nanny restarts its workers a few times first
def test_a_memory_limit_a_worker_cannot_start_in_names_the_option(tmp_path):
    line = error_line(sweep(tmp_path, "--memory-limit", "1MiB"))
    assert "went over 95 % of its memory limit ('1MiB'" in line
    assert "--memory-limit" in line
    assert "cannot run granex.sweep" not in line
    assert not (tmp_path / "store").exists()
