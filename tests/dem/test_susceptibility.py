"""dem.susceptibility: the probe alone on a Kelvin-Voigt spring and dashpot (grains deleted)
against the closed form chi = 1 / (k - I w^2 + i w eta); with grains, passivity (the bed adds
no negative loss); bad input."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from granex import dem
from granex.errors import DEMWarning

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
    ({"frequencies": [10.0], "a_s": 1e-6}, "a_s > 0 needs f_s"),
    ({"frequencies": [10.0], "f_s": 100.0}, "need a_s > 0"),
    ({"frequencies": [10.0], "n_ramp": 2}, "need a_s > 0"),
    ({"frequencies": [10.0, 100.0], "a_s": 1e-6, "f_s": 100.0}, "harmonic"),
    ({"frequencies": [10.0, 10.01], "a_s": 1e-6, "f_s": 100.0}, "cannot be told apart"),
    ({"frequencies": [10.0], "a_s": 1e-6, "f_s": 100.0, "n_cycles": 5}, "set by"),
])
def test_bad_susceptibility_input(kwargs, match):
    bed = dem.Bed(n_grains=400, seed=1, dimensions=3)
    args = {"torque": 1e-9, **kwargs}
    with pytest.raises(ValueError, match=match):
        dem.susceptibility(bed, **args)
    assert bed._state is None


@needs_lammps
def test_shaken_stand_in_against_the_closed_form(bed3d):
    """Under shaking, all lines in one run: with the grains deleted the floor's motion cannot
    reach the probe, so chi is the Kelvin-Voigt closed form again (the at-rest limit)."""
    inertia = bed3d.probe_inertia
    k = inertia * (2 * math.pi * 100.0) ** 2
    eta = 2 * 0.3 * math.sqrt(k * inertia)
    want = np.array([30.0, 70.0, 100.0, 130.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error", DEMWarning)
        run = dem.susceptibility(bed3d, want, torque=1e-5 * k, probe_stiffness=k,
                                 probe_damping_ratio=0.3, grains=False, a_s=1e-6, f_s=150.0,
                                 full_output=True)
    chi = run.chi
    f = chi["frequency"].values
    t_rec = chi.attrs["n_record_cycles"] / 150.0
    # each line moved to a whole number of periods in the record, by less than half a bin
    np.testing.assert_allclose(f * t_rec, np.rint(f * t_rec), atol=1e-9)
    assert np.all(np.abs(f - want) <= 0.5 / t_rec + 1e-9)
    assert chi.attrs["n_record_cycles"] >= 24 * 150.0 / 30.0
    w = 2 * np.pi * f
    expect = 1.0 / (k - inertia * w**2 + 1j * w * eta)
    np.testing.assert_allclose(chi.values, expect, rtol=5e-3)
    assert chi.attrs["a_s"] == 1e-6 and chi.attrs["gamma"] > 0
    # the lines subtracted, what is left is the release transient's tail: nothing
    assert float(np.std(run.noise.values)) < 1e-3 * 1e-5 * np.abs(expect).min() * k


@needs_lammps
def test_shaken_bed_dissipates():
    """With grains, under shaking (the reduced scan's bed at A = a_s/delta = 12, Gamma =
    0.07): the medium's part of chi^-1, Z = chi^-1 - (K - I w^2 + i w c), has Im Z > 0 at
    both probe frequencies (passivity: Im chi < 0, the sign a causal dissipative response
    has) and Re Z > 0 (the shaken bed still stiffens the probe); the record minus the lines,
    the bed's own noise, is finite and not zero."""
    shape = {"n_grains": 250, "width": 7.0, "dimensions": 3, "seed": 1}
    hertz = dem.Bed(**shape).normal_stiffness
    bed = dem.Bed(**shape, normal_stiffness=hertz / 100)    # examples/dem_calibration.py's
    kb = bed.torsional_stiffness
    f_s = 110.0
    run = dem.susceptibility(bed, [f_s * 3 / 16, f_s / 4], torque=2 * kb * bed.torsion.angle,
                             seed=1, a_s=12 * bed.contact_deflection, f_s=f_s, n_settle=2,
                             precondition_amplitude=1.3e-5, n_precondition=2, n_ramp=2,
                             full_output=True)
    chi = run.chi
    inertia, c, k = (chi.attrs[a] for a in ("probe_inertia", "probe_damping",
                                            "probe_stiffness"))
    w = 2 * np.pi * chi["frequency"].values
    z = 1 / chi.values - (k - inertia * w**2 + 1j * w * c)
    err = chi["chi_stderr"].values / np.abs(chi.values) ** 2
    assert np.all(z.imag > 3 * err), (z / kb, err / kb)
    assert np.all(z.real > 3 * err)
    assert np.all(np.isfinite(run.noise.values)) and float(np.std(run.noise.values)) > 0
