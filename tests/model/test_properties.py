"""Property tests of granex.model: never NaN, monotone, consistent across methods and shapes."""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from granex import evt
from granex.errors import AsymptoticValidityWarning, FluidRegimeWarning
from granex.model import ExtremeEventModel, default_material

PARENTS = [evt.Gaussian(), evt.Laplace(), evt.StretchedExponential(0.5),
           evt.StretchedExponential(0.95), evt.StudentT(3.0)]

materials = st.builds(
    ExtremeEventModel,
    a0=st.floats(1e-10, 1e-6),
    theta_el=st.floats(1e-6, 1e-3),
    theta_f=st.floats(1e-5, 1e-1),
    n=st.floats(1.0, 1e12),
    parent=st.sampled_from(PARENTS),
)


@settings(max_examples=60, deadline=None)
@given(m=materials, rel=st.lists(st.floats(0.0, 1e6), min_size=1, max_size=20),
       f_s=st.floats(1.0, 1e3))
def test_exact_log_tau_is_never_nan_and_decreases_with_amplitude(m, rel, f_s):
    # amplitudes from 0 up to a0 (1 + 1e6), sorted; the elastic ones give +inf
    a_s = np.sort(m.a0 * np.asarray(rel))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FluidRegimeWarning)
        warnings.simplefilter("error", RuntimeWarning)
        lt = m.log_tau(a_s, f_s)
        ls = m.log_fracture_probability(a_s)
    assert not np.isnan(lt).any() and not np.isnan(ls).any()
    elastic = a_s <= m.a0
    assert np.all(lt[elastic] == np.inf) and np.all(ls[elastic] == -np.inf)
    assert np.all(np.isfinite(lt[~elastic])) and np.all(ls[~elastic] <= 0.0)
    # ln tau >= ln tau0 (S <= 1), and non-increasing in a_s
    assert np.all(lt[~elastic] >= -np.log(f_s) - 1e-12)
    finite = lt[~elastic]
    assert np.all(np.diff(finite) <= 1e-9 * np.maximum(1.0, np.abs(finite[1:])))


@settings(max_examples=40, deadline=None)
@given(m=materials, rel=st.lists(st.floats(1e-6, 1e6), min_size=1, max_size=10))
def test_asymptotic_methods_are_never_nan(m, rel):
    if m.n <= 1.0:
        m = ExtremeEventModel(a0=m.a0, theta_el=m.theta_el, theta_f=m.theta_f, n=2.0,
                              parent=m.parent)
    a_s = m.a0 * np.concatenate([[0.5, 1.0], 1.0 + np.asarray(rel)])
    for method in ("gumbel", "paper"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AsymptoticValidityWarning)
            warnings.simplefilter("ignore", FluidRegimeWarning)
            warnings.simplefilter("error", RuntimeWarning)
            lt = m.log_tau(a_s, 100.0, method=method)
        assert not np.isnan(lt).any()
        assert lt[0] == np.inf and lt[1] == np.inf
        assert np.all(np.isfinite(lt[2:]))


def test_methods_agree_on_shapes_and_elastic_points_with_mixed_inputs():
    m = ExtremeEventModel(a0=1e-8, theta_el=1e-4, theta_f=1e-3, coupling="walk")
    a_s = np.array([[0.0, 1e-8], [5e-8, 2e-7]])
    f_s = np.array([50.0, 113.0])
    for method in ("exact", "gumbel", "paper"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AsymptoticValidityWarning)
            lt = m.log_tau(a_s, f_s, method=method)
        assert lt.shape == (2, 2)
        np.testing.assert_array_equal(lt[0], np.inf)
        assert np.all(np.isfinite(lt[1]))


def test_fixed_attempt_broadcasts_against_frequency():
    m = ExtremeEventModel(a0=1e-8, theta_el=1e-4, theta_f=1e-3, n=10.0, attempt=0.5)
    lt = m.log_tau(np.array([1e-7, 1e-6, 1e-5]), np.array([[10.0], [20.0]]))
    assert lt.shape == (2, 3)
    np.testing.assert_allclose(lt[0], lt[1], rtol=1e-15)
    np.testing.assert_allclose(lt[0], np.log(0.5) - m.log_fracture_probability(
        np.array([1e-7, 1e-6, 1e-5])), rtol=1e-15)


def test_fluid_warning_counts_the_broadcast_points():
    m = default_material()
    with pytest.warns(FluidRegimeWarning, match=r"^3 point\(s\) lie in the fluid regime"):
        m.log_tau(np.array([1e-6, 1e-4]), np.array([50.0, 113.0, 400.0]).reshape(3, 1))


def test_model_pickles_and_compares():
    m = default_material()
    m2 = pickle.loads(pickle.dumps(m))
    assert m2 == m and hash(m2) == hash(m)
    np.testing.assert_array_equal(m2.log_tau([1e-7, 1e-6], 113.0), m.log_tau([1e-7, 1e-6], 113.0))


def test_huge_n_and_tiny_excess_stay_finite():
    m = ExtremeEventModel(a0=1e-8, theta_el=1e-4, theta_f=1e-3, n=1e15)
    a_s = np.array([np.nextafter(1e-8, 1.0), 1.0000001e-8, 1e-3])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FluidRegimeWarning)
        warnings.simplefilter("error", RuntimeWarning)
        lt = m.log_tau(a_s, 10.0)
        t = m.tau(a_s, 10.0)
    assert np.all(np.isfinite(lt))
    assert t[0] == np.inf  # e^(ln tau) beyond the float range: honest inf, no warning
    assert lt[0] > 1e10
