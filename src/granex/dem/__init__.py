"""Grain-level experiments on LAMMPS: a bed of frictional disks (2-D) or spheres (3-D,
``Bed(..., dimensions=3)``), a probe on a torsion spring, sinusoidal shaking (optional extra
``dem``: ``pip install 'granex[dem]'``).

Importing this package needs no LAMMPS; building a bed or shaking it does
(:class:`~granex.dem.lammps_env.DEMUnavailableError` names the extra when it is missing).
Modules: ``lammps_env`` (finding LAMMPS), ``bed`` (the settled bed), ``bed3d`` (its 3-D
geometry), ``contacts`` (contact geometry, pure NumPy), ``probe`` (the torsion probe),
``torsion`` (the bed's torsional stiffness, the probe's static response), ``susceptibility``
(chi(f) by a small torque and the instrument's lock-in, at rest or shaken), ``calibration``
(C = 1 / (|theta(f)|^2 tau_x) from the shaken bed's loss peak and noise), ``shake`` (drive
and measurement), ``records`` (per-cycle records), ``compare`` (the model's hypotheses on
DEM data), ``ranks`` (running under ``mpiexec -n K``: the rank, per-atom data gathered by atom id).
"""

from granex.dem.bed import Bed, BedState
from granex.dem.bed3d import Bed3D
from granex.dem.calibration import GrainCalibration, calibrate, grain_calibration
from granex.dem.lammps_env import DEMUnavailableError, lammps_version
from granex.dem.probe import TorsionProbe, probe_with_stiffness, ringdown, torsion_probe
from granex.dem.records import cycle_records
from granex.dem.shake import EnergyBudget, ShakeRun, shake, shake_run
from granex.dem.susceptibility import SusceptibilityRun, susceptibility
from granex.dem.torsion import (
                                StaticResponse,
                                TorsionalStiffness,
                                static_response,
                                torsional_stiffness,
)

__all__ = ["Bed", "Bed3D", "BedState", "DEMUnavailableError", "EnergyBudget", "GrainCalibration",
           "ShakeRun", "StaticResponse", "SusceptibilityRun", "TorsionProbe",
           "TorsionalStiffness", "calibrate", "cycle_records", "grain_calibration",
           "lammps_version", "probe_with_stiffness", "ringdown", "shake", "shake_run",
           "static_response", "susceptibility", "torsion_probe", "torsional_stiffness"]
