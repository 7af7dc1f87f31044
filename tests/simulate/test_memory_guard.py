"""Issue 29 item 11: one memory guard in the core. ``simulate.vibration`` refuses a series
whose theta and time axis (16 bytes per sample) would take more than 80 % of the available
memory, before drawing anything, for every caller: the API, the sweep's ``simulate`` kind
(a failed point naming the guard, not a killed worker) and ``granex simulate``."""

from __future__ import annotations

import numpy as np
import pytest

import granex._validation as validation
from granex import model, simulate
from granex.sweep.points import get_point_kind

MATERIAL = model.default_material()


@pytest.fixture
def one_megabyte(monkeypatch):
    """A machine with 1 MB available (so that the test does not depend on this one)."""
    monkeypatch.setattr(validation, "available_memory", lambda: 10**6)


def test_vibration_refuses_a_series_over_80_percent_of_the_memory(one_megabyte):
    # 1000 s at 113 Hz: 113,000 samples, 1.81 MB for theta and time > 0.8 MB
    with pytest.raises(ValueError, match=r"is 113000 samples \(16 bytes each .*needs about "
                                         r"0.00181 GB of memory, more than the 0.0008 GB it "
                                         r"may take \(80% of the 0.001 GB available\)"):
        simulate.vibration(MATERIAL, 0.64e-6, 113.0, 1000.0, seed=1)
    # 20 s: 2260 samples, 36 kB: drawn as usual
    theta = simulate.vibration(MATERIAL, 0.64e-6, 113.0, 20.0, seed=1)
    assert theta.size == 2260 and np.isfinite(theta.values).all()


def test_the_sweep_kind_meets_the_same_guard(one_megabyte):
    point = get_point_kind("simulate")
    params = {"a_s": 0.64e-6, "f_s": 113.0, "duration": 1000.0}
    with pytest.raises(ValueError, match="80% of the 0.001 GB available"):
        point.function(params, np.random.SeedSequence(1))


def test_the_guard_counts_what_vibration_allocates():
    # the 16 bytes per sample are theta's and its time axis' float64s
    theta = simulate.vibration(MATERIAL, 0.64e-6, 113.0, 20.0, seed=1)
    per_sample = (theta.values.nbytes + theta[theta.dims[0]].values.nbytes) / theta.size
    assert per_sample == 16
