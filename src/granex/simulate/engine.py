"""The model-free event engine: plain numbers in (fracture probability per attempt, sigma,
attempt time, ...), arrays out; :mod:`granex.simulate.shaking` builds one from a model.

The engine sums three independent parts, theta = c + y + e: the piecewise-constant
configuration angle ``c`` (a Gaussian jump at every fracture), the Ornstein-Uhlenbeck plastic
fluctuation ``y`` sampled exactly at the sample times, and white sensor noise ``e``. Fracture
attempts come from one of two sources: geometric waiting times drawn in logs
(``method="event"``, O(samples + events)), or the ``n`` fluctuations of every attempt drawn from
the parent law (``method="cycle"``, O(attempts * n), the reference). The seed spawns four
streams (fracture times, jumps, OU, sensor noise), each consumed in blocks independent of the
chunking, so the series does not depend on ``chunk_size``. See :mod:`granex.simulate` for the
physics and the ground truth.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.signal import lfilter

from granex._validation import check_choice, check_int, check_scalar
from granex.evt import log1mexp

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "METHODS",
    "Engine",
    "EngineChunk",
    "EngineResult",
    "EngineState",
    "Method",
    "SeedLike",
    "iter_engine",
    "run_engine",
]

Method = Literal["event", "cycle"]
METHODS: tuple[str, ...] = ("event", "cycle")

SeedLike = int | np.random.SeedSequence | None

# Largest attempt index handled exactly: attempt counts are summed in float64.
_MAX_ATTEMPTS = 2.0**53
# Waiting times are drawn in blocks of at most this many, whatever the chunking.
_EVENT_BLOCK = 65536
# The cycle method draws about this many fluctuations per block.
_CYCLE_BLOCK_DRAWS = 2**20
# How the configuration is added to a chunk of m samples holding e fractures (all three ways
# do the same additions): slice by slice for e <= _SLICE_EVENTS, np.repeat for
# e <= m / _REPEAT_RATIO (its cost per segment is some 20 times its cost per sample), else
# by counting the fractures seen by every sample.
_SLICE_EVENTS = 32
_REPEAT_RATIO = 25
DEFAULT_CHUNK_SIZE = 2**20


@dataclass(frozen=True)
class Engine:
    """One stationary stretch of shaking, in plain numbers (no model).

    Parameters
    ----------
    sample_interval : float
        Time between samples [s], > 0.
    attempt_time : float
        Duration ``tau0`` of one fracture attempt (one cycle) [s], > 0.
    log_p : float
        Natural log of the fracture probability per attempt, <= 0; ``-inf`` means no fracture.
        Used by the event method.
    sigma : float
        Stationary rms of the OU fluctuation inside a configuration [rad], >= 0.
    ou_time : float
        Relaxation time of the OU fluctuation [s], >= 0 (0: white fluctuations).
    jump : float
        Rms of the Gaussian jump of the configuration angle at a fracture [rad], >= 0.
    sensor_noise : float
        Rms of the white sensor noise [rad], >= 0.
    method : {"event", "cycle"}
        How fracture times are drawn (see the module docstring).
    n : int, optional
        Fluctuations per attempt (method "cycle").
    threshold : float
        Standardised fracture threshold ``x_f`` (method "cycle"); ``inf``: no fracture.
    parent : granex.evt.Parent, optional
        Law of the standardised fluctuations (method "cycle"); needs ``rvs(size, rng)``.
    """

    sample_interval: float
    attempt_time: float
    log_p: float
    sigma: float
    ou_time: float
    jump: float
    sensor_noise: float = 0.0
    method: Method = "event"
    n: int | None = None
    threshold: float = math.inf
    parent: Any = None

    def __post_init__(self) -> None:
        check_scalar("sample_interval", self.sample_interval, positive=True)
        check_scalar("attempt_time", self.attempt_time, positive=True)
        log_p = float(self.log_p)
        if math.isnan(log_p) or log_p > 0 or log_p == math.inf:
            raise ValueError(f"log_p must be <= 0 (a log probability), got {self.log_p!r}")
        check_scalar("sigma", self.sigma, minimum=0.0)
        check_scalar("ou_time", self.ou_time, minimum=0.0)
        check_scalar("jump", self.jump, minimum=0.0)
        check_scalar("sensor_noise", self.sensor_noise, minimum=0.0)
        check_choice("method", self.method, METHODS)
        if self.method == "cycle":
            if math.isnan(float(self.threshold)):
                raise ValueError("threshold must not be NaN")
            if self.threshold < math.inf:
                try:
                    check_int("n", self.n, 1)
                except ValueError:
                    raise ValueError(
                        f"n must be a positive integer for method 'cycle', got {self.n!r}"
                    ) from None
                if self.parent is None or not hasattr(self.parent, "rvs"):
                    raise ValueError("parent must be a granex.evt parent (with rvs) for 'cycle'")

    @property
    def attempts_per_sample(self) -> float:
        """Number of attempts (cycles) between two samples."""
        return self.sample_interval / self.attempt_time

    @property
    def ou_decay(self) -> float:
        """OU decay factor ``exp(-sample_interval / ou_time)`` over one sample interval."""
        if self.ou_time == 0:
            return 0.0
        return math.exp(-self.sample_interval / self.ou_time)

    @property
    def log_tau_x(self) -> float:
        """ln of the mean time between fractures, ``ln(tau0) - ln p`` [ln s]; +inf if p = 0."""
        return math.log(self.attempt_time) - float(self.log_p)

    @property
    def tau_x(self) -> float:
        """Mean time between fractures ``tau0 / p`` [s]; +inf if p = 0."""
        log_tau = self.log_tau_x
        return math.inf if log_tau > 709.0 else math.exp(log_tau)

    @property
    def diffusion(self) -> float:
        """Low-frequency diffusion coefficient ``D = jump^2 / (2 tau_x)`` [rad^2/s]."""
        if self.jump == 0:
            return 0.0
        log_d = 2.0 * math.log(self.jump) - math.log(2.0) - self.log_tau_x
        return 0.0 if log_d < -745.0 else math.exp(log_d)


@dataclass(frozen=True)
class EngineState:
    """State carried from one chunk (or one protocol step) to the next.

    Attributes
    ----------
    configuration : float
        Configuration angle ``c`` after every fracture so far [rad].
    ou : float
        Last OU deviation ``y`` [rad] (0 when there is no fluctuation).
    """

    configuration: float
    ou: float


@dataclass(frozen=True)
class EngineChunk:
    """Samples ``start .. start + len(theta) - 1`` of a series and the fractures they first see.

    Attributes
    ----------
    start : int
        Index of the first sample of the chunk.
    theta : ndarray, shape (m,)
        Angle [rad].
    fracture_attempt : ndarray of int64, shape (e,)
        Attempt index ``j >= 1`` of each fracture (it happens at ``j * attempt_time`` s).
    fracture_sample : ndarray of int64, shape (e,)
        First sample that sees each fracture (``n_samples`` for one after the last sample).
    fracture_jump : ndarray, shape (e,)
        Jump of the configuration angle at each fracture [rad].
    state : EngineState
        State after this chunk (after the trailing fractures, for the last chunk).
    """

    start: int
    theta: NDArray[np.float64]
    fracture_attempt: NDArray[np.int64]
    fracture_sample: NDArray[np.int64]
    fracture_jump: NDArray[np.float64]
    state: EngineState


@dataclass(frozen=True)
class EngineResult:
    """A whole series from :func:`run_engine` (fields as in :class:`EngineChunk`)."""

    theta: NDArray[np.float64]
    fracture_attempt: NDArray[np.int64]
    fracture_sample: NDArray[np.int64]
    fracture_jump: NDArray[np.float64]
    state: EngineState


class _GeometricSource:
    """Fracture attempts by geometric waiting times, drawn in fixed blocks."""

    def __init__(self, log_p: float, end: int, rng_events, rng_jumps, jump: float) -> None:
        self.end = end
        self.rng_events = rng_events
        self.rng_jumps = rng_jumps
        self.jump = jump
        self.log1m = float(log1mexp(-log_p))  # ln(1 - p)
        self.pos = 0.0
        # A chunk-independent block size: a little more than the expected number of events.
        expected = end * math.exp(log_p) if log_p > -745.0 else 0.0
        self.block = int(min(_EVENT_BLOCK, max(16.0, 1.05 * expected + 5.0 * math.sqrt(expected))))
        self.done = log_p == -math.inf or self.log1m == 0.0 or end <= 0

    def draw(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        # Inverse transform in logs: with E = -ln U standard exponential,
        # k = ceil(E / -ln(1 - p)) has P[k > m] = (1 - p)^m exactly, even for p = 1e-300.
        exp_draws = self.rng_events.standard_exponential(self.block)
        jumps = self.rng_jumps.standard_normal(self.block)
        with np.errstate(over="ignore"):
            if self.log1m == -math.inf:  # p = 1: a fracture every attempt
                wait = np.ones(self.block)
            else:
                wait = np.maximum(np.ceil(exp_draws / -self.log1m), 1.0)
            cum = self.pos + np.cumsum(wait)
        keep = int(np.searchsorted(cum, self.end, side="right"))
        if keep < self.block:
            self.done = True
        else:
            self.pos = float(cum[-1])
        return cum[:keep].astype(np.int64), jumps[:keep] * self.jump


class _CycleSource:
    """Fracture attempts by drawing the n fluctuations of every attempt, in fixed blocks."""

    def __init__(self, n: int, threshold: float, parent, end: int, rng_events, rng_jumps,
                 jump: float) -> None:
        self.n = int(n) if n is not None else 0
        self.threshold = float(threshold)
        self.parent = parent
        self.end = end
        self.rng_events = rng_events
        self.rng_jumps = rng_jumps
        self.jump = jump
        self.pos = 0
        self.block = max(1, _CYCLE_BLOCK_DRAWS // max(self.n, 1))
        self.done = self.threshold == math.inf or end <= 0

    def draw(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        m = min(self.block, self.end - self.pos)
        if self.n <= _CYCLE_BLOCK_DRAWS:
            x = np.asarray(self.parent.rvs(m * self.n, self.rng_events), dtype=np.float64)
            largest = x.reshape(m, self.n).max(axis=1)
        else:  # one attempt (m = 1) drawn in pieces, to bound the memory
            largest = np.array([-np.inf])
            for start in range(0, self.n, _CYCLE_BLOCK_DRAWS):
                size = min(_CYCLE_BLOCK_DRAWS, self.n - start)
                piece = np.asarray(self.parent.rvs(size, self.rng_events), dtype=np.float64)
                largest[0] = max(largest[0], float(piece.max()))
        hit = np.flatnonzero(largest > self.threshold)
        attempts = (self.pos + 1 + hit).astype(np.int64)
        jumps = self.rng_jumps.standard_normal(hit.size) * self.jump
        self.pos += m
        if self.pos >= self.end:
            self.done = True
        return attempts, jumps


class _Buffered:
    """Hands out the fractures of a source up to a given attempt, keeping the rest."""

    def __init__(self, source) -> None:
        self.source = source
        self.attempts = np.empty(0, dtype=np.int64)
        self.jumps = np.empty(0, dtype=np.float64)

    def take(self, upto: int) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        parts_a, parts_j = [self.attempts], [self.jumps]
        last = int(self.attempts[-1]) if self.attempts.size else -1
        while not self.source.done and last <= upto:
            a, j = self.source.draw()
            if a.size:
                parts_a.append(a)
                parts_j.append(j)
                last = int(a[-1])
        attempts = np.concatenate(parts_a) if len(parts_a) > 1 else self.attempts
        jumps = np.concatenate(parts_j) if len(parts_j) > 1 else self.jumps
        cut = int(np.searchsorted(attempts, upto, side="right"))
        self.attempts, self.jumps = attempts[cut:], jumps[cut:]
        return attempts[:cut], jumps[:cut]


def _spawn_streams(seed: SeedLike) -> list[np.random.Generator]:
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return [np.random.default_rng(child) for child in ss.spawn(4)]


def iter_engine(engine: Engine, n_samples: int, seed: SeedLike = None, *, theta0: float = 0.0,
                ou_state: float | None = None,
                chunk_size: int = DEFAULT_CHUNK_SIZE) -> Iterator[EngineChunk]:
    """Generate a series of ``n_samples`` samples chunk by chunk.

    Parameters
    ----------
    engine : Engine
        The plain-number description of the shaking.
    n_samples : int
        Number of samples N >= 1 (sample k at ``k * engine.sample_interval``).
    seed : int or numpy.random.SeedSequence or None
        Seed of the four random streams (spawned from ``SeedSequence(seed)``).
    theta0 : float
        Initial configuration angle [rad].
    ou_state : float, optional
        OU deviation just before sample 0 [rad] (carried over from a previous stretch). ``None``
        starts from the stationary law.
    chunk_size : int
        Samples per chunk (the last one may be shorter). The chunks do not depend on it except
        for where they are cut.

    Returns
    -------
    iterator of EngineChunk
        Consecutive chunks; their concatenation is independent of ``chunk_size``. The inputs
        are checked at the call, before the first chunk is asked for.
    """
    n_samples = check_int("n_samples", n_samples, 1)
    chunk_size = check_int("chunk_size", chunk_size, 1)
    theta0 = check_scalar("theta0", theta0)
    if ou_state is not None:
        ou_state = check_scalar("ou_state", ou_state)
    if not isinstance(engine, Engine):
        raise ValueError("engine must be a granex.simulate.engine.Engine, "
                         f"got {type(engine).__name__}")
    end_f = engine.attempts_per_sample * n_samples
    if end_f >= _MAX_ATTEMPTS:
        raise ValueError(
            f"duration too long: {end_f:.3g} attempts exceed 2**53; use a longer attempt time "
            "or split the series"
        )
    return _generate(engine, n_samples, seed, theta0, ou_state, chunk_size)


class _Clock:
    """Attempts completed by sample k: floor(k q), q attempts per sample.

    A whole number of attempts per sample (stroboscopic) or of samples per attempt is handled
    in integers, so that a ratio like 0.01 s / 0.05 s = 0.19999999999999998 does not shift a
    fracture by one sample; otherwise an attempt ending within 1e-12 (relative) of a sample
    time counts as seen by that sample.
    """

    def __init__(self, q: float):
        self.q = q
        self.q_int = round(q)
        self.integer_q = self.q_int >= 1 and abs(q - self.q_int) <= 1e-9 * q
        self.r_int = round(1.0 / q)
        self.integer_r = (not self.integer_q and self.r_int >= 2
                          and abs(1.0 / q - self.r_int) <= 1e-9 / q)

    def attempts_seen(self, k: NDArray[np.float64] | float):
        kf = np.asarray(k, dtype=np.float64)
        if self.integer_q:
            return kf * self.q_int
        if self.integer_r:
            return np.floor_divide(kf, self.r_int)
        x = kf * self.q
        return np.floor(x * (1.0 + 1e-12) + 1e-12)

    def first_seen(self, attempts: NDArray[np.int64], k0: int, k1: int) -> NDArray[np.int64]:
        """The first sample in [k0, k1) that has seen each attempt: the least k with
        attempts_seen(k) >= a, in integers where the clock is, else from the inverse of k q,
        moved by whole samples until exact (attempts_seen is monotone), O(attempts) rather
        than a pass over the samples."""
        if not attempts.size:
            return np.empty(0, dtype=np.int64)
        if self.integer_q:
            return attempts if self.q_int == 1 else -(-attempts // self.q_int)
        if self.integer_r:
            return attempts * self.r_int
        a = attempts.astype(np.float64)
        k = np.ceil((a - 1e-12) / (self.q * (1.0 + 1e-12)))
        for _ in range(4):
            back = self.attempts_seen(k - 1.0) >= a
            fwd = self.attempts_seen(k) < a
            if not (back.any() or fwd.any()):
                return np.clip(k, k0, k1).astype(np.int64)
            k = k - back + fwd
        seen = self.attempts_seen(np.arange(k0, k1, dtype=np.float64))  # never needed so far
        return k0 + np.searchsorted(seen, attempts, side="left")


def _fold(theta: NDArray, config: float, jumps: NDArray, first: NDArray, k0: int) -> float:
    """Add to ``theta`` (one chunk, from sample k0) the configuration each sample has seen,
    starting from ``config``; the configuration after the chunk's fractures."""
    m = theta.size
    # values[i]: the configuration after the first i fractures of the chunk, folded one
    # jump at a time so that the sums do not depend on where chunks are cut.
    values = np.cumsum(np.concatenate(([config], jumps)))
    if first.size == 0:
        theta += config
    elif first.size <= _SLICE_EVENTS:
        bounds = np.concatenate(([0], first - k0, [m]))
        for i, value in enumerate(values):
            theta[bounds[i]:bounds[i + 1]] += value
    elif first.size * _REPEAT_RATIO <= m:  # few segments: repeat is one pass
        theta += np.repeat(values, np.diff(np.concatenate(([0], first - k0, [m]))))
    else:  # dense fractures: per-segment cost of repeat would dominate
        seen_events = np.bincount(first - k0, minlength=m)
        np.cumsum(seen_events, out=seen_events)
        theta += values[seen_events]
        del seen_events
    return float(values[-1])


