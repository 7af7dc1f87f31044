"""The fracture probability per cycle ``S_n(x)`` by method, and where its asymptotic forms hold.

The three methods of :class:`~granex.model.ExtremeEventModel` (see :mod:`granex.model`) as pure
functions of the reduced threshold ``x``, the fluctuations per cycle ``n`` and the parent law;
the model calls them on its own ``x_f`` and ``n``.
"""

from __future__ import annotations

import warnings
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from granex import evt
from granex.errors import AsymptoticValidityWarning

__all__ = ["METHODS", "Method", "ASYMPTOTIC_Z_MIN", "ASYMPTOTIC_MAX_DECADES", "log_s_n",
           "check_asymptotic_validity", "log_fracture"]

Method = Literal["exact", "gumbel", "paper"]

METHODS: tuple[str, ...] = ("exact", "gumbel", "paper")

#: The asymptotic methods are trusted where the reduced threshold ``z = (x_f - c_n)/d_n``
#: exceeds this (the paper's ``z >> 1``, as in :func:`granex.evt.asymptotic_diagnostic`): there
#: the Gumbel and exponential-tail forms agree to better than 2.5 % (``1 - exp(-e^-z)`` vs
#: ``e^-z``).
ASYMPTOTIC_Z_MIN: float = 3.0
#: ... and where they agree with the exact ``1 - F^n`` to within this many decades.
ASYMPTOTIC_MAX_DECADES: float = 1.0


def log_s_n(x: NDArray, n: NDArray, method: str, parent: evt.Parent,
            kind: Literal["galambos", "quantile"]) -> NDArray[np.float64]:
    """``ln S_n(x)`` (``-inf`` at ``x = +inf``); ``n >= 1``, and ``n > 1`` when asymptotic.

    Parameters
    ----------
    x : ndarray
        Reduced threshold ``x_f`` (dimensionless), broadcast against ``n``.
    n : ndarray or float
        Fluctuations per cycle.
    method : {"exact", "gumbel", "paper"}
        See :mod:`granex.model`.
    parent : granex.evt.Parent
        Law of the standardised fluctuations.
    kind : {"galambos", "quantile"}
        Norming constants of the asymptotic methods.

    Returns
    -------
    ndarray
        Broadcast shape of ``x`` and ``n``.
    """
    if method == "exact":
        return np.asarray(evt.log_exceedance(x, n, parent), dtype=np.float64)
    if np.any(n <= 1.0):
        raise ValueError(
            f"method {method!r} needs more than one fluctuation per cycle (its norming "
            f"constants diverge at n = 1); n = 1 at {int(np.sum(n <= 1.0))} point(s): "
            "use method 'exact'"
        )
    if method == "gumbel":
        fn = evt.log_gumbel_exceedance
    else:
        fn = evt.log_exponential_tail_exceedance
    return np.asarray(fn(x, n, parent, kind=kind), dtype=np.float64)


def check_asymptotic_validity(x: NDArray, n: NDArray, method: str, parent: evt.Parent,
                              kind: Literal["galambos", "quantile"], stacklevel: int) -> None:
    """Warn where method ``"gumbel"`` or ``"paper"`` is outside its validity.

    Same arguments as :func:`log_s_n` (``x`` and ``n`` at the plastic points only), plus the
    ``stacklevel`` of the warning.

    Warns
    -----
    AsymptoticValidityWarning
        At points where ``(x_f - c_n)/d_n <=`` :data:`ASYMPTOTIC_Z_MIN` or where the method
        differs from the exact ``1 - F^n`` by more than :data:`ASYMPTOTIC_MAX_DECADES` decades.
    """
    if method == "exact" or x.size == 0:
        return
    diag = evt.asymptotic_diagnostic(x, n, parent, kind=kind,
                                     validity_threshold=ASYMPTOTIC_Z_MIN,
                                     tolerance_decades=ASYMPTOTIC_MAX_DECADES)
    z = np.atleast_1d(diag.reduced)
    err = (diag.gumbel_error_decades if method == "gumbel"
           else diag.exponential_tail_error_decades)
    decades = np.abs(np.atleast_1d(err))
    low_z = ~np.atleast_1d(diag.valid)
    off = decades > ASYMPTOTIC_MAX_DECADES
    if low_z.any() or off.any():
        parts = []
        if low_z.any():
            parts.append(
                f"{int(low_z.sum())} point(s) have (x_f - c_n)/d_n <= {ASYMPTOTIC_Z_MIN:g} "
                f"(min {float(z.min()):.3g})"
            )
        if off.any():
            parts.append(
                f"{int(off.sum())} point(s) differ from the exact 1 - F^n by more than "
                f"{ASYMPTOTIC_MAX_DECADES:g} decade(s) (up to {float(decades.max()):.3g})"
            )
        warnings.warn(
            f"method {method!r} is outside its validity: {'; '.join(parts)}",
            AsymptoticValidityWarning,
            stacklevel=stacklevel,
        )


def log_fracture(x: NDArray, n: NDArray | float, plastic: NDArray, method: str,
                 parent: evt.Parent, kind: Literal["galambos", "quantile"],
                 stacklevel: int) -> NDArray[np.float64]:
    """``ln S`` per cycle (``-inf`` where elastic) at reduced thresholds ``x`` (``+inf`` where
    elastic), ``n`` fluctuations and the ``plastic`` mask (same shape as ``x``); other arguments
    as in :func:`log_s_n` and :func:`check_asymptotic_validity` (``stacklevel`` counted from
    this function's caller); the method is checked."""
    if method == "exact":
        return log_s_n(x, n, method, parent, kind)
    if not plastic.any():
        return np.full(plastic.shape, -np.inf)
    n_plastic = np.broadcast_to(n, plastic.shape)[plastic]
    out = log_s_n(x, np.where(plastic, n, 2.0), method, parent, kind)
    out = np.where(plastic, out, -np.inf)
    check_asymptotic_validity(x[plastic], n_plastic, method, parent, kind, stacklevel + 1)
    return out
