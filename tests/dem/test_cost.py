"""dem.cost.run_cost against what a LAMMPS run counts: atoms, steps per cycle, steps, settling."""

from __future__ import annotations

import pytest

from granex import dem
from granex.dem.cost import MEASURED_RATE, run_cost

from .conftest import needs_lammps


def test_the_cost_grows_with_grains_and_cycles_and_uses_the_measured_rate():
    small, deep = dem.Bed(n_grains=150, width=12.0), dem.Bed(n_grains=3000, width=12.0)
    c = run_cost(small, 800.0, 100)
    assert c.atom_steps == c.atoms * (c.settle_steps + c.shake_steps)
    assert c.cpu_seconds == pytest.approx(c.atom_steps / MEASURED_RATE[2])
    assert run_cost(small, 800.0, 1000).atom_steps > c.atom_steps
    deeper = run_cost(deep, 800.0, 100)  # more atoms, and stiffer contacts: shorter steps
    assert deeper.atoms > c.atoms and deeper.steps_per_cycle > c.steps_per_cycle


@needs_lammps
def test_the_estimate_counts_what_the_run_does(bed):
    kw = dict(samples_per_cycle=8, n_precondition=1, n_ramp=1, n_relax=1)
    run = dem.shake_run(bed, 1e-7, 700.0, 3, seed=2, **kw)
    cost = run_cost(bed, 700.0, 3, **kw)
    attrs = run.theta.attrs
    assert cost.atoms == attrs["n_atoms"]
    assert cost.steps_per_cycle == attrs["steps_per_cycle"]
    assert cost.shake_steps == attrs["n_steps"]
    assert bed.state.settle_time / bed.timestep <= cost.settle_steps  # settling's bound