def _generate(engine: Engine, n_samples: int, seed: SeedLike, theta0: float,
              ou_state: float | None, chunk_size: int) -> Iterator[EngineChunk]:
    rng_events, rng_jumps, rng_ou, rng_noise = _spawn_streams(seed)
    clock = _Clock(engine.attempts_per_sample)
    end = int(clock.attempts_seen(float(n_samples)))
    if engine.method == "event":
        source = _GeometricSource(engine.log_p, end, rng_events, rng_jumps, engine.jump)
    else:
        source = _CycleSource(engine.n, engine.threshold, engine.parent, end, rng_events,
                              rng_jumps, engine.jump)
    events = _Buffered(source)

    a = engine.ou_decay
    sigma = engine.sigma
    has_ou = sigma > 0 or (ou_state is not None and ou_state != 0.0)
    b = sigma * math.sqrt(-math.expm1(-2.0 * engine.sample_interval / engine.ou_time)) if (
        engine.ou_time > 0) else sigma
    if has_ou:
        y_prev = sigma * float(rng_ou.standard_normal()) if ou_state is None else ou_state
        zi = np.array([a * y_prev])
    last_ou = 0.0 if ou_state is None or not has_ou else ou_state
    config = theta0

    for k0 in range(0, n_samples, chunk_size):
        k1 = min(n_samples, k0 + chunk_size)
        m = k1 - k0
        attempts, jumps = events.take(int(clock.attempts_seen(float(k1 - 1))))
        first = clock.first_seen(attempts, k0, k1)

        if has_ou:
            if sigma > 0:
                z = rng_ou.standard_normal(m)
            else:  # no new fluctuation: a carried-over deviation relaxes deterministically
                z = np.zeros(m)
            theta, zi = lfilter([b], [1.0, -a], z, zi=zi)
            del z
            last_ou = float(theta[-1])
        else:
            theta = np.zeros(m)

        config = _fold(theta, config, jumps, first, k0)

        if engine.sensor_noise > 0:
            noise = rng_noise.standard_normal(m)
            noise *= engine.sensor_noise
            theta += noise
            del noise

        if k1 == n_samples:  # fractures after the last sample but within the duration
            tail_a, tail_j = events.take(end)
            if tail_a.size:
                config = float(np.cumsum(np.concatenate(([config], tail_j)))[-1])
                attempts = np.concatenate((attempts, tail_a))
                jumps = np.concatenate((jumps, tail_j))
                first = np.concatenate((first, np.full(tail_a.size, n_samples, dtype=np.int64)))
        yield EngineChunk(
            start=k0,
            theta=theta,
            fracture_attempt=attempts.astype(np.int64, copy=False),
            fracture_sample=np.asarray(first, dtype=np.int64),
            fracture_jump=jumps,
            state=EngineState(configuration=config, ou=last_ou),
        )
        del theta  # hold no chunk while the next one is drawn


