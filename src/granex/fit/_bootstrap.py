"""The bootstrap of a fit: :func:`bootstrap` (residual or case) and :class:`BootstrapResult`."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from granex._repr import short_repr
from granex._validation import check_choice, check_scalar
from granex.errors import FitError
from granex.fit._checks import check_confidence
from granex.fit._result import FitResult

__all__ = ["BootstrapResult", "bootstrap"]


# -------------------------------------------------------------------------------- bootstrap


@dataclass(frozen=True, eq=False)
class BootstrapResult:
    """Bootstrap distributions of the free parameters of a fit.

    Attributes
    ----------
    samples : mapping
        name -> ndarray, shape (n_ok,): refitted values, one per successful resample.
    mean, std : mapping
        name -> mean and standard deviation (ddof=1) of the samples.
    intervals : mapping
        name -> (low, high) percentile interval at level ``confidence``.
    confidence : float
    n_boot, n_failed : int
        Resamples drawn, and resamples whose refit failed (left out of ``samples``).
    kind : str
        "residual" or "case".
    seed : int, SeedSequence or None
        The seed given.
    """

    samples: Mapping[str, NDArray]
    mean: Mapping[str, float]
    std: Mapping[str, float]
    intervals: Mapping[str, tuple[float, float]]
    confidence: float
    n_boot: int
    n_failed: int
    kind: str
    seed: object


    def __repr__(self) -> str:
        """The headline numbers only, no arrays (``.report()``: the detail)."""
        return short_repr(self, kind=self.kind, n_boot=self.n_boot, n_failed=self.n_failed,
                          mean=dict(self.mean), std=dict(self.std))


def bootstrap(result: FitResult, n_boot: int = 200, kind: Literal["residual", "case"] = "residual",
              seed: int | np.random.SeedSequence | None = None, confidence: float = 0.95
              ) -> BootstrapResult:
    """Residual or case bootstrap of a fit from :func:`fit_law` (or collapse / fit_model).

    ``"residual"``: new data ``ln tau*_i = m_i + sigma_i r*_i``, with ``m`` the fitted curve and
    ``r*`` drawn with replacement from the standardised residuals ``(ln tau_i - m_i)/sigma_i``
    (sigma_i = 1 without sigma), centred and inflated by ``sqrt(N/(N - k))`` for the degrees of
    freedom the fit used. ``"case"``: the N points are drawn with replacement (resamples with
    no more distinct points than parameters count as failed). Each resample is refitted from
    the original optimum with the same law, fixed parameters, bounds and sigma convention.

    Parameters
    ----------
    result : FitResult
    n_boot : int
        Number of resamples (>= 2).
    kind : {"residual", "case"}
    seed : int or numpy.random.SeedSequence, optional
        Seed of ``numpy.random.default_rng``.
    confidence : float
        Level of the percentile intervals.

    Returns
    -------
    BootstrapResult
    """
    check_choice("kind", kind, ("residual", "case"))
    nb = int(check_scalar("n_boot", n_boot, minimum=2))
    confidence = check_confidence(confidence)
    if result._refit is None:
        raise ValueError("this result cannot be refitted (no refit recipe)")
    rng = np.random.default_rng(seed)
    n, k = result.ndata, result.nvarys
    s = np.ones(n) if result.sigma is None else result.sigma
    model = result.y + result.residual
    r = -result.residual / s
    r = (r - r.mean()) * math.sqrt(n / (n - k)) if n > k else r - r.mean()
    draws = {name: [] for name in result.free}
    failed = 0
    for _ in range(nb):
        if kind == "residual":
            x, y, sig = result.x, model + s * r[rng.integers(0, n, n)], result.sigma
        else:
            idx = rng.integers(0, n, n)
            if np.unique(idx).size <= k:
                failed += 1
                continue
            x, y = result.x[idx], result.y[idx]
            sig = None if result.sigma is None else result.sigma[idx]
        try:
            fit = result._refit(x, y, sig)
        except (FitError, ValueError):
            failed += 1
            continue
        for name in result.free:
            draws[name].append(fit.params[name])
    samples = {name: np.asarray(v) for name, v in draws.items()}
    if min((v.size for v in samples.values()), default=0) < 2:
        raise FitError(f"bootstrap: only {nb - failed} of {nb} resamples could be refitted")
    q = 100 * (1 - confidence) / 2
    return BootstrapResult(
        samples=MappingProxyType(samples),
        mean=MappingProxyType({kk: float(v.mean()) for kk, v in samples.items()}),
        std=MappingProxyType({kk: float(v.std(ddof=1)) for kk, v in samples.items()}),
        intervals=MappingProxyType({kk: (float(np.percentile(v, q)),
                                         float(np.percentile(v, 100 - q)))
                                    for kk, v in samples.items()}),
        confidence=confidence,
        n_boot=nb,
        n_failed=failed,
        kind=kind,
        seed=seed,
    )
