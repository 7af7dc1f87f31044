"""Shaking variables of the extreme-event model and unit strings at the boundary.

Everything inside granex is SI: amplitudes ``a_s`` in m, frequencies ``f_s`` in Hz, times in s,
angles in rad. This module holds the maps between the shaking variables

- the angular frequency ``omega_s = 2 pi f_s`` [rad/s],
- the reduced peak acceleration ``Gamma = a_s omega_s**2 / g`` (dimensionless),
- the control parameter ``Upsilon = b sqrt(Gamma) / omega_s = b sqrt(a_s / g)``; with the paper's
  choice ``b = sqrt(g)`` this is ``Upsilon = sqrt(a_s)`` [m^1/2],

their inverses, and :func:`parse_quantity`, which turns strings such as ``"20um"`` or ``"10min"``
into SI floats for the command line.

Every function is vectorised (NumPy broadcasting) and returns a Python float when all its inputs
are scalars. Negative or non-finite amplitudes, and non-positive or non-finite frequencies, raise
:class:`ValueError` naming the argument.

Examples
--------
>>> from granex import units
>>> round(units.amplitude(1.0, 113.0) * 1e6, 1)   # Gamma = 1 at 113 Hz, in um
19.5
>>> round(units.amplitude_from_upsilon(1.37e-4) * 1e9, 1)   # Upsilon0 of the paper, in nm
18.8
"""

from __future__ import annotations

import math
import re
from decimal import Decimal
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from granex._validation import broadcast_together, check_positive, check_scalar, scalar_or_array

__all__ = [
    "G",
    "omega",
    "frequency_from_omega",
    "gamma",
    "amplitude",
    "frequency",
    "upsilon",
    "amplitude_from_upsilon",
    "gamma_from_upsilon",
    "upsilon_from_gamma",
    "parse_quantity",
    "UNITS",
    "ANGLE_UNITS",
    "C_UNITS",
    "PAPER_C",
    "PAPER_JUMP",
    "REFERENCE_FREQUENCY",
    "LENGTH_UNITS",
    "TIME_UNITS",
    "FREQUENCY_UNITS",
    "unit_factor",
]

G: float = 9.81
"""Standard gravity used throughout granex [m/s^2] (the paper's value)."""


def _amplitudes(name: str, a_s: ArrayLike) -> NDArray[np.float64]:
    return check_positive(name, a_s, strict=False)


def _frequencies(name: str, f_s: ArrayLike) -> NDArray[np.float64]:
    return check_positive(name, f_s)


def _g(g: float) -> float:
    return check_scalar("g", g, positive=True)


def _b(b: float | None, g: float) -> float:
    return math.sqrt(g) if b is None else check_scalar("b", b, positive=True)


def omega(f_s: ArrayLike) -> float | NDArray[np.float64]:
    """Angular frequency ``omega_s = 2 pi f_s``.

    Parameters
    ----------
    f_s : array_like
        Shaking frequency [Hz], > 0 and finite; any shape.

    Returns
    -------
    float or ndarray
        ``omega_s`` [rad/s], same shape as ``f_s``.
    """
    f = _frequencies("f_s", f_s)
    return scalar_or_array(2.0 * np.pi * f, f_s)


def frequency_from_omega(omega_s: ArrayLike) -> float | NDArray[np.float64]:
    """Inverse of :func:`omega`: ``f_s = omega_s / (2 pi)`` [Hz] from ``omega_s`` [rad/s] > 0."""
    w = _frequencies("omega_s", omega_s)
    return scalar_or_array(w / (2.0 * np.pi), omega_s)


