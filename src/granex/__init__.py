"""granex: the extreme-event model of glassy relaxation in weakly vibrated granular media.

D'Anna, Mayor, Gremaud, Barrat & Loreto, Europhys. Lett. 61, 60 (2003): a macroscopic
rearrangement of a weakly vibrated granular medium happens when the largest of the angular
fluctuations excited in one shaking cycle exceeds a threshold, so the relaxation time is the
inverse of an extreme-value probability.

What granex is not: a plotting library or a GUI. The core (``units``, ``evt``, ``model``,
``simulate``, ``analysis``, ``laws``, ``fit``) computes on arrays; files, figures, sweeps, the
interactive page and the ``granex`` command live at the edge (``io``, ``plots``, ``workflows``,
``sweep``, ``explore``, ``cli``).

Submodules are imported lazily, so ``import granex`` stays cheap and ``granex.evt`` works
(:func:`lazy_submodules`, granex's one way to import a package's submodules on first use).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

__version__ = "0.1.0"

_SUBMODULES = (
    "units",
    "evt",
    "model",
    "laws",
    "simulate",
    "instrument",
    "analysis",
    "fit",
    "sweep",
    "explore",
    "workflows",
    "io",
    "plots",
    "cli",
    "errors",
    "dem",
)

__all__ = ["__version__", *_SUBMODULES]


def lazy_submodules(package: str, names: tuple[str, ...]) -> Callable[[str], Any]:
    """A module ``__getattr__`` (PEP 562) importing ``package.NAME`` for each of ``names``."""
    def getattr_(name: str) -> Any:
        if name in names:
            return importlib.import_module(f"{package}.{name}")
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    return getattr_


__getattr__ = lazy_submodules(__name__, _SUBMODULES)


def __dir__() -> list[str]:
    return sorted(__all__)
