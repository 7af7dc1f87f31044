"""A bed of polydisperse frictional disks with a probe ring, built and settled from a seed.

The geometry is quasi-2-D: spheres of diameter ``d`` (uniform in ``d (1 +/- polydispersity)``)
whose centres stay in one plane (LAMMPS ``enforce2d``), periodic in x with period
``width * d``, on a floor of touching glued disks, gravity along -y. The probe, a ring of
``probe_disks`` disks of radius ``probe_radius * d`` about a centre ``probe_height * d`` above the
floor, is held fixed while the grains settle around and above it.

Contacts are linear springs with viscous damping and Coulomb friction with tangential
history (LAMMPS ``gran/hooke/history``): normal stiffness ``k_n``, tangential ``k_t = 2/7 k_n``,
normal damping set by the restitution, ``gamma_t = gamma_n / 2``. By default ``k_n`` is the
secant stiffness of the Hertz contact of two mean grains of the given material (Young's
modulus, Poisson ratio) under the weight of the grains above the probe, so the contact
deflection at the probe's depth is the real one of, e.g., 1 mm glass beads.

Dimensionless numbers that a smaller or softer model must preserve: ``Gamma = a_s omega_s^2/g``;
``A = a_s / delta`` (``delta`` the contact deflection at the probe's depth,
:attr:`Bed.contact_deflection`); the depth in grains; friction; restitution; the
polydispersity. Then ``omega_s / omega_bed ~ sqrt(depth Gamma / A)`` and the number of time
steps per shaking cycle, ``~ 2 sqrt(2 A depth / Gamma) * steps_per_contact``, are fixed too:
softer contacts make delta larger, so the same A needs a larger a_s, the same Gamma a lower
f_s, and the cycle is exactly as many contact times long. Softening saves nothing per cycle.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from granex._validation import check_int, check_scalar
from granex.dem.contacts import Contacts, area_fraction, find_contacts, surface_height
from granex.dem.lammps_env import new_instance
from granex.dem.ranks import gather, local_ids, processor_grid, world_size
from granex.errors import DEMWarning

__all__ = ["BED_CLASSES", "Bed", "BedState", "GRAIN", "FLOOR", "PROBE"]

#: LAMMPS atom types.
GRAIN, FLOOR, PROBE = 1, 2, 3

#: Expected area fraction of a settled 2-D frictional packing, used only to plan the bed.
_PLAN_PACKING = 0.80


@dataclass(frozen=True)
class BedState:
    """A settled configuration, ordered by LAMMPS atom id (floor, probe, grains).

    Attributes
    ----------
    xy : ndarray, shape (n_atoms, dimensions)
        Centres [m]: (x, y) of disks, (x, y, z) of spheres.
    radius, mass : ndarray, shape (n_atoms,)
        [m], [kg].
    kind : ndarray of int, shape (n_atoms,)
        :data:`GRAIN`, :data:`FLOOR` or :data:`PROBE`.
    settle_time : float
        Simulated time the settling took [s].
    settled : bool
        Whether the grains came to rest (max speed below the tolerance) in the time allowed.
    """

    xy: NDArray[np.float64]
    radius: NDArray[np.float64]
    mass: NDArray[np.float64]
    kind: NDArray[np.int64]
    settle_time: float
    settled: bool


#: the bed class of each dimension (2: :class:`Bed`; 3: :class:`granex.dem.bed3d.Bed3D`, which
#: registers itself)
BED_CLASSES: dict[int, type] = {}


class Bed:
    """A settled bed of polydisperse frictional disks around a probe ring.

    Built and settled (in LAMMPS) on first use of a diagnostic or by :func:`granex.dem.shake`;
    the same inputs give the same bed bit for bit (same LAMMPS build and number of MPI ranks).

    Parameters
    ----------
    n_grains : int
        Number of mobile grains, >= 20.
    grain_diameter : float
        Mean grain diameter d [m].
    seed : int or SeedSequence, optional
        Seeds the diameters and the initial positions.
    dimensions : {2, 3}
        2: this quasi-2-D bed of disks (the default, the cheap option); 3: spheres around a
        vertical cylinder, :class:`granex.dem.bed3d.Bed3D` (its own geometry arguments).
    polydispersity : float
        Diameters uniform in ``d (1 +/- polydispersity)``, in [0, 0.5).
    density : float
        Grain material density [kg/m^3] (mass of a sphere of that diameter).
    youngs_modulus, poisson_ratio : float
        Material [Pa], [-]: they set the default ``normal_stiffness``.
    normal_stiffness : float, optional
        k_n [N/m]; default the Hertz secant stiffness at the probe's depth (module docstring).
    friction, restitution : float
        Coulomb friction coefficient (>= 0) and normal restitution coefficient (0, 1].
    width : float
        Period of the box in x, in grain diameters.
    probe_radius : float
        Radius of the probe ring (centres of its disks), in grain diameters.
    probe_height : float, optional
        Height of the ring's centre above the top of the floor, in d; default
        ``probe_radius + 2.5`` (two grain layers below the ring).
    probe_disks : int, optional
        Disks of diameter d in the ring; default the most that fit without overlapping.
    g : float
        Gravity [m/s^2].
    steps_per_contact : int
        Time steps per binary contact duration (>= 10).
    min_depth : float
        Grain layers required above the ring (planned from ``n_grains``), >= 1.
    """

    #: 2: disks in a plane (this class); 3: spheres (:class:`granex.dem.bed3d.Bed3D`).
    dimensions = 2
    #: The vertical axis (LAMMPS name and index), gravity's direction.
    vertical, vertical_index, down_vector = "y", 1, "0 -1 0"

    #: the protocol that measures :attr:`torsion`,
    #: :func:`granex.dem.torsion.torsional_stiffness` (set by that module, which imports this one)
    torsion_protocol: ClassVar[Callable[[Any], Any]]

    def __new__(cls, *args: Any, dimensions: int = 2, **kwargs: Any) -> Bed:
        if dimensions not in (2, 3):
            raise ValueError(f"dimensions must be 2 (disks) or 3 (spheres), got {dimensions!r}")
        # the class of each dimension: Bed3D registers itself (granex.dem imports bed3d)
        return super().__new__(BED_CLASSES[dimensions] if cls is Bed else cls)

    def __init__(self, n_grains: int, grain_diameter: float = 1e-3, seed: Any = None, *,
                 dimensions: int = 2, polydispersity: float = 0.2, density: float = 2500.0,
                 youngs_modulus: float = 63e9, poisson_ratio: float = 0.23,
                 normal_stiffness: float | None = None, friction: float = 0.5,
                 restitution: float = 0.7, width: float = 16.0, probe_radius: float = 2.5,
                 probe_height: float | None = None, probe_disks: int | None = None,
                 g: float = 9.81, steps_per_contact: int = 30, min_depth: float = 3.0):
        self._set_material(n_grains, grain_diameter, polydispersity, density, youngs_modulus,
                           poisson_ratio, friction, restitution, g, steps_per_contact)
        self.width = check_scalar("width", width, positive=True)
        self.probe_radius = check_scalar("probe_radius", probe_radius, positive=True)
        if self.probe_radius < 1.0:
            raise ValueError(f"probe_radius must be >= 1 grain diameter, got {probe_radius!r}")
        self.probe_height = (self.probe_radius + 2.5 if probe_height is None
                             else check_scalar("probe_height", probe_height, positive=True))
        self.min_depth = check_scalar("min_depth", min_depth, minimum=1.0)
        fit = int(math.floor(math.pi / math.asin(min(1.0, 0.5 / self.probe_radius))))
        self.probe_disks = fit if probe_disks is None else check_int("probe_disks",
                                                                     probe_disks, 3)
        if self.probe_disks > fit:
            raise ValueError(f"probe_disks={probe_disks!r}: at most {fit} disks of diameter d "
                             f"fit on a ring of radius {self.probe_radius} d without overlap")
        outer = 2.0 * self.probe_radius + 1.0
        if outer + 2.0 > self.width:
            raise ValueError(
                f"the probe ({outer:g} d across with its disks) is larger than the box: width "
                f"must exceed {outer + 2.0:g} d (the ring plus one grain each side), got "
                f"{self.width!r}")
        if self.probe_height < self.probe_radius + 1.5:
            raise ValueError(f"probe_height={self.probe_height!r} d puts the ring into the floor;"
                             f" it must be >= probe_radius + 1.5 = {self.probe_radius + 1.5:g}")
        self._set_seed(seed)
        depth = self.planned_depth
        if depth < self.min_depth:
            need = self._grains_for_depth(self.min_depth)
            raise ValueError(
                f"too few grains above the probe: n_grains={self.n_grains} gives about "
                f"{depth:.1f} grain layers above the ring (min_depth={self.min_depth:g}); "
                f"use n_grains >= {need}, a wider lower probe, or a smaller min_depth")
        self._set_stiffness(normal_stiffness)

    def _set_stiffness(self, normal_stiffness: Any) -> None:
        """The contact stiffness (given, or Hertz's secant), and a bed not yet settled."""
        if normal_stiffness is None:
            self.normal_stiffness = self._hertz_secant_stiffness()
        else:
            self.normal_stiffness = check_scalar("normal_stiffness", normal_stiffness,
                                                 positive=True)
        self._state: BedState | None = None
        self._contacts: Contacts | None = None
        self._lmp: Any = None        # a LAMMPS instance holding exactly the settled state
        self._torsion: Any = None    # the measured torsional stiffness (TorsionalStiffness)

    def _set_material(self, n_grains: Any, grain_diameter: Any, polydispersity: Any,
                      density: Any, youngs_modulus: Any, poisson_ratio: Any, friction: Any,
                      restitution: Any, g: Any, steps_per_contact: Any) -> None:
        """Check and store the grains' material and the contact law's inputs."""
        self.n_grains = check_int("n_grains", n_grains, 20)
        self.grain_diameter = check_scalar("grain_diameter", grain_diameter, positive=True)
        self.polydispersity = check_scalar("polydispersity", polydispersity, minimum=0.0)
        if self.polydispersity >= 0.5:
            raise ValueError(f"polydispersity must be < 0.5, got {polydispersity!r}")
        self.density = check_scalar("density", density, positive=True)
        self.youngs_modulus = check_scalar("youngs_modulus", youngs_modulus, positive=True)
        self.poisson_ratio = check_scalar("poisson_ratio", poisson_ratio, minimum=-1.0,
                                          exclusive=True)
        if self.poisson_ratio >= 0.5:
            raise ValueError(f"poisson_ratio must be < 0.5, got {poisson_ratio!r}")
        self.friction = check_scalar("friction", friction, minimum=0.0)
        self.restitution = check_scalar("restitution", restitution, positive=True)
        if self.restitution > 1:
            raise ValueError(f"restitution must be in (0, 1], got {restitution!r}")
        self.g = check_scalar("g", g, positive=True)
        self.steps_per_contact = check_int("steps_per_contact", steps_per_contact, 10)

    def _set_seed(self, seed: Any) -> None:
        self.seed = seed
        self._ss = seed if isinstance(seed, np.random.SeedSequence) else \
            np.random.SeedSequence(seed)

    # ----- what the shaking and the probe need to know of the geometry --------------------
    def plane_commands(self) -> list[str]:
        """LAMMPS commands keeping the motion in the plane (re-issued after other fixes)."""
        return ["fix e2d all enforce2d"]

    def unplane_commands(self) -> list[str]:
        """The commands undoing :meth:`plane_commands`."""
        return ["unfix e2d"]

    def find_contacts(self, positions: NDArray, radius: NDArray) -> Contacts:
        """Contacts of atoms at ``positions`` (shape (n, 3), LAMMPS's x) in this bed's box."""
        return find_contacts(np.asarray(positions)[:, :self.dimensions], radius,
                             self.width * self.grain_diameter)

    # ----- planning (no simulation) -------------------------------------------------------
    @property
    def mean_grain_area(self) -> float:
        """Mean disk area [m^2] of the diameter distribution."""
        p, d = self.polydispersity, self.grain_diameter
        return math.pi / 4 * d * d * (1.0 + p * p / 3.0)

    @property
    def grain_mass(self) -> float:
        """Mass of a grain of the mean diameter [kg]."""
        return self.density * math.pi / 6 * self.grain_diameter**3

    def _planned_surface(self, n: int) -> float:
        d = self.grain_diameter
        ring = math.pi * ((self.probe_radius + 0.5) * d) ** 2
        return (n * self.mean_grain_area / _PLAN_PACKING + ring) / (self.width * d) / d

    @property
    def planned_depth(self) -> float:
        """Grain layers expected above the ring's top (planned from ``n_grains``)."""
        return self._planned_surface(self.n_grains) - (self.probe_height + self.probe_radius
                                                       + 0.5)

    def _grains_for_depth(self, layers: float) -> int:
        n = self.n_grains
        while self._planned_surface(n) - (self.probe_height + self.probe_radius + 0.5) < layers:
            n += 1
        return n

    def _hertz_secant_stiffness(self) -> float:
        d = self.grain_diameter
        depth = max(self.planned_depth + self.probe_radius + 0.5, 1.0)  # to the ring's centre
        load = self.grain_mass * self.g * _PLAN_PACKING * 4.0 / math.pi * depth
        e_star = self.youngs_modulus / (2.0 * (1.0 - self.poisson_ratio**2))
        r_star = d / 4.0
        delta = (3.0 * load / (4.0 * e_star * math.sqrt(r_star))) ** (2.0 / 3.0)
        return load / delta

    @property
    def tangential_stiffness(self) -> float:
        """k_t = 2/7 k_n [N/m]."""
        return 2.0 / 7.0 * self.normal_stiffness

    @property
    def damping_rate(self) -> float:
        """LAMMPS ``gamma_n`` [1/s] giving the restitution for two mean grains."""
        m_eff = self.grain_mass / 2.0
        w0 = math.sqrt(self.normal_stiffness / m_eff)
        ln_e = math.log(self.restitution)
        return 2.0 * w0 * -ln_e / math.sqrt(math.pi**2 + ln_e**2)

    @property
    def contact_time(self) -> float:
        """Duration of a binary collision of two of the smallest grains [s]."""
        dmin = self.grain_diameter * (1.0 - self.polydispersity)
        m_eff = self.density * math.pi / 6 * dmin**3 / 2.0
        w0sq = self.normal_stiffness / m_eff
        gamma = self.damping_rate
        return math.pi / math.sqrt(w0sq - gamma * gamma / 4.0)

    @property
    def timestep(self) -> float:
        """Largest time step allowed: ``contact_time / steps_per_contact`` [s]."""
        return self.contact_time / self.steps_per_contact

    @property
    def resonance_frequency(self) -> float:
        """Estimate of the bed's lowest vertical mode, a column of grains on the floor [Hz].

        ``f_bed = c / (4 H)`` with ``c = d sqrt(k_n / m)`` and H the planned height.
        """
        h = self._planned_surface(self.n_grains) * self.grain_diameter
        c = self.grain_diameter * math.sqrt(self.normal_stiffness / self.grain_mass)
        return c / (4.0 * h)

    # ----- settling -----------------------------------------------------------------------
    def _initial_layout(self) -> tuple[NDArray, NDArray, NDArray]:
        """Floor, ring and grains on a jittered grid: (xy, diameter, kind), floor first."""
        rng = np.random.default_rng(self._ss)
        d = self.grain_diameter
        box = self.width * d
        n_floor = max(3, int(round(self.width)))
        fx = (np.arange(n_floor) + 0.5) * box / n_floor
        floor_d = np.full(n_floor, box / n_floor)
        floor_xy = np.column_stack([fx, np.zeros(n_floor)])
        top = 0.5 * floor_d[0]
        cx, cy = 0.5 * box, top + self.probe_height * d
        ang = 2.0 * np.pi * np.arange(self.probe_disks) / self.probe_disks
        ring_xy = np.column_stack([cx + self.probe_radius * d * np.cos(ang),
                                   cy + self.probe_radius * d * np.sin(ang)])
        diam = d * (1.0 + self.polydispersity * rng.uniform(-1.0, 1.0, self.n_grains))
        dmax = d * (1.0 + self.polydispersity)
        # a triangular lattice a little wider than the largest grain: dense (the grains fall
        # about two diameters), never overlapping
        s = 1.04 * dmax
        ncol = int(box // s)
        sx = box / ncol
        keep_out = (self.probe_radius + 0.5) * d + 0.55 * dmax
        sites: list[tuple[float, float]] = []
        row = 0
        while len(sites) < self.n_grains:
            y = top + 0.55 * dmax + row * s * math.sqrt(3.0) / 2.0
            shift = 0.5 * sx * (row % 2)
            for c in range(ncol):
                x = (c + 0.5) * sx + shift
                if math.hypot(x - cx, y - cy) > keep_out:
                    sites.append((x % box, y))
            row += 1
        grid = np.asarray(sites[: self.n_grains])
        jitter = 0.4 * (min(sx, s) - dmax) * rng.uniform(-1.0, 1.0, grid.shape)
        grains_xy = grid + jitter
        xy = np.vstack([floor_xy, ring_xy, grains_xy])
        dia = np.concatenate([floor_d, np.full(self.probe_disks, d), diam])
        kind = np.concatenate([np.full(n_floor, FLOOR), np.full(self.probe_disks, PROBE),
                               np.full(self.n_grains, GRAIN)]).astype(np.int64)
        return xy, dia, kind

    def pair_style_command(self) -> str:
        """The LAMMPS ``pair_style`` line of this material."""
        kn, kt = self.normal_stiffness, self.tangential_stiffness
        gn = self.damping_rate
        return (f"pair_style gran/hooke/history {kn!r} {kt!r} {gn!r} {0.5 * gn!r} "
                f"{self.friction!r} 1")

    def _box_commands(self, xy: NDArray) -> list[str]:
        """LAMMPS commands up to ``create_box``: units, dimension, boundaries, the box."""
        d = self.grain_diameter
        box = self.width * d
        ytop = float(xy[:, 1].max()) + 2.0 * d
        cmds = ["units si", "dimension 2", "atom_style sphere", "boundary p fm p",
                "newton off", "comm_modify vel yes", "atom_modify map array"]
        n_ranks = world_size()
        if n_ranks > 1:  # under MPI: subdomains shaped for the settled bed, one layer in z
            px, py = processor_grid(n_ranks, self.width, self._planned_surface(self.n_grains)
                                    + 1.0)
            cmds.append(f"processors {px} {py} 1")
        return [*cmds,
                f"region box block 0 {box!r} {-d!r} {ytop!r} {-0.5 * d!r} {0.5 * d!r}",
                "create_box 3 box"]

    def _build(self, lmp: Any) -> float:
        """Create the box, atoms, contact law and groups in ``lmp``; the top grain height [m]."""
        xy, dia, kind = self._initial_layout()
        d = self.grain_diameter
        n = len(kind)
        lmp.commands_list(self._box_commands(xy))
        ids = list(range(1, n + 1))
        pos = np.column_stack([xy, np.zeros((n, 3 - xy.shape[1]))]).ravel().tolist()
        lmp.create_atoms(n, ids, kind.tolist(), pos)  # each rank keeps the atoms it owns
        lmp.command("run 0 post no")  # map and arrays ready before writing radii and masses
        nlocal = lmp.extract_global("nlocal")
        order = local_ids(lmp) - 1
        rad = lmp.numpy.extract_atom("radius")
        rmass = lmp.numpy.extract_atom("rmass")
        rad[:nlocal] = 0.5 * dia[order]
        rmass[:nlocal] = self.density * np.pi / 6.0 * dia[order] ** 3
        lmp.commands_list([
            self.pair_style_command(), "pair_coeff * *",
            f"neighbor {0.1 * d!r} bin",
            "neigh_modify delay 0 every 1 check yes exclude type 2 2 exclude type 3 3 "
            "exclude type 2 3",
            f"group grains type {GRAIN}", f"group floor type {FLOOR}",
            f"group probe type {PROBE}",
            f"fix grav grains gravity {self.g!r} vector {self.down_vector}",
            "fix nve grains nve/sphere",
            *self.plane_commands(),
            f"timestep {self.timestep!r}",
            "variable speed atom sqrt(vx*vx+vy*vy)" if self.dimensions == 2 else
            "variable speed atom sqrt(vx*vx+vy*vy+vz*vz)",
            "compute vmax grains reduce max v_speed",
            "thermo_modify lost error",
        ])
        return float(xy[:, -1].max())

    def _settle(self, lmp: Any) -> BedState:
        """Pour and settle: the grains fall from the lattice and relax until the fastest is
        below ``1e-4 sqrt(g d)`` (at most 1 s); their velocities are then zeroed. Grains
        balanced on top of others roll off slowly (an exponential instability), which sets
        most of the settling time (about 0.2 s for 1 mm grains). Elastic contacts
        (restitution 1) settle under a viscous drag (rate 100/s), removed at the end."""
        self._build(lmp)
        d = self.grain_diameter
        tol = 1e-4 * math.sqrt(self.g * d)
        chunk = max(100, int(round(2e-3 / self.timestep)))
        max_steps = int(round(1.0 / self.timestep))
        steps, settled = 0, False
        elastic = self.restitution == 1.0
        if elastic:  # contacts that do not dissipate never come to rest: a drag settles them
            lmp.command(f"fix drag grains viscous {100.0 * self.grain_mass!r}")
        lmp.command("run 0 post no")
        while steps < max_steps:
            lmp.command(f"run {chunk} pre no post no")
            steps += chunk
            if lmp.extract_compute("vmax", 0, 0) < tol:
                settled = True
                break
        if elastic:
            lmp.command("unfix drag")
        lmp.commands_list(["velocity grains set 0.0 0.0 0.0",
                           "set group grains omega 0.0 0.0 0.0", "reset_timestep 0",
                           "run 0 post no"])
        return BedState(*_read_atoms(lmp, self.dimensions), settle_time=steps * self.timestep,
                        settled=settled)

    def _ensure(self) -> BedState:
        if self._state is None:
            lmp = new_instance()
            state = self._settle(lmp)
            if not state.settled:
                warnings.warn(
                    f"the bed did not come to rest within {state.settle_time:.3g} s of settling "
                    "(grains faster than 1e-4 sqrt(g d)); its diagnostics describe a moving bed",
                    DEMWarning, stacklevel=3)
            self._state, self._lmp = state, lmp
        return self._state

    def settled_instance(self) -> Any:
        """A LAMMPS instance in the settled state, handed over to the caller (who closes it).

        The first call hands over the instance that settled the bed; later calls settle a new
        one from the same seed (restart files would lose the contact history) and check that it
        is identical (a :class:`granex.errors.DEMWarning` if not).
        """
        state = self._ensure()
        if self._lmp is not None:
            lmp, self._lmp = self._lmp, None
            return lmp
        lmp = new_instance()
        again = self._settle(lmp)
        if not (np.array_equal(again.xy, state.xy) and again.settled == state.settled):
            warnings.warn("the re-settled bed differs from the first settling (different LAMMPS "
                          "build or thread count?): runs of this bed are not comparable",
                          DEMWarning, stacklevel=3)
        return lmp

    def close(self) -> None:
        """Free the LAMMPS instance kept since settling (diagnostics stay available)."""
        if self._lmp is not None:
            self._lmp.close()
            self._lmp = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown: LAMMPS may be gone already
            pass

    # ----- diagnostics ---------------------------------------------------------------------
    @property
    def state(self) -> BedState:
        """The settled configuration (settles on first use)."""
        return self._ensure()

    @property
    def contacts(self) -> Contacts:
        """Contacts of the settled configuration (all atom kinds)."""
        if self._contacts is None:
            s = self.state
            self._contacts = self.find_contacts(s.xy, s.radius)
        return self._contacts

    @property
    def probe_center(self) -> tuple[float, float]:
        """Centre of the ring [m]."""
        s = self.state
        ring = s.xy[s.kind == PROBE]
        return float(ring[:, 0].mean()), float(ring[:, 1].mean())

    @property
    def surface(self) -> float:
        """Height of the free surface [m] (mean over 2-d wide bins of the highest grain top)."""
        s = self.state
        g = s.kind == GRAIN
        return surface_height(s.xy[g], s.radius[g], self.width * self.grain_diameter,
                              2.0 * self.grain_diameter)

    @property
    def floor_top(self) -> float:
        """Height of the top of the floor disks [m]."""
        s = self.state
        f = s.kind == FLOOR
        return float(np.max(s.xy[f, -1] + s.radius[f]))

    @property
    def depth(self) -> float:
        """Depth of the ring's centre below the free surface, in grain diameters."""
        return (self.surface - self.probe_center[1]) / self.grain_diameter

    @property
    def layers_above(self) -> float:
        """Grain layers between the ring's top and the free surface (in d)."""
        return self.depth - self.probe_radius - 0.5

    def _bulk_band(self) -> tuple[float, float]:
        d = self.grain_diameter
        return self.floor_top + 1.5 * d, self.surface - 2.0 * d

    @property
    def packing_fraction(self) -> float:
        """Area fraction of the grains between 1.5 d above the floor and 2 d below the surface,
        the probe's disk (ring radius + d/2) left out."""
        s = self.state
        g = s.kind == GRAIN
        cx, cy = self.probe_center
        return area_fraction(s.xy[g], s.radius[g], self.width * self.grain_diameter,
                             self._bulk_band(),
                             exclude=(cx, cy, (self.probe_radius + 0.5) * self.grain_diameter))

    def _grain_contact_counts(self) -> tuple[NDArray, NDArray]:
        s = self.state
        counts = self.contacts.count(len(s.kind))
        lo, hi = self._bulk_band()
        sel = (s.kind == GRAIN) & (s.xy[:, -1] > lo) & (s.xy[:, -1] < hi)
        return counts, sel

    @property
    def coordination(self) -> float:
        """Mean number of contacts (with grains, floor or probe) of the bulk grains that are not
        rattlers (fewer than 2 contacts); bulk as in :attr:`packing_fraction`."""
        counts, sel = self._grain_contact_counts()
        z = counts[sel]
        z = z[z >= 2]
        return float(z.mean()) if z.size else 0.0

    @property
    def rattler_fraction(self) -> float:
        """Fraction of the bulk grains with fewer than 2 contacts."""
        counts, sel = self._grain_contact_counts()
        return float(np.mean(counts[sel] < 2)) if sel.any() else 0.0

    @property
    def max_overlap(self) -> float:
        """Largest overlap of any two touching disks [m]."""
        ov = self.contacts.overlap
        return float(ov.max()) if ov.size else 0.0

    @property
    def contact_deflection(self) -> float:
        """Mean overlap delta [m] of the grain-grain contacts within one ring radius of the
        probe's centre height (the probe's depth)."""
        s, c = self.state, self.contacts
        cy = self.probe_center[1]
        gg = (s.kind[c.i] == GRAIN) & (s.kind[c.j] == GRAIN)
        band = np.abs(c.midpoint_height - cy) < self.probe_radius * self.grain_diameter
        sel = gg & band
        return float(c.overlap[sel].mean()) if sel.any() else float("nan")

    @property
    def probe_inertia(self) -> float:
        """Moment of inertia of the ring about its centre [kg m^2] (disks as solid spheres)."""
        s = self.state
        p = s.kind == PROBE
        cx, cy = self.probe_center
        r2 = (s.xy[p, 0] - cx) ** 2 + (s.xy[p, 1] - cy) ** 2
        return float(np.sum(s.mass[p] * (r2 + 0.4 * s.radius[p] ** 2)))

    @property
    def torsion(self) -> Any:
        """The measured torsional stiffness with its protocol's numbers
        (:class:`granex.dem.torsion.TorsionalStiffness`; measured on first use, in a LAMMPS
        instance of its own: the bed's next run re-settles it)."""
        if self._torsion is None:
            self._torsion = self.torsion_protocol(self)
        return self._torsion

    @property
    def torsional_stiffness(self) -> float:
        """The bed's torsional stiffness about the probe's axis, k_bed [N m/rad], measured by
        turning the held probe by a small angle (:func:`granex.dem.torsion.torsional_stiffness`).
        """
        return float(self.torsion.stiffness)

    def diagnostics(self) -> dict[str, Any]:
        """Inputs and settled-bed diagnostics as plain numbers (for attrs)."""
        return {
            "dimensions": 2, "n_grains": self.n_grains, "grain_diameter": self.grain_diameter,
            "bed_seed": str(self.seed) if self.seed is not None else "none",
            "polydispersity": self.polydispersity, "density": self.density,
            "youngs_modulus": self.youngs_modulus, "poisson_ratio": self.poisson_ratio,
            "normal_stiffness": self.normal_stiffness,
            "tangential_stiffness": self.tangential_stiffness,
            "damping_rate": self.damping_rate, "friction": self.friction,
            "restitution": self.restitution, "width": self.width,
            "probe_radius": self.probe_radius, "probe_height": self.probe_height,
            "probe_disks": self.probe_disks, "g": self.g,
            "contact_time": self.contact_time, "timestep_max": self.timestep,
            "packing_fraction": self.packing_fraction, "coordination": self.coordination,
            "rattler_fraction": self.rattler_fraction,
            "contact_deflection": self.contact_deflection, "max_overlap": self.max_overlap,
            "depth": self.depth, "layers_above": self.layers_above,
            "probe_inertia": self.probe_inertia,
            "bed_resonance_frequency": self.resonance_frequency,
            "settle_time": self.state.settle_time, "settled": int(self.state.settled),
        }

    def __repr__(self) -> str:
        return (f"Bed(n_grains={self.n_grains}, grain_diameter={self.grain_diameter!r}, "
                f"seed={self.seed!r})")


BED_CLASSES[Bed.dimensions] = Bed


def _read_atoms(lmp: Any, dimensions: int = 2) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """(positions, radius, mass, kind) of every atom, ordered by id, on every rank."""
    return (gather(lmp, "x", 3)[:, :dimensions], gather(lmp, "radius"), gather(lmp, "rmass"),
            gather(lmp, "type", integer=True))
