"""granex.dem under MPI: the same bed on 2 ranks (``mpiexec -n 2``, a subprocess) and serially.

What must agree exactly: everything each rank returns (gathered per-atom data, theta, the
floor force are global); the per-atom constants set by atom id (radius, mass, kind) and the
atoms held still while the bed settles (floor, ring) against the serial run. What must agree
to round-off: the ring-down of the ring alone, a linear system (no chaos), with the ring split
over both ranks (the 16 d box is cut in x through the ring's centre) - the rigid body, its
spring, damper and angle across ranks. What agrees only statistically: the settled bed. The
pouring is bit-identical on 1 and 2 ranks until the grains touch (10,000 steps here); then
forces summed in another order differ at round-off, which the pouring amplifies to a grain
diameter within 60,000 steps: two rank counts settle two realisations of the same packing,
and another machine (another libm, compiler or LAMMPS build) settles yet another one from the
same seed, so the bounds below are the measured seed-to-seed scatter, not one machine's bed.
Measured: the serial beds of seeds 1-40 (these inputs, :data:`mpi_script.BED` with only the
seed changed; the PyPI LAMMPS wheel 2025.7.22, one rank) have phi 0.743-0.805 (mean 0.773,
standard deviation 0.0144) and Z 3.08-3.38 (3.251, 0.068): the tolerances on the difference of
two independent beds are 4 standard deviations of that difference (4 sqrt(2) sd: 0.08 and
0.38; 3 quantities at 4 sd, a false alarm about once in 5000 runs if Gaussian); the largest
differences of any two of the 40 beds are 0.062 and 0.29. The contact deflection delta is
heavy-tailed: 2.08-3.41 nm for 39 beds and 6.05 nm for one (seed 3 itself, on that machine:
an arch of four contacts at 27 nm in the probe's band, 2.2 times the median bed), so 5 % of
the 780 pairs of beds differ by a ratio above 1.7 and the largest ratio is 2.90: the bound is
a ratio of 3.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from granex import dem
from granex.dem import ranks

from . import (
    mpi_script,  # the script the MPI ranks run, imported for the serial run
    reference3d,
)
from .conftest import HAVE_LAMMPS

SCRIPT = Path(mpi_script.__file__)

_bin = os.path.dirname(sys.executable)
MPIEXEC = shutil.which("mpiexec", path=os.pathsep.join([_bin, os.environ.get("PATH", "")]))
HAVE_MPI4PY = importlib.util.find_spec("mpi4py") is not None

_skip_without_mpi = pytest.mark.skipif(
    not (HAVE_LAMMPS and HAVE_MPI4PY and MPIEXEC),
    reason="an MPI run needs LAMMPS, mpi4py and mpiexec (the 'dem' extra)")


def needs_mpi(test):
    """A test that runs LAMMPS under mpiexec: in the `dem` tier, skipped without MPI."""
    return pytest.mark.dem(_skip_without_mpi(test))


def _env() -> dict[str, str]:
    env = dict(os.environ)
    src = str(Path(dem.__file__).parents[2])  # this checkout's granex, not an installed one
    env["PYTHONPATH"] = os.pathsep.join([src, env.get("PYTHONPATH", "")])
    return env


@pytest.fixture(scope="module")
def serial() -> dict[str, np.ndarray]:
    return mpi_script.run(dem.Bed(**mpi_script.BED))


@pytest.fixture(scope="module")
def parallel(tmp_path_factory) -> list[dict[str, np.ndarray]]:
    out = tmp_path_factory.mktemp("mpi")
    proc = subprocess.run([MPIEXEC, "-n", "2", sys.executable, str(SCRIPT), str(out)],
                          env=_env(), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return [dict(np.load(out / f"rank{r}.npz")) for r in range(2)]


@pytest.mark.slow
@needs_mpi
def test_every_rank_returns_the_same(parallel):
    a, b = parallel
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert int(a["mpi_ranks"]) == 2 and str(a["mpi_grid"]) == "2x1x1"


@pytest.mark.slow
@needs_mpi
def test_atoms_set_by_id_match_the_serial_run(parallel, serial):
    p = parallel[0]
    for key in ("radius", "mass", "kind"):
        np.testing.assert_array_equal(p[key], serial[key], err_msg=key)
    held = serial["kind"] != 1                      # floor and ring: never integrated
    np.testing.assert_array_equal(p["xy"][held], serial["xy"][held])
    np.testing.assert_array_equal(p["diagnostics"][4], serial["diagnostics"][4])  # inertia


def test_processor_grid():
    # 2 ranks, 16 d wide and about 12 d high (the test's bed): two slabs in x, cut through the
    # ring's centre at 8 d; taller than wide: two layers; 6 ranks on 30 x 20: 3 x 2
    assert ranks.processor_grid(2, 16.0, 12.0) == (2, 1)
    assert ranks.processor_grid(2, 10.0, 16.0) == (1, 2)
    assert ranks.processor_grid(6, 30.0, 20.0) == (3, 2)
    assert ranks.processor_grid(1, 30.0, 20.0) == (1, 1)
    assert ranks.processor_grid(7, 1.0, 100.0) == (1, 7)
    with pytest.raises(ValueError, match="n_ranks must be >= 1"):
        ranks.processor_grid(0, 1.0, 1.0)


@pytest.mark.slow
@needs_mpi
def test_ringdown_across_ranks_matches_serial_to_round_off(parallel, serial):
    rd = mpi_script.RINGDOWN
    wn = 2 * math.pi * rd["frequency"]
    amplitude = rd["omega0"] / (wn * math.sqrt(1 - rd["damping_ratio"] ** 2))
    # measured: 7e-14 rad, 2.4e-9 of the amplitude
    np.testing.assert_allclose(parallel[0]["ringdown"], serial["ringdown"], rtol=0,
                               atol=1e-7 * amplitude)


@pytest.mark.slow
@needs_mpi
def test_settled_bed_on_two_ranks_is_a_realisation_of_the_serial_one(parallel, serial):
    for got in (parallel[0], serial):
        phi, z, delta, overlap, _ = got["diagnostics"]
        assert bool(got["settled"])
        # 2-D frictional disks (test_bed); phi's lower bound the 40 beds' mean - 4 sd
        assert 0.72 < phi < 0.86 and 3.0 < z < 4.0
        assert overlap < 1e-3 * 1e-3
    (phi1, z1, d1, _, _), (phi2, z2, d2, _, _) = serial["diagnostics"], parallel[0]["diagnostics"]
    assert abs(phi2 - phi1) < 0.08      # the bounds: the module's docstring (measured scatter)
    assert abs(z2 - z1) < 0.38
    assert 1 / 3 < d2 / d1 < 3


@pytest.mark.slow
@needs_mpi
def test_shaking_on_two_ranks(parallel):
    p = parallel[0]
    n = mpi_script.SHAKE["n_cycles"] * mpi_script.SHAKE["samples_per_cycle"]
    assert p["theta"].shape == (n,) and np.all(np.isfinite(p["theta"]))
    # contacts only push and the bed presses on the floor on average; in the lab frame the
    # held ring carries a bed-dependent share of the weight (0.41-1.63 of it on the floor over
    # 15 beds, test_shake's docstring), so no bound on the share
    assert p["floor_force"].min() >= 0 and p["floor_force"].mean() > 0


@needs_mpi
def test_mpiexec_without_mpi4py_names_it(tmp_path):
    # each rank writes its own file (their stdout lines may interleave through mpiexec)
    code = ("import os, sys; sys.modules['mpi4py'] = None\n"        # mpi4py not importable
            "from granex.dem import lammps_env\n"
            "try:\n    lammps_env.new_instance()\n    text = 'no error'\n"
            "except lammps_env.DEMUnavailableError as e:\n    text = f'refused: {e}'\n"
            f"open(os.path.join({str(tmp_path)!r}, f'rank-{{os.getpid()}}.txt'), 'w')"
            ".write(text)\n")
    proc = subprocess.run([MPIEXEC, "-n", "2", sys.executable, "-c", code], env=_env(),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    texts = [p.read_text() for p in sorted(tmp_path.glob("rank-*.txt"))]
    assert len(texts) == 2
    assert all(re.search(r"refused: LAMMPS runs on 2 MPI ranks but mpi4py is not installed",
                         text) for text in texts), texts


@pytest.fixture(scope="module")
def parallel3d(tmp_path_factory) -> list[dict[str, np.ndarray]]:
    out = tmp_path_factory.mktemp("mpi3d")
    proc = subprocess.run([MPIEXEC, "-n", "2", sys.executable, str(SCRIPT), str(out), "3"],
                          env=_env(), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return [dict(np.load(out / f"rank{r}.npz")) for r in range(2)]


@pytest.mark.slow
@needs_mpi
def test_3d_bed_on_two_ranks_is_statistically_the_serial_one(parallel3d):
    """The 3-D bed on 2 ranks: the ranks agree exactly; its observables (phi, Z, ln delta,
    ln k_bed) differ from the serial bed of the same seed by less than 4 sqrt(2) sds of the
    reference summary's scatter between beds (tests/dem/test_reproducibility.py)."""
    a, b = parallel3d
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert int(a["mpi_ranks"]) == 2 and str(a["mpi_grid"]).count("x") == 2
    serial = mpi_script.run3d(dem.Bed(**reference3d.BED, seed=2))
    assert list(serial["names"]) == list(a["names"])
    ref = json.loads(reference3d.PATH.read_text())["observables"]
    for name, par, ser in zip(a["names"], a["observables"], serial["observables"],
                              strict=True):
        assert abs(par - ser) < 4 * math.sqrt(2) * ref[str(name)]["sd"], name
    n = mpi_script.SHAKE3D["n_cycles"] * mpi_script.SHAKE3D["samples_per_cycle"]
    assert a["theta"].shape == (n,) and np.all(np.isfinite(a["theta"]))
    assert a["floor_force"].min() >= 0 and a["floor_force"].mean() > 0
