"""The file writers: bytes, text, JSON, CSV and netCDF, each atomic (see :mod:`granex.io`)."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from granex.io.write.temporaries import atomic_path

__all__ = ["netcdf_engine", "to_jsonable", "write_bytes", "write_csv", "write_json",
           "write_netcdf", "write_text"]


def write_bytes(path: str | os.PathLike, data: bytes, *, fsync: bool = False) -> Path:
    """Write ``data`` to ``path`` atomically.

    With ``fsync``, the data reach the disk before the rename, so that a crash of the machine
    cannot leave an empty file under the final name either.
    """
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            if fsync:
                fh.flush()
                os.fsync(fh.fileno())
    return Path(path)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return write_bytes(path, text.encode("utf-8"))


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples, dataclasses and paths to JSON-ready values.

    Non-finite floats become the strings "inf", "-inf" and "nan" (JSON has no such numbers).
    """
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable({f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)})
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        if math.isfinite(x):
            return x
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(obj, (str, type(None))):
        return obj
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return str(obj)


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as indented JSON atomically (see :func:`to_jsonable`)."""
    return write_text(path, json.dumps(to_jsonable(obj), indent=2, sort_keys=False) + "\n")


def write_csv(
    path: str | os.PathLike,
    columns: Mapping[str, Any] | xr.Dataset | xr.DataArray,
    *,
    comments: Mapping[str, Any] | None = None,
) -> Path:
    """Write a tidy CSV table atomically: a header row, one row per observation.

    Parameters
    ----------
    columns : mapping of name -> 1-D array (equal lengths), or an xarray Dataset/DataArray
        For xarray input, one column per coordinate of the single dimension then one per
        variable; the ``units`` attributes go in the header comment.
    comments : mapping, optional
        Written first as ``# key: value`` lines (units, parameters); :func:`read_table` skips
        them.
    """
    comments = dict(comments or {})
    if isinstance(columns, xr.DataArray):
        columns = columns.to_dataset(name=columns.name or "value")
    if isinstance(columns, xr.Dataset):
        ds = columns
        if len(ds.dims) != 1:
            raise ValueError(f"write_csv needs a 1-D Dataset, got dims {dict(ds.sizes)}")
        cols: dict[str, NDArray] = {}
        units: dict[str, str] = {}
        for name in [*ds.coords, *ds.data_vars]:
            var = ds[name]
            if var.ndim != 1:
                continue
            cols[str(name)] = np.asarray(var.values)
            if "units" in var.attrs:
                units[str(name)] = str(var.attrs["units"])
        if units:
            comments.setdefault("units", ", ".join(f"{k}={v}" for k, v in units.items()))
    else:
        cols = {str(k): np.atleast_1d(np.asarray(v)) for k, v in columns.items()}
    lengths = {k: v.shape[0] for k, v in cols.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"write_csv columns have different lengths: {lengths}")
    for k, v in cols.items():
        if v.ndim != 1:
            raise ValueError(f"write_csv column {k!r} must be 1-D, got shape {v.shape}")
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        for key, value in comments.items():
            fh.write(f"# {key}: {value}\n")
        writer = csv.writer(fh)
        writer.writerow(list(cols))
        n = next(iter(lengths.values()), 0)
        arrays = list(cols.values())
        for i in range(n):
            writer.writerow([_fmt(a[i]) for a in arrays])
    return Path(path)


def _fmt(x: Any) -> str:
    if isinstance(x, (float, np.floating)):
        return repr(float(x))
    if isinstance(x, (np.bool_, bool)):
        return str(int(x))
    return str(x.item() if isinstance(x, np.generic) else x)


def _netcdf_attrs(attrs: Mapping[str, Any]) -> dict[str, Any]:
    """Attributes that netCDF can store: numbers, strings and 1-D numeric arrays."""
    out: dict[str, Any] = {}
    for key, value in attrs.items():
        if value is None:
            continue
        if isinstance(value, (bool, np.bool_)):
            out[key] = int(value)
        elif isinstance(value, (int, float, str, np.integer, np.floating)):
            out[key] = value
        elif isinstance(value, np.ndarray) and value.ndim == 1 and value.dtype.kind in "iuf":
            out[key] = value
        elif isinstance(value, (list, tuple)) and value and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            out[key] = np.asarray(value, dtype=np.float64)
        else:
            out[key] = json.dumps(to_jsonable(value))
    return out


def netcdf_engine() -> Literal["netcdf4", "h5netcdf", "scipy"]:
    """The xarray engine used for writing: netCDF4, else h5netcdf (with h5py), else scipy.

    scipy (always installed with granex) writes netCDF-3 classic files, which every netCDF
    reader opens; h5netcdf needs h5py to write.
    """
    import importlib.util

    if importlib.util.find_spec("netCDF4") is not None:
        return "netcdf4"
    if importlib.util.find_spec("h5netcdf") is not None and \
            importlib.util.find_spec("h5py") is not None:
        return "h5netcdf"
    return "scipy"


def write_netcdf(path: str | os.PathLike, obj: xr.Dataset | xr.DataArray,
                 engine: Literal["h5netcdf", "netcdf4", "scipy"] | None = None) -> Path:
    """Write an xarray object to netCDF atomically.

    Attributes netCDF cannot hold (None, booleans, nested mappings, objects) are converted:
    None is dropped, booleans become 0/1, other values are stored as JSON strings.
    ``engine`` defaults to :func:`netcdf_engine`. With the scipy engine (netCDF-3), variables
    of length 0 are left out and listed in the ``empty_variables`` attribute.
    """
    engine = engine or netcdf_engine()
    ds = obj.to_dataset(name=obj.name or "value") if isinstance(obj, xr.DataArray) else obj
    ds = ds.copy(deep=False)
    ds.attrs = _netcdf_attrs(ds.attrs)
    for name in [*ds.coords, *ds.data_vars]:
        ds[name].attrs = _netcdf_attrs(ds[name].attrs)
    with atomic_path(path) as tmp:
        if engine == "scipy":
            # netCDF-3 in memory, then one write: the scipy backend may flush a file it wrote
            # only when xarray's file cache closes it, after the rename
            # (variables of length 0, e.g. the fracture times of a series without fracture,
            # are left out: scipy writes them in a form the netCDF-C library rejects; their
            # names are kept in the "empty_variables" attribute)
            empty = [name for name in ds.data_vars if 0 in ds[name].shape]
            if empty:
                ds = ds.drop_vars(empty)
                ds.attrs["empty_variables"] = ", ".join(map(str, empty))
            tmp.write_bytes(bytes(ds.to_netcdf(engine="scipy")))
        else:
            try:
                ds.to_netcdf(tmp, engine=engine)
            except (RuntimeError, OSError) as exc:
                refusal = _os_refusal(tmp)
                if refusal is None:
                    raise
                raise OSError(refusal.errno, refusal.strerror, str(path)) from exc
    return Path(path)


def _os_refusal(tmp: Path) -> OSError | None:
    """The operating system's refusal behind a netCDF library's failed write, or None.

    The HDF5 library reports a full disk, a file-size limit (``ulimit -f``) or a read-only
    filesystem as "NetCDF: HDF error", naming neither; a plain write of 1 MiB at the end of
    the same temporary meets the same refusal and says which (the temporary is removed
    after)."""
    try:
        with open(tmp, "ab") as f:
            f.write(bytes(2**20))
            f.flush()
            os.fsync(f.fileno())
    except OSError as exc:
        return exc if exc.errno is not None else None
    return None
