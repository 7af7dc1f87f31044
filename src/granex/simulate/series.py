"""Synthetic series of the oscillator: :func:`vibration`, :func:`vibration_dataset` and
:func:`iter_vibration` (chunk by chunk, bit for bit the same series).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import xarray as xr

from granex._validation import check_int
from granex.simulate.engine import DEFAULT_CHUNK_SIZE, Method, SeedLike, iter_engine, run_engine
from granex.simulate.shaking import (
    PARAMETERS_DOC,
    Model,
    check_fits_in_memory,
    make_plan,
    theta_array,
    time_axis,
)

__all__ = ["iter_vibration", "vibration", "vibration_dataset"]

#: ``progress(samples done, samples in all)``, called as the series is made (a progress bar)
Progress = Callable[[int, int], None]


def vibration(model: Model, a_s: float, f_s: float, duration: float,
              sample_rate: float | None = None, *, jump: float | None = None,
              sensor_noise: float = 0.0, seed: SeedLike = None, method: Method = "event",
              chunk_size: int | None = None, ou_cycles: float = 1.0,
              theta0: float = 0.0, progress: Progress | None = None) -> xr.DataArray:
    """Synthetic theta(t) of the oscillator in a medium shaken at (a_s, f_s).

    Parameters
    ----------
    {params}

    Returns
    -------
    xarray.DataArray
        ``theta`` [rad] of shape (N,), dimension ``time`` with coordinate ``time`` [s]
        (``k / sample_rate``). ``attrs``: every parameter (``a_s``, ``f_s``, ``duration`` (the
        simulated ``N / sample_rate``), ``sample_rate``, ``jump``, ``sensor_noise``,
        ``ou_cycles``, ``ou_time`` [s], ``theta0``, ``method``, ``seed``: the entropy of the
        SeedSequence used, with ``seed_spawn_key`` when it was a spawned child, so that
        ``SeedSequence(seed, spawn_key=seed_spawn_key)`` reproduces the series), the model's
        fields (``model_*``), the regime, ``sigma`` [rad], ``threshold``,
        ``n_fluctuations``, ``fracture_probability`` and its log, ``tau0`` [s], ``tau_x`` [s]
        (inf when elastic), ``D`` [rad^2/s], ``units`` "rad", ``granex_version``,
        ``n_fractures`` and ``fracture_time`` (1-D float array [s] of the fractures in
        (0, duration]). :func:`vibration_dataset` gives the fractures as variables on their own
        dimension instead.

    Raises
    ------
    ValueError
        For a negative or zero duration or sample rate, a negative amplitude, an unknown
        method, or a "cycle" method with a non-integer number of fluctuations.
    """
    plan, result, attrs = _simulate_whole(model, a_s, f_s, duration, sample_rate, jump,
                                          sensor_noise, seed, method, ou_cycles, theta0,
                                          chunk_size, progress)
    attrs["fracture_time"] = result.fracture_attempt * plan.engine.attempt_time
    return theta_array(result.theta, time_axis(0, plan.n_samples, plan.sample_rate), attrs)


def _simulate_whole(model, a_s, f_s, duration, sample_rate, jump, sensor_noise, seed, method,
                    ou_cycles, theta0, chunk_size, progress=None):
    """Plan and run a whole series: ``(plan, engine result, attrs with n_fractures)``."""
    plan = make_plan(model, a_s, f_s, duration, sample_rate, jump, sensor_noise, seed, method,
                     ou_cycles, theta0)
    check_fits_in_memory(plan)
    result = run_engine(plan.engine, plan.n_samples, plan.seed, theta0=plan.attrs["theta0"],
                        chunk_size=chunk_size, progress=progress)
    attrs = dict(plan.attrs)
    attrs["n_fractures"] = int(result.fracture_attempt.size)
    return plan, result, attrs


vibration.__doc__ = vibration.__doc__.replace("{params}", PARAMETERS_DOC + """
    progress : callable, optional
        ``progress(samples done, samples in all)``, called after each chunk (a progress bar;
        the series does not depend on it).""")


def vibration_dataset(model: Model, a_s: float, f_s: float, duration: float,
                      sample_rate: float | None = None, *, jump: float | None = None,
                      sensor_noise: float = 0.0, seed: SeedLike = None,
                      method: Method = "event", chunk_size: int | None = None,
                      ou_cycles: float = 1.0, theta0: float = 0.0,
                      progress: Progress | None = None) -> xr.Dataset:
    """:func:`vibration` as a netCDF-ready Dataset with the fractures on their own dimension.

    Returns
    -------
    xarray.Dataset
        ``theta(time)`` [rad] exactly as :func:`vibration` returns it (same seed, same values),
        ``fracture_time(fracture)`` [s] and ``fracture_jump(fracture)`` [rad], the jump of the
        configuration angle at each fracture. The attributes of :func:`vibration` sit on the
        Dataset (without the ``fracture_time`` array).
    """
    plan, result, attrs = _simulate_whole(model, a_s, f_s, duration, sample_rate, jump,
                                          sensor_noise, seed, method, ou_cycles, theta0,
                                          chunk_size, progress)
    theta = theta_array(result.theta, time_axis(0, plan.n_samples, plan.sample_rate),
                         {k: attrs[k] for k in ("units", "long_name")})
    return xr.Dataset(
        {
            "theta": theta,
            "fracture_time": xr.Variable(
                ("fracture",), result.fracture_attempt * plan.engine.attempt_time,
                attrs={"units": "s", "long_name": "time of the fracture"}),
            "fracture_jump": xr.Variable(
                ("fracture",), result.fracture_jump,
                attrs={"units": "rad", "long_name": "jump of the configuration angle"}),
        },
        attrs=attrs,
    )


def iter_vibration(model: Model, a_s: float, f_s: float, duration: float,
                   sample_rate: float | None = None, *, jump: float | None = None,
                   sensor_noise: float = 0.0, seed: SeedLike = None, method: Method = "event",
                   chunk_size: int = DEFAULT_CHUNK_SIZE, ou_cycles: float = 1.0,
                   theta0: float = 0.0) -> Iterator[xr.DataArray]:
    """:func:`vibration`, chunk by chunk, holding one chunk at a time.

    Each chunk is a DataArray ``theta(time)`` of at most ``chunk_size`` samples with the
    attributes of :func:`vibration` (except ``n_fractures``), plus ``chunk_start`` (index of
    its first sample), and ``fracture_time`` / ``fracture_jump``: the fractures first seen by
    its samples (the last chunk also lists those after the last sample). For the same seed,
    ``xarray.concat(list(iter_vibration(...)), "time")`` equals :func:`vibration` bit for bit,
    whatever ``chunk_size``. The inputs are checked when the generator is created.
    """
    plan = make_plan(model, a_s, f_s, duration, sample_rate, jump, sensor_noise, seed, method,
                     ou_cycles, theta0)
    chunk_size = check_int("chunk_size", chunk_size, 1)
    chunks = iter_engine(plan.engine, plan.n_samples, plan.seed, theta0=plan.attrs["theta0"],
                         chunk_size=chunk_size)

    def generate() -> Iterator[xr.DataArray]:
        for chunk in chunks:
            attrs = dict(plan.attrs)
            attrs["chunk_start"] = int(chunk.start)
            attrs["fracture_time"] = chunk.fracture_attempt * plan.engine.attempt_time
            attrs["fracture_jump"] = chunk.fracture_jump
            time = time_axis(chunk.start, chunk.start + chunk.theta.size, plan.sample_rate)
            yield theta_array(chunk.theta, time, attrs)
            del chunk, time, attrs

    return generate()


iter_vibration.__doc__ += "\n    Parameters\n    ----------\n    " + PARAMETERS_DOC + "\n"

