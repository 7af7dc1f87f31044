"""Bad input to every public function of the core: a ValueError naming the argument, or an
honest (NaN-free) documented result, never a NaN or a traceback from deep inside numpy/scipy.

Each case lists the bad values it accepts (with a documented meaning: x = -inf in an exceedance,
an empty array in a vectorised function, None for an optional argument); every other bad value
of ``BAD`` must raise a ValueError whose message names the argument.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from granex import analysis, evt, fit, laws, model, simulate, units
from granex.errors import GranexWarning

BAD = {
    "nan": np.nan, "inf": np.inf, "-inf": -np.inf, "neg": -1.0, "zero": 0.0,
    "empty": np.array([]), "len1": np.array([1.0]), "2d": np.ones((3, 3)), "str": "abc",
    "none": None, "list_str": ["a", "b"], "nan_arr": np.array([1.0, np.nan, 2.0]),
    "complex": 1 + 2j, "obj": object(),
    # issue 17: booleans are not numbers, complex arrays are not real
    "bool": True, "np_bool": np.False_, "bool_arr": np.array([True, False, True]),
    "list_bool": [1.0, True], "complex_arr": np.array([1.0 + 0j, 2.0 + 1j]),
}

G = evt.Gaussian()
M = model.paper_material()  # a per-cycle attempt: tau0 needs f_s
UPS = np.linspace(3e-4, 1e-3, 20)
TAU = np.exp(laws.vft(UPS, 6.5e-4, 3e-3, 1.37e-4))
F2 = np.repeat([50.0, 100.0], 10)
WALK = np.random.default_rng(0).standard_normal(4096).cumsum()
_SPEC = analysis.power_spectrum(WALK, 50.0)


def _model(**kw):
    args = {"a0": 1e-8, "theta_el": 1e-6, "theta_f": 1e-5, "n": 10} | kw
    return model.ExtremeEventModel(**args)


def _vib(**kw):
    args = {"a_s": 4e-7, "f_s": 113.0, "duration": 1.0, "sample_rate": 50.0, "seed": 1} | kw
    return simulate.vibration(M, **args)


def _fitted():
    noisy = TAU * np.exp(0.01 * np.random.default_rng(1).standard_normal(UPS.size))
    return fit.fit_law(UPS, noisy, "vft")


ARRAYS = "empty len1 2d"
# (id, function of the bad value, regex the ValueError must match, bad values accepted)
CASES = [
    # units
    ("units.gamma a_s", lambda v: units.gamma(v, 100.0), "a_s", "zero " + ARRAYS),
    ("units.gamma f_s", lambda v: units.gamma(1e-6, v), "f_s", ARRAYS),
    ("units.gamma g", lambda v: units.gamma(1e-6, 100.0, g=v), r"\bg\b", ""),
    ("units.upsilon a_s", lambda v: units.upsilon(v), "a_s", "zero " + ARRAYS),
    ("units.upsilon b", lambda v: units.upsilon(1e-6, b=v), r"\bb\b", "none"),
    ("units.amplitude gamma", lambda v: units.amplitude(v, 100.0), "gamma", "zero " + ARRAYS),
    ("units.amplitude f_s", lambda v: units.amplitude(0.5, v), "f_s", ARRAYS),
    ("units.amplitude_from_upsilon", lambda v: units.amplitude_from_upsilon(v), "upsilon",
     "zero " + ARRAYS),
    ("units.omega", lambda v: units.omega(v), "f_s", ARRAYS),
    ("units.parse_quantity text", lambda v: units.parse_quantity(v, "m"), "text|number", "zero"),
    ("units.parse_quantity unit", lambda v: units.parse_quantity("20um", v), "unit", ""),
    # evt parents
    ("StretchedExponential beta", lambda v: evt.StretchedExponential(v), "beta", ""),
    ("StudentT nu", lambda v: evt.StudentT(v), "nu", ""),
    ("get_parent name", lambda v: evt.get_parent(v), "name", ""),
    ("Gaussian.logsf x", lambda v: G.logsf(v), r"\bx\b", "inf -inf neg zero " + ARRAYS),
    ("Gaussian.ppf q", lambda v: G.ppf(v), r"\bq\b", "zero " + ARRAYS),
    ("Gaussian.isf q", lambda v: G.isf(v), r"\bq\b", "zero " + ARRAYS),
    ("Gaussian.log_isf log_q", lambda v: G.log_isf(v), "log_q", "-inf neg zero empty"),
    ("StudentT.log_isf log_q", lambda v: evt.StudentT(3).log_isf(v), "log_q",
     "-inf neg zero empty"),
    ("StretchedExponential.log_isf log_q", lambda v: evt.StretchedExponential(0.5).log_isf(v),
     "log_q", "-inf neg zero empty"),
    ("Gaussian.rvs size", lambda v: G.rvs(v, np.random.default_rng(0)), "size", "none empty"),
    ("Gaussian.rvs rng", lambda v: G.rvs(3, v), "rng", "none"),
    # evt exceedance and asymptotics
    ("log_exceedance x", lambda v: evt.log_exceedance(v, 10, G), r"\bx\b",
     "inf -inf neg zero " + ARRAYS),
    ("log_exceedance n", lambda v: evt.log_exceedance(1.0, v, G), r"\bn\b", ARRAYS),
    ("log_exceedance parent", lambda v: evt.log_exceedance(1.0, 10, v), "parent", "none"),
    ("exceedance n", lambda v: evt.exceedance(1.0, v, G), r"\bn\b", ARRAYS),
    ("norming_constants n", lambda v: evt.norming_constants(v, G), r"\bn\b", "empty"),
    ("norming_constants kind", lambda v: evt.norming_constants(10, G, kind=v), "kind", ""),
    ("gumbel_exceedance x", lambda v: evt.gumbel_exceedance(v, 10, G), r"\bx\b",
     "inf -inf neg zero " + ARRAYS),
    ("gumbel_exceedance n", lambda v: evt.gumbel_exceedance(1.0, v, G), r"\bn\b", "empty"),
    ("log_exponential_tail_exceedance n",
     lambda v: evt.log_exponential_tail_exceedance(1.0, v, G), r"\bn\b", "empty"),
    ("penultimate_shape n", lambda v: evt.penultimate_shape(v, G), r"\bn\b", "empty"),
    ("penultimate_exceedance x", lambda v: evt.penultimate_exceedance(v, 10, G), r"\bx\b",
     "inf -inf neg zero " + ARRAYS),
    ("asymptotic_diagnostic x", lambda v: evt.asymptotic_diagnostic(v, 10, G), r"\bx\b",
     "neg zero " + ARRAYS),
    ("asymptotic_diagnostic n", lambda v: evt.asymptotic_diagnostic(3.0, v, G), r"\bn\b",
     "empty"),
    # model
    ("ExtremeEventModel a0", lambda v: _model(a0=v), "a0", ""),
    ("ExtremeEventModel theta_el", lambda v: _model(theta_el=v), "theta_el", ""),
    ("ExtremeEventModel n", lambda v: _model(n=v), r"\bn\b", ""),
    ("ExtremeEventModel parent", lambda v: _model(parent=v), "parent", ""),
    ("ExtremeEventModel coupling", lambda v: _model(coupling=v), "coupling", ""),
    ("ExtremeEventModel attempt", lambda v: _model(attempt=v), "attempt", ""),
    ("ExtremeEventModel gamma_f", lambda v: _model(gamma_f=v), "gamma_f", ""),
    ("regime a_s", lambda v: M.regime(v, 100.0), "a_s", "zero " + ARRAYS),
    ("regime f_s", lambda v: M.regime(1e-6, v), "f_s", ARRAYS),
    ("sigma a_s", lambda v: M.sigma(v), "a_s", "zero " + ARRAYS),
    ("threshold a_s", lambda v: M.threshold(v), "a_s", "zero " + ARRAYS),
    ("n_fluctuations a_s", lambda v: M.n_fluctuations(v), "a_s", "zero " + ARRAYS),
    ("log_fracture_probability a_s", lambda v: M.log_fracture_probability(v), "a_s",
     "zero " + ARRAYS),
    ("log_fracture_probability method", lambda v: M.log_fracture_probability(1e-6, method=v),
     "method", ""),
    ("log_tau a_s", lambda v: M.log_tau(v, 100.0), "a_s", "zero " + ARRAYS),
    ("log_tau f_s", lambda v: M.log_tau(1e-6, v), "f_s", ARRAYS),
    ("log_tau method", lambda v: M.log_tau(1e-6, 100.0, method=v), "method", ""),
    ("tau0 f_s", lambda v: M.tau0(v), "f_s", ARRAYS),
    ("vft_parameters f_s", lambda v: M.vft_parameters(v), "f_s", "none " + ARRAYS),
    ("from_vft_parameters A",
     lambda v: model.ExtremeEventModel.from_vft_parameters(v, 0.007, 1.37e-4, 3, f_s=100.0),
     r"\bA\b", ""),
    ("effective_vft upsilon_range", lambda v: fit.effective_vft(M, v, 113.0), "upsilon_range", ""),
    ("effective_vft f_s", lambda v: fit.effective_vft(M, (4e-4, 1e-3), v), "f_s", ""),
    # laws
    ("laws.vft upsilon", lambda v: laws.vft(v, 6.5e-4, 3e-3, 1.37e-4), "upsilon",
     "neg zero " + ARRAYS),
    ("laws.vft A", lambda v: laws.vft(UPS, v, 3e-3, 1.37e-4), r"\bA\b", ""),
    ("laws.vft B", lambda v: laws.vft(UPS, 6.5e-4, v, 1.37e-4), r"\bB\b", "zero"),
    ("laws.vft_p p", lambda v: laws.vft_p(UPS, 6.5e-4, 3e-3, 1.37e-4, v), r"\bp\b", ""),
    ("laws.arrhenius upsilon", lambda v: laws.arrhenius(v, 6.5e-4, 3e-3), "upsilon",
     "neg zero " + ARRAYS),
    ("laws.model_law beta", lambda v: laws.model_law(UPS, 6.5e-4, 3e-3, 1.37e-4, beta=v),
     "beta", ""),
    ("laws.get_law", lambda v: laws.get_law(v), "law", ""),
    # fit
    ("fit_law upsilon", lambda v: fit.fit_law(v, TAU, "vft"), "upsilon", ""),
    ("fit_law tau", lambda v: fit.fit_law(UPS, v, "vft"), "tau", ""),
    ("fit_law law", lambda v: fit.fit_law(UPS, TAU, v), "law", ""),
    ("fit_law sigma", lambda v: fit.fit_law(UPS, TAU, "vft", sigma=v), "sigma", "none"),
    ("fit_law fixed", lambda v: fit.fit_law(UPS, TAU, "vft", fixed=v), "fixed", "none"),
    ("fit_law bounds", lambda v: fit.fit_law(UPS, TAU, "vft", bounds=v), "bounds", "none"),
    ("compare_laws laws", lambda v: fit.compare_laws(UPS, TAU, laws=v), "law", ""),
    ("compare_laws tau", lambda v: fit.compare_laws(UPS, v), "tau", ""),
    ("compare_laws fixed", lambda v: fit.compare_laws(UPS, TAU, fixed=v), "fixed", "none"),
    ("collapse a_s", lambda v: fit.collapse(v, F2, TAU), "a_s", "len1"),
    ("collapse f_s", lambda v: fit.collapse(UPS**2, v, TAU), "f_s", ""),
    ("collapse tau", lambda v: fit.collapse(UPS**2, F2, v), "tau", "len1"),
    ("collapse sigma", lambda v: fit.collapse(UPS**2, F2, TAU, sigma=v), "sigma", "none"),
    ("collapse fixed", lambda v: fit.collapse(UPS**2, F2, TAU, fixed=v), "fixed", "none"),
    ("fit_model tau", lambda v: fit.fit_model(UPS, v), "tau", ""),
    ("bootstrap n_boot", lambda v: fit.bootstrap(_fitted(), n_boot=v), "n_boot", ""),
    ("fit_block_maxima sample", lambda v: evt.fit_block_maxima(v, 10), "sample", ""),
    ("fit_block_maxima block_size", lambda v: evt.fit_block_maxima(np.arange(100.0), v),
     "block_size", ""),
    ("fit_block_maxima maxima", lambda v: evt.fit_block_maxima(maxima=v), "maxima", ""),
    # simulate
    ("vibration model", lambda v: simulate.vibration(v, 4e-7, 113.0, 1.0, 50.0), "model", ""),
    ("vibration a_s", lambda v: _vib(a_s=v), "a_s", "zero"),
    ("vibration f_s", lambda v: _vib(f_s=v), "f_s", ""),
    ("vibration duration", lambda v: _vib(duration=v), "duration", ""),
    ("vibration sample_rate", lambda v: _vib(sample_rate=v), "sample_rate", "none"),
    ("vibration jump", lambda v: _vib(jump=v), "jump", "zero none"),
    ("vibration sensor_noise", lambda v: _vib(sensor_noise=v), "sensor_noise", "zero"),
    ("vibration seed", lambda v: _vib(seed=v), "seed", "zero none"),
    ("vibration method", lambda v: _vib(method=v), "method", ""),
    ("vibration chunk_size", lambda v: _vib(chunk_size=v), "chunk_size", "none"),
    ("tapping n_taps", lambda v: simulate.tapping(M, 4e-7, 113.0, v), "n_taps", ""),
    ("protocol schedule", lambda v: simulate.protocol(M, v), "schedule", "2d"),
    # analysis
    ("power_spectrum theta", lambda v: analysis.power_spectrum(v, 50.0), "theta", ""),
    ("power_spectrum sample_rate", lambda v: analysis.power_spectrum(WALK, v), "sample_rate",
     ""),
    ("power_spectrum method", lambda v: analysis.power_spectrum(WALK, 50.0, method=v),
     "method", ""),
    ("power_spectrum nperseg", lambda v: analysis.power_spectrum(WALK, 50.0, nperseg=v),
     "nperseg", "none"),
    ("fit_power_law band", lambda v: analysis.fit_power_law(*_SPEC, band=v), "band", "none"),
    ("fit_power_law f", lambda v: analysis.fit_power_law(v, _SPEC[1]), r"\bf\b", ""),
    ("fit_power_law psd", lambda v: analysis.fit_power_law(_SPEC[0], v), "psd", ""),
    ("noise_level at", lambda v: analysis.noise_level(analysis.fit_power_law(*_SPEC), at=v),
     r"\bat\b", "none"),
    ("structure_factor theta", lambda v: analysis.structure_factor(v), "theta", ""),
    ("structure_factor max_lag", lambda v: analysis.structure_factor(WALK, v), "max_lag",
     "zero none"),
    ("structure_factor gaps", lambda v: analysis.structure_factor(WALK, 5, gaps=v), "gaps", ""),
    ("diffusion_coefficient theta", lambda v: analysis.diffusion_coefficient(v, 50.0),
     "theta", ""),
    ("diffusion_coefficient sample_rate", lambda v: analysis.diffusion_coefficient(WALK, v),
     "sample_rate", ""),
    ("diffusion_coefficient lag_range",
     lambda v: analysis.diffusion_coefficient(WALK, 50.0, v), "lag_range", "none"),
    ("diffusion_coefficient n_blocks",
     lambda v: analysis.diffusion_coefficient(WALK, 50.0, n_blocks=v), "n_blocks", "none"),
    ("relaxation_time noise_level", lambda v: analysis.relaxation_time(v), "noise_level",
     "zero " + ARRAYS),
    ("relaxation_time C", lambda v: analysis.relaxation_time(1e-6, C=v), r"\bC\b", ""),
    ("relaxation_time C_units", lambda v: analysis.relaxation_time(1e-6, C_units=v),
     "C_units", ""),
    ("summarize theta", lambda v: analysis.summarize(v, 50.0), "theta", ""),
    ("summarize sample_rate", lambda v: analysis.summarize(WALK, v), "sample_rate", ""),
    ("summarize band", lambda v: analysis.summarize(WALK, 50.0, band=v), "band", "none"),
    ("summarize at", lambda v: analysis.summarize(WALK, 50.0, at=v), r"\bat\b", "none"),
    ("summarize C", lambda v: analysis.summarize(WALK, 50.0, C=v), r"\bC\b", "none"),
    ("summarize units", lambda v: analysis.summarize(WALK, 50.0, units=v), "units", "none"),
    ("summarize max_lag", lambda v: analysis.summarize(WALK, 50.0, max_lag=v), "max_lag",
     "zero none"),
]

PARAMS = [
    pytest.param(fn, BAD[key], match, key in accepted.split(), id=f"{case}-{key}")
    for case, fn, match, accepted in CASES
    for key in BAD
]


def _has_nan(obj, depth=0) -> bool:
    if depth > 3:
        return False
    if isinstance(obj, (float, np.floating)):
        return bool(np.isnan(obj))
    if isinstance(obj, np.ndarray) and obj.dtype.kind in "fc":
        return bool(np.isnan(obj).any())
    if isinstance(obj, tuple):
        return any(_has_nan(o, depth + 1) for o in obj)
    if hasattr(obj, "__dataclass_fields__"):
        return any(_has_nan(getattr(obj, k), depth + 1) for k in obj.__dataclass_fields__)
    values = getattr(obj, "values", None)
    return isinstance(values, np.ndarray) and _has_nan(values, depth + 1)


@pytest.mark.parametrize(("fn", "value", "match", "accepted"), PARAMS)
def test_bad_input(fn, value, match, accepted):
    with warnings.catch_warnings():
        # physics warnings (fluid regime, asymptotic validity) are honest answers here
        warnings.simplefilter("ignore", GranexWarning)
        if accepted:
            assert not _has_nan(fn(value))
        else:
            with pytest.raises(ValueError, match=match):
                fn(value)



@pytest.mark.parametrize("fn", [
    evt.log_exceedance, evt.exceedance, evt.gumbel_exceedance, evt.log_gumbel_exceedance,
    evt.log_exponential_tail_exceedance, evt.penultimate_exceedance, evt.asymptotic_diagnostic,
], ids=lambda f: f.__name__)
def test_evt_shapes_that_do_not_broadcast_name_x_and_n(fn):
    with pytest.raises(ValueError, match=r"x of shape \(3,\), n of shape \(2,\) do not broadcast"):
        fn(np.full(3, 3.0), np.full(2, 10.0), G)


@pytest.mark.parametrize(("fn", "match"), [
    (lambda: M.log_tau(np.full(3, 1e-7), np.full(2, 100.0)), "a_s of shape"),
    (lambda: fit.fit_law(UPS, TAU[:-1], "vft"), "tau must have the shape of upsilon"),
    (lambda: fit.fit_law(UPS, TAU, "vft", sigma=np.ones(3)), "sigma must be a scalar or"),
    (lambda: fit.collapse(UPS**2, np.ones(3), TAU), "a_s, f_s and tau must broadcast"),
    (lambda: fit.compare_laws(UPS, TAU, laws="vft"), "laws must be a sequence"),
    (lambda: analysis.structure_factor(np.ones((3, 3))), "theta must be a 1-D series"),
], ids=["log_tau", "fit_law-tau", "fit_law-sigma", "collapse", "compare_laws-str", "sf-2d"])
def test_wrong_shapes_name_the_argument(fn, match):
    with pytest.raises(ValueError, match=match):
        fn()


@pytest.mark.parametrize("fn", [simulate.vibration, simulate.vibration_dataset],
                         ids=lambda f: f.__name__)
def test_absurd_duration_fails_at_once(fn):
    # 5e16 samples: no machine holds them; the check comes before any event is drawn
    with pytest.raises(ValueError, match=r"duration=10{15}\.0 s .* more than the .* GB it may"):
        fn(M, 4e-7, 113.0, 1e15, 50.0, seed=1)


@pytest.mark.parametrize(("name", "params", "takes"), [
    ("stretched_exponential", {}, "it takes beta"),
    ("stretched_exponential", {"nu": 3.0}, "it takes beta"),
    ("student_t", {}, "it takes nu"),
    ("gaussian", {"beta": 2.0}, "it takes no parameters"),
])
def test_get_parent_says_which_parameters_it_takes(name, params, takes):
    # not Python's "__init__() missing 1 required positional argument"
    with pytest.raises(ValueError, match=f"bad parameters .* for parent '{name}': {takes}$"):
        evt.get_parent(name, **params)


@pytest.mark.parametrize("fn", [
    lambda da, fs: analysis.power_spectrum(da, fs),
    lambda da, fs: analysis.diffusion_coefficient(da, fs),
    lambda da, fs: analysis.summarize(da, fs),
], ids=["power_spectrum", "diffusion_coefficient", "summarize"])
def test_sample_rate_that_contradicts_the_time_axis(fn):
    # a DataArray sampled at 50 Hz analysed "at 100 Hz" gave frequencies and D off by 2
    import xarray as xr

    da = xr.DataArray(WALK, dims="time", coords={"time": np.arange(WALK.size) / 50.0})
    with pytest.raises(ValueError, match=r"sample_rate=100.0 Hz disagrees with theta's time"):
        fn(da, 100.0)
    fn(da, 50.0)  # the same rate is fine


# issue 17: a boolean is not a number, whatever Python's int subclassing says
@pytest.mark.parametrize(("fn", "name"), [
    (lambda v: _model(n=v), "n"),
    (lambda v: _model(gamma_f=v), "gamma_f"),
    (lambda v: _vib(a_s=v), "a_s"),
    (lambda v: _vib(sample_rate=v), "sample_rate"),
    (lambda v: _vib(seed=v), "seed"),
    (lambda v: evt.StretchedExponential(v), "beta"),
    (lambda v: evt.StudentT(v), "nu"),
    (lambda v: evt.log_exceedance(1.0, v), "n"),
    (lambda v: G.logsf(v), "x"),
], ids=["model-n", "model-gamma_f", "vibration-a_s", "vibration-sample_rate",
        "vibration-seed", "StretchedExponential-beta", "StudentT-nu", "log_exceedance-n",
        "logsf-x"])
@pytest.mark.parametrize("value", [True, False, np.True_, np.array([True])],
                         ids=["True", "False", "np.True_", "bool-array"])
def test_booleans_are_refused_by_name(fn, name, value):
    # (integer arguments go through check_int: "must be an integer, got True")
    with pytest.raises(ValueError, match=rf"\b{name}\b must be (a number, got (a|the) boolean"
                                         rf"|an integer, got (np\.)?(True|False|array))"):
        fn(value)


@pytest.mark.parametrize("value", [1 + 2j, np.complex128(3.0), [1.0, 2j],
                                   np.array([0.5, 1.5], dtype=complex)],
                         ids=["complex", "np.complex128-real", "list", "array"])
def test_complex_input_to_the_core_is_refused(value):
    # numpy alone would warn (ComplexWarning) and drop the imaginary part
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match=r"\bx must be real, got a complex number"):
            G.logsf(value)
        with pytest.raises(ValueError, match=r"\ba_s must be real"):
            units.gamma(value, 100.0)
