"""The bed's torsional stiffness about the probe's axis, and the probe's static torque response.

Two protocols that do not share code, so that one checks the other:

- :func:`torsional_stiffness` (displacement-controlled): the probe, held (its atoms are not
  integrated), is turned by +theta0 at a constant rate (``fix move rotate``: the grains see
  the surface's velocity, so their tangential contact springs load as in a real rotation),
  the grains relax, the torque they exert is read; then it is turned to -theta0 and read
  again. ``k_bed = -(T(+theta0) - T(-theta0)) / (2 theta0)``: the residual torque of the
  settled bed cancels. theta0 defaults to a tenth of the contact deflection over the probe's
  radius, so that the contacts stick (tangential force ``k_t u << mu k_n delta``).
- :func:`static_response` (force-controlled): the probe is free on its torsion spring (a
  ``fix rigid`` body, :mod:`granex.dem.probe`); the settled bed's residual torque on it
  (read first) is balanced by a constant counter-torque, then a torque +T is applied (``fix
  addtorque``) and the angle it settles to read, then -T. ``(theta(+T) - theta(-T)) / 2 =
  T / (K + k_bed)`` if the bed is the linear spring the first protocol measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granex._validation import check_int, check_scalar
from granex.dem.bed import Bed
from granex.dem.probe import TorsionProbe, probe_commands, probe_with_stiffness

__all__ = ["TorsionalStiffness", "torsional_stiffness", "StaticResponse", "static_response"]


@dataclass(frozen=True)
class TorsionalStiffness:
    """The bed's measured torsional stiffness about the probe's axis.

    Attributes
    ----------
    stiffness : float
        ``k_bed`` [N m/rad].
    angle : float
        theta0 [rad].
    torque_plus, torque_minus : float
        Torque of the grains on the probe at +theta0 and -theta0 [N m].
    torque_settled : float
        The settled bed's residual torque on the probe [N m].
    """

    stiffness: float
    angle: float
    torque_plus: float
    torque_minus: float
    torque_settled: float


def _default_angle(bed: Bed) -> float:
    return 0.1 * bed.contact_deflection / (bed.probe_radius * bed.grain_diameter)


def _relax_steps(bed: Bed, dt: float, periods: float) -> int:
    return max(50, int(round(periods / bed.resonance_frequency / dt)))


def torsional_stiffness(bed: Bed, angle: float | None = None,
                        relax_periods: float = 5.0) -> TorsionalStiffness:
    """Measure the bed's torsional stiffness by turning the held probe (module docstring).

    Parameters
    ----------
    bed : Bed
    angle : float, optional
        theta0 [rad], > 0; default ``0.1 delta / (probe_radius d)``.
    relax_periods : float
        Time the grains relax after each turn, in periods of the bed's vertical mode
        (:attr:`Bed.resonance_frequency`); the turn itself takes one.
    """
    theta0 = _default_angle(bed) if angle is None else check_scalar("angle", angle,
                                                                     positive=True)
    relax_periods = check_scalar("relax_periods", relax_periods, positive=True)
    cx, cy = bed.probe_center
    dt = bed.timestep
    n_turn = _relax_steps(bed, dt, 1.0)
    n_relax = _relax_steps(bed, dt, relax_periods)
    lmp = bed.settled_instance()
    try:
        lmp.commands_list(["variable tq equal torque(probe,z)", "run 0 post no"])
        t_settled = float(lmp.extract_variable("tq", None, 0))
        torques = []
        for turn in (theta0, -2.0 * theta0):
            period = 2.0 * math.pi * n_turn * dt / abs(turn)
            axis = "1" if turn > 0 else "-1"
            lmp.commands_list([
                f"fix turn probe move rotate {cx!r} {cy!r} 0.0 0 0 {axis} {period!r}",
                f"run {n_turn} post no", "unfix turn", "velocity probe set 0.0 0.0 0.0",
                f"run {n_relax} post no"])
            torques.append(float(lmp.extract_variable("tq", None, 0)))
    finally:
        lmp.close()
    k = -(torques[0] - torques[1]) / (2.0 * theta0)
    return TorsionalStiffness(stiffness=k, angle=theta0, torque_plus=torques[0],
                              torque_minus=torques[1], torque_settled=t_settled)


@dataclass(frozen=True)
class StaticResponse:
    """The free probe's angle under a constant torque +T, then -T.

    Attributes
    ----------
    angle : float
        ``(theta(+T) - theta(-T)) / 2`` [rad], each the mean over the last quarter of its phase.
    angle_spread : float
        Largest standard deviation of the angle over those quarters [rad].
    torque : float
        T [N m].
    residual_torque : float
        The settled bed's torque on the held probe, balanced throughout [N m].
    probe : TorsionProbe
        The probe's spring, damper and inertia.
    theta : ndarray, shape (2, samples + 1)
        The angle every ``sample_every`` steps in the +T and the -T phase [rad].
    """

    angle: float
    angle_spread: float
    torque: float
    residual_torque: float
    probe: TorsionProbe
    theta: np.ndarray


def static_response(bed: Bed, torque: float, spring_stiffness: float, *,
                    damping_ratio: float = 1.0, periods: float = 15.0,
                    samples: int = 200) -> StaticResponse:
    """Apply a constant torque +T, then -T, to the free probe on its spring (module docstring).

    Parameters
    ----------
    bed : Bed
    torque : float
        T [N m], > 0.
    spring_stiffness : float
        K [N m/rad], > 0, of the probe's spring.
    damping_ratio : float
        Of the probe's own damper, ``c / (2 sqrt(K I))``.
    periods : float
        Length of each phase in periods of the probe alone on its spring.
    samples : int
        Angle samples per phase.
    """
    m = check_scalar("torque", torque, positive=True)
    k = check_scalar("spring_stiffness", spring_stiffness, positive=True)
    z = check_scalar("damping_ratio", damping_ratio, minimum=0.0)
    periods = check_scalar("periods", periods, positive=True)
    samples = check_int("samples", samples, 8)
    probe = probe_with_stiffness(bed, k, z)
    dt = min(bed.timestep, probe.period / 200.0)
    every = max(1, int(round(periods * probe.period / dt / samples)))
    lmp = bed.settled_instance()
    try:
        lmp.commands_list(["variable tq equal torque(probe,z)", "run 0 post no"])
        residual = float(lmp.extract_variable("tq", None, 0))
        lmp.commands_list([f"timestep {dt!r}", *bed.unplane_commands(),
                           *probe_commands(bed, probe), *bed.plane_commands()])
        phases = []
        for sign in (1.0, -1.0):
            lmp.commands_list([f"fix tq probe addtorque 0.0 0.0 {sign * m - residual!r}",
                               f"fix rec all vector {every} v_theta",
                               f"run {every * samples}"])
            # fix vector samples the run's first step too
            phases.append([lmp.extract_fix("rec", 0, 1, i) for i in range(samples + 1)])
            lmp.commands_list(["unfix rec", "unfix tq"])
    finally:
        lmp.close()
    theta = np.asarray(phases)
    tail = theta[:, -max(2, samples // 4):]
    return StaticResponse(angle=float(0.5 * (tail[0].mean() - tail[1].mean())),
                          angle_spread=float(tail.std(axis=1).max()), torque=m,
                          residual_torque=residual, probe=probe, theta=theta)


Bed.torsion_protocol = staticmethod(torsional_stiffness)  # what bed.torsion measures by
