"""One small bed settled, shaken and rung down by granex.dem, for tests/dem/test_mpi.py.

Run as ``mpiexec -n K python mpi_script.py OUT`` (or plainly, K = 1): every rank writes what it
got to ``OUT/rank<r>.npz``, so the test can check that the ranks agree and compare K = 2 with
a serial run of the same inputs (:data:`BED`, :data:`SHAKE`, :data:`RINGDOWN`).
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np

from granex import dem
from granex.dem import ranks
from granex.errors import DEMWarning

#: 16 d wide and about 12 d high: two ranks split the box in x through the ring's centre.
BED = {"n_grains": 150, "width": 16.0, "seed": 3, "steps_per_contact": 10}
#: a_s = 200 nm at Gamma = 0.5 (790 Hz), 4 measured cycles.
SHAKE = {"a_s": 2e-7, "gamma": 0.5, "n_cycles": 4, "samples_per_cycle": 16, "seed": 1,
         "n_relax": 1, "n_precondition": 1, "n_ramp": 1}
#: the ring alone at 50 Hz, damping ratio 0.05, spun at 1e-2 rad/s for 2.5 periods.
RINGDOWN = {"frequency": 50.0, "damping_ratio": 0.05, "omega0": 1e-2, "duration": 0.05,
            "sample_rate": 20000.0}


def run(bed: dem.Bed) -> dict[str, np.ndarray]:
    """Everything the test compares, from one bed (settled on first use)."""
    s = bed.state
    sh = dict(SHAKE)
    a_s, gamma = sh.pop("a_s"), sh.pop("gamma")
    f_s = math.sqrt(gamma * bed.g / a_s) / (2.0 * math.pi)
    shaken = dem.shake_run(bed, a_s=a_s, f_s=f_s, **sh)
    rd = dict(RINGDOWN)
    probe = dem.torsion_probe(bed, rd.pop("frequency"), rd.pop("damping_ratio"))
    ring = dem.ringdown(bed, probe, **rd)
    th = shaken.theta
    return {
        "xy": s.xy, "radius": s.radius, "mass": s.mass, "kind": s.kind,
        "settled": np.array(s.settled),
        "diagnostics": np.array([bed.packing_fraction, bed.coordination,
                                 bed.contact_deflection, bed.max_overlap, bed.probe_inertia]),
        "theta": th.values, "floor_force": shaken.floor_force.values,
        "weight": np.array(float(np.sum(s.mass[s.kind == 1])) * bed.g),
        "mpi_ranks": np.array(th.attrs["mpi_ranks"]), "mpi_grid": np.array(th.attrs["mpi_grid"]),
        "ringdown": ring.values,
    }


def main(out: str) -> None:
    warnings.simplefilter("error", DEMWarning)  # e.g. a re-settled bed that differs
    got = run(dem.Bed(**BED))
    np.savez(Path(out) / f"rank{ranks.world_rank()}.npz", **got)


if __name__ == "__main__":
    main(sys.argv[1])
