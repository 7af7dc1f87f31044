"""What ``granex simulate`` runs: a material and a shaking condition -> a series file."""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np

from granex import __version__, io, simulate
from granex._validation import MEMORY_FRACTION
from granex.errors import InputFileError
from granex.workflows._support import advance, available_memory, progress_bar
from granex.workflows.materials import (
    SHAKING_ALIASES,
    SHAKING_KEYS,
    build_model,
    read_material_file,
)

__all__ = ["SHAKING_PARAMETERS", "CSV_ATTRIBUTE_UNITS", "BYTES_PER_SAMPLE", "MEMORY_FRACTION",
           "simulate_file", "check_footprint", "check_output"]

#: peak memory of ``granex simulate`` per sample [bytes], measured with /usr/bin/time (maximum
#: resident set, 2e7 samples at 113 Hz, less the 0.2 GB of a 1-sample run): 15.8 for .nc
#: (theta and its time axis, 8 bytes each, written in place) and 23.6 for .csv (the rows are
#: formatted on the way); rounded up
BYTES_PER_SAMPLE: dict[str, int] = {".nc": 18, ".csv": 26}
#: bytes per sample of the file itself: 16 in netCDF; about 39 as CSV text
_FILE_BYTES_PER_SAMPLE: dict[str, int] = {".nc": 16, ".csv": 40}


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def check_footprint(output: str | os.PathLike, duration: float, sample_rate: float) -> None:
    """Refuse a series whose memory (or file) would not fit, before anything is drawn.

    ``duration * sample_rate`` samples cost :data:`BYTES_PER_SAMPLE` bytes of memory each
    (measured), and the file :data:`_FILE_BYTES_PER_SAMPLE`; refused when that exceeds
    :data:`MEMORY_FRACTION` of the available memory or the free space of the output's folder.

    Raises
    ------
    ValueError
        Naming the number of samples, the memory (or disk) needed and what there is.
    """
    suffix = Path(output).suffix.lower()
    n = float(duration) * float(sample_rate)  # a float: 1e300 s must not become an integer
    what = (f"duration = {duration:.4g} s at sample_rate = {sample_rate:.4g} Hz is {n:.3g} "
            "samples")
    fix = "shorten --duration or lower --sample-rate"
    need = n * BYTES_PER_SAMPLE.get(suffix, 26)
    avail = available_memory()
    if avail is not None and not need <= MEMORY_FRACTION * avail:
        raise ValueError(f"{what}: writing {str(output)!r} needs about {_gb(need)} of memory "
                         f"({BYTES_PER_SAMPLE.get(suffix, 26)} bytes per sample), more than the "
                         f"{_gb(MEMORY_FRACTION * avail)} it may take ({MEMORY_FRACTION:.0%} of "
                         f"the {_gb(avail)} available): {fix}")
    parent = Path(output).parent if str(Path(output).parent) else Path(".")
    try:
        free = shutil.disk_usage(parent).free
    except OSError:
        return
    size = n * _FILE_BYTES_PER_SAMPLE.get(suffix, 40)
    if not size <= free:
        raise ValueError(f"{what}: {str(output)!r} would take about {_gb(size)}, more than the "
                         f"{_gb(free)} free in {str(parent)!r}: {fix}")

#: the first bytes of a CSV series granex simulate writes (its first comment)
_CSV_HEAD = b"# granex: simulate "


def _written_by_granex(path: Path) -> bool:
    """Whether ``path`` is a series file ``granex simulate`` wrote (never a link)."""
    if path.is_symlink() or not path.is_file():
        return False
    if path.suffix.lower() == ".csv":
        with path.open("rb") as f:
            return f.read(len(_CSV_HEAD)) == _CSV_HEAD
    import xarray as xr

    try:
        with xr.open_dataset(path) as ds:
            return "granex_version" in ds.attrs and "theta" in ds.variables
    except Exception:  # not a netCDF file xarray reads: not granex's
        return False


