"""C from grains up (reduced): the shaken 3-D bed's susceptibility over a_s and its own noise.

Run ``python examples/dem_calibration.py run OUT [WORKERS [SCAN]]`` (one LAMMPS run per
amplitude, each in its own process; an amplitude already in OUT is skipped; SCAN "high", the
default, or "low": :data:`SCANS`), then ``python examples/dem_calibration.py report OUT
[BAND]`` for the tables of docs/dem.md ("chi under shaking"), the level read around BAND x
F_S (default 0.15).

Each run: the reduced scan's bed (250 spheres, 7 d box, contacts 100x softer than glass,
Delta = 1 at rest), shaken at F_S with the probe torque at four frequencies in one run
(:func:`granex.dem.susceptibility`, ``a_s > 0``), 24 ("high") or 20 ("low") periods of the
lowest recorded; the record with the lines subtracted is the bed's own noise. The report
gives, per a_s, the medium's impedance Z = chi^-1 - (K - I w^2 + i w c) over k_bed, its
Maxwell tau point by point, the warnings the run raised, the loss peak over a_s at each
probe frequency (:func:`granex.instrument.calibrate_C` on the medium's loss factor, the
level read in a band above the peak) and each amplitude's frequency-scan calibration
(:func:`granex.dem.grain_calibration`).
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from granex import dem, instrument
from granex.dem.calibration import grain_calibration

BED = dict(n_grains=250, width=7.0, dimensions=3)
BED_SEED = 1
SOFTEN = 100.0
F_S = 110.0
#: The scans: a_s in contact deflections (A = a_s / delta), the probe frequencies in units of
#: F_S (away from F_S and its harmonics) and the periods of the lowest one recorded. "high":
#: the loss peak over a_s at f_s/8 - f_s/4, where tau at the peak is under a cycle; "low":
#: f_s/64 - f_s/16, a peak at tau ~ 10 cycles, so that a band 5x above it is still below f_s.
SCANS = {"high": ((3.0, 6.0, 12.0, 24.0, 48.0, 87.0), (1 / 16, 1 / 8, 3 / 16, 1 / 4), 24),
         "low": ((3.0, 6.0, 12.0, 24.0), (1 / 64, 1 / 32, 3 / 64, 1 / 16), 20)}
SEED = 1


def _bed() -> dem.Bed:
    hertz = dem.Bed(**BED, seed=BED_SEED).normal_stiffness
    return dem.Bed(**BED, seed=BED_SEED, normal_stiffness=hertz / SOFTEN)


def _path(out: Path, amp: float) -> Path:
    return out / f"chi_A{amp:g}.npz"


def _run_point(out: Path, amp: float, scan: str) -> str:
    _, lines, periods = SCANS[scan]
    with warnings.catch_warnings(record=True) as caught:   # the settling's warnings too
        warnings.simplefilter("always")
        bed = _bed()
        kb, th0 = bed.torsional_stiffness, bed.torsion.angle
        a_s = amp * bed.contact_deflection
        t0, c0 = time.perf_counter(), time.process_time()    # the run's, as before
        run = dem.susceptibility(bed, F_S * np.array(lines), torque=2 * kb * th0, seed=SEED,
                                 a_s=a_s, f_s=F_S, full_output=True, n_settle=2,
                                 n_periods=periods,
                                 precondition_amplitude=1.3e-5, n_precondition=2, n_ramp=2)
    chi = run.chi
    np.savez(_path(out, amp), frequency=chi["frequency"].values, chi=chi.values,
             chi_stderr=chi["chi_stderr"].values, noise=run.noise.values,
             sample_rate=run.noise.attrs["sample_rate"], a_s=a_s, amp=amp, k_bed=kb,
             **{k: chi.attrs[k] for k in ("probe_stiffness", "probe_inertia", "probe_damping",
                                          "gamma", "n_record_cycles", "torque",
                                          "atom_steps_per_second")},
             warnings=np.array([str(w.message) for w in caught]),
             cpu=time.process_time() - c0, wall=time.perf_counter() - t0)
    return (f"A = {amp:g}: {chi.attrs['n_record_cycles']} cycles, "
            f"{time.perf_counter() - t0:.0f} s wall, {time.process_time() - c0:.0f} s CPU")


def run(out: Path, workers: int = 1, scan: str = "high") -> None:
    from concurrent.futures import ProcessPoolExecutor

    out.mkdir(parents=True, exist_ok=True)
    todo = [a for a in SCANS[scan][0] if not _path(out, a).exists()]
    with ProcessPoolExecutor(max_workers=workers, max_tasks_per_child=1) as pool:
        for msg in pool.map(_run_point, [out] * len(todo), todo, [scan] * len(todo)):
            print(msg, flush=True)


def _load(out: Path) -> list[dict]:
    rows = []
    for p in sorted(out.glob("chi_A*.npz"), key=lambda p: float(p.stem[5:])):
        z = np.load(p)
        rows.append({k: z[k] for k in z.files})
    return rows


def _medium(r: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Z / k_bed, its error, tan phi_g = Im Z / (K + Re Z) and its error, per frequency."""
    f, chi, err = r["frequency"], r["chi"], r["chi_stderr"]
    K = float(r["probe_stiffness"])
    med = instrument.medium_response(f, chi, stiffness=K, inertia=float(r["probe_inertia"]),
                                     damping=float(r["probe_damping"]), chi_stderr=err)
    z, sz = med.impedance, err / np.abs(chi) ** 2
    den = K + z.real
    kb = float(r["k_bed"])
    return (z / kb, sz / kb, z.imag / den,
            sz * np.sqrt(1.0 / den**2 + z.imag**2 / den**4))


