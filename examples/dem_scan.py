"""A worked DEM scan: amplitudes x two frequencies on one settled bed (granex.dem, LAMMPS).

Run ``python examples/dem_scan.py run OUT`` (one LAMMPS run per point, one after another, each
from the same settled bed; a point already in OUT is skipped), then
``python examples/dem_scan.py report OUT`` for the figure and the numbers (docs/dem.md).
Sized for about half an hour of one core: see docs/dem.md for what a full scan would cost.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

from granex import dem, fit, units
from granex.dem import compare, records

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
    return sorted(thetas, key=lambda t: (t.attrs["f_s"], t.attrs["a_s"]))


def summarize(thetas: list[xr.DataArray]) -> list[dict[str, float]]:
    """One row per point: amplitude, frequency, Gamma, spread, activity, jumps."""
    rows = []
    for th in thetas:
        rec = records.cycle_records(th, threshold=5.0)
        fixed = records.cycle_records(th, jump_angle=JUMP_ANGLE)
        n = rec.sizes["cycle"]
        change = rec["change"].values
        tail = compare.tail_shape(change - np.median(change))
        rows.append({
            "a_s": th.attrs["a_s"], "f_s": th.attrs["f_s"], "gamma": th.attrs["gamma"],
            "A": th.attrs["amplitude_over_deflection"], "n_cycles": n,
            "sigma": float(rec["spread"].mean()),
            "sigma_stderr": float(rec["spread"].std(ddof=1) / np.sqrt(n)),
            "activity": float(np.sqrt(np.mean((change - change.mean()) ** 2))),
            "n_jumps_relative": rec.attrs["n_jumps"], "n_jumps": fixed.attrs["n_jumps"],
            "kurtosis": tail.excess_kurtosis, "tail": tail.verdict,
            "drift": float(th.values[-1] - th.values[0]),
            "duration": n / th.attrs["f_s"],
            "atom_steps_per_second": th.attrs["atom_steps_per_second"],
        })
    return rows


def report(thetas: list[xr.DataArray], out: Path) -> str:
    """Figure (dem_scan.png in out) and the numbers as text."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = summarize(thetas)
    a = np.array([r["a_s"] for r in rows])
    f = np.array([r["f_s"] for r in rows])
    gam = np.array([r["gamma"] for r in rows])
    act = np.array([r["activity"] for r in rows])
    sig = np.array([r["sigma"] for r in rows])
    sig_e = np.array([r["sigma_stderr"] for r in rows])
    k = np.array([r["n_jumps"] for r in rows])
    dur = np.array([r["duration"] for r in rows])
    ncyc = np.array([r["n_cycles"] for r in rows])
    lines = ["| A = a_s/delta | a_s [m] | f_s [Hz] | Gamma | cycles | sigma [rad] | "
             "rms change/cycle [rad] | net drift [rad] | jumps > 20 urad | jumps > 5 sd | "
             "kurtosis of changes (tail) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['A']:.3g} | {r['a_s']:.3e} | {r['f_s']:g} | {r['gamma']:.3f} | "
                     f"{r['n_cycles']} | {r['sigma']:.3e} | {r['activity']:.3e} | "
                     f"{r['drift']:.2e} | {r['n_jumps']} | {r['n_jumps_relative']} | "
                     f"{r['kurtosis']:.3g} ({r['tail']}) |")
    text = ["\n".join(lines), ""]
    try:
        sl = compare.sigma_law(a, sig, sig_e)
        text.append(f"sigma^2 = c (a_s - a0): a0 = {sl.a0:.3e} +/- {sl.a0_stderr:.2e} m, "
                    f"c = {sl.slope:.3e} +/- {sl.slope_stderr:.2e} rad^2/m, "
                    f"chi2/dof = {sl.chisqr:.3g}/{sl.dof}")
    except ValueError as exc:
        sl = None
        text.append(f"sigma law: not fitted ({exc})")
    # the precursor test where jumps are many but not every cycle
    usable = [i for i, r in enumerate(rows) if 0 < r["n_jumps"] < r["n_cycles"] / 2]
    if usable:
        i = max(usable, key=lambda j: rows[j]["n_jumps"])
        rec = records.cycle_records(thetas[i], jump_angle=JUMP_ANGLE)
        try:
            jp = compare.jump_precursor(rec)
            text.append(f"jumps vs largest fluctuation (A = {rows[i]['A']:.3g}, f_s = "
                        f"{rows[i]['f_s']:g} Hz): AUC same cycle {jp.auc_same:.3f} (p = "
                        f"{jp.p_same:.2g}), previous cycle {jp.auc_previous:.3f} (p = "
                        f"{jp.p_previous:.2g}), {jp.n_jumps} jumps in {jp.n_cycles} cycles")
        except ValueError as exc:
            text.append(f"jump precursor: {exc}")
    # activity time: 1 / (f_s <dtheta^2>), error of ln from sqrt(2/n) of a mean square
    tau_act = 1.0 / (f * act**2)
    for name, tau, err in (("activity time 1/(f_s <dtheta^2>)", tau_act,
                            np.sqrt(2.0 / ncyc)),):
        for law in ("vft", "arrhenius"):
            try:
                res = fit.collapse(a, f, tau, sigma=err, law=law)
                text.append(f"collapse of the {name} ({law}): mu/lambda = "
                            f"{res.mu_over_lambda:.3g} +/- {res.mu_over_lambda_stderr:.2g} "
                            f"(0: a_s controls, 2: Gamma); rms ln-residual Upsilon "
                            f"{res.spread_upsilon:.3g}, Gamma {res.spread_gamma:.3g}; "
                            f"AICc(Gamma) - AICc(Upsilon) = {res.delta_aicc:.3g}")
                break
            except Exception as exc:  # noqa: BLE001 - report any failed fit, try the next law
                text.append(f"collapse of the {name} ({law}) failed: {exc}")
    for law in ("vft", "arrhenius"):
        try:
            res = compare.jump_rate_collapse(a, f, k, dur, law=law)
            text.append(f"collapse of the time between jumps > {JUMP_ANGLE:g} rad ({law}, "
                        f"{int((k > 0).sum())} points with jumps): mu/lambda = "
                        f"{res.mu_over_lambda:.3g} +/- "
                        f"{res.mu_over_lambda_stderr:.2g}; AICc(Gamma) - AICc(Upsilon) = "
                        f"{res.delta_aicc:.3g}")
            break
        except Exception as exc:  # noqa: BLE001 - report any failed fit, try the next law
            text.append(f"collapse of the jump times ({law}) failed: {exc}")

    fig, ax = plt.subplots(2, 3, figsize=(14, 8))
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    for fs, mk, col in zip(sorted(set(f)), ("o", "s", "^", "v"), colors, strict=False):
        s = f == fs
        o = np.argsort(a[s])
        lab = f"f_s = {fs:g} Hz"
        rate = np.where(k[s] > 0, k[s] / dur[s], np.nan)[o]
        up = 1.0 / dur[s][o]   # one jump in the run: points with none sit below this
        ax[0, 0].loglog(a[s][o], act[s][o], mk + "-", color=col, label=lab)
        ax[0, 1].loglog(gam[s][o], act[s][o], mk + "-", color=col, label=lab)
        ax[1, 0].loglog(a[s][o], rate, mk + "-", color=col, label=lab)
        ax[1, 0].loglog(a[s][o], up, ":", color=col, alpha=0.4)
        ax[1, 1].loglog(gam[s][o], rate, mk + "-", color=col, label=lab)
        ax[0, 2].errorbar(a[s][o], sig[s][o], yerr=sig_e[s][o], fmt=mk, color=col, label=lab)
        i = int(np.flatnonzero(s)[o][-1])
        th = thetas[i]
        ax[1, 2].plot(th["time"].values, 1e3 * (th.values - th.values[0]), color=col,
                      label=f"A = {rows[i]['A']:.3g}, {lab}")
    if sl is not None:
        xx = np.geomspace(max(sl.a0 * 1.01, a.min() / 2), a.max() * 1.5, 100)
        ax[0, 2].plot(xx, np.sqrt(sl.slope * (xx - sl.a0)), "k--",
                      label=f"sqrt(c (a_s - a0)), a0 = {sl.a0:.2e} m")
    ax[0, 2].set_xscale("log")
    ax[0, 2].set_yscale("log")
    ax[0, 0].set(xlabel="a_s [m]", ylabel="rms change of theta per cycle [rad]",
                 title="activity vs amplitude")
    ax[0, 1].set(xlabel="Gamma", ylabel="rms change of theta per cycle [rad]",
                 title="activity vs Gamma")
    ax[1, 0].set(xlabel="a_s [m]", ylabel="jumps per second",
                 title=f"jump rate (|change| > {JUMP_ANGLE:g} rad); dotted: 1 jump per run")
    ax[1, 1].set(xlabel="Gamma", ylabel="jumps per second", title="jump rate vs Gamma")
    ax[0, 2].set(xlabel="a_s [m]", ylabel="sigma [rad]",
                 title="intra-cycle spread sigma (reversible part removed)")
    ax[1, 2].set(xlabel="time [s]", ylabel="theta - theta(0) [mrad]",
                 title="theta(t) at the largest a_s")
    for x_ in ax.ravel():
        x_.legend(fontsize=7)
    fig.suptitle("granex.dem: 150 disks, probe 10 d deep, 1 mm glass, lab frame")
    fig.tight_layout()
    fig.savefig(out / "dem_scan.png", dpi=110)
    body = "\n".join(text)
    (out / "dem_scan.md").write_text(body + "\n")
    return body


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4) or sys.argv[1] not in ("run", "report"):
        sys.exit("usage: python examples/dem_scan.py run OUT [WORKERS] | report OUT")
    if sys.argv[1] == "run":
        run(Path(sys.argv[2]), int(sys.argv[3]) if len(sys.argv) == 4 else 1)
    else:
        print(report(load(Path(sys.argv[2])), Path(sys.argv[2])))