def gamma(a_s: ArrayLike, f_s: ArrayLike, g: float = G) -> float | NDArray[np.float64]:
    """Reduced peak acceleration ``Gamma = a_s (2 pi f_s)**2 / g``.

    Parameters
    ----------
    a_s : array_like
        Shaking amplitude [m], >= 0 and finite.
    f_s : array_like
        Shaking frequency [Hz], > 0 and finite; broadcast against ``a_s``.
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float or ndarray
        ``Gamma`` (dimensionless), of the broadcast shape of ``a_s`` and ``f_s``.
    """
    a, f = broadcast_together(a_s=_amplitudes("a_s", a_s), f_s=_frequencies("f_s", f_s))
    gg = _g(g)
    return scalar_or_array(a * (2.0 * np.pi * f) ** 2 / gg, a_s, f_s)


def amplitude(gamma: ArrayLike, f_s: ArrayLike, g: float = G) -> float | NDArray[np.float64]:
    """Inverse of :func:`gamma` in the amplitude: ``a_s = Gamma g / (2 pi f_s)**2``.

    Parameters
    ----------
    gamma : array_like
        Reduced peak acceleration, >= 0 and finite.
    f_s : array_like
        Shaking frequency [Hz], > 0 and finite; broadcast against ``gamma``.
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float or ndarray
        ``a_s`` [m], of the broadcast shape.
    """
    gam, f = broadcast_together(gamma=check_positive("gamma", gamma, strict=False),
                                f_s=_frequencies("f_s", f_s))
    gg = _g(g)
    return scalar_or_array(gam * gg / (2.0 * np.pi * f) ** 2, gamma, f_s)


def frequency(gamma: ArrayLike, a_s: ArrayLike, g: float = G) -> float | NDArray[np.float64]:
    """Inverse of :func:`gamma` in the frequency: ``f_s = sqrt(Gamma g / a_s) / (2 pi)``.

    Parameters
    ----------
    gamma : array_like
        Reduced peak acceleration, > 0 and finite.
    a_s : array_like
        Shaking amplitude [m], > 0 and finite; broadcast against ``gamma``.
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float or ndarray
        ``f_s`` [Hz], of the broadcast shape.
    """
    gam, a = broadcast_together(gamma=check_positive("gamma", gamma),
                                a_s=check_positive("a_s", a_s))
    gg = _g(g)
    return scalar_or_array(np.sqrt(gam * gg / a) / (2.0 * np.pi), gamma, a_s)


def upsilon(a_s: ArrayLike, b: float | None = None, g: float = G) -> float | NDArray[np.float64]:
    """Control parameter ``Upsilon = b sqrt(a_s / g)``.

    This equals ``b sqrt(Gamma) / omega_s`` for any frequency. With the default ``b = sqrt(g)``
    (the paper's choice) ``Upsilon = sqrt(a_s)``.

    Parameters
    ----------
    a_s : array_like
        Shaking amplitude [m], >= 0 and finite.
    b : float, optional
        Scale of the control parameter [m/s]; defaults to ``sqrt(g)``.
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float or ndarray
        ``Upsilon`` [m^1/2 for the default b], same shape as ``a_s``.
    """
    a = _amplitudes("a_s", a_s)
    gg = _g(g)
    bb = _b(b, gg)
    if b is None:
        # b = sqrt(g): Upsilon = sqrt(a_s) exactly, without the rounding of sqrt(g)/sqrt(g).
        return scalar_or_array(np.sqrt(a), a_s)
    return scalar_or_array(bb * np.sqrt(a / gg), a_s)


def amplitude_from_upsilon(upsilon: ArrayLike, b: float | None = None,
                           g: float = G) -> float | NDArray[np.float64]:
    """Inverse of :func:`upsilon`: ``a_s = g (Upsilon / b)**2`` (``Upsilon**2`` for the default b).

    Parameters
    ----------
    upsilon : array_like
        Control parameter, >= 0 and finite.
    b : float, optional
        Scale of the control parameter [m/s]; defaults to ``sqrt(g)``.
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float or ndarray
        ``a_s`` [m], same shape as ``upsilon``.
    """
    ups = check_positive("upsilon", upsilon, strict=False)
    gg = _g(g)
    bb = _b(b, gg)
    if b is None:
        return scalar_or_array(ups**2, upsilon)
    return scalar_or_array(gg * (ups / bb) ** 2, upsilon)