def check_output(output: str | os.PathLike) -> None:
    """Refuse, before anything is computed, an output file granex must not write.

    The folders' rule for one file: the parent must exist, and an existing file is
    replaced only when it is a series granex simulate wrote.

    Raises
    ------
    granex.errors.InputFileError
        A directory, a missing parent folder, or a file (or link) granex did not write.
    """
    path = Path(output)
    parent = path.parent if str(path.parent) else Path(".")
    io.check_output_name(path, "output file")  # UTF-8, not too long, not a link
    if path.is_dir():
        raise InputFileError(f"output {str(path)!r} is a directory", "give a file name")
    if not parent.is_dir():
        raise InputFileError(f"the folder {str(parent)!r} of the output does not exist",
                             "create it first, or give another output")
    if os.path.lexists(path) and not _written_by_granex(path):
        raise InputFileError(f"{str(path)!r} exists and was not written by granex simulate",
                             "move it away, or give another output file; a file of yours "
                             "is never replaced")


#: the shaking condition and simulation settings a material file's [shaking] table may give
SHAKING_PARAMETERS: tuple[str, ...] = (*SHAKING_KEYS, "seed")


#: the unit written after each scalar metadata value of a simulated CSV (SI, angles in rad; the
#: angle column alone is in mrad, as its name ``theta_mrad`` says)
CSV_ATTRIBUTE_UNITS: dict[str, str] = {
    "a_s": "m", "f_s": "Hz", "duration": "s", "requested_duration": "s", "sample_rate": "Hz",
    "jump": "rad", "sensor_noise": "rad", "ou_time": "s", "theta0": "rad", "sigma": "rad",
    "tau0": "s", "tau_x": "s", "D": "rad^2/s", "model_a0": "m", "model_theta_el": "rad",
    "model_theta_f": "rad", "model_g": "m/s^2", "log_tau_x": "ln s", "model_attempt": "s",
    "model_rate": "Hz",
}


