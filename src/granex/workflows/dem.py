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
from granex.dem import compare, records
from granex.dem.ranks import world_rank
from granex.dem.stationarity import aging_curve, stationarity, waiting_time
from granex.workflows._support import advance, progress_bar

__all__ = ["AGING_WINDOWS", "BED_PARAMETERS", "RUN_PARAMETERS", "RECORD_PARAMETERS", "bed_from",
           "record_summary", "dem_summary", "dem_point", "dem_file"]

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
#: ramp recorded but left out of the analysis (the waiting time), or ``"auto"``: the waiting
#: time chosen from the run's own jump flags by the halves test (:func:`record_summary`).
RECORD_PARAMETERS = ("threshold", "jump_angle", "jump_scale", "wait_cycles")
#: Windows of the aging curve a summary keeps (NaN where a short record has fewer).
AGING_WINDOWS = 8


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
    wait = _wait(params.get("wait_cycles", 0), kw["n_cycles"])
    run = dem.shake_run(bed, seed=seed, progress=progress, **kw)
    rk = {k: params[k] for k in RECORD_PARAMETERS if k in params and k != "wait_cycles"}
    th = run.theta
    summary = {
        "gamma": float(th.attrs["gamma"]), "upsilon": float(th.attrs["upsilon"]),
        "amplitude_over_deflection": float(th.attrs["amplitude_over_deflection"]),
        "packing_fraction": float(th.attrs["bed_packing_fraction"]),
        "coordination": float(th.attrs["bed_coordination"]),
        "contact_deflection": float(th.attrs["bed_contact_deflection"]),
        "depth": float(th.attrs["bed_depth"]),
        **record_summary(th, wait, **rk),
        "dimensions": int(th.attrs.get("bed_dimensions", 2)),
        **({"probe_delta": float(th.attrs["probe_delta"])} if "probe_delta" in th.attrs
           else {}),
        "floor_force_min": float(th.attrs["floor_force_min"]),
        "atom_steps_per_second": float(th.attrs["atom_steps_per_second"]),
        "lammps_version": str(th.attrs["lammps_version"]),
    }
    return run, summary


def _wait(value: Any, n_cycles: int) -> int | str:
    if n_cycles < 4:  # checked before the run: the record's summary needs 3 whole changes
        raise ValueError(f"n_cycles={n_cycles}: a DEM run's summary needs at least 4 recorded "
                         "cycles (3 whole cycles' changes); give n_cycles >= 4")
    if value == "auto":
        return "auto"
    try:
        wait = int(value)
    except (TypeError, ValueError):
        raise ValueError(f"wait_cycles must be a whole number of cycles or 'auto', got "
                         f"{value!r}") from None
    if wait < 0 or (wait > 0 and wait > n_cycles - 4):
        raise ValueError(f"wait_cycles={wait} must leave at least 4 of the n_cycles="
                         f"{n_cycles} recorded cycles to analyse")
    return wait


def record_summary(theta: Any, wait_cycles: int | str = 0, **record_options: Any
                   ) -> dict[str, Any]:
    """The per-cycle analysis of one run's theta(t), as plain numbers and small arrays.

    ``wait_cycles="auto"``: the waiting time is :func:`granex.dem.stationarity.waiting_time`
    of the whole record's jump flags (the cycle where the jump rate changed, while the change
    is significant; half the record when no stationary part is found, and the halves test
    then fails with its warning). The aging curve
    (:func:`granex.dem.stationarity.aging_curve`, from the ramp's end) and
    :func:`granex.dem.compare.jump_step` (P(jump | the cycle's largest fluctuation) against a
    step, after the wait) are kept, so that a sweep's store holds what they need.

    Returns
    -------
    dict
        ``sigma``, ``activity``, ``drift``, ``n_cycles_recorded``, ``n_jumps``,
        ``jump_threshold``, ``jump_rate``, ``wait_cycles`` (the one used), ``wait_auto``,
        the halves test (``jumps_first_half``, ``jumps_second_half``, ``jump_dispersion``,
        ``stationarity_z``, ``stationary``), ``aging_t_end`` [s], ``aging_rate`` and
        ``aging_rate_err`` [per cycle] (:data:`AGING_WINDOWS` each, NaN-padded), and the
        step test: ``step_threshold`` [rad], ``step_p_below``, ``step_p_above``,
        ``step_aic_gain`` (AIC of the smooth rise minus the step's: > 0 favours the step;
        NaN when every or no cycle jumped).
    """
    spc = int(theta.attrs["samples_per_cycle"])
    f_s = float(theta.attrs["f_s"])
    full = records.cycle_records(theta, **record_options)
    auto = wait_cycles == "auto"
    if auto:
        cut = waiting_time(full["jump"])
        wait = full.sizes["cycle"] // 2 if cut is None else cut
    else:
        wait = int(wait_cycles)
    rec = records.cycle_records(theta.isel(time=slice(wait * spc, None)), **record_options)
    stat = stationarity(rec)        # a DEMWarning when the halves' jump rates differ
    change = rec["change"].values
    aging = aging_curve(full["jump"], f_s, n_windows=AGING_WINDOWS)

    def padded(name: str) -> np.ndarray:
        out = np.full(AGING_WINDOWS, np.nan)
        out[: aging.sizes["window"]] = aging[name].values
        return out

    try:
        step = compare.jump_step(rec)
        steps = {"step_threshold": step.threshold, "step_p_below": float(step.p_below),
                 "step_p_above": float(step.p_above),
                 "step_aic_gain": float(step.aic_logistic - step.aic_step)}
    except ValueError:              # every or no cycle jumped, or too few cycles
        steps = dict.fromkeys(("step_threshold", "step_p_below", "step_p_above",
                               "step_aic_gain"), float("nan"))
    return {
        "sigma": float(rec["spread"].mean()),
        "activity": float(np.sqrt(np.mean((change - change.mean()) ** 2))),
        "drift": float(theta.values[-1] - theta.values[0]),
        "n_cycles_recorded": int(rec.sizes["cycle"]),
        "n_jumps": int(rec.attrs["n_jumps"]),
        "jump_threshold": float(rec.attrs["jump_threshold"]),
        "jump_rate": float(rec.attrs["n_jumps"] * f_s / rec.sizes["cycle"]),
        "wait_cycles": int(wait), "wait_auto": int(auto), "jumps_first_half": stat.n_first,
        "jumps_second_half": stat.n_second, "jump_dispersion": stat.dispersion,
        "stationarity_z": stat.z, "stationary": int(stat.stationary),
        "aging_t_end": padded("t_end"), "aging_rate": padded("rate"),
        "aging_rate_err": padded("rate_err"), **steps,
    }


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
        the aging curve and the step test (:func:`record_summary`),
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
