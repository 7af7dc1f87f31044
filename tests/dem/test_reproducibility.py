"""Reproducibility of the 3-D bed: bit for bit within one machine (the same seed twice), and
statistically across machines: a bed settled anywhere lies within the scatter between beds
of the stored reference summary (tests/dem/data/reference3d.json, written by
``python -m tests.dem.reference3d`` on the machine its header names), never bit for bit."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from granex import dem

from . import reference3d
from .conftest import needs_lammps

REFERENCE = json.loads(reference3d.PATH.read_text())
#: The bound on one new bed's distance from the reference mean, in reference sds: 4 sds of
#: the difference of a new bed and the mean of n (sqrt(1 + 1/n) sd); four observables at 4 sd
#: are a false alarm about once in 4000 runs if Gaussian.
Z_MAX = 4.0


def test_reference_summary_is_what_its_values_say():
    n = REFERENCE["seeds"][1] - REFERENCE["seeds"][0] + 1 - len(REFERENCE["unsettled_seeds"])
    assert REFERENCE["bed"] == reference3d.BED
    for name, o in REFERENCE["observables"].items():
        v = np.array(o["values"])
        assert v.size == n >= 6, name
        assert o["mean"] == pytest.approx(v.mean()) and o["sd"] == pytest.approx(v.std(ddof=1))
        assert o["sd"] > 0, name     # a zero scatter would make every tolerance zero


@needs_lammps
def test_same_seed_same_bed_and_run_within_one_machine():
    a, b = (dem.Bed(**reference3d.BED, seed=3) for _ in range(2))    # two settlings
    assert reference3d.observables(a) == reference3d.observables(b)
    np.testing.assert_array_equal(a.state.xy, b.state.xy)
    kw = {"a_s": 30 * a.contact_deflection, "f_s": 60.0, "n_cycles": 3,
          "samples_per_cycle": 8, "n_relax": 0, "n_precondition": 1, "n_ramp": 1, "seed": 5}
    np.testing.assert_array_equal(dem.shake(a, **kw).values, dem.shake(b, **kw).values)


@needs_lammps
def test_a_new_bed_is_a_realisation_of_the_reference():
    # a seed outside the reference's: on this machine or any other, one more draw of it
    got = reference3d.observables(dem.Bed(**reference3d.BED, seed=101))
    n = len(REFERENCE["observables"]["packing_fraction"]["values"])
    for name, value in got.items():
        o = REFERENCE["observables"][name]
        z = (value - o["mean"]) / (o["sd"] * math.sqrt(1 + 1 / n))
        assert abs(z) < Z_MAX, f"{name} = {value:.4g}: {z:+.2f} sd from the reference"
