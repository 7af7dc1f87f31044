"""Grain-level experiments on LAMMPS: a bed of frictional disks, a probe on a torsion spring,
sinusoidal shaking (optional extra ``dem``: ``pip install 'granex[dem]'``).

Importing this package needs no LAMMPS; building a bed or shaking it does
(:class:`~granex.dem.lammps_env.DEMUnavailableError` names the extra when it is missing).
Modules: ``lammps_env`` (finding LAMMPS), ``bed`` (the settled bed), ``contacts`` (contact
geometry, pure NumPy), ``probe`` (the torsion probe), ``shake`` (drive and measurement),
``records`` (per-cycle records), ``compare`` (the model's hypotheses on DEM data), ``ranks``
(running under ``mpiexec -n K``: the rank, per-atom data gathered by atom id).
"""

from granex.dem.bed import Bed, BedState
from granex.dem.lammps_env import DEMUnavailableError, lammps_version
from granex.dem.probe import TorsionProbe, ringdown, torsion_probe
from granex.dem.records import cycle_records
from granex.dem.shake import EnergyBudget, ShakeRun, shake, shake_run

__all__ = ["Bed", "BedState", "DEMUnavailableError", "EnergyBudget", "ShakeRun",
           "TorsionProbe", "cycle_records", "lammps_version", "ringdown", "shake",
           "shake_run", "torsion_probe"]
