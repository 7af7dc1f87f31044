"""Progress bars: on stderr when it is a terminal, never on stdout, nothing in a pipe or in
click's test runner; the core's ``progress`` hook does not change the series."""

from __future__ import annotations

import fcntl
import os
import pty
import struct
import subprocess
import sys
import termios
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from granex import cli, model, simulate

SRC = str(Path(__file__).resolve().parents[2] / "src")


def test_the_progress_hook_reports_every_chunk_and_changes_nothing():
    m = model.default_material()
    calls = []
    with_bar = simulate.vibration(m, 0.6e-6, 113.0, 3 * 3600.0, seed=5,
                                  progress=lambda done, total: calls.append((done, total)))
    plain = simulate.vibration(m, 0.6e-6, 113.0, 3 * 3600.0, seed=5)
    n = plain.sizes["time"]
    assert n > 2**20  # more than one chunk of the engine
    assert [t for _, t in calls] == [n] * len(calls) and len(calls) == -(-n // 2**20)
    done = [d for d, _ in calls]
    assert done == sorted(done) and done[-1] == n
    np.testing.assert_array_equal(with_bar.values, plain.values)
    np.testing.assert_array_equal(with_bar.attrs["fracture_time"], plain.attrs["fracture_time"])


def test_no_bar_in_clicks_runner(tmp_path):
    res = CliRunner().invoke(cli.main, ["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "3h",
                                        "--seed", "1", "-o", str(tmp_path / "s.nc")],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert res.stderr == "" and "\r" not in res.stdout
    assert res.stdout.startswith("wrote ")


def test_the_bar_is_on_a_terminal_stderr_and_never_on_stdout(tmp_path):
    """``granex simulate`` with stderr on a pseudo-terminal (120 columns) and stdout a pipe."""
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    env = {**os.environ, "PYTHONPATH": SRC}
    proc = subprocess.Popen([sys.executable, "-m", "granex.cli", "simulate", "-a", "0.6um",
                             "-f", "113Hz", "-d", "3h", "--seed", "1", "-o",
                             str(tmp_path / "s.nc")], stdout=subprocess.PIPE, stderr=follower,
                            env=env)
    os.close(follower)
    seen = b""
    while True:
        try:
            data = os.read(leader, 65536)
        except OSError:  # the terminal closed with the process
            break
        if not data:
            break
        seen += data
    stdout = proc.stdout.read().decode()
    assert proc.wait() == 0
    os.close(leader)
    assert b"granex simulate" in seen and b"sample/s" in seen
    assert stdout.startswith("wrote ") and "sample/s" not in stdout and "\r" not in stdout


@pytest.mark.dem
def test_a_dem_run_reports_its_cycles_and_runs_the_same():
    """``dem.shake_run(progress=...)``: after the preparation and the measurement, the same
    trajectory as without it."""
    dem = pytest.importorskip("granex.dem")
    pytest.importorskip("lammps")
    bed = dem.Bed(n_grains=120, width=10.0, seed=3)
    kw = dict(seed=1, n_precondition=1, n_ramp=1, n_relax=1)
    calls = []
    with_bar = dem.shake_run(bed, 3e-7, 800.0, 6, progress=lambda d, t: calls.append((d, t)),
                             **kw)
    plain = dem.shake_run(bed, 3e-7, 800.0, 6, **kw)
    np.testing.assert_array_equal(with_bar.theta.values, plain.theta.values)
    np.testing.assert_array_equal(with_bar.floor_force.values, plain.floor_force.values)
    total = calls[-1][1]
    assert total == 6 + 1 + 1 + 1 + 1  # measured + relax, preconditioning's step up, its
    # cycle and the ramp (shake_run's n_before)
    assert [d for d, _ in calls] == [total - 6, total]
