"""The probe on its torsion spring: the free period and damping in LAMMPS against 2 pi
sqrt(I/k) with I summed independently."""

from __future__ import annotations

import math

import numpy as np

from granex import dem

from .conftest import needs_lammps


def _zero_crossings(t, x):
    s = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))     # upward crossings
    return t[s] - x[s] * (t[s + 1] - t[s]) / (x[s + 1] - x[s])


@needs_lammps
def test_free_period_and_damping(bed):
    inertia = bed.probe_inertia
    k = inertia * (2 * math.pi * 50.0) ** 2
    zeta = 0.05
    probe = dem.TorsionProbe(inertia=inertia, stiffness=k,
                             damping=2 * zeta * math.sqrt(k * inertia))
    theta = dem.ringdown(bed, probe, omega0=1e-2, duration=0.1, sample_rate=20000.0)
    t, x = theta["time"].values, theta.values
    up = _zero_crossings(t, x)
    period = float(np.mean(np.diff(up)))
    damped = 2 * math.pi * math.sqrt(inertia / k) / math.sqrt(1 - zeta**2)
    np.testing.assert_allclose(period, damped, rtol=2e-3)
    # amplitude: theta = (omega0/omega_d) exp(-zeta omega_n t) sin(omega_d t)
    wn = math.sqrt(k / inertia)
    wd = wn * math.sqrt(1 - zeta**2)
    expect = 1e-2 / wd * np.exp(-zeta * wn * t) * np.sin(wd * t)
    np.testing.assert_allclose(x, expect, rtol=0, atol=2e-2 * 1e-2 / wd)


@needs_lammps
def test_torsion_probe_from_frequency(bed):
    p = dem.torsion_probe(bed, 40.0, 0.3)
    np.testing.assert_allclose(p.frequency, 40.0, rtol=1e-12)
    np.testing.assert_allclose(p.period, 1 / 40.0, rtol=1e-12)
    np.testing.assert_allclose(p.damping_ratio, 0.3, rtol=1e-12)
