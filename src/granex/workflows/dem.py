"""What ``granex dem`` and the sweep kind ``"dem"`` run: one grain-level shaking run.

One LAMMPS run per point, each in a fresh process (:func:`dem_point`): LAMMPS instances are
heavy, hold global MPI state, and a settled bed is re-made from its seed rather than restored
(restart files lose the tangential contact history). Parameters are plain numbers in SI.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from granex import dem, io
from granex.dem import records
from granex.dem.ranks import world_rank
from granex.dem.stationarity import stationarity
from granex.workflows._support import advance, progress_bar

__all__ = ["BED_PARAMETERS", "RUN_PARAMETERS", "RECORD_PARAMETERS", "bed_from", "dem_summary",
           "dem_point", "dem_file"]

#: :class:`granex.dem.Bed` arguments (``bed_seed`` is its ``seed``).
BED_PARAMETERS = ("n_grains", "grain_diameter", "bed_seed", "dimensions", "polydispersity",
                  "density", "youngs_modulus", "poisson_ratio", "normal_stiffness", "friction",
                  "restitution", "width", "probe_radius", "probe_height", "probe_bottom",
                  "min_depth")
#: :func:`granex.dem.shake_run` arguments (a_s [m], f_s [Hz]).
RUN_PARAMETERS = ("a_s", "f_s", "n_cycles", "frame", "samples_per_cycle", "probe_frequency",
                  "probe_delta", "probe_damping_ratio", "precondition_gamma",
                  "precondition_amplitude", "n_precondition", "n_ramp", "n_relax", "allow_fluid")
#: :func:`granex.dem.records.cycle_records` arguments, and ``wait_cycles``: cycles after the
#: ramp recorded but left out of the analysis (the waiting time).
RECORD_PARAMETERS = ("threshold", "jump_angle", "wait_cycles")


def bed_from(params: Mapping[str, Any]) -> dem.Bed:
    """The bed of ``params`` (n_grains required; defaults: 1 mm glass, bed_seed 1)."""
    kw = {k: params[k] for k in BED_PARAMETERS if k in params and k != "bed_seed"}
    if "n_grains" not in kw:
        raise ValueError("a DEM run needs n_grains")
    kw["n_grains"] = int(kw["n_grains"])
    if "dimensions" in kw:
        kw["dimensions"] = int(kw["dimensions"])
    width = kw.get("width")
    if isinstance(width, int | float) and not isinstance(width, bool) and \
            width ** (kw.get("dimensions", 2) - 1) > kw["n_grains"]:
        # the floor alone would hold more grains than there are: never one layer deep above
        # the probe (dem.Bed would search for the grains it needs without bound)
        raise ValueError(f"width={width!r} grain diameters is wider than "
                         f"n_grains={kw['n_grains']} grains can cover: give a width of at "
                         "most n_grains (2-D) or sqrt(n_grains) (3-D), or more grains")
    return dem.Bed(seed=int(params.get("bed_seed", 1)), **kw)


def _run(params: Mapping[str, Any], seed: Any, progress: Any = None
         ) -> tuple[Any, dict[str, Any]]:
    for key in ("a_s", "f_s", "n_cycles"):
        if key not in params:
            raise ValueError(f"a DEM run needs {key}")
    bed = bed_from(params)
    kw = {k: params[k] for k in RUN_PARAMETERS if k in params}
    kw["n_cycles"] = int(kw["n_cycles"])
    for k in ("samples_per_cycle", "n_precondition", "n_ramp", "n_relax"):
        if k in kw:
            kw[k] = int(kw[k])
    wait = int(params.get("wait_cycles", 0))
    if wait < 0 or (wait > 0 and wait > kw["n_cycles"] - 4):
        raise ValueError(f"wait_cycles={wait} must leave at least 4 of the n_cycles="
                         f"{kw['n_cycles']} recorded cycles to analyse")
    run = dem.shake_run(bed, seed=seed, progress=progress, **kw)
    rk = {k: params[k] for k in RECORD_PARAMETERS if k in params and k != "wait_cycles"}
    th = run.theta
    rec = records.cycle_records(th.isel(time=slice(wait * int(th.attrs["samples_per_cycle"]),
                                                   None)), **rk)
    stat = stationarity(rec)        # a DEMWarning when the halves' jump rates differ
    change = rec["change"].values
    summary = {
        "gamma": float(th.attrs["gamma"]), "upsilon": float(th.attrs["upsilon"]),
        "amplitude_over_deflection": float(th.attrs["amplitude_over_deflection"]),
        "packing_fraction": float(th.attrs["bed_packing_fraction"]),
        "coordination": float(th.attrs["bed_coordination"]),
        "contact_deflection": float(th.attrs["bed_contact_deflection"]),
        "depth": float(th.attrs["bed_depth"]),
        "sigma": float(rec["spread"].mean()),
        "activity": float(np.sqrt(np.mean((change - change.mean()) ** 2))),
        "drift": float(th.values[-1] - th.values[0]),
        "n_cycles_recorded": int(rec.sizes["cycle"]),
        "n_jumps": int(rec.attrs["n_jumps"]),
        "jump_threshold": float(rec.attrs["jump_threshold"]),
        "jump_rate": float(rec.attrs["n_jumps"] * th.attrs["f_s"] / rec.sizes["cycle"]),
        "wait_cycles": wait, "jumps_first_half": stat.n_first,
        "jumps_second_half": stat.n_second, "jump_dispersion": stat.dispersion,
        "stationarity_z": stat.z, "stationary": int(stat.stationary),
        "dimensions": int(th.attrs.get("bed_dimensions", 2)),
        **({"probe_delta": float(th.attrs["probe_delta"])} if "probe_delta" in th.attrs
           else {}),
        "floor_force_min": float(th.attrs["floor_force_min"]),
        "atom_steps_per_second": float(th.attrs["atom_steps_per_second"]),
        "lammps_version": str(th.attrs["lammps_version"]),
    }
    return run, summary


def dem_summary(params: Mapping[str, Any], seed: Any = None) -> dict[str, Any]:
    """Run one DEM point in this process and summarise it (plain numbers and strings).

    Parameters
    ----------
    params : mapping
        :data:`BED_PARAMETERS`, :data:`RUN_PARAMETERS` (``a_s``, ``f_s``, ``n_cycles``
        required) and :data:`RECORD_PARAMETERS`.
    seed : int or SeedSequence, optional
        The run's seed (:func:`granex.dem.shake`).

    Returns
    -------
    dict
        ``gamma``, ``upsilon``, ``amplitude_over_deflection``, the bed's ``packing_fraction``,
        ``coordination``, ``contact_deflection`` [m], ``depth`` [d]; ``sigma`` [rad] (mean
        intra-cycle spread), ``activity`` [rad] (rms change per cycle), ``drift`` [rad],
        ``n_jumps``, ``jump_threshold`` [rad], ``jump_rate`` [1/s] (all after ``wait_cycles``),
        the halves test (:func:`granex.dem.stationarity.stationarity`: ``jumps_first_half``,
        ``jumps_second_half``, ``jump_dispersion``, ``stationarity_z``, ``stationary``),
        ``dimensions``, ``probe_delta`` (when the spring was set from the measured k_bed),
        ``floor_force_min`` [N],
        ``atom_steps_per_second``, ``lammps_version``.
    """
    return _run(params, seed)[1]


#: The child of :func:`dem_point`: a fresh interpreter that runs one point and pickles back
#: its summary (or its exception) and the warnings it raised.
_CHILD = """\
import pickle, sys, warnings
from granex.workflows.dem import dem_summary
params, seed = pickle.load(sys.stdin.buffer)
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    try:
        out = (True, dem_summary(params, seed))
    except Exception as exc:  # re-raised in the parent
        out = (False, exc)
