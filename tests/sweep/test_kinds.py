"""The built-in point kinds against the core modules called directly."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from granex import analysis, evt, model, simulate, units
from granex.errors import AsymptoticValidityWarning, FluidRegimeWarning
from granex.sweep import POINT_KINDS, Sweep, get_point_kind, register_point


def test_registry_lists_the_builtin_kinds():
    assert "model" in POINT_KINDS
    kind = get_point_kind("model")
    assert kind.required == {"a_s", "f_s"}
    assert {"a0", "theta_f", "parent", "beta", "nu", "method"} <= kind.parameters
    with pytest.raises(ValueError, match="already registered"):
        register_point("model")(lambda p, s: {})


def _point(kind, **params):
    sweep = Sweep(kind=kind, axes={"a_s": [params.pop("a_s")]}, fixed=params, root_seed=5)
    point = next(sweep.points())
    return get_point_kind(kind).function(point.params, point.seed_sequence()), point


def _model_point(**params):
    return _point("model", **params)[0]


@pytest.mark.filterwarnings("ignore::granex.errors.AsymptoticValidityWarning")
@pytest.mark.parametrize("method", ["exact", "gumbel", "paper"])
def test_model_point_default_material(method):
    out = _model_point(a_s=3e-7, f_s=60.0, method=method)
    m = model.default_material()
    assert out["log_tau"] == m.log_tau(3e-7, 60.0, method=method)
    assert out["log_fracture_probability"] == m.log_fracture_probability(3e-7, method=method)
    assert out["regime"] == "extreme"
    assert out["sigma"] == m.sigma(3e-7)
    assert out["threshold"] == m.threshold(3e-7)
    assert out["gamma"] == units.gamma(3e-7, 60.0)
    np.testing.assert_allclose(out["upsilon"], np.sqrt(3e-7), rtol=1e-15, atol=0)


def test_model_point_overrides_material_and_parent():
    out = _model_point(a_s=5e-7, f_s=113.0, a0=2e-8, theta_f=1e-3, n=10,
                       parent="stretched_exponential", beta=0.8)
    m = dataclasses.replace(model.default_material(), a0=2e-8, theta_f=1e-3, n=10,
                            parent=evt.StretchedExponential(0.8))
    assert out["log_tau"] == m.log_tau(5e-7, 113.0)
    assert out["n_fluctuations"] == 10.0


def test_model_point_walk_coupling():
    out = _model_point(a_s=4e-7, f_s=113.0, coupling="walk", parent="student_t", nu=5.0)
    base = model.default_material()
    m = model.ExtremeEventModel(a0=base.a0, theta_el=base.theta_el, theta_f=base.theta_f,
                                n=None, coupling="walk", parent=evt.StudentT(5.0),
                                attempt=base.attempt)
    assert out["log_tau"] == m.log_tau(4e-7, 113.0)
    np.testing.assert_allclose(out["n_fluctuations"], (4e-7 - base.a0) / base.a0,
                               rtol=1e-12, atol=0)


def test_model_point_elastic_and_fluid():
    m = model.default_material()
    elastic = _model_point(a_s=0.5 * m.a0, f_s=113.0)
    assert elastic["regime"] == "elastic" and elastic["log_tau"] == np.inf
    assert elastic["sigma"] == 0.0
    with pytest.warns(FluidRegimeWarning):
        fluid = _model_point(a_s=1e-4, f_s=113.0)
    assert fluid["regime"] == "fluid"


def test_simulate_point_equals_simulation_and_analysis_run_directly():
    params = dict(f_s=113.0, duration=60.0, sample_rate=40.0, sensor_noise=1e-6,
                  band=[0.1, 4.0], theta_el=5e-5, theta_f=6e-4)
    out, point = _point("simulate", a_s=5e-7, **params)
    m = model.ExtremeEventModel(**{**model.default_material().__dict__, "theta_el": 5e-5,
                                   "theta_f": 6e-4})
    theta = simulate.vibration(m, 5e-7, 113.0, 60.0, sample_rate=40.0, sensor_noise=1e-6,
                               seed=point.seed_sequence())
    summary = analysis.summarize(theta, band=(0.1, 4.0))
    assert out["tau_x"] == summary.tau_x
    assert out["alpha"] == summary.fit.alpha
    assert out["D"] == summary.diffusion.D
    assert out["noise_level"] == summary.noise.value
    assert out["tau_x_true"] == m.tau(5e-7, 113.0)
    assert out["n_fractures"] == theta.attrs["n_fractures"] > 0
    assert out["regime"] == "extreme"
    again, _ = _point("simulate", a_s=5e-7, **params)
    np.testing.assert_equal(again, out)   # NaN (a quantity not stated) equal to NaN


def test_simulate_replicates_differ():
    sweep = Sweep(kind="simulate", axes={"a_s": [5e-7]}, replicates=2, root_seed=5,
                  fixed=dict(f_s=113.0, duration=60.0, sample_rate=40.0, band=[0.1, 4.0]))
    f = get_point_kind("simulate").function
    first, second = (f(p.params, p.seed_sequence()) for p in sweep.points())
    assert first["tau_x_true"] == second["tau_x_true"]
    assert first["D"] != second["D"]


def test_asymptotic_method_warning_is_raised_by_the_point():
    paper = model.paper_material()  # Gaussian, n = 3: far from the asymptotic regime
    with pytest.warns(AsymptoticValidityWarning):
        _model_point(a_s=3e-7, f_s=60.0, method="paper", a0=paper.a0, theta_el=paper.theta_el,
                     theta_f=paper.theta_f, parent="gaussian")


def test_fit_point_equals_fit_law_on_the_same_synthetic_data():
    from granex import fit

    sweep = Sweep(kind="fit", axes={"law": ["vft", "arrhenius"]}, root_seed=8,
                  fixed={"f_s": 113.0, "n_points": 15, "noise": 0.2, "upsilon_min": 5e-4})
    f = get_point_kind("fit").function
    m = model.default_material()
    for point in sweep.points():
        out = f(point.params, point.seed_sequence())
        upsilon = np.geomspace(5e-4, 2e-3, 15)
        log_tau = m.log_tau(upsilon**2, 113.0)
        log_tau = log_tau + 0.2 * np.random.default_rng(point.seed_sequence()).standard_normal(15)
        ref = fit.fit_law(upsilon, np.exp(log_tau), point.params["law"],
                          sigma=np.full(15, 0.2))
        assert {k: out[k] for k in ref.params} == dict(ref.params)
        assert out["aicc"] == ref.aicc and out["success"] == ref.success
        assert out["B_stderr"] == ref.stderr["B"]
    assert set(out) >= {"A", "B", "chisqr", "redchi", "aic", "aicc", "bic"}


def test_fit_point_rejects_an_elastic_range():
    sweep = Sweep(kind="fit", axes={"noise": [0.1]}, fixed={"f_s": 113.0, "upsilon_min": 1e-5})
    point = next(sweep.points())
    with pytest.raises(ValueError, match="elastic regime"):
        get_point_kind("fit").function(point.params, point.seed_sequence())


def _model_batch_outcomes(a_s, f_s, **fixed):
    """Every point's outcome from the sweep's batch evaluator (one batch of the grid)."""
    from granex.sweep._batch import BatchPlan, _Evaluator

    axes = {"a_s": tuple(a_s), "f_s": tuple(f_s)}
    shape = (len(a_s), len(f_s))
    plan = BatchPlan(store="", group="", kind_ref="model", kind_id="model", axes=axes,
                     fixed=fixed, root_seed=0, shape=shape, chunks=shape, schema=())
    ii, jj = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    return _Evaluator(plan).evaluate([ii.ravel(), jj.ravel(), np.zeros(ii.size, int)])


def _alone(**params):
    """One point evaluated on its own by model_point: (results, its warnings' texts)."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = _model_point(**params)
    texts = []
    for w in caught:
        text = f"{w.category.__name__}: {w.message}"
        if text not in texts:
            texts.append(text)
    return out, "\n".join(texts)


def _fluid_corner():
    """The default material and a grid (7 a_s x 3 f_s) with elastic points, extreme ones and
    a fluid corner (Gamma > gamma_f at the largest a_s)."""
    m = model.default_material()
    return m, [0.5 * m.a0, 3e-7, 1e-6, 2.6e-6, 3e-6, 1e-5, 1e-4], [60.0, 113.0, 300.0]


@pytest.mark.parametrize("method", ["exact", "gumbel"])
def test_batch_attributes_each_warning_to_the_points_alone_would_raise_it(method):
    # issue 28: a batch with a fluid corner (and elastic points) gives each point the
    # warnings, and the values, of that point evaluated alone (no bisection for the fluid
    # regime's warning; method "gumbel" adds another warning, which still bisects)
    m, a_s, f_s = _fluid_corner()
    outcomes = _model_batch_outcomes(a_s, f_s, method=method)
    warned = 0
    for k, (status, results, _, _, texts) in enumerate(outcomes):
        a, f = a_s[k // len(f_s)], f_s[k % len(f_s)]
        ref, ref_texts = _alone(a_s=a, f_s=f, method=method)
        assert status == "done"
        assert texts == ref_texts, (a, f)
        for name in ("log_tau", "gamma", "sigma"):
            assert results[name] == ref[name], (a, f, name)
        warned += bool(texts)
    fluid = sum(m.gamma(a, f) > m.gamma_f for a in a_s for f in f_s)
    assert fluid >= 4 and warned >= fluid


def test_a_fluid_corner_does_not_split_the_batch(model_batch_calls):
    # issue 28's cost: a batch whose only warning is the fluid regime's is one vectorised
    # call (the warning attributed per point), not bisected down to single points; another
    # warning (method "gumbel"'s) still splits it
    calls = model_batch_calls
    m, a_s, f_s = _fluid_corner()
    assert sum(m.gamma(a, f) > m.gamma_f for a in a_s for f in f_s) >= 4
    outcomes = _model_batch_outcomes(a_s, f_s, method="exact")
    assert calls == [21] and all(o[0] == "done" for o in outcomes)
    calls.clear()
    _model_batch_outcomes(a_s, f_s, method="gumbel")
    assert calls[0] == 21 and len(calls) > 1


def test_a_sweep_with_a_fluid_corner_stores_each_point_and_its_own_warnings(client, tmp_path):
    # the batch's per-point warnings (the fluid regime's, attributed by model_batch) are
    # stored as the points' warnings, not taken for a result: every point of such a batch
    # failed with "results [..., 'warnings'] differ from the sweep's [...]"
    from granex.sweep import open_results, run_sweep

    m, a_s, f_s = _fluid_corner()
    sweep = Sweep(kind="model", axes={"a_s": a_s, "f_s": f_s}, fixed={})
    summary = run_sweep(sweep, client, out=tmp_path / "store", progress=False,
                        batch_size=len(a_s) * len(f_s))
    assert (summary.done, summary.failed) == (21, 0)
    ds = open_results(tmp_path / "store")
    warned = 0
    for i, a in enumerate(a_s):
        for j, f in enumerate(f_s):
            ref, ref_texts = _alone(a_s=a, f_s=f)
            assert str(ds.warnings.values[i, j, 0]) == ref_texts, (a, f)
            assert ds.log_tau.values[i, j, 0] == ref["log_tau"], (a, f)
            warned += bool(ref_texts)
    assert warned >= 4
