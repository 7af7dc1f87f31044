"""The examples under examples/ run as a user runs them, and say what they claim."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(name: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(EXAMPLES / name)], capture_output=True,
                          text=True, timeout=120, check=False)


def test_quickstart_runs_and_recovers_the_truth():
    done = _run("quickstart.py")
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""  # no warning, no traceback
    out = done.stdout
    # ln(1 - Phi(10)^1000) = ln 1000 + ln sf(10) (the far tail, n sf(x))
    ln_s = float(re.search(r"ln S_1000\(10\) = (\S+)", out).group(1))
    assert ln_s == pytest.approx(6.907755278982137 - 53.23128515051247, abs=1e-9)
    d, err, truth = map(float, re.search(
        r"D = (\S+) \+- (\S+) rad\^2/s \(truth (\S+)\)", out).groups())
    assert abs(d - truth) < 4 * err
    assert "best: " in out and "verdict" in out


@pytest.mark.slow
def test_worked_C_example_matches_the_instruments_truth():
    # scan -> granex chi -> tau; record -> granex analyze -> level -> C; analyze --C C at
    # another state -> tau_x: C against the instrument's predicted C, tau_x against its tau
    done = subprocess.run([sys.executable, str(EXAMPLES / "worked_C.py")], capture_output=True,
                          text=True, timeout=900, check=False)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    c, c_err, c_true = map(float, re.search(
        r"C = (\S+) \+- (\S+) mrad\^-2 s \(truth (\S+);", out).groups())
    assert abs(c - c_true) < 3 * c_err
    tau, tau_err, tau_true = map(float, re.search(
        r"tau_x = (\S+) \+- (\S+) s \(truth (\S+);", out).groups())
    assert abs(tau - tau_true) < 3 * tau_err
    # no cross-check failed on the way (C given: no paper_C either)
    assert "granex: warning" not in out
