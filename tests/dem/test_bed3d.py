"""The 3-D bed (spheres around a vertical cylinder): packing against published ranges for
frictional spheres, overlaps, the contact geometry against brute force, the probe's free
period, no drift without drive, no flight below Gamma = 1, energy balance, bad input, and the
probe's static torque response against the bed's torsional stiffness measured by another
protocol."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granex import dem, units
from granex.dem.bed import GRAIN, PROBE
from granex.dem.contacts import find_contacts, surface_height, volume_fraction

from .conftest import needs_lammps

SHORT = dict(n_precondition=2, n_ramp=2, n_relax=1)


def test_find_contacts_of_spheres_against_a_loop():
    rng = np.random.default_rng(2)
    width = 6.0
    xyz = np.column_stack([rng.uniform(0, width, (200, 2)), rng.uniform(0, 5, 200)])
    r = rng.uniform(0.4, 0.6, 200)
    c = find_contacts(xyz, r, width)
    pairs = []
    for i in range(200):
        for j in range(i + 1, 200):
            d = xyz[j] - xyz[i]
            d[:2] -= width * np.round(d[:2] / width)
            ov = r[i] + r[j] - math.sqrt(float(d @ d))
            if ov > 0:
                pairs.append((i, j, ov, xyz[i, 2] + d[2] * (r[i] - ov / 2) / (r[i] + r[j] - ov)))
    assert len(pairs) == c.i.size > 50
    np.testing.assert_array_equal(c.i, [p[0] for p in pairs])
    np.testing.assert_array_equal(c.j, [p[1] for p in pairs])
    np.testing.assert_allclose(c.overlap, [p[2] for p in pairs], rtol=1e-12)
    np.testing.assert_allclose(c.midpoint_height, [p[3] for p in pairs], rtol=1e-12)


def test_volume_fraction_and_surface_of_known_spheres():
    # a sphere of radius 1 in a 6 x 6 x 4 slab, another across the periodic corner: 2 (4/3 pi)
    xyz = np.array([[3.0, 3.0, 2.0], [0.1, 5.9, 2.0]])
    r = np.ones(2)
    phi = volume_fraction(xyz, r, 6.0, (0.0, 4.0), resolution=120)
    np.testing.assert_allclose(phi, 2 * 4 / 3 * math.pi / 144, rtol=5e-3)
    # the first sphere inside the excluded cylinder (radius 1 above z = 0)
    phi1 = volume_fraction(xyz, r, 6.0, (0.0, 4.0), exclude=(3.0, 3.0, 1.0, 0.0),
                           resolution=120)
    np.testing.assert_allclose(phi1, 4 / 3 * math.pi / (144 - 4 * math.pi), rtol=5e-3)
    np.testing.assert_allclose(surface_height(xyz, r, 6.0, 3.0), 3.0)


@needs_lammps
def test_settled_3d_bed_is_a_frictional_sphere_packing(bed3d):
    b = bed3d
    d = b.grain_diameter
    # frictional spheres: random loose packing 0.536 (mu -> inf) to random close 0.634
    # (mu = 0), coordination of the non-rattlers 4 to 6 (Song, Wang & Makse, Nature 453, 629
    # (2008), fig. 3; mu = 0.5 lies in between: Silbert et al., PRE 65, 031304 (2002))
    assert 0.536 < b.packing_fraction < 0.64
    assert 4.0 <= b.coordination <= 6.0
    assert b.rattler_fraction < 0.25
    assert b.max_overlap < 5e-3 * d          # contacts 100x softer than glass: ~1e-3 d
    assert b.depth >= b.min_depth - 1.0
    assert b.image_clearance == pytest.approx(5.0)
    # no grain inside the cylinder
    s = b.state
    cx, cy = b.probe_center
    g = (s.kind == GRAIN) & (s.xy[:, 2] > b.probe_bottom_height)
    assert np.all(np.hypot(s.xy[g, 0] - cx, s.xy[g, 1] - cy) > (b.probe_radius - 0.5) * d)
    # the deflection: a contact at half the immersion depth carries about the weight of a
    # column d^2 across above it, m g phi (6/pi) depth/2; delta ~ F/k_n within a factor 3
    est = b.grain_mass * b.g * b.packing_fraction * 6 / math.pi * b.depth / 2
    est /= b.normal_stiffness
    assert est / 3 < b.contact_deflection < 3 * est


@needs_lammps
def test_3d_probe_free_period(bed3d):
    s = bed3d.state
    p = s.kind == PROBE
    cx, cy = bed3d.probe_center
    inertia = float(np.sum(s.mass[p] * ((s.xy[p, 0] - cx) ** 2 + (s.xy[p, 1] - cy) ** 2
                                         + 0.4 * s.radius[p] ** 2)))
    k = inertia * (2 * math.pi * 80.0) ** 2
    zeta = 0.05
    probe = dem.TorsionProbe(inertia=inertia, stiffness=k,
                             damping=2 * zeta * math.sqrt(k * inertia))
    theta = dem.ringdown(bed3d, probe, omega0=1e-2, duration=0.08, sample_rate=20000.0)
    t, x = theta["time"].values, theta.values
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    crossings = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    period = float(np.mean(np.diff(crossings)))
    np.testing.assert_allclose(period, 2 * math.pi * math.sqrt(inertia / k)
                               / math.sqrt(1 - zeta**2), rtol=2e-3)


@needs_lammps
def test_static_torque_against_the_measured_torsional_stiffness(bed3d):
    # displacement-controlled (held probe turned by +-theta0) against force-controlled (free
    # probe on a spring K = k_bed, Delta = 1, under +-T): theta = T / (K + k_bed) if the bed is
    # a linear spring. Measured on 400-grain beds of seeds 1-3: ratios 1.01-1.16 (the free
    # probe lets the grains creep a little more), so 25 % bounds a linear bed
    ts = bed3d.torsion
    kb = bed3d.torsional_stiffness
    assert kb > 0 and ts.angle > 0
    assert kb == pytest.approx(ts.stiffness)
    torque = 2.0 * kb * ts.angle
    r = dem.static_response(bed3d, torque=torque, spring_stiffness=kb)
    expect = torque / (2.0 * kb)
    assert r.angle / expect == pytest.approx(1.0, abs=0.25)
    assert r.angle_spread < 0.1 * expect            # it settled


def _drive(bed, gamma=0.5, a_over_delta=100.0):
    a_s = a_over_delta * bed.contact_deflection
    return a_s, float(units.frequency(gamma, a_s, g=bed.g))


@pytest.mark.slow
@needs_lammps
def test_3d_no_drift_without_drive(bed3d):
    th = dem.shake(bed3d, a_s=0.0, f_s=100.0, n_cycles=10, samples_per_cycle=8, seed=2,
                   precondition_gamma=None, n_relax=0, n_ramp=1)
    assert abs(float(th[-1] - th[0])) / 10 < 1e-6
    assert th.attrs["floor_force_min"] > 0
    assert th.attrs["probe_delta"] == pytest.approx(1.0)      # the 3-D default: Delta = 1


@pytest.mark.slow
@needs_lammps
def test_3d_no_flight_below_gamma_one_and_dissipation(bed3d):
    a_s, f_s = _drive(bed3d)
    for frame in ("container", "lab"):
        run = dem.shake_run(bed3d, a_s=a_s, f_s=f_s, n_cycles=6, frame=frame,
                            samples_per_cycle=16, seed=4, record_energy=True, **SHORT)
        # the floor carries the bed in every sample (no flight at Gamma = 0.5)
        assert float(run.floor_force.min()) > 0
        assert run.energy.work > 0 and run.energy.dissipated > 0
        assert run.theta.attrs["bed_dimensions"] == 3


@pytest.mark.slow
@needs_lammps
def test_3d_energy_balance_of_elastic_frictionless_spheres():
    bed = dem.Bed(n_grains=150, seed=5, dimensions=3, width=6.0, friction=0.0,
                  restitution=1.0, min_depth=1.5, normal_stiffness=200.0)
    a_s, f_s = _drive(bed, gamma=0.5, a_over_delta=50.0)
    run = dem.shake_run(bed, a_s=a_s, f_s=f_s, n_cycles=6, samples_per_cycle=8, seed=1,
                        record_energy=True, probe_damping_ratio=0.0, precondition_gamma=None,
                        n_relax=0, n_ramp=2)
    weight = bed.state.mass[bed.state.kind == GRAIN].sum() * bed.g
    assert abs(run.energy.dissipated) < 0.02 * weight * a_s
    assert math.isfinite(run.energy.work)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"n_grains": 400, "dimensions": 4}, "dimensions must be 2"),
    ({"n_grains": 400, "dimensions": 3, "width": 4.0}, "larger than the box"),
    ({"n_grains": 60, "dimensions": 3}, "too few grains to immerse the probe"),
    ({"n_grains": 400, "dimensions": 3, "probe_bottom": 0.5}, "probe_bottom must be >= 1"),
    ({"n_grains": 400, "dimensions": 3, "probe_radius": 0.5}, "probe_radius must be >= 1"),
    ({"n_grains": 400, "dimensions": 3, "restitution": 0.0}, "restitution must be > 0"),
])
def test_bad_3d_bed_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        dem.Bed(**kwargs)


def test_3d_bed_plan_and_probe_options_refused_before_simulating():
    b = dem.Bed(n_grains=400, seed=1, dimensions=3)
    assert isinstance(b, dem.Bed) and b.dimensions == 3
    # the image estimate of the module docstring: R_out = 1.5 d, W/2 = 4 d
    assert b.image_stiffening == pytest.approx(1 / (1 - (1.5 / 4) ** 2) - 1)
    with pytest.raises(ValueError, match="probe_frequency or probe_delta"):
        dem.shake(b, a_s=1e-8, f_s=100.0, n_cycles=5, probe_frequency=10.0, probe_delta=1.0)
    with pytest.raises(ValueError, match="Gamma"):
        dem.shake(b, a_s=1e-4, f_s=100.0, n_cycles=5)
    assert b._state is None
