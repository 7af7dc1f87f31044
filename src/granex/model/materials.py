"""The named materials: :func:`default_material` and :func:`paper_material`."""

from __future__ import annotations

from granex import evt
from granex.laws import PAPER_FIG1B
from granex.model.extreme_event import ExtremeEventModel
from granex.units import PAPER_JUMP

__all__ = ["default_material", "paper_material"]

#: The calibration of :func:`default_material`: a fit of the exact model (stretched-exponential
#: parent, coupling "fixed" with n = 3, a fixed attempt time) to the paper's Fig. 1b law on 200
#: points of Upsilon = 5e-4 .. 2e-3 m^1/2 by :func:`granex.fit.fit_model`
#: (``scripts/calibrate_default_material.py`` prints the selection table).
_DEFAULT_N = 3.0
_DEFAULT_BETA = 1.0857644830527187
_DEFAULT_A0 = 4.9320743319689176e-08  # m
_DEFAULT_RATIO = 17.27661288353915  # theta_f / theta_el
_DEFAULT_ATTEMPT = 1.035718644524838e-03  # s
#: theta_f of the default material [rad]: the rms jump of the configuration angle
#: (:func:`granex.simulate.vibration`'s default ``jump``) that makes the paper's calibration
#: C = 2 pi 1500 mrad^-2 s hold at the analysis' reference frequency (1 Hz): a walk of jumps of
#: rms J every tau_x has |theta(f)|^2 = J^2 / (2 pi^2 f^2 tau_x), so C = 2 pi^2 f_ref^2 / J^2,
#: J = sqrt(2 pi^2 (1 Hz)^2 / (2 pi 1500e6 rad^-2 s^-2)) (:data:`granex.units.PAPER_JUMP`).
_DEFAULT_THETA_F = PAPER_JUMP

#: The paper's own Gaussian reading (:func:`paper_material`).
_PAPER_N = 3.0
_PAPER_THETA_EL = 5.0e-5  # rad
_PAPER_RATIO = 15.2  # theta_f / theta_el


def default_material() -> ExtremeEventModel:
    """The material that reproduces the paper's Fig. 1b law at every frequency.

    The paper fits ONE curve ``tau = A exp[B/(Upsilon - Upsilon0)^p]`` (``A = 6.5e-4 s``,
    ``B = 0.0072``, ``p = 0.95``, ``Upsilon0 = 1.37e-4 m^1/2``, :data:`granex.laws.PAPER_FIG1B`)
    to its data at all shaking frequencies: tau depends on ``Upsilon = sqrt(a_s)`` alone.

    How the material was chosen: the exact model was fitted (least squares in ``ln tau``,
    200 points of ``Upsilon = 5e-4 .. 2e-3 m^1/2`` at 30, 60 and 113 Hz, where ``Gamma <= 1``)
    with each combination of parent and attempt mechanism, every other parameter refitted
    (n = 3 where it is a constant); rms of ``ln tau`` at 30 / 60 / 113 Hz:

    ==============================================  =====================
    parent, attempt                                 rms ln tau
    ==============================================  =====================
    Gaussian, one cycle                             1.14 / 0.66 / 0.69
    stretched exp., one cycle                       1.07 / 0.59 / 0.69
    Gaussian, fixed attempt time (a0 -> 0)          0.25 / 0.25 / 0.25
    stretched exp., fixed attempt time (this)       0.003 / 0.003 / 0.003
    Gaussian, fluctuation rate (coupling "rate")    0.55 / 0.36 / 0.29
    stretched exp., fluctuation rate                0.45 / 0.14 / 0.12
    ==============================================  =====================

    A per-cycle attempt cannot collapse the frequencies (tau f_s collapses instead), and the
    Gaussian tail gives the wrong curvature (effective VFT exponent about 1.6, not 0.95); an
    exponential-like tail with a fixed attempt time fits the paper's law to 0.3 % in tau. The
    winning parameters are those of :func:`granex.fit.fit_model` (parent "stretched",
    ``n = 3``): ``beta = 1.086``, ``a0 = 4.93e-8 m`` (``sqrt(a0) = 2.22e-4 m^1/2``: the model's
    elastic threshold, not the paper's VFT-p fit parameter ``Upsilon0``, which belongs to a
    different law), ``theta_f/theta_el = 17.28`` and ``tau_0 = 1.036 ms``. ``n`` trades off with
    ``theta_f/theta_el`` (n = 2 or 5 fit as well: rms 0.002, 0.004) and is kept at 3.

    ``theta_el`` is not identifiable from tau (only ``theta_f/theta_el`` enters): it is set so
    that ``theta_f`` = 4.58e-5 rad, the jump size for which the paper's calibration
    ``C = 2 pi 1500 mrad^-2 s`` holds at the analysis' reference frequency (1 Hz), so that
    :func:`granex.simulate.vibration` followed by :func:`granex.analysis.summarize` with the
    paper's C recovers the simulated tau_x.

    Returns
    -------
    ExtremeEventModel
    """
    return ExtremeEventModel(
        a0=_DEFAULT_A0,
        theta_el=_DEFAULT_THETA_F / _DEFAULT_RATIO,
        theta_f=_DEFAULT_THETA_F,
        n=_DEFAULT_N,
        parent=evt.StretchedExponential(_DEFAULT_BETA),
        coupling="fixed",
        attempt=_DEFAULT_ATTEMPT,
    )


def paper_material() -> ExtremeEventModel:
    """The paper's own reading: Gaussian fluctuations, one attempt per shaking cycle.

    ``a0 = Upsilon0^2 = 18.77 nm`` (the paper's Fig. 1b Upsilon0), ``n = 3``,
    ``theta_el = 5e-5 rad``, ``theta_f = 15.2 theta_el = 7.6e-4 rad``, attempt ``"cycle"``
    (granex 0.1's default material). ``n`` and the ratio come from a least-squares fit of the
    exact ``ln tau_x`` at 113 Hz to the paper's curve on 200 points of
    ``Upsilon = 4e-4 .. 2e-3 m^1/2`` (integer ``n`` scanned, ratio free: n = 3 gives the smallest
    residual; rms 0.45 there). Over the paper's range ``Upsilon = 5e-4 .. 2e-3 m^1/2`` it misses
    the paper's curve by an rms of 0.43 in ``ln tau`` at 113 Hz, 0.80 at 60 Hz and 1.43 at
    30 Hz: its per-cycle attempt makes tau scale as ``1/f_s`` (at fixed Upsilon its 30 Hz curve
    lies 3.8 times above the 113 Hz one), which contradicts the paper's first fact, and its
    Gaussian tail gives an effective VFT exponent of about 1.6, not 0.95
    (:func:`granex.fit.effective_vft`). Kept as the contrast that it is.

    Returns
    -------
    ExtremeEventModel
    """
    return ExtremeEventModel(
        a0=PAPER_FIG1B["upsilon0"] ** 2,
        theta_el=_PAPER_THETA_EL,
        theta_f=_PAPER_RATIO * _PAPER_THETA_EL,
        n=_PAPER_N,
        parent=evt.Gaussian(),
        coupling="fixed",
        attempt="cycle",
    )


