"""A worked DEM scan: amplitudes x two frequencies x several beds (granex.dem, LAMMPS).

Run ``python examples/dem_scan.py run OUT [WORKERS]`` (one LAMMPS run per point, each in its
own process, WORKERS at a time; a point already in OUT is skipped, so an interrupted scan
resumes), then ``python examples/dem_scan.py report OUT`` for the figure (OUT/dem_scan.png)
and the numbers (OUT/dem_scan.md), as in docs/dem.md. ``report3d STORE...`` tabulates the
reduced 3-D scan run as ``granex sweep`` stores (docs/dem.md, "A reduced 3-D scan"). Every
run settles its bed from its seed, shakes it through the preparation (preconditioning, ramp
down), records 3.5 s after the ramp and analyses the last 3 s. Sized for about one core-hour
(24 runs of ~150 CPU seconds).
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from granex import dem, fit, units
from granex.dem import compare, records
from granex.errors import DEMWarning

#: The beds (CI size: 150 grains, 12 d wide, probe ~10 d deep); one per seed, so that the
#: scatter between seeds measures what the preparation of one bed does to a point.
BED = dict(n_grains=150, width=12.0)
BED_SEEDS = (1, 2, 3)
#: The scan's amplitudes [m] (round numbers: about A = a_s / delta = 3, 10, 30, 100 on these
#: beds, whose delta is ~3 nm) and frequencies [Hz].
AMPLITUDES = (9e-9, 3e-8, 9e-8, 3e-7)
FREQUENCIES = (400.0, 800.0)
WAIT = 0.5                                            # s after the ramp, recorded, not analysed
DURATION = 3.5                                        # s recorded after the ramp, per point
SAMPLES_PER_CYCLE = 32
SEED = 7
#: Every point is preconditioned with one amplitude (Gamma = 0.9 at the higher frequency):
#: the same Gamma at both would prepare the lower frequency with 4x the amplitude.
PRECONDITION_GAMMA = 0.9
#: Absolute jump threshold [rad] shared by every point (a stated analysis choice: about the
#: largest per-cycle change of the quietest points, so that jumps there are rare events).
JUMP_ANGLE = 2e-5


def _path(out: Path, bed_seed: int, a_s: float, f_s: float) -> Path:
    return out / f"point_b{bed_seed}_f{f_s:g}_a{a_s:.4e}.nc"


def _run_point(out: Path, bed_seed: int, a_s: float, f_s: float) -> str:
    """One point in its own process (one LAMMPS instance per process): settle, shake, save."""
    bed = dem.Bed(**BED, seed=bed_seed)
    a_pre = float(units.amplitude(PRECONDITION_GAMMA, max(FREQUENCIES), g=bed.g))
    n_cycles = int(round(DURATION * f_s))
    t1 = time.perf_counter()
    theta = dem.shake(bed, a_s=a_s, f_s=f_s, n_cycles=n_cycles, frame="lab",
                      samples_per_cycle=SAMPLES_PER_CYCLE, seed=SEED,
                      precondition_amplitude=a_pre)
    path = _path(out, bed_seed, a_s, f_s)
    tmp = path.with_suffix(".part")
    theta.to_netcdf(tmp)
    tmp.replace(path)     # a killed run leaves no half-written point
    return (f"bed {bed_seed}: a_s={a_s:.3e} m f_s={f_s:g} Hz Gamma={units.gamma(a_s, f_s):.3f}"
            f" A={theta.attrs['amplitude_over_deflection']:.3g}: {n_cycles} cycles in "
            f"{time.perf_counter() - t1:.0f} s "
            f"({theta.attrs['atom_steps_per_cpu_second']:.3g} atom-steps per CPU s)")


def run(out: Path, workers: int = 1) -> None:
    """Every point not yet in ``out``, ``workers`` at a time, bed by bed."""
    from concurrent.futures import ProcessPoolExecutor

    out.mkdir(parents=True, exist_ok=True)
    todo = [(b, a, f) for b in BED_SEEDS for f in FREQUENCIES for a in AMPLITUDES
            if not _path(out, b, a, f).exists()]
    if not todo:
        return
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers, max_tasks_per_child=1) as pool:
        for msg in pool.map(_run_point, *zip(*[(out, *p) for p in todo], strict=True)):
            print(f"{msg}; total {time.perf_counter() - t0:.0f} s", flush=True)


def load(out: Path) -> list[xr.DataArray]:
    thetas = [xr.load_dataarray(p) for p in out.glob("point_*.nc")]
    return sorted(thetas, key=lambda t: (t.attrs["f_s"], t.attrs["a_s"], t.attrs["bed_seed"]))


def measured(theta: xr.DataArray) -> xr.DataArray:
    """The record after the waiting time (WAIT seconds after the ramp): what is analysed."""
    start = int(round(WAIT * theta.attrs["f_s"])) * int(theta.attrs["samples_per_cycle"])
    return theta.isel(time=slice(start, None))


def _activity(change: np.ndarray) -> float:
    return float(np.sqrt(np.mean((change - change.mean()) ** 2)))


def summarize(thetas: list[xr.DataArray]) -> list[dict[str, Any]]:
    """One row per run (bed, amplitude, frequency): spread, activity, jumps, stationarity."""
    rows = []
    for full in thetas:
        th = measured(full)
        rec = records.cycle_records(th, jump_angle=JUMP_ANGLE)
        n = rec.sizes["cycle"]
        change = rec["change"].values
        half = n // 2
        wait = records.cycle_records(full.isel(time=slice(0, full.sizes["time"] - th.sizes["time"]
                                                           + int(full.attrs["samples_per_cycle"]))),
                                     jump_angle=JUMP_ANGLE)
        tail = compare.tail_shape(change - np.median(change))
        rows.append({
            "bed": int(full.attrs["bed_seed"]), "a_s": th.attrs["a_s"], "f_s": th.attrs["f_s"],
            "gamma": th.attrs["gamma"], "A": th.attrs["amplitude_over_deflection"],
            "n_cycles": n, "duration": n / th.attrs["f_s"],
            "sigma": float(rec["spread"].mean()),
            "activity": _activity(change),
            "activity_wait": _activity(wait["change"].values),
            "activity_halves": (_activity(change[:half]), _activity(change[half:])),
            "n_jumps": int(rec.attrs["n_jumps"]),
            "kurtosis": tail.excess_kurtosis, "tail": tail.verdict,
            "drift": float(th.values[-1] - th.values[0]),
            "records": rec,
        })
    return rows


def mean_err(values) -> tuple[float, float]:
    """Mean and its standard error (NaN for one value)."""
    v = np.asarray(values, dtype=float)
    return float(v.mean()), float(v.std(ddof=1) / np.sqrt(v.size)) if v.size > 1 else np.nan


def combine(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (amplitude, frequency): means over the beds and their standard errors
    (the scatter between beds: what one bed's preparation does), jumps summed."""
    out = []
    for key in sorted({(r["f_s"], r["a_s"]) for r in rows}):
        g = [r for r in rows if (r["f_s"], r["a_s"]) == key]
        m = len(g)

        ln_tau = np.log(1.0 / (key[0] * np.array([r["activity"] for r in g]) ** 2))
        sig, sig_e = mean_err([r["sigma"] for r in g])
        act, act_e = mean_err([r["activity"] for r in g])
        lt, lt_e = mean_err(ln_tau)
        out.append({
            "f_s": key[0], "a_s": key[1], "gamma": g[0]["gamma"],
            "A": float(np.mean([r["A"] for r in g])), "beds": m,
            "n_cycles": sum(r["n_cycles"] for r in g), "duration": sum(r["duration"] for r in g),
            "sigma": sig, "sigma_stderr": sig_e, "activity": act, "activity_stderr": act_e,
            "ln_tau_activity": lt, "ln_tau_activity_stderr": lt_e,
            "activity_wait": float(np.mean([r["activity_wait"] for r in g])),
            "half_ratio": float(np.median([r["activity_halves"][1] / r["activity_halves"][0]
                                           for r in g])),
            "n_jumps": sum(r["n_jumps"] for r in g),
            "kurtosis": float(np.median([r["kurtosis"] for r in g])),
            "tails": ", ".join(sorted({r["tail"] for r in g})),
            "drift": mean_err([r["drift"] for r in g]),
        })
    return out


