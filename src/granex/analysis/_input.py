"""Coercion of measured series: arrays or xarray.DataArray, angle units, sample rate."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from granex._validation import as_float_array, check_scalar
from granex.units import ANGLE_UNITS

__all__ = [
    "SERIES_UNITS",
    "AngleUnits",
    "angle_series_rad",
    "as_series",
    "resolve_sample_rate",
    "resolve_units",
]

AngleUnits = Literal["rad", "mrad", "urad", "nrad", "deg"]
#: the angle units an analysis accepts: those of granex.units' one table
#: (:data:`granex.units.ANGLE_UNITS`, factors to rad)
SERIES_UNITS: tuple[str, ...] = tuple(ANGLE_UNITS)


def is_dataarray(x: Any) -> bool:
    return type(x).__name__ == "DataArray" and hasattr(x, "values") and hasattr(x, "dims")


def _time_step(da: Any) -> float | None:
    """Sampling interval [s] from the DataArray's (only) dimension coordinate, if it has one."""
    dim = da.dims[0] if da.ndim >= 1 else None
    if dim is None or dim not in da.coords:
        return None
    t = np.asarray(da.coords[dim].values)
    if t.size < 2:
        return None
    if np.issubdtype(t.dtype, np.datetime64) or np.issubdtype(t.dtype, np.timedelta64):
        t = (t - t[0]) / np.timedelta64(1, "s")
    t = as_float_array(f"the {dim!r} coordinate of theta", t)
    dt = np.diff(t)
    step = float((t[-1] - t[0]) / (t.size - 1))
    if not step > 0:
        raise ValueError(f"the {dim!r} coordinate of theta must increase, got step {step!r}")
    if np.max(np.abs(dt - step)) > 1e-6 * step:
        raise ValueError(
            f"the {dim!r} coordinate of theta is not uniformly sampled "
            f"(steps from {dt.min()!r} to {dt.max()!r} s); resample it first"
        )
    return step


def as_series(
    theta: Any,
    *,
    name: str = "theta",
    allow_nan: bool = False,
    min_length: int = 2,
) -> NDArray[np.float64]:
    """``theta`` as a 1-D float64 array (a copy is not promised); DataArray gives its values.

    Shape (N,) is accepted, and 2-D arrays with one column or one row (N, 1) / (1, N).
    """
    values = theta.values if is_dataarray(theta) else theta
    if np.iscomplexobj(values):
        raise ValueError(
            f"{name} is complex: an angle series must be real (pass theta.real, or the "
            "phase np.angle(z), if that is what was measured)"
        )
    arr = as_float_array(name, values, allow_nan=allow_nan)
    if arr.ndim == 2 and 1 in arr.shape:
        arr = arr.reshape(-1)
    if arr.ndim != 1:
        raise ValueError(
            f"{name} must be a 1-D series of shape (N,) (or (N, 1)), got shape {arr.shape}"
        )
    if arr.size < min_length:
        raise ValueError(f"{name} needs at least {min_length} samples, got {arr.size}")
    return arr


def _angle_unit(label: str, value: Any) -> str:
    text = value.strip() if isinstance(value, str) else value
    if not isinstance(text, str) or text not in SERIES_UNITS:
        raise ValueError(
            f"{label} {value!r} is not an angle unit granex knows "
            f"({', '.join(SERIES_UNITS)}); pass units= explicitly (e.g. units='mrad')"
        )
    return text


def resolve_units(theta: Any, units: str | None) -> str:
    """The angle unit: the argument, else a DataArray's ``units`` attr, else "rad".

    A ``units`` attr (or argument) that is not in the table (``"milliradian"``, ``"degrees"``,
    ``""``) is an error, never silently rad; surrounding blanks are ignored (``"mrad "``).
    Only a plain array, or a DataArray without a ``units`` attr, is taken to be in rad.
    """
    if units is not None:
        return _angle_unit("units", units)
    if is_dataarray(theta) and "units" in theta.attrs:
        return _angle_unit("theta's units attribute", theta.attrs["units"])
    return "rad"


def resolve_sample_rate(theta: Any, sample_rate: float | None) -> float:
    """``sample_rate`` [Hz], or inferred from a DataArray's uniform time coordinate."""
    if sample_rate is None:
        step = _time_step(theta) if is_dataarray(theta) else None
        if step is None:
            raise ValueError(
                "sample_rate is required (theta is not a DataArray with a uniform time coordinate)"
            )
        return 1.0 / step
    fs = check_scalar("sample_rate", sample_rate, positive=True)
    if is_dataarray(theta):
        try:
            step = _time_step(theta)
        except ValueError:  # an irregular coordinate: the explicit rate is the user's choice
            step = None
        if step is not None and abs(fs * step - 1.0) > 1e-6:
            raise ValueError(
                f"sample_rate={fs!r} Hz disagrees with theta's time coordinate "
                f"({1.0 / step!r} Hz); give one or the other"
            )
    return fs


def angle_series_rad(
    theta: Any,
    units: str | None,
    *,
    min_length: int = 2,
    allow_nan: bool = False,
    require_variation: bool = True,
) -> NDArray[np.float64]:
    """A validated 1-D series converted to rad (float64)."""
    u = resolve_units(theta, units)
    x = as_series(theta, allow_nan=allow_nan, min_length=min_length)
    if u != "rad":
        x = x * ANGLE_UNITS[u]
    if require_variation:
        lo, hi = (np.nanmin(x), np.nanmax(x)) if allow_nan else (x.min(), x.max())
        if lo == hi:
            raise ValueError("theta is constant: its spectrum and structure factor vanish")
    return x
