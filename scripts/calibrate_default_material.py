"""The default material's criterion, each mechanism's fit, and how little the fit pins down.

The criterion (granex.workflows.facts.material_criterion): the paper fits ONE curve
tau = A exp[B/(Upsilon - Upsilon0)^p] to all its shaking frequencies; a material follows it
when its rms deviation in ln tau is at most 0.1 (10 % on tau, an assumption: the paper gives no
error bars) at every frequency, inside the model's domain (tau >= 10 shaking cycles at every
frequency, Gamma <= 1) of the paper's Upsilon range. Frequencies: 113 Hz (stated by the EPL,
Fig. 1a) and 50, 200 Hz (an assumption: PRE 64's range, for Fig. 1b's "various frequencies").

For each attempt mechanism (one attempt per cycle with n = 3 fluctuations, a fixed attempt time
with n = 3, one attempt per cycle with fluctuations at a fixed rate) and parent (Gaussian,
stretched exponential) the exact model is refitted (scipy least squares in ln tau, several
starts) to all frequencies at once and to 113 Hz alone.
Then the degeneracy (granex.workflows.facts.degeneracy_profiles, as in granex reproduce's
report): the rms of the best fixed-attempt stretched-exponential fit with a0, n or beta held on
a grid; then PRE 64's collapse exponent of each named material.

Run: python scripts/calibrate_default_material.py   (about two minutes)
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.optimize import least_squares

from granex import evt, laws, model
from granex.workflows import facts

N = 3.0
THETA_EL = 1e-5  # rad; not identifiable from tau (only theta_f/theta_el enters)


def build(q: np.ndarray, mechanism: str, stretched: bool) -> model.ExtremeEventModel:
    """q = (ln sqrt(a0), ln c, ln t, beta), c = (theta_f/theta_el) sqrt(a0) (finite as a0 -> 0)."""
    u0, c, t = np.exp(q[:3])
    parent = evt.StretchedExponential(float(q[3])) if stretched else evt.Gaussian()
    kw = dict(a0=u0**2, theta_el=THETA_EL, theta_f=c / u0 * THETA_EL, parent=parent)
    if mechanism == "cycle":
        return model.ExtremeEventModel(n=N, coupling="fixed", attempt="cycle", **kw)
    if mechanism == "fixed":
        return model.ExtremeEventModel(n=N, coupling="fixed", attempt=float(t), **kw)
    return model.ExtremeEventModel(coupling="rate", rate=float(t), attempt="cycle", **kw)


def residuals(q, mechanism, stretched, u, y, freqs):
    m = build(q, mechanism, stretched)
    return np.concatenate([np.asarray(m.log_tau(u**2, f)) - y for f in freqs])


def refit(mechanism: str, stretched: bool, u, y, freqs) -> tuple[np.ndarray, list[float]]:
    """Best fit from several starts; returns (q, rms of ln tau per frequency)."""
    best = None
    t_starts = {"cycle": (1.0,), "fixed": (1e-3, 1e-2), "rate": (3e2, 3e3, 3e4)}[mechanism]
    t_bounds = {"cycle": (-1.0, 1.0), "fixed": (np.log(1e-7), 0.0),
                "rate": (np.log(1.01 * max(freqs)), np.log(1e9))}[mechanism]
    lb = [np.log(1e-8), np.log(1e-5), t_bounds[0], 0.3 if stretched else 2.0 - 1e-9]
    ub = [np.log(4.9e-4), 0.0, t_bounds[1], 4.0 if stretched else 2.0 + 1e-9]
    for u0 in (6e-5, 1.4e-4, 2.2e-4):
        for c in (1e-3, 3e-3):
            for t in t_starts:
                q0 = np.clip([np.log(u0), np.log(c), np.log(t), 1.1 if stretched else 2.0],
                             np.add(lb, 1e-9), np.subtract(ub, 1e-9))
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = least_squares(residuals, q0, bounds=(lb, ub),
                                      args=(mechanism, stretched, u, y, freqs))
                if best is None or r.cost < best.cost:
                    best = r
    res = residuals(best.x, mechanism, stretched, u, y, freqs).reshape(len(freqs), -1)
    return best.x, np.sqrt(np.mean(res**2, axis=1)).tolist()


def describe(q: np.ndarray, mechanism: str, stretched: bool) -> str:
    u0, c, t = np.exp(q[:3])
    if u0 < 1e-6:  # a0 < 1e-12 m runs to the bound: only c = ratio sqrt(a0) is fitted
        out = f"a0 -> 0 (runs to the fit's bound: not determined), c = {c:.4g} m^1/2"
    else:
        out = f"a0 = {u0**2 * 1e9:.3g} nm, theta_f/theta_el = {c / u0:.4g}"
    out += f", beta = {q[3]:.4g}" if stretched else ""
    out += {"cycle": "", "fixed": f", tau_0 = {t * 1e3:.4g} ms", "rate": f", rate = {t:.5g}/s"
            }[mechanism]
    return out


def main() -> None:
    freqs = facts.CRITERION_FREQUENCIES
    u = facts.criterion_domain(freqs)
    y = np.asarray(laws.vft_p(u, **laws.PAPER_FIG1B), dtype=float)
    print("Criterion: rms of ln tau against the paper's Fig. 1b law <= "
          f"{facts.CRITERION_RMS:g} (10 % on tau, an assumption) at every frequency of "
          f"{', '.join(f'{f:g}' for f in freqs)} Hz (stated by the paper: "
          f"{', '.join(f'{f:g}' for f in facts.CRITERION_STATED)} Hz; the others PRE 64's range, "
          f"an assumption), on Upsilon = {u[0]:.3g} .. {u[-1]:.3g} m^1/2 (tau >= "
          f"{facts.CRITERION_CYCLES:g} cycles at {min(freqs):g} Hz, {u.size} points)\n")
    print(f"{'parent, mechanism':50s} {'rms at ' + ' / '.join(f'{f:g}' for f in freqs) + ' Hz':28s}"
          f" {'113 Hz alone':13s} follows  best parameters (all frequencies)")
    for mechanism, label in (("cycle", "one attempt per cycle, n = 3"),
                             ("fixed", "fixed attempt time, n = 3"),
                             ("rate", "per cycle, fluctuations at a fixed rate")):
        for stretched in (False, True):
            q, rms = refit(mechanism, stretched, u, y, freqs)
            _, alone = refit(mechanism, stretched, u, y, (113.0,))
            name = ("stretched exp., " if stretched else "Gaussian, ") + label
            print(f"{name:50s} {' / '.join(f'{r:.2g}' for r in rms):28s} {alone[0]:<13.2g} "
                  f"{'yes' if max(rms) <= facts.CRITERION_RMS else 'no ':8s} "
                  + describe(q, mechanism, stretched))
    deg = facts.degeneracy_profiles()  # the same function granex reproduce reports
    print("\nDegeneracy (fixed attempt time, stretched exponential, every other parameter "
          "refitted): rms of ln tau")
    for name, p in deg["profiles"].items():
        print(f"  {name + (' [' + p['unit'] + ']' if p['unit'] else '') + ' held:':15s}"
              + ", ".join(f"{v:g}: {r:.2g}" for v, r in zip(p["values"], p["rms_ln_tau"],
                                                             strict=True)))
    print("  correlations of the free fit: "
          + "; ".join(f"{k} {r:+.3f}" for k, r in deg["free"]["correlations"].items()))
    print("  " + facts.degeneracy_sentence(deg))
    pre = facts.pre64_exponents()
    print(f"\nPRE 64's collapse exponent n (tau = h(Gamma^n/(2 pi f_s)), published "
          f"{pre['published'][0]:g}-{pre['published'][1]:g}):")
    for name, r in pre["materials"].items():
        print(f"  {name:18s} n = {r['n']:.3f}, collapse rms {r['rms_ln_tau']:.2g} "
              f"(at 0.5: {r['rms_at_published'][0]:.2g}, at 0.6: {r['rms_at_published'][1]:.2g})"
              + ("" if r["collapses"] else ": no collapse, n is no measurement"))
    print("  " + facts.criterion_sentences({}, pre)[0])
    print("\nnamed materials against the criterion:")
    for name, m in model.named_materials().items():
        c = facts.material_criterion(m)
        print(f"  {name:18s} rms " + " / ".join(f"{r:.2g}" for r in c["rms_ln_tau"])
              + f", follows: {c['follows']}")


if __name__ == "__main__":
    main()
