"""Finding and starting LAMMPS: the PyPI ``lammps`` wheel with its ``mpi`` extra (``mpich``).

The wheel's ``liblammps.so`` links ``libmpi.so.12``, which the ``mpich`` wheel installs into the
environment's ``lib/`` folder, outside the loader's search path. Loading that library with
``RTLD_GLOBAL`` before ``import lammps`` lets the dynamic loader resolve it by its soname, so a
user never has to set ``LD_LIBRARY_PATH``.

Under an MPI launcher (``mpiexec -n K python script.py``) every instance is created on
``MPI.COMM_WORLD`` (``mpi4py``, part of the extra) and decomposes the box over the K ranks;
:mod:`granex.dem.ranks` gathers what Python reads.
"""

from __future__ import annotations

import ctypes
import importlib
import importlib.metadata
import os
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

__all__ = ["DEMUnavailableError", "import_lammps", "lammps_version", "new_instance",
           "world_comm", "REQUIRED_PACKAGES"]

#: LAMMPS packages the DEM needs: granular pair styles, fix rigid, fix addtorque.
REQUIRED_PACKAGES = ("GRANULAR", "RIGID", "EXTRA-FIX")

_INSTALL_HINT = "install granex's 'dem' extra: pip install 'granex[dem]' (PyPI lammps[mpi])"
_preloaded: list[ctypes.CDLL] = []


class DEMUnavailableError(ImportError):
    """LAMMPS (the optional ``dem`` extra) cannot be imported or lacks a needed package."""


def _mpi_library_candidates() -> list[Path]:
    """Where ``libmpi.so.12`` may be: the files of the ``mpich`` distribution, then prefixes."""
    found: list[Path] = []
    try:
        files = importlib.metadata.files("mpich") or []
    except importlib.metadata.PackageNotFoundError:
        files = []
    for f in files:
        if f.name.startswith("libmpi.so"):
            found.append(Path(f.locate()))
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix, sys.exec_prefix)):
        found.append(Path(prefix) / "lib" / "libmpi.so.12")
    # the exact soname first: liblammps.so asks for libmpi.so.12
    found.sort(key=lambda p: p.name != "libmpi.so.12")
    return found


def _preload_mpi() -> None:
    if _preloaded:
        return
    for path in _mpi_library_candidates():
        if path.is_file():
            try:
                _preloaded.append(ctypes.CDLL(os.fspath(path), mode=ctypes.RTLD_GLOBAL))
            except OSError:
                continue
            return


def import_lammps() -> ModuleType:
    """The ``lammps`` Python module, with the MPI library of the environment loaded first.

    Raises
    ------
    DEMUnavailableError
        When the ``lammps`` wheel is not installed or its shared library cannot be loaded;
        the message names the ``dem`` extra.
    """
    _preload_mpi()
    try:
        return importlib.import_module("lammps")
    except ImportError as exc:
        raise DEMUnavailableError(f"granex.dem needs LAMMPS: {_INSTALL_HINT} ({exc})") from exc


def world_comm() -> Any | None:
    """``mpi4py.MPI.COMM_WORLD`` (MPI initialised on the environment's library), or None
    without ``mpi4py``."""
    _preload_mpi()  # mpi4py must find the library liblammps.so links, already loaded
    try:
        from mpi4py import MPI  # optional: only a run under mpiexec needs it
    except ImportError:
        return None
    return MPI.COMM_WORLD


def new_instance(log: str | os.PathLike[str] | None = None) -> Any:
    """A new LAMMPS instance, silent on screen, checked for :data:`REQUIRED_PACKAGES`.

    Serial in a plain process; under ``mpiexec -n K`` (K > 1) created on ``MPI.COMM_WORLD``,
    one collective call on every rank.

    Parameters
    ----------
    log : path, optional
        LAMMPS log file; default none.

    Raises
    ------
    DEMUnavailableError
        Without LAMMPS or one of its packages, or when LAMMPS runs on several MPI ranks but
        ``mpi4py`` is missing (the ranks could not tell which of them writes output).
    """
    lammps = import_lammps()
    args = ["-screen", "none", "-log", "none" if log is None else os.fspath(log), "-nocite"]
    comm = world_comm()
    parallel = comm is not None and comm.Get_size() > 1
    try:
        # a serial run takes LAMMPS's own path (lammps_open_no_mpi): exactly as without mpi4py
        lmp = lammps.lammps(cmdargs=args, comm=comm if parallel else None)
    except OSError as exc:
        raise DEMUnavailableError(f"the LAMMPS shared library does not load: {exc}; "
                                  f"{_INSTALL_HINT}") from exc
    if lmp.extract_setting("world_size") > 1 and not parallel:
        size = lmp.extract_setting("world_size")
        lmp.close()
        raise DEMUnavailableError(
            f"LAMMPS runs on {size} MPI ranks but mpi4py is not installed: granex.dem under "
            f"mpiexec needs it; {_INSTALL_HINT}")
    missing = [p for p in REQUIRED_PACKAGES if not lmp.has_package(p)]
    if missing:
        lmp.close()
        raise DEMUnavailableError(f"this LAMMPS build lacks the package(s) {', '.join(missing)}; "
                                  f"{_INSTALL_HINT}")
    return lmp


def lammps_version() -> str:
    """The LAMMPS version of the installed wheel, e.g. ``"2025.7.22.4.0 (20250722)"``."""
    lammps = import_lammps()
    try:
        dist = importlib.metadata.version("lammps")
    except importlib.metadata.PackageNotFoundError:
        dist = "unknown"
    return f"{dist} ({getattr(lammps, '__version__', 'unknown')})"
