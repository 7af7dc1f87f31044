"""Tables for ``granex fit``: relaxation times, compaction and diffusion (see
:mod:`granex.io.read`)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from granex.errors import InputFileError
from granex.io.read.delimited import (
    DIMENSION_WORDS,
    Column,
    check_input_file,
    find_column,
    inspect_layout,
    named_column,
    read_columns,
    read_table,
    split_name,
    unit_factor_of,
    unit_symbols,
)

__all__ = ["ChiTable", "CompactionTable", "DiffusionTable", "TauTable", "read_chi_table",
           "read_compaction_table", "read_diffusion_table", "read_tau_table", "table_kind"]

@dataclass(frozen=True)
class TauTable:
    """Relaxation times read from a table.

    Attributes
    ----------
    a_s : ndarray, shape (n,)
        Shaking amplitude [m] (``upsilon**2`` when the file gave Upsilon).
    upsilon : ndarray, shape (n,)
        Control parameter Upsilon = sqrt(a_s) [m^1/2] (paper's b = sqrt(g)).
    f_s : ndarray, shape (n,) or None
        Forcing frequency [Hz]; None when the file has no ``f_s`` column.
    tau : ndarray, shape (n,)
        Relaxation time [s], all > 0.
    sigma : ndarray, shape (n,) or None
        Standard error of ln tau (dimensionless); None when the file has no error column.
    source : str
        The file it came from.
    columns : dict of str -> str
        Which header each quantity was read from (``{"a_s": "a_s [um]", "tau": "tau [ms]",
        ...}``).
    units : dict of str -> str
        The unit each quantity was read in, as stated in the file (or the SI default).
    ignored : tuple of str
        The headers of the columns not used.
    """

    a_s: NDArray[np.float64]
    upsilon: NDArray[np.float64]
    f_s: NDArray[np.float64] | None
    tau: NDArray[np.float64]
    sigma: NDArray[np.float64] | None
    source: str = ""
    columns: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    ignored: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.tau.size)



# --------------------------------------------------------------------------- tau tables

_TAU_COLUMNS = ("tau", "tau_x", "tau_noise")
_TAU_ERR_COLUMNS = ("tau_err", "tau_error", "dtau", "tau_std", "tau_stderr")
_LN_ERR_COLUMNS = ("sigma_ln_tau", "ln_tau_err", "dlntau")
#: read as the error of ln tau only when it is the one error column (in granex's own
#: synthetic_points.csv, ``sigma`` is the jump size)
_AMBIGUOUS_ERR = ("sigma",)


def read_tau_table(path: str | os.PathLike, *, tau_column: str | None = None,
                   error_column: str | None = None) -> TauTable:
    """Read a table of relaxation times for fitting.

    Parameters
    ----------
    path : path-like
        CSV file (the module's rules) with a header row and the columns
        ``a_s`` [m] *or* ``upsilon`` [m^1/2] (Upsilon = sqrt(a_s), the paper's b = sqrt(g));
        ``tau`` [s] (else ``tau_x``, else ``tau_noise``, the measured tau of granex's own
        ``synthetic_points.csv``); optionally ``f_s`` [Hz] (needed for the collapse test)
        and one error column: ``tau_err`` [s] (standard error of tau; sigma of ln tau is then
        tau_err / tau) or ``sigma_ln_tau`` (standard error of ln tau). Units in the header
        are converted (``a_s [um]``, ``a_s_um``, ``tau [ms]``, ``upsilon [m^1/2]``,
        ``f_s [kHz]``; a ``tau_err`` without a unit is in tau's); other columns are ignored
        (listed in ``ignored``). When both ``a_s`` and ``upsilon`` (or ``a_s`` in two units)
        are given they must agree to 1e-6.
    tau_column, error_column : str, optional
        The relaxation-time and error columns when not the defaults (an error column named
        ``sigma*`` or ``*ln*`` is the error of ln tau, else of tau). ``error_column="none"``
        fits without error bars.

    Returns
    -------
    TauTable

    Raises
    ------
    InputFileError
        A missing column or one of an unknown unit, non-positive tau, a_s or f_s, non-finite
        values, fewer than 2 rows, disagreeing amplitude columns, several error columns.
    """
    p = check_input_file(path)
    lay = inspect_layout(p)
    src = str(p)
    tau, amps, freq, err = _tau_layout(lay, src, tau_column, error_column)
    cols = [tau.index, *(c.index for _, c in amps), *(c.index for c in freq)]
    if err is not None:
        cols.append(err[1].index)
    data = dict(zip(cols, read_columns(lay, cols), strict=True))
    if data[tau.index].size < 2:
        raise InputFileError(f"{src!r} has {'a single row' if data[tau.index].size else 'no rows'}",
                             "a fit needs several points")
    for j in cols:
        _finite_rows({lay.raw[j]: data[j]}, src)
        _positive({lay.names[j]: data[j]}, (lay.names[j],), src)
    columns: dict[str, str] = {}
    units: dict[str, str] = {}

    def si(col: Column, role: str, default: str) -> NDArray[np.float64]:
        columns[role] = lay.raw[col.index]
        units[role] = col.unit if col.unit is not None else default
        return data[col.index] * (1.0 if col.factor is None else col.factor)

    tau_s = si(tau, "tau", "s")
    (k0, c0), rest = amps[0], amps[1:]
    a_s = si(c0, k0, "m" if k0 == "a_s" else "m^1/2")
    if k0 == "upsilon":
        a_s = a_s**2
    for k, c in rest:  # the same amplitude again (a_s [m] and a_s_um, or upsilon)
        a = data[c.index] * (1.0 if c.factor is None else c.factor)
        a = a if k == "a_s" else a**2
        off = ~np.isclose(a, a_s, rtol=1e-6, atol=0)
        if off.any():
            row = int(np.flatnonzero(off)[0])
            raise InputFileError(
                f"{src!r}: columns {lay.raw[c0.index]!r} and {lay.raw[c.index]!r} disagree "
                f"at data row {row + 1} (a_s = {a_s[row]:.6g} m vs {a[row]:.6g} m)",
                "keep one amplitude column, or fix the units in the header")
    upsilon = np.sqrt(a_s)
    f_s = si(freq[0], "f_s", "Hz") if freq else None
    sigma = None
    if err is not None:
        kind, c = err
        if kind == "abs":
            columns["tau_err"] = lay.raw[c.index]
            if c.factor is None:  # an error without a unit is in tau's
                units["tau_err"] = units["tau"]
                e = data[c.index] * (1.0 if tau.factor is None else tau.factor)
            else:
                units["tau_err"] = str(c.unit)
                e = data[c.index] * c.factor
            sigma = e / tau_s
        else:
            columns["sigma_ln_tau"] = lay.raw[c.index]
            units["sigma_ln_tau"] = "1"
            sigma = data[c.index]
    ignored = tuple(lay.raw[j] for j in range(lay.ncols) if lay.raw[j] not in columns.values())
    return TauTable(a_s=a_s, upsilon=upsilon, f_s=f_s, tau=tau_s, sigma=sigma, source=src,
                    columns=columns, units=units, ignored=ignored)


def _tau_layout(lay, src: str, tau_column: str | None, error_column: str | None
                ) -> tuple[Column, list[tuple[str, Column]], list[Column],
                           tuple[str, Column] | None]:
    """The columns of a tau table: tau, the amplitudes (``("a_s" or "upsilon", column)``),
    f_s (none or one) and the error (``("abs" or "ln", column)`` or None)."""
    if lay.headerless:
        raise InputFileError(f"{src!r} has no header row (line {lay.data_line} is numbers)",
                             "add a first line naming the columns, e.g. 'a_s,f_s,tau'")
    shown = ", ".join(lay.raw)
    if tau_column is not None:
        tau = named_column(lay, tau_column, "s", "relaxation-time")
    else:
        found = find_column(lay, _TAU_COLUMNS, "s")
        if not found:
            raise InputFileError(f"{src!r} has no 'tau' column (columns: {shown})",
                                 "name the relaxation-time column 'tau' (seconds), or choose "
                                 "it with --tau-column")
        tau = found[0]
        same = [c for c in found[1:] if lay.names[c.index] == lay.names[tau.index]]
        if same:
            raise InputFileError(f"{src!r} has several 'tau' columns ("
                                 f"{', '.join(lay.raw[c.index] for c in [tau, *same])})",
                                 "keep one, or choose it with --tau-column")
    used = {tau.index}
    amps = [("a_s", c) for c in find_column(lay, ("a_s",), "m")] + \
        [("upsilon", c) for c in find_column(lay, ("upsilon",), "m^1/2")]
    amps = [(k, c) for k, c in amps if c.index not in used]
    if not amps:
        raise InputFileError(f"{src!r} has neither an 'a_s' nor an 'upsilon' column "
                             f"(columns: {shown})",
                             "add the shaking amplitude a_s [m] or Upsilon = sqrt(a_s) [m^1/2]")
    freq = [c for c in find_column(lay, ("f_s",), "Hz") if c.index not in used]
    if len(freq) > 1:
        raise InputFileError(f"{src!r} has several 'f_s' columns", "keep one")
    err: tuple[str, Column] | None = None
    if error_column is not None:
        if error_column.strip().lower() != "none":
            key = split_name(error_column)[0].lower()
            ln = key.startswith("sigma") or "ln" in key
            err = ("ln" if ln else "abs",
                   named_column(lay, error_column, "1" if ln else "s", "error"))
    else:
        cands = [("abs", c) for c in find_column(lay, _TAU_ERR_COLUMNS, "s")] + \
            [("ln", c) for c in find_column(lay, _LN_ERR_COLUMNS, "1")]
        if not cands:
            cands = [("ln", c) for c in find_column(lay, _AMBIGUOUS_ERR, "1")]
        if len(cands) > 1:
            raise InputFileError(f"{src!r} has several error columns ("
                                 f"{', '.join(lay.raw[c.index] for _, c in cands)})",
                                 "keep one (tau_err [s] or sigma_ln_tau), or choose it with "
                                 "--error-column")
        err = cands[0] if cands else None
    return tau, amps, freq, err


# ------------------------------------------------------------------ compaction and diffusion

_RHO_ERR_COLUMNS = ("sigma", "rho_err", "sigma_rho", "drho")
_D_ERR_COLUMNS = ("d_err", "sigma_d")
_LN_D_ERR_COLUMNS = ("sigma_ln_d",)


@dataclass(frozen=True)
class CompactionTable:
    """A compaction curve rho(t) read from a table.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time or tap number (>= 0, strictly increasing).
    rho : ndarray, shape (n,)
        Packing fraction (or density).
    sigma : ndarray, shape (n,) or None
        Absolute error of rho; None when the file has no error column.
    variable : {"t", "tap"}
        The name of the time column in the file.
    source : str
    """

    t: NDArray[np.float64]
    rho: NDArray[np.float64]
    sigma: NDArray[np.float64] | None
    variable: str
    source: str = ""

    def __len__(self) -> int:
        return int(self.t.size)


@dataclass(frozen=True)
class DiffusionTable:
    """Diffusion coefficients D(Upsilon) read from a table.

    Attributes
    ----------
    a_s, upsilon : ndarray, shape (n,)
        Amplitude [m] and Upsilon = sqrt(a_s) [m^1/2].
    D : ndarray, shape (n,)
        Diffusion coefficient (> 0) [rad^2/s].
    sigma : ndarray, shape (n,) or None
        Error of ln D (``D_err / D`` when the file gave ``D_err``).
    source : str
    """

    a_s: NDArray[np.float64]
    upsilon: NDArray[np.float64]
    D: NDArray[np.float64]
    sigma: NDArray[np.float64] | None
    source: str = ""

    def __len__(self) -> int:
        return int(self.D.size)


def table_kind(path: str | os.PathLike, *, tau_column: str | None = None) -> str:
    """Which table a CSV file holds, from its header: "tau", "compaction" or "diffusion".

    A relaxation-time column (``tau``, ``tau_x`` or ``tau_noise``, any unit, or
    ``tau_column`` given): a table of relaxation times (:func:`read_tau_table`); a ``rho``
    column: a compaction curve (:func:`read_compaction_table`); a ``D`` column: diffusion
    coefficients (:func:`read_diffusion_table`); none of them: a tau table, whose reader names
    what is missing. Granex's own ``synthetic_points.csv`` (``tau_noise`` next to the ``D``
    of each series) is a tau table. Only the header is read.

    Raises
    ------
    InputFileError
        The file cannot be read as a table, or it has the columns of several kinds.
    """
    p = check_input_file(path)
    if tau_column is not None:
        return "tau"
    lay = inspect_layout(p)
    if lay.headerless:
        return "tau"
    names = list(lay.names)
    taus = find_column(lay, _TAU_COLUMNS, "s")
    granex_points = bool(taus) and lay.names[taus[0].index] == "tau_noise"
    kinds = [k for k, present in (("tau", bool(taus)), ("compaction", "rho" in names),
                                  ("diffusion", "d" in names and not granex_points))
             if present]
    if len(kinds) > 1:
        raise InputFileError(
            f"{str(p)!r}: columns of several kinds of table ({', '.join(lay.raw)})",
            "give one of: a 'tau' column (relaxation times), a 'rho' column (compaction, "
            "with 't' or 'tap'), a 'D' column (diffusion, with 'a_s' or 'upsilon')")
    return kinds[0] if kinds else "tau"


def _finite_rows(table: dict[str, NDArray], src: str) -> None:
    for name, arr in table.items():
        bad = ~np.isfinite(arr)
        if bad.any():
            row = int(np.flatnonzero(bad)[0]) + 1
            raise InputFileError(f"{src!r}: column {name!r} has a non-finite value at data row "
                                 f"{row}", "remove the row or give a number")


def _positive(table: dict[str, NDArray], names: tuple[str, ...], src: str) -> None:
    for name in names:
        if name in table:
            arr = table[name]
            bad = arr <= 0
            if bad.any():
                row = int(np.flatnonzero(bad)[0]) + 1
                raise InputFileError(f"{src!r}: column {name!r} must be > 0, got "
                                     f"{float(arr[bad][0])!r} at data row {row}",
                                     "remove the row or correct its value")


def read_compaction_table(path: str | os.PathLike) -> CompactionTable:
    """Read a compaction curve: columns ``t`` or ``tap``, ``rho`` and an optional error.

    Parameters
    ----------
    path : path-like
        CSV file with a header row: ``t`` (time, any unit) or ``tap`` (tap number), >= 0 and
        strictly increasing; ``rho`` (packing fraction or density); optionally one error
        column ``sigma`` (or ``rho_err``), the absolute error of rho (> 0).

    Returns
    -------
    CompactionTable

    Raises
    ------
    InputFileError
        Missing or unknown columns, non-finite values, a negative or non-increasing time,
        fewer than 2 rows.
    """
    p = check_input_file(path)
    table = read_table(p)
    names = list(table)
    src = str(p)
    known = {"t", "tap", "rho", *_RHO_ERR_COLUMNS}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise InputFileError(f"{src!r}: unknown column(s) {', '.join(map(repr, unknown))}",
                             "expected t or tap, rho and an optional error column sigma")
    if "rho" not in table:
        raise InputFileError(f"{src!r} has no 'rho' column (columns: {', '.join(names)})",
                             "name the density (packing fraction) column 'rho'")
    var = [n for n in ("t", "tap") if n in table]
    if len(var) != 1:
        raise InputFileError(f"{src!r} needs exactly one of the columns 't' and 'tap' "
                             f"(columns: {', '.join(names)})",
                             "give the time (t) or the tap number (tap) of each point")
    errs = [n for n in names if n in _RHO_ERR_COLUMNS]
    if len(errs) > 1:
        raise InputFileError(f"{src!r} has several error columns ({', '.join(errs)})",
                             "keep one: sigma, the absolute error of rho")
    if len(table["rho"]) < 2:
        raise InputFileError(f"{src!r} has a single row", "a fit needs several points")
    _finite_rows(table, src)
    _positive(table, tuple(errs), src)
    t = table[var[0]]
    if (t < 0).any():
        row = int(np.flatnonzero(t < 0)[0]) + 1
        raise InputFileError(f"{src!r}: column {var[0]!r} must be >= 0, got {float(t[row - 1])!r}"
                             f" at data row {row}", "count time or taps from the start")
    steps = np.diff(t)
    if (steps <= 0).any():
        row = int(np.flatnonzero(steps <= 0)[0]) + 2
        raise InputFileError(f"{src!r}: column {var[0]!r} must be strictly increasing; data row "
                             f"{row} does not come after the row before it",
                             "sort the rows by time and merge repeated times")
    return CompactionTable(t=t, rho=table["rho"], sigma=table[errs[0]] if errs else None,
                           variable=var[0], source=src)


def _convert_units(p: Path, table: dict[str, NDArray[np.float64]], dims: dict[str, str]
                   ) -> None:
    """Convert in place the columns of ``table`` whose header states a unit (``a_s [um]``,
    ``D [mrad^2/s]``) to SI; a unit granex does not know for that column is an error."""
    lay = inspect_layout(p)
    for j, name in enumerate(lay.names):
        if name in table and name in dims and lay.units[j] is not None:
            f = unit_factor_of(lay.units[j], dims[name])
            if f is None:
                dim = dims[name]
                raise InputFileError(
                    f"{str(p)!r}: column {lay.raw[j]!r} has the unit {lay.units[j]!r}, which "
                    f"granex does not know for {DIMENSION_WORDS[dim]}",
                    f"write one of {', '.join(unit_symbols(dim))}")
            if f != 1.0:
                table[name] = table[name] * f


def read_diffusion_table(path: str | os.PathLike) -> DiffusionTable:
    """Read diffusion coefficients: columns ``a_s`` or ``upsilon``, ``D`` and an optional error.

    Parameters
    ----------
    path : path-like
        CSV file with a header row: ``a_s`` [m] or ``upsilon`` [m^1/2]; ``D`` [rad^2/s]; and
        optionally one error column ``D_err`` (standard error of D) or ``sigma_ln_D``. Units
        in brackets are converted (``a_s [um]``, ``D [mrad^2/s]``, ``D [urad^2/ms]``); one
        granex does not know is an error.

    Returns
    -------
    DiffusionTable

    Raises
    ------
    InputFileError
        Missing or unknown columns, non-finite or non-positive values, fewer than 2 rows.
    """
    p = check_input_file(path)
    table = read_table(p)
    _convert_units(p, table, {"a_s": "m", "upsilon": "m^1/2", "d": "rad^2/s",
                              "d_err": "rad^2/s", "sigma_d": "rad^2/s", "sigma_ln_d": "1"})
    names = list(table)
    src = str(p)
    known = {"a_s", "upsilon", "d", *_D_ERR_COLUMNS, *_LN_D_ERR_COLUMNS}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise InputFileError(f"{src!r}: unknown column(s) {', '.join(map(repr, unknown))}",
                             "expected a_s or upsilon, D and an optional error column "
                             "(D_err or sigma_ln_D)")
    if "d" not in table:
        raise InputFileError(f"{src!r} has no 'D' column (columns: {', '.join(names)})",
                             "name the diffusion-coefficient column 'D' (rad^2/s)")
    has_a, has_u = "a_s" in table, "upsilon" in table
    if has_a == has_u:
        raise InputFileError(f"{src!r} needs exactly one of the columns 'a_s' and 'upsilon' "
                             f"(columns: {', '.join(names)})",
                             "give the amplitude a_s [m] or Upsilon = sqrt(a_s) [m^1/2]")
    errs = [n for n in names if n in _D_ERR_COLUMNS or n in _LN_D_ERR_COLUMNS]
    if len(errs) > 1:
        raise InputFileError(f"{src!r} has several error columns ({', '.join(errs)})",
                             "keep one: D_err or sigma_ln_D")
    if len(table["d"]) < 2:
        raise InputFileError(f"{src!r} has a single row", "a fit needs several points")
    _finite_rows(table, src)
    _positive(table, ("d", "a_s", "upsilon", *errs), src)
    if has_a:
        a_s = table["a_s"]
        upsilon = np.sqrt(a_s)
    else:
        upsilon = table["upsilon"]
        a_s = upsilon**2
    sigma = None
    if errs:
        e = table[errs[0]]
        sigma = e / table["d"] if errs[0] in _D_ERR_COLUMNS else e
    return DiffusionTable(a_s=a_s, upsilon=upsilon, D=table["d"], sigma=sigma, source=src)


# --------------------------------------------------------------------------- chi tables

_FREQ = ("f", "frequency", "f_p", "freq")
_AMP = ("a_s", "amplitude", "a")
_RE = ("chi_real", "chi_re", "re_chi", "re")
_IM = ("chi_imag", "chi_im", "im_chi", "im")
_CHI_ERR = ("chi_err", "chi_stderr", "chi_sigma")
_TAN = ("tan_phi", "tan_delta", "loss_factor", "tanphi")
_TAN_ERR = ("tan_phi_err", "tan_phi_stderr", "sigma", "tan_phi_sigma")


def _first(table: dict[str, np.ndarray], names: tuple[str, ...]) -> str | None:
    return next((n for n in names if n in table), None)


@dataclass(frozen=True)
class ChiTable:
    """A measured susceptibility table.

    Attributes
    ----------
    variable : {"frequency", "amplitude"}
    x : ndarray
        Drive frequencies [Hz] or shaking amplitudes [m].
    chi, chi_stderr : ndarray or None
        Complex chi [rad/(N m)] and its per-quadrature error, when the table has chi.
    tan_phi, tan_phi_stderr : ndarray or None
    columns : dict
        Which column gave what.
    """

    variable: str
    x: np.ndarray
    chi: np.ndarray | None
    chi_stderr: np.ndarray | None
    tan_phi: np.ndarray
    tan_phi_stderr: np.ndarray | None
    columns: dict[str, str]


def read_chi_table(path: str | os.PathLike) -> ChiTable:
    """Read a susceptibility table: a CSV with a header, the columns (first match wins)

    - scan variable: ``f`` / ``frequency`` / ``f_p`` / ``freq`` [Hz], or ``a_s`` /
      ``amplitude`` / ``a`` [m], a unit in the header converted (``f [kHz]``, ``a_s [um]``);
    - chi [rad/(N m)]: ``chi_real`` / ``chi_re`` / ``re_chi`` / ``re`` with ``chi_imag`` /
      ``chi_im`` / ``im_chi`` / ``im``, optionally ``chi_err`` / ``chi_stderr`` (per
      quadrature);
    - or the loss factor: ``tan_phi`` / ``tan_delta`` / ``loss_factor``, optionally
      ``tan_phi_err`` / ``tan_phi_stderr`` / ``sigma``.

    A unit granex does not know for a column is an error, as in every table granex reads.
    """
    p = check_input_file(path)
    table = read_table(p)
    _convert_units(p, table, {**dict.fromkeys(_FREQ, "Hz"), **dict.fromkeys(_AMP, "m"),
                              **dict.fromkeys((*_TAN, *_TAN_ERR), "1")})
    lay = inspect_layout(p)
    for name, raw, unit in zip(lay.names, lay.raw, lay.units, strict=True):
        if name in (*_RE, *_IM, *_CHI_ERR) and unit is not None and \
                unit.replace(" ", "").replace("*", "") not in ("rad/(Nm)", "rad/Nm"):
            raise InputFileError(f"{str(p)!r}: column {raw!r} has the unit {unit!r}; chi is "
                                 "read in rad/(N m)", "convert the column to rad/(N m)")
    names = ", ".join(table)
    fx, ax = _first(table, _FREQ), _first(table, _AMP)
    if fx is None and ax is None:
        raise InputFileError(f"{str(path)!r} has no frequency or amplitude column (columns: "
                             f"{names})", "name one 'f' [Hz] or 'a_s' [m]")
    if fx is not None and ax is not None:
        raise InputFileError(f"{str(path)!r} has both a frequency ({fx!r}) and an amplitude "
                             f"({ax!r}) column", "give one scan variable per table")
    variable = "frequency" if fx is not None else "amplitude"
    xcol = fx or ax
    cols = {"x": xcol}
    re_c, im_c = _first(table, _RE), _first(table, _IM)
    chi = chi_err = tan_err = None
    if re_c is not None and im_c is not None:
        chi = table[re_c] + 1j * table[im_c]
        cols.update(chi_real=re_c, chi_imag=im_c)
        e = _first(table, _CHI_ERR)
        if e is not None:
            chi_err = table[e]
            cols["chi_err"] = e
        if np.any(chi.real == 0):
            raise InputFileError(f"{str(path)!r}: Re chi = 0 in some rows",
                                 "the loss factor -Im chi / Re chi is undefined there")
        tan = -chi.imag / chi.real
        if chi_err is not None:
            tan_err = chi_err * np.hypot(1 / chi.real, chi.imag / chi.real**2)
    else:
        t = _first(table, _TAN)
        if t is None:
            raise InputFileError(f"{str(path)!r} has neither chi (chi_real, chi_imag) nor "
                                 f"tan_phi columns (columns: {names})",
                                 "add chi_real and chi_imag [rad/(N m)], or tan_phi")
        tan = table[t]
        cols["tan_phi"] = t
        e = _first(table, _TAN_ERR)
        if e is not None:
            tan_err = table[e]
            cols["tan_phi_err"] = e
    return ChiTable(variable=variable, x=table[xcol], chi=chi, chi_stderr=chi_err,
                    tan_phi=tan, tan_phi_stderr=tan_err, columns=cols)
