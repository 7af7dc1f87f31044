"""The susceptibility of the oscillator in a shaken medium, scanned over the shaking amplitude.

The medium's relaxation time is the extreme-event model's ``tau_x(a_s, f_s)``, so at a fixed
drive frequency f_p the loss factor ``tan(phi)(a_s)`` passes through the loss peak where
``omega_p tau_x(a_s) = (1 + Delta)^(-1/2)``: the loss peak versus Gamma of the experiment
(D'Anna & Gremaud 2001), computed exactly from the model (no simulation; for simulated lock-in
measurements see :func:`granex.instrument.simulated_calibration`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.optimize
import xarray as xr
from numpy.typing import ArrayLike

from granex import units
from granex._validation import as_float_array, check_scalar
from granex.instrument.oscillator import TorsionOscillator
from granex.model import ExtremeEventModel

__all__ = ["peak_amplitude", "susceptibility_scan"]


def peak_amplitude(model: ExtremeEventModel, f_s: float, drive_frequency: float, delta: float,
                   method: str = "exact") -> float:
    """The amplitude a_s [m] where ``omega_p tau_x(a_s, f_s) = (1 + Delta)^(-1/2)``.

    Inertia-free peak position, searched between the elastic threshold a0 and the fluid
    limit (Gamma = gamma_f); a ValueError when no amplitude there reaches it.
    """
    f_s = check_scalar("f_s", f_s, positive=True)
    fp = check_scalar("drive_frequency", drive_frequency, positive=True)
    d = check_scalar("delta", delta, minimum=0.0)
    target = math.log((1.0 + d) ** -0.5 / (2.0 * math.pi * fp))
    a0 = float(model.a0)
    lo = a0 * (1.0 + 1e-9)
    hi = float(units.amplitude(float(getattr(model, "gamma_f", 1.0)), f_s))
    if not hi > lo:
        raise ValueError(f"at f_s = {f_s!r} Hz the medium is fluid before it leaves the "
                         "elastic regime: no loss peak")

    def g(a: float) -> float:
        return float(model.log_tau(a, f_s, method=method)) - target

    if not g(lo) > 0 or not g(hi) < 0:
        raise ValueError(f"no shaking amplitude in ({lo:.3g}, {hi:.3g}) m gives "
                         f"omega_p tau_x = (1 + Delta)^(-1/2) at f_p = {fp!r} Hz")
    return float(scipy.optimize.brentq(g, lo, hi, xtol=1e-14 * a0, rtol=1e-13))


def susceptibility_scan(model: ExtremeEventModel, a_s: ArrayLike, f_s: float,
                        drive_frequency: float, *, inertia: float, stiffness: float,
                        medium_stiffness: float, damping: float = 0.0, method: str = "exact"
                        ) -> xr.Dataset:
    """chi, tan(phi) and tau_x at f_p over shaking amplitudes ``a_s``.

    Parameters
    ----------
    model : granex.model.ExtremeEventModel
    a_s : array_like, shape (n,)
        Shaking amplitudes [m], >= 0.
    f_s : float
        Shaking frequency [Hz].
    drive_frequency : float
        f_p [Hz].
    inertia, stiffness, medium_stiffness, damping : float
        The oscillator (:class:`TorsionOscillator`).
    method : str
        Of ``model.log_tau``.

    Returns
    -------
    xarray.Dataset
        On dimension ``a_s`` [m]: ``chi_real``, ``chi_imag`` [rad/(N m)], ``tan_phi``,
        ``tau_x`` [s] (inf when elastic), ``gamma`` (reduced acceleration); attrs: the inputs,
        ``delta`` and ``peak_amplitude`` [m] (where the inertia-free peak sits, when reached).
    """
    a = as_float_array("a_s", a_s).ravel()
    fp = check_scalar("drive_frequency", drive_frequency, positive=True)
    oscs = [TorsionOscillator.in_shaken_medium(model, float(x), f_s, inertia=inertia,
                                               stiffness=stiffness,
                                               medium_stiffness=medium_stiffness,
                                               damping=damping, jumps=False, method=method)
            for x in a]
    chi = np.array([o.susceptibility(fp) for o in oscs], dtype=complex)
    tan = -chi.imag / chi.real
    tau = np.array([o.medium_tau for o in oscs])
    delta = medium_stiffness / stiffness
    attrs: dict[str, Any] = {"f_s": float(f_s), "drive_frequency": fp, "inertia": inertia,
                             "stiffness": stiffness, "medium_stiffness": medium_stiffness,
                             "damping": damping, "delta": delta}
    try:
        attrs["peak_amplitude"] = peak_amplitude(model, f_s, fp, delta, method=method)
    except ValueError:
        pass
    return xr.Dataset(
        {"chi_real": ("a_s", chi.real, {"units": "rad/(N m)"}),
         "chi_imag": ("a_s", chi.imag, {"units": "rad/(N m)"}),
         "tan_phi": ("a_s", tan, {"long_name": "loss factor"}),
         "tau_x": ("a_s", tau, {"units": "s"}),
         "gamma": ("a_s", np.asarray(units.gamma(a, f_s), dtype=float),
                   {"long_name": "reduced peak acceleration"})},
        coords={"a_s": ("a_s", a, {"units": "m"})}, attrs=attrs)
