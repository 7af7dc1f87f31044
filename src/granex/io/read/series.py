"""Measured series theta(t): :func:`read_series` (CSV, .npy, netCDF; see :mod:`granex.io.read`)."""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr
from numpy.typing import NDArray

from granex.errors import InputFileError, UnitPlausibilityWarning
from granex.io.read.delimited import (
    Column,
    check_input_file,
    find_column,
    inspect_layout,
    named_column,
    read_columns,
    resolve_column,
    unit_factor_of,
)
from granex.units import UNITS

__all__ = ["PLAUSIBLE_ANGLE_RMS", "read_series"]

_TIME_COLUMNS = ("time", "t", "timestamp")
_THETA_COLUMNS = ("theta", "angle")

#: The rms [rad] of a torsion oscillator's angle about its mean that :func:`read_series` finds
#: plausible: below 1e-9 rad (a nanoradian, under any angle sensor's resolution) or above
#: 0.1 rad (6 degrees: the torsion fibre holds the oscillator near its rest angle) the unit of
#: the file is probably not the one stated or assumed, and a
#: :class:`~granex.errors.UnitPlausibilityWarning` says so.
PLAUSIBLE_ANGLE_RMS: tuple[float, float] = (1e-9, 0.1)


# --------------------------------------------------------------------------- series


@dataclass
class _Raw:
    """A series as read, before the checks common to every format."""

    theta: NDArray[np.float64]
    time: NDArray[np.float64] | None = None
    units: str | None = None          # angle unit as stated by the file
    units_from: str = ""
    time_units: str | None = None
    time_units_from: str = ""
    time_factor: float = 1.0
    attrs: dict[str, Any] = field(default_factory=dict)
    columns: dict[str, str] = field(default_factory=dict)


