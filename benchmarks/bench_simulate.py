"""Benchmark of granex.simulate: ratios against baselines timed in the same process.

1. The event method for 1e7 samples against drawing 1e7 standard normals with numpy (the
   floor: one random number per sample). Target: at most 2x. Timed for the engine alone
   (``run_engine``: arrays out) and for ``vibration`` (the DataArray with its time axis), at a
   typical point (tau_x = 1 s at 113 Hz: one fracture per 113 samples) and, for disclosure, at
   rare and at very frequent fractures (the O(events) part then shows).
2. The event method against the per-cycle method at n = 1000 fluctuations per cycle, same
   simulated time: the speed-up (expected well above 100x).

Run: ``.venv/bin/python benchmarks/bench_simulate.py`` (``--quick`` for smaller sizes).
Timings are the best of several repeats (the machine is shared).
"""

from __future__ import annotations

import argparse
import math
import os

import numpy as np
from _timing import best_time, interleaved_best
from scipy import optimize, signal

from granex import model, simulate
from granex.simulate.engine import run_engine


def amplitude_for_tau(m: model.ExtremeEventModel, tau: float, f_s: float) -> float:
    return optimize.brentq(lambda a: m.log_tau(a, f_s) - math.log(tau), m.a0 * 1.0001,
                           1e3 * m.a0, xtol=1e-20, rtol=1e-13)


def bench_floor(n_samples: int, repeats: int) -> None:
    m = model.default_material()
    f_s = 113.0
    rng = np.random.default_rng(0)
    print(f"1. event method, {n_samples:.0e} samples, against {n_samples:.0e} standard normals")
    print(f"{'tau_x [s]':>10} {'events':>9} {'normals [s]':>12} {'engine [s]':>11} "
          f"{'ratio':>6} {'vibration [s]':>14} {'ratio':>6} {'cpu ratios':>12}")
    duration = n_samples / f_s
    for tau in (100.0, 1.0, 0.03):
        a_s = amplitude_for_tau(m, tau, f_s)
        engine = simulate.shaking_engine(m, a_s, f_s)
        (t_normal, t_engine, t_vib), (c_normal, c_engine, c_vib) = interleaved_best([
            lambda: rng.standard_normal(n_samples),
            lambda e=engine: run_engine(e, n_samples, 1),
            lambda a=a_s: simulate.vibration(m, a, f_s, duration, seed=1),
        ], repeats)
        events = simulate.vibration(m, a_s, f_s, duration, seed=1).attrs["n_fractures"]
        print(f"{tau:10.3g} {events:9d} {t_normal:12.4f} {t_engine:11.4f} "
              f"{t_engine / t_normal:6.2f} {t_vib:14.4f} {t_vib / t_normal:6.2f} "
              f"{c_engine / c_normal:6.2f} {c_vib / c_normal:5.2f}")
    print("   target: ratio <= 2 at the typical point (tau_x = 1 s); cpu ratios: engine, "
          "vibration by process_time")
    # issue 28's floor: the work no implementation of the engine avoids at the typical point,
    # the normal draws and the Ornstein-Uhlenbeck recursion y_k = a y_(k-1) + b z_k (scipy's
    # lfilter, a sequential C loop), against vibration and the draws alone, interleaved
    a_s = amplitude_for_tau(m, 1.0, f_s)
    engine = simulate.shaking_engine(m, a_s, f_s)
    a = engine.ou_decay

    def floor():
        z = rng.standard_normal(n_samples)
        return signal.lfilter([1.0], [1.0, -a], z)

    t_normal, t_floor, t_vib = interleaved_best([
        lambda: rng.standard_normal(n_samples), floor,
        lambda: simulate.vibration(m, a_s, f_s, duration, seed=1)], repeats)[0]
    print(f"   issue 28 (load average {os.getloadavg()[0]:.1f}, interleaved best of {repeats}): "
          f"vibration at tau_x = 1 s {t_vib / t_normal:.2f}x the draws (goal <= 1.5); the "
          f"floor, draws + OU recursion, {t_floor / t_normal:.2f}x; vibration / floor "
          f"{t_vib / t_floor:.2f}\n")


def bench_cycle(duration: float, repeats: int) -> None:
    f_s = 113.0
    m = model.ExtremeEventModel(a0=1e-8, theta_el=1e-4, theta_f=1e-3, n=1000)
    a_s = amplitude_for_tau(m, 1.0, f_s)
    cycles = int(duration * f_s)
    t_event = best_time(lambda: simulate.vibration(m, a_s, f_s, duration, seed=1), repeats)
    t_cycle = best_time(lambda: simulate.vibration(m, a_s, f_s, duration, seed=1,
                                                 method="cycle"), max(1, repeats // 2))
    ev = simulate.vibration(m, a_s, f_s, duration, seed=1).attrs["n_fractures"]
    cy = simulate.vibration(m, a_s, f_s, duration, seed=1, method="cycle").attrs["n_fractures"]
    print(f"2. event vs cycle method, n = 1000, {duration:g} s at {f_s:g} Hz ({cycles} cycles, "
          f"tau_x = 1 s)")
    print(f"   event: {t_event:.4f} s ({ev} fractures)   cycle: {t_cycle:.4f} s ({cy} fractures)")
    print(f"   speed-up: {t_cycle / t_event:.0f}x (expected well above 100x)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes, fewer repeats")
    args = parser.parse_args()
    if args.quick:
        bench_floor(10**6, 3)
        bench_cycle(60.0, 2)
    else:
        bench_floor(10**7, 7)
        bench_cycle(600.0, 3)


if __name__ == "__main__":
    main()
