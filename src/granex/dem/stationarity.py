"""Stationary rates from DEM runs: the aging curve, a waiting time chosen from it, a
stationarity test per run, and errors from the scatter between independently prepared beds.

Pure NumPy on the per-cycle jump flags of :func:`granex.dem.cycle_records` (or any boolean
array, one entry per shaking cycle).

- **Overdispersion.** Jumps come in avalanches, so counts scatter more than Poisson's. The
  dispersion index D of the counts in blocks of ``block`` cycles (:func:`dispersion_index`,
  at least 1: a Poisson process has D = 1) inflates every count's variance to ``D n``.
- **Halves test** (:func:`stationarity`): with n1 jumps in the first half and n2 in the
  second, ``z = (n2 - n1) / sqrt(D (n1 + n2))`` is ~N(0, 1) for a stationary process; |z| >
  ``z_max`` (3) fails and, unless ``warn=False``, says so with a :class:`DEMWarning`.
- **Aging curve** (:func:`aging_curve`): the jump rate per cycle in windows doubling in length
  since the start of the record (the end of the preparation).
- **Waiting time** (:func:`waiting_time`): the shortest initial cut, among geometric
  candidates up to half the record, after which the rest passes the halves test.
- **Between beds** (:func:`between_beds`): the mean of a quantity over independently prepared
  beds with the standard error of their scatter (not a Poisson error), with a warning under
  :data:`MIN_BEDS` beds.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from granex._validation import check_int, check_scalar
from granex.errors import DEMWarning

__all__ = ["MIN_BEDS", "Stationarity", "dispersion_index", "stationarity", "aging_curve",
           "waiting_time", "BetweenBeds", "between_beds"]

#: Beds per point below which the scatter's standard error is flagged.
MIN_BEDS = 6


def _flags(jumps: ArrayLike | xr.Dataset) -> NDArray[np.bool_]:
    if isinstance(jumps, xr.Dataset):
        jumps = jumps["jump"].values
    j = np.asarray(jumps)
    if j.ndim != 1:
        raise ValueError(f"jumps must be one flag per cycle (1-D), got shape {j.shape}")
    return j.astype(bool)


def dispersion_index(jumps: ArrayLike | xr.Dataset, block: int = 25) -> float:
    """Overdispersion of the jump counts, ``max(1, <(c_{b+1} - c_b)^2> / (2 <c>))`` over blocks
    of ``block`` cycles (the Allan form: 1 for a Poisson process, and a slow drift of the rate,
    which the halves test is there to detect, does not inflate it); 1 without jumps or with
    fewer than 3 blocks."""
    j = _flags(jumps)
    block = check_int("block", block, 1)
    nb = j.size // block
    if nb < 3 or not j.any():
        return 1.0
    counts = j[: nb * block].reshape(nb, block).sum(axis=1).astype(float)
    mean = counts.mean()
    if mean == 0:
        return 1.0
    return float(max(1.0, 0.5 * np.mean(np.diff(counts) ** 2) / mean))


@dataclass(frozen=True)
class Stationarity:
    """The halves test of one run.

    Attributes
    ----------
    n_first, n_second : int
        Jumps in the first and the second half of the cycles.
    dispersion : float
        D, the overdispersion factor used.
    z : float
        ``(n_second - n_first) / sqrt(D (n_first + n_second))`` (0 without jumps).
    p_value : float
        Two-sided normal p-value of z.
    stationary : bool
        ``|z| <= z_max``.
    n_cycles : int
    """

    n_first: int
    n_second: int
    dispersion: float
    z: float
    p_value: float
    stationary: bool
    n_cycles: int


def stationarity(jumps: ArrayLike | xr.Dataset, *, z_max: float = 3.0, block: int = 25,
                 warn: bool = True) -> Stationarity:
    """The halves test (module docstring) of one run's per-cycle jump flags.

    Parameters
    ----------
    jumps : array_like of bool or xarray.Dataset
        One flag per cycle, or :func:`granex.dem.cycle_records`'s Dataset (its ``jump``).
    z_max : float
        Largest |z| passed, > 0.
    block : int
        Cycles per block of the dispersion index.
    warn : bool
        Issue a :class:`granex.errors.DEMWarning` when the test fails.
    """
    j = _flags(jumps)
    z_max = check_scalar("z_max", z_max, positive=True)
    if j.size < 2:
        raise ValueError(f"the halves test needs at least 2 cycles, got {j.size}")
    half = j.size // 2
    n1, n2 = int(j[:half].sum()), int(j[half: 2 * half].sum())
    d = dispersion_index(j, block)
    z = (n2 - n1) / math.sqrt(d * (n1 + n2)) if n1 + n2 > 0 else 0.0
    p = float(2.0 * stats.norm.sf(abs(z)))
    ok = abs(z) <= z_max
    if warn and not ok:
        warnings.warn(
            f"the jump rate is not stationary: {n1} jumps in the first half of {j.size} cycles "
            f"against {n2} in the second (z = {z:+.2f}, overdispersion D = {d:.3g}); wait "
            "longer before recording (a waiting time from granex.dem.stationarity.waiting_time"
            ") or record longer", DEMWarning, stacklevel=2)
    return Stationarity(n_first=n1, n_second=n2, dispersion=d, z=float(z), p_value=p,
                        stationary=ok, n_cycles=int(j.size))


def aging_curve(jumps: ArrayLike | xr.Dataset, f_s: float, n_windows: int = 8) -> xr.Dataset:
    """Jump rate per cycle in geometrically growing windows since the start of the record.

    Parameters
    ----------
    jumps : array_like of bool or xarray.Dataset
        One flag per cycle from the end of the preparation.
    f_s : float
        Shaking frequency [Hz] (for the times).
    n_windows : int
        Windows, >= 2, each twice as long as the one before (the last is the record's second
        half); edges rounded to whole cycles (windows that would be empty are dropped).

    Returns
    -------
    xarray.Dataset
        over ``window``: ``t_start``, ``t_end`` [s], ``cycles``, ``jumps``, ``rate`` (per
        cycle) and ``rate_err`` (``sqrt(D max(jumps, 1)) / cycles``, D of the whole record).
    """
    j = _flags(jumps)
    f_s = check_scalar("f_s", f_s, positive=True)
    n_windows = check_int("n_windows", n_windows, 2)
    edges = np.unique(np.concatenate([[0], np.round(
        j.size * 2.0 ** -np.arange(n_windows - 1, -1, -1)).astype(int)]))
    d = dispersion_index(j)
    counts = np.array([int(j[a:b].sum()) for a, b in zip(edges[:-1], edges[1:], strict=True)])
    cycles = np.diff(edges)
    ds = xr.Dataset(
        {"t_start": ("window", edges[:-1] / f_s), "t_end": ("window", edges[1:] / f_s),
         "cycles": ("window", cycles), "jumps": ("window", counts),
         "rate": ("window", counts / cycles),
         "rate_err": ("window", np.sqrt(d * np.maximum(counts, 1)) / cycles)},
        attrs={"dispersion": d, "f_s": f_s})
    return ds


def waiting_time(jumps: ArrayLike | xr.Dataset, *, z_max: float = 3.0, n_candidates: int = 12
                 ) -> int | None:
    """The shortest initial cut [cycles] after which the rest of the record passes the
    halves test; candidates 0 and geometric up to half the record. None when none does."""
    j = _flags(jumps)
    n_candidates = check_int("n_candidates", n_candidates, 2)
    cuts = np.unique(np.concatenate([[0], np.round(np.geomspace(1, j.size // 2,
                                                                 n_candidates)).astype(int)]))
    for cut in cuts:
        if stationarity(j[cut:], z_max=z_max, warn=False).stationary:
            return int(cut)
    return None


@dataclass(frozen=True)
class BetweenBeds:
    """A quantity over independently prepared beds.

    Attributes
    ----------
    mean, stderr : float
        Mean and standard error of the scatter, ``std(ddof=1) / sqrt(n)``.
    n_beds : int
    """

    mean: float
    stderr: float
    n_beds: int


def between_beds(values: ArrayLike, *, warn: bool = True) -> BetweenBeds:
    """Mean over beds with the standard error of their scatter (a warning under
    :data:`MIN_BEDS` beds: the error's own relative error is ~1/sqrt(2 (n - 1)))."""
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size < 2 or not np.all(np.isfinite(v)):
        raise ValueError(f"values must hold at least 2 finite numbers (one per bed), got {v!r}")
    if warn and v.size < MIN_BEDS:
        warnings.warn(f"only {v.size} beds: the scatter's standard error is itself uncertain by "
                      f"~{1 / math.sqrt(2 * (v.size - 1)):.0%}; prepare >= {MIN_BEDS} beds per "
                      "point", DEMWarning, stacklevel=2)
    return BetweenBeds(mean=float(v.mean()), stderr=float(v.std(ddof=1) / math.sqrt(v.size)),
                       n_beds=int(v.size))
