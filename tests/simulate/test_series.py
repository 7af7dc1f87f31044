"""granex.simulate.series with the model: vibration, chunks, regimes, recovered truth.

References: the model's own tau_x and D (ground truth of the synthetic series), exact
binomial / Poisson / geometric laws, brute-force MSD, scipy's Welch spectrum, and the
bit-identity of seeded, chunked generation.
"""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest
import xarray as xr
from scipy import optimize, stats
from scipy.signal import welch

import granex
from granex import model, simulate

F_S = 100.0


# ------------------------------------------------------------------ output


def test_vibration_output_and_attributes(amplitude_for, m30):
    a = amplitude_for(m30, 0.01)
    da = simulate.vibration(m30, a, F_S, 20.0, seed=5, sensor_noise=1e-6)
    assert isinstance(da, xr.DataArray)
    assert da.name == "theta" and da.dims == ("time",) and da.shape == (2000,)
    np.testing.assert_allclose(da["time"].values, np.arange(2000) / F_S, rtol=1e-15, atol=0)
    assert da["time"].attrs["units"] == "s"
    at = da.attrs
    for key in ("a_s", "f_s", "duration", "sample_rate", "jump", "sensor_noise", "ou_cycles",
                "ou_time", "theta0", "method", "seed", "tau_x", "D", "sigma", "threshold",
                "fracture_probability", "log_fracture_probability", "tau0", "regime",
                "n_fractures", "fracture_time", "units", "granex_version", "model_a0",
                "model_theta_el", "model_theta_f", "model_n", "model_parent"):
        assert key in at, key
    assert at["units"] == "rad" and at["granex_version"] == granex.__version__
    assert at["method"] == "event" and at["seed"] == 5 and at["regime"] == "extreme"
    assert at["jump"] == m30.theta_f and at["sample_rate"] == F_S
    np.testing.assert_allclose(at["tau_x"], m30.tau(a, F_S), rtol=1e-12, atol=0)
    np.testing.assert_allclose(at["D"], m30.theta_f**2 / (2.0 * m30.tau(a, F_S)), rtol=1e-12,
                               atol=0)
    np.testing.assert_allclose(at["sigma"], m30.sigma(a), rtol=1e-15, atol=0)
    np.testing.assert_allclose(at["fracture_probability"], 0.01, rtol=1e-10, atol=0)
    ft = at["fracture_time"]
    assert ft.size == at["n_fractures"] > 0
    assert np.all(np.diff(ft) > 0) and ft[0] > 0 and ft[-1] <= 20.0


def test_stroboscopic_default_and_other_rates(amplitude_for, m30):
    a = amplitude_for(m30, 0.01)
    fast = simulate.vibration(m30, a, F_S, 2.0, sample_rate=4 * F_S, seed=1)
    assert fast.size == 800 and fast.attrs["sample_rate"] == 4 * F_S
    slow = simulate.vibration(m30, a, F_S, 2.0, sample_rate=F_S / 10, seed=1)
    assert slow.size == 20
    # the duration is rounded to whole samples: 0.3 s at 10 Hz holds 3 samples
    assert simulate.vibration(m30, a, F_S, 0.3, sample_rate=10.0, seed=1).size == 3


def test_same_seed_same_series_and_seed_none_is_recorded(amplitude_for, m30):
    a = amplitude_for(m30, 0.05)
    x = simulate.vibration(m30, a, F_S, 10.0, seed=3, sensor_noise=1e-5)
    y = simulate.vibration(m30, a, F_S, 10.0, seed=3, sensor_noise=1e-5)
    xr.testing.assert_identical(x, y)
    z = simulate.vibration(m30, a, F_S, 10.0, seed=4, sensor_noise=1e-5)
    assert not np.array_equal(x.values, z.values)
    free = simulate.vibration(m30, a, F_S, 10.0, sensor_noise=1e-5)
    again = simulate.vibration(m30, a, F_S, 10.0, seed=int(free.attrs["seed"]),
                               sensor_noise=1e-5)
    np.testing.assert_array_equal(free.values, again.values)


@pytest.mark.parametrize("method", ["event", "cycle"])
@pytest.mark.parametrize("chunk_size", [1000, 3333, 20_000])
def test_iter_vibration_concatenates_to_vibration_bit_for_bit(amplitude_for, m30, method,
                                                              chunk_size):
    a = amplitude_for(m30, 0.02)
    kw = dict(seed=17, method=method, sensor_noise=1e-5, theta0=0.1)
    whole = simulate.vibration(m30, a, F_S, 100.0, **kw)
    chunks = list(simulate.iter_vibration(m30, a, F_S, 100.0, chunk_size=chunk_size, **kw))
    assert max(c.size for c in chunks) == min(chunk_size, whole.size)
    joined = xr.concat(chunks, dim="time")
    np.testing.assert_array_equal(joined.values, whole.values)
    np.testing.assert_array_equal(joined["time"].values, whole["time"].values)
    np.testing.assert_array_equal(
        np.concatenate([c.attrs["fracture_time"] for c in chunks]), whole.attrs["fracture_time"])
    chunked = simulate.vibration(m30, a, F_S, 100.0, chunk_size=chunk_size, **kw)
    np.testing.assert_array_equal(chunked.values, whole.values)


