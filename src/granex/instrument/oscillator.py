"""The torsion oscillator in a viscoelastic medium: susceptibility, loss factor, loss peak.

Mechanics (convention ``e^{i omega t}``, ``chi = theta / M`` in rad per N m)
---------------------------------------------------------------------------
A rigid probe of moment of inertia ``I`` [kg m^2] hangs on a torsion spring ``K`` [N m/rad]
with its own viscous damping ``gamma0`` [N m s/rad]; the grains act on it through

* a **Maxwell arm** (``medium="maxwell"``): a spring ``k_g`` in series with a dashpot of
  damping ``k_g tau``. With ``xi`` the angle of the joint between spring and dashpot,

      I theta'' = -K theta - gamma0 theta' - k_g (theta - xi) + M(t)
      k_g tau xi' = k_g (theta - xi),

  so ``xi = theta / (1 + i omega tau)`` and the medium's torque is
  ``-k_g theta i omega tau / (1 + i omega tau)``:

      chi^-1(omega) = K - I omega^2 + i omega gamma0 + k_g i omega tau / (1 + i omega tau).

  ``tau = inf`` is a purely elastic medium (``chi^-1 = K + k_g - I omega^2 + i omega gamma0``).
* a **fluid-like** medium (``medium="viscous"``): a viscosity, ``chi^-1 = K - I omega^2 +
  i omega (gamma0 + eta)``; no loss peak below the resonance.

Loss factor and loss peak
-------------------------
``tan(phi) = Im chi^-1 / Re chi^-1`` (phi is the lag of theta behind the torque; positive
below the resonance, negative above it where ``Re chi^-1 < 0``). Inertia-free and with
``gamma0 = 0``, with ``x = omega tau`` and ``Delta = k_g / K``,

    tan(phi) = Delta x / (1 + (1 + Delta) x^2)                     (the Zener form),

which peaks at ``x = (1 + Delta)^(-1/2)`` with height ``Delta / (2 sqrt(1 + Delta))``: the loss
peak sits at ``omega_p tau = (1 + Delta)^(-1/2)``, not at ``omega_p tau = 1``. The paper's rule
``omega_p tau_x = 1`` is off by the relative amount ``1 - (1 + Delta)^(-1/2) ~ Delta / 2``: it
is negligible at a relative precision ``r`` only when ``Delta < 2 r`` (``Delta < 0.02`` for 1 %).
The inertia moves the peak by a relative ``O((f_p / f_0)^2)`` more, ``f_0`` the resonance;
:meth:`TorsionOscillator.loss_peak` finds the exact maximum and reports both corrections.

Noise (see :mod:`granex.instrument.langevin` for the simulation)
----------------------------------------------------------------
With each dissipative element carrying a thermal torque of strength ``2 x damping x T``
(``T`` is ``k_B T`` in J), the fluctuation-dissipation theorem gives the one-sided PSD
``S1(f) = 4 T |Im chi(omega)| / omega`` (its integral over f >= 0 is ``T chi(0) = T / K``:
equipartition). For ``1/tau << omega << omega_0``,
``|Im chi| = k_g / (omega tau (K + k_g)^2)``, hence the 1/f^2 noise

    S1(f) = 4 T k_g / (omega^2 tau (K + k_g)^2),     i.e. 1 / S1(f) = C tau,

with ``C = omega^2 (K + k_g)^2 / (4 T k_g)`` (:mod:`granex.instrument.calibration`). The
configurational jumps of the medium (jumps of rms ``J`` of its equilibrium ``xi``, one per mean
time ``t_J``) are a shot noise of the dashpot, of two-sided strength ``(k_g tau)^2 J^2 / t_J``,
the same as a thermal one at ``T_J = k_g tau J^2 / (2 t_J)``; with ``t_J = tau`` (the extreme-event
medium: its relaxation time is its time between fractures), ``T_J = k_g J^2 / 2``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from granex._validation import as_float_array, check_choice, check_scalar, scalar_or_array
from granex.instrument import langevin, statespace
from granex.model import ExtremeEventModel

__all__ = [
    "MEDIA",
    "LossPeak",
    "TorsionOscillator",
    "zener_loss_factor",
]

Medium = Literal["maxwell", "viscous"]
MEDIA: tuple[str, ...] = ("maxwell", "viscous")


def zener_loss_factor(x: ArrayLike, delta: ArrayLike) -> NDArray[np.float64] | float:
    """Inertia-free loss factor of a spring with a Maxwell arm, ``Delta x / (1 + (1 + Delta) x^2)``.

    Parameters
    ----------
    x : array_like
        ``omega tau`` (dimensionless), >= 0.
    delta : array_like
        ``Delta = k_g / K``, >= 0; broadcasts with ``x``.

    Returns
    -------
    float or ndarray
        tan(phi), shape of the broadcast inputs.
    """
    xa = as_float_array("x", x)
    d = as_float_array("delta", delta)
    out = d * xa / (1.0 + (1.0 + d) * xa * xa)
    return scalar_or_array(out, x, delta)


@dataclass(frozen=True)
class LossPeak:
    """The loss peak of an oscillator (from :meth:`TorsionOscillator.loss_peak`).

    Attributes
    ----------
    frequency : float
        Exact frequency of the maximum of tan(phi) below the resonance [Hz] (inertia and
        ``gamma0`` included).
    height : float
        tan(phi) there.
    zener_frequency : float
        The inertia-free ``(1 + Delta)^(-1/2) / (2 pi tau)`` [Hz].
    zener_height : float
        ``Delta / (2 sqrt(1 + Delta))``.
    naive_frequency : float
        The paper's rule ``1 / (2 pi tau)`` [Hz].
    delta : float
        ``k_g / K``.
    tau : float
        The medium's relaxation time [s].
    correction : float
        ``(1 + Delta)^(-1/2)``: ``omega_p tau`` at the inertia-free peak.
    naive_error : float
        Relative error of the rule ``omega_p tau = 1`` for tau, ``1 / (omega_p tau) - 1`` at the
        exact peak (``~ Delta / 2`` for small Delta).
    inertia_shift : float
        Relative shift of the exact peak from the Zener one, ``f / f_zener - 1``: the inertia's,
        ``O((f_p / f_0)^2)``, and the intrinsic damping's (a background loss).
    """

    frequency: float
    height: float
    zener_frequency: float
    zener_height: float
    naive_frequency: float
    delta: float
    tau: float
    correction: float
    naive_error: float
    inertia_shift: float

    def negligible(self, rtol: float = 0.01) -> bool:
        """Whether ``omega_p tau = 1`` gives tau within ``rtol`` (i.e. |naive_error| <= rtol)."""
        rtol = check_scalar("rtol", rtol, positive=True)
        return bool(abs(self.naive_error) <= rtol)

    def tau_from_peak(self, frequency: float) -> float:
        """tau [s] of a measured peak frequency with this peak's correction: ``x_p / (2 pi f)``."""
        f = check_scalar("frequency", frequency, positive=True)
        x_p = 2.0 * math.pi * self.frequency * self.tau
        return x_p / (2.0 * math.pi * f)


