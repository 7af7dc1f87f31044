"""Shaking the bed: preconditioning, a ramp down to the working amplitude, then measurement.

The floor oscillates vertically, ``y_f(t) = a(t) sin(omega_s t)``, with the envelope ``a(t)``
piecewise linear: ``n_relax`` cycles at rest (the probe relaxes against its spring), one cycle
up to the preconditioning amplitude, ``n_precondition`` cycles there, ``n_ramp`` cycles down to
``a_s``, then ``n_cycles`` measured at ``a_s``. Two frames:

- ``"lab"``: the probe's pivot is fixed in the lab; the floor moves: ``fix move variable``
  (x held, y and its velocity prescribed, derivative of the envelope included) while the
  envelope changes, then the native ``fix move wiggle`` at ``a_s`` for the measurement, so
  that no formula is parsed per step while measuring.
- ``"container"``: the pivot moves with the container. In the container's frame the floor is
  still and every grain feels gravity plus the inertial force ``-m y_f''(t)``
  (``fix gravity`` with an equal-style magnitude); the pivot is then at rest too.

Everything runs inside LAMMPS; Python only reads the samples (``fix vector``) at the end.
Under ``mpiexec -n K`` the same call runs on every rank and returns the same theta on each
(:mod:`granex.dem.ranks`); the ``attrs`` timings are rank 0's wall clock and the CPU time of
all ranks (``atom_steps_per_cpu_second``), ``mpi_ranks`` is K and ``mpi_grid`` the subdomains
in x, y, z (``"2x1x1"``).
"""

from __future__ import annotations

import math
import time as _time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import xarray as xr

from granex import __version__, units
from granex._validation import check_choice, check_int, check_scalar
from granex.dem.bed import FLOOR, GRAIN, PROBE, Bed
from granex.dem.lammps_env import lammps_version
from granex.dem.probe import TorsionProbe, probe_commands, probe_with_stiffness, torsion_probe
from granex.dem.ranks import from_root, gather, local_ids, sum_over_ranks
from granex.errors import DEMWarning

__all__ = ["Frame", "EnergyBudget", "ShakeRun", "shake", "shake_run"]

Frame = Literal["lab", "container"]
_FRAMES = ("lab", "container")


@dataclass(frozen=True)
class EnergyBudget:
    """Energy balance of the measured part of a run [J].

    ``work = delta_kinetic + delta_gravity + delta_elastic + delta_spring + dissipated``.
    The elastic energy is the normal springs' ``k_n delta^2 / 2`` only (the tangential springs'
    share is not readable from LAMMPS), so ``dissipated`` is exact only without friction.

    Attributes
    ----------
    work : float
        Work done on the grains by the drive (floor in the lab frame, inertial force in the
        container frame).
    delta_kinetic, delta_gravity, delta_elastic, delta_spring : float
        Changes of the grains' and ring's kinetic energy (translation and rotation), of the
        grains' gravitational energy, of the normal contact springs, of the torsion spring.
    dissipated : float
        ``work`` minus the changes: contact damping, friction and the probe's damper.
    """

    work: float
    delta_kinetic: float
    delta_gravity: float
    delta_elastic: float
    delta_spring: float

    @property
    def dissipated(self) -> float:
        return self.work - (self.delta_kinetic + self.delta_gravity + self.delta_elastic
                            + self.delta_spring)


@dataclass(frozen=True)
class ShakeRun:
    """Everything one shaking run measured.

    Attributes
    ----------
    theta : xarray.DataArray
        The ring's angle theta(time) [rad] (as :func:`shake` returns it).
    floor_force : xarray.DataArray
        Normal force of the grains on the floor [N] (per unit of the box's depth of one
        grain layer), at the same times; > 0 while the bed presses on the floor.
    energy : EnergyBudget
    """

    theta: xr.DataArray
    floor_force: xr.DataArray
    energy: EnergyBudget


