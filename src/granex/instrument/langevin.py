"""Langevin records of the torsion oscillator: exact Gaussian discretisation, FDT noise, jumps.

The linear system ``dx = A x dt + b M(t) dt + dN`` and its exact discretisation
``x_{k+1} = Phi x_k + w_k`` (``w_k`` of covariance ``Sigma``) are in
:mod:`granex.instrument.statespace`.

The ARMA record
---------------
Only theta is returned, so it is generated as the ARMA(n, n-1) process it is (n = 2 or 3
states): with ``a(z)`` the characteristic polynomial of ``Phi`` (poles ``e^{lambda_i dt}``),
Cayley-Hamilton makes ``u_k = a(q) theta_k = sum_j g_j^T w_{k-1-j}`` (``g_j = h_j^T e_theta``,
``h_0 = 1``, ``h_j = Phi h_{j-1} + a_j``) an MA(n-1) process whose autocovariances
``r(m) = sum_j g_j^T Sigma g_{j+m}`` are factorised (minimum-phase roots of
``z^{n-1} r(z)``) into ``b(z)``. Then ``theta = b(q)/a(q) eps`` with one standard normal per
sample, one recursive filter (:func:`scipy.signal.lfilter`), started from the filter's own
stationary state (its covariance from the exact autocovariance of theta), so the record is
stationary from its first sample. Cost: one normal and an order-n filter per sample, O(N),
chunked (the random stream does not depend on the chunking): about twice the time of drawing
the normals alone (``benchmarks/bench_instrument.py``). ``method="state"`` runs the
n-dimensional recursion instead (n normals per sample, in the eigenbasis of Phi), a reference
for tests.

Deterministic parts and jumps
-----------------------------
The system is linear, so theta is the thermal part plus:

* the drive ``M0 cos(omega_p t + phase)``: the steady response
  ``M0 |chi(f_p)| cos(omega_p t + phase + arg chi)``; with ``start="switch-on"`` the drive
  starts at t = 0 and the transient ``-e^{At} x_ss(0)`` is added (the ring-up);
* ``release_angle``: the probe held at theta_0 (the medium relaxed there) and released at t = 0
  (the ring-down);
* the configurational jumps: the medium's equilibrium ``xi`` jumps by ``J_j`` at ``t_j``
  (Gaussian, rms ``jump``; at the end of attempts of probability ``jump_attempt / jump_time``, or
  a Poisson process), whose exact response ``J_j e_theta^T e^{A (t - t_j)} e_xi`` is fed through
  the same ``1/a(q)`` filter: each jump is an input spread over n samples whose weights carry its
  exact position inside the sample interval. A prehistory of 30 relaxation times of jumps before
  t = 0 makes this part stationary too (when that would be over 1e6 jumps, the state at t = 0
  is drawn from the Gaussian law of the jumps' stationary covariance instead). Below
  ``1/tau`` the jumps give a Lorentzian, above it the 1/f^2 noise of a temperature
  ``T_J = k_g tau J^2 / (2 t_J)`` (:attr:`TorsionOscillator.jump_temperature`);
* optional shaking lines (amplitude [rad], frequency [Hz], random phase), white sensor noise and
  ADC quantisation (``adc_step`` [rad]: ``step * round(theta / step)``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import pandas as pd
import scipy.linalg
import scipy.signal
import xarray as xr
from numpy.typing import NDArray

from granex import __version__
from granex._validation import check_choice, check_int, check_scalar
from granex.instrument._jumps import draw_jumps
from granex.instrument.statespace import (
    Drive,
    Oscillator,
    StateSpace,
    arma,
    discretize,
    homogeneous,
    modes,
    poles,
    state_space,
    stationary_zi,
    steady_state,
)

__all__ = ["METHODS", "simulate"]

Method = Literal["arma", "state"]
METHODS: tuple[str, ...] = ("arma", "state")
DEFAULT_CHUNK_SIZE = 2**20
# Jumps before t = 0 are drawn over this many slow relaxation times (e^-30 of them is left),
# unless that is more than _MAX_PREHISTORY_JUMPS jumps.
_PREHISTORY = 30.0
_MAX_PREHISTORY_JUMPS = 1e6


def _as_drive(drive: Any) -> Drive | None:
    if drive is None or isinstance(drive, Drive):
        return drive
    if isinstance(drive, Sequence) and not isinstance(drive, str) and len(drive) in (2, 3):
        return Drive(*drive)
    raise ValueError(f"drive must be a Drive or (amplitude [N m], frequency [Hz][, phase]), "
                     f"got {drive!r}")





def _seed_sequence(seed: Any) -> np.random.SeedSequence:
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if seed is not None:
        seed = check_int("seed", seed, 0)
    return np.random.SeedSequence(seed)


def _lines(lines: Any) -> list[tuple[float, float]]:
    if lines is None:
        return []
    arr = np.asarray(lines, dtype=float)
    if arr.ndim == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"lines must be (amplitude [rad], frequency [Hz]) pairs, got {lines!r}")
    out = []
    for amp, f in arr:
        check_scalar("line amplitude", amp, minimum=0.0)
        check_scalar("line frequency", f, positive=True)
        out.append((float(amp), float(f)))
    return out


def simulate(osc: Oscillator, duration: float, sample_rate: float, *,
             temperature: float = 0.0, drive: Any = None, seed: Any = None,
             release_angle: float = 0.0, lines: Any = None, sensor_noise: float = 0.0,
             adc_step: float = 0.0, method: Method = "arma",
             chunk_size: int = DEFAULT_CHUNK_SIZE) -> xr.DataArray:
    """A Langevin record theta(t) of the oscillator (see the module docstring).

    Parameters
    ----------
    osc : TorsionOscillator
    duration : float
        [s], > 0; ``N = round-down(duration * sample_rate)`` samples, at least 8.
    sample_rate : float
        [Hz], > 0.
    temperature : float
        Bath temperature ``k_B T`` [J], >= 0 (the jumps add their own, see
        :attr:`TorsionOscillator.jump_temperature`).
    drive : Drive or (amplitude [N m], frequency [Hz][, phase [rad]]), optional
        Sinusoidal torque.
    seed : int, numpy.random.SeedSequence or None
    release_angle : float
        Initial deflection [rad], released at t = 0 (ring-down).
    lines : (amplitude [rad], frequency [Hz]) or a sequence of them, optional
        Shaking-line leakage, each with a random phase.
    sensor_noise : float
        Rms of white sensor noise [rad], >= 0.
    adc_step : float
        Quantisation step [rad], >= 0 (0: none).
    method : {"arma", "state"}
        Thermal part as an ARMA filter (one normal per sample) or as the state recursion.
    chunk_size : int
        Samples generated at a time (bounds temporaries; the record does not depend on it).

    Returns
    -------
    xarray.DataArray
        ``theta`` [rad], shape (N,), dimension ``time`` with coordinate ``time`` [s]
        (``k / sample_rate``), like :func:`granex.simulate.vibration`'s. ``attrs``: every input
        (oscillator fields, ``duration``, ``sample_rate``, ``temperature``, ``drive_*``,
        ``release_angle``, ``sensor_noise``, ``adc_step``, ``line_amplitude`` /
        ``line_frequency`` / ``line_phase`` arrays, ``method``, ``seed``) and the truth:
        ``tau_x`` (the medium's tau) [s], ``delta``, ``jump_temperature`` [J],
        ``theta_variance`` (T/K) [rad^2], ``chi_drive_real`` / ``chi_drive_imag`` (chi at the
        drive frequency) [rad/(N m)], ``loss_peak_frequency`` [Hz] (NaN-free: absent when there
        is no peak), ``n_fractures`` and ``fracture_time`` [s] / ``fracture_jump`` [rad] (the
        jumps of the medium's equilibrium in [0, duration)).

    Raises
    ------
    ValueError
        Bad parameters, a drive above the Nyquist frequency, or a temperature > 0 on a
        lossless oscillator (no thermal equilibrium).
    """
    duration = check_scalar("duration", duration, positive=True)
    fs = check_scalar("sample_rate", sample_rate, positive=True)
    T = check_scalar("temperature", temperature, minimum=0.0)
    theta_r = check_scalar("release_angle", release_angle)
    sensor = check_scalar("sensor_noise", sensor_noise, minimum=0.0)
    adc = check_scalar("adc_step", adc_step, minimum=0.0)
    method = check_choice("method", method, METHODS)
    chunk = check_int("chunk_size", chunk_size, 1)
    drv = _as_drive(drive)
    line_list = _lines(lines)
    x = duration * fs
    n = round(x) if abs(x - round(x)) <= 1e-9 * max(1.0, x) else math.floor(x)
    if n < 8:
        raise ValueError(f"duration * sample_rate must give at least 8 samples, got {n}")
    dt = 1.0 / fs
    if drv is not None and drv.frequency >= fs / 2:
        raise ValueError(f"drive frequency {drv.frequency!r} Hz is at or above the Nyquist "
                         f"frequency sample_rate/2 = {fs / 2!r} Hz")
    for _, f_line in line_list:
        if f_line >= fs / 2:
            raise ValueError(f"line frequency {f_line!r} Hz is at or above the Nyquist "
                             f"frequency {fs / 2!r} Hz")
    ss_th = state_space(osc, thermal=True)
    ss_full = state_space(osc, thermal=False)
    lossless = not np.any(ss_th.Q)
    if T > 0 and lossless:
        raise ValueError("temperature > 0 needs a dissipative oscillator (damping > 0 or a "
                         "Maxwell medium with finite medium_tau): a lossless one has no "
                         "thermal equilibrium to sample")
    seq = _seed_sequence(seed)
    s_th, s_zi, s_jt, s_jj, s_sensor, s_lines = seq.spawn(6)
    theta = np.empty(n)
    _thermal(theta, ss_th, dt, T, method, chunk, s_zi, s_th)
    jt, jj = _add_deterministic(theta, osc, ss_full, theta_r, drv, fs, chunk, s_jt, s_jj)
    chi_d, phases = _add_waves_and_noise(theta, osc, drv, line_list, sensor, adc, fs, chunk,
                                         s_sensor, s_lines)
    attrs = _attrs(osc, duration, n, fs, T, drv, chi_d, theta_r, line_list, phases, sensor,
                   adc, method, seq, jt, jj)
    time = np.arange(n, dtype=np.float64)
    time /= fs
    index = xr.indexes.PandasIndex(pd.Index(time, copy=False), "time")
    da = xr.DataArray(theta, dims=("time",), name="theta", attrs=attrs)
    da = da.assign_coords(xr.Coordinates.from_xindex(index))
    da["time"].attrs.update(units="s", long_name="time")
    return da


def _thermal(theta: NDArray, ss_th: StateSpace, dt: float, T: float, method: str, chunk: int,
             s_zi: np.random.SeedSequence, s_th: np.random.SeedSequence) -> None:
    """Fill ``theta`` with the thermal part: a stationary ARMA filter or the state recursion."""
    n = theta.size
    if T > 0 and method == "arma":
        Phi, Sigma = discretize(ss_th, dt, T)
        b, a = arma(Phi, Sigma, np.real(np.poly(poles(ss_th, dt))))
        P = ss_th.stationary_covariance(T)
        acov = np.empty(ss_th.n)
        Pm = P
        for lag in range(ss_th.n):
            acov[lag] = Pm[0, 0]
            Pm = Phi @ Pm
        zi = stationary_zi(b, a, acov, np.random.default_rng(s_zi))
        rng = np.random.default_rng(s_th)
        buf = np.empty(min(chunk, n))
        for start in range(0, n, chunk):
            m = min(chunk, n - start)
            eps = buf[:m]
            rng.standard_normal(m, out=eps)
            theta[start:start + m], zi = scipy.signal.lfilter(b, a, eps, zi=zi)
    elif T > 0:
        Phi, Sigma = discretize(ss_th, dt, T)
        mu, V = np.linalg.eig(Phi)
        Vi = np.linalg.inv(V)
        w_, U = np.linalg.eigh(Sigma)
        L = U * np.sqrt(np.clip(w_, 0.0, None))
        P = ss_th.stationary_covariance(T)
        wp, Up = np.linalg.eigh(P)
        rng0 = np.random.default_rng(s_zi)
        x0 = Up @ (np.sqrt(np.clip(wp, 0.0, None)) * rng0.standard_normal(ss_th.n))
        y = Vi @ x0 + 0j
        rng = np.random.default_rng(s_th)
        VL = Vi @ L
        for start in range(0, n, chunk):
            m = min(chunk, n - start)
            z = rng.standard_normal((m, ss_th.n))
            drive_modes = z @ VL.T  # (m, n): V^-1 L z_k
            acc = np.zeros(m)
            for i in range(ss_th.n):
                # y_i[k] for k >= start: y_i[start] is the carried state
                u = np.concatenate([[y[i]], drive_modes[:-1, i]])
                yi, _ = scipy.signal.lfilter([1.0], [1.0, -mu[i]], u, zi=[0j])
                acc += np.real(V[0, i] * yi)
                y[i] = mu[i] * yi[-1] + drive_modes[-1, i]
            theta[start:start + m] = acc
    else:
        theta.fill(0.0)


def _add_deterministic(theta: NDArray, osc: Oscillator, ss_full: StateSpace, theta_r: float,
                       drv: Drive | None, fs: float, chunk: int, s_jt: np.random.SeedSequence,
                       s_jj: np.random.SeedSequence) -> tuple[NDArray, NDArray]:
    """Add the response to the initial state (release, switch-on, the jumps before t = 0) and to
    the jumps in [0, n dt), through ``1/a(q)``; return the jumps' times and sizes."""
    n, dt = theta.size, 1.0 / fs
    x0 = np.zeros(ss_full.n)
    if theta_r != 0:
        x0[0] = theta_r
        if ss_full.n == 3:
            x0[2] = theta_r  # the medium relaxed at the held angle
    if drv is not None and drv.start == "switch-on":
        x0 = x0 - np.real(steady_state(ss_full, drv))
    jt = jj = np.zeros(0)
    pre_t = pre_j = np.zeros(0)
    if osc.jumps_on:
        lam_full = np.linalg.eigvals(ss_full.A)
        slow = np.min(np.abs(lam_full.real[lam_full.real < 0]))
        span = _PREHISTORY / slow
        if osc.jump_attempt > 0:  # keep the attempt grid through t = 0
            span = math.ceil(span / osc.jump_attempt) * osc.jump_attempt
        rng_t = np.random.default_rng(s_jt)
        rng_j = np.random.default_rng(s_jj)
        if span / osc.jump_time <= _MAX_PREHISTORY_JUMPS:
            all_t, all_j = draw_jumps(osc, -span, n * dt, rng_t, rng_j)
            before = all_t <= 0
            pre_t, pre_j = all_t[before], all_j[before]
            jt, jj = all_t[~before], all_j[~before]
            lam, V, Vi = modes(ss_full)
            x0 = x0 + np.real(V @ ((Vi @ ss_full.jump)[:, None]
                                   * np.exp(np.multiply.outer(lam, -pre_t))) @ pre_j)
        else:
            # too many jumps per relaxation time to replay: start from the Gaussian law with
            # the jumps' stationary covariance (exact in second moments)
            jt, jj = draw_jumps(osc, 0.0, n * dt, rng_t, rng_j)
            q_j = np.zeros((ss_full.n, ss_full.n))
            q_j[2, 2] = 2.0 * osc.jump_temperature / (osc.medium_stiffness * osc.medium_tau)
            P_j = scipy.linalg.solve_continuous_lyapunov(ss_full.A, -q_j)
            w_, U = np.linalg.eigh(0.5 * (P_j + P_j.T))
            x0 = x0 + U @ (np.sqrt(np.clip(w_, 0.0, None)) * rng_t.standard_normal(ss_full.n))
    if not (np.any(x0) or jt.size):
        return jt, jj
    lam, V, Vi = modes(ss_full)
    a_full = np.real(np.poly(np.exp(lam * dt)))
    nf = ss_full.n
    u = np.zeros(n)
    if jt.size:
        k = np.ceil(jt * fs - 1e-12).astype(np.int64)
        k = np.clip(k, 0, None)
        s = k * dt - jt  # in [0, dt)
        wj = V[0, :] * (Vi @ ss_full.jump)
        mu = np.exp(lam * dt)
        # h_s[m] = theta response m samples after the first sample that sees the jump
        hs = np.real(np.exp(np.multiply.outer(s, lam)) * wj
                     @ (mu[:, None] ** np.arange(nf)[None, :]))  # (e, nf)
        B = np.stack([sum(a_full[ll] * hs[:, m - ll] for ll in range(m + 1))
                      for m in range(nf)], axis=1)
        for m in range(nf):
            idx = k + m
            ok = idx < n
            np.add.at(u, idx[ok], jj[ok] * B[ok, m])
    zi = None
    if np.any(x0):
        past = homogeneous(ss_full, x0, -dt * np.arange(1, nf + 1))
        zi = scipy.signal.lfiltic([1.0], a_full, past)
    if zi is None:
        nonzero = np.flatnonzero(u)
        first = int(nonzero[0]) if nonzero.size else n
        zi = np.zeros(nf)
    else:
        first = 0
    for start in range(first, n, chunk):
        m = min(chunk, n - start)
        yj, zi = scipy.signal.lfilter([1.0], a_full, u[start:start + m], zi=zi)
        theta[start:start + m] += yj
    return jt, jj


def _add_waves_and_noise(theta: NDArray, osc: Oscillator, drv: Drive | None,
                         line_list: list[tuple[float, float]], sensor: float, adc: float,
                         fs: float, chunk: int, s_sensor: np.random.SeedSequence,
                         s_lines: np.random.SeedSequence) -> tuple[complex | None, NDArray]:
    """Add the drive's steady response, the shaking lines, sensor noise and ADC rounding."""
    n = theta.size
    chi_d = None
    rng_s = np.random.default_rng(s_sensor)
    phases = np.random.default_rng(s_lines).uniform(0.0, 2.0 * math.pi, len(line_list))
    if drv is not None:
        chi_d = complex(osc.susceptibility(drv.frequency))
        amp = drv.amplitude * abs(chi_d)
        ph = drv.phase + math.atan2(chi_d.imag, chi_d.real)
    need_t = drv is not None or line_list
    for start in range(0, n, chunk):
        m = min(chunk, n - start)
        seg = theta[start:start + m]
        if need_t:
            k_idx = np.arange(start, start + m, dtype=np.float64)
            arg = np.empty(m)
            waves = [(amp, drv.frequency, ph)] if drv is not None and drv.amplitude > 0 else []
            waves += [(la, lf, lp) for (la, lf), lp in zip(line_list, phases, strict=True)]
            for w_amp, w_f, w_ph in waves:
                np.multiply(k_idx, 2.0 * math.pi * w_f / fs, out=arg)
                arg += w_ph
                np.cos(arg, out=arg)
                arg *= w_amp
                seg += arg
        if sensor > 0:
            seg += sensor * rng_s.standard_normal(m)
        if adc > 0:
            np.round(seg / adc, out=seg)
            seg *= adc
    return chi_d, phases


def _attrs(osc, duration, n, fs, T, drv, chi_d, theta_r, line_list, phases, sensor, adc,
           method, seq, jt, jj) -> dict[str, Any]:
    attrs: dict[str, Any] = {
        "units": "rad",
        "long_name": "oscillator angle",
        "granex_version": __version__,
        "source": "granex.instrument.simulate",
        "inertia": osc.inertia,
        "stiffness": osc.stiffness,
        "damping": osc.damping,
        "medium": osc.medium,
        "medium_stiffness": osc.medium_stiffness,
        "medium_tau": osc.medium_tau,
        "medium_viscosity": osc.medium_viscosity,
        "medium_jump": osc.jump,
        "jump_time": osc.jump_time,
        "jump_attempt": osc.jump_attempt,
        "duration": n / fs,
        "requested_duration": duration,
        "sample_rate": fs,
        "n_samples": n,
        "temperature": T,
        "release_angle": theta_r,
        "sensor_noise": sensor,
        "adc_step": adc,
        "method": method,
        "line_amplitude": np.array([a for a, _ in line_list], dtype=float),
        "line_frequency": np.array([f for _, f in line_list], dtype=float),
        "line_phase": np.asarray(phases, dtype=float),
        "tau_x": osc.medium_tau,
        "delta": osc.delta,
        "natural_frequency": osc.natural_frequency,
        "jump_temperature": osc.jump_temperature,
        "theta_variance": osc.stationary_variance(T),
        "n_fractures": int(jt.size),
        "fracture_time": jt,
        "fracture_jump": jj,
    }
    entropy = seq.entropy
    attrs["seed"] = (int(entropy) if isinstance(entropy, (int, np.integer)) and 0 <= entropy < 2**63
                     else str(entropy))  # a SeedSequence's entropy may be a list
    if seq.spawn_key:
        attrs["seed_spawn_key"] = np.asarray(seq.spawn_key, dtype=np.int64)
    if drv is not None:
        attrs.update(drive_amplitude=drv.amplitude, drive_frequency=drv.frequency,
                     drive_phase=drv.phase, drive_start=drv.start,
                     chi_drive_real=chi_d.real, chi_drive_imag=chi_d.imag)
    try:
        attrs["loss_peak_frequency"] = osc.loss_peak().frequency
    except ValueError:
        pass
    return attrs