def test_chunked_generation_holds_one_chunk_at_a_time(amplitude_for, m30):
    a = amplitude_for(m30, 0.05)
    n, chunk = 1_000_000, 100_000
    kw = dict(seed=2, sensor_noise=1e-5)
    for _ in simulate.iter_vibration(m30, a, F_S, 1000 / F_S, chunk_size=100, **kw):
        pass  # warm up (imports, caches) outside the measurement
    total = 0.0
    tracemalloc.start()
    try:
        for c in simulate.iter_vibration(m30, a, F_S, n / F_S, chunk_size=chunk, **kw):
            total += float(c.values[-1])
            del c
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    chunk_bytes = 8 * chunk
    # one chunk (theta + time) held by the caller plus the next chunk's temporaries,
    # against 16 chunks' worth for the whole series with its time axis
    assert peak < 6 * chunk_bytes, peak / chunk_bytes
    assert math.isfinite(total)


def test_vibration_dataset_matches_vibration_and_round_trips_netcdf(amplitude_for, m30, tmp_path):
    a = amplitude_for(m30, 0.02)
    da = simulate.vibration(m30, a, F_S, 50.0, seed=8)
    ds = simulate.vibration_dataset(m30, a, F_S, 50.0, seed=8)
    np.testing.assert_array_equal(ds["theta"].values, da.values)
    np.testing.assert_array_equal(ds["fracture_time"].values, da.attrs["fracture_time"])
    assert ds.sizes["fracture"] == da.attrs["n_fractures"]
    jumps = ds["fracture_jump"].values
    chi2 = float(np.sum(jumps**2) / m30.theta_f**2)  # Gaussian jumps of rms theta_f
    assert 1e-3 < stats.chi2(jumps.size).cdf(chi2) < 1 - 1e-3
    path = tmp_path / "series.nc"
    ds.to_netcdf(path, engine="netcdf4")
    back = xr.load_dataset(path, engine="netcdf4")
    np.testing.assert_array_equal(back["theta"].values, ds["theta"].values)
    np.testing.assert_array_equal(back["fracture_time"].values, ds["fracture_time"].values)
    assert back.attrs["tau_x"] == ds.attrs["tau_x"]
    path2 = tmp_path / "theta.nc"
    da.to_netcdf(path2, engine="netcdf4")
    back2 = xr.load_dataarray(path2, engine="netcdf4")
    np.testing.assert_array_equal(back2.attrs["fracture_time"], da.attrs["fracture_time"])


# ------------------------------------------------------------------ regimes


@pytest.mark.parametrize("method", ["event", "cycle"])
def test_elastic_regime_is_a_constant_angle_without_events(m30, tmp_path, method):
    da = simulate.vibration(m30, 0.5 * m30.a0, F_S, 30.0, seed=1, theta0=0.2, method=method)
    assert da.attrs["regime"] == "elastic"
    assert da.attrs["n_fractures"] == 0 and da.attrs["fracture_time"].size == 0
    assert da.attrs["tau_x"] == math.inf and da.attrs["D"] == 0.0
    np.testing.assert_array_equal(da.values, np.full(3000, 0.2))
    noisy = simulate.vibration(m30, m30.a0, F_S, 30.0, seed=1, sensor_noise=1e-4)
    chi2 = float(np.sum(noisy.values**2) / 1e-8)
    assert 1e-3 < stats.chi2(noisy.size).cdf(chi2) < 1 - 1e-3
    ds = simulate.vibration_dataset(m30, 0.5 * m30.a0, F_S, 30.0, seed=1)
    ds.to_netcdf(tmp_path / "elastic.nc", engine="netcdf4")
    assert xr.load_dataset(tmp_path / "elastic.nc", engine="netcdf4").attrs["tau_x"] == math.inf


# ------------------------------------------------------------------ recovered truth


