"""Small helpers shared by the workflows (private to :mod:`granex.workflows`).

Warnings collected as text, a progress bar that may be absent, closing figures, and the
inverse of the model's tau_x(Upsilon) used to place series and fitting ranges.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import brentq

import granex
from granex import laws, units
from granex._validation import available_memory
from granex.errors import GranexWarning
from granex.model import ExtremeEventModel

__all__ = ["NoBar", "progress_bar", "advance", "quiet", "close_all", "ln_tau_of", "upsilon_for_tau",
           "rare_event_range", "clip_tau_axis", "default_output_dir", "replaced_note",
           "available_memory"]


class NoBar:
    """A progress bar that shows nothing (tqdm's update/set_description/close, n, total)."""

    n = 0
    total = None

    def update(self, n: int = 1) -> None:
        pass

    def set_description(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass


def progress_bar(total: int | None, enabled: bool, desc: str = "granex reproduce",
                 unit: str = "step"):
    """A tqdm bar on stderr with ``total`` steps, or :class:`NoBar` when disabled.

    Never on stdout, and off when stderr is not a terminal (tqdm's ``disable=None``): a
    pipe, a log file or click's test runner sees nothing of it.
    """
    if not enabled:
        return NoBar()
    try:
        from tqdm.auto import tqdm  # lazy: only a run with a progress bar needs it
    except ImportError:  # tqdm is a dependency, but a progress bar is never essential
        return NoBar()
    return tqdm(total=total, desc=desc, unit=unit, leave=False, disable=None, file=sys.stderr,
                unit_scale=unit != "step", dynamic_ncols=True)


def advance(bar: Any) -> Callable[[int, int], None]:
    """A ``progress(done, total)`` callback of the core (e.g. :func:`granex.simulate.vibration`)
    that moves ``bar``."""
    def update(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    return update


def quiet(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[Any, list[str]]:
    """Call ``fn`` and collect granex warnings as text instead of printing them."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GranexWarning)
        out = fn(*args, **kwargs)
    texts = [f"{w.category.__name__}: {w.message}" for w in caught
             if issubclass(w.category, GranexWarning)]
    return out, sorted(set(texts))


def close_all() -> None:
    """Close every matplotlib figure, if pyplot was ever imported."""
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")


def ln_tau_of(law: str, upsilon: np.ndarray, params: Mapping[str, float]) -> np.ndarray:
    """ln tau [ln s] of the law ``law`` of :mod:`granex.laws` at ``upsilon`` [m^1/2]."""
    return np.asarray(laws.get_law(law)(upsilon, **dict(params)), dtype=float)


def upsilon_for_tau(m: ExtremeEventModel, tau: float, f_s: float) -> float:
    """The Upsilon [m^1/2] where the model's exact tau_x at f_s equals ``tau`` [s].

    ``log_tau`` is monotone in Upsilon, so a bracketing root finder between just above
    Upsilon0 and the Gamma = gamma_f limit finds it.
    """
    target = math.log(tau)
    lo = math.sqrt(m.a0) * (1 + 1e-9)
    hi = float(units.upsilon_from_gamma(m.gamma_f, f_s)) * (1 - 1e-9)

    def h(u: float) -> float:
        return float(m.log_tau(u * u, f_s)) - target

    if h(hi) > 0:
        raise ValueError(f"tau_x = {tau!r} s is not reached at f_s = {f_s!r} Hz below Gamma = "
                         f"{m.gamma_f!r}")
    return brentq(h, lo, hi, xtol=1e-14, rtol=1e-12)


def rare_event_range(m: ExtremeEventModel, f_s: float) -> tuple[float, float]:
    """Upsilon from 1.5 Upsilon0 up to where the fracture probability per cycle reaches 0.1."""
    tau0 = float(m.tau0(f_s))
    return 1.5 * math.sqrt(m.a0), upsilon_for_tau(m, tau0 / 0.1, f_s) * (1 - 1e-9)


def replaced_note(out: Any, replaced: Any) -> str:
    """The line saying which files of a previous granex output were replaced ("" if none)."""
    names = list(replaced)
    if not names:
        return ""
    shown = ", ".join(names[:6]) + (f" and {len(names) - 6} more" if len(names) > 6 else "")
    return f"replaced {len(names)} file(s) of the previous granex output in {out}: {shown}"


def clip_tau_axis(ax: Any, ln_tau: np.ndarray) -> None:
    """Limit a tau axis to the finite part of ``ln_tau``, at most 1e9 s."""
    finite = ln_tau[np.isfinite(ln_tau)]
    if finite.size:
        ax.set_ylim(math.exp(finite.min()) / 3, math.exp(min(finite.max(), math.log(1e9))))


def default_output_dir(file: str | os.PathLike, suffix: str) -> Path:
    """Where a command writes the results of ``file`` when no ``--out`` is given.

    ``FILE's stem + suffix`` next to the input where that folder is writable and not inside the
    installed granex package (the shipped examples live there); otherwise the same name in the
    working directory.
    """
    src = Path(file)
    name = src.stem + suffix
    parent = src.resolve().parent
    package = Path(granex.__file__).resolve().parent
    inside_package = parent == package or package in parent.parents
    if not inside_package and os.access(parent, os.W_OK | os.X_OK):
        return src.with_name(name)
    return Path(name)
