"""Seeded synthetic series with known truth for the analysis tests."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal


def make_brownian(n: int, D: float, sample_rate: float, seed: int, offset: float = 0.0):
    """A Gaussian random walk with MSD = 2 D t: increments N(0, 2 D / sample_rate)."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(0.0, np.sqrt(2.0 * D / sample_rate), n)
    return offset + np.cumsum(steps)


@pytest.fixture
def brownian():
    return make_brownian


def make_lab_record(
    duration: float,
    *,
    sample_rate: float = 1000.0,
    tau: float = 5.0,
    jump: float = 1e-3,
    f0: float = 40.0,
    q: float = 15.0,
    thermal: float = 7e-5,
    shaking: float | None = 113.0,
    line_amplitudes: tuple[float, ...] = (2e-4, 5e-5),
    drift: float = 1e-6,
    adc_step: float = 1e-6,
    gaps: int = 0,
    relax: float | None = None,
    seed: int = 0,
):
    """A torsion-oscillator record as a lab would take it, written without granex.

    - configuration angle: a compound-Poisson walk, jumps N(0, jump^2) [rad] at rate 1/tau
      [s^-1], at uniform random times;
    - the oscillator: an underdamped second-order system (resonance f0 [Hz], quality q, unit
      DC gain) driven by the walk as its moving equilibrium and by a white thermal torque
      (``thermal`` [rad] rms per sample of the equivalent angle), so the record shows a
      resonance, a ring-down after every jump and a flat floor below the resonance; the
      exact two-pole recursion with poles exp((-zeta omega0 +/- i omega_d) dt);
    - shaking lines at ``shaking`` [Hz] and its harmonics (amplitudes ``line_amplitudes``
      [rad], random phases) picked up by the sensor;
    - a linear drift [rad/s], ADC quantisation (step [rad]) and ``gaps`` NaN dropouts of
      0.5 to 3 s;
    - ``relax`` [s]: a bound probe instead of a free walk. The configuration angle relaxes
      back to 0 after each jump, ``c_k = e^{-dt/relax} c_{k-1} + J_k`` (an Ornstein-Uhlenbeck
      shot noise: S(t) saturates at ``jump^2 relax / tau``, the spectrum is a Lorentzian of
      corner ``1 / (2 pi relax)`` and 1/f^2 above it with the free walk's level).

    Returns ``(theta [rad] with NaN in the gaps, truth)``; truth holds D = jump^2/(2 tau),
    the level K2 = D/pi^2 (= the PSD at 1 Hz), tau, jump, and the realised jumps.
    """
    rng = np.random.default_rng(seed)
    n = int(round(duration * sample_rate))
    dt = 1.0 / sample_rate
    n_jumps = rng.poisson(duration / tau)
    times = rng.uniform(0.0, duration, n_jumps)
    sizes = rng.normal(0.0, jump, n_jumps)
    steps = np.zeros(n)
    np.add.at(steps, np.minimum((times * sample_rate).astype(np.int64) + 1, n - 1), sizes)
    if relax is None:
        c = np.cumsum(steps)
    else:
        decay = np.exp(-dt / relax)
        c = scipy.signal.lfilter([1.0], [1.0, -decay], steps)
    zeta = 1.0 / (2.0 * q)
    w0 = 2.0 * np.pi * f0
    wd = w0 * np.sqrt(1.0 - zeta**2)
    r = np.exp(-zeta * w0 * dt)
    a1, a2 = -2.0 * r * np.cos(wd * dt), r * r
    drive = c + thermal * rng.standard_normal(n)
    theta = scipy.signal.lfilter([1.0 + a1 + a2], [1.0, a1, a2], drive)
    t = np.arange(n) * dt
    if shaking is not None:
        for m, amp in enumerate(line_amplitudes, start=1):
            theta += amp * np.sin(2.0 * np.pi * m * shaking * t + rng.uniform(0, 2 * np.pi))
    theta += drift * t
    if adc_step:
        theta = np.round(theta / adc_step) * adc_step
    for _ in range(gaps):
        start = rng.integers(0, n - int(3 * sample_rate))
        theta[start : start + int(rng.uniform(0.5, 3.0) * sample_rate)] = np.nan
    D = jump**2 / (2.0 * tau)
    truth = {
        "D": D, "K2": D / np.pi**2, "tau": tau, "jump": jump, "n_jumps": int(n_jumps),
        "sum_j2": float(np.sum(sizes**2)), "f0": f0, "ring_down": q / (np.pi * f0),
        "corner": None if relax is None else 1.0 / (2.0 * np.pi * relax),
    }
    return theta, truth


@pytest.fixture
def lab_record():
    return make_lab_record


@pytest.fixture(scope="session")
def lab_record_module():
    return make_lab_record
