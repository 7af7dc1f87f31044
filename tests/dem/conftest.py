"""A shared CI-sized bed, settled once per session (each shake after its first re-settles it
from its seed). Tests that need LAMMPS are marked `dem` (``@needs_lammps``) and skip cleanly
without the 'dem' extra."""

from __future__ import annotations

import importlib.util

import pytest

from granex import dem

HAVE_LAMMPS = importlib.util.find_spec("lammps") is not None
_skip_without_lammps = pytest.mark.skipif(
    not HAVE_LAMMPS, reason="granex.dem needs the 'dem' extra (PyPI lammps[mpi])")


def needs_lammps(test):
    """A test that runs LAMMPS: in the `dem` tier (``pytest -m dem``), skipped without it."""
    return pytest.mark.dem(_skip_without_lammps(test))


@pytest.fixture(scope="session")
def bed() -> dem.Bed:
    if not HAVE_LAMMPS:
        pytest.skip("granex.dem needs the 'dem' extra (PyPI lammps[mpi])")
    b = dem.Bed(n_grains=120, width=10.0, seed=3)
    assert b.state.settled
    return b


@pytest.fixture(scope="session")
def bed3d() -> dem.Bed:
    """A CI-sized 3-D bed: 400 spheres of 1 mm glass in an 8 d x 8 d box, the cylinder of
    radius 1 d immersed ~4.5 d, contacts 100x softer than glass's Hertz secant stiffness
    (every dimensionless number of the module docstring kept but delta/d, still ~1e-4; the
    settling, set by gravity, takes 10x fewer steps)."""
    if not HAVE_LAMMPS:
        pytest.skip("granex.dem needs the 'dem' extra (PyPI lammps[mpi])")
    hertz = dem.Bed(n_grains=400, seed=3, dimensions=3).normal_stiffness
    b = dem.Bed(n_grains=400, seed=3, dimensions=3, normal_stiffness=hertz / 100.0)
    assert b.state.settled
    return b
