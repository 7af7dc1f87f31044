"""Synthetic torsion-oscillator experiments: theta(t) with known ground truth.

What is modelled, the ground truth, the methods, randomness and chunks, tapping and compaction:
docs/notes/simulator.md (the documentation site's "How the simulator works").
"""

from __future__ import annotations

from granex.simulate.engine import METHODS
from granex.simulate.parking import parking_lot, parking_ramp
from granex.simulate.protocols import annealing_schedule, protocol, tapping
from granex.simulate.series import iter_vibration, vibration, vibration_dataset
from granex.simulate.shaking import shaking_engine

__all__ = [
    "METHODS",
    "annealing_schedule",
    "iter_vibration",
    "parking_lot",
    "parking_ramp",
    "protocol",
    "shaking_engine",
    "tapping",
    "vibration",
    "vibration_dataset",
]