def upsilon_from_gamma(gamma: ArrayLike, f_s: ArrayLike, b: float | None = None,
                       g: float = G) -> float | NDArray[np.float64]:
    """``Upsilon = b sqrt(Gamma) / omega_s`` from the reduced acceleration and the frequency.

    Parameters
    ----------
    gamma : array_like
        Reduced peak acceleration, >= 0 and finite.
    f_s : array_like
        Shaking frequency [Hz], > 0 and finite; broadcast against ``gamma``.
    b, g : float
        As in :func:`upsilon`.

    Returns
    -------
    float or ndarray
        ``Upsilon``, of the broadcast shape.
    """
    gam, f = broadcast_together(gamma=check_positive("gamma", gamma, strict=False),
                                f_s=_frequencies("f_s", f_s))
    gg = _g(g)
    bb = _b(b, gg)
    return scalar_or_array(bb * np.sqrt(gam) / (2.0 * np.pi * f), gamma, f_s)


def gamma_from_upsilon(upsilon: ArrayLike, f_s: ArrayLike, b: float | None = None,
                       g: float = G) -> float | NDArray[np.float64]:
    """Inverse of :func:`upsilon_from_gamma`: ``Gamma = (Upsilon omega_s / b)**2``.

    Parameters
    ----------
    upsilon : array_like
        Control parameter, >= 0 and finite.
    f_s : array_like
        Shaking frequency [Hz], > 0 and finite; broadcast against ``upsilon``.
    b, g : float
        As in :func:`upsilon`.

    Returns
    -------
    float or ndarray
        ``Gamma``, of the broadcast shape.
    """
    ups, f = broadcast_together(upsilon=check_positive("upsilon", upsilon, strict=False),
                                f_s=_frequencies("f_s", f_s))
    gg = _g(g)
    bb = _b(b, gg)
    return scalar_or_array((ups * 2.0 * np.pi * f / bb) ** 2, upsilon, f_s)


# --------------------------------------------------------------------------- unit strings

_MICRO = ("u", "\u00b5", "\u03bc")  # ASCII u, micro sign, Greek small mu

#: The angle units of a measured series, and the factor that turns a value in each into rad
#: (the one angle-unit table of granex: :mod:`granex.io` and :mod:`granex.analysis` use it).
ANGLE_UNITS: dict[str, float] = {"rad": 1.0, "mrad": 1e-3, "urad": 1e-6, "nrad": 1e-9,
                                 "deg": math.pi / 180}

#: The units of a calibration C (of 1/|theta(f)|^2 = C tau_x) and the factor to rad^-2 s: a
#: level in rad^2/Hz is this many of C's level unit (the one C-unit table of granex).
C_UNITS: dict[str, float] = {"mrad^-2 s": 1e6, "rad^-2 s": 1.0}

#: Frequency [Hz] at which C is defined: the fitted 1/f^2 law's level there gives tau_x.
REFERENCE_FREQUENCY: float = 1.0

#: The paper's calibration constant C ~ 2 pi 1500 mrad^-2 s at REFERENCE_FREQUENCY (D'Anna et
#: al., EPL 61, 60, 2003), in C_units "mrad^-2 s": granex's one copy of it.
PAPER_C: float = 2.0 * math.pi * 1500.0

#: The rms jump [rad] for which a compound-Poisson walk has the paper's C: a walk of jumps of
#: rms J every tau_x has |theta(f)|^2 = J^2 / (2 pi^2 f^2 tau_x), so C = 2 pi^2 f_ref^2 / J^2.
PAPER_JUMP: float = math.sqrt(2.0 * math.pi**2 * REFERENCE_FREQUENCY**2
                              / (PAPER_C * C_UNITS["mrad^-2 s"]))