def read_series(
    path: str | os.PathLike,
    *,
    sample_rate: float | None = None,
    units: str | None = None,
    column: str | None = None,
    time_column: str | None = None,
    time_units: str | None = None,
) -> xr.DataArray:
    """Read a uniformly sampled angle series theta(t).

    Parameters
    ----------
    path : path-like
        ``.csv``/``.tsv``/``.txt``/``.dat`` (the module's CSV rules: tab, comma, semicolon or
        blank separated, optional BOM; a header naming a time column ``time``/``t``/
        ``timestamp`` and the angle column ``theta``/``angle`` or the only other column, with
        units as ``theta [mrad]``, ``theta (urad)``, ``theta_mrad``, ``time [ms]``; or no
        header and a single column of angles, with ``sample_rate``), ``.npy`` (1-D array,
        ``sample_rate`` required), or ``.nc`` (netCDF; variable ``theta`` or the only data
        variable, with a ``time`` coordinate in s or its ``units`` attribute).
    sample_rate : float, optional
        Samples per second [Hz]. Required when the file carries no time axis; when it does,
        it must agree with the time axis to 1e-6 relative.
    units : str, optional
        Unit of the angles in the file, one of :data:`granex.units.ANGLE_UNITS` (rad, mrad,
        urad, deg; also nrad and micro written ``\\u00b5``). Default: the unit the file states
        (header, ``# units:`` comment, netCDF ``units`` attribute); when it states none, rad
        (``attrs["input_units_source"] == "assumed"``). Stating one unit in the file and
        another here is an error.
    column, time_column : str, optional
        Names of the angle and time columns (or netCDF variable) when they are not the
        defaults; a unit in the name (``"theta [mrad]"``, ``"phi_urad"``) is understood.
    time_units : str, optional
        Unit of a CSV time column that states none (default s): s, ms, us, ns, min, h, d.

    Returns
    -------
    xarray.DataArray, shape (n,)
        ``theta`` [rad] along ``time`` [s], with attrs ``sample_rate`` [Hz], ``units="rad"``,
        ``input_units`` (the unit the file was read in) and ``input_units_source`` ("header",
        "column name", "file comment", "netCDF attribute", "argument" or "assumed"),
        ``time_origin`` [s] (the first time stamp, 0 without a time axis), ``n_missing`` (NaN
        samples), ``n_gap_samples`` (of those, the ones put in for missing rows), ``source``
        and, for netCDF input, the file's own attributes.

        The time coordinate is the file's own (``time_origin + k / sample_rate``) when float64
        holds it as a uniform grid to 1e-7 of a step; for absolute time stamps (epoch seconds,
        t ~ 1.7e9 s) it is the time since the first sample, ``time_origin`` keeping the
        stamp (``attrs["time_reference"]`` says which).

    Notes
    -----
    Missing data: NaN angles (empty cells, ``nan``, ``NA``) are passed through as NaN, never
    interpolated; rows missing from an otherwise uniform time column (time steps that are
    whole multiples of the sampling step) become NaN samples at their place on the grid. The
    analysis (:func:`granex.analysis.summarize`) decides how to treat them. Infinite angles,
    non-finite or non-increasing time stamps and other non-uniform sampling are errors.

    The angles' rms about their mean is checked against :data:`PLAUSIBLE_ANGLE_RMS` in rad: a
    :class:`~granex.errors.UnitPlausibilityWarning` when it lies outside (a file in mrad read
    as rad, or in rad labelled mrad).

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    InputFileError
        Unreadable or malformed file, a missing column, an unknown unit in the file, a
        non-uniform time axis, infinite samples, fewer than 2 valid samples, or no sampling
        information.
    ValueError
        A non-positive ``sample_rate`` or an unknown ``units`` or ``time_units``.
    """
    p = check_input_file(path)
    if sample_rate is not None:
        if isinstance(sample_rate, bool):
            raise ValueError(f"sample_rate must be a number in Hz, got {sample_rate!r}")
        sample_rate = float(sample_rate)
        if not (math.isfinite(sample_rate) and sample_rate > 0):
            raise ValueError(f"sample_rate must be a finite number > 0 Hz, got {sample_rate!r}")
    if units is not None:
        _angle_factor(units)
    if time_units is not None:
        _time_factor(time_units)
    suffix = p.suffix.lower()
    src = str(p)
    if suffix == ".npy":
        raw = _Raw(_read_npy(p))
    elif suffix in (".nc", ".nc4", ".netcdf", ".h5"):
        raw = _read_netcdf_series(p, column)
    elif suffix in (".csv", ".txt", ".dat", ".tsv"):
        raw = _read_csv_series(p, column, time_column, time_units)
    else:
        raise InputFileError(f"{src!r}: unknown file type {suffix!r}",
                             "give a .csv, .tsv, .txt, .npy or .nc file")

    unit, unit_from = _angle_unit(raw, units, src)
    factor = _angle_factor(unit, src)

    theta = raw.theta
    if theta.size < 2:
        raise InputFileError(f"{src!r} holds {theta.size} sample(s); a series needs at least 2",
                             "give a longer series")
    inf = np.isinf(theta)
    if inf.any():
        first = int(np.flatnonzero(inf)[0])
        raise InputFileError(f"{src!r}: {int(inf.sum())} infinite angle value(s), the first at "
                             f"sample {first}", "remove those rows or mark them as missing (NaN)")
    theta, t0, sample_rate, n_gap = _on_grid(raw, theta, sample_rate, src)
    n_missing = int(np.count_nonzero(np.isnan(theta)))
    if theta.size - n_missing < 2:
        raise InputFileError(f"{src!r}: {theta.size - n_missing} valid (non-NaN) sample(s); a "
                             "series needs at least 2", "give a series with data")
    if factor != 1.0:
        theta *= factor
    _check_plausible(theta, unit, unit_from, src)

    n = theta.size
    step = 1.0 / sample_rate
    # float64 holds t0 + k step as a uniform grid only when t0 is small against the step
    span = abs(t0) + n * step
    absolute = 4.0 * float(np.spacing(span)) <= 1e-7 * step
    coord = np.arange(n, dtype=np.float64)
    coord *= step
    if absolute and t0 != 0.0:
        coord += t0
    out_attrs = {k: v for k, v in raw.attrs.items() if k not in ("units", "long_name")}
    out_attrs.update(
        units="rad", long_name="oscillator angle", sample_rate=float(sample_rate), source=src,
        input_units=unit, input_units_source=unit_from, time_origin=float(t0),
        time_reference=("file time stamps" if absolute else
                        "time since the first sample (its stamp: time_origin)"),
        n_missing=n_missing, n_gap_samples=int(n_gap))
    if raw.time_units is not None:
        out_attrs.update(input_time_units=raw.time_units,
                         input_time_units_source=raw.time_units_from)
    if raw.columns:
        out_attrs["columns"] = ", ".join(f"{k}={v}" for k, v in raw.columns.items())
    # the coordinate and its index share one array (a plain coords dict would copy it twice)
    index = xr.indexes.PandasIndex(pd.Index(coord, copy=False, name="time"), "time")
    coords = xr.Coordinates({"time": xr.Variable("time", coord, {"units": "s"})},
                            indexes={"time": index})
    return xr.DataArray(theta, dims=("time",), coords=coords, name="theta", attrs=out_attrs)


