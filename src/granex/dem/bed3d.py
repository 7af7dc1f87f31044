"""A 3-D bed: polydisperse frictional spheres around a vertical cylinder (``Bed(dimensions=3)``).

The experiment's geometry: spheres of diameter uniform in ``d (1 +/- polydispersity)`` in a box
periodic in x and y (period ``width * d`` each), on a floor of glued spheres (a square grid of
touching spheres), gravity along -z, shaken vertically. The probe is a vertical cylinder: rings
of spheres of diameter d (centres on a circle of radius ``probe_radius * d`` about the box's
vertical centre line, stacked one diameter apart), closed at both ends by discs of spheres, its
bottom ``probe_bottom * d`` above the floor and its top above the free surface, so that it is
immersed to the depth :attr:`Bed3D.immersion` (stated, measured after settling). The probe
rotates about the vertical axis, parallel to the shaking, as in the experiment (D'Anna et al.
2003), where the 2-D bed's axis is perpendicular to it.

The contact law, its material (the Hertz secant stiffness at the probe's depth by default),
the time step and the settling are the 2-D bed's (:mod:`granex.dem.bed`), and so are the
dimensionless numbers a model must keep (Gamma, A = a_s/delta, depth, friction, restitution,
polydispersity).

Periodic images: the probe's axis is ``width * d`` from its images' axes. The bed's elastic
torsion about a cylinder of radius R falls off as ``1/r^2`` (the Couette solution: a shear
strain ``~ (R/r)^2``), so a clamped outer boundary at r = W/2 stiffens it by the factor
``1 / (1 - (R_out / (W/2))^2)`` (R_out = R + d/2): :attr:`Bed3D.image_stiffening`, an estimate
(assumption: an isotropic elastic continuum), reported so that a scan can choose W.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from granex._validation import check_scalar
from granex.dem.bed import BED_CLASSES, FLOOR, GRAIN, PROBE, Bed
from granex.dem.contacts import volume_fraction
from granex.dem.ranks import processor_grid, world_size

__all__ = ["Bed3D"]

#: Expected volume fraction of a settled 3-D frictional packing, used only to plan the bed.
_PLAN_PACKING = 0.60


def _ring_count(radius: float) -> int:
    """Spheres of diameter 1 that fit on a circle of ``radius`` without overlapping."""
    return int(math.floor(math.pi / math.asin(min(1.0, 0.5 / radius))))


class Bed3D(Bed):
    """A settled 3-D bed of frictional spheres around a vertical cylinder.

    Made by ``Bed(..., dimensions=3)``. Parameters as :class:`~granex.dem.bed.Bed`'s (material,
    contact law, seed, ``steps_per_contact``), except the geometry:

    Parameters
    ----------
    width : float
        Period of the box in x and in y, in grain diameters.
    probe_radius : float
        Radius of the cylinder (the centres of its outer spheres), in d, >= 1.
    probe_bottom : float
        Gap between the floor's top and the cylinder's bottom, in d, >= 1 (a grain layer under
        the probe).
    min_depth : float
        Immersion depth required (planned from ``n_grains``), in d, >= 1.
    """

    dimensions = 3
    vertical, vertical_index, down_vector = "z", 2, "0 0 -1"

    def __init__(self, n_grains: int, grain_diameter: float = 1e-3, seed: Any = None, *,
                 dimensions: int = 3, polydispersity: float = 0.2, density: float = 2500.0,
                 youngs_modulus: float = 63e9, poisson_ratio: float = 0.23,
                 normal_stiffness: float | None = None, friction: float = 0.5,
                 restitution: float = 0.7, width: float = 8.0, probe_radius: float = 1.0,
                 probe_bottom: float = 1.5, g: float = 9.81, steps_per_contact: int = 30,
                 min_depth: float = 3.0):
        self._set_material(n_grains, grain_diameter, polydispersity, density, youngs_modulus,
                           poisson_ratio, friction, restitution, g, steps_per_contact)
        self.width = check_scalar("width", width, positive=True)
        self.probe_radius = check_scalar("probe_radius", probe_radius, positive=True)
        if self.probe_radius < 1.0:
            raise ValueError(f"probe_radius must be >= 1 grain diameter, got {probe_radius!r}")
        self.probe_bottom = check_scalar("probe_bottom", probe_bottom, minimum=1.0)
        self.min_depth = check_scalar("min_depth", min_depth, minimum=1.0)
        outer = 2.0 * self.probe_radius + 1.0
        if outer + 2.0 > self.width:
            raise ValueError(
                f"the probe ({outer:g} d across) is larger than the box: width must exceed "
                f"{outer + 2.0:g} d (the cylinder plus one grain each side), got {self.width!r}")
        self._set_seed(seed)
        depth = self.planned_depth
        if depth < self.min_depth:
            need = self._grains_for_depth(self.min_depth)
            raise ValueError(
                f"too few grains to immerse the probe: n_grains={self.n_grains} gives an "
                f"immersion depth of about {depth:.1f} d (min_depth={self.min_depth:g}); use "
                f"n_grains >= {need}, a narrower box, or a smaller min_depth")
        self._set_stiffness(normal_stiffness)

    # ----- planning -------------------------------------------------------------------------
    @property
    def mean_grain_volume(self) -> float:
        """Mean sphere volume [m^3] of the diameter distribution."""
        p, d = self.polydispersity, self.grain_diameter
        return math.pi / 6 * d**3 * (1.0 + p * p)

    def _planned_surface(self, n: int) -> float:
        """Planned height of the free surface above the floor's top, in d."""
        d = self.grain_diameter
        area = self.width**2
        probe = math.pi * (self.probe_radius + 0.5) ** 2
        grains = n * self.mean_grain_volume / _PLAN_PACKING / d**3
        return (grains - probe * self.probe_bottom) / (area - probe)

    @property
    def planned_depth(self) -> float:
        """Immersion depth of the cylinder expected from ``n_grains``, in d."""
        return self._planned_surface(self.n_grains) - self.probe_bottom

    def _grains_for_depth(self, layers: float) -> int:
        n = self.n_grains
        while self._planned_surface(n) - self.probe_bottom < layers:
            n += 1
        return n

    def _hertz_secant_stiffness(self) -> float:
        """Hertz secant stiffness under the weight of a column d^2 across, half the immersion
        depth deep (the middle of the probe's immersed part)."""
        d = self.grain_diameter
        depth = max(0.5 * self.planned_depth, 1.0)
        load = self.grain_mass * self.g * _PLAN_PACKING * 6.0 / math.pi * depth
        e_star = self.youngs_modulus / (2.0 * (1.0 - self.poisson_ratio**2))
        delta = (3.0 * load / (4.0 * e_star * math.sqrt(d / 4.0))) ** (2.0 / 3.0)
        return load / delta

    @property
    def image_clearance(self) -> float:
        """Distance between the probe's surface and its nearest periodic image's, in d."""
        return self.width - (2.0 * self.probe_radius + 1.0)

    @property
    def image_stiffening(self) -> float:
        """Couette estimate of the images' stiffening of the bed's torsion, ``1 / (1 -
        (R_out / (W/2))^2) - 1`` (module docstring; an assumption, not a measurement)."""
        return 1.0 / (1.0 - ((self.probe_radius + 0.5) / (0.5 * self.width)) ** 2) - 1.0

    # ----- layout and LAMMPS --------------------------------------------------------------
    def plane_commands(self) -> list[str]:
        return []

    def unplane_commands(self) -> list[str]:
        return []

    def _probe_layout(self, top: float) -> NDArray:
        """Centres of the cylinder's spheres [m], shape (n, 3)."""
        d = self.grain_diameter
        c = 0.5 * self.width * d
        z0 = top + (self.probe_bottom + 0.5) * d
        n_rings = int(math.ceil(self._planned_surface(self.n_grains) + 1.5
                                - (self.probe_bottom + 0.5))) + 1
        pts: list[tuple[float, float, float]] = []

        def ring(r: float, z: float) -> None:
            m = _ring_count(r)
            for k in range(m):
                a = 2.0 * math.pi * k / m
                pts.append((c + r * d * math.cos(a), c + r * d * math.sin(a), z))

        for k in range(n_rings):
            z = z0 + k * d
            ring(self.probe_radius, z)
            if k in (0, n_rings - 1):  # the end caps: inner rings and a centre sphere
                r = self.probe_radius - 1.0
                while r > 0.5:
                    ring(r, z)
                    r -= 1.0
                pts.append((c, c, z))
        return np.asarray(pts)

    def _initial_layout(self) -> tuple[NDArray, NDArray, NDArray]:
        """Floor, cylinder and grains (on a jittered body-centred lattice): (xyz, diameter,
        kind), floor first."""
        rng = np.random.default_rng(self._ss)
        d = self.grain_diameter
        box = self.width * d
        n_floor = max(3, int(round(self.width)))
        s_floor = box / n_floor
        g1 = (np.arange(n_floor) + 0.5) * s_floor
        fx, fy = np.meshgrid(g1, g1, indexing="ij")
        floor = np.column_stack([fx.ravel(), fy.ravel(), np.zeros(fx.size)])
        top = 0.5 * s_floor
        probe = self._probe_layout(top)
        diam = d * (1.0 + self.polydispersity * rng.uniform(-1.0, 1.0, self.n_grains))
        dmax = d * (1.0 + self.polydispersity)
        # body-centred layers: a square grid a little wider than the largest grain, every
        # other layer shifted by half a cell, layers s/sqrt(2) apart: neighbours s apart
        s = 1.04 * dmax
        ncol = int(box // s)
        sx = box / ncol
        c = 0.5 * box
        keep_out = (self.probe_radius + 0.5) * d + 0.55 * dmax
        sites: list[tuple[float, float, float]] = []
        layer = 0
        while len(sites) < self.n_grains:
            z = top + 0.55 * dmax + layer * s / math.sqrt(2.0)
            shift = 0.5 * sx * (layer % 2)
            for i in range(ncol):
                for j in range(ncol):
                    x, y = (i + 0.5) * sx + shift, (j + 0.5) * sx + shift
                    if math.hypot(x - c, y - c) > keep_out:
                        sites.append((x % box, y % box, z))
            layer += 1
        grid = np.asarray(sites[: self.n_grains])
        jitter = 0.4 * (min(sx, s) - dmax) * rng.uniform(-1.0, 1.0, grid.shape)
        jitter[:, 2] *= 0.5
        grains = grid + jitter
        xyz = np.vstack([floor, probe, grains])
        dia = np.concatenate([np.full(len(floor), s_floor), np.full(len(probe), d), diam])
        kind = np.concatenate([np.full(len(floor), FLOOR), np.full(len(probe), PROBE),
                               np.full(self.n_grains, GRAIN)]).astype(np.int64)
        return xyz, dia, kind

    def _box_commands(self, xy: NDArray) -> list[str]:
        d = self.grain_diameter
        box = self.width * d
        ztop = float(xy[:, 2].max()) + 2.0 * d
        cmds = ["units si", "dimension 3", "atom_style sphere", "boundary p p fm",
                "newton off", "comm_modify vel yes", "atom_modify map array"]
        n_ranks = world_size()
        if n_ranks > 1:  # under MPI: columns in x and y, the bed is uniform along both
            px, py = processor_grid(n_ranks, self.width, self.width)
            cmds.append(f"processors {px} {py} 1")
        return [*cmds, f"region box block 0 {box!r} 0 {box!r} {-d!r} {ztop!r}",
                "create_box 3 box"]

    # ----- diagnostics ----------------------------------------------------------------------
    @property
    def probe_bottom_height(self) -> float:
        """Height of the cylinder's bottom surface [m]."""
        s = self.state
        p = s.kind == PROBE
        return float(np.min(s.xy[p, 2] - s.radius[p]))

    @property
    def immersion(self) -> float:
        """Depth to which the cylinder is immersed (free surface - its bottom), in d."""
        return (self.surface - self.probe_bottom_height) / self.grain_diameter

    @property
    def depth(self) -> float:
        """The immersion depth, in d (:attr:`immersion`)."""
        return self.immersion

    def _bulk_band(self) -> tuple[float, float]:
        d = self.grain_diameter
        return self.floor_top + 1.5 * d, self.surface - 2.0 * d

    @property
    def packing_fraction(self) -> float:
        """Volume fraction of the grains between 1.5 d above the floor and 2 d below the
        surface, the cylinder (radius + d/2, above its bottom) left out."""
        s = self.state
        g = s.kind == GRAIN
        cx, cy = self.probe_center
        d = self.grain_diameter
        return volume_fraction(s.xy[g], s.radius[g], self.width * d, self._bulk_band(),
                               exclude=(cx, cy, (self.probe_radius + 0.5) * d,
                                        self.probe_bottom_height))

    @property
    def contact_deflection(self) -> float:
        """Mean overlap delta [m] of the grain-grain contacts at the heights of the probe's
        immersed part (its bottom to the free surface)."""
        s, c = self.state, self.contacts
        gg = (s.kind[c.i] == GRAIN) & (s.kind[c.j] == GRAIN)
        band = (c.midpoint_height > self.probe_bottom_height) & \
            (c.midpoint_height < self.surface)
        sel = gg & band
        return float(c.overlap[sel].mean()) if sel.any() else float("nan")

    def diagnostics(self) -> dict[str, Any]:
        """Inputs and settled-bed diagnostics as plain numbers (for attrs)."""
        return {
            "dimensions": 3, "n_grains": self.n_grains, "grain_diameter": self.grain_diameter,
            "bed_seed": str(self.seed) if self.seed is not None else "none",
            "polydispersity": self.polydispersity, "density": self.density,
            "youngs_modulus": self.youngs_modulus, "poisson_ratio": self.poisson_ratio,
            "normal_stiffness": self.normal_stiffness,
            "tangential_stiffness": self.tangential_stiffness,
            "damping_rate": self.damping_rate, "friction": self.friction,
            "restitution": self.restitution, "width": self.width,
            "probe_radius": self.probe_radius, "probe_bottom": self.probe_bottom,
            "g": self.g, "contact_time": self.contact_time, "timestep_max": self.timestep,
            "packing_fraction": self.packing_fraction, "coordination": self.coordination,
            "rattler_fraction": self.rattler_fraction,
            "contact_deflection": self.contact_deflection, "max_overlap": self.max_overlap,
            "depth": self.depth, "image_clearance": self.image_clearance,
            "image_stiffening": self.image_stiffening,
            "probe_inertia": self.probe_inertia,
            "bed_resonance_frequency": self.resonance_frequency,
            "settle_time": self.state.settle_time, "settled": int(self.state.settled),
        }

    def __repr__(self) -> str:
        return (f"Bed(n_grains={self.n_grains}, grain_diameter={self.grain_diameter!r}, "
                f"seed={self.seed!r}, dimensions=3)")


BED_CLASSES[Bed3D.dimensions] = Bed3D  # Bed(dimensions=3) makes one
