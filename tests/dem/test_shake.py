"""Shaking: no flight below Gamma = 1, no drift without drive, the energy balance, the same
seed the same theta, attrs that granex.analysis reads, bad input.

The floor force depends on the settled bed, which is not bit-identical across machines (see
test_mpi), so its checks hold for every bed of the measured seed-to-seed scatter. Measured
over the conftest's bed with seeds 1-15 (PyPI LAMMPS wheel 2025.7.22), each shaken as below:
in the lab frame the probe, held in the lab, carries a bed-dependent share of the weight and
squeezes the grains against the moving floor: mean force / weight 0.41-1.63, min / mean
0-0.23 (one bed with a sample at zero force), the component at f_s of either sign. In the
container frame (the probe moves with the floor) the force is positive in every sample of
every bed (min / mean 0.18-0.70) and its component at f_s is the antiphase of the floor's
position that N = M (g + y_f'') predicts: sin coefficient / mean -0.12 to -0.63 in all 15
beds (4 to 186 standard errors of the sample noise from zero), amplitude / mean 0.22-0.63
(mean 0.43, standard deviation 0.10: below 0.9, about mean + 4 sd).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from granex import analysis, dem, units
from granex.dem import records
from granex.dem.shake import _envelope
from granex.errors import DEMWarning

from .conftest import needs_lammps

SHORT = dict(n_precondition=2, n_ramp=2, n_relax=1)


def _drive(bed, gamma=0.5, a_over_delta=100.0):
    a_s = a_over_delta * bed.contact_deflection
    return a_s, float(units.frequency(gamma, a_s, g=bed.g))


def _at_drive(force, f_s):
    """Least-squares (sin, cos) coefficients of force / its mean at f_s (least squares)."""
    t = force["time"].values
    x = np.column_stack([np.ones_like(t), np.sin(2 * np.pi * f_s * t),
                         np.cos(2 * np.pi * f_s * t)])
    c, *_ = np.linalg.lstsq(x, force.values / float(force.mean()), rcond=None)
    return float(c[1]), float(c[2])


def test_envelope_formula_against_numpy():
    knots = [(0.0, 0.0), (1.0, 0.0), (2.0, 3.0), (4.0, 3.0), (6.0, 1.0), (7.0, 1.0)]
    a, da = _envelope(knots)
    t = np.linspace(0, 9, 181)
    # the LAMMPS formula is also a Python expression of `time` ((x>y) is 0 or 1)
    got = np.array([eval(a, {"time": x}) for x in t])  # noqa: S307 - our own formula
    dgot = np.array([eval(da, {"time": x}) for x in t])  # noqa: S307
    kt, ka = zip(*knots, strict=True)
    np.testing.assert_allclose(got, np.interp(t, kt, ka), rtol=0, atol=1e-12)
    mid = t + 1e-6
    np.testing.assert_allclose(
        np.array([eval(da, {"time": x}) for x in mid]),  # noqa: S307
        (np.interp(mid + 1e-7, kt, ka) - np.interp(mid - 1e-7, kt, ka)) / 2e-7, atol=1e-5)
    assert dgot.shape == t.shape


@pytest.mark.slow
@needs_lammps
def test_shake_lab_frame_attrs_floor_force_energy(bed):
    a_s, f_s = _drive(bed)
    run = dem.shake_run(bed, a_s=a_s, f_s=f_s, n_cycles=12, samples_per_cycle=16, seed=1,
                        record_energy=True, **SHORT)
    th = run.theta
    assert th.dims == ("time",) and th.sizes["time"] == 12 * 16
    assert th.attrs["units"] == "rad"
    np.testing.assert_allclose(th.attrs["sample_rate"], 16 * f_s)
    np.testing.assert_allclose(np.diff(th["time"].values), 1 / (16 * f_s), rtol=1e-9)
    np.testing.assert_allclose(th.attrs["gamma"], 0.5, rtol=1e-12)
    for key in ("lammps_version", "steps_per_second", "atom_steps_per_second",
                "bed_packing_fraction", "bed_coordination", "bed_contact_deflection",
                "probe_frequency", "timestep", "frame", "seed"):
        assert key in th.attrs
    assert th.attrs["timestep"] <= bed.timestep
    # the floor force: contacts only push, and the bed presses on the floor on average; how
    # much depends on the bed (the module's docstring): no flight is tested in the container
    # frame
    assert run.floor_force.attrs["units"] == "N"
    assert np.all(np.isfinite(run.floor_force)) and run.floor_force.min() >= 0
    assert run.floor_force.mean() > 0
    # energy: work = changes + dissipation, dissipation >= 0 with friction and damping
    e = run.energy
    assert e.work > 0 and e.dissipated > 0
    assert e.dissipated <= e.work + abs(e.delta_gravity) + abs(e.delta_kinetic) \
        + abs(e.delta_spring) + abs(e.delta_elastic)
    # granex.analysis works on it unchanged, and so do the per-cycle records
    f, p = analysis.power_spectrum(th, th.attrs["sample_rate"])
    assert f.size >= 4 and np.all(np.isfinite(p)) and np.all(p > 0)
    rec = records.cycle_records(th)
    assert rec.sizes["cycle"] == 11 and np.all(rec["spread"] > 0)


@pytest.mark.slow
@needs_lammps
def test_no_drift_without_drive(bed):
    th = dem.shake(bed, a_s=0.0, f_s=500.0, n_cycles=10, samples_per_cycle=8, seed=2,
                   precondition_gamma=None, n_relax=0, n_ramp=1)
    drift = abs(float(th[-1] - th[0])) / 10
    assert drift < 1e-6
    assert th.attrs["floor_force_min"] > 0


@pytest.mark.slow
@needs_lammps
def test_container_frame_no_flight_and_same_seed_same_theta(bed):
    a_s, f_s = _drive(bed)
    kw = dict(a_s=a_s, f_s=f_s, n_cycles=6, frame="container", samples_per_cycle=8, seed=4,
              **SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DEMWarning)   # the re-settled bed is the same
        a = dem.shake_run(bed, **kw)
        b = dem.shake(bed, **kw)
    np.testing.assert_array_equal(a.theta.values, b.values)
    # no flight at Gamma = 0.5: the floor's normal force stays positive; it carries
    # M (g + y_f''), the antiphase of y_f = a sin(w t) (bounds: the module's docstring)
    assert a.floor_force.min() > 0
    sin, cos = _at_drive(a.floor_force, f_s)
    assert sin < 0 and math.hypot(sin, cos) < 0.9
    assert a.theta.attrs["frame"] == "container"


@pytest.mark.slow
@needs_lammps
def test_energy_balance_of_elastic_frictionless_grains():
    bed = dem.Bed(n_grains=60, width=8.0, probe_radius=2.0, seed=5, friction=0.0,
                  restitution=1.0, min_depth=2.0)
    a_s, f_s = _drive(bed, gamma=0.5, a_over_delta=50.0)
    run = dem.shake_run(bed, a_s=a_s, f_s=f_s, n_cycles=6, samples_per_cycle=8, seed=1,
                        record_energy=True, probe_damping_ratio=0.0, precondition_gamma=None,
                        n_relax=0, n_ramp=2)
    e = run.energy
    # the scale of the energy exchanged: the floor lifts the bed's weight by a_s each cycle
    weight = bed.state.mass[bed.state.kind == 1].sum() * bed.g
    scale = weight * a_s
    assert abs(e.dissipated) < 0.02 * scale
    assert math.isfinite(e.work)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"a_s": 1e-4, "f_s": 100.0}, r"Gamma = 4.02 >= 1.*allow_fluid"),
    ({"a_s": 1e-8, "f_s": 100.0, "frame": "moon"}, "frame must be one of"),
    ({"a_s": -1e-8, "f_s": 100.0}, "a_s must be >= 0"),
    ({"a_s": 1e-8, "f_s": 0.0}, "f_s must be > 0"),
    ({"a_s": 1e-8, "f_s": 100.0, "n_cycles": 0}, "n_cycles must be >= 1"),
    ({"a_s": 1e-8, "f_s": 100.0, "samples_per_cycle": 2}, "samples_per_cycle must be >= 4"),
    ({"a_s": 1e-8, "f_s": 100.0, "precondition_gamma": 1.5}, "precondition_gamma"),
    ({"a_s": 1e-8, "f_s": 100.0, "precondition_amplitude": 1e-4}, r"Gamma = 4.02 >= 1"),
    ({"a_s": 1e-8, "f_s": 100.0, "probe_torque": [(1e-9, 2000.0)]}, r"0 < f < 1600 Hz"),
    ({"a_s": 1e-8, "f_s": 100.0, "probe_torque": [(0.0, 10.0)]}, "M0 > 0"),
    ({"a_s": 1e-8, "f_s": 100.0, "probe_torque": [1e-9]}, "sequence of"),
])
def test_bad_shake_input(kwargs, match):
    bed = dem.Bed(n_grains=150, width=12.0)          # never settled: errors come first
    args = {"n_cycles": 5, **kwargs}
    with pytest.raises(ValueError, match=match):
        dem.shake(bed, **args)
    assert bed._state is None


def test_shake_needs_a_bed():
    with pytest.raises(ValueError, match="bed must be a granex.dem.Bed"):
        dem.shake("bed", a_s=1e-8, f_s=100.0, n_cycles=5)
