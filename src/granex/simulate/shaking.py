"""From the model to the engine: :func:`shaking_engine`, the attributes of a simulated series
and the shared planning of :mod:`granex.simulate.series` and :mod:`granex.simulate.protocols`.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pandas as pd
import xarray as xr
from numpy.typing import NDArray

from granex import __version__
from granex._validation import check_choice, check_int, check_memory, check_scalar
from granex.errors import FluidRegimeWarning
from granex.simulate.engine import METHODS, Engine, Method, SeedLike

__all__ = ["Model", "shaking_engine"]
# The other plain names here are shared by the modules of this package only.


@runtime_checkable
class Model(Protocol):
    """What the simulator reads of a model, :class:`granex.model.ExtremeEventModel` (simulate
    sits below the model in the core, so it names the members, not the class)."""

    theta_f: float

    def regime(self, a_s: float, f_s: float) -> object: ...
    def sigma(self, a_s: float) -> object: ...
    def threshold(self, a_s: float) -> object: ...
    def tau0(self, f_s: float | None = None) -> object: ...
    def n_fluctuations(self, a_s: float, f_s: float | None = None) -> object: ...
    def log_fracture_probability(self, a_s: float, method: str = "exact",
                                 f_s: float | None = None) -> object: ...


def seed_sequence(seed: SeedLike) -> np.random.SeedSequence:
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if seed is not None:
        # (a bool is an int to Python, but True is no seed: check_int refuses it)
        seed = check_int("seed", seed, 0) if not isinstance(seed, int) or isinstance(
            seed, bool) else seed
        if seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed!r}")
    return np.random.SeedSequence(seed)


def seed_attrs(ss: np.random.SeedSequence) -> dict[str, Any]:
    entropy = ss.entropy
    attrs: dict[str, Any] = {"seed": int(entropy) if 0 <= entropy < 2**63 else str(entropy)}
    if ss.spawn_key:
        attrs["seed_spawn_key"] = np.asarray(ss.spawn_key, dtype=np.int64)
    return attrs


def _attr_value(value: Any) -> Any:
    """A netCDF-friendly attribute (number or str), or None when there is none."""
    if isinstance(value, bool | np.bool_):
        return int(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value)
    if isinstance(value, str):
        return value
    return None


def model_attrs(model: Model) -> dict[str, Any]:
    attrs: dict[str, Any] = {"model": type(model).__name__}
    if not dataclasses.is_dataclass(model):
        return attrs
    for field in dataclasses.fields(model):
        value = getattr(model, field.name)
        simple = _attr_value(value)
        if simple is not None:
            attrs[f"model_{field.name}"] = simple
        elif hasattr(value, "name") and hasattr(value, "params"):  # an evt parent
            attrs[f"model_{field.name}"] = str(value.name)
            for key, par in dict(value.params).items():
                par_value = _attr_value(par)
                if par_value is not None:
                    attrs[f"model_{field.name}_{key}"] = par_value
    return attrs


def _n_samples(duration: float, sample_rate: float) -> int:
    x = duration * sample_rate
    nearest = round(x)
    n = nearest if abs(x - nearest) <= 1e-9 * max(1.0, x) else math.floor(x)
    if n < 1:
        raise ValueError(
            f"duration must cover at least one sample interval (duration * sample_rate >= 1), "
            f"got duration={duration!r} s at sample_rate={sample_rate!r} Hz"
        )
    return int(n)


def shaking_parameters(model: Model, a_s: object, f_s: object, *, sample_interval: float | None,
                       jump: float | None, sensor_noise: float, method: str, ou_cycles: float,
                       fluctuating: bool = True,
                       stacklevel: int = 3) -> tuple[Engine, dict[str, Any]]:
    """The engine and the physical attributes of shaking ``model`` at (a_s, f_s)."""
    if not isinstance(model, Model):
        raise ValueError(f"model must be a granex.model.ExtremeEventModel, got {model!r}")
    a_s = check_scalar("a_s", a_s, minimum=0.0)
    f_s = check_scalar("f_s", f_s, positive=True)
    method = check_choice("method", method, METHODS)
    sensor_noise = check_scalar("sensor_noise", sensor_noise, minimum=0.0)
    ou_cycles = check_scalar("ou_cycles", ou_cycles, minimum=0.0)
    jump = float(model.theta_f) if jump is None else check_scalar("jump", jump, minimum=0.0)
    if sample_interval is None:
        sample_interval = 1.0 / f_s

    regime = str(np.asarray(model.regime(a_s, f_s)).reshape(()))
    if regime == "fluid":
        warnings.warn(
            f"a_s={a_s!r} m at f_s={f_s!r} Hz is in the fluid regime (Gamma > gamma_f): the "
            "extreme-event model does not hold there; simulating with its probabilities anyway",
            FluidRegimeWarning,
            stacklevel=stacklevel,
        )
    sigma = float(model.sigma(a_s))
    # a probability of one may come back as ln p = +0.0 or a rounding above it
    log_p = min(float(model.log_fracture_probability(a_s, f_s=f_s)), 0.0)
    tau0 = float(model.tau0(f_s))
    threshold = float(model.threshold(a_s))
    n_fluct = float(model.n_fluctuations(a_s, f_s))
    n_int = None
    if method == "cycle" and threshold < math.inf:
        n_int = round(n_fluct)
        if n_int < 1 or abs(n_fluct - n_int) > 1e-9 * max(1.0, n_fluct):
            raise ValueError(
                "method 'cycle' needs an integer number of fluctuations per cycle; "
                f"model.n_fluctuations(a_s={a_s!r}, f_s={f_s!r}) = {n_fluct!r}"
            )
    engine = Engine(
        sample_interval=sample_interval,
        attempt_time=tau0,
        log_p=log_p,
        sigma=sigma if fluctuating else 0.0,
        ou_time=ou_cycles / f_s,
        jump=jump,
        sensor_noise=sensor_noise,
        method=method,
        n=n_int,
        threshold=threshold,
        parent=getattr(model, "parent", None),
    )
    with np.errstate(under="ignore"):
        p = float(np.exp(log_p))
    attrs: dict[str, Any] = {
        "a_s": a_s,
        "f_s": f_s,
        "jump": jump,
        "sensor_noise": sensor_noise,
        "ou_cycles": ou_cycles,
        "ou_time": ou_cycles / f_s,
        "method": method,
        "regime": regime,
        "sigma": sigma,
        "threshold": threshold,
        "n_fluctuations": n_fluct,
        "log_fracture_probability": log_p,
        "fracture_probability": p,
        "tau0": tau0,
        "tau_x": engine.tau_x,
        "log_tau_x": engine.log_tau_x,
        "D": engine.diffusion,
    }
    return engine, attrs


def shaking_engine(model: Model, a_s: float, f_s: float, sample_rate: float | None = None, *,
                   jump: float | None = None, sensor_noise: float = 0.0,
                   method: Method = "event", ou_cycles: float = 1.0) -> Engine:
    """The plain-number :class:`Engine` that :func:`vibration` runs for these parameters.

    ``run_engine(shaking_engine(model, a_s, f_s, ...), N, np.random.SeedSequence(seed))``
    gives the values of ``vibration(model, a_s, f_s, N / sample_rate, ..., seed=seed)``.
    Parameters as in :func:`vibration`.
    """
    f_s_value = check_scalar("f_s", f_s, positive=True)
    rate = f_s_value if sample_rate is None else check_scalar("sample_rate", sample_rate,
                                                               positive=True)
    engine, _ = shaking_parameters(model, a_s, f_s, sample_interval=1.0 / rate, jump=jump,
                                   sensor_noise=sensor_noise, method=method, ou_cycles=ou_cycles)
    return engine


def common_attrs() -> dict[str, Any]:
    return {"units": "rad", "long_name": "oscillator angle", "granex_version": __version__}


@dataclass(frozen=True)
class SeriesPlan:
    engine: Engine
    n_samples: int
    sample_rate: float
    seed: np.random.SeedSequence
    attrs: dict[str, Any]


def make_plan(model, a_s, f_s, duration, sample_rate, jump, sensor_noise, seed, method,
              ou_cycles, theta0) -> SeriesPlan:
    duration = check_scalar("duration", duration, positive=True)
    f_s_value = check_scalar("f_s", f_s, positive=True)
    rate = f_s_value if sample_rate is None else check_scalar("sample_rate", sample_rate,
                                                               positive=True)
    theta0 = check_scalar("theta0", theta0)
    n = _n_samples(duration, rate)
    engine, attrs = shaking_parameters(model, a_s, f_s, sample_interval=1.0 / rate,
                                       jump=jump, sensor_noise=sensor_noise, method=method,
                                       ou_cycles=ou_cycles, stacklevel=4)
    ss = seed_sequence(seed)
    attrs = {
        **common_attrs(),
        **attrs,
        "duration": n / rate,
        "requested_duration": duration,
        "sample_rate": rate,
        "n_samples": n,
        "theta0": theta0,
        **seed_attrs(ss),
        **model_attrs(model),
    }
    return SeriesPlan(engine, n, rate, ss, attrs)


def time_axis(start: int, stop: int, sample_rate: float,
              offset: float = 0.0) -> NDArray[np.float64]:
    t = np.arange(start, stop, dtype=np.float64)
    t /= sample_rate
    if offset:
        t += offset
    return t


def theta_array(theta: NDArray, time: NDArray, attrs: dict[str, Any]) -> xr.DataArray:
    # Built from a PandasIndex: a plain coordinate would be copied twice by xarray.
    # assign_coords of a PandasIndex shares the time array; the constructor would copy it.
    index = xr.indexes.PandasIndex(pd.Index(time, copy=False), "time")
    da = xr.DataArray(theta, dims=("time",), name="theta", attrs=attrs)
    da = da.assign_coords(xr.Coordinates.from_xindex(index))
    da["time"].attrs.update(units="s", long_name="time")
    return da


PARAMETERS_DOC = """model : granex.model.ExtremeEventModel
        The material.
    a_s : float
        Shaking amplitude [m], >= 0.
    f_s : float
        Shaking frequency [Hz], > 0.
    duration : float
        Length of the series [s], > 0; it holds ``N = duration * sample_rate`` samples (rounded
        down, at least one).
    sample_rate : float, optional
        Samples per second [Hz], > 0; default ``f_s`` (stroboscopic, one sample per cycle).
    jump : float, optional
        Rms of the Gaussian jump of the configuration angle at a fracture [rad]; default the
        model's ``theta_f``.
    sensor_noise : float
        Rms of the white sensor noise [rad], >= 0.
    seed : int or numpy.random.SeedSequence or None
        Seed; the same seed gives the same series on any machine and for any chunking.
    method : {"event", "cycle"}
        "event": geometric waiting times, O(samples + events). "cycle": the n fluctuations of
        every cycle drawn explicitly, O(cycles * n) (reference).
    chunk_size : int, optional
        Generate the series in chunks of this many samples (bounds the temporary memory; the
        result does not depend on it).
    ou_cycles : float
        Relaxation time of the fluctuation inside a configuration, in cycles (>= 0).
    theta0 : float
        Initial configuration angle [rad]."""


def check_fits_in_memory(plan: SeriesPlan) -> None:
    """Fail before drawing any event when theta and its time axis (8 bytes per sample each:
    the peak of :func:`vibration`, 16.2 bytes per sample measured with /usr/bin/time on 2e7
    samples) would take more than 80 % of the available memory
    (:func:`granex._validation.check_memory`, the guard of every caller: the API, the sweep
    kind, ``granex simulate``), or cannot be allocated at all."""
    n = plan.n_samples
    what = (f"duration={plan.attrs['requested_duration']!r} s at sample_rate="
            f"{plan.sample_rate!r} Hz is {n} samples (16 bytes each for theta and its time "
            "axis)")
    fix = ("shorten the duration, lower the sample rate, or stream the series with "
           "iter_vibration")
    check_memory(16.0 * n, what, fix)
    try:
        np.empty(2 * n)
    except (MemoryError, ValueError):  # ValueError: "Maximum allowed dimension exceeded"
        raise ValueError(f"{what}: {16 * n / 1e9:.3g} GB, more than this machine can "
                         f"allocate: {fix}") from None
