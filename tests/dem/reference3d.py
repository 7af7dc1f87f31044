"""The reference summary of the small 3-D bed (tests/dem/data/reference3d.json): the scatter
between independently prepared beds that cross-machine and MPI comparisons are judged by.

``python -m tests.dem.reference3d`` settles :data:`BED` for seeds 1..:data:`N_SEEDS` serially
and writes, over the beds that came to rest (the others' seeds are listed), per observable
(packing fraction, coordination, ln contact deflection, ln k_bed), the mean, the standard
deviation over the beds, the range, the machine's LAMMPS version and the date. Another
machine, compiler or rank count settles another realisation of a seed's bed (round-off
amplified by the pouring), so a bed is compared with this distribution, never bit for bit.
"""

from __future__ import annotations

import json
import math
import platform
import time
import warnings
from pathlib import Path

import numpy as np

from granex import dem
from granex.errors import DEMWarning

#: The sweep tests' small 3-D bed (tests/dem/test_workflow.py SMALL3D): 250 spheres, 7 d box,
#: contacts of 200 N/m (~100x softer than glass's Hertz secant stiffness).
BED = {"n_grains": 250, "dimensions": 3, "width": 7.0, "min_depth": 2.0,
       "normal_stiffness": 200.0}
N_SEEDS = 16
PATH = Path(__file__).parent / "data" / "reference3d.json"


def observables(bed: dem.Bed) -> dict[str, float]:
    """What the reference holds, for one settled bed."""
    return {"packing_fraction": bed.packing_fraction, "coordination": bed.coordination,
            "ln_contact_deflection": math.log(bed.contact_deflection),
            "ln_torsional_stiffness": math.log(bed.torsional_stiffness)}


def main() -> None:
    rows, unsettled = [], []
    for seed in range(1, N_SEEDS + 1):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DEMWarning)     # recorded below instead
            bed = dem.Bed(**BED, seed=seed)
            if bed.state.settled:
                rows.append(observables(bed))
            else:
                unsettled.append(seed)
    out = {"bed": BED, "seeds": [1, N_SEEDS], "unsettled_seeds": unsettled,
           "lammps_version": dem.lammps_version(), "machine": platform.machine(),
           "date": time.strftime("%Y-%m-%d"), "observables": {}}
    for key in rows[0]:
        v = np.array([r[key] for r in rows])
        out["observables"][key] = {"mean": float(v.mean()), "sd": float(v.std(ddof=1)),
                                   "min": float(v.min()), "max": float(v.max()),
                                   "values": [float(x) for x in v]}
    PATH.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: {"mean": o["mean"], "sd": o["sd"]}
                      for k, o in out["observables"].items()}, indent=1))


if __name__ == "__main__":
    main()
