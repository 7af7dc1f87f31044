"""granex.dem under MPI (``mpiexec -n K python script.py``): ranks, gathers, the processor grid.

LAMMPS splits the box into K subdomains, one per rank; a rank's ``extract_atom`` arrays hold
only the atoms it owns (the first ``nlocal``), then ghosts. Everything granex reads per atom
goes through :func:`gather`: the whole system ordered by atom id, on every rank (LAMMPS
``gather_atoms``), so the Python-side diagnostics are the same on every rank and do not depend
on K. Writes go to each rank's own atoms, selected by id (:func:`local_ids`). Global LAMMPS
results (equal-style variables, ``compute reduce``, ``fix vector``) are the same on every rank
already. In a serial run every function here is the plain serial operation.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from granex.dem.lammps_env import world_comm

__all__ = ["world_rank", "world_size", "gather", "local_ids", "processor_grid",
           "sum_over_ranks", "from_root"]


def world_size() -> int:
    """Number of MPI ranks of this run (1 without an MPI launcher or without ``mpi4py``)."""
    comm = world_comm()
    return 1 if comm is None else int(comm.Get_size())


def world_rank() -> int:
    """This process's MPI rank (0 in a serial run): rank 0 writes the output files."""
    comm = world_comm()
    return 0 if comm is None else int(comm.Get_rank())


def gather(lmp: Any, name: str, count: int = 1, integer: bool = False) -> NDArray:
    """A per-atom property of every atom, ordered by atom id, on every rank (collective).

    Parameters
    ----------
    lmp : lammps.lammps
        An instance whose atom ids run from 1 to N (``atom_modify map array``).
    name : str
        LAMMPS per-atom property, e.g. ``"x"``, ``"v"``, ``"omega"``, ``"radius"``,
        ``"rmass"``, ``"type"``.
    count : int
        Values per atom (3 for vectors).
    integer : bool
        Integer property (``"type"``, ``"id"``).

    Returns
    -------
    ndarray, shape (N,) or (N, count)
        float64, or int64 for an integer property; row k is atom id k + 1.
    """
    buf = lmp.gather_atoms(name, 0 if integer else 1, count)
    a = np.ctypeslib.as_array(buf).astype(np.int64 if integer else np.float64)
    return a if count == 1 else a.reshape(-1, count)


def local_ids(lmp: Any) -> NDArray[np.int64]:
    """Ids of the atoms this rank owns, in its storage order, shape (nlocal,)."""
    nlocal = lmp.extract_global("nlocal")
    return np.asarray(lmp.numpy.extract_atom("id")[:nlocal], dtype=np.int64)


def processor_grid(n_ranks: int, width: float, height: float) -> tuple[int, int]:
    """The 2-D grid (px, py) of ``n_ranks`` subdomains with the shortest boundary per rank.

    LAMMPS picks its grid from the box at ``create_box``; a bed is poured from a loose lattice
    about 1.4x taller than the settled bed, so granex picks the grid from the settled height
    instead (ties go to more slabs in x, the periodic direction along which the bed is uniform).

    Parameters
    ----------
    n_ranks : int
        >= 1.
    width, height : float
        The settled bed's extent (any one length unit).
    """
    if n_ranks < 1:
        raise ValueError(f"n_ranks must be >= 1, got {n_ranks!r}")
    best = (math.inf, 0, 0)
    for px in range(n_ranks, 0, -1):
        if n_ranks % px == 0:
            py = n_ranks // px
            best = min(best, (width / px + height / py, -px, py))
    return -best[1], best[2]


def sum_over_ranks(value: float) -> float:
    """The sum of ``value`` over the ranks, on every rank (the value itself in serial)."""
    comm = world_comm()
    if comm is None or comm.Get_size() == 1:
        return float(value)
    return float(comm.allreduce(float(value)))


def from_root(value: Any) -> Any:
    """Rank 0's ``value`` on every rank (e.g. a wall time, so that results agree)."""
    comm = world_comm()
    if comm is None or comm.Get_size() == 1:
        return value
    return comm.bcast(value, root=0)
