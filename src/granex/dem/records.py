"""Per-cycle records of a theta(t) series: spread within each cycle, change per cycle, jumps.

Works on any theta(time) DataArray sampled a whole number of times per shaking cycle (a DEM
run, or ``granex.simulate.vibration`` with ``sample_rate = k f_s``). Blind: the jump
threshold is set from the data's own per-cycle changes, never from a simulation's truth.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from granex._validation import check_choice, check_int, check_scalar

__all__ = ["cycle_records", "JUMP_SCALES", "MAD_TO_SIGMA"]

JumpScale = Literal["change", "spread"]
#: What ``threshold`` multiplies (:func:`cycle_records`).
JUMP_SCALES: tuple[str, ...] = ("change", "spread")

#: ``1.4826 * MAD`` estimates the standard deviation of a Gaussian.
MAD_TO_SIGMA = 1.482602218505602


def _cycles(theta: xr.DataArray | NDArray, samples_per_cycle: int | None
            ) -> tuple[NDArray, int, float | None]:
    values = np.asarray(theta, dtype=np.float64)
    if values.ndim != 1:
        raise ValueError(f"theta must be one-dimensional, got shape {values.shape}")
    attrs = getattr(theta, "attrs", {})
    if samples_per_cycle is None:
        if "samples_per_cycle" in attrs:
            samples_per_cycle = int(attrs["samples_per_cycle"])
        elif "sample_rate" in attrs and "f_s" in attrs:
            ratio = float(attrs["sample_rate"]) / float(attrs["f_s"])
            if abs(ratio - round(ratio)) > 1e-9 * ratio:
                raise ValueError(f"sample_rate/f_s = {ratio!r} is not a whole number of "
                                 "samples per cycle; pass samples_per_cycle")
            samples_per_cycle = int(round(ratio))
        else:
            raise ValueError("samples_per_cycle is needed: theta's attrs have neither "
                             "'samples_per_cycle' nor 'sample_rate' and 'f_s'")
    spc = check_int("samples_per_cycle", samples_per_cycle, 2)
    # a cycle's change needs the first sample of the next one
    n_cyc = (values.size - 1) // spc
    if n_cyc < 3:
        raise ValueError(f"theta has {values.size} samples: at least 3 whole cycles of "
                         f"{spc} samples and one more sample are needed")
    f_s = float(attrs["f_s"]) if "f_s" in attrs else None
    return values[: n_cyc * spc + 1], spc, f_s


def cycle_records(theta: xr.DataArray | NDArray, samples_per_cycle: int | None = None,
                  threshold: float = 5.0, jump_angle: float | None = None,
                  jump_scale: JumpScale = "change") -> xr.Dataset:
    """Per-cycle spread, change and maximum fluctuation of theta; jumps above a threshold.

    Parameters
    ----------
    theta : xarray.DataArray or array_like, shape (n,)
        Angle [rad] sampled ``samples_per_cycle`` times per cycle from a cycle's start; a
        cycle is recorded when the first sample of the next one exists (the last cycle of a
        series of whole cycles is dropped).
    samples_per_cycle : int, optional
        Default from theta's attrs (``samples_per_cycle``, or ``sample_rate / f_s``).
    threshold : float
        A cycle is a jump (a detected rearrangement) when ``|change - median(change)|``
        exceeds ``threshold`` times the record's scale (``jump_scale``), > 0.
    jump_angle : float, optional
        An absolute threshold [rad] on ``|change - median|`` instead, > 0 (overrides
        ``threshold``).
    jump_scale : {"change", "spread"}
        The record's scale: ``"change"``, the robust standard deviation of the per-cycle
        changes (``1.4826 * MAD``; a threshold that rises with the jumps themselves when they
        are most cycles, so it finds only the largest); ``"spread"``, the median
        within-cycle spread (the reversible fluctuations of a cycle, the model's sigma):
        a jump moves the stroboscopic angle by more than ``threshold`` times the cycle's own
        fluctuations, however many cycles jump in both directions. With 5 (the default), a
        cycle whose two ends carry Gaussian fluctuations of that spread and no rearrangement
        exceeds it with probability ``2 Phi(-5 / sqrt 2) = 4e-4``. Either scale counts
        about the median change (a steady drift taken off): jumps of one sign move that
        centre towards them (more false alarms among the quiet cycles), and when they are
        most cycles the rule flags the quiet cycles instead (a drift and one-signed jumps on
        every other cycle cannot be told apart by the changes).

    Returns
    -------
    xarray.Dataset
        Over ``cycle`` (index) with coordinate ``time`` [s] of each cycle's start:
        ``change`` [rad] (theta at the next cycle's start minus at this one's), ``spread``
        [rad] (standard deviation of the cycle's fluctuations: its samples less the straight
        line between its ends and less the mean cycle shape over all cycles, the reversible
        response to the drive; the model's sigma), ``max_fluctuation`` [rad] (largest
        absolute fluctuation),
        ``jump`` (bool). attrs: ``jump_threshold`` [rad], ``change_scale`` [rad] (the robust
        standard deviation), ``threshold`` (in units of ``jump_scale``), ``jump_scale``,
        ``n_jumps``, ``jump_times`` [s],
        ``response_amplitude`` [rad] (standard deviation of the mean cycle shape).
    """
    thr = check_scalar("threshold", threshold, positive=True)
    jump_scale = check_choice("jump_scale", jump_scale, JUMP_SCALES)
    if jump_angle is not None:
        jump_angle = check_scalar("jump_angle", jump_angle, positive=True)
    v, spc, f_s = _cycles(theta, samples_per_cycle)
    n_cyc = (v.size - 1) // spc
    c = v[:-1].reshape(n_cyc, spc)
    ends = v[spc::spc]
    change = ends - c[:, 0]
    frac = np.arange(spc) / spc
    line = c[:, :1] + change[:, None] * frac[None, :]
    resid = c - line
    # the reversible (elastic) response to the drive repeats every cycle: the mean cycle
    # shape; what is left are the cycle's own fluctuations
    shape = resid.mean(axis=0)
    fluct = resid - shape[None, :]
    spread = fluct.std(axis=1, ddof=1)
    max_fl = np.abs(fluct).max(axis=1)
    med = np.median(change)
    scale = MAD_TO_SIGMA * float(np.median(np.abs(change - med)))
    unit = scale if jump_scale == "change" else float(np.median(spread))
    cut = thr * unit if jump_angle is None else jump_angle
    jump = np.abs(change - med) > cut if cut > 0 else np.zeros(n_cyc, dtype=bool)
    rule = (f"|change - median| > {jump_angle:g} rad" if jump_angle is not None
            else f"|change - median| > {thr:g} * 1.4826 MAD(change)" if jump_scale == "change"
            else f"|change - median| > {thr:g} * median(spread)")
    if f_s is not None:
        t = np.arange(n_cyc) / f_s
    else:
        t = np.arange(n_cyc, dtype=np.float64)
    ds = xr.Dataset(
        {"change": ("cycle", change, {"units": "rad", "long_name": "change per cycle"}),
         "spread": ("cycle", spread, {"units": "rad",
                                      "long_name": "intra-cycle spread of theta"}),
         "max_fluctuation": ("cycle", max_fl, {"units": "rad",
                                               "long_name": "largest intra-cycle fluctuation"}),
         "jump": ("cycle", jump, {"long_name": "detected rearrangement"})},
        coords={"cycle": np.arange(n_cyc),
                "time": ("cycle", t, {"units": "s" if f_s is not None else "cycles"})},
        attrs={"samples_per_cycle": spc, "threshold": thr, "change_scale": scale,
               "jump_scale": jump_scale,
               "jump_threshold": cut, "n_jumps": int(jump.sum()),
               "response_amplitude": float(shape.std()),
               "jump_times": t[jump],
               "jump_rule": rule})
    return ds
