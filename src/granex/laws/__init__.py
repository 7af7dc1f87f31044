"""Laws as plain functions (tau(upsilon), compaction rho(t), diffusion D) and their registry.

Every law here maps a control variable ``upsilon`` to the natural log of a relaxation time:

=============  =====================================================  =====================
name           law                                                    parameters
=============  =====================================================  =====================
``vft``        tau = A exp[B / (upsilon - upsilon0)]                  A, B, upsilon0
``vft_p``      tau = A exp[B / (upsilon - upsilon0)^p]                A, B, upsilon0, p
``arrhenius``  tau = A exp(B / upsilon)                               A, B
``sqrt_vft``   tau = A exp[B / sqrt(upsilon^2 - upsilon0^2)]          A, B, upsilon0
``model``      tau = tau0 / S_n(x_f), the exact extreme-event model   A, B, upsilon0, beta
=============  =====================================================  =====================

Each is the function of its name, but ``model``: :func:`model_law` (:mod:`granex.model` is the
model's own package).

Beside these relaxation-time laws, the registry holds laws of other observables, each declaring
its independent variable and observable (:attr:`Law.variable`, :attr:`Law.observable`):

- ``kww`` (t -> rho): rho = rho_inf - (rho_inf - rho_0) exp[-(t/tau)^beta];
  parameters rho_inf, rho_0, tau, beta (Philippe & Bideau 2002);
- ``knight_log`` (t -> rho): rho = rho_inf - (rho_inf - rho_0) / [1 + B ln(1 + t/tau)];
  parameters rho_inf, rho_0, B, tau (Knight et al. 1995);
- ``diffusion`` (upsilon -> D): D = D0 exp(-B / upsilon); parameters D0, B;
- ``diffusion_gamma`` (gamma -> D): D = D0 exp(-B / sqrt(Gamma)); parameters D0, B.

Compaction laws (observable ``"rho"``, a packing fraction or a density, returned as is, not in
logs) take the time or tap number ``t`` (>= 0, any unit; ``tau`` carries it) and share the form
``rho(t) = rho_inf + (rho_0 - rho_inf) phi(t)`` with a relaxation function ``phi(0) = 1``,
``phi(inf) = 0`` (:attr:`Law.relaxation`): ``rho_0`` is the density at ``t = 0`` and ``rho_inf``
the one the law approaches. For ``knight_log`` these are Knight et al.'s ``rho_f = rho_inf`` and
``Delta rho_inf = rho_inf - rho_0`` (Phys. Rev. E 51, 3957 (1995), with ``t`` the number of taps);
``kww`` is the stretched exponential of Philippe & Bideau (Europhys. Lett. 60, 677 (2002)), whose
``beta`` is the stretching exponent (not a parent shape). The diffusion laws (observable ``"D"``,
returned as ln D) are those of the inset of Fig. 1b of D'Anna et al. (2003): with Upsilon =
sqrt(a_s) and Gamma = a_s omega_s^2/g, ``sqrt(Gamma) = omega_s Upsilon / sqrt(g)``, so at fixed f_s
the two are one law in two variables (``B_gamma = B_upsilon omega_s / sqrt(g)``).
:func:`laws_for` selects the laws of one observable; :func:`granex.fit.fit_law` takes the
``"tau"`` ones only.

The relaxation-time laws are not tied to the granular control parameter: ``upsilon`` may be
Upsilon = sqrt(a_s) [m^1/2] (the paper) or, say, a temperature [K] (glass-forming liquids).
``A`` carries the unit of tau (s for a relaxation time; the laws work for a viscosity too);
``B`` carries the unit of ``upsilon`` to the power 1 (``vft``, ``arrhenius``, ``sqrt_vft``), ``p``
(``vft_p``), or is that of ``sqrt_vft`` for ``model``.

Below (and at) ``upsilon0`` every law returns ``+inf``: the medium is elastic, nothing relaxes. The
result is never NaN. ``arrhenius`` returns ``+inf`` for ``upsilon <= 0``.

The ``model`` law is the exact extreme-event model of D'Anna et al. (EPL 61, 60 (2003)) with a
stretched-exponential parent of shape ``beta`` (``beta = 2`` is the Gaussian), written in the
combinations the data can identify. With ``Upsilon = sqrt(a_s)``, ``a0 = upsilon0^2``, the
fracture threshold in units of the fluctuation width is

    x_f = theta_f / sigma = (theta_f/theta_el) upsilon0 / sqrt(upsilon^2 - upsilon0^2)
        = B / [sqrt(2 ln n) sqrt(upsilon^2 - upsilon0^2)],

and tau = tau0 / S_n(x_f), S_n = 1 - F(x_f)^n, with tau0 = A n^2 / sqrt(4 pi ln n). ``A`` and
``B`` are thus defined exactly as in the paper's closed form (``sqrt_vft``, Gaussian Galambos
constants at the chosen ``n``, whatever ``beta``), as in
:meth:`granex.model.ExtremeEventModel.from_vft_parameters` for the Gaussian; the model's method
"paper" is that closed form, from which the exact law differs by orders of magnitude in the far
tail. ``n`` (fluctuations per cycle) is held fixed (default :data:`MODEL_N`): it trades off with
theta_f/theta_el and shapes the curve only weakly (near saturation), so it is an option of the
law rather than a fitted parameter.

:data:`LAWS` is the registry (name -> :class:`Law`); tests are parametrised over it, so a law
added there is tested at once.
"""

from granex.laws.compaction import knight_log, kww
from granex.laws.diffusion import diffusion, diffusion_gamma
from granex.laws.registry import COMPACTION_LAWS, DEFAULT_LAWS, LAWS, Law, get_law, laws_for
from granex.laws.tau import (
    MODEL_N,
    PAPER_FIG1B,
    PAPER_FIG1B_UPSILON_RANGE,
    arrhenius,
    model_law,
    model_ln_tau,
    sqrt_vft,
    vft,
    vft_p,
)

__all__ = [
    "COMPACTION_LAWS",
    "DEFAULT_LAWS",
    "LAWS",
    "MODEL_N",
    "PAPER_FIG1B",
    "PAPER_FIG1B_UPSILON_RANGE",
    "Law",
    "arrhenius",
    "diffusion",
    "diffusion_gamma",
    "get_law",
    "knight_log",
    "kww",
    "laws_for",
    "model_ln_tau",
    "model_law",
    "sqrt_vft",
    "vft",
    "vft_p",
]