def _envelope(knots: list[tuple[float, float]]) -> tuple[str, str]:
    """Equal-style formulas of a piecewise-linear a(t) through ``knots`` and of da/dt."""
    a_terms, da_terms = [], []
    slope_prev = 0.0
    for (t0, a0), (t1, a1) in zip(knots[:-1], knots[1:], strict=True):
        slope = (a1 - a0) / (t1 - t0) if t1 > t0 else 0.0
        change = slope - slope_prev
        if change != 0.0:
            a_terms.append(f"{change!r}*(time-{t0!r})*(time>{t0!r})")
            da_terms.append(f"{change!r}*(time>{t0!r})")
        slope_prev = slope
    a = "+".join(a_terms) if a_terms else "0.0"
    da = "+".join(da_terms) if da_terms else "0.0"
    return a, da


def _energies(lmp: Any, bed: Bed, probe: TorsionProbe) -> dict[str, float]:
    x = gather(lmp, "x", 3)
    v = gather(lmp, "v", 3)
    w = gather(lmp, "omega", 3)
    r = gather(lmp, "radius")
    m = gather(lmp, "rmass")
    kind = gather(lmp, "type", integer=True)
    mobile = (kind == GRAIN) | (kind == PROBE)
    # in 2-D, v_z and the in-plane spins are zero (enforce2d): the same sums hold
    kin = 0.5 * np.sum((m * (v**2).sum(axis=1) + 0.4 * m * r * r * (w**2).sum(axis=1))[mobile])
    grav = float(np.sum((m * bed.g * x[:, bed.vertical_index])[kind == GRAIN]))
    c = bed.find_contacts(x, r)
    counted = ~((kind[c.i] == FLOOR) & (kind[c.j] == FLOOR)) & \
        ~((kind[c.i] == PROBE) & (kind[c.j] == PROBE))
    elastic = 0.5 * bed.normal_stiffness * float(np.sum(c.overlap[counted] ** 2))
    theta = lmp.extract_variable("theta", None, 0)
    return {"kinetic": float(kin), "gravity": grav, "elastic": elastic,
            "spring": probe.stiffness * (1.0 - math.cos(theta))}


def kick_grains(lmp: Any, bed: Bed, rng: np.random.Generator) -> None:
    """Add tiny random velocities (1e-6 sqrt(g d), normal) to the grains: one realisation
    per seed. The kick of the k-th grain in id order is row k, whichever rank owns it."""
    grain = bed.state.kind == GRAIN
    noise = rng.standard_normal((int(grain.sum()), bed.dimensions))
    row = np.cumsum(grain) - 1
    own = local_ids(lmp) - 1
    g_sel = grain[own]
    v = lmp.numpy.extract_atom("v")
    kick = 1e-6 * math.sqrt(bed.g * bed.grain_diameter)
    v[: own.size][g_sel, :bed.dimensions] = kick * noise[row[own[g_sel]]]


def _torque_lines(probe_torque: Sequence[tuple[float, float]], nyquist: float
                  ) -> list[tuple[float, float]]:
    try:
        lines = [(float(m), float(f)) for m, f in probe_torque]
    except (TypeError, ValueError):
        raise ValueError("probe_torque must be a sequence of (M0 [N m], frequency [Hz]) "
                         f"pairs, got {probe_torque!r}") from None
    for m, f in lines:
        if not (math.isfinite(m) and m > 0 and math.isfinite(f) and 0 < f < nyquist):
            raise ValueError(f"probe_torque: each line needs M0 > 0 and 0 < f < {nyquist:.4g} "
                             f"Hz (the sampling's Nyquist frequency), got ({m!r}, {f!r})")
    return lines


def _plan_steps(bed: Bed, f_s: float, samples_per_cycle: int) -> tuple[int, float]:
    period = 1.0 / f_s
    per_sample = max(1, math.ceil(period / bed.timestep / samples_per_cycle))
    steps = per_sample * samples_per_cycle
    return steps, period / steps