def simulate_file(output: str | os.PathLike, material: Mapping[str, Any] | None = None, *,
                  file: str | os.PathLike | None = None,
                  shaking: Mapping[str, Any] | None = None,
                  method: Literal["event", "cycle"] = "event", allow_fluid: bool = False,
                  progress: bool = False) -> str:
    """Simulate theta(t) for one shaking condition and write it to ``output``.

    Parameters
    ----------
    output : path-like
        ``.nc`` (netCDF, all metadata) or ``.csv`` (column ``theta_mrad`` in mrad, scalar
        metadata as comments, each with its unit of :data:`CSV_ATTRIBUTE_UNITS`: SI, angles in
        rad).
    material : mapping, optional
        Material parameters overriding the file's (:func:`granex.workflows.materials.build_model`).
    file : path-like, optional
        A TOML material file; its ``[shaking]`` table gives defaults for ``shaking``.
    shaking : mapping, optional
        :data:`SHAKING_PARAMETERS` in SI units (a_s [m], f_s [Hz], duration [s], sample_rate
        [Hz], jump [rad], sensor_noise [rad], seed); None values are not given. a_s, f_s and
        duration are required (here or in the file).
    method : {"event", "cycle"}
        The simulator's event-driven fast path or its per-cycle reference.
    allow_fluid : bool
        Simulate at Gamma >= 1 too (refused by default, as ``granex dem`` does: the bed
        leaves the floor there, outside the model's weakly vibrated regime; a bare
        ``-a 0.6`` is 0.6 m, Gamma ~ 3e4).
    progress : bool
        A progress bar of the samples made, on stderr when it is a terminal.

    Returns
    -------
    str
        One line saying what was written.

    Raises
    ------
    ValueError
        A missing amplitude, frequency or duration, an output that is not .nc or .csv, a
        shaking at Gamma >= 1 without ``allow_fluid``, or a series too large for the memory
        or the disk (:func:`check_footprint`).
    granex.errors.InputFileError
        An output granex must not write (:func:`check_output`): a file it did not write
        is never replaced.
    """
    options = read_material_file(file) if file is not None else {}
    m = build_model({**options, **{k: v for k, v in (material or {}).items() if v is not None}})
    params = {k: options.get(k) for k in SHAKING_PARAMETERS}
    params.update({k: v for k, v in (shaking or {}).items() if v is not None})
    flags = {k: a for a, k in SHAKING_ALIASES.items()}  # the flags of granex simulate
    for key in ("a_s", "f_s", "duration"):
        if params[key] is None:
            raise ValueError(f"missing --{flags.get(key, key)} (or a [shaking] {key} in the "
                             "material file)")
    call: dict[str, Any] = dict(sample_rate=params["sample_rate"], seed=params["seed"],
                                method=method)
    for key in ("jump", "sensor_noise"):
        if params[key] is not None:
            call[key] = params[key]
    suffix = Path(output).suffix.lower()
    if suffix not in (".nc", ".csv"):
        raise ValueError(f"output {str(output)!r} must end in .nc or .csv")
    check_output(output)
    a_s, f_s = params["a_s"], params["f_s"]
    if not allow_fluid and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                               and v > 0 for v in (a_s, f_s)):
        with np.errstate(over="ignore"):  # f_s = 1e300: Gamma = inf, refused below
            gamma = float(m.gamma(a_s, f_s))
        if gamma >= 1.0:
            raise ValueError(
                f"amplitude {a_s:.4g} m at frequency {f_s:.4g} Hz gives Gamma = {gamma:.3g} "
                ">= 1: the bed leaves the floor (fluidised), outside the weakly vibrated "
                "regime of the model; check the amplitude's unit (-a 0.6 is 0.6 m, 0.6um is "
                "0.6 micrometres), or pass --allow-fluid to simulate it anyway")
    rate = params["sample_rate"] if params["sample_rate"] is not None else params["f_s"]
    if all(isinstance(v, (int, float)) and v > 0 for v in (rate, params["duration"])):
        check_footprint(output, params["duration"], rate)  # the core checks the values
    args = (m, params["a_s"], params["f_s"], params["duration"])
    bar = progress_bar(None, progress, "granex simulate", "sample")
    call["progress"] = advance(bar)
    try:
        return _write(output, suffix, args, call)
    finally:
        bar.close()


def _write(output: str | os.PathLike, suffix: str, args: tuple, call: dict[str, Any]) -> str:
    """Simulate and write the series (:func:`simulate_file`, its inputs checked)."""
    if suffix == ".nc":
        ds = simulate.vibration_dataset(*args, **call)
        io.write_netcdf(output, ds)
        attrs, n_samples = ds.attrs, ds.sizes["time"]
    else:
        theta = simulate.vibration(*args, **call)
        attrs, n_samples = theta.attrs, theta.sizes["time"]
        comments: dict[str, Any] = {
            "granex": f"simulate {__version__}; column theta_mrad in mrad, time in s; the "
                      "metadata below in SI units as marked (angles in rad)"}
        comments.update({k: (f"{float(v)!r} {CSV_ATTRIBUTE_UNITS[k]}"
                             if k in CSV_ATTRIBUTE_UNITS and isinstance(v, (int, float)) else v)
                         for k, v in sorted(attrs.items())
                         if isinstance(v, (int, float, str)) and k not in ("units", "long_name")})
        io.write_csv(output, {"time": theta["time"].values, "theta_mrad": theta.values * 1e3},
                     comments=comments)
    tau = attrs.get("tau_x")
    n_ev = attrs.get("n_fractures")
    return (f"wrote {output}: {n_samples} samples at "
            f"{attrs.get('sample_rate', float('nan')):.6g} Hz"
            + (f", tau_x = {tau:.4g} s" if isinstance(tau, float) else "")
            + (f", {n_ev} fractures" if n_ev is not None else ""))
