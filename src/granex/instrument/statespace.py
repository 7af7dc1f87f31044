"""The torsion oscillator as a linear stochastic system, and its exact sampled form.

The linear system
-----------------
For a Maxwell medium the state is ``x = (theta, omega = theta', xi)``, ``xi`` the hidden angle of
the joint between the medium's spring and its dashpot (see
:mod:`granex.instrument.oscillator`):

    d theta = omega dt
    I d omega = [-(K + k_g) theta - gamma0 omega + k_g xi + M(t)] dt + sqrt(2 gamma0 T) dW_0
    k_g tau d xi = k_g (theta - xi) dt + sqrt(2 k_g tau T) dW_1,

i.e. ``dx = A x dt + b M(t) dt + dN`` with white noise of covariance ``Q dt``,
``Q = 2 T diag(0, gamma0 / I^2, 1 / (k_g tau))``: each dissipative element carries its own
thermal torque of strength ``2 x damping x T`` (``T`` is ``k_B T`` in J). The stationary
covariance ``P`` (``A P + P A^T + Q = 0``) is Boltzmann's for the energy
``I omega^2/2 + K theta^2/2 + k_g (theta - xi)^2/2``: ``<theta^2> = T/K`` (equipartition),
``<omega^2> = T/I``. Without a Maxwell arm (or with ``tau = inf``, a frozen medium: the spring
``K + k_g``) the state is ``(theta, omega)``; a viscous medium adds ``eta`` to ``gamma0``.

Exact discretisation
--------------------
Over a sample interval ``dt`` the state moves as ``x_{k+1} = Phi x_k + w_k`` with
``Phi = e^{A dt}`` and Gaussian ``w_k`` of covariance ``Sigma = int_0^dt e^{As} Q e^{A^T s} ds``
(Van Loan's block exponential; ``P - Phi P Phi^T`` when ``dt`` is long against every time
scale). No time-step error: the samples have exactly the law of the continuous process.

The ARMA form of the sampled theta (:func:`arma_coefficients`) and how a record is drawn from
it: :mod:`granex.instrument.langevin`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np
import scipy.linalg
import scipy.signal
from numpy.typing import NDArray

from granex._validation import check_choice, check_scalar

__all__ = ["DRIVE_STARTS", "Drive", "Oscillator", "StateSpace", "arma_coefficients",
           "discretize", "state_space"]

DriveStart = Literal["steady", "switch-on"]
DRIVE_STARTS: tuple[str, ...] = ("steady", "switch-on")


class Oscillator(Protocol):
    """What the time-domain code reads of a :class:`~granex.instrument.TorsionOscillator`, whose
    ``simulate`` delegates to :mod:`granex.instrument.langevin`: the instrument's shared types
    (this protocol, :class:`Drive`, :class:`StateSpace`) live here, below both."""

    inertia: float
    stiffness: float
    damping: float
    medium: str
    medium_stiffness: float
    medium_tau: float
    medium_viscosity: float
    jump: float
    jump_time: float
    jump_attempt: float
    delta: float
    natural_frequency: float
    jump_temperature: float
    jumps_on: bool

    def susceptibility(self, f: float) -> complex: ...
    def stationary_variance(self, temperature: float) -> float: ...
    def loss_peak(self) -> Any: ...


@dataclass(frozen=True)
class Drive:
    """A sinusoidal torque ``M(t) = amplitude cos(2 pi frequency t + phase)``.

    Parameters
    ----------
    amplitude : float
        ``M0`` [N m], >= 0.
    frequency : float
        ``f_p`` [Hz], > 0.
    phase : float
        [rad].
    start : {"steady", "switch-on"}
        "steady": on since ever (steady response from t = 0); "switch-on": switched on at t = 0
        with the oscillator at rest relative to it (the ring-up transient is included).
    """

    amplitude: float
    frequency: float
    phase: float = 0.0
    start: DriveStart = "steady"

    def __post_init__(self) -> None:
        check_scalar("drive.amplitude", self.amplitude, minimum=0.0)
        check_scalar("drive.frequency", self.frequency, positive=True)
        check_scalar("drive.phase", self.phase)
        check_choice("drive.start", self.start, DRIVE_STARTS)

# Beyond this |lambda| dt the Van Loan exponential would overflow; P - Phi P Phi^T is exact then.
_VAN_LOAN_LIMIT = 20.0
# Eigenvector matrices better conditioned than this give Phi and Sigma in closed form.
_EIG_COND_LIMIT = 1e6


@dataclass(frozen=True)
class StateSpace:
    """The linear system ``dx = A x dt + b M dt + noise`` of an oscillator.

    Attributes
    ----------
    A : ndarray, shape (n, n)
        [1/s]. States: theta [rad], omega [rad/s] and, for a Maxwell medium, xi [rad].
    Q : ndarray, shape (n, n)
        Noise covariance rate per unit temperature [rad^2 s^-1 per J]: ``Q * T`` is the
        covariance rate of the thermal noise.
    b : ndarray, shape (n,)
        Response of ``x'`` to a unit torque [1/(kg m^2)].
    jump : ndarray, shape (n,) or None
        State change of a unit jump of the medium's equilibrium (``e_xi``); None without one.
    names : tuple of str
    """

    A: NDArray[np.float64]
    Q: NDArray[np.float64]
    b: NDArray[np.float64]
    jump: NDArray[np.float64] | None
    names: tuple[str, ...]

    @property
    def n(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    def stationary_covariance(self, temperature: float) -> NDArray[np.float64]:
        """``P`` with ``A P + P A^T + Q T = 0`` [state units^2]; needs a stable A."""
        P = scipy.linalg.solve_continuous_lyapunov(self.A, -self.Q * temperature)
        return 0.5 * (P + P.T)


def state_space(osc: Oscillator, *, thermal: bool = True) -> StateSpace:
    """The state-space form of ``osc``.

    ``thermal=True``: the system whose noise is thermal (a frozen medium, ``tau = inf``, is the
    stiffness ``K + k_g``; 2 states). ``thermal=False``: the system seen by the medium's jumps
    and by deterministic initial conditions (xi kept even when ``tau = inf``).
    """
    I, K, g0 = osc.inertia, osc.stiffness, osc.damping
    kg = osc.medium_stiffness if osc.medium == "maxwell" else 0.0
    if osc.medium == "viscous":
        g0 = g0 + osc.medium_viscosity
    frozen = math.isinf(osc.medium_tau)
    if kg == 0 or (frozen and thermal):
        k = K + (kg if frozen else 0.0)
        A = np.array([[0.0, 1.0], [-k / I, -g0 / I]])
        Q = np.diag([0.0, 2.0 * g0 / I**2])
        return StateSpace(A, Q, np.array([0.0, 1.0 / I]), None, ("theta", "omega"))
    rate = 0.0 if frozen else 1.0 / osc.medium_tau
    A = np.array([[0.0, 1.0, 0.0], [-(K + kg) / I, -g0 / I, kg / I], [rate, 0.0, -rate]])
    q_xi = 0.0 if frozen else 2.0 / (kg * osc.medium_tau)
    Q = np.diag([0.0, 2.0 * g0 / I**2, q_xi])
    return StateSpace(A, Q, np.array([0.0, 1.0 / I, 0.0]), np.array([0.0, 0.0, 1.0]),
                      ("theta", "omega", "xi"))


def discretize(ss: StateSpace, dt: float, temperature: float = 1.0
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(Phi, Sigma)``: the exact one-step transition and noise covariance over ``dt`` [s].

    In the eigenbasis of A (``A = V Lambda V^-1``), ``Phi = V e^{Lambda dt} V^-1`` and
    ``Sigma = V [G_ij (e^{(l_i + l_j) dt} - 1) / (l_i + l_j)] V^T`` with
    ``G = V^-1 Q T V^-T``: closed forms, no cancellation for short steps. When V is
    ill-conditioned (near-degenerate modes) Van Loan's block exponential is used instead
    (``P - Phi P Phi^T`` when ``dt`` is long against every time scale).
    """
    dt = check_scalar("dt", dt, positive=True)
    n = ss.n
    lam, V = np.linalg.eig(ss.A)
    if np.linalg.cond(V) < _EIG_COND_LIMIT:
        Vi = np.linalg.inv(V)
        Phi = np.real((V * np.exp(lam * dt)) @ Vi)
        G = Vi @ (ss.Q * temperature) @ Vi.T
        x = np.add.outer(lam, lam) * dt
        small = np.abs(x) < 1e-8
        xs = np.where(small, 1.0, x)
        factor = np.where(small, dt * (1.0 + x / 2.0), np.expm1(xs) / xs * dt)
        Sigma = np.real(V @ (G * factor) @ V.T)
    elif np.max(np.abs(lam)) * dt < _VAN_LOAN_LIMIT:
        Phi = scipy.linalg.expm(ss.A * dt)
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n] = -ss.A
        M[:n, n:] = ss.Q * temperature
        M[n:, n:] = ss.A.T
        E = scipy.linalg.expm(M * dt)
        Sigma = Phi @ E[:n, n:]
    else:
        Phi = scipy.linalg.expm(ss.A * dt)
        P = ss.stationary_covariance(temperature)
        Sigma = P - Phi @ P @ Phi.T
    return Phi, 0.5 * (Sigma + Sigma.T)


