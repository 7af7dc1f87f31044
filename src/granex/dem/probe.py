"""The probe: the bed's ring of disks (2-D) or cylinder of spheres (3-D) as one rigid body on a
torsion spring about the z axis (perpendicular to the 2-D plane; vertical in 3-D).

The probe is a LAMMPS ``fix rigid single`` body with its centre of mass held (``force * off off
off``) and only the rotation about z free (``torque * off off on``). The torsion spring and
its damper act on the ring's atoms through native per-atom fixes (:func:`probe_commands`):
``T = -k sin(theta) - c dtheta/dt``, all inside LAMMPS, no Python per step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from granex._validation import check_int, check_scalar
from granex.dem.bed import PROBE, Bed
from granex.dem.lammps_env import new_instance

__all__ = ["TorsionProbe", "torsion_probe", "probe_with_stiffness", "probe_commands",
           "ringdown"]


@dataclass(frozen=True)
class TorsionProbe:
    """A torsion oscillator: the ring's inertia with a spring and a viscous damper.

    Attributes
    ----------
    inertia : float
        Moment of inertia I of the ring about its centre [kg m^2].
    stiffness : float
        Spring constant k [N m/rad].
    damping : float
        Damping constant c [N m s/rad].
    """

    inertia: float
    stiffness: float
    damping: float

    @property
    def frequency(self) -> float:
        """Undamped free frequency ``sqrt(k/I) / 2 pi`` [Hz]."""
        return math.sqrt(self.stiffness / self.inertia) / (2.0 * math.pi)

    @property
    def period(self) -> float:
        """Undamped free period ``2 pi sqrt(I/k)`` [s]."""
        return 2.0 * math.pi * math.sqrt(self.inertia / self.stiffness)

    @property
    def damping_ratio(self) -> float:
        """``c / (2 sqrt(k I))``."""
        return self.damping / (2.0 * math.sqrt(self.stiffness * self.inertia))


def torsion_probe(bed: Bed, frequency: float, damping_ratio: float = 0.5) -> TorsionProbe:
    """The spring and damper giving the bed's ring a free frequency and damping ratio.

    Parameters
    ----------
    bed : Bed
    frequency : float
        Undamped free frequency of the ring alone on its spring [Hz], > 0.
    damping_ratio : float
        ``c / (2 sqrt(k I))``, >= 0.
    """
    f = check_scalar("probe_frequency", frequency, positive=True)
    z = check_scalar("probe_damping_ratio", damping_ratio, minimum=0.0)
    inertia = bed.probe_inertia
    k = inertia * (2.0 * math.pi * f) ** 2
    return TorsionProbe(inertia=inertia, stiffness=k, damping=2.0 * z * math.sqrt(k * inertia))


def probe_with_stiffness(bed: Bed, stiffness: float, damping_ratio: float = 0.5
                         ) -> TorsionProbe:
    """The bed's probe on a spring of the given stiffness [N m/rad] and damping ratio."""
    k = check_scalar("probe_stiffness", stiffness, positive=True)
    z = check_scalar("probe_damping_ratio", damping_ratio, minimum=0.0)
    inertia = bed.probe_inertia
    return TorsionProbe(inertia=inertia, stiffness=k, damping=2.0 * z * math.sqrt(k * inertia))


