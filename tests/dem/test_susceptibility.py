"""dem.susceptibility: the probe alone on a Kelvin-Voigt spring and dashpot (grains deleted)
against the closed form chi = 1 / (k - I w^2 + i w eta); with grains, passivity (the bed adds
no negative loss); bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granex import dem

from .conftest import needs_lammps


@needs_lammps
def test_kelvin_voigt_stand_in_against_the_closed_form(bed3d):
    inertia = bed3d.probe_inertia
    k = inertia * (2 * math.pi * 100.0) ** 2
    eta = 2 * 0.3 * math.sqrt(k * inertia)
    f = np.array([30.0, 70.0, 100.0, 140.0, 300.0])      # through the resonance at 100 Hz
    chi = dem.susceptibility(bed3d, f, torque=1e-5 * k, probe_stiffness=k,
                             probe_damping_ratio=0.3, grains=False)
    w = 2 * np.pi * f
    expect = 1.0 / (k - inertia * w**2 + 1j * w * eta)
    assert chi.dims == ("frequency",) and np.iscomplexobj(chi.values)
    np.testing.assert_allclose(chi["frequency"], f)
    # no noise here: the lock-in's error is tiny and what is left is the time step's phase
    # error, omega dt / 2 < 2e-3 (dt <= 1/2000 of the probe's period; measured up to 1.2e-3
    # of |chi|, at the resonance)
    np.testing.assert_allclose(chi.values, expect, rtol=5e-3)
    assert np.all(chi.values.imag < 0)                    # lossy: Im chi < 0
    assert chi.attrs["probe_stiffness"] == k and chi.attrs["grains"] == 0


@pytest.mark.slow
@needs_lammps
def test_grains_add_stiffness_and_no_negative_loss(bed3d):
    kb = bed3d.torsional_stiffness
    chi = dem.susceptibility(bed3d, [200.0], torque=2 * kb * bed3d.torsion.angle, seed=1)
    inertia, c, k = (chi.attrs[a] for a in ("probe_inertia", "probe_damping",
                                            "probe_stiffness"))
    assert chi.attrs["probe_delta"] == pytest.approx(1.0)
    w = 2 * math.pi * 200.0
    k_grains = 1 / complex(chi.values[0]) - (k - inertia * w**2 + 1j * w * c)
    err = float(chi.chi_stderr[0]) / abs(complex(chi.values[0])) ** 2
    assert k_grains.real > 0                              # the bed stiffens the probe
    assert k_grains.imag > -3 * err                       # passivity: it dissipates


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"frequencies": [-1.0]}, "frequencies must be"),
    ({"frequencies": [10.0], "torque": 0.0}, "torque must be > 0"),
    ({"frequencies": [10.0], "n_periods": 10}, "n_periods must be >= 20"),
    ({"frequencies": [10.0], "probe_delta": None}, "probe_delta or probe_stiffness"),
])
def test_bad_susceptibility_input(kwargs, match):
    bed = dem.Bed(n_grains=400, seed=1, dimensions=3)
    args = {"torque": 1e-9, **kwargs}
    with pytest.raises(ValueError, match=match):
        dem.susceptibility(bed, **args)
    assert bed._state is None