#: Length units and the factor to m (amplitudes a_s; also Upsilon's m^1/2 as their square root).
LENGTH_UNITS: dict[str, float] = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "nm": 1e-9,
                                  "pm": 1e-12, "km": 1e3}

#: Time units and the factor to s (time stamps of a series, relaxation times).
TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9, "min": 60.0,
                                "h": 3600.0, "d": 86400.0}

#: Frequency units and the factor to Hz.
FREQUENCY_UNITS: dict[str, float] = {"Hz": 1.0, "mHz": 1e-3, "kHz": 1e3, "MHz": 1e6}


def _exponent_or_factor(factor: float) -> int | float:
    """The decimal exponent of a power of ten (applied exactly), else the factor itself."""
    exponent = round(math.log10(factor))
    return exponent if factor == 10.0**exponent else factor


def _with_micro(table: dict[str, float]) -> dict[str, int | float]:
    """The table as exponents-or-factors, its ``u`` prefix also written with a micro sign/mu."""
    out: dict[str, int | float] = {}
    for sym, factor in table.items():
        out[sym] = _exponent_or_factor(factor)
        if sym.startswith("u") and len(sym) > 1:
            for p in _MICRO[1:]:
                out[p + sym[1:]] = out[sym]
    return out


# An int is a decimal exponent (applied exactly, so "20um" is the float nearest 2e-5); a float
# is a plain factor.
_BASE_UNITS: dict[str, tuple[str, dict[str, int | float]]] = {
    "m": ("a length", _with_micro(LENGTH_UNITS)),
    "Hz": ("a frequency", _with_micro(FREQUENCY_UNITS)),
    "s": ("a time", _with_micro(TIME_UNITS)),
    "rad": ("an angle", _with_micro(ANGLE_UNITS)),
}

UNITS: dict[str, tuple[str, ...]] = {k: tuple(v[1]) for k, v in _BASE_UNITS.items()}
"""The unit strings :func:`parse_quantity` understands, by SI base unit."""

_SYMBOL_TO_BASE: dict[str, str] = {sym: base for base, (_, table) in _BASE_UNITS.items()
                                   for sym in table}

def unit_factor(symbol: str, unit: Literal["m", "Hz", "s", "rad"]) -> float:
    """The factor that turns a value in the unit ``symbol`` into the SI unit ``unit``.

    ``symbol`` is one of :data:`UNITS` ``[unit]`` (case-sensitive; surrounding blanks ignored;
    micro as ``u``, ``\u00b5`` or ``\u03bc``), e.g. ``unit_factor("ms", "s") == 1e-3``.

    Raises
    ------
    ValueError
        An unknown symbol, or one of another dimension (the message says which).
    """
    if not isinstance(unit, str) or unit not in _BASE_UNITS:
        raise ValueError(f"unit must be one of {', '.join(map(repr, _BASE_UNITS))}; got {unit!r}")
    what, table = _BASE_UNITS[unit]
    sym = symbol.strip() if isinstance(symbol, str) else symbol
    if not isinstance(sym, str) or sym not in table:
        other = _SYMBOL_TO_BASE.get(sym) if isinstance(sym, str) else None
        if other is not None and other != unit:
            raise ValueError(f"unit {symbol!r} is {_BASE_UNITS[other][0]}, not {what}")
        raise ValueError(f"unknown unit {symbol!r} for {what}; known: {', '.join(table)}")
    factor = table[sym]
    return factor if isinstance(factor, float) else float(Decimal(1).scaleb(factor))


_NUMBER = re.compile(
    r"^\s*(?P<num>[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*(?P<unit>\S*)\s*$"
)


