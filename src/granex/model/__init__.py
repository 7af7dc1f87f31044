"""The extreme-event model of glassy relaxation in weakly vibrated granular media.

D'Anna, Mayor, Gremaud, Barrat & Loreto, Europhys. Lett. 61, 60 (2003). A granular medium is
shaken at amplitude ``a_s`` [m] and frequency ``f_s`` [Hz]. Per shaking cycle:

- elastic regime, ``a_s <= a0``: nothing moves irreversibly; the relaxation time is infinite;
- plastic regime, ``a_s > a0``: the oscillator's angle makes a random walk of
  ``N = (a_s - a0)/a0`` steps of size ``theta_el``, so its fluctuations have the standard
  deviation ``sigma = theta_el sqrt((a_s - a0)/a0)``;
- fracture: when the largest of the ``n`` fluctuations of a cycle exceeds ``theta_f`` the jammed
  configuration breaks. With ``x_f = theta_f/sigma`` and fluctuations ``sigma X_i``, ``X_i`` drawn
  from a parent law of zero mean and unit variance, the probability per cycle is
  ``S_n(x_f) = 1 - F(x_f)^n`` and the relaxation time is ``tau_x = tau_0 / S_n(x_f)``.

The model holds for ``Gamma = a_s (2 pi f_s)^2 / g <= gamma_f`` (about 1); above it the medium is
fluid-like. :class:`ExtremeEventModel` computes every quantity in logs (``tau_x`` spans hundreds
of decades), returns ``+inf`` for ``ln tau`` in the elastic regime and never NaN, and offers three
methods for ``S_n``:

``"exact"``
    ``1 - F(x_f)^n`` through :func:`granex.evt.log_exceedance`, valid everywhere.
``"gumbel"``
    the Gumbel limit ``1 - exp[-exp(-(x_f - c_n)/d_n)]``
    (:func:`granex.evt.log_gumbel_exceedance`) with Galambos' norming constants for the
    Gaussian parent (the paper's) and the quantile constants for the others
    (:attr:`ExtremeEventModel.norming_kind`).
``"paper"``
    the exponential tail ``exp[-(x_f - c_n)/d_n]``
    (:func:`granex.evt.log_exponential_tail_exceedance`); for the Gaussian parent this is the
    paper's ``S_n = n^2/sqrt(4 pi ln n) exp(-x_f sqrt(2 ln n))``, which gives the closed
    form ``tau_x = A exp[B/sqrt(Upsilon^2 - Upsilon0^2)]``
    (:meth:`ExtremeEventModel.vft_parameters`).

Before ``gamma_f`` the fractures may already have stopped being rare: as ``a_s`` grows,
``S_n`` rises to its ceiling ``1 - F(0)^n`` and ``tau_x`` falls to the attempt time.
:meth:`ExtremeEventModel.crossover` gives where ``S_n`` reaches a chosen level (1/2 by default)
and which of the two limits ends the rare-event regime at a given ``f_s`` (:class:`Crossover`);
points beyond ``gamma_f`` carry the regime "fluid", whose compaction the laws ``kww`` and
``knight_log`` (:func:`granex.fit.fit_compaction`) and the parking-lot model
(:func:`granex.simulate.parking_lot`) describe.

The asymptotic methods emit :class:`~granex.errors.AsymptoticValidityWarning` where they are
outside their validity; points in the fluid regime emit :class:`~granex.errors.FluidRegimeWarning`.

The control parameter is the paper's ``Upsilon = sqrt(a_s)`` [m^1/2] (``b = sqrt(g)`` in
:func:`granex.units.upsilon`), so ``Upsilon0 = sqrt(a0)``.
"""

from granex.model.extreme_event import (
    ASYMPTOTIC_MAX_DECADES,
    ASYMPTOTIC_Z_MIN,
    COUPLINGS,
    METHODS,
    ExtremeEventModel,
)
from granex.model.materials import default_material, named_materials, paper_material, rate_material
from granex.model.results import Crossover, EffectiveVFT, VFTParameters

__all__ = [
    "Crossover",
    "ExtremeEventModel",
    "VFTParameters",
    "EffectiveVFT",
    "default_material",
    "named_materials",
    "paper_material",
    "rate_material",
    "METHODS",
    "COUPLINGS",
    "ASYMPTOTIC_Z_MIN",
    "ASYMPTOTIC_MAX_DECADES",
]