def probe_commands(bed: Bed, probe: TorsionProbe) -> list[str]:
    """LAMMPS commands making the ring a rigid body on its spring; defines ``v_theta`` [rad].

    The spring is ``fix spring/self`` on the ring's atoms (each tied to its settled position
    with ``K = k / (N R^2)``): with the centre held, the torque is ``-k sin(theta)`` (``-k
    theta`` to 1e-7 at mrad angles) and the energy ``k (1 - cos theta)``. The damper is ``fix
    viscous`` on the same atoms, ``gamma = c / (N R^2)``: torque ``-c dtheta/dt``. Both are
    native per-atom fixes, so nothing is parsed per step (an equal-style torque through
    ``fix addtorque`` costs tens of microseconds a step, as much as the whole contact force
    of a small bed). The angle ``v_theta`` is that of the first ring atom about the ring's
    centre relative to its settled direction, in (-pi, pi], evaluated only when sampled.
    """
    s = bed.state
    ring = np.flatnonzero(s.kind == PROBE)
    cx, cy = bed.probe_center
    rr = (s.xy[ring, 0] - cx) ** 2 + (s.xy[ring, 1] - cy) ** 2
    first = int(ring[int(np.argmax(rr))])     # the first atom farthest from the axis
    ref = first + 1  # LAMMPS ids are 1 + index in id order
    x0, y0 = float(s.xy[first, 0] - cx), float(s.xy[first, 1] - cy)
    r2 = float(np.sum(rr))
    dx, dy = f"(x[{ref}]-{cx!r})", f"(y[{ref}]-{cy!r})"
    cmds = ["fix prb probe rigid single force * off off off torque * off off on",
            f"fix spr probe spring/self {probe.stiffness / r2!r} xy"]
    if probe.damping > 0:
        cmds.append(f"fix dmp probe viscous {probe.damping / r2!r}")
    cmds.append(
        f"variable theta equal atan2({x0!r}*{dy}-{y0!r}*{dx},{x0!r}*{dx}+{y0!r}*{dy})")
    return cmds


def ringdown(bed: Bed, probe: TorsionProbe, omega0: float, duration: float,
             sample_rate: float) -> xr.DataArray:
    """The ring alone on its spring (grains deleted), started at theta = 0 with spin omega0.

    A check of the probe's mechanics in LAMMPS against ``theta(t) = (omega0/omega_d)
    exp(-zeta omega_n t) sin(omega_d t)``.

    Parameters
    ----------
    bed : Bed
    probe : TorsionProbe
    omega0 : float
        Initial angular velocity [rad/s].
    duration, sample_rate : float
        [s], [Hz].

    Returns
    -------
    xarray.DataArray
        theta(time) [rad], time from 0.
    """
    w0 = check_scalar("omega0", omega0)
    duration = check_scalar("duration", duration, positive=True)
    rate = check_scalar("sample_rate", sample_rate, positive=True)
    lmp = new_instance()
    try:
        bed._build(lmp)
        # compress no: keep the ring's ids (v_theta names one); compressing renumbers the
        # atoms rank by rank under MPI
        cmds = ["delete_atoms group grains compress no", *bed.unplane_commands(),
                *probe_commands(bed, probe), *bed.plane_commands()]
        lmp.commands_list(cmds)
        nlocal = lmp.extract_global("nlocal")  # each rank spins the ring atoms it owns
        types = np.asarray(lmp.numpy.extract_atom("type")[:nlocal])
        x = lmp.numpy.extract_atom("x")
        v = lmp.numpy.extract_atom("v")
        cx, cy = bed.probe_center
        p = types == PROBE
        v[:nlocal][p, 0] = -w0 * (x[:nlocal][p, 1] - cy)
        v[:nlocal][p, 1] = w0 * (x[:nlocal][p, 0] - cx)
        dt = min(bed.timestep, probe.period / 200.0)
        every = max(1, int(round(1.0 / (rate * dt))))
        dt = 1.0 / (rate * every)
        n = check_int("samples", int(duration * rate), 1)
        lmp.commands_list([f"timestep {dt!r}", f"fix rec all vector {every} v_theta",
                           f"run {n * every}"])
        theta = np.array([lmp.extract_fix("rec", 0, 1, k) for k in range(n + 1)])
    finally:
        lmp.close()
    t = np.arange(n + 1) / rate
    da = xr.DataArray(theta, dims=("time",), coords={"time": t}, name="theta",
                      attrs={"units": "rad", "long_name": "ring angle, grains removed",
                             "omega0": w0, "stiffness": probe.stiffness,
                             "damping": probe.damping, "inertia": probe.inertia})
    da["time"].attrs.update(units="s", long_name="time")
    return da