def run_engine(engine: Engine, n_samples: int, seed: SeedLike = None, *, theta0: float = 0.0,
               ou_state: float | None = None, chunk_size: int | None = None,
               progress: Callable[[int, int], None] | None = None) -> EngineResult:
    """The whole series of :func:`iter_engine` in one array.

    ``chunk_size`` (default: the whole series at once) bounds the temporary memory; the result
    does not depend on it. ``progress(done, n_samples)`` is called after each chunk (its
    default chunk size is then :data:`DEFAULT_CHUNK_SIZE`, so that it is called as it goes).
    """
    n_samples = check_int("n_samples", n_samples, 1)
    if chunk_size is not None:
        chunk_size = check_int("chunk_size", chunk_size, 1)
    elif progress is not None:
        chunk_size = DEFAULT_CHUNK_SIZE
    if chunk_size is None or chunk_size >= n_samples:
        (only,) = iter_engine(engine, n_samples, seed, theta0=theta0, ou_state=ou_state,
                              chunk_size=n_samples)
        if progress is not None:
            progress(n_samples, n_samples)
        return EngineResult(only.theta, only.fracture_attempt, only.fracture_sample,
                            only.fracture_jump, only.state)
    theta = np.empty(n_samples)
    attempts, samples, jumps = [], [], []
    state = None
    for c in iter_engine(engine, n_samples, seed, theta0=theta0, ou_state=ou_state,
                         chunk_size=chunk_size):
        theta[c.start:c.start + c.theta.size] = c.theta
        attempts.append(c.fracture_attempt)
        samples.append(c.fracture_sample)
        jumps.append(c.fracture_jump)
        state = c.state
        if progress is not None:
            progress(c.start + c.theta.size, n_samples)
    return EngineResult(theta, np.concatenate(attempts), np.concatenate(samples),
                        np.concatenate(jumps), state)


# --------------------------------------------------------------------------------------------
