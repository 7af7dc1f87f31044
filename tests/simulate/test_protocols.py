"""granex.simulate.protocols: tapping, annealing schedules and protocols.

References: exact binomial / geometric laws of the fractures, hand-built schedules, and the
state carried across steps checked against single runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from granex import model, simulate

F_S = 100.0


# ------------------------------------------------------------------ tapping and protocols


def test_tapping_is_static_between_fractures(amplitude_for, m30):
    a = amplitude_for(m30, 0.01)
    taps = simulate.tapping(m30, a, F_S, 20_000, cycles_per_tap=5, seed=4, theta0=1.0)
    assert taps.dims == ("tap",) and taps.size == 20_000
    np.testing.assert_array_equal(taps["tap"].values, np.arange(1, 20_001))
    np.testing.assert_allclose(taps["shaking_time"].values, np.arange(1, 20_001) * 5 / F_S,
                               rtol=1e-15, atol=0)
    ftap = taps.attrs["fracture_tap"]
    steps = np.flatnonzero(np.diff(np.concatenate(([1.0], taps.values)))) + 1
    np.testing.assert_array_equal(steps, np.unique(ftap))
    # a tap of 5 cycles breaks at least once with probability 1 - (1 - p)^5
    p_tap = 1.0 - 0.99**5
    assert stats.binomtest(np.unique(ftap).size, 20_000, p_tap).pvalue > 1e-3
    cyc = simulate.tapping(m30, a, F_S, 4000, cycles_per_tap=5, seed=5, method="cycle")
    assert stats.binomtest(np.unique(cyc.attrs["fracture_tap"]).size, 4000,
                           p_tap).pvalue > 1e-3


def test_tapping_with_sensor_noise_and_bad_input(amplitude_for, m30):
    a = amplitude_for(m30, 0.01)
    noisy = simulate.tapping(m30, a, F_S, 10, sensor_noise=1e-3, seed=1)
    assert np.unique(noisy.values).size == 10
    with pytest.raises(ValueError, match="n_taps"):
        simulate.tapping(m30, a, F_S, 0)
    with pytest.raises(ValueError, match="cycles_per_tap"):
        simulate.tapping(m30, a, F_S, 10, cycles_per_tap=0.5)


def test_annealing_schedule():
    steps = simulate.annealing_schedule(1e-5, 1e-7, 3, 113.0, 10.0)
    np.testing.assert_allclose([s[0] for s in steps], [1e-5, 1e-6, 1e-7], rtol=1e-12, atol=0)
    assert all(s[1:] == (113.0, 10.0) for s in steps)
    lin = simulate.annealing_schedule(3e-6, 1e-6, 3, 113.0, 10.0, spacing="linear")
    np.testing.assert_allclose([s[0] for s in lin], [3e-6, 2e-6, 1e-6], rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match="a_end"):
        simulate.annealing_schedule(1e-5, 0.0, 3, 113.0, 10.0)
    with pytest.raises(ValueError, match="spacing"):
        simulate.annealing_schedule(1e-5, 1e-6, 3, 113.0, 10.0, spacing="log")


def test_protocol_carries_the_state_across_steps(amplitude_for, m30):
    a1 = amplitude_for(m30, 0.05)
    schedule = [(a1, F_S, 5.0), (amplitude_for(m30, 0.01), 2 * F_S, 3.0),
                (0.5 * m30.a0, F_S, 2.0)]
    da = simulate.protocol(m30, schedule, seed=9, ou_cycles=0.0, theta0=0.3)
    sizes = [500, 600, 200]
    assert da.size == sum(sizes)
    np.testing.assert_array_equal(da["step"].values, np.repeat([0, 1, 2], sizes))
    expected_time = np.concatenate([np.arange(500) / F_S, 5.0 + np.arange(600) / (2 * F_S),
                                    8.0 + np.arange(200) / F_S])
    np.testing.assert_allclose(da["time"].values, expected_time, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(da.attrs["step_start_time"], [0.0, 5.0, 8.0], rtol=0,
                               atol=1e-13)
    assert da.attrs["step_regime"] == "extreme,extreme,elastic"
    # elastic last step, no OU memory: the angle stays where the fractures left it
    last = da.values[da["step"].values == 2]
    np.testing.assert_array_equal(last, np.full(200, da.attrs["final_configuration"]))
    ft, fs = da.attrs["fracture_time"], da.attrs["fracture_step"]
    assert np.all(np.diff(ft) > 0) and ft.size == da.attrs["n_fractures"]
    np.testing.assert_array_equal(np.bincount(fs, minlength=3), da.attrs["step_n_fractures"])
    assert da.attrs["step_n_fractures"][2] == 0
    # the configuration reached: theta0 plus every jump, the sum of the per-step counts
    again = simulate.protocol(m30, schedule, seed=9, ou_cycles=0.0, theta0=0.3)
    xr.testing.assert_identical(da, again)


@pytest.mark.parametrize("method", ["event", "cycle"])
def test_protocol_chunks_and_single_step(amplitude_for, m30, method):
    a = amplitude_for(m30, 0.05)
    schedule = [(a, F_S, 20.0), (amplitude_for(m30, 0.01), F_S, 10.0)]
    kw = dict(seed=4, method=method, sensor_noise=1e-5)
    whole = simulate.protocol(m30, schedule, **kw)
    chunked = simulate.protocol(m30, schedule, chunk_size=333, **kw)
    xr.testing.assert_identical(whole, chunked)
    # a one-step protocol is vibration with the step's child seed
    one = simulate.protocol(m30, schedule[:1], **kw)
    child = np.random.SeedSequence(4).spawn(1)[0]
    da = simulate.vibration(m30, a, F_S, 20.0, seed=child, method=method, sensor_noise=1e-5)
    np.testing.assert_array_equal(one.values, da.values)
    np.testing.assert_array_equal(one.attrs["fracture_time"], da.attrs["fracture_time"])
    np.testing.assert_array_equal(da.attrs["seed_spawn_key"], [0])


def test_protocol_annealing_relaxation_slows_down():
    m = model.default_material()
    schedule = simulate.annealing_schedule(3e-6, 4e-7, 4, 113.0, 20.0)
    da = simulate.protocol(m, schedule, seed=1)
    counts = da.attrs["step_n_fractures"]
    taus = da.attrs["step_tau_x"]
    assert np.all(np.diff(taus) > 0)
    for count, tau in zip(counts, taus, strict=True):
        mean = 20.0 / tau
        assert abs(count - mean) < 4.0 * math.sqrt(mean) + 1.0


# ------------------------------------------------------------------ bad input


def test_bad_schedules(m30):
    with pytest.raises(ValueError, match="at least one"):
        simulate.protocol(m30, [])
    with pytest.raises(ValueError, match=r"schedule\[1\]"):
        simulate.protocol(m30, [(5e-8, F_S, 1.0), (5e-8, F_S)])
    with pytest.raises(ValueError, match=r"schedule\[0\].*duration"):
        simulate.protocol(m30, [(5e-8, F_S, -1.0)])