def shake_run(bed: Bed, a_s: float, f_s: float, n_cycles: int, frame: Frame = "lab",
              samples_per_cycle: int = 32, seed: Any = None, *,
              probe_frequency: float | None = None, probe_delta: float | None = None,
              probe_damping_ratio: float = 0.5,
              precondition_gamma: float | None = 0.9,
              precondition_amplitude: float | None = None, n_precondition: int = 5,
              n_ramp: int = 5, n_relax: int = 2, allow_fluid: bool = False,
              record_energy: bool = False,
              probe_torque: Sequence[tuple[float, float]] = (), grains: bool = True,
              progress: Callable[[int, int], None] | None = None) -> ShakeRun:
    """Shake the bed and record the ring's angle, the floor's normal force and the energies.

    Parameters
    ----------
    bed : Bed
        Settled on first use; every run starts from the same settled state.
    a_s : float
        Shaking amplitude [m], >= 0 (0: no drive, the probe only relaxes).
    f_s : float
        Shaking frequency [Hz], > 0.
    n_cycles : int
        Measured cycles, >= 1.
    frame : {"lab", "container"}
        Whether the probe's pivot is fixed in the lab or moves with the container.
    samples_per_cycle : int
        Samples of theta per cycle, >= 4; the time step is shortened so that it divides the
        cycle into a whole number of steps per sample.
    seed : int or SeedSequence, optional
        Seeds tiny random grain velocities (1e-6 sqrt(g d)) added at the start, so that runs
        of one bed with different seeds are different realisations.
    probe_frequency : float, optional
        Free frequency of the ring on its spring [Hz]; default ``f_s / 16``: far below the
        drive, so the drive does not excite the probe's resonance, and a weak spring (its
        torque at 1 mrad is a few grain weights times the ring radius for 1 mm glass), so the
        grains, not the spring, hold the probe.
    probe_delta : float, optional
        ``Delta = k_bed / K`` (:class:`granex.instrument.TorsionOscillator`'s ratio of the
        medium's stiffness to the spring's): the spring is set to
        ``bed.torsional_stiffness / probe_delta`` (measured on this bed). Not with
        ``probe_frequency``. Default: ``probe_frequency``'s default in 2-D; ``Delta = 1`` in
        3-D (the experiment's regime, where a loss peak is measurable).
    probe_damping_ratio : float
        Damping ratio of the probe's own damper.
    precondition_gamma : float or None
        Gamma of the preconditioning cycles (a stronger shaking before the ramp down, as the
        experiment prepares its samples); None: no preconditioning, one cycle's ramp up to
        a_s. Not below a_s's own Gamma.
    precondition_amplitude : float, optional
        The preconditioning amplitude [m] instead (overrides ``precondition_gamma``): the
        same amplitude at every frequency of a scan prepares every point alike, where the
        same Gamma would precondition the lower frequency with a larger amplitude.
    n_precondition, n_ramp, n_relax : int
        Cycles of preconditioning, of the ramp down to a_s, and at rest before the drive.
    allow_fluid : bool
        Allow Gamma >= 1 (the bed takes off from the floor: outside the model's regime).
    record_energy : bool
        Integrate the drive's power every step (an equal-style variable per step: slower) for
        :attr:`ShakeRun.energy`; otherwise its ``work`` is NaN.
    probe_torque : sequence of (float, float)
        ``(M0 [N m], f [Hz])`` pairs: the torque ``sum M0 cos(2 pi f t)`` on the probe during
        the measured cycles, t from the measurement's start (the small probe torque of
        :func:`granex.dem.susceptibility` under shaking; an equal-style torque, parsed every
        step, which slows a small bed: docs/dem.md, "Cost").
    grains : bool
        False: the grains deleted after settling (the probe alone on its spring: the stand-in
        of :func:`granex.dem.susceptibility`).
    progress : callable, optional
        ``progress(cycles done, cycles in all)``, called after the preparation and after the
        measurement (a progress bar). Each is one LAMMPS run: splitting a run into pieces
        (``run N pre no``) changes the trajectory of this chaotic system (2.7e-4 rad in theta
        after 6 cycles of a 120-grain bed, measured), so the bar moves twice.

    Returns
    -------
    ShakeRun
    """
    if not isinstance(bed, Bed):
        raise ValueError(f"bed must be a granex.dem.Bed, got {type(bed).__name__}")
    a_s = check_scalar("a_s", a_s, minimum=0.0)
    f_s = check_scalar("f_s", f_s, positive=True)
    n_cycles = check_int("n_cycles", n_cycles, 1)
    frame = check_choice("frame", frame, _FRAMES)
    spc = check_int("samples_per_cycle", samples_per_cycle, 4)
    n_pre = check_int("n_precondition", n_precondition, 0)
    n_ramp = check_int("n_ramp", n_ramp, 1)
    n_relax = check_int("n_relax", n_relax, 0)
    lines = _torque_lines(probe_torque, spc * f_s / 2.0)
    gam = float(units.gamma(a_s, f_s, g=bed.g)) if a_s > 0 else 0.0
    if gam >= 1.0 and not allow_fluid:
        raise ValueError(
            f"a_s={a_s!r} m at f_s={f_s!r} Hz gives Gamma = {gam:.3g} >= 1: the bed leaves the "
            "floor (fluidised), outside the sub-fluidisation regime of the model; pass "
            "allow_fluid=True to run it anyway")
    a_pre = a_s
    if precondition_amplitude is not None and n_pre > 0:
        a_pre = max(a_s, check_scalar("precondition_amplitude", precondition_amplitude,
                                      positive=True))
        g_pre = float(units.gamma(a_pre, f_s, g=bed.g))
        if g_pre >= 1.0 and not allow_fluid:
            raise ValueError(f"precondition_amplitude={a_pre!r} m at f_s={f_s!r} Hz gives "
                             f"Gamma = {g_pre:.3g} >= 1 and fluidises the bed; pass "
                             "allow_fluid=True to precondition above take-off")
    elif precondition_gamma is not None and n_pre > 0:
        gp = check_scalar("precondition_gamma", precondition_gamma, positive=True)
        if gp >= 1.0 and not allow_fluid:
            raise ValueError(f"precondition_gamma={gp!r} >= 1 fluidises the bed; pass "
                             "allow_fluid=True to precondition above take-off")
        a_pre = max(a_s, float(units.amplitude(gp, f_s, g=bed.g)))
    else:
        n_pre = 0
    f_bed = bed.resonance_frequency
    if f_s > 0.3 * f_bed:
        warnings.warn(
            f"f_s={f_s:.4g} Hz is not far below the bed's own vertical frequency (about "
            f"{f_bed:.4g} Hz): the bed does not follow the floor quasi-statically; lower f_s "
            "(and a_s with it at the same A) or use a shallower bed", DEMWarning, stacklevel=2)
    if probe_frequency is not None and probe_delta is not None:
        raise ValueError("give probe_frequency or probe_delta, not both")
    if probe_delta is None and probe_frequency is None and bed.dimensions == 3:
        probe_delta = 1.0
    if probe_delta is not None:
        ratio = check_scalar("probe_delta", probe_delta, positive=True)
        probe = probe_with_stiffness(bed, bed.torsional_stiffness / ratio,
                                     probe_damping_ratio)
    else:
        fp = f_s / 16.0 if probe_frequency is None else probe_frequency
        probe = torsion_probe(bed, fp, probe_damping_ratio)
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng = np.random.default_rng(ss)

    steps_cycle, dt = _plan_steps(bed, f_s, spc)
    per_sample = steps_cycle // spc
    period = 1.0 / f_s
    w = 2.0 * math.pi * f_s
    t_up = n_relax * period
    knots = [(0.0, 0.0), (t_up, 0.0)]
    if n_pre:
        knots += [(t_up + period, a_pre), (t_up + (1 + n_pre) * period, a_pre),
                  (t_up + (1 + n_pre + n_ramp) * period, a_s)]
        n_before = n_relax + 1 + n_pre + n_ramp
    else:
        knots += [(t_up + n_ramp * period, a_s)]
        n_before = n_relax + n_ramp
    knots.append((knots[-1][0] + period, a_s))
    env, denv = _envelope(knots)

    lmp = bed.settled_instance()
    try:
        if not grains:
            lmp.command("delete_atoms group grains compress no")   # keep the probe's ids
        kick_grains(lmp, bed, rng)
        up = bed.vertical
        cmds = [f"timestep {dt!r}", "reset_timestep 0 time 0.0", *bed.unplane_commands(),
                f"variable w equal {w!r}", f"variable env equal {env}",
                f"variable denv equal {denv}",
                "variable sn equal sin(v_w*time)", "variable cs equal cos(v_w*time)",
                "variable zero equal 0.0",
                "variable yf equal v_env*v_sn",
                "variable vf equal v_env*v_w*v_cs+v_denv*v_sn",
                "variable af equal -v_env*v_w*v_w*v_sn+2.0*v_denv*v_w*v_cs",
                *probe_commands(bed, probe),
                f"compute ffloor floor reduce sum f{up}",
                "variable nforce equal -c_ffloor"]
        if frame == "lab" and bed.dimensions == 2:
            cmds += ["fix drive floor move variable v_zero v_yf NULL v_zero v_vf NULL"]
        elif frame == "lab":
            cmds += ["fix drive floor move variable v_zero v_zero v_yf v_zero v_zero v_vf"]
        else:
            cmds += ["unfix grav",
                     f"variable geff equal {bed.g!r}+v_af",
                     f"fix grav grains gravity v_geff vector {bed.down_vector}"]
        cmds += bed.plane_commands()
        lmp.commands_list(cmds)
        n_prep = n_before * steps_cycle
        t0 = _time.perf_counter()
        lmp.command(f"run {n_prep}")
        if progress is not None:
            progress(n_before, n_before + n_cycles)
        wall_prep = _time.perf_counter() - t0
        if frame == "lab":
            # the envelope ends flat at a whole cycle: the floor is back at its origin, moving
            # at a_s omega_s, exactly where a wiggle started now begins
            lmp.command("unfix drive")
            if a_s > 0:
                amp = f"0.0 {a_s!r} NULL" if bed.dimensions == 2 else f"0.0 0.0 {a_s!r}"
                lmp.command(f"fix drive floor move wiggle {amp} {period!r}")
            power = (f"variable power equal -c_ffloor*{a_s * w!r}"
                     f"*cos({w!r}*(time-{n_prep * dt!r}))")
        else:
            power = f"variable power equal -v_af*mass(grains)*vcm(grains,{up})"
        e0 = _energies(lmp, bed, probe)
        n_meas = n_cycles * steps_cycle
        cmds = [f"fix rec all vector {per_sample} v_theta v_nforce"]
        if lines:
            t_meas = repr(n_prep * dt)
            terms = "+".join(f"{m0!r}*cos({2.0 * math.pi * fp!r}*(time-{t_meas}))"
                             for m0, fp in lines)
            cmds += [*bed.unplane_commands(), f"variable mp equal {terms}",
                     "fix tq probe addtorque 0.0 0.0 v_mp", *bed.plane_commands()]
        if record_energy:
            cmds += [power, f"fix work all ave/time 1 {per_sample} {per_sample} v_power "
                     "ave running"]
        lmp.commands_list(cmds)
        t1, c1 = _time.perf_counter(), _time.process_time()
        lmp.command(f"run {n_meas}")
        if progress is not None:
            progress(n_before + n_cycles, n_before + n_cycles)
        # rank 0's wall clock, every rank's CPU: results agree on every rank
        wall_prep, wall_meas = from_root((wall_prep, _time.perf_counter() - t1))
        cpu_meas = sum_over_ranks(_time.process_time() - c1)
        e1 = _energies(lmp, bed, probe)
        n_rows = int(lmp.extract_fix("rec", 0, 4))
        data = np.array([[lmp.extract_fix("rec", 0, 2, k, c) for c in range(2)]
                         for k in range(n_rows)])
        mean_power = float(lmp.extract_fix("work", 0, 0)) if record_energy else math.nan
        n_atoms = int(lmp.get_natoms())
        n_ranks = int(lmp.extract_setting("world_size"))
        grid = "x".join(str(int(k)) for k in lmp.extract_global("procgrid"))
    finally:
        lmp.close()
    n = n_cycles * spc
    theta = np.unwrap(data[:n, 0])
    force = data[:n, 1]
    work = mean_power * n_meas * dt
    budget = EnergyBudget(work=work, delta_kinetic=e1["kinetic"] - e0["kinetic"],
                          delta_gravity=e1["gravity"] - e0["gravity"],
                          delta_elastic=e1["elastic"] - e0["elastic"],
                          delta_spring=e1["spring"] - e0["spring"])
    rate = spc * f_s
    steps_total = n_prep + n_meas
    bed_diag = {f"bed_{k}" if not k.startswith("bed_") else k: v
                for k, v in bed.diagnostics().items()}
    attrs: dict[str, Any] = {
        "units": "rad", "long_name": "oscillator angle", "granex_version": __version__,
        "source": "granex.dem (LAMMPS grain-level simulation)",
        "a_s": a_s, "f_s": f_s, "gamma": gam, "upsilon": float(units.upsilon(a_s))
        if a_s > 0 else 0.0,
        "amplitude_over_deflection": a_s / bed.contact_deflection,
        "frame": frame, "n_cycles": n_cycles, "samples_per_cycle": spc,
        "duration": n / rate, "requested_duration": n_cycles / f_s, "sample_rate": rate,
        "n_samples": n, "theta0": float(theta[0]),
        "seed": str(ss.entropy),
        "precondition_gamma": float(units.gamma(a_pre, f_s, g=bed.g)) if n_pre else 0.0,
        "precondition_amplitude": a_pre,
        "n_precondition": n_pre, "n_ramp": n_ramp, "n_relax": n_relax,
        "allow_fluid": int(allow_fluid),
        "probe_frequency": probe.frequency, "probe_damping_ratio": probe.damping_ratio,
        "probe_stiffness": probe.stiffness, "probe_damping": probe.damping,
        "probe_inertia": probe.inertia,
        **({"probe_delta": bed.torsional_stiffness / probe.stiffness,
            "bed_torsional_stiffness": bed.torsional_stiffness} if bed._torsion is not None
           else {}),
        "timestep": dt, "steps_per_cycle": steps_cycle, "n_steps": steps_total,
        "n_atoms": n_atoms, "lammps_version": lammps_version(),
        "wall_time": wall_prep + wall_meas, "steps_per_second": n_meas / wall_meas,
        "atom_steps_per_second": n_meas * n_atoms / wall_meas,
        "atom_steps_per_cpu_second": n_meas * n_atoms / cpu_meas,
        "mpi_ranks": n_ranks, "mpi_grid": grid,
        "floor_force_min": float(force.min()), "floor_force_mean": float(force.mean()),
        **({"energy_work": budget.work, "energy_dissipated": budget.dissipated}
           if record_energy else {}),  # not recorded: absent, never NaN
        "grains": int(grains),
        **({"probe_torque": np.array(lines).ravel()} if lines else {}),
        **bed_diag,
    }
    time = np.arange(n) / rate
    da = xr.DataArray(theta, dims=("time",), coords={"time": time}, name="theta", attrs=attrs)
    da["time"].attrs.update(units="s", long_name="time")
    ff = xr.DataArray(force, dims=("time",), coords={"time": time}, name="floor_force",
                      attrs={"units": "N", "long_name": "normal force of the grains on the floor"})
    return ShakeRun(theta=da, floor_force=ff, energy=budget)


def shake(bed: Bed, a_s: float, f_s: float, n_cycles: int, frame: Frame = "lab",
          samples_per_cycle: int = 32, seed: Any = None, **options: Any) -> xr.DataArray:
    """Shake the bed; the ring's angle theta(time) [rad], shaped like ``simulate.vibration``'s.

    Parameters as in :func:`shake_run` (``options``: its keyword-only ones).

    Returns
    -------
    xarray.DataArray
        theta(time) [rad], ``n_cycles * samples_per_cycle`` samples from the start of the
        measurement (``time = k / sample_rate``). attrs: every input, the Gamma, the LAMMPS
        version, steps and atom-steps per second, the floor's normal force, the energy
        balance and the bed's diagnostics (``bed_...``).
    """
    return shake_run(bed, a_s, f_s, n_cycles, frame, samples_per_cycle, seed, **options).theta

