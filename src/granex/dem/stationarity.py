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
- **Waiting time** (:func:`waiting_time`): the cut where the rate changed (the cumulative
  count's largest departure from a constant rate, CUSUM, significant at the halves test's
  level), sought again in the rest; the rest must pass the halves test.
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
from scipy import special, stats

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
    allan = _allan(j, block) if j.any() else None
    if allan is None or allan[1] == 0:
        return 1.0
    return float(max(1.0, allan[0] / allan[1]))


def _allan(j: NDArray[np.bool_], block: int) -> tuple[float, float] | None:
    """Over the whole blocks of ``block`` cycles: the Allan variance of the jump counts,
    ``<(c_{b+1} - c_b)^2> / 2``, and their mean; None with fewer than 3 blocks."""
    nb = j.size // block
    if nb < 3:
        return None
    counts = j[: nb * block].reshape(nb, block).sum(axis=1).astype(float)
    return 0.5 * float(np.mean(np.diff(counts) ** 2)), float(counts.mean())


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


def _change_point(j: NDArray[np.bool_], block: int) -> tuple[int, float]:
    """The cycle after which the jump rate changed most, and the significance of that change.

    CUSUM: the cumulative count's largest departure from a constant rate's straight line,
    ``max_k |S_k - k N/n|``, scaled by its null standard deviation ``sqrt(n p (1 - p) D_b)``
    (``D_b``: the block counts' Allan overdispersion against Bernoulli flags, at least 1),
    is the largest excursion of a Brownian bridge for a stationary record: its p-value is
    Kolmogorov's distribution. Returns (k, p); (0, 1) without jumps or with every cycle one.
    """
    n, total = j.size, int(j.sum())
    if total in (0, n):
        return 0, 1.0
    p = total / n
    allan = _allan(j, block)
    d_b = 1.0 if allan is None else max(1.0, allan[0] / (block * p * (1.0 - p)))
    dev = np.cumsum(j) - np.arange(1, n + 1) * p
    k = int(np.argmax(np.abs(dev)))
    excursion = abs(float(dev[k])) / math.sqrt(n * p * (1.0 - p) * d_b)
    return k + 1, float(special.kolmogorov(excursion))


def waiting_time(jumps: ArrayLike | xr.Dataset, *, z_max: float = 3.0, block: int = 25
                 ) -> int | None:
    """The initial cut [cycles] after which the record's jump rate is stationary.

    The cut is where the rate changed (:func:`_change_point`: the cumulative count's largest
    departure from a constant rate), taken while that change is significant at the halves
    test's level (the two-sided normal p of ``z_max``, 2.7e-3 at 3), and sought again in the
    rest (a transient that relaxes in stages); 0 when the record shows no change. None when
    the cuts pass half the record or the rest then fails the halves test: no stationary
    part found. A cut is an estimate, not a bound: measured on seeded records (rate 0.3 per
    cycle for 60 cycles, then 0.02; 300 cycles), the change is found on 91-92 % of them, at a
    median cut of 59 cycles (10-90 %: 55-68); on stationary records of 300 cycles a cut is
    taken on 0.07 % (Poisson) and 3 % (avalanches of 5 cycles: their overdispersion is
    poorly estimated from 12 blocks) of them (tests/dem/test_stationarity.py).
    """
    j = _flags(jumps)
    z_max = check_scalar("z_max", z_max, positive=True)
    block = check_int("block", block, 1)
    alpha = float(2.0 * stats.norm.sf(z_max))
    cut = 0
    while True:
        k, p = _change_point(j[cut:], block)
        if p >= alpha:
            break
        cut += k
        if cut > j.size // 2:
            return None
    rest = j[cut:]
    if rest.size >= 2 and not stationarity(rest, z_max=z_max, block=block,
                                            warn=False).stationary:
        return None
    return int(cut)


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
