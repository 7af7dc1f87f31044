"""Input checks shared by the core: each names the argument and the problem.

Every public function of the core validates its inputs with these helpers so that bad input
raises a clear :class:`ValueError` instead of propagating a silent NaN.
"""

from __future__ import annotations

import os

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "MEMORY_FRACTION",
    "as_float_array",
    "available_memory",
    "broadcast_together",
    "check_range",
    "check_choice",
    "check_int",
    "check_memory",
    "check_positive",
    "check_scalar",
    "scalar_or_array",
]


def _describe(values: NDArray) -> str:
    bad = values.ravel()
    if bad.size == 1:
        return repr(float(bad[0]))
    return f"{bad[:3].tolist()!r} ({bad.size} values in all)"


def _walk(value: object, depth: int = 0):
    """The leaves of a (nested) list/tuple, at most 10,000 of them and 32 levels deep."""
    stack, seen = [(value, depth)], 0
    while stack and seen < 10_000:
        item, d = stack.pop()
        if isinstance(item, (list, tuple)) and d < 32:
            stack.extend((v, d + 1) for v in item)
        else:
            seen += 1
            yield item


def _reject_bool_complex(name: str, value: object) -> None:
    """ValueError naming ``name`` if ``value`` is (or holds) a boolean or a complex number."""
    if isinstance(value, (float, int, np.floating, np.integer)) and not isinstance(
            value, (bool, np.bool_)):
        return  # the common scalar case, decided at once
    leaves = _walk(value) if isinstance(value, (list, tuple)) else (value,)
    for leaf in leaves:
        kind = getattr(getattr(leaf, "dtype", None), "kind", None)
        if isinstance(leaf, (bool, np.bool_)) or kind == "b":
            raise ValueError(f"{name} must be a number, got a boolean ({value!r}); "
                             f"write 1 or 0 if a number is meant")
        if isinstance(leaf, (complex, np.complexfloating)) or kind == "c":
            raise ValueError(f"{name} must be real, got a complex number ({value!r}); "
                             f"pass the real part (or the modulus) explicitly")


def as_float_array(name: str, value: ArrayLike, *, allow_nan: bool = False,
                   allow_inf: bool = False) -> NDArray[np.float64]:
    """``value`` as a float64 array, rejecting NaN and infinities unless allowed.

    Booleans (Python or numpy, alone or as the elements of a sequence) and complex numbers are
    refused: ``True`` is not the number 1 to a physicist, and casting a complex value would drop
    its imaginary part.
    """
    _reject_bool_complex(name, value)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if not allow_nan:
        nan = np.isnan(arr)
        if nan.any():
            raise ValueError(f"{name} contains NaN at {int(nan.sum())} position(s)")
    if not allow_inf:
        inf = np.isinf(arr)
        if inf.any():
            raise ValueError(f"{name} must be finite, got {_describe(arr[inf])}")
    return arr


def check_positive(name: str, value: ArrayLike, *, strict: bool = True,
                   allow_inf: bool = False) -> NDArray[np.float64]:
    """``value`` as a float64 array whose entries are all > 0 (>= 0 with ``strict=False``)."""
    arr = as_float_array(name, value, allow_inf=allow_inf)
    bad = arr <= 0 if strict else arr < 0
    if bad.any():
        rel = "> 0" if strict else ">= 0"
        raise ValueError(f"{name} must be {rel}, got {_describe(arr[bad])}")
    return arr


def check_scalar(name: str, value: object, *, positive: bool = False,
                 minimum: float | None = None, exclusive: bool = False) -> float:
    """``value`` as a finite Python float, optionally > 0 or above ``minimum``."""
    arr = as_float_array(name, value)
    if arr.ndim != 0:
        raise ValueError(f"{name} must be a scalar, got an array of shape {arr.shape}")
    x = float(arr)
    if positive and not x > 0:
        raise ValueError(f"{name} must be > 0, got {x!r}")
    if minimum is not None and (x <= minimum if exclusive else x < minimum):
        rel = ">" if exclusive else ">="
        raise ValueError(f"{name} must be {rel} {minimum!r}, got {x!r}")
    return x


def check_range(name: str, pair: object, lo_name: str, hi_name: str,
                unit: str = "") -> tuple[float, float]:
    """``pair`` as floats (lo, hi) with 0 < lo < hi, both finite: a band, a lag window.
    ``lo_name``/``hi_name`` and ``unit`` (e.g. " [s]") name them in the message."""
    try:
        lo, hi = (check_scalar(name, v) for v in pair)  # (refuses bool, complex)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a pair ({lo_name}, {hi_name}), got {pair!r}") from exc
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise ValueError(f"{name} must satisfy 0 < {lo_name} < {hi_name}{unit}, got {pair!r}")
    return lo, hi


def check_int(name: str, value: object, minimum: int) -> int:
    """``value`` as a Python int >= ``minimum``; a non-integer is a ValueError naming ``name``.

    The one integer-argument policy of granex: a Python or numpy integer, or a float holding a
    whole number (``3.0``), is accepted; a bool, a fractional or non-finite value is not.
    """
    if isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    v = check_scalar(name, value, minimum=minimum)
    if v != int(v):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    return int(v)


def check_choice(name: str, value: str, choices: tuple[str, ...] | list[str]) -> str:
    """``value`` if it is one of ``choices``, else a ValueError listing them."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}; got {value!r}")
    return value


def scalar_or_array(result: NDArray, *inputs: ArrayLike):
    """Return a Python float when every input was a scalar, else the array."""
    if all(np.ndim(x) == 0 for x in inputs):
        return float(np.asarray(result).reshape(()))
    return result


def broadcast_together(**arrays: NDArray) -> tuple[NDArray, ...]:
    """``np.broadcast_arrays`` of the keyword arrays, or a ValueError naming them and shapes."""
    try:
        return tuple(np.broadcast_arrays(*arrays.values()))
    except ValueError as exc:
        shapes = ", ".join(f"{k} of shape {np.shape(v)}" for k, v in arrays.items())
        raise ValueError(f"{shapes} do not broadcast together") from exc


#: the share of the available memory one array (a series, say) may take
MEMORY_FRACTION = 0.8


def available_memory() -> int | None:
    """Bytes of memory the system can give a new allocation now (Linux MemAvailable), or None.

    Read from ``/proc/meminfo``; elsewhere the free physical pages (``os.sysconf``); None where
    neither is known (then no memory guard applies).
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return None


def check_memory(need: float, what: str, fix: str) -> None:
    """Refuse (ValueError) to allocate ``need`` bytes when that is more than
    :data:`MEMORY_FRACTION` of :func:`available_memory`; ``what`` says what needs them,
    ``fix`` what to do instead."""
    avail = available_memory()
    if avail is not None and not need <= MEMORY_FRACTION * avail:
        raise ValueError(f"{what}: that needs about {need / 1e9:.3g} GB of memory, more than the "
                         f"{MEMORY_FRACTION * avail / 1e9:.3g} GB it may take "
                         f"({MEMORY_FRACTION:.0%} of the {avail / 1e9:.3g} GB available): {fix}")
