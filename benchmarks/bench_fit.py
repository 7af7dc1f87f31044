"""Cost of granex.fit against baselines timed in the same process.

Run: ``.venv/bin/python benchmarks/bench_fit.py [--repeats 5]``

Prints, on 40 points of the paper's VFT-p curve with 5 % noise:

- ``fit_law(u, tau, "vft_p", profile=False)`` (automatic start: exact linear profiling on a
  grid, then refinement) over ``lmfit.Model.fit`` of the same ln-tau model started from the
  true parameters (the best a hand-tuned p0 can do), and over a bare
  ``scipy.optimize.least_squares`` from the true parameters;
- the profile-likelihood intervals (``profile=True``) over the plain fit;
- ``fit_law(u, tau, "vft")`` with and without its profile intervals, and ``compare_laws`` of
  its four default laws, on 30 points, over ``scipy.optimize.curve_fit`` from a rough start
  (the same optimum, checked) (issue 28);
- one evaluation of the exact ``model`` law (beta = 2 and 1.5) over the closed-form
  ``sqrt_vft`` on the same points, and a ``fit_model`` over a ``fit_law("sqrt_vft")``.

Times are the best of the repeats; the machine is shared, so read the ratios, not the seconds.
"""

from __future__ import annotations

import argparse
import os

import lmfit
import numpy as np
from _timing import best_time, best_times
from scipy import optimize

from granex import fit, laws


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    r = args.repeats
    rng = np.random.default_rng(0)
    u = np.geomspace(4e-4, 2e-3, 40)
    p = dict(laws.PAPER_FIG1B)
    y = laws.vft_p(u, **p) + 0.05 * rng.standard_normal(u.size)
    tau = np.exp(y)

    def ln_vft_p(x, A, B, upsilon0, p):
        return np.log(A) + B / (x - upsilon0) ** p

    lm = lmfit.Model(ln_vft_p)
    pars = lm.make_params(**p)
    pars["A"].min = 0
    pars["upsilon0"].max = u.min() * 0.999

    def scipy_fit():
        x0 = np.array([np.log(p["A"]), p["B"], p["upsilon0"], p["p"]])
        optimize.least_squares(lambda z: z[0] + z[1] / (u - z[2]) ** z[3] - y,
                               x0, x_scale="jac")

    t_granex = best_time(lambda: fit.fit_law(u, tau, "vft_p", profile=False), r)
    t_lmfit = best_time(lambda: lm.fit(y, pars, x=u), r)
    t_scipy = best_time(scipy_fit, r)
    t_prof = best_time(lambda: fit.fit_law(u, tau, "vft_p"), r)
    print(f"fit_law vft_p (auto start) / lmfit from the truth:       {t_granex / t_lmfit:8.2f}")
    print(f"fit_law vft_p (auto start) / least_squares from truth:   {t_granex / t_scipy:8.2f}")
    print(f"fit_law with profile intervals / without:                {t_prof / t_granex:8.2f}")

    # issue 28: 30 points, the laws of compare_laws against curve_fit from a rough start
    u30 = np.geomspace(4e-4, 2e-3, 30)
    y30 = laws.vft_p(u30, **p) + 0.05 * rng.standard_normal(u30.size)
    t30 = np.exp(y30)
    rough = {"vft": (np.log(1e-3), 0.01, 1e-4), "vft_p": (np.log(1e-3), 0.01, 1e-4, 1.0),
             "arrhenius": (np.log(1e-3), 0.01), "sqrt_vft": (np.log(1e-3), 0.01, 1e-4)}
    models = {"vft": lambda x, la, b, u0: la + b / (x - u0),
              "vft_p": lambda x, la, b, u0, q: la + b / np.abs(x - u0) ** q,
              "arrhenius": lambda x, la, b: la + b / x,
              "sqrt_vft": lambda x, la, b, u0: la + b / np.sqrt(np.abs(x * x - u0 * u0))}

    def curve_fit(name):
        return optimize.curve_fit(models[name], u30, y30, p0=rough[name])[0]

    for name in ("vft", "sqrt_vft"):   # the same optimum, or the comparison means nothing
        got = fit.fit_law(u30, t30, name, profile=False)
        ref = curve_fit(name)
        assert np.isclose(got.params["upsilon0"], ref[2], rtol=1e-5), (name, got.params, ref)
    t_law, t_cf, t_law_prof = best_times(
        [lambda: fit.fit_law(u30, t30, "vft", profile=False), lambda: curve_fit("vft"),
         lambda: fit.fit_law(u30, t30, "vft")], 3 * r)
    t_cmp, t_cf4 = best_times([lambda: fit.compare_laws(u30, t30),
                               lambda: [curve_fit(k) for k in models]], 3 * r)
    print(f"fit_law vft, 30 points, profile=False / curve_fit:       {t_law / t_cf:8.2f}"
          "   (goal <= 5)")
    print(f"fit_law vft, 30 points, profile intervals / curve_fit:   {t_law_prof / t_cf:8.2f}"
          "   (goal <= 20)")
    print(f"compare_laws, 4 laws, 30 points / 4 x curve_fit:         {t_cmp / t_cf4:8.2f}"
          "   (goal <= 10)")
    print(f"(absolute: fit_law vft {1e3 * t_law:.2f} ms, curve_fit {1e3 * t_cf:.2f} ms, "
          f"compare_laws {1e3 * t_cmp:.1f} ms, 4 curve_fit {1e3 * t_cf4:.2f} ms)")
    # what bounds compare_laws: its vft_p fit, two 2-D least-squares searches of (upsilon0, p)
    # with (ln A, B) projected out, from the grid's best node and the other half's
    t_p, t_cmp2 = best_times([lambda: fit.fit_law(u30, t30, "vft_p", profile=False),
                              lambda: fit.compare_laws(u30, t30)], 3 * r)
    print(f"   its vft_p fit alone: {1e3 * t_p:.1f} ms = {t_p / t_cmp2:.2f} of compare_laws, "
          f"{t_p / t_cf4:.1f}x the 4 curve_fit (load average {os.getloadavg()[0]:.1f})")

    many = np.tile(u, 25)
    t_sqrt = best_time(lambda: laws.sqrt_vft(many, A=6.5e-4, B=0.004, upsilon0=1.37e-4), 20 * r)
    for beta in (2.0, 1.5):
        t_m = best_time(lambda b=beta: laws.model_law(many, A=6.5e-4, B=0.004, upsilon0=1.37e-4,
                                                  beta=b), 20 * r)
        print(f"model law (beta = {beta}) / sqrt_vft closed form, 1000 points: "
              f"{t_m / t_sqrt:8.2f}")
    ym = laws.model_law(u, A=6.5e-4, B=0.004, upsilon0=1.37e-4) + 0.05 * rng.standard_normal(u.size)
    t_fm = best_time(lambda: fit.fit_model(u, np.exp(ym), profile=False), r)
    t_fs = best_time(lambda: fit.fit_law(u, np.exp(ym), "sqrt_vft", profile=False), r)
    print(f"fit_model (Gaussian) / fit_law sqrt_vft:                 {t_fm / t_fs:8.2f}")
    print(f"(absolute, best of {r}: fit_law vft_p {1e3 * t_granex:.1f} ms, lmfit "
          f"{1e3 * t_lmfit:.1f} ms, fit_model {1e3 * t_fm:.1f} ms)")


if __name__ == "__main__":
    main()
