"""The named materials: :func:`default_material`, :func:`rate_material`, :func:`paper_material`.

How they were chosen, and what the choice does not show: docs/notes/materials.md (the criterion,
:func:`granex.workflows.facts.material_criterion`, and ``scripts/calibrate_default_material.py``,
which reproduces every number quoted there).
"""

from __future__ import annotations

import math

from granex import evt
from granex.laws import PAPER_FIG1B
from granex.model.extreme_event import ExtremeEventModel
from granex.units import PAPER_JUMP

__all__ = ["default_material", "rate_material", "paper_material", "named_materials"]

#: The constants of :func:`default_material`: :func:`granex.fit.fit_model` (stretched-exponential
#: parent, coupling "fixed" with n = 3, a fixed attempt time) fitted to the paper's Fig. 1b law on
#: 200 points of its whole range, Upsilon = 5e-4 .. 2e-3 m^1/2 (granex 0.2's calibration; one
#: point of a flat valley, see docs/notes/materials.md).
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

#: The calibration of :func:`rate_material`: one attempt per shaking cycle, fluctuations at a
#: fixed rate, stretched-exponential parent, fitted by least squares in ln tau to the paper's
#: Fig. 1b law at 50, 113 and 200 Hz at once on the criterion's domain
#: (:func:`granex.workflows.facts.criterion_domain`; ``scripts/calibrate_default_material.py``).
_RATE_Q = (-8.444415693276326, -5.542942682876041, 8.09794670710238, 1.0815436218732248)

#: The paper's own Gaussian reading (:func:`paper_material`).
_PAPER_N = 3.0
_PAPER_THETA_EL = 5.0e-5  # rad
_PAPER_RATIO = 15.2  # theta_f / theta_el


def default_material() -> ExtremeEventModel:
    """granex's default: a fixed attempt time, stretched-exponential fluctuations.

    Fitted (:func:`granex.fit.fit_model`) to the paper's Fig. 1b law on its whole range
    (``beta = 1.086``, ``a0 = 49.3 nm``, ``theta_f/theta_el = 17.28``, ``tau_0 = 1.036 ms``,
    ``n = 3``): one point of a flat valley, kept as the default for continuity, not because the
    data prefer it to :func:`rate_material`. The criterion, each mechanism's rms against the
    paper's curve and the valley: docs/notes/materials.md (the documentation site).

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
    """The paper's own reading: Gaussian fluctuations, n = 3 per cycle, one attempt per cycle.

    ``a0 = Upsilon0^2 = 18.77 nm`` (the paper's Fig. 1b Upsilon0), ``n = 3``,
    ``theta_el = 5e-5 rad``, ``theta_f = 15.2 theta_el = 7.6e-4 rad``, attempt ``"cycle"``
    (granex 0.1's default material). ``n`` and the ratio come from a least-squares fit of the
    exact ``ln tau_x`` at 113 Hz to the paper's curve on 200 points of
    ``Upsilon = 4e-4 .. 2e-3 m^1/2`` (integer ``n`` scanned, ratio free: n = 3 gives the smallest
    residual; rms 0.45 there). By the criterion of :func:`default_material` (rms of ``ln tau``
    on Upsilon = 5e-4 .. 1.02e-3 m^1/2) it misses the paper's curve by 0.40 / 0.45 / 1.01 at
    50 / 113 / 200 Hz: at the stated 113 Hz its Gaussian tail bends the curve (effective VFT
    exponent about 1.6, not 0.95, :func:`granex.fit.effective_vft`), and its per-cycle
    attempt makes tau scale as ``1/f_s``, so over an assumed 50-200 Hz it cannot follow one curve.
    PRE 64's collapse exponent of its curves: 0.55, inside the published 0.5-0.6.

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




def rate_material() -> ExtremeEventModel:
    """A named alternative: one attempt per shaking cycle, fluctuations at a fixed rate.

    Coupling ``"rate"``: a cycle holds ``n = rate/f_s`` fluctuations (``rate = 3288 /s``: 29
    per cycle at 113 Hz), so in the far tail ``tau ~ 1/(rate sf(x_f))`` does not depend on
    ``f_s`` although the attempt is once per cycle; stretched-exponential parent
    (``beta = 1.082``), ``a0 = 46.3 nm``, ``theta_f/theta_el = 18.2``. Fitted (least squares in
    ``ln tau``) to the paper's Fig. 1b law at 50, 113 and 200 Hz at once on the criterion's
    domain (:func:`granex.workflows.facts.material_criterion`): it follows the paper's law as
    well as :func:`default_material` by that criterion. ``theta_f`` as in
    :func:`default_material` (the paper's calibration C at 1 Hz).

    Returns
    -------
    ExtremeEventModel
    """
    ln_u0, ln_c, ln_rate, beta = _RATE_Q
    ratio = math.exp(ln_c - ln_u0)
    return ExtremeEventModel(
        a0=math.exp(2.0 * ln_u0),
        theta_el=_DEFAULT_THETA_F / ratio,
        theta_f=_DEFAULT_THETA_F,
        parent=evt.StretchedExponential(beta),
        coupling="rate",
        rate=math.exp(ln_rate),
        attempt="cycle",
    )


def named_materials() -> dict[str, ExtremeEventModel]:
    """The named materials, by the name of their builder: default, rate and paper."""
    return {"default_material": default_material(), "rate_material": rate_material(),
            "paper_material": paper_material()}
