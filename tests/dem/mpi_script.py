"""One small bed settled, shaken and rung down by granex.dem, for tests/dem/test_mpi.py.

Run as ``mpiexec -n K python mpi_script.py OUT [DIMENSIONS]`` (or plainly, K = 1; DIMENSIONS
2, the default, or 3: :data:`SHAKE3D` on ``reference3d``'s bed): every rank writes what it got
to ``OUT/rank<r>.npz``, so the test can check that the ranks agree and compare K = 2 with a
serial run of the same inputs (:data:`BED`, :data:`SHAKE`, :data:`RINGDOWN`).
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

try:                                # imported by the tests
    from . import reference3d
except ImportError:                 # run as a script by mpiexec: its folder is on sys.path
    import reference3d  # type: ignore[no-redef]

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


#: The 3-D bed: the reference summary's (tests/dem/reference3d.py), seed 2; 4 cycles at
#: a_s = 30 contact deflections, Gamma = 0.3, the spring at Delta = 1 (k_bed measured).
SHAKE3D = {"amplitude_over_deflection": 30.0, "gamma": 0.3, "n_cycles": 4,
           "samples_per_cycle": 8, "seed": 1, "n_relax": 0, "n_precondition": 1, "n_ramp": 1}


def run3d(bed: dem.Bed) -> dict[str, np.ndarray]:
    """The 3-D bed's observables (:func:`tests.dem.reference3d.observables`) and a shake."""
    sh = dict(SHAKE3D)
    a_s = sh.pop("amplitude_over_deflection") * bed.contact_deflection
    f_s = math.sqrt(sh.pop("gamma") * bed.g / a_s) / (2.0 * math.pi)
    shaken = dem.shake_run(bed, a_s=a_s, f_s=f_s, **sh)
    th = shaken.theta
    obs = reference3d.observables(bed)
    return {"observables": np.array(list(obs.values())), "names": np.array(list(obs)),
            "theta": th.values, "floor_force": shaken.floor_force.values,
            "mpi_ranks": np.array(th.attrs["mpi_ranks"]),
            "mpi_grid": np.array(th.attrs["mpi_grid"])}


def main(out: str, dimensions: int = 2) -> None:
    warnings.simplefilter("error", DEMWarning)  # e.g. a re-settled bed that differs
    if dimensions == 3:
        got = run3d(dem.Bed(**reference3d.BED, seed=2))
    else:
        got = run(dem.Bed(**BED))
    np.savez(Path(out) / f"rank{ranks.world_rank()}.npz", **got)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 2)
