"""The calibration C of ``granex reproduce``, measured as the paper measured it.

The paper relates the noise level to the relaxation time by ``1/|theta(f)|^2 = C tau_x``, with C
calibrated where the loss peak of the oscillator's susceptibility is in the window
(``omega_p tau_x = 1``). :func:`instrument_calibration` runs that experiment on the simulated
material: the torsion oscillator of :data:`OSCILLATOR` immersed in the shaken default material
(:meth:`granex.instrument.TorsionOscillator.in_shaken_medium`, the medium's tau the model's
tau_x(a_s, f_s)), driven at f_p, is scanned over a fixed grid of shaking amplitudes; the lock-in
loss factor locates the loss peak (Zener fit, with the (1 + Delta)^(-1/2) correction) and the
noise level at the reference frequency there gives C
(:func:`granex.instrument.simulated_calibration`). Nothing is chosen from the truth: the
amplitude grid is the plan's, the peak is found in the data.

The probe follows a step J of the medium's equilibrium by ``J Delta / (1 + Delta)``
(``Delta = k_g/K``). The synthetic series of :func:`granex.simulate.vibration` record the probe's
angle at frequencies well below its resonance, whose steps are the material's ``theta_f``; so
the medium's jump in the calibration run is ``theta_f (1 + Delta)/Delta``, and the C measured
applies to those series. The result is set next to the oscillator model's prediction
``C = omega_ref^2 (1 + Delta)^2 / (2 Delta^2 J^2)`` and the paper's ``2 pi 1500 mrad^-2 s``.

A scan whose fitted loss peak lies outside the scanned amplitudes gives an extrapolated C: the
record then says ``"used": False`` with a warning, and the synthetic experiment falls back on
the series' own jump calibration (``C_jump``; :func:`granex.workflows.synthetic.analyse_series`
without ``calibration``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from granex import instrument
from granex.analysis import PAPER_C, REFERENCE_FREQUENCY
from granex.model import ExtremeEventModel
from granex.workflows._support import quiet

__all__ = ["OSCILLATOR", "SCAN", "instrument_calibration"]

#: The simulated torsion oscillator: spring K [N m/rad], the medium's stiffness k_g
#: (Delta = k_g/K = 0.5), no intrinsic damping, a resonance of 30 Hz (inertia from K).
OSCILLATOR: dict[str, float] = {"stiffness": 0.05, "medium_stiffness": 0.025, "damping": 0.0,
                                "natural_frequency": 30.0}
#: The susceptibility scan: drive f_p [Hz], the torque as the static angle M0/K it gives in
#: units of the material's jump theta_f (so the lock-in's signal to the jumps' noise is the
#: same for every material: 8.75 gives M0 = 2e-5 N m for a jump of 46 urad), record length [s]
#: and sample rate [Hz] per amplitude, and the amplitude grid [m] (geometric).
SCAN: dict[str, Any] = {"drive_frequency": 0.05, "drive_in_jumps": 8.75, "duration": 4000.0,
                        "quick_duration": 2000.0, "sample_rate": 100.0,
                        "a_s": (3.4e-7, 8.6e-7), "n_amplitudes": 8}


def instrument_calibration(m: ExtremeEventModel, f_s: float, seed: Any, quick: bool = False
                           ) -> dict[str, Any]:
    """Measure C on the simulated material (a JSON-ready record; ``C`` in mrad^-2 s).

    Parameters
    ----------
    m : granex.model.ExtremeEventModel
        The material.
    f_s : float
        Shaking frequency of the scan [Hz].
    seed : int or SeedSequence
        Root of the scan's streams.
    quick : bool
        Shorter records.
    """
    K, kg = OSCILLATOR["stiffness"], OSCILLATOR["medium_stiffness"]
    delta = kg / K
    inertia = K / (2.0 * math.pi * OSCILLATOR["natural_frequency"]) ** 2
    a_s = np.geomspace(*SCAN["a_s"], SCAN["n_amplitudes"])
    medium_jump = float(m.theta_f) * (1.0 + delta) / delta
    torque = SCAN["drive_in_jumps"] * K * float(m.theta_f)
    res, warn = quiet(
        instrument.simulated_calibration, m, f_s, a_s, inertia=inertia, stiffness=K,
        medium_stiffness=kg, damping=OSCILLATOR["damping"],
        drive_frequency=SCAN["drive_frequency"], torque_amplitude=torque,
        duration=SCAN["quick_duration" if quick else "duration"],
        sample_rate=SCAN["sample_rate"], reference_frequency=REFERENCE_FREQUENCY, seed=seed,
        C_units="mrad^-2 s", jump=medium_jump)
    cal, pred = res.calibration, res.predicted
    used = bool(cal.peak_in_range and math.isfinite(cal.C) and cal.C > 0)
    if not used:
        warn = [*warn, (
            f"CalibrationRegimeWarning: the loss peak of the calibration scan was fitted at "
            f"a_s = {cal.amplitude_peak:.3g} m, outside the scanned {a_s[0]:.3g}..{a_s[-1]:.3g} m: "
            "its C is an extrapolation and is not used; the synthetic series are analysed with "
            "their own jump calibration (C_jump) instead; widen the scan (SCAN['a_s'])")]
    # The scan's level error is the spectral estimate's; a record made of N jumps scatters by a
    # further sqrt(kurtosis/N) = sqrt(3/N) (Gaussian jumps) in relative terms: N at the peak,
    # interpolated in ln a_s between the scan's records.
    n_peak = float(np.exp(np.interp(math.log(cal.amplitude_peak), np.log(a_s),
                                    np.log(np.maximum(res.n_jumps, 1)))))
    c_err = math.hypot(float(cal.C_stderr), float(cal.C) * math.sqrt(3.0 / n_peak))
    # what the observed steps alone would give: C = 2 pi^2 f_ref^2 / J_obs^2 (J in mrad)
    c_jump = 2.0 * math.pi**2 * REFERENCE_FREQUENCY**2 / (float(m.theta_f) * 1e3) ** 2
    return {
        "C": float(cal.C), "C_stderr": c_err, "used": used,
        "peak_in_range": bool(cal.peak_in_range), "C_stderr_spectral": float(cal.C_stderr),
        "n_jumps_at_peak": n_peak, "C_units": "mrad^-2 s",
        "C_predicted": float(pred.C), "C_jump": c_jump, "C_paper": float(PAPER_C),
        "reference_frequency": REFERENCE_FREQUENCY,
        "tau_peak": float(cal.tau_peak), "tau_peak_stderr": float(cal.tau_peak_stderr),
        "amplitude_peak": float(cal.amplitude_peak),
        "amplitude_peak_stderr": float(cal.amplitude_peak_stderr),
        "delta_fitted": float(cal.delta), "delta": delta,
        "oscillator": {**OSCILLATOR, "inertia": inertia, "medium_jump": medium_jump},
        "torque_amplitude": torque,
        "scan": {"f_s": float(f_s), "a_s": a_s.tolist(),
                 "tan_phi": res.tan_phi.tolist(), "tan_phi_stderr": res.tan_phi_stderr.tolist(),
                 "level": res.level.tolist(), "tau_true": res.tau_true.tolist(),
                 "n_jumps": res.n_jumps.tolist(),
                 **{k: v for k, v in SCAN.items() if k not in ("a_s",)}},
        "warnings": warn,
    }