def test_event_and_cycle_methods_agree(amplitude_for, waits, m30):
    a = amplitude_for(m30, 0.01)
    ev = simulate.vibration(m30, a, F_S, 400.0, seed=10, method="event")
    cy = simulate.vibration(m30, a, F_S, 400.0, seed=11, method="cycle")
    n_e, n_c = ev.attrs["n_fractures"], cy.attrs["n_fractures"]
    cycles = 40_000
    for count in (n_e, n_c):
        assert stats.binomtest(count, cycles, 0.01).pvalue > 1e-3
    assert stats.binomtest(n_c, n_c + n_e, 0.5).pvalue > 1e-3
    w_e = waits(ev.attrs["fracture_time"], 1 / F_S)
    w_c = waits(cy.attrs["fracture_time"], 1 / F_S)
    assert stats.ks_2samp(w_e, w_c).pvalue > 1e-3
    # the waiting times in cycles against the geometric law itself (chi-square on deciles)
    edges = np.unique(np.ceil(stats.geom(0.01).ppf(np.linspace(0, 1, 11)[1:-1])))
    expected_cdf = np.diff(np.concatenate(([0.0], stats.geom(0.01).cdf(edges), [1.0])))
    for w in (w_e, w_c):
        observed = np.bincount(np.searchsorted(edges, w, side="left"), minlength=edges.size + 1)
        assert stats.chisquare(observed, expected_cdf * w.size).pvalue > 1e-3


@pytest.mark.parametrize("sample_rate", [F_S, F_S / 10, 3.3 * F_S])
def test_event_rate_matches_the_model(sample_rate):
    m = model.default_material()
    f_s = 113.0
    a = optimize.brentq(lambda x: m.log_tau(x, f_s) - math.log(0.5), 2e-8, 1e-5)
    duration = 2000.0
    da = simulate.vibration(m, a, f_s, duration, sample_rate=sample_rate, seed=6)
    mean = da.attrs["duration"] / m.tau(a, f_s)
    assert abs(da.attrs["n_fractures"] - mean) < 4.0 * math.sqrt(mean)


def test_msd_slope_and_low_frequency_spectrum_match_d(amplitude_for, m30):
    a = amplitude_for(m30, 0.1)
    lags = np.arange(10, 101, 10)  # beyond the OU relaxation (1 cycle), up to 10 tau_x
    slopes, levels = [], []
    for seed in range(4):
        da = simulate.vibration(m30, a, F_S, 1e4, seed=seed)
        x, d = da.values, da.attrs["D"]
        msd = np.array([np.mean((x[lag:] - x[:-lag]) ** 2) for lag in lags])
        slopes.append(np.polyfit(lags / F_S, msd, 1)[0] / (2.0 * d))
        f, psd = welch(x, fs=F_S, nperseg=2**14, detrend="linear")
        band = (f >= 0.05) & (f <= 0.5)
        levels.append(np.mean(psd[band] * np.pi**2 * f[band] ** 2 / d))
    # replicate scatter of one series is 1.8 % for both: the mean of 4 within 4.5 %
    np.testing.assert_allclose(np.mean(slopes), 1.0, rtol=0.045, atol=0)
    np.testing.assert_allclose(np.mean(levels), 1.0, rtol=0.045, atol=0)


def test_analysis_recovers_d_from_a_simulated_series(amplitude_for, m30):
    # the interface the sweep and reproduce pipelines use: the DataArray goes straight in
    from granex import analysis

    a = amplitude_for(m30, 0.1)
    da = simulate.vibration(m30, a, F_S, 1e4, seed=1)
    res = analysis.diffusion_coefficient(da, lag_range=(0.1, 1.0))
    assert abs(res.D - da.attrs["D"]) < 4.0 * res.stderr


def test_ou_plateau_of_the_msd(amplitude_for, m30):
    # with fractures rare, the MSD at lags beyond tau_ou is the OU plateau 2 sigma^2
    a = amplitude_for(m30, 1e-6)
    da = simulate.vibration(m30, a, F_S, 2000.0, seed=2, ou_cycles=2.0)
    x, sigma = da.values, da.attrs["sigma"]
    lag = 40  # 20 OU times: exp(-20) of the plateau is left to reach
    msd = np.mean((x[lag:] - x[:-lag]) ** 2)
    np.testing.assert_allclose(msd, 2.0 * sigma**2, rtol=0.03, atol=0)


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"duration": -1.0}, "duration"),
        ({"duration": 0.0}, "duration"),
        ({"duration": 0.001}, "duration must cover"),
        ({"sample_rate": 0.0}, "sample_rate"),
        ({"sample_rate": -5.0}, "sample_rate"),
        ({"a_s": -1e-7}, "a_s"),
        ({"f_s": 0.0}, "f_s"),
        ({"method": "exact"}, "method"),
        ({"jump": -1.0}, "jump"),
        ({"sensor_noise": -1.0}, "sensor_noise"),
        ({"ou_cycles": -1.0}, "ou_cycles"),
        ({"chunk_size": 0}, "chunk_size"),
        ({"duration": float("nan")}, "duration"),
    ],
)
def test_bad_input_names_the_argument(m30, kwargs, match):
    args = dict(a_s=5e-8, f_s=F_S, duration=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        simulate.vibration(m30, **args)


def test_bad_input_of_iter_vibration_is_raised_at_once(m30):
    with pytest.raises(ValueError, match="sample_rate"):
        simulate.iter_vibration(m30, 5e-8, F_S, 1.0, sample_rate=-1.0)
