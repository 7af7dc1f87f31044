"""Gaps a record's maker filled by interpolation, found from the data and made gaps again.

A tool that refuses NaN leads experimenters to fill their dropouts: with the last value held
(constant), a straight line (linear) or a cubic spline. A filled run is a polynomial of order
p = 0, 1 or 3 over its samples, so its ``(p + 1)``-th differences vanish there (to the
rounding of the values); a measured record's differences do not, except by chance. The
blind pipeline (:func:`granex.analysis.summarize`) marks the filled samples NaN, the gaps
it already handles (Welch segments skipped, structure-factor pairs counted exactly), and
says so in a warning.

The rule (:func:`find_filled`)
------------------------------
For each order k = 1, 2, 4 (constant, linear, cubic fills), a k-th difference counts as
zero where it is below both ``1e-3 median(|d_k|)`` and the rounding of computed values,
``2^k 16 eps`` times the largest |x| it takes, for at least half of a run (which then
extends over the differences zero to the rounding of the largest |x| within 64 samples).
A noiseless record's smooth relaxation has small higher differences, not zero ones. A run
of ``r`` consecutive zero differences is a fill only where chance runs that long are rare
where it lies: with ``p`` the fraction of zero k-th differences on its flanks
(``max(4 r, 64)`` samples each side), ``p^r < 1e-3 / N`` (N the record's length), and
``r >= 3``. So:

- on a record with noise, chance zeros do not occur: every run of 3 and more is found (a
  fill of one or two samples is not, and biases nothing measurable);
- ADC quantisation gives repeated values and zero differences by chance, clustered where the
  signal is slow. A quantised record (values on a grid ``offset + q n``, :func:`adc_step`)
  is tested otherwise: a value between the grid's steps was computed, never measured, so
  off-grid runs are fills (grown over the straight or cubic stretch around them); a held
  value (on the grid) must also outlast the record's own runs of repeated values by far
  (3x their 99.9th percentile). A value held on a quantised record whose own plateaus are
  as long is not found: there the data cannot tell them apart;
- a real slow signal (smooth, or quantised into plateaus) has zero differences all around
  its runs, or none at all: nothing is flagged on it (checked on slow quantised walks and
  sinusoids in tests/analysis/test_fills.py).

The samples flagged are every sample that enters a zero difference of a run (a run of r
zero k-th differences flags r + k samples: the filled ones and up to k real neighbours).
A file printed with fewer digits than its values carry hides a fill from the rounding test
(and shows it to the grid test only where its values lie on a grid): an assumption of the
rule is that the values are read as computed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.ndimage
from numpy.typing import NDArray

__all__ = ["FilledRuns", "adc_step", "find_filled"]

#: orders of the differences checked, and the fill each reveals
_ORDERS = ((1, "constant"), (2, "linear"), (4, "cubic"))
#: a difference below this fraction of the record's median |difference| is zero
_RELATIVE_ZERO = 1e-3
#: expected number of chance runs per record that a fill must beat
_FALSE_RUNS = 1e-3
#: a difference is zero within this many float epsilons (times 2^k and its largest |x|)
_ROUNDING = 16.0
#: [samples] the neighbourhood whose largest |x| sets the rounding
_NEAR = 64
#: the shortest run of zero differences taken for a fill
_MIN_RUN = 3
#: on a quantised record, a held value must exceed this many times the 99.9th percentile
#: of the lengths of the record's runs of repeated values
_PLATEAU_FACTOR = 3.0


@dataclass(frozen=True, eq=False)
class FilledRuns:
    """Runs of a record that look filled by interpolation.

    Attributes
    ----------
    mask : ndarray of bool, shape (N,)
        True on the samples taken for filled.
    runs : tuple of (start, stop, kind)
        Sample ranges ``start:stop`` and the fill they look like ("constant", "linear",
        "cubic"), in order.
    """

    mask: NDArray[np.bool_]
    runs: tuple[tuple[int, int, str], ...]

    @property
    def n_samples(self) -> int:
        return int(np.count_nonzero(self.mask))

    def describe(self) -> str:
        """A short text: how many runs of which kind, the longest."""
        kinds: dict[str, int] = {}
        for _, _, kind in self.runs:
            kinds[kind] = kinds.get(kind, 0) + 1
        longest = max((stop - start for start, stop, _ in self.runs), default=0)
        shown = ", ".join(f"{n} {k}" for k, n in kinds.items())
        return f"{len(self.runs)} runs ({shown}; the longest {longest} samples)"


def _runs(flag: NDArray[np.bool_]) -> NDArray[np.int64]:
    """(start, stop) of the runs of True in ``flag``, shape (n_runs, 2)."""
    edges = np.diff(np.concatenate(([0], flag.view(np.int8), [0])))
    return np.column_stack([np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)])


def adc_step(x: NDArray[np.float64]) -> float | None:
    """The record's quantisation step (values on a grid ``offset + q n``), or None.

    The candidate is the smallest nonzero |first difference| that recurs (at least 0.1 % of
    them, to a relative 1e-9): a filled run's fractional steps are few. It is the step when
    at least 95 % of the first differences are whole multiples of it."""
    d = np.abs(np.diff(x))
    d = d[np.isfinite(d) & (d > 0)]
    if d.size < 100:
        return None
    scale = float(np.max(d))
    keys, counts = np.unique(np.round(d / scale, 9), return_counts=True)
    common = keys[counts >= max(2, int(1e-3 * d.size))]
    if common.size == 0:
        return None
    key = np.round(d / scale, 9)
    q = float(np.median(d[key == common[0]]))
    r = d / q
    if np.mean(np.abs(r - np.round(r)) <= 1e-6 * np.maximum(r, 1.0)) < 0.95:
        return None
    return q


def _off_grid(x: NDArray[np.float64], q: float) -> NDArray[np.bool_]:
    """Samples off the grid ``offset + q n`` (the offset most samples share)."""
    ok = np.isfinite(x)
    ref = x[np.flatnonzero(ok)[0]]
    r = (x - ref) / q
    frac = r - np.round(r)
    offset = float(np.median(frac[ok]))
    dev = frac - offset
    dev -= np.round(dev)
    tol = 1e-6 * np.maximum(1.0, np.abs(r))
    return ok & (np.abs(dev) > tol)


def find_filled(x: NDArray[np.float64]) -> FilledRuns:
    """The runs of ``x`` that look filled (module docstring); NaN samples are never flagged.

    Parameters
    ----------
    x : ndarray, shape (N,)
        The record (any unit), NaN allowed.

    Returns
    -------
    FilledRuns
    """
    n = x.size
    mask = np.zeros(n, dtype=bool)
    runs: list[tuple[int, int, str]] = []
    q = adc_step(x)
    if q is not None:
        # no ADC writes a value between its steps: those samples were computed
        off = _off_grid(x, q)
        if off.any():
            # a fill's samples land on the grid now and then: its run is grown over the
            # straight (zero d2) or cubic (zero d4) stretch around the off-grid samples
            tiny = 1e-6 * q + 64 * np.finfo(np.float64).eps * float(np.nanmax(np.abs(x)))
            for k in (2, 4):
                dk = np.abs(np.diff(x, k))
                for start, stop in _runs(np.isfinite(dk) & (dk <= tiny * 2**k)):
                    if off[start : stop + k].any():
                        off[start : stop + k] = True
            for start, stop in _runs(off):
                runs.append((int(start), int(stop), "interpolated (off the ADC grid)"))
                mask[start:stop] = True
    for k, kind in _ORDERS:
        if n < k + _MIN_RUN + 1 or (q is not None and k > 1):
            # quantised: an on-grid run of zero higher differences is a plateau (k = 1) or
            # a ramp of whole steps; a computed fill leaves the grid (found above)
            continue
        d = np.abs(np.diff(x, k))
        ok = np.isfinite(d)
        if not ok.any():
            continue
        scale = float(np.median(d[ok]))
        # zero to the rounding of computed values (not merely small: a noiseless record's
        # smooth relaxation has small higher differences, never zero ones): of the k + 1
        # values a difference takes; a run found so is extended over the differences zero
        # to the rounding of the largest |x| within 64 samples (an interpolant's values
        # near a zero crossing carry the rounding of the values around them)
        ax = np.where(np.isfinite(x), np.abs(x), 0.0)
        own = ax[: d.size].copy()
        for j in range(1, k + 1):
            np.fmax(own, ax[j : j + d.size], out=own)
        near = scipy.ndimage.maximum_filter1d(ax, 2 * _NEAR + 1, mode="nearest")
        eps = 2.0**k * _ROUNDING * np.finfo(np.float64).eps
        small = ok & (d <= _RELATIVE_ZERO * scale)
        strict = small & (d <= eps * own)
        zero = small & (d <= eps * near[: d.size])
        found = _runs(zero)
        if found.size:
            cs = np.concatenate(([0], np.cumsum(strict)))
            found = found[(cs[found[:, 1]] - cs[found[:, 0]]) * 2 >= found[:, 1] - found[:, 0]]
        if not found.size:
            continue
        # zeros and valid differences counted on each run's flanks (max(4 r, 64) samples a
        # side): the chance of a run this long where the record is as it is around it
        cz = np.concatenate(([0], np.cumsum(zero)))
        cv = np.concatenate(([0], np.cumsum(ok)))
        limit = np.log(_FALSE_RUNS / n)
        lengths = found[:, 1] - found[:, 0]
        w = np.maximum(4 * lengths, 64)
        lo_f = np.maximum(found[:, 0] - w, 0)
        hi_f = np.minimum(found[:, 1] + w, d.size)
        zeros = (cz[found[:, 0]] - cz[lo_f]) + (cz[hi_f] - cz[found[:, 1]])
        valid = (cv[found[:, 0]] - cv[lo_f]) + (cv[hi_f] - cv[found[:, 1]])
        p_local = (zeros + 1.0) / (valid + 2.0)  # never 0 or 1 on a short flank
        odd = (lengths >= _MIN_RUN) & (lengths * np.log(p_local) < limit)
        if q is not None and odd.any() and not odd.all():
            # quantised: a held value must also outlast the record's own plateaus by far
            # (they cluster where the signal is slow, beyond any independence rule)
            odd &= lengths > _PLATEAU_FACTOR * np.percentile(lengths[~odd], 99.9)
        for start, stop in found[odd]:
            lo, hi = int(start), int(stop + k)
            # a constant run has zero higher differences too: named by its lowest order
            if not mask[lo:hi].all():
                runs.append((lo, hi, kind))
            mask[lo:hi] = True
    mask &= np.isfinite(x)
    runs.sort()
    return FilledRuns(mask=mask, runs=tuple(runs))
