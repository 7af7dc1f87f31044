"""The built-in point kinds of granex sweeps.

``"model"``
    The model's relaxation time and regime at one shaking condition, for a material given by
    its parameters (defaults: :func:`granex.model.default_material`). Vectorised: a sweep
    evaluates a whole batch in one array call per material (:func:`model_batch`).
``"simulate"``
    A synthetic experiment: :func:`granex.simulate.vibration` at one shaking condition, then
    :func:`granex.analysis.summarize` of the series, next to the model's true values.
``"fit"``
    A law of :mod:`granex.laws` fitted to the model's tau(Upsilon) with log-normal scatter:
    how well a measurement over a range of Upsilon pins the law's parameters.
``"dem"``
    A grain-level experiment (:mod:`granex.dem`, the ``dem`` extra): a bed shaken at one
    condition in LAMMPS, each point in its own process, summarised per cycle.

Every kind takes the material parameters of :class:`granex.model.ExtremeEventModel` (``a0``,
``theta_el``, ``theta_f``, ``n``, ``coupling``, ``attempt``, ``gamma_f``, ``g``), any of
which overrides the default material, and the parent law by name (``parent`` =
"gaussian", "stretched_exponential", "laplace" or "student_t", with its shape ``beta`` or
``nu``). The model is built by :func:`granex.workflows.materials.build_model`, the builder of
``granex model`` and ``granex simulate``: a parameter means the same thing in a sweep, a
material file and a command-line flag.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from granex import analysis, fit, simulate, units
from granex.errors import FluidRegimeWarning
from granex.model import ExtremeEventModel
from granex.model.extreme_event import fluid_regime_message
from granex.sweep.points import register_point
from granex.workflows import dem as _dem_workflow
from granex.workflows.materials import (
    MATERIAL_PARAMETERS,
    PARENT_PARAMETERS,
    SHAKING_KEYS,
    build_model,
)

__all__ = ["MATERIAL_PARAMETERS", "PARENT_PARAMETERS", "SHAKING_PARAMETERS",
           "SIMULATION_PARAMETERS", "ANALYSIS_PARAMETERS", "FIT_PARAMETERS", "build_model",
           "model_values", "model_batch", "model_point", "simulate_point", "fit_point",
           "dem_point"]

#: the shaking condition (the first two of :data:`~granex.workflows.materials.SHAKING_KEYS`)
SHAKING_PARAMETERS = tuple(SHAKING_KEYS)[:2]


def model_values(m: ExtremeEventModel, a_s: Any, f_s: Any, method: str = "exact"
                 ) -> dict[str, Any]:
    """The results of kind ``"model"`` at ``(a_s, f_s)`` (scalars or arrays that broadcast).

    The one evaluator of :func:`model_point` and :func:`model_batch`: ``f_s`` goes to every
    method that takes it (the rate coupling needs it for ``S_n`` and ``n``).
    """
    return {
        "log_tau": m.log_tau(a_s, f_s, method=method),
        "log_fracture_probability": m.log_fracture_probability(a_s, method=method, f_s=f_s),
        "regime": m.regime(a_s, f_s),
        "sigma": m.sigma(a_s),
        "threshold": m.threshold(a_s),
        "n_fluctuations": m.n_fluctuations(a_s, f_s),
        "gamma": m.gamma(a_s, f_s),
        "upsilon": units.upsilon(a_s, g=m.g),
    }


def model_batch(columns: Mapping[str, Any], seeds) -> dict[str, np.ndarray]:
    """:func:`model_point` for a whole batch: one model call per material in the batch.

    ``columns``: each parameter as an array of shape (B,) (an axis) or a plain value (fixed).
    Points sharing their material and method (all parameters but ``a_s`` and ``f_s``) are
    evaluated by one array call of each model method. Results: arrays of shape (B,), and
    ``warnings`` (each point's own, as :func:`model_point` would give them) where the only
    warnings were the fluid regime's; any other warning propagates (the sweep then splits the
    batch).
    """
    size = len(seeds)
    a_s = np.broadcast_to(np.asarray(columns["a_s"], dtype=float), (size,))
    f_s = np.broadcast_to(np.asarray(columns["f_s"], dtype=float), (size,))
    varying = [k for k, v in columns.items()
               if isinstance(v, np.ndarray) and k not in SHAKING_PARAMETERS]
    if varying:
        codes = np.stack([np.unique(columns[k], return_inverse=True)[1] for k in varying])
        groups, group_of = np.unique(codes, axis=1, return_inverse=True)
        members = [np.flatnonzero(group_of.ravel() == g) for g in range(groups.shape[1])]
    else:
        members = [np.arange(size)]
    out: dict[str, np.ndarray] = {}
    for index in members:
        first = index[0]
        params = {k: (v[first].item() if isinstance(v, np.ndarray) else v)
                  for k, v in columns.items() if k not in SHAKING_PARAMETERS}
        a, f = a_s[index], f_s[index]
        m = build_model(params)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            values = model_values(m, a, f, params.get("method", "exact"))
        if caught:
            texts = _fluid_warnings(m, values["gamma"], caught)
            if texts is None:  # not the fluid regime's alone: the caller bisects
                for w in caught:
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            else:
                out.setdefault("warnings", np.full(size, "", dtype=object))[index] = texts
        for name, value in values.items():
            value = np.broadcast_to(np.asarray(value), (len(index),))
            if name not in out:
                out[name] = np.empty(size, dtype=value.dtype)
            elif value.dtype != out[name].dtype:
                out[name] = out[name].astype(np.result_type(out[name], value))
            out[name][index] = value
    return out


def _fluid_warnings(m: ExtremeEventModel, gamma: np.ndarray, caught: list
                    ) -> np.ndarray | None:
    """Each point's own warnings when a batch's only warnings are the fluid regime's: the
    text a call on that point alone gives (``1 point(s) ... (max Gamma`` its Gamma``)``) at
    the points with Gamma > gamma_f, none elsewhere; None when anything else warned."""
    fluid = np.asarray(gamma) > m.gamma_f
    if not fluid.any() or not all(w.category is FluidRegimeWarning for w in caught):
        return None
    texts = np.full(fluid.shape, "", dtype=object)
    for i in np.flatnonzero(fluid):
        texts[i] = (f"{FluidRegimeWarning.__name__}: "
                    f"{fluid_regime_message(1, float(gamma[i]), m.gamma_f)}")
    return texts


@register_point(
    "model",
    parameters=MATERIAL_PARAMETERS + PARENT_PARAMETERS + SHAKING_PARAMETERS + ("method",),
    required=SHAKING_PARAMETERS,
    description="model ln tau_x, regime, sigma, threshold, ln S_n at (a_s [m], f_s [Hz])",
    batch=model_batch,
    cost=2e-6,  # seconds per point of a batch call (measured: ~1 us on 2026 hardware)
)
def model_point(params: Mapping[str, Any], seed: np.random.SeedSequence) -> dict[str, Any]:
    """Model ln tau_x [ln s], regime, sigma [rad], threshold, ln S_n, Gamma, Upsilon at a point.

    ``method`` ("exact" default, "gumbel" or "paper") selects the form of ``S_n`` for
    ``log_tau`` and ``log_fracture_probability``. Deterministic: ``seed`` is unused.
    """
    values = model_values(build_model(params), params["a_s"], params["f_s"],
                          params.get("method", "exact"))
    return {**values, "regime": str(values["regime"])}


SIMULATION_PARAMETERS = (*tuple(SHAKING_KEYS)[2:], "method", "ou_cycles")
ANALYSIS_PARAMETERS = ("psd_method", "nperseg", "band", "at", "C", "C_units", "max_lag",
                       "lag_range")


@register_point(
    "simulate",
    parameters=MATERIAL_PARAMETERS + PARENT_PARAMETERS + SHAKING_PARAMETERS
    + SIMULATION_PARAMETERS + ANALYSIS_PARAMETERS,
    required=SHAKING_PARAMETERS + ("duration",),
    description="theta(t) simulated at (a_s, f_s) and analysed, with the model's truth",
    # ~0.3 us per sample for simulation and analysis together (1e6 samples: ~0.3 s)
    cost=lambda p: 3e-7 * float(p["duration"]) * float(p.get("sample_rate", p["f_s"])),
)
def simulate_point(params: Mapping[str, Any], seed: np.random.SeedSequence) -> dict[str, Any]:
    """Simulate theta(t) and summarise it: the analysis' scalars and the simulation's truth.

    Simulation parameters (see :func:`granex.simulate.vibration`): ``duration`` [s],
    ``sample_rate`` [Hz], ``jump`` [rad], ``sensor_noise`` [rad], ``method`` ("event" or
    "cycle"), ``ou_cycles``. Analysis parameters (see :func:`granex.analysis.summarize`):
    ``psd_method`` (its ``method``), ``nperseg``, ``band`` ([fmin, fmax] Hz), ``at`` [Hz],
    ``C``, ``C_units``, ``max_lag``, ``lag_range`` ([t_min, t_max] s).

    Results: the 0-d variables of ``AnalysisSummary.to_dataset()`` (``alpha``, ``K``,
    ``noise_level``, ``tau_x`` [s] measured from the noise level, ``D`` [rad^2/s] from the
    structure factor, their ``*_stderr``, ...), and from the simulation ``tau_x_true`` [s],
    ``D_true`` [rad^2/s], ``n_fractures`` and ``regime``.
    """
    m = build_model(params)
    sim = {k: params[k] for k in ("sample_rate", "jump", "sensor_noise", "method",
                                  "ou_cycles") if k in params}
    theta = simulate.vibration(m, params["a_s"], params["f_s"], params["duration"],
                               seed=seed, **sim)
    ana = {k: params[k] for k in ("nperseg", "at", "C", "C_units", "max_lag") if k in params}
    for k in ("band", "lag_range"):
        if k in params:
            ana[k] = tuple(params[k])
    if "psd_method" in params:
        ana["method"] = params["psd_method"]
    summary = analysis.summarize(theta, **ana).to_dataset()
    out: dict[str, Any] = {name: float(v) for name, v in summary.data_vars.items()
                           if v.ndim == 0}
    out["tau_x_true"] = float(theta.attrs["tau_x"])
    out["D_true"] = float(theta.attrs["D"])
    out["n_fractures"] = int(theta.attrs["n_fractures"])
    out["regime"] = str(theta.attrs["regime"])
    return out


FIT_PARAMETERS = ("law", "upsilon_min", "upsilon_max", "n_points", "noise")


@register_point(
    "fit",
    parameters=MATERIAL_PARAMETERS + PARENT_PARAMETERS + ("f_s", "method") + FIT_PARAMETERS,
    required=("f_s",),
    description="a law fitted to the model's tau(Upsilon) with log-normal scatter",
    cost=0.05,  # one lmfit least-squares fit of ~20 points
)
def fit_point(params: Mapping[str, Any], seed: np.random.SeedSequence) -> dict[str, Any]:
    """Fit a relaxation law to synthetic tau(Upsilon) drawn from the model.

    The data: ``n_points`` (default 20) values of Upsilon log-spaced over ``[upsilon_min,
    upsilon_max]`` [m^1/2] (default the paper's Fig. 1b range, 4e-4 .. 2e-3), amplitudes
    ``a_s = Upsilon^2``, ``tau`` = the model's ``tau(a_s, f_s, method)`` (``method`` default
    "exact") times ``exp(noise * N(0, 1))`` (``noise``, the scatter of ln tau, default 0.1;
    0 for exact data). The fit: :func:`granex.fit.fit_law` of ``law`` (default "vft") with
    ``sigma = noise`` (errors estimated from the scatter when noise is 0).

    Results: each law parameter (``A`` [s], ``B``, ``upsilon0`` [m^1/2], ``p``, ...) and
    ``<name>_stderr``; ``chisqr``, ``redchi``, ``aic``, ``aicc``, ``bic``, ``success``.
    """
    m = build_model(params)
    n_points = params.get("n_points", 20)
    noise = float(params.get("noise", 0.1))
    if noise < 0:
        raise ValueError(f"noise must be >= 0, got {noise!r}")
    upsilon = np.geomspace(params.get("upsilon_min", 4e-4), params.get("upsilon_max", 2e-3),
                           n_points)
    log_tau = np.asarray(m.log_tau(upsilon**2, params["f_s"],
                                   method=params.get("method", "exact")), dtype=float)
    if not np.isfinite(log_tau).all():
        raise ValueError("the Upsilon range reaches the elastic regime (tau infinite): raise "
                         "upsilon_min above sqrt(a0)")
    rng = np.random.default_rng(seed)
    log_tau = log_tau + noise * rng.standard_normal(n_points)
    sigma = np.full(n_points, noise) if noise > 0 else None
    result = fit.fit_law(upsilon, np.exp(log_tau), params.get("law", "vft"), sigma=sigma)
    out: dict[str, Any] = {}
    for name, value in result.params.items():
        out[name] = float(value)
        out[f"{name}_stderr"] = float(result.stderr[name])
    for name in ("chisqr", "redchi", "aic", "aicc", "bic"):
        out[name] = float(getattr(result, name))
    out["success"] = bool(result.success)
    return out


@register_point(
    "dem",
    parameters=_dem_workflow.BED_PARAMETERS + _dem_workflow.RUN_PARAMETERS
    + _dem_workflow.RECORD_PARAMETERS,
    required=("n_grains", "a_s", "f_s", "n_cycles"),
    description="a DEM bed (LAMMPS) shaken at (a_s [m], f_s [Hz]), summarised per cycle",
)
def dem_point(params: Mapping[str, Any], seed: np.random.SeedSequence) -> dict[str, Any]:
    """One LAMMPS shaking run in its own process (:func:`granex.workflows.dem.dem_point`).

    Parameters: the bed's (``n_grains``, ``grain_diameter``, ``bed_seed``, ``width``,
    ``friction``, ``restitution``, ...), the run's (``a_s``, ``f_s``, ``n_cycles``, ``frame``,
    ``samples_per_cycle``, ``precondition_amplitude``, ...) and the records' (``threshold``,
    ``jump_angle``). Results: :func:`granex.workflows.dem.dem_summary`'s. The same bed_seed
    gives every point the same settled bed; ``seed`` seeds the run.
    """
    return _dem_workflow.dem_point(params, seed)