def _check_nonneg(name: str, value: object) -> float:
    return check_scalar(name, value, minimum=0.0)


@dataclass(frozen=True)
class TorsionOscillator:
    """A torsion oscillator coupled to a granular medium (see the module docstring).

    Parameters
    ----------
    inertia : float
        Moment of inertia ``I`` of the probe [kg m^2], > 0.
    stiffness : float
        Torsion spring ``K`` [N m/rad], > 0.
    damping : float
        Intrinsic viscous damping ``gamma0`` [N m s/rad], >= 0.
    medium_stiffness : float
        ``k_g`` of the Maxwell arm [N m/rad], >= 0 (0: no medium).
    medium_tau : float
        Relaxation time ``tau`` of the Maxwell arm [s], > 0; ``inf`` is an elastic medium.
    medium : {"maxwell", "viscous"}
        Maxwell arm, or a fluid-like medium of viscosity ``medium_viscosity``.
    medium_viscosity : float
        ``eta`` [N m s/rad] of the viscous medium, >= 0 (ignored for "maxwell").
    jump : float
        Rms of the Gaussian jumps of the medium's equilibrium ``xi`` [rad] (configurational
        rearrangements), >= 0; "maxwell" only.
    jump_time : float
        Mean time between jumps [s], > 0; ``inf``: no jumps.
    jump_attempt : float
        Attempt time [s] of the jumps, >= 0: a jump can happen only at the end of an attempt
        (one shaking cycle in the extreme-event model), with probability
        ``jump_attempt / jump_time`` per attempt; 0 draws them as a Poisson process in
        continuous time.

    Notes
    -----
    :meth:`in_shaken_medium` builds one whose medium is an extreme-event model's material
    shaken at ``(a_s, f_s)``: ``tau = jump_time = tau_x(a_s, f_s)``, ``jump = theta_f``.
    """

    inertia: float
    stiffness: float
    damping: float = 0.0
    medium_stiffness: float = 0.0
    medium_tau: float = math.inf
    medium: Medium = "maxwell"
    medium_viscosity: float = 0.0
    jump: float = 0.0
    jump_time: float = math.inf
    jump_attempt: float = 0.0

    def __post_init__(self) -> None:
        check_scalar("inertia", self.inertia, positive=True)
        check_scalar("stiffness", self.stiffness, positive=True)
        _check_nonneg("damping", self.damping)
        _check_nonneg("medium_stiffness", self.medium_stiffness)
        tau = as_float_array("medium_tau", self.medium_tau, allow_inf=True)
        if tau.ndim != 0 or not tau > 0:
            raise ValueError(f"medium_tau must be a scalar > 0 (inf: elastic), got "
                             f"{self.medium_tau!r}")
        check_choice("medium", self.medium, MEDIA)
        _check_nonneg("medium_viscosity", self.medium_viscosity)
        _check_nonneg("jump", self.jump)
        jt = as_float_array("jump_time", self.jump_time, allow_inf=True)
        if jt.ndim != 0 or not jt > 0:
            raise ValueError(f"jump_time must be a scalar > 0 (inf: no jumps), got "
                             f"{self.jump_time!r}")
        _check_nonneg("jump_attempt", self.jump_attempt)
        if self.medium == "viscous" and self.jumps_on:
            raise ValueError("jumps need a Maxwell medium (a viscous medium has no equilibrium "
                             "to move); set medium='maxwell' or jump=0")
        if self.jumps_on and self.medium_stiffness == 0:
            raise ValueError("jumps of the medium's equilibrium need medium_stiffness > 0")

    # ---------------------------------------------------------------------------------------
    @classmethod
    def in_shaken_medium(cls, model: ExtremeEventModel, a_s: float, f_s: float, *, inertia: float,
                         stiffness: float, medium_stiffness: float, damping: float = 0.0,
                         jump: float | None = None, jumps: bool = True,
                         method: str = "exact") -> TorsionOscillator:
        """The oscillator in an extreme-event model's material shaken at (a_s, f_s).

        ``medium_tau = jump_time = model.tau(a_s, f_s, method)`` (inf when elastic), jumps of
        rms ``jump`` (default ``model.theta_f``) attempted once per ``model.tau0(f_s)``.

        Parameters
        ----------
        model : granex.model.ExtremeEventModel
        a_s : float
            Shaking amplitude [m], >= 0.
        f_s : float
            Shaking frequency [Hz], > 0.
        inertia, stiffness, medium_stiffness, damping : float
            As in the class.
        jump : float, optional
            Rms jump of the medium's equilibrium [rad].
        jumps : bool
            False: the same medium without configurational jumps (susceptibility only).
        method : str
            Passed to ``model.log_tau``.
        """
        if not all(hasattr(model, a) for a in ("log_tau", "tau0", "theta_f")):
            raise ValueError(f"model must be a granex.model.ExtremeEventModel, got {model!r}")
        a_s = check_scalar("a_s", a_s, minimum=0.0)
        f_s = check_scalar("f_s", f_s, positive=True)
        log_tau = float(model.log_tau(a_s, f_s, method=method))
        tau = math.inf if log_tau > 700.0 else math.exp(log_tau)
        j = float(model.theta_f) if jump is None else _check_nonneg("jump", jump)
        return cls(inertia=inertia, stiffness=stiffness, damping=damping,
                   medium_stiffness=medium_stiffness, medium_tau=tau,
                   jump=j if jumps else 0.0, jump_time=tau,
                   jump_attempt=float(model.tau0(f_s)))

    def replace(self, **changes: Any) -> TorsionOscillator:
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    # ---------------------------------------------------------------------------------------
    @property
    def delta(self) -> float:
        """``Delta = k_g / K`` (Maxwell medium; 0 for a viscous one)."""
        return self.medium_stiffness / self.stiffness if self.medium == "maxwell" else 0.0

    @property
    def jumps_on(self) -> bool:
        """Whether the medium's equilibrium jumps (jump > 0 and a finite jump time)."""
        return self.jump > 0 and math.isfinite(self.jump_time)

    @property
    def natural_frequency(self) -> float:
        """``sqrt(K / I) / (2 pi)`` [Hz]: the resonance with a fluid (relaxed) medium."""
        return math.sqrt(self.stiffness / self.inertia) / (2.0 * math.pi)

    @property
    def glassy_frequency(self) -> float:
        """``sqrt((K + k_g) / I) / (2 pi)`` [Hz]: the resonance with a frozen Maxwell medium."""
        k = self.stiffness + (self.medium_stiffness if self.medium == "maxwell" else 0.0)
        return math.sqrt(k / self.inertia) / (2.0 * math.pi)

    @property
    def jump_temperature(self) -> float:
        """``T_J = k_g tau J^2 / (2 t_J)`` [J]: the temperature the jumps act like (0: none).

        Exact for the dashpot's shot noise when the jumps are a Poisson process; for jumps
        at attempts of probability p it holds up to ``O(p)``.
        """
        if not self.jumps_on:
            return 0.0
        if math.isinf(self.medium_tau):
            return math.inf
        return self.medium_stiffness * self.medium_tau * self.jump**2 / (2.0 * self.jump_time)

    def inverse_susceptibility(self, f: ArrayLike) -> NDArray[np.complex128] | complex:
        """``chi^-1(omega)`` [N m/rad] at frequencies ``f`` [Hz] (>= 0), shape of ``f``."""
        fa = as_float_array("f", f)
        if (fa < 0).any():
            raise ValueError(f"f must be >= 0 Hz, got {fa[fa < 0].ravel()[:3].tolist()!r}")
        w = 2.0 * np.pi * fa
        inv = self.stiffness - self.inertia * w * w + 1j * w * self.damping
        if self.medium == "viscous":
            inv = inv + 1j * w * self.medium_viscosity
        elif self.medium_stiffness > 0:
            if math.isinf(self.medium_tau):
                inv = inv + self.medium_stiffness
            else:
                iwt = 1j * w * self.medium_tau
                inv = inv + self.medium_stiffness * iwt / (1.0 + iwt)
        if np.ndim(f) == 0:
            return complex(np.asarray(inv).reshape(()))
        return inv

    def susceptibility(self, f: ArrayLike) -> NDArray[np.complex128] | complex:
        """``chi(omega) = theta / M`` [rad/(N m)] at frequencies ``f`` [Hz], shape of ``f``.

        ``Im chi <= 0`` (convention ``e^{i omega t}``: theta lags the torque).
        """
        inv = self.inverse_susceptibility(f)
        return 1.0 / inv

    def loss_factor(self, f: ArrayLike) -> NDArray[np.float64] | float:
        """``tan(phi) = Im chi^-1 / Re chi^-1`` at ``f`` [Hz], shape of ``f``.

        At ``f = 0`` it is 0; it changes sign through infinity at the resonance.
        """
        inv = np.asarray(self.inverse_susceptibility(f))
        with np.errstate(divide="ignore", invalid="ignore"):
            out = inv.imag / inv.real
        return scalar_or_array(out, f)

    def thermal_psd(self, f: ArrayLike, temperature: float) -> NDArray[np.float64] | float:
        """FDT one-sided PSD ``4 T |Im chi| / omega`` [rad^2/Hz] at ``f > 0`` [Hz].

        ``temperature`` is ``k_B T`` [J], >= 0.
        """
        T = check_scalar("temperature", temperature, minimum=0.0)
        fa = as_float_array("f", f)
        if (fa <= 0).any():
            raise ValueError("f must be > 0 Hz for a PSD")
        chi = np.asarray(self.susceptibility(fa))
        out = 4.0 * T * np.abs(chi.imag) / (2.0 * np.pi * fa)
        return scalar_or_array(out, f)

    def noise_temperature(self, f: ArrayLike, temperature: float = 0.0
                          ) -> NDArray[np.float64] | float:
        """The effective temperature [J] an FDT analysis of a :meth:`simulate` record finds.

        The intrinsic damping's torque is at the bath ``T``, the dashpot's at ``T + T_J``
        (:attr:`jump_temperature`), so ``T_eff(f) = T + T_J w(f)`` with
        ``w = Im Z_medium / Im chi^-1`` the medium's share of the loss.
        """
        T = check_scalar("temperature", temperature, minimum=0.0)
        fa = as_float_array("f", f)
        inv = np.asarray(self.inverse_susceptibility(fa))
        w = 2.0 * np.pi * fa
        medium_loss = inv.imag - w * self.damping
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.where(inv.imag > 0, medium_loss / inv.imag, 0.0)
        out = T + self.jump_temperature * share
        return scalar_or_array(out, f)

    def loss_peak(self) -> LossPeak:
        """The loss peak of the Maxwell medium, with the ``(1 + Delta)^(-1/2)`` correction.

        The exact maximum of tan(phi) is searched below the glassy resonance (bounded
        scalar maximisation in ``ln f`` around the Zener estimate).

        Raises
        ------
        ValueError
            For a viscous medium, ``k_g = 0`` or ``tau = inf`` (no loss peak), or when the
            peak is not below the resonance (``f_p`` would be within a factor 2 of it).
        """
        if self.medium != "maxwell":
            raise ValueError("a viscous (fluid-like) medium has no loss peak below the resonance")
        if self.medium_stiffness == 0 or math.isinf(self.medium_tau):
            raise ValueError("no loss peak: the medium needs medium_stiffness > 0 and a finite "
                             "medium_tau")
        d = self.delta
        tau = self.medium_tau
        corr = 1.0 / math.sqrt(1.0 + d)
        f_z = corr / (2.0 * math.pi * tau)
        f_res = self.natural_frequency
        if f_z > 0.5 * f_res:
            raise ValueError(
                f"the loss peak (~{f_z:.3g} Hz) is not below the resonance ({f_res:.3g} Hz): "
                "the loss factor is dominated by the inertia there; no peak to report")

        def neg(lf: float) -> float:
            return -float(self.loss_factor(math.exp(lf)))

        lo, hi = math.log(f_z) - 2.5, min(math.log(f_z) + 2.5, math.log(0.7 * f_res))
        res = scipy.optimize.minimize_scalar(neg, bounds=(lo, hi), method="bounded",
                                             options={"xatol": 1e-10})
        f_peak = math.exp(res.x)
        return LossPeak(
            frequency=f_peak,
            height=-float(res.fun),
            zener_frequency=f_z,
            zener_height=d / (2.0 * math.sqrt(1.0 + d)),
            naive_frequency=1.0 / (2.0 * math.pi * tau),
            delta=d,
            tau=tau,
            correction=corr,
            naive_error=1.0 / (2.0 * math.pi * f_peak * tau) - 1.0,
            inertia_shift=f_peak / f_z - 1.0,
        )

    def step_response(self, t: ArrayLike) -> NDArray[np.float64] | float:
        """theta(t) [rad/(N m)] after a unit torque switched on at t = 0 from rest.

        ``R(t) = e_theta^T A^-1 (e^{At} - 1) b`` for the linear system of
        :func:`granex.instrument.statespace.state_space`; ``R(inf) = chi(0)``. The
        time-domain FDT reads ``R(t) = [C(0) - C(t)] / T`` with C the autocovariance of theta
        in equilibrium at T.
        """
        ta = as_float_array("t", t)
        if (ta < 0).any():
            raise ValueError("t must be >= 0 s")
        ss = statespace.state_space(self, thermal=True)
        lam, V, Vi = statespace.modes(ss)
        # A^-1 (e^{At} - 1) b in the eigenbasis: (e^{lam t} - 1) / lam per mode
        coef = V[0, :] * (Vi @ ss.b) / lam
        out = np.real(np.expm1(np.multiply.outer(ta, lam)) @ coef)
        return scalar_or_array(out, t)

    def stationary_variance(self, temperature: float) -> float:
        """Equipartition: ``<theta^2> = T / K`` [rad^2] for a medium that relaxes (finite tau),
        ``T / (K + k_g)`` for a frozen one (``tau = inf``); ``temperature`` is ``k_B T`` [J]."""
        T = check_scalar("temperature", temperature, minimum=0.0)
        k = self.stiffness
        if self.medium == "maxwell" and math.isinf(self.medium_tau):
            k += self.medium_stiffness
        return T / k

    def simulate(self, duration: float, sample_rate: float, *, temperature: float = 0.0,
                 drive: Any = None, seed: Any = None, **options: Any):
        """A Langevin record theta(t); see :func:`granex.instrument.langevin.simulate`.

        Returns
        -------
        xarray.DataArray
            ``theta`` [rad] on dimension ``time``, attrs carrying every input and the truth.
        """
        return langevin.simulate(self, duration, sample_rate, temperature=temperature, drive=drive,
                        seed=seed, **options)
