"""Tapping and shaking protocols: :func:`tapping`, :func:`annealing_schedule`, :func:`protocol`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import xarray as xr

from granex._validation import check_choice, check_int, check_scalar
from granex.simulate.engine import Method, SeedLike, run_engine
from granex.simulate.shaking import (
    Model,
    common_attrs,
    make_plan,
    model_attrs,
    seed_attrs,
    seed_sequence,
    shaking_parameters,
    theta_array,
    time_axis,
)

__all__ = ["annealing_schedule", "protocol", "tapping"]


def tapping(model: Model, a_s: float, f_s: float, n_taps: int, *, cycles_per_tap: int = 1,
            jump: float | None = None, sensor_noise: float = 0.0, seed: SeedLike = None,
            method: Method = "event", theta0: float = 0.0) -> xr.DataArray:
    """The static angle after each of ``n_taps`` taps.

    A tap is a burst of ``cycles_per_tap`` shaking cycles at (a_s, f_s) (one cycle by default),
    after which the medium is at rest and the angle is read: the plastic fluctuation has died
    out, so the reading is the configuration angle plus sensor noise. Each cycle of a tap
    fractures the configuration with the model's probability per attempt (for a fixed attempt
    time, a tap holds ``cycles_per_tap / (f_s * tau0)`` attempts).

    Parameters
    ----------
    model : granex.model.ExtremeEventModel
        The material.
    a_s, f_s : float
        Amplitude [m] (>= 0) and frequency [Hz] (> 0) of the taps.
    n_taps : int
        Number of taps, >= 1.
    cycles_per_tap : int
        Shaking cycles per tap, >= 1.
    jump, sensor_noise, seed, method, theta0
        As in :func:`vibration`.

    Returns
    -------
    xarray.DataArray
        ``theta`` [rad] of shape (n_taps,), dimension ``tap`` with coordinate ``tap`` = 1..n_taps
        and ``shaking_time`` [s] (cumulative shaking time after each tap). ``attrs``: the
        parameters and model quantities of :func:`vibration` (no OU), ``cycles_per_tap``,
        ``n_fractures``, ``fracture_tap`` (int array: the tap at which each fracture happened)
        and ``fracture_jump`` [rad].
    """
    n_taps = check_int("n_taps", n_taps, 1)
    cycles_per_tap = check_int("cycles_per_tap", cycles_per_tap, 1)
    theta0 = check_scalar("theta0", theta0)
    f_s_value = check_scalar("f_s", f_s, positive=True)
    tap_time = cycles_per_tap / f_s_value
    engine, attrs = shaking_parameters(model, a_s, f_s, sample_interval=tap_time, jump=jump,
                                       sensor_noise=sensor_noise, method=method, ou_cycles=0.0,
                                       fluctuating=False)
    ss = seed_sequence(seed)
    # Engine sample k sees the fractures of taps 1..k; sample 0 (before any tap) is dropped.
    result = run_engine(engine, n_taps + 1, ss, theta0=theta0)
    within = result.fracture_sample <= n_taps
    for key in ("ou_cycles", "ou_time", "sigma"):
        attrs.pop(key)
    attrs = {
        **common_attrs(),
        **attrs,
        "plastic_sigma": float(model.sigma(attrs["a_s"])),
        "n_taps": n_taps,
        "cycles_per_tap": cycles_per_tap,
        "theta0": theta0,
        "n_fractures": int(within.sum()),
        "fracture_tap": result.fracture_sample[within],
        "fracture_jump": result.fracture_jump[within],
        **seed_attrs(ss),
        **model_attrs(model),
    }
    taps = np.arange(1, n_taps + 1)
    coords = {
        "tap": xr.Variable(("tap",), taps, attrs={"long_name": "tap number"}),
        "shaking_time": xr.Variable(("tap",), taps * tap_time,
                                    attrs={"units": "s", "long_name": "cumulative shaking time"}),
    }
    return xr.DataArray(result.theta[1:], dims=("tap",), coords=coords, name="theta",
                        attrs=attrs)


def annealing_schedule(a_start: float, a_end: float, n_steps: int, f_s: float,
                       step_duration: float, *,
                       spacing: Literal["geometric", "linear"] = "geometric",
                       ) -> list[tuple[float, float, float]]:
    """The annealing preparation: strong shaking, then the amplitude lowered step by step.

    Parameters
    ----------
    a_start, a_end : float
        First and last amplitude [m], > 0.
    n_steps : int
        Number of steps, >= 1 (1: ``a_start`` only).
    f_s : float
        Shaking frequency of every step [Hz], > 0.
    step_duration : float
        Duration of every step [s], > 0.
    spacing : {"geometric", "linear"}
        How the amplitudes are spaced.

    Returns
    -------
    list of (a_s, f_s, duration)
        A schedule for :func:`protocol`.
    """
    a_start = check_scalar("a_start", a_start, positive=True)
    a_end = check_scalar("a_end", a_end, positive=True)
    n_steps = check_int("n_steps", n_steps, 1)
    f_s = check_scalar("f_s", f_s, positive=True)
    step_duration = check_scalar("step_duration", step_duration, positive=True)
    check_choice("spacing", spacing, ("geometric", "linear"))
    space = np.geomspace if spacing == "geometric" else np.linspace
    return [(float(a), f_s, step_duration) for a in space(a_start, a_end, n_steps)]


def _check_schedule(schedule: object) -> list[tuple[float, float, float]]:
    try:
        steps = [tuple(step) for step in schedule]  # type: ignore[union-attr]
    except TypeError as exc:
        raise ValueError(f"schedule must be a sequence of (a_s, f_s, duration), got "
                         f"{schedule!r}") from exc
    if not steps:
        raise ValueError("schedule must hold at least one (a_s, f_s, duration) step")
    for i, step in enumerate(steps):
        if len(step) != 3:
            raise ValueError(f"schedule[{i}] must be (a_s, f_s, duration), got {step!r}")
    return steps


def protocol(model: Model, schedule: Sequence[tuple[float, float, float]], *,
             sample_rate: float | None = None, jump: float | None = None,
             sensor_noise: float = 0.0, seed: SeedLike = None, method: Method = "event",
             ou_cycles: float = 1.0, theta0: float = 0.0,
             chunk_size: int | None = None) -> xr.DataArray:
    """theta(t) through a schedule of shaking steps, the state carried from step to step.

    Each step ``(a_s, f_s, duration)`` is simulated as in :func:`vibration`, starting from the
    configuration angle and OU deviation where the previous step left them (the geometric law
    is memoryless, so waiting times restart at a step boundary with the new probability).
    Step s starts at the time its predecessor ended; its samples lie at ``T_s + k /
    sample_rate``. Every step draws from its own child of ``SeedSequence(seed)``.

    Parameters
    ----------
    model : granex.model.ExtremeEventModel
        The material.
    schedule : sequence of (a_s, f_s, duration)
        Amplitude [m], frequency [Hz] and duration [s] of every step, e.g.
        :func:`annealing_schedule`.
    sample_rate : float, optional
        One sample rate for every step [Hz]; default each step's ``f_s`` (stroboscopic).
    jump, sensor_noise, seed, method, ou_cycles, theta0, chunk_size
        As in :func:`vibration`.

    Returns
    -------
    xarray.DataArray
        ``theta`` [rad] on dimension ``time`` (coordinate ``time`` [s]), with a coordinate
        ``step`` (the index of the step each sample belongs to). ``attrs``: the common
        parameters, per-step arrays ``step_a_s``, ``step_f_s``, ``step_duration``,
        ``step_sample_rate``, ``step_start_time``, ``step_sigma``,
        ``step_fracture_probability``, ``step_tau_x``, ``step_D``, ``step_n_fractures``,
        ``step_regime`` (comma-separated), and ``n_fractures``, ``fracture_time`` [s],
        ``fracture_step``.
    """
    steps = _check_schedule(schedule)
    theta0 = check_scalar("theta0", theta0)
    ss = seed_sequence(seed)
    children = ss.spawn(len(steps))
    thetas, times, step_index = [], [], []
    fracture_time, fracture_step = [], []
    rows: dict[str, list[Any]] = {key: [] for key in (
        "a_s", "f_s", "duration", "sample_rate", "start_time", "sigma", "fracture_probability",
        "tau_x", "D", "n_fractures", "regime")}
    start = 0.0
    config, ou = theta0, None
    for i, (a_s, f_s, duration) in enumerate(steps):
        try:
            plan = make_plan(model, a_s, f_s, duration, sample_rate, jump, sensor_noise,
                             children[i], method, ou_cycles, config)
        except ValueError as exc:
            raise ValueError(f"schedule[{i}]: {exc}") from exc
        result = run_engine(plan.engine, plan.n_samples, plan.seed, theta0=config,
                            ou_state=ou, chunk_size=chunk_size)
        thetas.append(result.theta)
        times.append(time_axis(0, plan.n_samples, plan.sample_rate, offset=start))
        step_index.append(np.full(plan.n_samples, i, dtype=np.int64))
        fracture_time.append(start + result.fracture_attempt * plan.engine.attempt_time)
        fracture_step.append(np.full(result.fracture_attempt.size, i, dtype=np.int64))
        for key in ("a_s", "f_s", "duration", "sample_rate", "sigma", "fracture_probability",
                    "tau_x", "D", "regime"):
            rows[key].append(plan.attrs[key])
        rows["start_time"].append(start)
        rows["n_fractures"].append(int(result.fracture_attempt.size))
        config, ou = result.state.configuration, result.state.ou
        start += plan.n_samples / plan.sample_rate

    common = plan.attrs  # the last step's; these four are the same for every step
    attrs: dict[str, Any] = {
        **common_attrs(),
        "method": common["method"],
        "jump": common["jump"],
        "sensor_noise": common["sensor_noise"],
        "ou_cycles": common["ou_cycles"],
        "theta0": theta0,
        "n_steps": len(steps),
        **{f"step_{key}": np.asarray(values) for key, values in rows.items()
           if key != "regime"},
        "step_regime": ",".join(rows["regime"]),
        "n_fractures": int(sum(rows["n_fractures"])),
        "fracture_time": np.concatenate(fracture_time),
        "fracture_step": np.concatenate(fracture_step),
        "final_configuration": config,
        **seed_attrs(ss),
        **model_attrs(model),
    }
    da = theta_array(np.concatenate(thetas), np.concatenate(times), attrs)
    return da.assign_coords(step=("time", np.concatenate(step_index)))

