"""The settled bed: packing, contacts, deflection; the contact geometry against brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granex import dem
from granex.dem.bed import GRAIN, PROBE
from granex.dem.contacts import area_fraction, find_contacts, surface_height

from .conftest import needs_lammps


def test_find_contacts_against_a_loop():
    rng = np.random.default_rng(1)
    width = 10.0
    xy = np.column_stack([rng.uniform(0, width, 150), rng.uniform(0, 8, 150)])
    r = rng.uniform(0.4, 0.6, 150)
    c = find_contacts(xy, r, width)
    pairs = []
    for i in range(150):
        for j in range(i + 1, 150):
            dx = xy[j, 0] - xy[i, 0]
            dx -= width * round(dx / width)
            ov = r[i] + r[j] - math.hypot(dx, xy[j, 1] - xy[i, 1])
            if ov > 0:
                pairs.append((i, j, ov))
    assert len(pairs) == c.i.size
    np.testing.assert_array_equal(c.i, [p[0] for p in pairs])
    np.testing.assert_array_equal(c.j, [p[1] for p in pairs])
    np.testing.assert_allclose(c.overlap, [p[2] for p in pairs], rtol=1e-12)


def test_find_contacts_with_a_centre_a_hair_below_zero():
    # LAMMPS wraps x only when it re-neighbours: -1e-20 mod 10 rounds to exactly 10.0
    xy = np.array([[-1e-20, 1.0], [0.9, 1.0], [9.6, 1.0]])
    c = find_contacts(xy, np.full(3, 0.5), 10.0)
    np.testing.assert_array_equal(c.i, [0, 0])
    np.testing.assert_array_equal(c.j, [1, 2])
    np.testing.assert_allclose(c.overlap, [0.1, 0.6], rtol=1e-12)


def test_area_fraction_and_surface_of_known_disks():
    # one disk of radius 1 in a 10 x 4 band, one across the periodic edge: exact 2 pi / 40
    xy = np.array([[5.0, 2.0], [0.2, 2.0]])
    r = np.array([1.0, 1.0])
    phi = area_fraction(xy, r, 10.0, (0.0, 4.0), resolution=1000)
    np.testing.assert_allclose(phi, 2 * math.pi / 40, rtol=2e-3)
    # the same with the first disk excluded
    phi1 = area_fraction(xy, r, 10.0, (0.0, 4.0), exclude=(5.0, 2.0, 1.0), resolution=1000)
    np.testing.assert_allclose(phi1, math.pi / (40 - math.pi), rtol=2e-3)
    np.testing.assert_allclose(surface_height(xy, r, 10.0, 5.0), 3.0)


@needs_lammps
def test_settled_bed_is_a_2d_frictional_packing(bed):
    d = bed.grain_diameter
    assert bed.state.settled
    # 2-D frictional polydisperse disks: random loose ~0.77 (mu -> inf) to close ~0.84
    assert 0.74 < bed.packing_fraction < 0.86
    # isostatic bounds: 3 (infinite friction) to 4 (frictionless), mu = 0.5 in between
    assert 3.0 <= bed.coordination <= 4.0
    assert bed.rattler_fraction < 0.25
    assert bed.max_overlap < 1e-3 * d
    assert bed.layers_above >= bed.min_depth - 1.0
    # grains never inside the ring
    s = bed.state
    cx, cy = bed.probe_center
    g = s.kind == GRAIN
    assert np.all(np.hypot(s.xy[g, 0] - cx, s.xy[g, 1] - cy) > (bed.probe_radius - 0.5) * d)


@needs_lammps
def test_contact_deflection_matches_the_weight_above(bed):
    # independent estimate: a contact at the probe's depth carries about the weight of the
    # column of grains above it, F ~ m g phi (4/pi) depth; delta ~ F / k_n within a factor 3
    f = bed.grain_mass * bed.g * bed.packing_fraction * 4 / math.pi * bed.depth
    est = f / bed.normal_stiffness
    assert est / 3 < bed.contact_deflection < 3 * est
    assert 1e-10 < bed.contact_deflection < 1e-7        # 1 mm glass: nanometres


@needs_lammps
def test_probe_inertia_is_the_ring_of_spheres(bed):
    s = bed.state
    p = s.kind == PROBE
    m = bed.density * math.pi / 6 * bed.grain_diameter**3
    expect = p.sum() * m * ((bed.probe_radius * bed.grain_diameter) ** 2
                            + 0.4 * (bed.grain_diameter / 2) ** 2)
    np.testing.assert_allclose(bed.probe_inertia, expect, rtol=1e-9)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"n_grains": 150, "width": 5.0}, "larger than the box"),
    ({"n_grains": 40, "width": 16.0}, "too few grains above the probe"),
    ({"n_grains": 10}, "n_grains must be >= 20"),
    ({"n_grains": 150, "restitution": 1.5}, "restitution"),
    ({"n_grains": 150, "polydispersity": 0.6}, "polydispersity"),
    ({"n_grains": 150, "probe_disks": 40}, "at most 15 disks"),
    ({"n_grains": 150, "probe_height": 2.0}, "into the floor"),
])
def test_bad_bed_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        dem.Bed(**kwargs)


def test_hertz_stiffness_of_glass():
    # secant stiffness of two 1 mm glass spheres under load F: F / delta with
    # delta = (3 F / (4 E* sqrt(R*)))^(2/3), E* = E / (2 (1 - nu^2)), R* = d/4
    b = dem.Bed(n_grains=150, width=12.0)
    depth = b.planned_depth + b.probe_radius + 0.5
    f = b.grain_mass * 9.81 * 0.80 * 4 / math.pi * depth
    e_star = 63e9 / (2 * (1 - 0.23**2))
    delta = (3 * f / (4 * e_star * math.sqrt(0.25e-3))) ** (2 / 3)
    np.testing.assert_allclose(b.normal_stiffness, f / delta, rtol=1e-12)
