"""granex.simulate.shaking: the model -> engine adapter (shaking_engine, regimes, methods).

References: the engine run directly on the same seed, the model's own tau0 and probabilities.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from granex import model, simulate
from granex.errors import FluidRegimeWarning
from granex.simulate.engine import run_engine

F_S = 100.0


# ------------------------------------------------------------------ output


@pytest.mark.parametrize("method", ["event", "cycle"])
def test_vibration_runs_the_engine_of_shaking_engine(amplitude_for, m30, method):
    a = amplitude_for(m30, 0.02)
    kw = dict(jump=2e-3, sensor_noise=1e-5, method=method, ou_cycles=3.0)
    da = simulate.vibration(m30, a, F_S, 30.0, sample_rate=2 * F_S, seed=12, theta0=0.1, **kw)
    eng = simulate.shaking_engine(m30, a, F_S, 2 * F_S, **kw)
    assert eng.sigma == m30.sigma(a) and eng.jump == 2e-3 and eng.ou_time == 3.0 / F_S
    np.testing.assert_allclose([eng.attempt_time, eng.sample_interval],
                               [1 / F_S, 1 / (2 * F_S)], rtol=1e-14, atol=0)
    res = run_engine(eng, 6000, np.random.SeedSequence(12), theta0=0.1)
    np.testing.assert_array_equal(res.theta, da.values)
    np.testing.assert_allclose(res.fracture_attempt / F_S, da.attrs["fracture_time"],
                               rtol=1e-14, atol=0)


# ------------------------------------------------------------------ regimes


def test_fluid_regime_warns(m30):
    a_fluid = 2.0 * 9.81 / (2 * math.pi * F_S) ** 2  # Gamma = 2
    with pytest.warns(FluidRegimeWarning, match="fluid"):
        da = simulate.vibration(m30, a_fluid, F_S, 0.5, seed=1)
    assert da.attrs["regime"] == "fluid"


# ------------------------------------------------------------------ recovered truth


def test_fixed_attempt_time(amplitude_for, m30):
    m = model.ExtremeEventModel(a0=1e-8, theta_el=1e-4, theta_f=1e-3, n=30, attempt=0.05)
    a = amplitude_for(m, 0.02)
    da = simulate.vibration(m, a, F_S, 2000.0, seed=3)
    ft = da.attrs["fracture_time"]
    np.testing.assert_allclose(ft / 0.05, np.rint(ft / 0.05), rtol=0, atol=1e-6)
    mean = 2000.0 / m.tau(a, F_S)
    assert abs(ft.size - mean) < 4.0 * math.sqrt(mean)
    # 5 samples per attempt: the fracture of attempt j is first seen by sample 5 j
    res = run_engine(simulate.shaking_engine(m, a, F_S), da.size,
                              np.random.SeedSequence(3))
    np.testing.assert_array_equal(res.fracture_sample, 5 * res.fracture_attempt)
    np.testing.assert_allclose(res.fracture_attempt * 0.05, ft, rtol=1e-14, atol=0)


# ------------------------------------------------------------------ bad input


def test_cycle_method_needs_an_integer_number_of_fluctuations():
    walk = model.ExtremeEventModel(a0=1e-8, theta_el=1e-4, theta_f=1e-3, coupling="walk")
    with pytest.raises(ValueError, match="integer number of fluctuations"):
        simulate.vibration(walk, 2.55e-8, F_S, 1.0, method="cycle")
    # an integer N works: a_s = 4 a0 gives N = 3
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate.vibration(walk, 4e-8, F_S, 1.0, method="cycle", seed=1)
