"""The bed's susceptibility chi(f) seen by the probe: a small sinusoidal torque, the lock-in.

At each frequency f_p a fresh settled bed (one LAMMPS run) holds the probe on its torsion
spring (K = k_bed / Delta, Delta = 1 by default: the experiment's regime) and damper; a torque
``M0 cos(omega_p t)`` acts on it (``fix addtorque`` with an equal-style torque), and after
``n_settle`` periods theta is recorded over ``n_periods`` and demodulated by
:func:`granex.instrument.lock_in` (the same estimator as the instrument's, with its error from
the residual's spectrum). ``chi = Theta / M0`` with ``theta = Re(Theta e^{i omega_p t})``:
for the probe alone on a Kelvin-Voigt spring and dashpot, ``chi = 1 / (K - I omega^2 + i
omega c)``; with grains, ``chi = 1 / (K + k_g(omega) - I omega^2 + i omega c)``, the bed's
complex stiffness k_g added to the spring's.

``grains=False`` deletes the grains: the probe alone, the stand-in whose closed form checks
the whole chain (LAMMPS rigid body, the torque, the sampling, the lock-in's phase).

**Under shaking** (``a_s > 0``, ``f_s``): one :func:`granex.dem.shake_run` (the same
preparation, ramp and drive as any run) with every probe frequency in one torque, ``M0
sum_k cos(omega_k t)`` from the start of the measured cycles: the record is a whole number of
shaking cycles ``T`` holding ``n_periods`` periods of the lowest frequency, and each frequency
is moved to the nearest multiple of ``1 / T`` (the ``frequency`` coordinate holds the ones
used), so the lines, the shaking's own line and its harmonics are orthogonal over the record
and each is demodulated alone, the other lines subtracted (so that none lies in the side bins
of another's noise estimate; the others' leakage would be ~1/(2 pi n) of their amplitude
otherwise). The first ``n_settle`` periods of the lowest frequency are run and
dropped. ``full_output=True`` also returns the record with the fitted lines subtracted: the
bed's own theta(t) noise under the same shaking (:func:`granex.dem.calibration.calibrate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from granex import __version__, units
from granex._validation import as_float_array, check_int, check_scalar
from granex.dem.bed import Bed
from granex.dem.lammps_env import new_instance
from granex.dem.probe import probe_commands, probe_with_stiffness
from granex.dem.shake import kick_grains, shake_run
from granex.instrument import lock_in

__all__ = ["SusceptibilityRun", "susceptibility"]


@dataclass(frozen=True)
class SusceptibilityRun:
    """chi and, under shaking, the bed's own noise (``susceptibility(..., full_output=True)``).

    Attributes
    ----------
    chi : xarray.DataArray
        As :func:`susceptibility` returns it.
    noise : xarray.DataArray or None
        theta(time) [rad] of the demodulated record with the fitted torque lines subtracted
        (time from the record's start); None at rest (one run per frequency).
    """

    chi: xr.DataArray
    noise: xr.DataArray | None


def susceptibility(bed: Bed, frequencies: ArrayLike, torque: float, seed: Any = None, *,
                   probe_delta: float | None = 1.0, probe_stiffness: float | None = None,
                   probe_damping_ratio: float = 0.5, n_periods: int = 24, n_settle: int = 8,
                   samples_per_period: int = 32, grains: bool = True, a_s: float = 0.0,
                   f_s: float | None = None, full_output: bool = False,
                   **shake_options: Any) -> xr.DataArray | SusceptibilityRun:
    """chi(f) of the probe in the bed (module docstring).

    Parameters
    ----------
    bed : Bed
    frequencies : array_like
        Drive frequencies f_p [Hz], > 0.
    torque : float
        M0 [N m], > 0: small (the response should stay within the contacts' sticking range,
        about ``0.1 delta / R`` times the stiffness: :mod:`granex.dem.torsion`).
    seed : int or SeedSequence, optional
        Seeds the grains' tiny initial velocities (one realisation per seed).
    probe_delta : float, optional
        Delta = k_bed / K: the spring is ``bed.torsional_stiffness / probe_delta``.
    probe_stiffness : float, optional
        K [N m/rad] instead (overrides ``probe_delta``; needed with ``grains=False`` unless
        the bed's stiffness is to be measured).
    probe_damping_ratio : float
        ``c / (2 sqrt(K I))`` of the probe's own damper.
    n_periods : int
        Periods demodulated, >= :data:`granex.instrument.lockin.MIN_PERIODS`.
    n_settle : int
        Periods run before recording (the release transient), >= 0.
    samples_per_period : int
        >= 8; the time step is shortened so that a period is a whole number of samples.
    grains : bool
        False: the grains deleted (the Kelvin-Voigt stand-in).
    a_s : float
        Shaking amplitude [m], >= 0; > 0: chi of the shaken bed (module docstring).
    f_s : float, optional
        Shaking frequency [Hz], needed with ``a_s > 0``.
    full_output : bool
        Return a :class:`SusceptibilityRun` (chi and, shaken, the noise record).
    **shake_options
        Under shaking, :func:`granex.dem.shake_run`'s ``frame``, ``samples_per_cycle`` and
        preparation options (``precondition_amplitude``, ``n_ramp``, ...).

    Returns
    -------
    xarray.DataArray or SusceptibilityRun
        complex chi(frequency) [rad/(N m)], with the coordinate ``chi_stderr`` (the lock-in's
        standard error of Re chi and of Im chi) and attrs: the probe (``probe_stiffness``,
        ``probe_damping``, ``probe_inertia``, ``probe_delta``), ``torque``, the protocol
        (shaken: ``a_s``, ``f_s``, ``gamma``, ``n_record_cycles``, ``n_settle_cycles``,
        ``requested_frequencies``).
    """
    if not isinstance(bed, Bed):
        raise ValueError(f"bed must be a granex.dem.Bed, got {type(bed).__name__}")
    freqs = np.atleast_1d(as_float_array("frequencies", frequencies))
    if freqs.ndim != 1 or freqs.size == 0 or not np.all(freqs > 0):
        raise ValueError("frequencies must be a non-empty 1-D array of positive numbers [Hz]")
    m0 = check_scalar("torque", torque, positive=True)
    n_periods = check_int("n_periods", n_periods, 20)
    n_settle = check_int("n_settle", n_settle, 0)
    spp = check_int("samples_per_period", samples_per_period, 8)
    a_s = check_scalar("a_s", a_s, minimum=0.0)
    plan = None
    if a_s > 0:
        if f_s is None:
            raise ValueError("a_s > 0 needs f_s, the shaking frequency [Hz]")
        f_s = check_scalar("f_s", f_s, positive=True)
        for bad in ("probe_frequency", "probe_delta", "probe_torque", "grains", "n_cycles"):
            if bad in shake_options:
                raise ValueError(f"{bad} is set by susceptibility itself, not a shaking "
                                 "option")
        plan = _record_plan(freqs, f_s, n_periods, n_settle)
    elif shake_options or f_s is not None:
        raise ValueError("f_s and shaking options need a_s > 0 (at rest: a_s = 0)")
    if probe_stiffness is not None:
        k = check_scalar("probe_stiffness", probe_stiffness, positive=True)
    elif probe_delta is not None:
        k = bed.torsional_stiffness / check_scalar("probe_delta", probe_delta, positive=True)
    else:
        raise ValueError("give probe_delta or probe_stiffness")
    probe = probe_with_stiffness(bed, k, probe_damping_ratio)
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    noise = None
    extra: dict[str, Any] = {}
    if plan is not None:
        chi, err, noise, extra = _shaken(bed, plan, m0, probe, ss, grains, a_s, shake_options)
        freqs = plan[1]
    else:
        rngs = [np.random.default_rng(s) for s in ss.spawn(freqs.size)]
        chi = np.empty(freqs.size, complex)
        err = np.empty(freqs.size)
        for i, fp in enumerate(freqs):
            res = _one_frequency(bed, float(fp), m0, probe, rngs[i], n_periods, n_settle,
                                 spp, grains)
            chi[i], err[i] = res.chi, res.chi_stderr
    attrs: dict[str, Any] = {
        "units": "rad/(N m)", "long_name": "susceptibility theta/M of the probe",
        "granex_version": __version__, "source": "granex.dem.susceptibility (LAMMPS)",
        "torque": m0, "probe_stiffness": probe.stiffness, "probe_damping": probe.damping,
        "probe_inertia": probe.inertia, "n_periods": n_periods, "n_settle": n_settle,
        "samples_per_period": spp, "grains": int(grains), "seed": str(ss.entropy),
        "dimensions": bed.dimensions, "a_s": a_s, **extra,
    }
    if bed._torsion is not None:
        attrs.update(bed_torsional_stiffness=bed.torsional_stiffness,
                     probe_delta=bed.torsional_stiffness / probe.stiffness)
    da = xr.DataArray(chi, dims=("frequency",), coords={"frequency": freqs}, name="chi",
                      attrs=attrs)
    da = da.assign_coords(chi_stderr=("frequency", err))
    da["frequency"].attrs.update(units="Hz", long_name="torque frequency")
    return SusceptibilityRun(chi=da, noise=noise) if full_output else da


def _record_plan(freqs: np.ndarray, f_s: float, n_periods: int, n_settle: int
                 ) -> tuple[float, np.ndarray, np.ndarray, int, int]:
    """``(f_s, frequencies used, requested, record cycles, settling cycles)``."""
    f_min = float(freqs.min())
    n_rec = math.ceil(n_periods * f_s / f_min - 1e-9)
    t_rec = n_rec / f_s
    k = np.rint(freqs * t_rec).astype(int)
    if np.unique(k).size != k.size:
        raise ValueError(f"frequencies closer than 1/T = {1 / t_rec:.4g} Hz (T = {n_rec} "
                         "shaking cycles, n_periods of the lowest) cannot be told apart")
    if np.any(k % n_rec == 0):
        raise ValueError(f"a frequency falls on the shaking frequency f_s = {f_s:.4g} Hz or "
                         "a harmonic of it, where the shaking's own response lies")
    return f_s, k / t_rec, freqs, n_rec, math.ceil(n_settle * f_s / f_min - 1e-9)


def _shaken(bed: Bed, plan: tuple[float, np.ndarray, np.ndarray, int, int], m0: float,
            probe: Any, ss: np.random.SeedSequence, grains: bool, a_s: float,
            options: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, xr.DataArray,
                                              dict[str, Any]]:
    """All lines in one shaken run (module docstring)."""
    f_s, used, freqs, n_rec, n_set = plan
    run = shake_run(bed, a_s, f_s, n_set + n_rec, seed=ss, probe_frequency=probe.frequency,
                    probe_damping_ratio=probe.damping_ratio,
                    probe_torque=[(m0, float(f)) for f in used], grains=grains, **options)
    th = run.theta
    spc = int(th.attrs["samples_per_cycle"])
    rate = float(th.attrs["sample_rate"])
    x = th.values[n_set * spc:(n_set + n_rec) * spc]
    start = n_set / f_s
    t = start + np.arange(x.size) / rate
    chi = np.empty(used.size, complex)
    err = np.empty(used.size)
    # the lines are orthogonal over the record: one pass gives each amplitude; the second
    # demodulates each line with the others subtracted, so that none of them lies in the
    # side bins of another's noise estimate
    lines = np.array([(lock_in(x, rate, float(fp), m0, start=start).amplitude
                       * np.exp(2j * math.pi * fp * t)).real for fp in used])
    resid = x - lines.sum(axis=0)
    for i, fp in enumerate(used):
        res = lock_in(resid + lines[i], rate, float(fp), m0, start=start)
        chi[i], err[i] = res.chi, res.chi_stderr
    noise = xr.DataArray(resid, dims=("time",), coords={"time": t - start}, name="theta",
                         attrs={**th.attrs, "long_name": "oscillator angle, torque lines "
                                "subtracted", "n_cycles": n_rec, "n_samples": resid.size,
                                "duration": resid.size / rate})
    noise["time"].attrs.update(units="s", long_name="time")
    extra = {"f_s": f_s, "gamma": float(units.gamma(a_s, f_s, g=bed.g)),
             "n_record_cycles": n_rec, "n_settle_cycles": n_set,
             "requested_frequencies": freqs, "frame": th.attrs["frame"],
             "bed_contact_deflection": th.attrs["bed_contact_deflection"],
             "amplitude_over_deflection": th.attrs["amplitude_over_deflection"],
             "atom_steps_per_second": th.attrs["atom_steps_per_second"]}
    return chi, err, noise, extra


def _one_frequency(bed: Bed, fp: float, m0: float, probe: Any, rng: np.random.Generator,
                   n_periods: int, n_settle: int, spp: int, grains: bool) -> Any:
    period = 1.0 / fp
    # the torque acts about half a step late (a phase error omega dt / 2): without grains, no
    # contact limits the step, 1/2000 of the probe's own period keeps that error below 2e-3
    dt_max = min(bed.timestep, probe.period / 2000.0)
    per_sample = max(1, math.ceil(period / dt_max / spp))
    dt = period / (per_sample * spp)
    steps = per_sample * spp
    if grains:
        lmp = bed.settled_instance()
    else:
        lmp = new_instance()
        bed._build(lmp)
        lmp.command("delete_atoms group grains compress no")  # keep the probe's ids
    try:
        if grains:
            kick_grains(lmp, bed, rng)
        w = 2.0 * math.pi * fp
        lmp.commands_list([
            f"timestep {dt!r}", "reset_timestep 0 time 0.0", *bed.unplane_commands(),
            *probe_commands(bed, probe),
            f"variable mp equal {m0!r}*cos({w!r}*time)",
            "fix tq probe addtorque 0.0 0.0 v_mp", *bed.plane_commands(),
            f"run {n_settle * steps}",
            f"fix rec all vector {per_sample} v_theta",
            f"run {n_periods * steps}"])
        n = n_periods * spp
        theta = np.array([lmp.extract_fix("rec", 0, 1, j) for j in range(n)])
    finally:
        lmp.close()
    rate = spp * fp
    return lock_in(np.unwrap(theta), rate, fp, m0, start=n_settle * steps * dt)
