"""The batch-size rule: a power of two, bookkeeping a small share, workers sharing a sweep."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granex.sweep import choose_batch_size
from granex.sweep._run import (
    CHUNK_SECONDS,
    DEFAULT_TARGET_SECONDS,
    MAX_BATCH,
    MIN_BATCHES,
    OVERHEAD_SHARE,
    TASK_SECONDS,
)

COSTS = np.geomspace(1e-7, 1e3, 41)
SIZES = [1, 2, 3, 16, 31, 32, 33, 100, 1000, 4096, 10**5, 10**6, 10**7]


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("n_arrays", [1, 9, 27])
def test_the_rule_over_a_grid_of_sweeps(n, n_arrays):
    bookkeeping = TASK_SECONDS + n_arrays * CHUNK_SECONDS  # per batch, written out here
    for cost in COSTS:
        size = choose_batch_size(n, cost, n_arrays=n_arrays)
        where = f"n={n}, cost={cost:.3g} s, {n_arrays} arrays"
        assert size >= 1 and size & (size - 1) == 0, where          # a power of two
        assert size <= min(MAX_BATCH, n), where
        amortised = bookkeeping / (OVERHEAD_SHARE * cost)
        if amortised <= min(MAX_BATCH, n):
            # bookkeeping at most the share (twice it: rounding down to a power of two)
            assert bookkeeping / (size * cost) <= 2 * OVERHEAD_SHARE, where
        else:  # points too cheap to amortise: as large as allowed
            assert 2 * size > min(MAX_BATCH, n), where
        if amortised <= 1 and n >= MIN_BATCHES:
            # costly points: workers share the sweep, and a batch is about the target long
            assert size <= math.ceil(n / MIN_BATCHES), where
            assert size == 1 or size * cost <= DEFAULT_TARGET_SECONDS, where


@pytest.mark.parametrize(("n", "cost", "n_arrays", "expected"), [
    (16, 0.1, 27, 8),          # a small simulate + analysis sweep (23 results): 2 batches
    (256, 0.1, 27, 8),         # a larger one: 32 batches of 0.8 s
    (64, 100.0, 27, 1),        # DEM runs: one per task
    (10**6, 1e-5, 9, 65536),   # the model on a fine grid: 16 batches
    (400, 1e-5, 5, 256),       # trivially cheap points: not spread thin
])
def test_anchor_cases(n, cost, n_arrays, expected):
    assert choose_batch_size(n, cost, n_arrays=n_arrays) == expected
