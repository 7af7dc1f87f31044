"""Fitting relaxation laws, comparing them, and testing the control parameter.

- :func:`fit_law`: weighted least squares of a law of :mod:`granex.laws` in ln tau, with
  automatic starting values, standard errors, profile-likelihood intervals, AIC/AICc/BIC;
- :func:`bootstrap`: residual or case bootstrap of a fit;
- :func:`compare_laws`: laws ranked by AICc with Akaike weights, delta-BIC and a verdict
  ("decisive": delta-AICc > 10, "weak": 2..10, "indistinguishable": < 2, or when the
  runner-up fits at least as well and loses on its parameter count alone);
- :func:`discrimination`: how far the range must extend before two laws can be told apart;
- :func:`collapse`: tau = f_s^-kappa g(a_s^lambda omega_s^mu), the control-parameter test;
- :func:`collapse_exponent`: PRE 64's test, the n that collapses tau on Gamma^n/(2 pi f_s);
- :func:`fit_model`: the exact extreme-event model, identifiable combinations and material;
  :func:`effective_vft`: the VFT-p law a model's own exact curve looks like;
- :func:`fit_compaction`, :func:`compare_compaction`, :func:`compaction_discrimination`: the
  compaction laws rho(t) (``kww``, ``knight_log``) fitted in rho, ranked, and how long one must
  tap to tell them apart;
- :func:`fit_diffusion`: the diffusion laws of the paper's Fig. 1b inset, D = D0 exp(-B/x).

The core is pure: arrays in, frozen results out; ``report()`` methods give text. A fit that
does not converge raises :class:`granex.errors.FitError`.
"""
# ruff: noqa: F401

from granex.fit._bootstrap import BootstrapResult, bootstrap
from granex.fit._collapse import CollapseResult, collapse
from granex.fit._collapse_exponent import PRE64_EXPONENT_RANGE, CollapseExponent, collapse_exponent
from granex.fit._compaction import (
    CompactionFit,
    compaction_discrimination,
    compare_compaction,
    fit_compaction,
)
from granex.fit._compare import (
    DECISIVE,
    VERDICT_RULES,
    WEAK,
    Comparison,
    ComparisonRow,
    Discrimination,
    compare_laws,
    discrimination,
    fit_degeneracies,
    verdict,
    verdict_legend,
)
from granex.fit._diffusion import fit_diffusion
from granex.fit._law_fit import fit_law, fit_vft_p
from granex.fit._model_fit import ModelFit, effective_vft, fit_model
from granex.fit._result import FitResult

__all__ = [
    "DECISIVE",
    "PRE64_EXPONENT_RANGE",
    "VERDICT_RULES",
    "WEAK",
    "BootstrapResult",
    "CollapseExponent",
    "CollapseResult",
    "CompactionFit",
    "Comparison",
    "ComparisonRow",
    "Discrimination",
    "FitResult",
    "ModelFit",
    "bootstrap",
    "collapse",
    "collapse_exponent",
    "compaction_discrimination",
    "compare_compaction",
    "compare_laws",
    "discrimination",
    "effective_vft",
    "fit_compaction",
    "fit_degeneracies",
    "fit_diffusion",
    "fit_law",
    "fit_model",
    "fit_vft_p",
    "verdict",
    "verdict_legend",
]
