"""Your own C: from a loss-peak scan to C to ``granex analyze --C``, on a simulated instrument.

granex's default C is the paper's (2 pi 1500 mrad^-2 s at 1 Hz): it belongs to D'Anna et al.'s
oscillator. This example calibrates another one, as a lab would, with granex's commands:

1. a frequency scan of chi at one state of the medium (tau_a), with 1 % errors: ``granex chi``
   fits the loss peak and gives tau_a;
2. a noise record at that same state: ``granex analyze`` gives its level |theta(1 Hz)|^2, and
   C = 1 / (tau_a level) (the paper's rule ``1/|theta(f)|^2 = C tau_x``);
3. a record at another state (tau_b): ``granex analyze --C C`` gives tau_x, compared with the
   instrument's truth tau_b.

Both the scan and the records come from the instrument model (granex.instrument: a torsion
spring with a Maxwell medium whose equilibrium jumps once per tau); its C is predicted
exactly, ``C = omega_ref^2 (1 + Delta)^2 / (2 Delta^2 J^2)`` (granex.instrument.predicted_C),
and C measured here is compared with it. Errors: C's combines the scan's tau and the
record's level; tau_x at state b combines its own level's and C's.

Run: ``python examples/worked_C.py`` (about a minute).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from granex import instrument, io

FS = 100.0  # [Hz] sample rate of the records (the resonance is near 24 Hz)
DURATION = 900.0  # [s]
JUMP = 1e-3  # [rad] rms jump of the medium's equilibrium


def oscillator(tau: float) -> instrument.TorsionOscillator:
    """The instrument with its medium at relaxation time tau [s] (one jump per tau)."""
    return instrument.TorsionOscillator(inertia=3.2e-6, stiffness=0.05, damping=2e-5,
                                        medium_stiffness=0.025, medium_tau=tau, jump=JUMP,
                                        jump_time=tau)


def granex(*args: str) -> None:
    """Run a granex command as a user does (its warnings go to stderr, shown)."""
    done = subprocess.run([sys.executable, "-m", "granex.cli", *args], capture_output=True,
                          text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"granex {' '.join(args)} failed:\n{done.stderr}")
    for line in done.stderr.splitlines():
        print(f"  ({line})")


def main() -> None:
    work = Path(tempfile.mkdtemp(prefix="granex-worked-C-"))
    tau_a, tau_b = 0.5, 2.0
    osc_a = oscillator(tau_a)

    # 1. the loss-peak scan at state a: chi over frequency with 1 % errors
    f = np.geomspace(0.03, 3.0, 24)
    chi = osc_a.susceptibility(f)
    rng = np.random.default_rng(20)
    err = 0.01 * np.abs(chi)
    noisy = chi + err * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    io.write_csv(work / "scan.csv", {"f [Hz]": f, "chi_real": noisy.real,
                                     "chi_imag": noisy.imag, "chi_err": err})
    granex("chi", str(work / "scan.csv"), "--out", str(work / "chi"))
    fit = json.loads((work / "chi" / "chi.json").read_text())
    print(f"loss-peak scan: tau_a = {fit['tau']:.4g} +- {fit['tau_stderr']:.2g} s "
          f"(truth {tau_a:g}), Delta = {fit['delta']:.3g}")

    # 2. the noise record at state a: its level at 1 Hz, hence C (in mrad^-2 s)
    rec_a = osc_a.simulate(DURATION, FS, seed=21)
    np.save(work / "record_a.npy", rec_a.values)
    granex("analyze", str(work / "record_a.npy"), "--sample-rate", f"{FS:g}Hz", "--C", "1",
           "--out", str(work / "a"))
    a = json.loads((work / "a" / "analysis.json").read_text())
    level_mrad = a["noise_level"] * 1e6  # rad^2/Hz -> mrad^2/Hz
    rel_level = a["noise_level_stderr"] / a["noise_level"]
    C = 1.0 / (fit["tau"] * level_mrad)
    rel_C = math.hypot(rel_level, fit["tau_stderr"] / fit["tau"])
    # the instrument's truth: omega_ref^2 (1 + Delta)^2 / (2 Delta^2 J^2) at f_ref = 1 Hz
    truth_C = instrument.predicted_C(osc_a, C_units="mrad^-2 s").C
    print(f"C = {C:.5g} +- {C * rel_C:.2g} mrad^-2 s (truth {truth_C:.5g}; the paper's "
          f"{2 * math.pi * 1500:.5g})")

    # 3. a record at state b, analysed with that C
    rec_b = oscillator(tau_b).simulate(DURATION, FS, seed=22)
    np.save(work / "record_b.npy", rec_b.values)
    granex("analyze", str(work / "record_b.npy"), "--sample-rate", f"{FS:g}Hz", "--C",
           f"{C!r}", "--out", str(work / "b"))
    b = json.loads((work / "b" / "analysis.json").read_text())
    rel_tau = math.hypot(b["tau_x_stderr"] / b["tau_x"], rel_C)
    print(f"tau_x = {b['tau_x']:.4g} +- {b['tau_x'] * rel_tau:.2g} s (truth {tau_b:g}; "
          f"C's error included)")
    print(f"(files in {work})")


if __name__ == "__main__":
    main()
