"""The parent families of unit variance: Gaussian, Laplace, stretched exponential, Student-t.

Each supplies the log of its upper tail and its inverse to :class:`granex.evt.parents.Parent`,
accurate where the plain sf underflows: the Gaussian through :func:`scipy.special.log_ndtr`, the
stretched exponential through the regularised upper incomplete gamma in log space, the Student-t
through the regularised incomplete beta in log space.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, Literal

import numpy as np
from numpy.typing import NDArray
from scipy import special

from granex._validation import as_float_array
from granex.evt._parent_base import LN2, Parent
from granex.evt._special import log_beta, log_betainc, log_gamma_ratio_half, log_gammaincc

__all__ = ["Gaussian", "Laplace", "StretchedExponential", "StudentT"]

_LN_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
#: smallest probability handed to scipy's inverse functions; below it the inverses are
#: computed by Newton iteration in log space
_INVERSE_GUARD = 1e-280

#: below this z = (t/s)^beta the incomplete gamma is its leading power, P(a, z) = z^a/Gamma(a+1)
#: (the next terms are z a/(a+1) relative, < 1e-20)
_Z_POWER = 1e-20
#: the supported range of the stretched exponent beta: below 0.01 the unit-variance scale
#: s = sqrt(Gamma(1/beta)/Gamma(3/beta)) underflows (beta = 0.007: s ~ 1e-350), above 100
#: the law is the uniform one on [-sqrt 3, sqrt 3] to within 1/beta and its far tail
#: (t/s)^beta overflows at t = 1.7 s
_BETA_RANGE = (0.01, 100.0)
#: largest supported nu of the Student-t: beyond it the law is the Gaussian to double precision
#: for |x| <= 1e5 (ln sf differs by about x^4/(4 nu) < 3e-11 there) and scipy's stdtr loses
#: digits (1e-10 relative at nu = 1e50)
_NU_MAX = 1e30


def _shape_param(name: str, value: object, *, greater_than: float,
                 supported: tuple[float, float]) -> float:
    """A finite float shape parameter above ``greater_than`` and in ``supported``, else
    ValueError naming the parameter, the range and why."""
    # (booleans, complex numbers and non-numbers are refused by the shared validator)
    arr = as_float_array(name, value, allow_nan=True, allow_inf=True)
    if arr.ndim != 0:
        raise ValueError(f"{name} must be a real number, got {value!r}")
    x = float(arr)
    if math.isnan(x):
        raise ValueError(f"{name} must be a real number, got NaN")
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x!r}")
    if not x > greater_than:
        reason = {
            "beta": "the stretched exponential exp(-|x/s|^beta) is normalisable only for beta > 0",
            "nu": "the Student-t has a finite variance (needed to standardise it) only for nu > 2",
        }.get(name, "")
        raise ValueError(f"{name} must be > {greater_than:g}, got {x!r}: {reason}")
    low, high = supported
    if not low <= x <= high:
        reason = {
            "beta": ("the range where granex's tails are checked against mpmath; below 0.01 "
                     "the unit-variance scale sqrt(Gamma(1/beta)/Gamma(3/beta)) underflows a "
                     "double, above 100 the law is the uniform one on [-sqrt(3), sqrt(3)] to "
                     "within about 1/beta"),
            "nu": ("beyond, the unit-variance Student-t is the Gaussian to double precision "
                   "for |x| <= 1e5: use evt.Gaussian()"),
        }.get(name, "")
        bracket = "(" if low == greater_than else "["
        raise ValueError(f"{name} = {x!r} is outside the supported range "
                         f"{bracket}{low:g}, {high:g}]: {reason}")
    return x


@dataclass(frozen=True, repr=False)
class Gaussian(Parent):
    """The standard normal law N(0, 1)."""

    name: ClassVar[str] = "gaussian"

    def _log_tail(self, t):
        return special.log_ndtr(-t)

    def _tail_inverse(self, lq):
        return -special.ndtri_exp(lq)

    def _logpdf(self, x):
        return -0.5 * x * x - _LN_SQRT_2PI

    def _dlogpdf(self, x):
        return -x

    def _rvs(self, size, rng):
        return rng.standard_normal(size)


@dataclass(frozen=True, repr=False)
class Laplace(Parent):
    """The Laplace law with unit variance: density exp(-|x|/b)/(2b), b = 1/sqrt(2)."""

    name: ClassVar[str] = "laplace"
    #: scale b of the unit-variance Laplace law
    scale: ClassVar[float] = 1.0 / math.sqrt(2.0)

    def _log_tail(self, t):
        return -t / self.scale - LN2

    def _tail_inverse(self, lq):
        return -self.scale * (lq + LN2)

    def _logpdf(self, x):
        return -np.abs(x) / self.scale - math.log(2.0 * self.scale)

    def _dlogpdf(self, x):
        return -np.sign(x) / self.scale

    def _rvs(self, size, rng):
        return rng.laplace(0.0, self.scale, size)


@dataclass(frozen=True, repr=False)
class StretchedExponential(Parent):
    """Density proportional to exp(-|x/s|^beta), with ``s`` chosen for unit variance.

    ``s = sqrt(Gamma(1/beta) / Gamma(3/beta))``; beta = 2 is the Gaussian, beta = 1 the
    Laplace law, beta < 1 a stretched (still Gumbel-domain) tail. The upper tail is
    ``P[X > t] = Q(1/beta, (t/s)^beta) / 2`` with ``Q`` the regularised upper incomplete gamma,
    evaluated in log space where it underflows.

    Parameters
    ----------
    beta : float
        Stretching exponent, in the supported range [0.01, 100] (a ValueError outside it: below
        0.01 the unit-variance scale underflows; the range is the one checked against mpmath).
        Near the median, where ``(t/s)^beta`` underflows at large beta (a uniform-like core),
        ``P(a, z) = (t/s)/Gamma(1 + 1/beta)`` is used directly.
    """

    beta: float
    name: ClassVar[str] = "stretched_exponential"
    _a: float = field(init=False, repr=False, compare=False)
    _s: float = field(init=False, repr=False, compare=False)
    _log_norm: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        beta = _shape_param("beta", self.beta, greater_than=0.0, supported=_BETA_RANGE)
        object.__setattr__(self, "beta", beta)
        a = 1.0 / beta
        s = math.exp(0.5 * (special.gammaln(a) - special.gammaln(3.0 * a)))
        object.__setattr__(self, "_a", a)
        object.__setattr__(self, "_s", s)
        object.__setattr__(self, "_log_norm",
                           math.log(beta / (2.0 * s)) - float(special.gammaln(a)))

    @property
    def params(self) -> dict[str, float]:
        return {"beta": self.beta}

    @property
    def scale(self) -> float:
        """The scale ``s`` of exp(-|x/s|^beta) that gives unit variance."""
        return self._s

    def _log_tail(self, t):
        with np.errstate(over="ignore"):
            z = (t / self._s) ** self.beta
        out = log_gammaincc(self._a, z) - LN2
        # near the median z = (t/s)^beta may underflow (large beta: a uniform-like core);
        # there P(a, z) = z^a/Gamma(a + 1) = (t/s)/Gamma(a + 1) exactly to double precision
        small = z < _Z_POWER
        if small.any():
            ratio = t[small] / self._s
            out[small] = np.log1p(-ratio / special.gamma(self._a + 1.0)) - LN2
        return out

    def _tail_inverse(self, lq):
        a = self._a
        target = lq + LN2  # ln Q(a, z), <= 0
        z = np.empty_like(target)
        moderate = target >= math.log(_INVERSE_GUARD)
        z[moderate] = special.gammainccinv(a, np.exp(target[moderate]))
        far = ~moderate & np.isfinite(target)
        if far.any():
            z[far] = _newton_log_gammaincc_inverse(a, target[far])
        z[np.isneginf(target)] = np.inf
        with np.errstate(over="ignore"):
            t = self._s * z ** self._a
        # the inverse of the small-z branch of _log_tail: t = s Gamma(a + 1) P with
        # P = 1 - Q (z itself may have underflowed to 0 there)
        small = z < _Z_POWER
        if small.any():
            t[small] = self._s * special.gamma(a + 1.0) * -np.expm1(target[small])
        return t

    def _logpdf(self, x):
        with np.errstate(over="ignore"):
            return self._log_norm - (np.abs(x) / self._s) ** self.beta

    def _dlogpdf(self, x):
        u = np.abs(x) / self._s
        with np.errstate(divide="ignore"):
            mag = self.beta / self._s * u ** (self.beta - 1.0)
        # at the cusp x = 0 (beta <= 1: |d ln f/dx| -> inf or 1 on either side) the symmetric
        # value 0, not sign(0) * inf = NaN (n = 2 puts the quantile constant c_n there)
        return np.where(x == 0.0, 0.0, -np.sign(x) * np.where(x == 0.0, 1.0, mag))

    def _rvs(self, size, rng):
        g = rng.gamma(self._a, 1.0, size)
        sign = np.where(rng.random(size) < 0.5, -1.0, 1.0)
        return sign * self._s * g ** self._a


def _newton_log_gammaincc_inverse(a: float, target: NDArray[np.float64]) -> NDArray[np.float64]:
    """z with ln Q(a, z) = target for very negative targets (Q below ~1e-280).

    Starts from the asymptote ln Q ~ -z + (a - 1) ln z - ln Gamma(a) and runs Newton's method,
    d ln Q / dz = -exp((a - 1) ln z - z - ln Gamma(a) - ln Q).
    """
    y = -target
    z = y + (a - 1.0) * np.log(y) - special.gammaln(a)
    z = np.maximum(z, a + 2.0)
    for _ in range(100):
        lq = log_gammaincc(a, z)
        slope = -np.exp((a - 1.0) * np.log(z) - z - special.gammaln(a) - lq)
        step = (lq - target) / slope
        z = np.maximum(z - step, 0.5 * z)
        if np.all(np.abs(step) <= 4e-16 * z):
            break
    return z


@dataclass(frozen=True, repr=False)
class StudentT(Parent):
    """Student's t law with ``nu`` degrees of freedom, rescaled to unit variance (nu > 2).

    ``X = T sqrt((nu - 2)/nu)``; its maxima are in the Frechet domain (GEV shape 1/nu).

    Parameters
    ----------
    nu : float
        Degrees of freedom, in (2, 1e30] (beyond, use :class:`Gaussian`: the law is the Gaussian
        to double precision for ``|x| <= 1e5``). Where scipy's ``stdtr`` underflows, the tail is
        the log-space incomplete-beta series for ``u^2 > nu`` and a Gauss-Laguerre quadrature
        of the density for ``u^2 <= nu`` (large nu, where the series crawls).
    """

    nu: float
    name: ClassVar[str] = "student_t"
    domain: ClassVar[Literal["gumbel", "frechet"]] = "frechet"
    _k: float = field(init=False, repr=False, compare=False)
    _log_norm: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        nu = _shape_param("nu", self.nu, greater_than=2.0, supported=(2.0, _NU_MAX))
        object.__setattr__(self, "nu", nu)
        k = math.sqrt((nu - 2.0) / nu)
        object.__setattr__(self, "_k", k)
        object.__setattr__(
            self, "_log_norm",
            # ln Gamma((nu+1)/2) - ln Gamma(nu/2) without the cancellation of two gammaln
            log_gamma_ratio_half(0.5 * nu)
            - 0.5 * math.log(nu * math.pi) - math.log(k))

    @property
    def params(self) -> dict[str, float]:
        return {"nu": self.nu}

    @property
    def scale(self) -> float:
        """The factor sqrt((nu - 2)/nu) from the standard t to unit variance."""
        return self._k

    def _log_tail(self, t):
        nu = self.nu
        u = t / self._k
        # scipy's stdtr is accurate to ~1e-15 in ln while it does not underflow; beyond,
        # P[T > u] = I_w(nu/2, 1/2)/2 with w = nu/(nu + u^2) small, from the log-space series
        # (w = (nu/u^2)/(1 + nu/u^2) avoids overflow of u^2)
        huge = u > 1e100  # w < 1e-200: ln I_w = a ln w - ln(a B(a, 1/2)) to double precision
        um = np.where(huge, 1.0, u)
        val = special.stdtr(nu, -um)
        with np.errstate(divide="ignore"):
            out = np.log(val)
        far = (val < 1e-280) & ~huge
        if far.any():
            # w = nu/(nu + u^2) and 1 - w, each without cancellation; at large nu w is close
            # to 1 in the far tail and the continued fraction takes over from the series
            r = nu / (um[far] * um[far])
            out[far] = log_betainc(0.5 * nu, 0.5, r / (1.0 + r), 1.0 / (1.0 + r)) - LN2
        if huge.any():
            a = 0.5 * nu
            with np.errstate(divide="ignore"):
                lw = math.log(nu) - 2.0 * np.log(u[huge])
            out[huge] = a * lw - math.log(a) - log_beta(a, 0.5) - LN2
        return out

    def _tail_inverse(self, lq):
        nu = self.nu
        a, b = 0.5 * nu, 0.5
        target = lq + LN2  # ln I_w(a, 1/2), <= 0
        u = np.full_like(target, np.inf)
        moderate = target >= math.log(_INVERSE_GUARD)
        u[moderate] = -special.stdtrit(nu, 0.5 * np.exp(target[moderate]))
        # stdtrit overflows for tiny p at small nu: the series below takes those over too
        far = (~moderate | ~np.isfinite(u) | (np.abs(u) > 1e12)) & np.isfinite(target)
        if far.any():
            # I_w ~ w^a/(a B(a, b)) for small w: Newton on ln w
            # (exact to double precision once w < e^-700: the series is then 1)
            tf = target[far]
            lnb = log_beta(a, b)
            lw = (tf + math.log(a) + lnb) / a
            iterate = lw > -700.0
            if iterate.any():
                lwi, ti = lw[iterate], tf[iterate]
                for _ in range(100):
                    w, wc = np.exp(lwi), -np.expm1(lwi)
                    val = log_betainc(a, b, w, wc)
                    # d ln I / d ln w = w^a (1-w)^(b-1) / (B(a, b) I)
                    slope = np.exp(a * lwi + (b - 1.0) * np.log(wc) - lnb - val)
                    step = (val - ti) / slope
                    # (ln w stays < 0: an overshoot towards w = 1 is halved instead)
                    lwi = np.minimum(lwi - step, 0.5 * lwi)
                    if np.all(np.abs(step) <= 4e-16 * np.abs(lwi)):
                        break
                lw[iterate] = lwi
            with np.errstate(over="ignore"):
                u[far] = np.sqrt(nu) * np.exp(-0.5 * lw) * np.sqrt(-np.expm1(lw))
        u[np.isneginf(target)] = np.inf
        return np.abs(u) * self._k

    def _logpdf(self, x):
        nu = self.nu
        u = np.abs(x) / self._k
        with np.errstate(divide="ignore", over="ignore"):
            big = u > 1e100
            ub = np.where(big, u, 1.0)
            lp_big = 2.0 * np.log(ub) - math.log(nu) + np.log1p(nu / (ub * ub))
            lp = np.where(big, lp_big, np.log1p(np.where(big, 0.0, u) ** 2 / nu))
        return self._log_norm - 0.5 * (nu + 1.0) * lp

    def _dlogpdf(self, x):
        nu = self.nu
        u = x / self._k
        with np.errstate(over="ignore"):
            return -(nu + 1.0) * u / (nu + u * u) / self._k

    def _rvs(self, size, rng):
        return self._k * rng.standard_t(self.nu, size)