def _angle_unit(raw: _Raw, units: str | None, src: str) -> tuple[str, str]:
    """The angle unit and where it came from: the file's, the argument's, or rad assumed."""
    if units is not None and raw.units is not None and \
            _angle_factor(units) != _angle_factor(raw.units, src):
        raise InputFileError(f"{src!r} states its angles in {raw.units!r} ({raw.units_from}) but "
                             f"units={units!r} was given", "drop --units, or fix the file")
    if raw.units is not None:
        return raw.units, raw.units_from
    if units is not None:
        return units.strip(), "argument"
    return "rad", "assumed"


def _on_grid(raw: _Raw, theta: NDArray[np.float64], sample_rate: float | None, src: str
             ) -> tuple[NDArray[np.float64], float, float, int]:
    """``(theta, t0, sample_rate, n_gap)``: theta on the time column's grid (NaN put in for the
    ``n_gap`` missing rows), its first time stamp and its rate (agreeing with ``sample_rate``
    where given); without a time column, theta as is from t0 = 0 at ``sample_rate``."""
    n_gap = 0
    if raw.time is not None:
        time = raw.time
        if raw.time_factor != 1.0:
            time *= raw.time_factor
        t0, fs, slots = _time_grid(time, src)
        del time
        raw.time = None
        if slots is not None:
            full = np.full(int(slots[-1]) + 1, np.nan)
            full[slots] = theta
            n_gap = full.size - theta.size
            theta = full
        if sample_rate is not None and not math.isclose(fs, sample_rate, rel_tol=1e-6):
            raise InputFileError(f"{src!r}: the time column gives a sample rate of {fs:.6g} Hz "
                                 f"but sample_rate={sample_rate:.6g} Hz was given",
                                 "drop --sample-rate, or fix the time column")
        return theta, t0, fs, n_gap
    if sample_rate is None:
        raise InputFileError(f"{src!r} has no time axis",
                             "give the sampling with --sample-rate HZ (sample_rate=...)")
    return theta, 0.0, sample_rate, n_gap


def _angle_factor(units: str, source: str | None = None) -> float:
    f = unit_factor_of(units, "rad") if isinstance(units, str) else None
    if f is None:
        msg = (f"units must be one of {', '.join(map(repr, UNITS['rad']))}; got {units!r}")
        if source is None:
            raise ValueError(msg)
        raise InputFileError(f"{source!r}: the angle unit {units!r} is not one granex knows",
                             f"use one of {', '.join(UNITS['rad'])}")
    return f


def _time_factor(units: str) -> float:
    f = unit_factor_of(units, "s") if isinstance(units, str) else None
    if f is None:
        raise ValueError(f"time_units must be one of {', '.join(map(repr, UNITS['s']))}; "
                         f"got {units!r}")
    return f


