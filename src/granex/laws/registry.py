"""The registry of laws: :class:`Law`, :data:`LAWS`, :func:`laws_for`, :func:`get_law`.

:data:`LAWS` maps a name to a :class:`Law` (its function, parameters, bounds, fast paths and
observable); tests are parametrised over it, so a law added there is tested at once.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex.laws.compaction import (
    compaction_kernel,
    knight_log,
    knight_relaxation,
    kww,
    kww_relaxation,
)
from granex.laws.diffusion import diffusion, diffusion_gamma, diffusion_kernel, inverse_sqrt_basis
from granex.laws.tau import (
    MODEL_N,
    arrhenius,
    arrhenius_basis,
    linear_in_basis,
    model_kernel,
    model_law,
    power_gap_basis,
    power_gap_basis_slope,
    sqrt_vft,
    sqrt_vft_basis,
    sqrt_vft_basis_slope,
    vft,
    vft_basis,
    vft_basis_slope,
    vft_p,
)

__all__ = ["COMPACTION_LAWS", "DEFAULT_LAWS", "LAWS", "Law", "get_law", "laws_for"]


# --------------------------------------------------------------------------------------------
# Registry
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Law:
    """A named law: ``law(x, **params)`` returns its observable (ln of it where logarithmic).

    The relaxation-time laws map ``upsilon`` to ln tau (the defaults of :attr:`variable`,
    :attr:`observable`, :attr:`log_observable`); the compaction laws map ``t`` to rho (not in
    logs), the diffusion laws ``upsilon`` or ``gamma`` to ln D.

    Attributes
    ----------
    name : str
        Registry key.
    function : callable
        The validated public function ``f(upsilon, **params)``.
    param_names : tuple of str
        Parameter names, in order.
    bounds : mapping
        name -> (lower, upper) sensible bounds used by the fits (``A`` must stay > 0).
    formula : str
        The law in words, for reports.
    basis : callable or None
        For laws of the form ln tau = ln A + B g(upsilon; nonlinear): ``g(u, **nonlinear)``
        on a float array (unvalidated, ``+inf`` at or below ``upsilon0``). The fits profile
        ``(ln A, B)`` out exactly through it.
    nonlinear : tuple of str
        The parameters ``g`` depends on (``upsilon0``, ``p``, ``beta``).
    basis_slope : callable or None
        The derivatives of ``g`` in its nonlinear parameters, given ``g``:
        ``slope(u, g, **nonlinear)``, one array per name of :attr:`nonlinear`, in order
        (the fits find the profile's minimum as a root of its derivative, or by Gauss-Newton
        steps on the profiled residual).
    options : mapping
        Fixed keyword options passed to ``function`` (``n`` for ``model``).
    kernel : callable or None
        For laws without a linear ``basis``: an unvalidated ``kernel(u, params, options)`` on
        a float array, the fast path of :meth:`evaluate` inside fits.
    variable : str
        Name of the independent variable: "upsilon" (Upsilon [m^1/2], or a temperature),
        "t" (time or tap number) or "gamma" (Gamma).
    observable : str
        What the law gives: "tau" (a relaxation time), "rho" (a packing fraction or density),
        "D" (a diffusion coefficient).
    log_observable : bool
        True: the function returns the natural log of the observable (ln tau, ln D); False:
        the observable itself (rho).
    relaxation : callable or None
        For compaction laws, ``phi(t, **nonlinear)`` with ``rho = rho_inf + (rho_0 - rho_inf)
        phi``: ``(rho_inf, rho_0)`` enter linearly, which the fits use for starting values.
    units : mapping
        name -> the parameter's unit with Upsilon in m^1/2 ("" dimensionless; a parameter
        left out has its data's unit: a compaction law's rho and t), for reports and printing.
    """

    name: str
    function: Callable[..., NDArray | float]
    param_names: tuple[str, ...]
    bounds: Mapping[str, tuple[float, float]]
    formula: str
    basis: Callable[..., NDArray] | None = None
    nonlinear: tuple[str, ...] = ()
    basis_slope: Callable[..., tuple[NDArray, ...]] | None = None
    options: Mapping[str, object] = field(default_factory=lambda: MappingProxyType({}))
    kernel: Callable[[NDArray, Mapping[str, float], Mapping[str, object]], NDArray] | None = None
    variable: str = "upsilon"
    observable: str = "tau"
    log_observable: bool = True
    relaxation: Callable[..., NDArray] | None = None
    units: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))

    def __call__(self, upsilon: ArrayLike, **params: float) -> NDArray | float:
        """The law at ``upsilon`` (its :attr:`variable`) for the parameters given by name."""
        missing = [k for k in self.param_names if k not in params]
        extra = [k for k in params if k not in self.param_names and k not in self.options]
        if missing:
            raise ValueError(f"law {self.name!r} needs parameter(s) {', '.join(missing)}")
        if extra:
            raise ValueError(
                f"law {self.name!r} has no parameter(s) {', '.join(extra)}; "
                f"its parameters are {', '.join(self.param_names)}"
            )
        return self.function(upsilon, **{**self.options, **params})

    def evaluate(self, u: NDArray, params: Mapping[str, float]) -> NDArray:
        """Unvalidated fast path on a float array (used inside fits)."""
        if self.basis is not None:
            g = self.basis(u, **{k: params[k] for k in self.nonlinear})
            return linear_in_basis(float(np.log(params["A"])), float(params["B"]), g, u,
                                    float(params.get("upsilon0", 0.0)))
        if self.kernel is not None:
            return self.kernel(u, params, self.options)
        return np.asarray(self(u, **params), dtype=np.float64)


_INF = float("inf")
_B_A = {"A": (0.0, _INF), "B": (0.0, _INF)}

LAWS: Mapping[str, Law] = MappingProxyType(
    {
        "vft": Law(
            name="vft",
            function=vft,
            param_names=("A", "B", "upsilon0"),
            units=MappingProxyType({"A": "s", "B": "m^1/2", "upsilon0": "m^1/2"}),
            bounds=MappingProxyType({**_B_A, "upsilon0": (0.0, _INF)}),
            formula="tau = A exp[B / (upsilon - upsilon0)]",
            basis=vft_basis,
            nonlinear=("upsilon0",),
            basis_slope=vft_basis_slope,
        ),
        "vft_p": Law(
            name="vft_p",
            function=vft_p,
            param_names=("A", "B", "upsilon0", "p"),
            units=MappingProxyType({"A": "s", "B": "(m^1/2)^p", "upsilon0": "m^1/2", "p": ""}),
            bounds=MappingProxyType({**_B_A, "upsilon0": (0.0, _INF), "p": (0.05, 20.0)}),
            formula="tau = A exp[B / (upsilon - upsilon0)^p]",
            basis=power_gap_basis,
            nonlinear=("upsilon0", "p"),
            basis_slope=power_gap_basis_slope,
        ),
        "arrhenius": Law(
            name="arrhenius",
            function=arrhenius,
            param_names=("A", "B"),
            units=MappingProxyType({"A": "s", "B": "m^1/2"}),
            bounds=MappingProxyType(dict(_B_A)),
            formula="tau = A exp(B / upsilon)",
            basis=arrhenius_basis,
            nonlinear=(),
        ),
        "sqrt_vft": Law(
            name="sqrt_vft",
            function=sqrt_vft,
            param_names=("A", "B", "upsilon0"),
            units=MappingProxyType({"A": "s", "B": "m^1/4", "upsilon0": "m^1/2"}),
            bounds=MappingProxyType({**_B_A, "upsilon0": (0.0, _INF)}),
            formula="tau = A exp[B / sqrt(upsilon^2 - upsilon0^2)]",
            basis=sqrt_vft_basis,
            nonlinear=("upsilon0",),
            basis_slope=sqrt_vft_basis_slope,
        ),
        "model": Law(
            name="model",
            function=model_law,
            param_names=("A", "B", "upsilon0", "beta"),
            units=MappingProxyType({"A": "s", "B": "m^1/2", "upsilon0": "m^1/2", "beta": ""}),
            bounds=MappingProxyType({**_B_A, "upsilon0": (0.0, _INF), "beta": (0.3, 6.0)}),
            formula=(
                "tau = tau0 / [1 - F_beta(x_f)^n], x_f = B/[sqrt(2 ln n) sqrt(upsilon^2 - "
                "upsilon0^2)], tau0 = A n^2/sqrt(4 pi ln n)"
            ),
            basis=None,
            nonlinear=("upsilon0", "beta"),
            options=MappingProxyType({"n": MODEL_N}),
            kernel=model_kernel,
        ),
        "kww": Law(
            name="kww",
            function=kww,
            param_names=("rho_inf", "rho_0", "tau", "beta"),
            bounds=MappingProxyType({"rho_inf": (0.0, _INF), "rho_0": (0.0, _INF),
                                     "tau": (0.0, _INF), "beta": (0.05, 5.0)}),
            formula="rho = rho_inf - (rho_inf - rho_0) exp[-(t/tau)^beta]",
            nonlinear=("tau", "beta"),
            kernel=compaction_kernel(kww_relaxation, ("tau", "beta")),
            variable="t",
            observable="rho",
            log_observable=False,
            relaxation=kww_relaxation,
        ),
        "knight_log": Law(
            name="knight_log",
            function=knight_log,
            param_names=("rho_inf", "rho_0", "B", "tau"),
            bounds=MappingProxyType({"rho_inf": (0.0, _INF), "rho_0": (0.0, _INF),
                                     "B": (0.0, _INF), "tau": (0.0, _INF)}),
            formula="rho = rho_inf - (rho_inf - rho_0) / [1 + B ln(1 + t/tau)]",
            nonlinear=("B", "tau"),
            kernel=compaction_kernel(knight_relaxation, ("B", "tau")),
            variable="t",
            observable="rho",
            log_observable=False,
            relaxation=knight_relaxation,
        ),
        "diffusion": Law(
            name="diffusion",
            function=diffusion,
            param_names=("D0", "B"),
            units=MappingProxyType({"D0": "rad^2/s", "B": "m^1/2"}),
            bounds=MappingProxyType({"D0": (0.0, _INF), "B": (0.0, _INF)}),
            formula="D = D0 exp(-B / upsilon)",
            kernel=diffusion_kernel(arrhenius_basis),
            variable="upsilon",
            observable="D",
        ),
        "diffusion_gamma": Law(
            name="diffusion_gamma",
            function=diffusion_gamma,
            param_names=("D0", "B"),
            units=MappingProxyType({"D0": "rad^2/s", "B": ""}),
            bounds=MappingProxyType({"D0": (0.0, _INF), "B": (0.0, _INF)}),
            formula="D = D0 exp(-B / sqrt(Gamma))",
            kernel=diffusion_kernel(inverse_sqrt_basis),
            variable="gamma",
            observable="D",
        ),
    }
)


def laws_for(observable: str) -> Mapping[str, Law]:
    """The registered laws of one observable: "tau", "rho" (compaction) or "D" (diffusion)."""
    kinds = sorted({lw.observable for lw in LAWS.values()})
    if observable not in kinds:
        raise ValueError(f"observable must be one of {', '.join(map(repr, kinds))}; "
                         f"got {observable!r}")
    return MappingProxyType({k: v for k, v in LAWS.items() if v.observable == observable})


#: The compaction laws rho(t) of the registry (``laws_for("rho")``).
COMPACTION_LAWS: Mapping[str, Law] = laws_for("rho")

#: The laws compared when none are named, per observable (the one default list of
#: :func:`granex.fit.compare_laws`, :func:`granex.fit.compare_compaction`, ``granex fit`` and
#: ``granex reproduce``).
DEFAULT_LAWS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "tau": ("vft", "vft_p", "arrhenius", "sqrt_vft"),
    "rho": ("kww", "knight_log"),
    "D": ("diffusion",),
})


def get_law(name: str | Law) -> Law:
    """The registered :class:`Law` called ``name`` (a :class:`Law` is returned as is)."""
    if isinstance(name, Law):
        return name
    if not isinstance(name, str) or name not in LAWS:
        raise ValueError(f"law must be one of {', '.join(map(repr, LAWS))}; got {name!r}")
    return LAWS[name]