def _collapses(what: str, errors: str, fitter) -> list[str]:
    """One line per frame: the collapse of ``what`` in seconds (kappa = 0: tau as a clock
    measures it) and per cycle (kappa = 1: attempts once per shaking cycle, as the model's),
    law "vft", or "arrhenius" where it fails; mu/lambda = 0 when a_s controls, 2 when Gamma."""
    lines = []
    for kappa, frame in ((0.0, "in seconds"), (1.0, "per cycle (kappa = 1)")):
        for law in ("vft", "arrhenius"):
            try:
                res = fitter(law, {"kappa": kappa})
            except Exception as exc:  # noqa: BLE001 - report any failed fit, try the next law
                lines.append(f"collapse of {what} ({law}, {frame}) failed: {exc}")
                continue
            lines.append(f"collapse of {what} {frame} ({law}, {errors}): mu/lambda = "
                         f"{res.mu_over_lambda:.3g} +/- {res.mu_over_lambda_stderr:.2g}; rms "
                         f"ln-residual with a_s alone {res.spread_upsilon:.3g}, with Gamma "
                         f"{res.spread_gamma:.3g}; AICc(Gamma) - AICc(a_s) = "
                         f"{res.delta_aicc:.3g}")
            break
    return lines


def report(thetas: list[xr.DataArray], out: Path) -> str:
    """Figure (dem_scan.png in out) and the numbers as text (dem_scan.md in out)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = summarize(thetas)
    pts = combine(rows)
    a = np.array([p["a_s"] for p in pts])
    f = np.array([p["f_s"] for p in pts])
    gam = np.array([p["gamma"] for p in pts])
    act, act_e = (np.array([p[k] for p in pts]) for k in ("activity", "activity_stderr"))
    sig, sig_e = (np.array([p[k] for p in pts]) for k in ("sigma", "sigma_stderr"))
    k = np.array([p["n_jumps"] for p in pts])
    dur = np.array([p["duration"] for p in pts])
    beds = sorted({r["bed"] for r in rows})
    cpu = sum(t.attrs["n_steps"] * t.attrs["n_atoms"] / t.attrs["atom_steps_per_cpu_second"]
              for t in thetas)
    lines = [f"{len(rows)} runs: {len(beds)} beds (seeds {', '.join(map(str, beds))}) x "
             f"{len(set(a))} amplitudes x {len(set(f))} frequencies; per run {WAIT:g} s of "
             f"waiting after the ramp (recorded, not analysed), then {DURATION - WAIT:g} s "
             "analysed. Means over the beds +/- their standard error (the scatter between "
             f"beds). CPU: {cpu / 3600:.2f} core-hours ({cpu / len(rows):.0f} s per run, "
             "preparation included, settling not).", "",
             "| a_s [m] | A = a_s/delta | f_s [Hz] | Gamma | cycles (all beds) | sigma [rad] | "
             "rms change/cycle [rad] | same, during the wait | 2nd/1st half | jumps > "
             f"{JUMP_ANGLE * 1e6:g} urad | kurtosis (tails) | net drift [rad] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for p in pts:
        lines.append(
            f"| {p['a_s']:.2g} | {p['A']:.3g} | {p['f_s']:g} | {p['gamma']:.3f} | "
            f"{p['n_cycles']} | {p['sigma']:.2e} +/- {p['sigma_stderr']:.1e} | "
            f"{p['activity']:.2e} +/- {p['activity_stderr']:.1e} | {p['activity_wait']:.2e} | "
            f"{p['half_ratio']:.2f} | {p['n_jumps']} | {p['kurtosis']:.3g} ({p['tails']}) | "
            f"{p['drift'][0]:+.1e} +/- {p['drift'][1]:.1e} |")
    text = ["\n".join(lines), ""]
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DEMWarning)
            sl = compare.sigma_law(a, sig, sig_e)
        text.append(f"sigma^2 = c (a_s - a0), all points, errors from the scatter between "
                    f"beds: a0 = {sl.a0:.3e} +/- {sl.a0_stderr:.2e} m, c = {sl.slope:.3e} "
                    f"+/- {sl.slope_stderr:.2e} rad^2/m, chi2/dof = {sl.chisqr:.3g}/{sl.dof}")
        text.extend(f"WARNING: {w.message}" for w in caught)
    except ValueError as exc:
        sl = None
        text.append(f"sigma law: not fitted ({exc})")
    # jumps against the largest fluctuation: every run with jumps on some cycles but not most
    for r in rows:
        rec = r["records"]
        if 10 <= r["n_jumps"] < r["n_cycles"] / 2:
            try:
                jp = compare.jump_precursor(rec)
            except ValueError as exc:
                text.append(f"jump precursor (bed {r['bed']}, a_s {r['a_s']:.2g} m, "
                            f"{r['f_s']:g} Hz): {exc}")
                continue
            text.append(f"jumps vs largest fluctuation (bed {r['bed']}, a_s = {r['a_s']:.2g} m,"
                        f" f_s = {r['f_s']:g} Hz): AUC same cycle {jp.auc_same:.2f} "
                        f"(p = {jp.p_same:.2g}), previous cycle {jp.auc_previous:.2f} "
                        f"(p = {jp.p_previous:.2g}), {jp.n_jumps} jumps in {jp.n_cycles} cycles")
    tau_act = np.exp(np.array([p["ln_tau_activity"] for p in pts]))
    err = np.array([p["ln_tau_activity_stderr"] for p in pts])
    text += _collapses("the activity time 1/(f_s <dtheta^2>)",
                       "errors from the scatter between beds",
                       lambda law, fixed: fit.collapse(a, f, tau_act, sigma=err, law=law,
                                                       fixed=fixed))
    text += _collapses(f"the time between jumps > {JUMP_ANGLE * 1e6:g} urad",
                       f"{int((k > 0).sum())} points with jumps, Poisson errors",
                       lambda law, fixed: compare.jump_rate_collapse(a, f, k, dur, law=law,
                                                                     fixed=fixed))

    fig, ax = plt.subplots(2, 3, figsize=(14, 8))
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    for fs, mk, col in zip(sorted(set(f)), ("o", "s", "^", "v"), colors, strict=False):
        s = f == fs
        o = np.argsort(a[s])
        lab = f"f_s = {fs:g} Hz"
        rate = np.where(k[s] > 0, k[s] / dur[s], np.nan)[o]
        rate_e = np.where(k[s] > 0, np.sqrt(np.maximum(k[s], 1)) / dur[s], np.nan)[o]
        # on log axes a lower error bar reaching zero is drawn down to a tenth of the mean
        act_lo = np.minimum(act_e[s][o], 0.9 * act[s][o])
        sig_lo = np.minimum(sig_e[s][o], 0.9 * sig[s][o])
        ax[0, 0].errorbar(a[s][o], act[s][o], yerr=(act_lo, act_e[s][o]), fmt=mk + "-",
                          color=col, label=lab, capsize=2)
        ax[0, 1].errorbar(gam[s][o], act[s][o], yerr=(act_lo, act_e[s][o]), fmt=mk + "-",
                          color=col, label=lab, capsize=2)
        ax[1, 0].errorbar(a[s][o], rate, yerr=rate_e, fmt=mk + "-", color=col, label=lab,
                          capsize=2)
        ax[1, 0].loglog(a[s][o], 1.0 / dur[s][o], ":", color=col, alpha=0.4)
        ax[1, 1].errorbar(gam[s][o], rate, yerr=rate_e, fmt=mk + "-", color=col, label=lab,
                          capsize=2)
        ax[0, 2].errorbar(a[s][o], sig[s][o], yerr=(sig_lo, sig_e[s][o]), fmt=mk, color=col,
                          label=lab, capsize=2)
        top = a[s].max()
        for r in rows:
            if r["f_s"] == fs and r["a_s"] == top:
                th = [t for t in thetas if t.attrs["f_s"] == fs and t.attrs["a_s"] == top
                      and int(t.attrs["bed_seed"]) == r["bed"]][0]
                ax[1, 2].plot(th["time"].values, 1e3 * (th.values - th.values[0]), color=col,
                              lw=0.8, label=f"{lab}, bed {r['bed']}")
    ax[1, 2].axvline(WAIT, color="k", ls=":", lw=0.8)
    if sl is not None:
        xx = np.geomspace(max(sl.a0 * 1.01, a.min() / 2), a.max() * 1.5, 100)
        ax[0, 2].plot(xx, np.sqrt(sl.slope * (xx - sl.a0)), "k--",
                      label=f"sqrt(c (a_s - a0)), a0 = {sl.a0:.2e} m "
                            f"(chi2/dof = {sl.chisqr:.3g}/{sl.dof})")
    from matplotlib.ticker import NullFormatter

    for x_ in (ax[0, 0], ax[0, 1], ax[1, 0], ax[1, 1], ax[0, 2]):
        x_.set_xscale("log")
        x_.set_yscale("log")
        x_.xaxis.set_minor_formatter(NullFormatter())
    ax[0, 0].set(xlabel="a_s [m]", ylabel="rms change of theta per cycle [rad]",
                 title="activity vs amplitude")
    ax[0, 1].set(xlabel="Gamma", ylabel="rms change of theta per cycle [rad]",
                 title="activity vs Gamma")
    ax[1, 0].set(xlabel="a_s [m]", ylabel="jumps per second",
                 title=f"jump rate (|change| > {JUMP_ANGLE * 1e6:g} urad); dotted: 1 per run")
    ax[1, 1].set(xlabel="Gamma", ylabel="jumps per second", title="jump rate vs Gamma")
    ax[0, 2].set(xlabel="a_s [m]", ylabel="sigma [rad]",
                 title="spread sigma within a cycle (reversible part off)")
    ax[1, 2].set(xlabel="time after the ramp [s]", ylabel="theta - theta(0) [mrad]",
                 title=f"theta(t), largest a_s (dotted: end of the {WAIT:g} s wait)")
    for x_ in ax.ravel():
        x_.legend(fontsize=7)
    ax[1, 2].legend(fontsize=6, ncol=2)
    fig.suptitle(f"granex.dem: {BED['n_grains']} disks, probe ~10 d deep, 1 mm glass, lab "
                 f"frame; {len(beds)} beds, means +/- standard error between beds")
    fig.tight_layout()
    fig.savefig(out / "dem_scan.png", dpi=110)
    body = "\n".join(text)
    (out / "dem_scan.md").write_text(body + "\n")
    return body


def report3d(stores: list[Path]) -> str:
    """The reduced 3-D scan (docs/dem.md): sweep stores of kind ``dem`` with ``bed_seed`` an
    axis; per point, means over the beds with the standard error of their scatter
    (:func:`granex.dem.stationarity.between_beds`), and the runs that fail the halves test."""
    from granex.dem.stationarity import between_beds
    from granex.sweep import open_results

    rows = ["| a_s [m] | f_s [Hz] | Gamma | A = a_s/delta | beds | jumps per cycle | rms change "
            "per cycle [rad] | sigma [rad] | non-stationary runs | atom-steps/s |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    points: list[tuple[float, float, float, Any, Any]] = []
    for store in stores:
        ds = open_results(store).load()
        for a_s in ds["a_s"].values:
            for f_s in ds["f_s"].values:
                pt = ds.sel(a_s=a_s, f_s=f_s).isel(replicate=0)
                done = pt["status"].values == "done"
                if not done.any():
                    continue
                pick = {k: pt[k].values[done] for k in ("n_jumps", "n_cycles_recorded",
                                                        "activity", "sigma", "stationary",
                                                        "amplitude_over_deflection", "gamma",
                                                        "atom_steps_per_second")}
                with warnings.catch_warnings(record=True) as few:
                    warnings.simplefilter("always", DEMWarning)
                    rate = between_beds(pick["n_jumps"] / pick["n_cycles_recorded"])
                    act = between_beds(pick["activity"])
                    sig = between_beds(pick["sigma"])
                flag = " (under 6 beds)" if few else ""
                points.append((float(a_s), float(f_s), float(np.mean(pick["gamma"])), act, sig))
                rows.append(
                    f"| {a_s:.2g} | {f_s:g} | {np.mean(pick['gamma']):.3f} | "
                    f"{np.mean(pick['amplitude_over_deflection']):.3g} | {done.sum()}{flag} | "
                    f"{rate.mean:.3f} +/- {rate.stderr:.3f} | {act.mean:.3g} +/- "
                    f"{act.stderr:.2g} | {sig.mean:.3g} +/- {sig.stderr:.2g} | "
                    f"{int(np.sum(pick['stationary'] == 0))} | "
                    f"{np.mean(pick['atom_steps_per_second']):.3g} |")
    # the design's pairs: 4x in frequency at equal a_s, and at equal Gamma (within 2 %)
    for i, (a1, f1, g1, act1, sig1) in enumerate(points):
        for a2, f2, g2, act2, sig2 in points[i + 1:]:
            same = "a_s" if a1 == a2 else "Gamma" if abs(g1 / g2 - 1) < 0.02 else None
            if same is None or f1 == f2:
                continue
            for name, x1, x2 in (("rms change", act1, act2), ("sigma", sig1, sig2)):
                z = (x2.mean - x1.mean) / np.hypot(x1.stderr, x2.stderr)
                rows.append(f"- equal {same}: {name} at ({a2:.2g} m, {f2:g} Hz) / ({a1:.2g} m, "
                            f"{f1:g} Hz) = {x2.mean / x1.mean:.3g}, z = {z:+.1f} (between-bed "
                            "errors)")
    return "\n".join(rows)


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "report3d":
        print(report3d([Path(a) for a in sys.argv[2:]]))
        sys.exit(0)
    if len(sys.argv) not in (3, 4) or sys.argv[1] not in ("run", "report"):
        sys.exit("usage: python examples/dem_scan.py run OUT [WORKERS] | report OUT | "
                 "report3d STORE...")
    if sys.argv[1] == "run":
        run(Path(sys.argv[2]), int(sys.argv[3]) if len(sys.argv) == 4 else 1)
    else:
        print(report(load(Path(sys.argv[2])), Path(sys.argv[2])))
