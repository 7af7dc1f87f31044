"""The extreme-event model: :class:`ExtremeEventModel` (see :mod:`granex.model`).

The class is whole: its private methods are called only inside it. Plain functions of plain
arguments do the rest: the parameter checks (:mod:`granex.model._parameters`), ``S_n`` by method
(:mod:`granex.model.fracture`) and the material behind a closed form (:mod:`granex.model.vft`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, fields
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import optimize

from granex import evt
from granex._validation import (
    check_choice,
    check_positive,
    check_scalar,
    scalar_or_array,
)
from granex.errors import FluidRegimeWarning
from granex.model._parameters import COUPLINGS, Coupling, checked_parameters
from granex.model.fracture import (
    ASYMPTOTIC_MAX_DECADES,
    ASYMPTOTIC_Z_MIN,
    METHODS,
    Method,
    log_fracture,
)
from granex.model.results import Crossover, VFTParameters
from granex.model.vft import norming_kind_of, vft_material
from granex.units import G

__all__ = ["ExtremeEventModel", "METHODS", "COUPLINGS", "ASYMPTOTIC_Z_MIN",
           "ASYMPTOTIC_MAX_DECADES", "fluid_regime_message"]

Regime = Literal["elastic", "extreme", "fluid"]


def fluid_regime_message(n_fluid: int, gamma_max: float, gamma_f: float) -> str:
    """The text of the :class:`~granex.errors.FluidRegimeWarning` of ``n_fluid`` points with
    Gamma up to ``gamma_max`` (also what a sweep stores for each such point)."""
    return (f"{n_fluid} point(s) lie in the fluid regime, Gamma > gamma_f = {gamma_f:g} "
            f"(max Gamma {gamma_max:.3g}): the extreme-event model does not hold there (for "
            "that side: the compaction laws of granex.fit.fit_compaction and the parking-lot "
            "model of granex.simulate.parking_lot)")


@dataclass(frozen=True)
class ExtremeEventModel:
    """Material parameters of the extreme-event model and everything computed from them.

    Parameters
    ----------
    a0 : float
        Elastic threshold amplitude [m] (about 1e-8 m), > 0.
    theta_el : float
        Elementary rotation of one plastic step [rad], > 0.
    theta_f : float
        Fracture threshold of the angular fluctuations [rad], > 0.
    n : float or None
        Fluctuations per cycle, >= 1 (real values are the continuous extension of
        ``1 - F^n``). Required for coupling ``"fixed"``; must be None otherwise.
    parent : granex.evt.Parent
        Law of the standardised fluctuations (default Gaussian).
    coupling : {"fixed", "walk", "rate"}
        ``"fixed"``: ``n`` is a material constant (the paper's final formula). ``"walk"``: the
        number of fluctuations is the number of walk steps ``N = (a_s - a0)/a0``; just above
        ``a0``, where ``N < 1``, at least one fluctuation is drawn, ``n = max(N, 1)``, so ``S``
        stays finite, continuous and increasing in ``a_s``. ``"rate"``: fluctuations happen at
        a fixed rate in time, ``rate`` per second, so a cycle holds ``n = max(rate/f_s, 1)``.
    attempt : "cycle" or float
        Attempt time ``tau_0``: one cycle, ``1/f_s`` (default), or a fixed number of seconds > 0.
    rate : float or None
        Fluctuations per second [1/s], > 0; required for coupling ``"rate"`` (which needs
        attempt ``"cycle"``), None otherwise.
    gamma_f : float
        Fluidisation limit of ``Gamma`` (default 1), > 0.
    g : float
        Gravitational acceleration [m/s^2].

    Notes
    -----
    What each mechanism predicts for ``tau_x`` at a fixed ``Upsilon`` and different ``f_s``
    (the paper's fact (1) is that tau depends on Upsilon alone):

    - attempt ``"cycle"`` with a fixed ``n``: ``tau = (1/f_s)/S_n(x_f)`` with ``x_f`` set by
      ``a_s`` alone, so ``tau f_s`` collapses, not tau (``tau ~ f_s^-1``, kappa = 1 in
      :func:`granex.fit.collapse`);
    - a fixed attempt time ``tau_0`` [s]: ``tau = tau_0/S_n(x_f)`` does not depend on ``f_s``
      at all (kappa = 0, exactly);
    - coupling ``"rate"``: ``tau = (1/f_s)/[1 - F(x_f)^(rate/f_s)]``; in the far tail
      ``S ~ (rate/f_s) sf(x_f)``, so ``tau ~ 1/(rate sf(x_f))`` does not depend on ``f_s``
      (kappa -> 0 for rare events), while near saturation (``S -> 1``) ``tau -> 1/f_s``
      (kappa -> 1): the frequency dependence grows as tau approaches one cycle.

    All methods are vectorised over ``a_s`` [m] and ``f_s`` [Hz], which broadcast together; a
    Python float (a ``str`` for :meth:`regime`) comes back when every input was a scalar.
    Amplitudes must be finite and >= 0, frequencies finite and > 0.

    Examples
    --------
    >>> from granex import evt
    >>> m = ExtremeEventModel(a0=1.88e-8, theta_el=5e-5, theta_f=7.6e-4, n=3)
    >>> m.regime([1e-8, 1e-6, 1e-4], 113.0).tolist()
    ['elastic', 'extreme', 'fluid']
    """

    a0: float
    theta_el: float
    theta_f: float
    n: float | None = None
    parent: evt.Parent = field(default_factory=evt.Gaussian)
    coupling: Coupling = "fixed"
    attempt: Literal["cycle"] | float = "cycle"
    gamma_f: float = 1.0
    g: float = G
    rate: float | None = None

    def __post_init__(self) -> None:
        given = {f.name: getattr(self, f.name) for f in fields(self)}
        for name, value in checked_parameters(**given).items():
            object.__setattr__(self, name, value)

    # ------------------------------------------------------------------ inputs

    @staticmethod
    def _amplitude(a_s: ArrayLike) -> NDArray[np.float64]:
        return check_positive("a_s", a_s, strict=False)

    @staticmethod
    def _frequency(f_s: ArrayLike) -> NDArray[np.float64]:
        return check_positive("f_s", f_s)

    @staticmethod
    def _broadcast(a: NDArray, f: NDArray) -> tuple[NDArray, NDArray]:
        try:
            return np.broadcast_arrays(a, f)
        except ValueError as exc:
            raise ValueError(
                f"a_s of shape {a.shape} and f_s of shape {f.shape} do not broadcast together"
            ) from exc

    @staticmethod
    def _method(method: str) -> str:
        return check_choice("method", method, METHODS)

    # ------------------------------------------------------------------ regimes

    @property
    def norming_kind(self) -> Literal["galambos", "quantile"]:
        """Norming constants of the asymptotic methods: Galambos' (the paper's) for the
        Gaussian parent, the quantile constants ``c_n = F^-1(1 - 1/n)``, ``d_n = 1/(n f(c_n))``
        for every other parent (Galambos' closed forms are Gaussian only)."""
        return norming_kind_of(self.parent)

    @property
    def upsilon0(self) -> float:
        """``sqrt(a0)`` [m^1/2], the paper's Upsilon0."""
        return math.sqrt(self.a0)

    def gamma(self, a_s: ArrayLike, f_s: ArrayLike) -> NDArray[np.float64] | float:
        """Reduced peak acceleration ``a_s (2 pi f_s)^2 / g`` (broadcast shape)."""
        a, f = self._broadcast(self._amplitude(a_s), self._frequency(f_s))
        return scalar_or_array(self._gamma(a, f), a_s, f_s)

    def _gamma(self, a: NDArray, f: NDArray) -> NDArray[np.float64]:
        return a * (2.0 * np.pi * f) ** 2 / self.g

    def _regime_codes(self, a: NDArray, f: NDArray) -> NDArray[np.int8]:
        gam = self._gamma(a, f)
        code = np.where(a <= self.a0, 0, 1).astype(np.int8)
        return np.where(gam > self.gamma_f, np.int8(2), code)

    def regime(self, a_s: ArrayLike, f_s: ArrayLike) -> NDArray[np.str_] | Regime:
        """Regime of each point: ``"elastic"``, ``"extreme"`` or ``"fluid"``.

        ``"fluid"`` where ``Gamma > gamma_f`` (it takes precedence: the model's assumptions fail
        there whatever ``a_s``), else ``"elastic"`` where ``a_s <= a0`` (``a_s == a0`` is
        elastic), else ``"extreme"`` (the model's domain).

        Parameters
        ----------
        a_s : array_like
            Amplitude [m].
        f_s : array_like
            Frequency [Hz], broadcast against ``a_s``.

        Returns
        -------
        str or ndarray of str
            Broadcast shape of ``a_s`` and ``f_s``; a ``str`` when both are scalars.
        """
        a, f = self._broadcast(self._amplitude(a_s), self._frequency(f_s))
        names = np.array(["elastic", "extreme", "fluid"])
        out = names[self._regime_codes(a, f)]
        if np.ndim(a_s) == 0 and np.ndim(f_s) == 0:
            return str(out.reshape(()))
        return out

    # ------------------------------------------------------------------ fluctuations

    def walk_steps(self, a_s: ArrayLike) -> NDArray[np.float64] | float:
        """Number of plastic walk steps per cycle ``N = max(a_s - a0, 0)/a0`` (same shape)."""
        a = self._amplitude(a_s)
        return scalar_or_array(self._walk_steps(a), a_s)

    def _walk_steps(self, a: NDArray) -> NDArray[np.float64]:
        return np.maximum(a - self.a0, 0.0) / self.a0

    def _n(self, a: NDArray, f: NDArray | None = None) -> NDArray[np.float64]:
        if self.coupling == "fixed":
            return np.full(a.shape, float(self.n))
        if self.coupling == "rate":
            if f is None:
                raise ValueError("f_s is required for coupling 'rate' (n = rate/f_s per cycle)")
            a, f = self._broadcast(a, f)
            return np.maximum(self.rate / f, 1.0)
        return np.where(a > self.a0, np.maximum(self._walk_steps(a), 1.0), 0.0)

    def n_fluctuations(self, a_s: ArrayLike, f_s: ArrayLike | None = None
                       ) -> NDArray[np.float64] | float:
        """Fluctuations per cycle entering ``S_n``.

        ``n`` for coupling ``"fixed"``; for ``"walk"`` ``max(N, 1)`` with ``N = (a_s - a0)/a0``
        above ``a0`` and 0 in the elastic regime (no walk); for ``"rate"``
        ``max(rate/f_s, 1)``.

        Parameters
        ----------
        a_s : array_like
            Amplitude [m], any shape.
        f_s : array_like, optional
            Frequency [Hz], broadcast against ``a_s``; required for coupling ``"rate"``.

        Returns
        -------
        float or ndarray
            The broadcast shape of ``a_s`` and ``f_s``.
        """
        a = self._amplitude(a_s)
        f = None if f_s is None else self._frequency(f_s)
        return scalar_or_array(self._n(a, f), a_s, *(() if f_s is None else (f_s,)))

    def _sigma(self, a: NDArray) -> NDArray[np.float64]:
        return self.theta_el * np.sqrt(self._walk_steps(a))

    def sigma(self, a_s: ArrayLike) -> NDArray[np.float64] | float:
        """Standard deviation of the angular fluctuations ``theta_el sqrt((a_s - a0)/a0)`` [rad].

        0 in the elastic regime. Same shape as ``a_s`` [m].
        """
        a = self._amplitude(a_s)
        return scalar_or_array(self._sigma(a), a_s)

    def _threshold(self, a: NDArray) -> NDArray[np.float64]:
        with np.errstate(divide="ignore"):
            # sigma = 0 exactly in the elastic regime, where x_f = +inf is the honest value
            return self.theta_f / self._sigma(a)

    def threshold(self, a_s: ArrayLike) -> NDArray[np.float64] | float:
        """Reduced fracture threshold ``x_f = theta_f / sigma`` (``+inf`` when elastic).

        Same shape as ``a_s`` [m]; dimensionless.
        """
        a = self._amplitude(a_s)
        return scalar_or_array(self._threshold(a), a_s)

    # ------------------------------------------------------------------ fracture probability

    def _log_fracture(self, a: NDArray, method: str, stacklevel: int,
                      f: NDArray | None = None) -> NDArray[np.float64]:
        # Elastic points have x_f = +inf, for which every method gives ln S = -inf; n is
        # clipped to 1 there for coupling "walk" (N = 0), which does not change that -inf.
        if self.coupling == "rate" and f is not None:
            a = self._broadcast(a, f)[0]
        n = self.n if self.coupling == "fixed" else np.maximum(self._n(a, f), 1.0)
        return log_fracture(self._threshold(a), n, a > self.a0, method, self.parent,
                            self.norming_kind, stacklevel + 1)

    def log_fracture_probability(self, a_s: ArrayLike, method: Method = "exact",
                                 f_s: ArrayLike | None = None) -> NDArray[np.float64] | float:
        """``ln S_n(x_f)``, the log of the fracture probability per cycle.

        Parameters
        ----------
        a_s : array_like
            Amplitude [m], any shape.
        method : {"exact", "gumbel", "paper"}
            See the module docstring. ``"paper"`` may exceed 0 (S > 1) where it is invalid.
        f_s : array_like, optional
            Frequency [Hz], broadcast against ``a_s``; required for coupling ``"rate"``
            (ignored otherwise: S per cycle depends on the amplitude alone).

        Returns
        -------
        float or ndarray
            Same shape as ``a_s``; ``-inf`` in the elastic regime, finite elsewhere.

        Warns
        -----
        AsymptoticValidityWarning
            For ``"gumbel"``/``"paper"`` at points where ``(x_f - c_n)/d_n <=``
            :data:`ASYMPTOTIC_Z_MIN` or where they differ from the exact value by more than
            :data:`ASYMPTOTIC_MAX_DECADES` decades.
        """
        method = self._method(method)
        a = self._amplitude(a_s)
        f = self._rate_frequency(f_s)
        return scalar_or_array(self._log_fracture(a, method, stacklevel=3, f=f), a_s,
                               *self._rate_inputs(f_s))

    def _rate_frequency(self, f_s: ArrayLike | None) -> NDArray[np.float64] | None:
        """The frequency array where S depends on it (coupling "rate"), else None."""
        if self.coupling != "rate":
            return None
        if f_s is None:
            raise ValueError("f_s is required for coupling 'rate' (n = rate/f_s per cycle)")
        return self._frequency(f_s)

    def _rate_inputs(self, f_s: ArrayLike | None) -> tuple:
        return (f_s,) if self.coupling == "rate" else ()

    def fracture_probability(self, a_s: ArrayLike, method: Method = "exact",
                             f_s: ArrayLike | None = None) -> NDArray[np.float64] | float:
        """``S_n(x_f)`` per cycle (0 when elastic; may underflow to 0 in the far tail; above 1
        for method ``"paper"`` where ``x_f < c_n``, outside its validity).

        Same arguments as :meth:`log_fracture_probability`, which to prefer below ~1e-300.
        """
        method = self._method(method)
        a = self._amplitude(a_s)
        f = self._rate_frequency(f_s)
        with np.errstate(over="ignore"):
            out = np.exp(self._log_fracture(a, method, stacklevel=3, f=f))
        return scalar_or_array(out, a_s, *self._rate_inputs(f_s))

    # ------------------------------------------------------------------ relaxation time

    def _log_tau0(self, f: NDArray | None) -> NDArray[np.float64] | float:
        if self.attempt == "cycle":
            if f is None:
                raise ValueError("f_s is required for attempt 'cycle' (tau_0 = 1/f_s)")
            return -np.log(f)
        if f is None:
            return math.log(self.attempt)
        return np.full(f.shape, math.log(self.attempt))

    def tau0(self, f_s: ArrayLike | None = None) -> NDArray[np.float64] | float:
        """Attempt time ``tau_0`` [s]: ``1/f_s`` for attempt ``"cycle"``, else the fixed seconds.

        Parameters
        ----------
        f_s : array_like, optional
            Frequency [Hz]; required for attempt ``"cycle"``.

        Returns
        -------
        float or ndarray
            Shape of ``f_s`` (a float when it is a scalar or omitted).
        """
        if f_s is None:
            return float(np.exp(self._log_tau0(None)))
        f = self._frequency(f_s)
        return scalar_or_array(np.exp(self._log_tau0(f)), f_s)

    def _log_tau(self, a_s: ArrayLike, f_s: ArrayLike, method: str, stacklevel: int
                 ) -> NDArray[np.float64]:
        method = self._method(method)
        a = self._amplitude(a_s)
        f = self._frequency(f_s)
        shape = self._broadcast(a, f)[0].shape
        gam = self._gamma(a, f)
        fluid = gam > self.gamma_f
        if fluid.any():
            n_fluid = int(np.count_nonzero(np.broadcast_to(fluid, shape)))
            warnings.warn(fluid_regime_message(n_fluid, float(gam.max()), self.gamma_f),
                          FluidRegimeWarning, stacklevel=stacklevel)
        log_s = self._log_fracture(a, method, stacklevel + 1,
                                   f=f if self.coupling == "rate" else None)
        # ln S = -inf exactly where elastic: finite - (-inf) = +inf, never NaN
        return np.asarray(self._log_tau0(f) - log_s, dtype=np.float64)

    def log_tau(self, a_s: ArrayLike, f_s: ArrayLike, method: Method = "exact"
                ) -> NDArray[np.float64] | float:
        """``ln tau_x = ln tau_0 - ln S_n(x_f)`` [ln s].

        Parameters
        ----------
        a_s : array_like
            Amplitude [m].
        f_s : array_like
            Frequency [Hz], broadcast against ``a_s``.
        method : {"exact", "gumbel", "paper"}
            How ``S_n`` is computed (module docstring).

        Returns
        -------
        float or ndarray
            Broadcast shape; ``+inf`` in the elastic regime (``a_s <= a0``), never NaN.

        Warns
        -----
        FluidRegimeWarning
            When any point has ``Gamma > gamma_f`` (the value is still computed).
        AsymptoticValidityWarning
            See :meth:`log_fracture_probability`.
        """
        return scalar_or_array(self._log_tau(a_s, f_s, method, stacklevel=3), a_s, f_s)

    def tau(self, a_s: ArrayLike, f_s: ArrayLike, method: Method = "exact"
            ) -> NDArray[np.float64] | float:
        """Relaxation time ``tau_x`` [s]; ``+inf`` when elastic or beyond 1.8e308 s.

        Same arguments as :meth:`log_tau`, which to prefer for long times.
        """
        lt = self._log_tau(a_s, f_s, method, stacklevel=3)
        with np.errstate(over="ignore"):
            return scalar_or_array(np.exp(lt), a_s, f_s)

    # ------------------------------------------------------------------ crossover

    def crossover(self, f_s: float, s_c: float = 0.5) -> Crossover:
        """The end of the rare-event regime at frequency ``f_s``: see :class:`Crossover`.

        ``a_rare`` solves ``S_n(a_s) = s_c`` (exact ``S_n``; Brent's method in ``ln a_s``,
        relative tolerance 1e-12). For coupling "fixed" it is also
        ``a0 [1 + (theta_f / (theta_el x_c))^2]`` with ``x_c = F^-1((1 - s_c)^(1/n))``.

        Parameters
        ----------
        f_s : float
            Frequency [Hz], > 0.
        s_c : float
            Fracture probability per cycle beyond which fractures are not rare, in (0, 1)
            (default 1/2).

        Returns
        -------
        Crossover
        """
        fs = check_scalar("f_s", f_s, positive=True)
        sc = check_scalar("s_c", s_c)
        if not 0.0 < sc < 1.0:
            raise ValueError(f"s_c must be in (0, 1), got {sc!r}")
        if self.coupling == "fixed":
            s_max = -math.expm1(self.n * float(self.parent.logcdf(0.0)))
        else:
            s_max = 1.0
        ln_sc = math.log(sc)
        # S per cycle depends on f_s only through the rate coupling (n = rate/f_s)
        f = np.array([fs]) if self.coupling == "rate" else None

        def excess(ln_a: float) -> float:
            return float(self._log_fracture(np.array([math.exp(ln_a)]), "exact", 3, f=f)[0]
                         ) - ln_sc

        a_rare = math.inf
        if sc < s_max:
            lo = math.log(self.a0) + 1e-9
            hi = math.log(self.a0) + 1.0
            while excess(hi) < 0.0 and hi < math.log(self.a0) + 200.0:
                lo, hi = hi, hi + 2.0
            if excess(hi) >= 0.0:
                a_rare = math.exp(optimize.brentq(excess, lo, hi, xtol=1e-14, rtol=1e-12))
        omega2 = (2.0 * math.pi * fs) ** 2
        gamma_rare = a_rare * omega2 / self.g
        a_f = self.gamma_f * self.g / omega2
        log_s_f = float(self._log_fracture(np.array([a_f]), "exact", 3, f=f)[0])
        return Crossover(
            f_s=fs, s_c=sc, a_rare=a_rare, upsilon_rare=math.sqrt(a_rare),
            gamma_rare=gamma_rare, a_f=a_f, upsilon_f=math.sqrt(a_f), gamma_f=self.gamma_f,
            log_s_at_gamma_f=log_s_f,
            tau_ratio_at_gamma_f=math.exp(-log_s_f) if -log_s_f < 709.0 else math.inf,
            s_max=s_max, gamma_boundary=min(gamma_rare, self.gamma_f),
            limit="rare_events" if gamma_rare < self.gamma_f else "gamma_f",
        )

    # ------------------------------------------------------------------ closed form

    def vft_parameters(self, f_s: ArrayLike | None = None) -> VFTParameters:
        """``(A, B, Upsilon0)`` of the closed form ``tau = A exp[B/sqrt(Upsilon^2 - Upsilon0^2)]``.

        This is exactly method ``"paper"``: with ``Upsilon = sqrt(a_s)``,
        ``x_f = (theta_f/theta_el) Upsilon0 / sqrt(Upsilon^2 - Upsilon0^2)`` and
        ``S_n = exp[-(x_f - c_n)/d_n]``, so

        - ``Upsilon0 = sqrt(a0)``,
        - ``B = (theta_f/theta_el) Upsilon0 / d_n``,
        - ``A = tau_0 exp(-c_n/d_n)``.

        For the Gaussian parent with Galambos' constants (``d_n = 1/sqrt(2 ln n)``) these are
        the paper's ``B = (theta_f/theta_el) Upsilon0 sqrt(2 ln n)`` and
        ``A = tau_0 sqrt(4 pi ln n)/n^2``.

        Parameters
        ----------
        f_s : array_like, optional
            Frequency [Hz], for attempt ``"cycle"`` (``tau_0 = 1/f_s``). Without it, ``A`` is
            given in shaking periods (``tau_0 = 1``, ``time_unit == "cycle"``).

        Returns
        -------
        VFTParameters
            ``A`` [s] (shape of ``f_s``; in periods without ``f_s`` for attempt ``"cycle"``),
            ``B`` [m^1/2], ``upsilon0`` [m^1/2]; unpacks as ``(A, B, upsilon0)``.

        Raises
        ------
        ValueError
            For coupling ``"walk"`` (``n`` depends on ``a_s``: no closed form) or ``n <= 1``.
        """
        if self.coupling != "fixed":
            raise ValueError(
                f"vft_parameters needs coupling 'fixed': with {self.coupling!r} n varies with "
                "the shaking and tau has no closed form"
            )
        if self.n <= 1.0:
            raise ValueError(f"vft_parameters needs n > 1 (the norming constants diverge at "
                             f"n = 1), got n={self.n}")
        f = None if f_s is None else self._frequency(f_s)
        per_cycle = f is None and self.attempt == "cycle"
        log_tau0 = 0.0 if per_cycle else self._log_tau0(f)
        c_n, d_n = evt.norming_constants(self.n, self.parent, kind=self.norming_kind)
        c_n, d_n = float(c_n), float(d_n)
        A = np.exp(log_tau0 - c_n / d_n)
        B = (self.theta_f / self.theta_el) * self.upsilon0 / d_n
        A_out = float(A) if f_s is None else scalar_or_array(A, f_s)
        return VFTParameters(A=A_out, B=float(B), upsilon0=self.upsilon0,
                             time_unit="cycle" if per_cycle else "s")

    @classmethod
    def from_vft_parameters(
        cls,
        A: float,
        B: float,
        upsilon0: float,
        n: float | None = None,
        *,
        f_s: float | None = None,
        theta_el: float = 5.0e-5,
        parent: evt.Parent | None = None,
        gamma_f: float = 1.0,
        g: float = G,
    ) -> ExtremeEventModel:
        """The material whose closed form (:meth:`vft_parameters`) is ``(A, B, upsilon0)``.

        What ``tau(Upsilon)`` identifies: ``Upsilon0`` (hence ``a0 = Upsilon0^2``), ``B`` and
        ``A``. The material has more parameters than that. ``theta_f`` and ``theta_el`` enter
        only through their ratio (``x_f`` is scale-free), so ``theta_el`` alone is not
        identifiable from ``tau`` and is an input here. The ratio and ``n`` trade off: only
        ``(theta_f/theta_el)/d_n`` (``(theta_f/theta_el) sqrt(2 ln n)`` for the Gaussian) enters
        ``B``, and only ``tau_0 exp(-c_n/d_n)`` (``tau_0 sqrt(4 pi ln n)/n^2``) enters ``A``. So:

        - with ``f_s`` (attempt ``"cycle"``, ``tau_0 = 1/f_s``), ``A`` fixes ``n`` (solved on the
          branch where ``c_n/d_n`` increases with ``n``), and ``B`` then fixes the ratio;
          passing ``n`` as well is allowed only when it is consistent with ``A``;
        - without ``f_s``, ``n`` must be chosen; ``A`` then fixes a constant attempt time
          ``tau_0 = A exp(c_n/d_n)`` [s] (attempt = that number) and ``B`` the ratio.

        Parameters
        ----------
        A : float
            [s], > 0.
        B : float
            [m^1/2], > 0.
        upsilon0 : float
            [m^1/2], > 0.
        n : float, optional
            Fluctuations per cycle, > 1 (required without ``f_s``).
        f_s : float, optional
            Frequency [Hz] for attempt ``"cycle"``.
        theta_el : float
            Elementary rotation [rad] (not identifiable from tau).
        parent : granex.evt.Parent, optional
            Default Gaussian.
        gamma_f, g : float
            As in :class:`ExtremeEventModel`.

        Returns
        -------
        ExtremeEventModel
            Coupling ``"fixed"``; ``vft_parameters(f_s)`` gives back ``(A, B, upsilon0)``.
        """
        return cls(**vft_material(A, B, upsilon0, n, f_s=f_s, theta_el=theta_el, parent=parent),
                   gamma_f=gamma_f, g=g)
