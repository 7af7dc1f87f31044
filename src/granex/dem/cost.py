"""What a shaking run will cost, before it runs: its atom-steps, and CPU time at measured rates.

Planning only (no LAMMPS): the bed's time step and the run's cycles give the steps, the bed's
grains, floor and probe the atoms. Settling is counted at its bound (it stops once the bed
is at rest, within 1 s of simulated time: :meth:`granex.dem.Bed._settle`), so the estimate
is an upper bound for short runs, where settling dominates.
"""

from __future__ import annotations

from dataclasses import dataclass

from granex.dem.bed import Bed
from granex.dem.shake import _plan_steps

__all__ = ["MEASURED_RATE", "RunCost", "run_cost"]

#: Serial LAMMPS rates [atom-steps per CPU second] measured on this project's shared 2-core
#: machine (docs/dem.md, "Cost"): 2-D, the lower of the 150- and 300-grain beds (1.64e7);
#: 3-D, the lowest of four measurements of the 2,098-atom bed (6.6e6).
MEASURED_RATE = {2: 1.64e7, 3: 6.6e6}


@dataclass(frozen=True)
class RunCost:
    """The size of one :func:`granex.dem.shake_run`.

    ``atoms``: grains, floor and probe; ``steps_per_cycle``; ``settle_steps``: the settlings'
    bound (1 s of simulated time each); ``shake_steps``: the preparation cycles (relaxation,
    preconditioning, ramp) and the measured ones.
    """

    atoms: int
    steps_per_cycle: int
    settle_steps: int
    shake_steps: int
    dimensions: int

    @property
    def atom_steps(self) -> float:
        """Atom-steps of the settlings (at their bound) and the shaking."""
        return float(self.atoms) * (self.settle_steps + self.shake_steps)

    @property
    def cpu_seconds(self) -> float:
        """CPU seconds at :data:`MEASURED_RATE` (the ranks' CPU time, under MPI)."""
        return self.atom_steps / MEASURED_RATE[self.dimensions]


def run_cost(bed: Bed, f_s: float, n_cycles: int, samples_per_cycle: int = 32, *,
             n_precondition: int = 5, n_ramp: int = 5, n_relax: int = 2,
             probe_delta: float | None = None, probe_frequency: float | None = None
             ) -> RunCost:
    """The cost of ``shake_run(bed, a_s, f_s, n_cycles, ...)`` with the same arguments.

    Preconditioning is counted (its one cycle up included) whenever ``n_precondition`` > 0.
    The bed settles twice when the spring is set from its measured torsional stiffness
    (``probe_delta``, the 3-D default), else once.
    """
    steps_cycle, _ = _plan_steps(bed, f_s, samples_per_cycle)
    cycles = n_relax + n_ramp + (1 + n_precondition if n_precondition else 0) + n_cycles
    floor = max(3, int(round(bed.width))) ** (bed.dimensions - 1)
    measured_spring = probe_delta is not None or (probe_frequency is None
                                                  and bed.dimensions == 3)
    settles = 2 if measured_spring else 1
    return RunCost(atoms=bed.n_grains + floor + bed.probe_disks, steps_per_cycle=steps_cycle,
                   settle_steps=settles * int(round(1.0 / bed.timestep)),
                   shake_steps=cycles * steps_cycle, dimensions=bed.dimensions)