def report(out: Path, band: float = 0.15) -> str:
    """The tables of docs/dem.md; the level is read in a band around ``band * F_S``."""
    rows = _load(out)
    f = rows[0]["frequency"]
    head = " | ".join(f"tan phi_g at {x:.3g} Hz" for x in f)
    lines = [f"| A = a_s/delta | Gamma | cycles | Re Z / k_bed ({f[0]:.3g}-{f[-1]:.3g} Hz) | "
             f"{head} | S1({band * F_S:.3g} Hz) [rad^2/Hz] |",
             "|---" * (5 + f.size) + "|"]
    a, tg, te, lv, le = [], [], [], [], []
    for r in rows:
        zk, zk_err, t, t_err = _medium(r)
        lev = instrument.noise_level_at(r["noise"], float(r["sample_rate"]), band * F_S)
        a.append(float(r["a_s"]))
        tg.append(t)
        te.append(t_err)
        lv.append(lev.value)
        le.append(lev.stderr)
        cells = " | ".join(f"{x:+.3f} +/- {e:.1g}" for x, e in zip(t, t_err, strict=True))
        lines.append(f"| {float(r['amp']):g} | {float(r['gamma']):.3f} | "
                     f"{int(r['n_record_cycles'])} | {zk.real.min():+.2f} to "
                     f"{zk.real.max():+.2f} (+/- {zk_err.max():.1g}) | {cells} | "
                     f"{lev.value:.2g} |")
    lines.append("")
    for r in rows:                        # tau point by point; what the run warned
        f_r, chi_r, err_r = r["frequency"], r["chi"], r["chi_stderr"]
        med = instrument.medium_response(
            f_r, chi_r, stiffness=float(r["probe_stiffness"]),
            inertia=float(r["probe_inertia"]), damping=float(r["probe_damping"]),
            chi_stderr=err_r)
        taus = ", ".join(f"{x * 1e3:.3g} +/- {e * 1e3:.2g}"
                         for x, e in zip(med.tau, med.tau_stderr, strict=True))
        lines.append(f"- A = {float(r['amp']):g}: Maxwell tau point by point [ms]: {taus}"
                     + "".join(f"; run warning: {w}" for w in r["warnings"]))
    lines.append("")
    tg, te = np.array(tg), np.array(te)
    delta_s = float(rows[0]["a_s"]) / float(rows[0]["amp"])
    for j, fp in enumerate(f):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                cal = instrument.calibrate_C(a, tg[:, j], lv, drive_frequency=float(fp),
                                             reference_frequency=band * F_S,
                                             tan_phi_stderr=te[:, j], level_stderr=le)
            except Exception as exc:  # a line per frequency, whatever failed
                lines.append(f"- f_p = {fp:.3g} Hz: no loss-peak fit ({exc})")
                continue
        c1 = cal.C * (1.0 / (band * F_S)) ** 2       # the 1/f^2 law: C at 1 Hz
        lines.append(
            f"- f_p = {fp:.3g} Hz: loss peak over a_s at A = {cal.amplitude_peak / delta_s:.3g}"
            f" (a_p = {cal.amplitude_peak:.3g} m), tau(a_p) = {cal.tau_peak * 1e3:.3g} +/- "
            f"{cal.tau_peak_stderr * 1e3:.2g} ms = {cal.tau_peak * F_S:.2g} cycles, Delta = "
            f"{cal.delta:.3g} (omega_p tau = {1 / math.sqrt(1 + cal.delta):.3g}; "
            f"omega_p tau = 1 off by {math.sqrt(1 + cal.delta) - 1:.0%}), "
            f"2 pi f_b tau = {2 * math.pi * band * F_S * cal.tau_peak:.3g}, C(1 Hz) = "
            f"{c1:.3g} +/- {cal.C_stderr * c1 / cal.C:.2g} mrad^-2 s"
            + "".join(f"; warning: {w.message}" for w in caught
                      if "divide" not in str(w.message)))
    for r in rows:                        # the frequency scan of each amplitude
        chi = xr.DataArray(r["chi"], dims=("frequency",), coords={"frequency": f},
                           attrs={"f_s": F_S, **{k: float(r[k]) for k in (
                               "probe_stiffness", "probe_inertia", "probe_damping")}})
        chi = chi.assign_coords(chi_stderr=("frequency", r["chi_stderr"]))
        noise = xr.DataArray(r["noise"], dims=("time",),
                             attrs={"sample_rate": float(r["sample_rate"])})
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                cal = grain_calibration(chi, noise, band * F_S)
            except Exception as exc:  # a line per amplitude, whatever failed
                lines.append(f"- A = {float(r['amp']):g}: no frequency-scan fit ({exc})")
                continue
        lines.append(
            f"- A = {float(r['amp']):g}, over f_p: tau = {cal.tau * 1e3:.3g} +/- "
            f"{cal.tau_stderr * 1e3:.2g} ms, Delta = {cal.delta:.3g} ({cal.regime}), peak "
            f"{cal.peak_frequency:.3g} Hz, 2 pi f_b tau = {cal.omega_tau:.3g}, C(1 Hz) = "
            f"{cal.C:.3g} +/- {cal.C_stderr:.2g} {cal.C_units}"
            + "".join(f"; warning: {w.message}" for w in caught
                      if "divide" not in str(w.message)))
    cpu = sum(float(r["cpu"]) for r in rows)
    lines.append(f"CPU: {cpu:.0f} s for {len(rows)} runs ({cpu / 3600:.2f} core-hours), "
                 f"{float(rows[0]['atom_steps_per_second']):.3g} atom-steps/s (first run)")
    return "\n".join(lines)


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4, 5) or sys.argv[1] not in ("run", "report"):
        sys.exit(__doc__)
    if sys.argv[1] == "run":
        run(Path(sys.argv[2]), int(sys.argv[3]) if len(sys.argv) >= 4 else 1,
            sys.argv[4] if len(sys.argv) == 5 else "high")
    else:       # report OUT [BAND]: the level's band at BAND x F_S (default 0.15)
        print(report(Path(sys.argv[2]), *(float(b) for b in sys.argv[3:4])))