def parse_quantity(text: str | float | int, unit: Literal["m", "Hz", "s", "rad"], *,
                   name: str | None = None, allow_negative: bool = False) -> float:
    """Parse a number with an optional unit into a float in the SI unit ``unit``.

    A bare number is taken to be in ``unit`` already. Understood units (case-sensitive; the
    prefix micro may be written ``u``, ``\u00b5`` or ``\u03bc``):

    - ``"m"``: ``m, cm, mm, um, nm, pm, km``
    - ``"Hz"``: ``Hz, mHz, kHz, MHz``
    - ``"s"``: ``s, ms, us, ns, min, h, d``
    - ``"rad"``: ``rad, mrad, urad, nrad, deg``

    Parameters
    ----------
    text : str or float
        e.g. ``"20um"``, ``"20 \u00b5m"``, ``"2e-5"``, ``"0.1kHz"``, ``"10min"``, ``"2mrad"``.
        A Python number is accepted as is (already in ``unit``).
    unit : {"m", "Hz", "s", "rad"}
        The SI unit the result is expressed in; a unit of another dimension is an error.
    name : str, optional
        Name of the quantity for error messages (e.g. a CLI option).
    allow_negative : bool
        Accept negative values (default False: amplitudes, frequencies and durations are >= 0).

    Returns
    -------
    float
        The value in ``unit``.

    Raises
    ------
    ValueError
        If the text is not a number with a known unit, the unit has the wrong dimension, or the
        value is non-finite or (unless allowed) negative. The message quotes the text and names
        the expected unit.

    Examples
    --------
    >>> parse_quantity("20um", "m")
    2e-05
    >>> parse_quantity("10min", "s")
    600.0
    """
    if not isinstance(unit, str) or unit not in _BASE_UNITS:
        raise ValueError(f"unit must be one of {', '.join(map(repr, _BASE_UNITS))}; got {unit!r}")
    what, table = _BASE_UNITS[unit]
    label = f"{name} " if name else "text "
    if isinstance(text, (int, float, np.integer, np.floating)) and not isinstance(text, bool):
        value = float(text)
        number = None
        symbol = unit
    elif isinstance(text, str):
        match = _NUMBER.match(text)
        if match is None:
            raise ValueError(
                f"{label}{text!r} is not a number with a unit; expected {what} in {unit!r} "
                f"such as '2e-5' or '20{next(iter(k for k in table if k != unit), unit)}'"
            )
        number = match.group("num")
        value = float(number)
        symbol = match.group("unit") or unit
        if symbol not in table:
            other = _SYMBOL_TO_BASE.get(symbol)
            if other is not None:
                raise ValueError(
                    f"{label}{text!r} is {_BASE_UNITS[other][0]} (unit {symbol!r}); expected "
                    f"{what} in {unit!r}"
                )
            raise ValueError(
                f"{label}{text!r} has the unknown unit {symbol!r}; expected {what} in {unit!r} "
                f"(one of {', '.join(table)})"
            )
    else:
        raise ValueError(f"{label}must be a string or a number, got {text!r}")
    if not math.isfinite(value):
        raise ValueError(f"{label}{text!r} must be finite (expected {what} in {unit!r})")
    if value < 0 and not allow_negative:
        raise ValueError(f"{label}{text!r} must be >= 0 (expected {what} in {unit!r})")
    factor = table[symbol]
    if isinstance(factor, float):
        result = value * factor
    elif number is None:
        result = value
    else:
        # Shift the decimal string exactly: 20 * 1e-6 would be 1.9999999999999998e-05.
        result = float(Decimal(number).scaleb(factor))
    # the written number may lie outside the double range although its digits are finite
    # ("1e306km" overflows, "1e-400m" underflows to 0): refuse rather than return inf or 0
    if not math.isfinite(result):
        raise ValueError(f"{label}{text!r} is too large: it overflows a double in {unit!r} "
                         f"(expected {what} in {unit!r})")
    if result == 0 and (Decimal(number) != 0 if number is not None else value != 0):
        raise ValueError(f"{label}{text!r} is too small: it underflows to 0 in {unit!r} "
                         f"(expected {what} in {unit!r})")
    return result
