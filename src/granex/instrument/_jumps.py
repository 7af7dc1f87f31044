"""The medium's configurational jumps as a point process: their times and sizes.

How :func:`granex.instrument.simulate` feeds them through the oscillator: the module docstring
of :mod:`granex.instrument.langevin`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from granex.instrument.statespace import Oscillator

__all__ = ["draw_jumps"]


def draw_jumps(osc: Oscillator, t_start: float, t_end: float,
               rng_t: np.random.Generator, rng_j: np.random.Generator
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Jump times in (t_start, t_end) [s] and sizes [rad]."""
    times: list[NDArray] = []
    t = t_start
    block = 4096
    attempt = osc.jump_attempt
    if attempt > 0:
        p = attempt / osc.jump_time
        rate = math.inf if p >= 1 else -math.log1p(-p)
    while t < t_end:
        if attempt > 0:
            if math.isinf(rate):
                k = np.ones(block)
            else:
                k = np.ceil(rng_t.standard_exponential(block) / rate)
                k = np.maximum(k, 1.0)
            # jumps happen at the ends of attempts: on the grid t_start + j * attempt
            steps = np.cumsum(k) * attempt
        else:
            steps = np.cumsum(rng_t.standard_exponential(block)) * osc.jump_time
        tt = t + steps
        times.append(tt)
        t = float(tt[-1])
    if not times:
        return np.zeros(0), np.zeros(0)
    tt = np.concatenate(times)
    tt = tt[tt < t_end]
    return tt, osc.jump * rng_j.standard_normal(tt.size)