sys.stdout.buffer.write(pickle.dumps((out, [(w.category, str(w.message)) for w in caught])))
"""


def dem_point(params: Mapping[str, Any], seed: np.random.SeedSequence) -> dict[str, Any]:
    """:func:`dem_summary` in a fresh interpreter (one LAMMPS run per point, its own process).

    A subprocess rather than :mod:`multiprocessing`: Dask's workers are daemonic processes,
    which may not have multiprocessing children. The child's warnings are re-issued here.
    """
    res = subprocess.run([sys.executable, "-c", _CHILD], input=pickle.dumps((dict(params), seed)),
                         capture_output=True, check=False)
    if res.returncode != 0 or not res.stdout:
        tail = res.stderr.decode(errors="replace").strip().splitlines()[-5:]
        raise RuntimeError(f"the DEM point's process failed (exit status {res.returncode}): "
                           + " | ".join(tail))
    (ok, value), caught = pickle.loads(res.stdout)
    for category, message in caught:
        warnings.warn(message, category, stacklevel=2)
    if not ok:
        raise value
    return value


def dem_file(output: str | os.PathLike, params: Mapping[str, Any], seed: int | None = None,
             progress: bool = False) -> str | None:
    """Run one DEM point and write theta(t) (and the floor force) to a netCDF file.

    Under ``mpiexec -n K`` every rank runs its share of the one LAMMPS run; rank 0 writes.
    ``progress``: a bar of the shaking cycles run, on rank 0's stderr when it is a terminal.

    Returns
    -------
    str or None
        One line saying what was written and what was measured; None on ranks other than 0.
    """
    if Path(output).suffix.lower() != ".nc":
        raise ValueError(f"output {str(output)!r} must end in .nc")
    bar = progress_bar(None, progress and world_rank() == 0, "granex dem", "cycle")
    try:
        run, s = _run(params, seed, advance(bar))
    finally:
        bar.close()
    if world_rank() != 0:
        return None
    ds = run.theta.to_dataset()
    ds["floor_force"] = run.floor_force
    ds.attrs = dict(run.theta.attrs)
    io.write_netcdf(output, ds)
    return (f"wrote {output}: {run.theta.sizes['time']} samples, Gamma = {s['gamma']:.3g}, "
            f"A = a_s/delta = {s['amplitude_over_deflection']:.3g}; rms change per cycle "
            f"{s['activity']:.3g} rad, {s['n_jumps']} jumps; bed phi = "
            f"{s['packing_fraction']:.3f}, Z = {s['coordination']:.2f}; "
            f"{s['atom_steps_per_second']:.3g} atom-steps/s on {run.theta.attrs['mpi_ranks']} "
            "MPI rank(s)")
