"""The batch-size rule: a power of two, bookkeeping a small share, workers sharing a sweep."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granex.sweep import choose_batch_size
from granex.sweep._run import (
    BATCH_OVERHEAD_SECONDS,
    DEFAULT_TARGET_SECONDS,
    MAX_BATCH,
    MIN_BATCHES,
    OVERHEAD_SHARE,
)

COSTS = np.geomspace(1e-7, 1e3, 41)
SIZES = [1, 2, 3, 16, 31, 32, 33, 100, 1000, 4096, 10**5, 10**6, 10**7]


@pytest.mark.parametrize("n", SIZES)
def test_the_rule_over_a_grid_of_sweeps(n):
    for cost in COSTS:
        size = choose_batch_size(n, cost)
        where = f"n={n}, cost={cost:.3g} s"
        assert size >= 1 and size & (size - 1) == 0, where          # a power of two
        assert size <= min(MAX_BATCH, n), where
        amortised = BATCH_OVERHEAD_SECONDS / (OVERHEAD_SHARE * cost)
        if amortised <= min(MAX_BATCH, n):
            # bookkeeping at most the share (twice it: rounding down to a power of two)
            assert BATCH_OVERHEAD_SECONDS / (size * cost) <= 2 * OVERHEAD_SHARE, where
        else:  # points too cheap to amortise: as large as allowed
            assert 2 * size > min(MAX_BATCH, n), where
        if amortised <= 1 and n >= MIN_BATCHES:
            # costly points: workers share the sweep, and a batch is about the target long
            assert size <= math.ceil(n / MIN_BATCHES), where
            assert size == 1 or size * cost <= DEFAULT_TARGET_SECONDS, where


@pytest.mark.parametrize(("n", "cost", "expected"), [
    (16, 0.1, 2),            # a small simulate + analysis sweep: 8 batches of 2
    (256, 0.1, 8),           # a larger one: 32 batches, 0.8 s each
    (64, 100.0, 1),          # DEM runs: one per task
    (10**6, 1e-5, 16384),    # the model on a fine grid: 62 batches
    (400, 1e-5, 256),        # trivially cheap points: not spread thin
])
def test_anchor_cases(n, cost, expected):
    assert choose_batch_size(n, cost) == expected
