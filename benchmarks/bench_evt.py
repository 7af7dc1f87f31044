"""Cost of granex.evt.log_exceedance relative to scipy.special.log_ndtr on 1e6 points.

Prints, for the Gaussian and the stretched exponential, the best-of-repeats time of
``log_exceedance(x, n, parent)`` divided by the best-of-repeats time of ``log_ndtr(x)`` on the
same array, both timed in this process. Targets (issue 2): <= 3 for the Gaussian, <= 10 for the
stretched exponential.

Points (seeded): x uniform on [-5, 40] (bulk, moderate and far tail; the headline numbers,
checked against the targets) and on [-10, 1e3] (mostly the far tail; supplementary), n = 1e3.
Issue 28's rows (interleaved, best of repeats, on the same U[-5, 40] points): the Gaussian
against ``log_ndtr(x)`` (the peer; goal <= 1.5) and against ``log_ndtr(-|x|)`` (the floor: the
one tail evaluation log_exceedance cannot avoid); the stretched exponential beta = 0.5 against
``log(gammaincc(1/beta, (|x|/s)^beta))`` (its tail by scipy; goal <= 1.5).
Usage: python benchmarks/bench_evt.py [--size N] [--repeats R]
"""

from __future__ import annotations

import argparse
import os

import numpy as np
from _timing import best_time, best_times
from scipy import special

from granex import evt


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()

    rng = np.random.default_rng(20261214)
    n = 1e3
    cases = [("gaussian", evt.Gaussian(), 3.0)]
    cases += [(f"stretched_exponential beta={b:g}", evt.StretchedExponential(b), 10.0)
              for b in (0.3, 0.5, 1.5, 4.0)]

    # headline: the issue's targets, against log_ndtr on the same array
    x = rng.uniform(-5.0, 40.0, args.size)
    issue28(x, n, args.repeats)
    base = best_time(lambda: special.log_ndtr(x), args.repeats)
    print(f"x ~ U[-5, 40], n = {n:g}: scipy.special.log_ndtr(x) on {args.size:.0e} points "
          f"{base * 1e3:.1f} ms (best of {args.repeats})")
    for label, parent, target in cases:
        t = best_time(lambda p=parent: evt.log_exceedance(x, n, p), args.repeats)
        ratio = t / base
        verdict = "ok" if ratio <= target else "OVER TARGET"
        print(f"  log_exceedance {label:<34} {t * 1e3:8.1f} ms  ratio {ratio:5.2f} "
              f"(target <= {target:g}: {verdict})")

    # supplementary: mostly far tail. log_ndtr(x) is then its cheap branch (x > 0), so the
    # ratio against log_ndtr(-x), the tail that log_exceedance must evaluate, is shown too
    x = rng.uniform(-10.0, 1e3, args.size)
    base = best_time(lambda: special.log_ndtr(x), args.repeats)
    tail = best_time(lambda: special.log_ndtr(-x), args.repeats)
    print(f"x ~ U[-10, 1e3], n = {n:g}: log_ndtr(x) {base * 1e3:.1f} ms, log_ndtr(-x) "
          f"{tail * 1e3:.1f} ms")
    for label, parent, _ in cases:
        t = best_time(lambda p=parent: evt.log_exceedance(x, n, p), args.repeats)
        print(f"  log_exceedance {label:<34} {t * 1e3:8.1f} ms  ratio {t / base:5.2f} "
              f"vs log_ndtr(x), {t / tail:5.2f} vs log_ndtr(-x)")


def issue28(x: np.ndarray, n: float, repeats: int) -> None:
    """The issue-28 rows: each ratio from times taken in turns (round-robin)."""
    print(f"issue 28 (load average {os.getloadavg()[0]:.1f}; {x.size:.0e} points U[-5, 40], "
          f"n = {n:g}, interleaved best of {repeats}):")
    g = evt.Gaussian()
    ax = -np.abs(x)
    t_g, t_peer, t_floor = best_times([lambda: evt.log_exceedance(x, n, g),
                                       lambda: special.log_ndtr(x),
                                       lambda: special.log_ndtr(ax)], repeats)
    print(f"  gaussian {t_g * 1e3:6.1f} ms / log_ndtr(x) {t_peer * 1e3:6.1f} ms = "
          f"{t_g / t_peer:4.2f}x (goal <= 1.5); / log_ndtr(-|x|) {t_floor * 1e3:6.1f} ms = "
          f"{t_g / t_floor:4.2f}x")
    se = evt.StretchedExponential(0.5)
    z = (np.abs(x) / se.scale) ** se.beta
    t_s, t_q = best_times([lambda: evt.log_exceedance(x, n, se),
                           lambda: np.log(special.gammaincc(1.0 / se.beta, z))], repeats)
    print(f"  stretched beta=0.5 {t_s * 1e3:6.1f} ms / log(gammaincc) {t_q * 1e3:6.1f} ms = "
          f"{t_s / t_q:4.2f}x (goal <= 1.5)")


if __name__ == "__main__":
    main()