def _check_plausible(theta: NDArray[np.float64], unit: str, unit_from: str, src: str) -> None:
    """A UnitPlausibilityWarning when the angles' rms [rad] is implausible for an oscillator."""
    sub = theta[:: max(1, theta.size // 100_000)]  # the scale, from at most ~1e5 samples
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        rms = float(np.nanstd(sub))
    lo, hi = PLAUSIBLE_ANGLE_RMS
    if not math.isfinite(rms) or rms == 0 or lo <= rms <= hi:
        return
    how = {"assumed": "assumed: the file states no unit", "argument": "as given"}.get(
        unit_from, f"from the {unit_from}")
    if rms > hi:
        hint = ("if the file is in mrad or urad, say so (--units mrad, or a header "
                "'theta [mrad]')")
    else:
        hint = "if the file is in rad, say so (--units rad, or a header 'theta [rad]')"
    warnings.warn(UnitPlausibilityWarning(
        f"{src!r}: the angles read in {unit!r} ({how}) have an rms of {rms:.3g} rad, outside "
        f"the {lo:g}..{hi:g} rad of a torsion oscillator; {hint}"), stacklevel=3)


def _read_npy(p: Path) -> NDArray[np.float64]:
    try:
        values = np.load(p, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        with open(p, "rb") as fh:
            numpy_file = fh.read(6) == b"\x93NUMPY"
        why = ("no NumPy header: not a .npy file" if not numpy_file else
               "it holds Python objects (pickled), which granex does not load"
               if "pickle" in str(exc) else f"{str(exc):.120}")
        raise InputFileError(f"{str(p)!r} is not a readable .npy array of numbers ({why})",
                             "save a float array with numpy.save") from exc
    if values.ndim == 2 and 1 in values.shape:
        values = values.ravel()
    if values.ndim != 1:
        raise InputFileError(f"{str(p)!r} holds an array of shape {values.shape}, not a "
                             "1-D series", "save one series per file, shape (n,)")
    if np.iscomplexobj(values) or not (np.issubdtype(values.dtype, np.number)
                                       or values.dtype == bool):
        raise InputFileError(f"{str(p)!r} does not hold real numbers (dtype {values.dtype})",
                             "save a float array")
    return np.array(values, dtype=np.float64)


def _read_csv_series(p: Path, column: str | None, time_column: str | None,
                     time_units: str | None) -> _Raw:
    lay = inspect_layout(p)
    src = str(p)
    if lay.headerless:
        if lay.ncols != 1:
            raise InputFileError(
                f"{src!r} has no header row and {lay.ncols} columns (line {lay.data_line})",
                "add a first line naming the columns, e.g. 'time,theta' (a file without a "
                "header may hold a single column of angles, read with --sample-rate)")
        if column is not None or time_column is not None:
            raise InputFileError(f"{src!r} has no header row, so it has no column names",
                                 "drop --column, or add a header line")
        (theta,) = read_columns(lay, [0])
        if theta.size == 0:
            raise InputFileError(f"{src!r} holds no data", "add data rows")
        return _Raw(theta, columns={"theta": "column 1"})
    tcol: Column | None
    if time_column is not None:
        tcol = named_column(lay, time_column, "s", "time")
    else:
        found = find_column(lay, _TIME_COLUMNS, "s")
        if len(found) > 1:
            raise InputFileError(f"{src!r} has several time columns ("
                                 f"{', '.join(lay.raw[c.index] for c in found)})",
                                 "choose one with time_column=...")
        tcol = found[0] if found else None
    exclude = [] if tcol is None else [tcol.index]
    if column is not None:
        vcol = named_column(lay, column, "rad", "angle")
        if tcol is not None and vcol.index == tcol.index:
            raise InputFileError(f"{src!r}: column {column!r} is the time column",
                                 "choose the angle column")
    else:
        found = find_column(lay, _THETA_COLUMNS, "rad", exclude)
        if len(found) > 1:
            raise InputFileError(f"{src!r} has several angle columns ("
                                 f"{', '.join(lay.raw[c.index] for c in found)})",
                                 "choose one with --column NAME")
        if found:
            vcol = found[0]
        else:
            rest = [j for j in range(lay.ncols) if j not in exclude]
            if len(rest) != 1:
                raise InputFileError(
                    f"{src!r}: cannot tell which column holds the angle (columns: "
                    f"{', '.join(lay.raw)})", "name it 'theta' or pass --column NAME")
            vcol = resolve_column(lay, rest[0], "rad", None)
            assert vcol is not None
    cols = [vcol.index] + ([] if tcol is None else [tcol.index])
    data = read_columns(lay, cols)
    if data[0].size == 0:
        raise InputFileError(f"{src!r} has a header but no data rows", "add data rows")
    raw = _Raw(data[0], units=vcol.unit, units_from=vcol.stated,
               columns={"theta": lay.raw[vcol.index]})
    if tcol is not None:
        raw.time = data[1]
        raw.columns["time"] = lay.raw[tcol.index]
        if tcol.unit is not None:
            if time_units is not None and _time_factor(time_units) != tcol.factor:
                raise InputFileError(f"{src!r}: column {lay.raw[tcol.index]!r} states its unit "
                                     f"but time_units={time_units!r} was given",
                                     "drop --time-units, or fix the header")
            raw.time_units, raw.time_units_from = tcol.unit, tcol.stated
            raw.time_factor = float(tcol.factor)  # type: ignore[arg-type]
        elif time_units is not None:
            raw.time_units, raw.time_units_from = time_units, "argument"
            raw.time_factor = _time_factor(time_units)
        else:
            raw.time_units, raw.time_units_from = "s", "assumed"
    return raw


def _shortest(fs: float, scale: float, span: float) -> float:
    """The shortest decimal within what the stamps resolve of a sample rate ``fs`` [Hz].

    Time stamps of magnitude ``scale`` [s] are known to a few ulp, so over ``span`` [s] the
    rate is known to ``4 ulp(scale) / span`` relative: epoch stamps at 1 kHz over 4 ms give
    1000.013 Hz for exactly 1000 Hz. The shortest decimal in that interval is the rate the
    stamps cannot tell from the computed one; for ordinary stamps the interval is ~1e-15 and
    the computed rate comes back unchanged.
    """
    rel = 4.0 * float(np.spacing(scale)) / span
    for digits in range(1, 18):
        r = float(f"{fs:.{digits}g}")
        if abs(r - fs) <= rel * fs:
            return r
    return fs


def _time_grid(time: NDArray[np.float64], source: str
               ) -> tuple[float, float, NDArray[np.int64] | None]:
    """(first stamp [s], sample rate [Hz], slots) of a time column.

    ``slots`` is None for a uniform column, else the grid index of each row when whole rows
    are missing (steps that are whole multiples of the sampling step). Uniformity is judged
    relative to the step (1 %, or 4 ulp of the stamps where those are coarser), never
    relative to the absolute time, so epoch stamps (t ~ 1.7e9 s) are uniform when their steps
    are.
    """
    bad = ~np.isfinite(time)
    if bad.any():
        row = int(np.flatnonzero(bad)[0]) + 1
        raise InputFileError(f"{source!r}: the time column has a non-finite value at data row "
                             f"{row}", "every row needs a time stamp; fix the time column")
    if time.size < 2:
        raise InputFileError(f"{source!r}: a series needs at least 2 samples",
                             "give a longer series")
    n = time.size
    # the step: the median of (at most) 65536 single steps spread over the record
    at = np.arange(0, n - 1, max(1, (n - 1) // 65536))
    step = float(np.median(time[at + 1] - time[at]))
    scale = max(abs(float(time[0])), abs(float(time[-1])))
    tol = max(0.01 * step, 4.0 * float(np.spacing(scale)))
    uniform = True
    block = 1 << 16  # steps checked a block at a time: no full-length temporaries
    for i in range(0, n - 1, block):
        d = np.diff(time[i:i + block + 1])
        stuck = d <= 0
        if stuck.any():
            row = i + int(np.flatnonzero(stuck)[0]) + 2
            raise InputFileError(f"{source!r}: the time column does not increase at data row "
                                 f"{row} ({time[row - 1]!r} s after {time[row - 2]!r} s)",
                                 "sort the rows by time and drop repeated rows")
        if uniform and float(np.max(np.abs(d - step))) > tol:
            uniform = False
    if uniform:
        span = float(time[-1] - time[0])
        return float(time[0]), _shortest((n - 1) / span, scale, span), None
    # whole rows missing: every step a whole number k >= 1 of sampling steps
    dt = np.diff(time)
    k = np.rint(dt / step)
    off = np.abs(dt - k * step)
    worst = int(np.argmax(off))
    if float(off[worst]) > tol:
        raise InputFileError(f"{source!r}: the time column is not uniformly sampled (step "
                             f"{dt[worst]:.6g} s at data row {worst + 2}, median {step:.6g} s)",
                             "resample onto a uniform grid; granex never interpolates silently")
    del off
    slots = np.empty(time.size, dtype=np.int64)
    slots[0] = 0
    np.cumsum(k.astype(np.int64), out=slots[1:])
    total = int(slots[-1]) + 1
    if total > 10 * time.size + 1000:
        raise InputFileError(f"{source!r}: the time column's gaps would make {total} samples "
                             f"out of {time.size} rows", "check the time column's unit")
    span = float(time[-1] - time[0])
    fs = _shortest(float(slots[-1]) / span, scale, span)
    resid = np.abs((time - time[0]) - slots / fs)
    if float(resid.max()) > 0.25 / fs:
        raise InputFileError(f"{source!r}: the time column drifts off a uniform grid (by "
                             f"{float(resid.max()):.3g} s)",
                             "resample onto a uniform grid; granex never interpolates silently")
    return float(time[0]), fs, slots


def _read_netcdf_series(p: Path, column: str | None) -> _Raw:
    try:
        ds = xr.load_dataset(p)
    except Exception as exc:  # any backend failure is a malformed file to the user
        raise InputFileError(
            f"{str(p)!r} is not a readable netCDF file ({type(exc).__name__}: {exc})",
            "write it with granex simulate or xarray.to_netcdf") from exc
    names = list(ds.data_vars)
    if column is not None:
        if column not in ds.data_vars:
            raise InputFileError(f"{str(p)!r} has no variable {column!r} (variables: "
                                 f"{', '.join(map(str, names))})", "choose one of those")
        var = column
    elif "theta" in ds.data_vars:
        var = "theta"
    elif len(names) == 1:
        var = names[0]
    else:
        raise InputFileError(f"{str(p)!r}: cannot tell which variable holds the angle "
                             f"(variables: {', '.join(map(str, names))})",
                             "name it 'theta' or pass --column")
    da = ds[var]
    if da.ndim != 1:
        raise InputFileError(f"{str(p)!r}: variable {var!r} has dims {da.dims}, not one time axis",
                             "give a 1-D series")
    if np.iscomplexobj(da.values) or not np.issubdtype(da.dtype, np.number):
        raise InputFileError(f"{str(p)!r}: variable {var!r} does not hold real numbers "
                             f"(dtype {da.dtype})", "store the angle as floats")
    dim = da.dims[0]
    raw = _Raw(np.array(da.values, dtype=np.float64))
    if dim in da.coords:
        coord = da[dim]
        if np.issubdtype(coord.dtype, np.datetime64) or np.issubdtype(coord.dtype,
                                                                      np.timedelta64):
            raw.time = (coord.values - coord.values[0]) / np.timedelta64(1, "s")
            raw.time_units, raw.time_units_from = "s", "netCDF time coordinate"
        else:
            raw.time = np.array(coord.values, dtype=np.float64)
            tu = coord.attrs.get("units")
            if tu is None:
                raw.time_units, raw.time_units_from = "s", "assumed"
            else:
                f = unit_factor_of(str(tu), "s")
                if f is None:
                    raise InputFileError(f"{str(p)!r}: the {dim!r} coordinate has units {tu!r}",
                                         f"time must be in one of {', '.join(UNITS['s'])}")
                raw.time_units, raw.time_units_from = str(tu).strip(), "netCDF attribute"
                raw.time_factor = f
    attrs = dict(ds.attrs)
    attrs.update(da.attrs)
    raw.attrs = attrs
    file_units = da.attrs.get("units")
    if file_units is not None:
        if not isinstance(file_units, str) or unit_factor_of(file_units, "rad") is None:
            raise InputFileError(f"{str(p)!r}: variable {var!r} has units {file_units!r}",
                                 f"angles must be in one of {', '.join(UNITS['rad'])}")
        raw.units, raw.units_from = file_units.strip(), "netCDF attribute"
    raw.columns = {"theta": str(var)}
    return raw


