"""Regenerate the example inputs shipped in src/granex/data/ (seeded: same files every run).

    python scripts/make_examples.py

- example_series.csv: a synthetic torsion-oscillator series theta(t) (columns time [s],
  theta_mrad [mrad]) of the paper material (granex.model.paper_material, named so in the
  file) shaken at 113 Hz, a_s = 0.64 um, sampled every 10th cycle (11.3 Hz) for about 6
  minutes (granex.simulate.vibration, event method), in granex's own CSV format: its header
  states the jump, the calibration ``granex analyze`` then uses (and says so).
- example_tau.csv: relaxation times tau_x of the paper material at 30, 60 and 113 Hz with 5 %
  log-normal scatter (columns a_s [m], f_s [Hz], tau [s], tau_err [s]), for ``granex fit``
  (one attempt per cycle: the collapse's kappa comes out near 1).
- example_material.toml: the paper material and a shaking condition, for ``granex simulate``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from granex import io, model, simulate
from granex.workflows.simulate_file import CSV_ATTRIBUTE_UNITS

DATA = Path(__file__).resolve().parents[1] / "src" / "granex" / "data"
SEED = 20030101


#: How the files name their material (explicitly: the default material may change).
MATERIAL_NAME = ("the paper material (granex.model.paper_material: Gaussian fluctuations, one "
                 "attempt per shaking cycle)")


def make_series(m: model.ExtremeEventModel) -> str:
    """The series in granex's own CSV format (as ``granex simulate -o x.csv`` writes it): its
    header states the material and the jump, which ``granex analyze`` uses as calibration."""
    f_s, a_s = 113.0, 0.64e-6
    theta = simulate.vibration(m, a_s, f_s, duration=4000 / 11.3, sample_rate=11.3, seed=SEED)
    comments: dict[str, object] = {
        "granex": f"make_examples (scripts/make_examples.py, seed {SEED}); column theta_mrad "
                  "in mrad, time in s; the metadata below in SI units as marked (angles in "
                  "rad)",
        "material": MATERIAL_NAME,
    }
    comments.update({k: (f"{float(v)!r} {CSV_ATTRIBUTE_UNITS[k]}"
                         if k in CSV_ATTRIBUTE_UNITS and isinstance(v, (int, float)) else v)
                     for k, v in sorted(theta.attrs.items())
                     if isinstance(v, (int, float, str)) and k not in ("units", "long_name")})
    lines = [f"# {k}: {v}" for k, v in comments.items()] + ["time,theta_mrad"]
    t = theta["time"].values
    lines += [f"{ti:.6f},{th * 1e3:.6f}" for ti, th in zip(t, theta.values, strict=True)]
    return "\n".join(lines) + "\n"


def make_tau(m: model.ExtremeEventModel) -> str:
    rng = np.random.default_rng(SEED + 1)
    rel = 0.05
    lines = [
        f"# Relaxation times of {MATERIAL_NAME}, exact model, with",
        f"# 5 % log-normal scatter (scripts/make_examples.py, seed {SEED + 1}); tau_err = 5 % of "
        "tau; one attempt per cycle: tau ~ 1/f_s at fixed a_s (kappa = 1).",
        "a_s,f_s,tau,tau_err",
    ]
    for f_s in (30.0, 60.0, 113.0):
        for upsilon in np.linspace(5.6e-4, 1.0e-3, 7):
            a_s = float(upsilon**2)
            tau = float(m.tau(a_s, f_s)) * math.exp(rel * rng.standard_normal())
            lines.append(f"{a_s:.6e},{f_s:g},{tau:.6e},{rel * tau:.6e}")
    return "\n".join(lines) + "\n"


def make_material(m: model.ExtremeEventModel) -> str:
    return (
        "# granex material file (granex simulate --material FILE; granex model --material "
        "FILE)\n"
        "# Unit strings are accepted: 18.8nm, 0.05mrad, 113Hz, 10min.\n"
        "# This is granex.model.paper_material(), the paper's own reading (Gaussian fluctuations, "
        "one\n# attempt per shaking cycle); keys left out take granex.model.default_material()'s "
        "values.\n"
        "[material]\n"
        f'a0 = "{m.a0 * 1e9:.6g}nm"\n'
        f'theta_el = "{m.theta_el * 1e3:.6g}mrad"\n'
        f'theta_f = "{m.theta_f * 1e3:.6g}mrad"\n'
        f"n = {int(m.n)}\n"
        'parent = "gaussian"\n'
        'coupling = "fixed"\n'
        f'attempt = "{m.attempt}"\n'
        "\n[shaking]\n"
        'amplitude = "0.64um"\n'
        'frequency = "113Hz"\n'
        'duration = "2min"\n'
        "seed = 1\n"
    )


def main() -> None:
    m = model.paper_material()  # the per-cycle Gaussian reading (granex 0.1's default)
    # all three files are replaced together, or none (a failure leaves the old set)
    with io.staged_outputs() as stage:
        io.write_text(stage.path(DATA / "example_series.csv"), make_series(m))
        io.write_text(stage.path(DATA / "example_tau.csv"), make_tau(m))
        io.write_text(stage.path(DATA / "example_material.toml"), make_material(m))


if __name__ == "__main__":
    main()