def poles(ss: StateSpace, dt: float) -> NDArray[np.complex128]:
    return np.exp(np.linalg.eigvals(ss.A) * dt)


def arma_coefficients(ss: StateSpace, dt: float, temperature: float
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(b, a)`` with ``theta_k = b(q)/a(q) eps_k`` (eps standard normal) for the sampled theta.

    ``a`` (length n+1, ``a[0] = 1``) is the characteristic polynomial of ``Phi``; ``b`` (length
    n, minimum phase) factorises the MA(n-1) autocovariance of ``a(q) theta``
    (:mod:`granex.instrument.langevin`'s docstring).
    """
    Phi, Sigma = discretize(ss, dt, temperature)
    return arma(Phi, Sigma, np.real(np.poly(poles(ss, dt))))


def arma(Phi: NDArray, Sigma: NDArray, a: NDArray) -> tuple[NDArray, NDArray]:
    n = Phi.shape[0]
    c = np.zeros(n)
    c[0] = 1.0
    g = [c]
    h = np.eye(n)
    for j in range(1, n):
        h = Phi @ h + a[j] * np.eye(n)
        g.append(h.T @ c)
    r = np.array([sum(g[j] @ Sigma @ g[j + m] for j in range(n - m)) for m in range(n)])
    q = n - 1
    if r[0] <= 0:
        raise ValueError("the thermal noise of this oscillator vanishes at the sample times")
    sym = np.concatenate([r[::-1], r[1:]])  # z^q r(z): r_q .. r_1 r_0 r_1 .. r_q
    roots = np.roots(sym) if q > 0 else np.array([])
    roots = roots[np.argsort(np.abs(roots))][:q]
    beta = np.real(np.poly(roots)) if q > 0 else np.ones(1)
    scale = math.sqrt(r[0] / float(beta @ beta))
    return scale * beta, a


def stationary_zi(b: NDArray, a: NDArray, acov: NDArray, rng: np.random.Generator
                   ) -> NDArray[np.float64]:
    """A draw of lfilter's (transposed direct form II) state from its stationary law.

    The state after sample k is ``z_i = sum_{l > i} (b_l eps_{k+i+1-l} - a_l y_{k+i+1-l})``:
    a combination of the last n inputs and outputs, whose covariances are known exactly
    (``acov``: the output's autocovariance at lags 0..n-1, from the state space; the
    impulse response of b/a for input-output pairs). This avoids the discrete Lyapunov
    equation of the companion matrix, ill-conditioned when poles crowd near z = 1.
    """
    n = len(a) - 1
    bb = np.zeros(n + 1)
    bb[: len(b)] = b
    imp = np.zeros(n)
    imp[0] = 1.0
    h = scipy.signal.lfilter(bb, a, imp)  # h_0 .. h_{n-1}
    # times t = -(n-1) .. 0 -> columns 0 .. n-1
    ce = np.zeros((n, n))
    cy = np.zeros((n, n))
    for i in range(n):
        for ll in range(i + 1, n + 1):
            col = (i + 1 - ll) + (n - 1)
            ce[i, col] = bb[ll]
            cy[i, col] = -a[ll]
    tt = np.arange(n)
    lag = tt[None, :] - tt[:, None]  # s - t
    H = np.where(lag >= 0, h[np.clip(lag, 0, n - 1)], 0.0)  # Cov(eps_t, y_s)
    R = acov[np.abs(lag)]
    Pz = ce @ ce.T + ce @ H @ cy.T + cy @ H.T @ ce.T + cy @ R @ cy.T
    w, V = np.linalg.eigh(0.5 * (Pz + Pz.T))
    return V @ (np.sqrt(np.clip(w, 0.0, None)) * rng.standard_normal(n))


def modes(ss: StateSpace) -> tuple[NDArray[np.complex128], NDArray[np.complex128],
                                    NDArray[np.complex128]]:
    lam, V = np.linalg.eig(ss.A)
    return lam, V, np.linalg.inv(V)


def homogeneous(ss: StateSpace, x0: NDArray, t: NDArray) -> NDArray[np.float64]:
    """theta of ``e^{A t} x0`` at times ``t`` [s]."""
    lam, V, Vi = modes(ss)
    w = V[0, :] * (Vi @ x0)
    return np.real(np.exp(np.multiply.outer(t, lam)) @ w)


def steady_state(ss: StateSpace, drive: Drive) -> NDArray[np.complex128]:
    """Complex amplitude X of the steady response x(t) = Re(X e^{i omega t})."""
    w = 2.0 * math.pi * drive.frequency
    rhs = ss.b * drive.amplitude * np.exp(1j * drive.phase)
    return np.linalg.solve(1j * w * np.eye(ss.n) - ss.A, rhs)
