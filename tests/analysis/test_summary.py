"""summarize and its Dataset."""

from __future__ import annotations

import io

import numpy as np
import pytest
import xarray as xr

from granex import analysis

FS = 100.0
D = 0.5


@pytest.fixture(scope="module")
def walk():
    rng = np.random.default_rng(21)
    x = np.cumsum(rng.normal(0.0, np.sqrt(2 * D / FS), 2**18))
    return xr.DataArray(
        1e3 * x, dims="time", coords={"time": np.arange(x.size) / FS}, attrs={"units": "mrad"}
    )


@pytest.fixture(scope="module")
def summary(walk):
    # a pure walk: the short lag window is the precise one for D
    return analysis.summarize(walk, lag_range=(0.01, 0.1))


def test_summary_recovers_brownian_truth(summary, walk):
    s = summary
    np.testing.assert_allclose(s.sample_rate, FS, rtol=1e-12, atol=0)
    assert s.units == "mrad" and s.n_samples == 2**18
    np.testing.assert_allclose(s.diffusion.D, D, rtol=0.05, atol=0)
    assert abs(s.fit.alpha - 2.0) < 3 * s.fit.alpha_stderr
    truth = D / (np.pi**2 * s.noise.frequency**2)
    assert abs(s.noise.value - truth) < 3 * s.noise.stderr
    # the pieces agree with the functions called directly
    np.testing.assert_allclose(s.tau_x, analysis.relaxation_time(s.noise.value), rtol=1e-14, atol=0)
    np.testing.assert_allclose(
        s.tau_x_stderr / s.tau_x, s.noise.stderr / s.noise.value, rtol=1e-12, atol=0
    )
    # the blind band starts at the tapered estimate's lowest reliable bin, the 8th
    np.testing.assert_allclose(s.fit.band[0], 8 * s.spectrum.df, rtol=1e-12, atol=0)
    # one band rule by name: the older fixed ones are gone (a band may still be given)
    with pytest.raises(ValueError, match="band must be one of 'blind'"):
        analysis.summarize(walk, band="decade")
    assert s.structure.shape == (1001,)
    np.testing.assert_allclose(s.lags[1], 1 / FS, rtol=1e-12, atol=0)
    assert "tau_x" in s.report()


def test_summary_matches_rad_input(walk, summary):
    x = walk.values * 1e-3
    s = analysis.summarize(x, FS, lag_range=(0.01, 0.1))
    assert s.units == "rad"
    np.testing.assert_allclose(s.fit.alpha, summary.fit.alpha, rtol=1e-9, atol=0)
    np.testing.assert_allclose(s.diffusion.D, summary.diffusion.D, rtol=1e-9, atol=0)
    np.testing.assert_allclose(s.structure, summary.structure, rtol=1e-9, atol=1e-18)


def test_dataset_has_units_everywhere(summary):
    ds = summary.to_dataset()
    for name, var in {**ds.data_vars, **ds.coords}.items():
        assert "units" in var.attrs, name
    np.testing.assert_array_equal(ds["psd"].values, summary.spectrum.psd)
    np.testing.assert_array_equal(ds["frequency"].values, summary.spectrum.f)
    np.testing.assert_array_equal(ds["structure_factor"].values, summary.structure)
    assert float(ds["D"]) == summary.diffusion.D
    assert float(ds["tau_x"]) == summary.tau_x
    assert ds["tau_x"].attrs["units"] == "s"
    assert ds["psd"].attrs["units"] == "rad^2/Hz"
    assert ds.attrs["C_units"] == "mrad^-2 s"
    np.testing.assert_allclose(
        ds["psd_fit"].values, summary.fit(summary.spectrum.f), rtol=1e-14, atol=0
    )
    # the CLI will save it: it must survive a netCDF round trip (netCDF3 in memory here)
    back = xr.load_dataset(io.BytesIO(ds.to_netcdf(engine="scipy")), engine="scipy")
    np.testing.assert_array_equal(back["psd"].values, ds["psd"].values)
    assert back["D"].attrs["units"] == "rad^2/s"


def test_summary_options(walk):
    s = analysis.summarize(
        walk, band=(0.05, 0.5), at=0.2, max_lag=50, lag_range=(0.01, 0.05), C=1000.0
    )
    assert s.fit.band == (0.05, 0.5)
    assert s.noise.frequency == 0.2
    assert s.structure.shape == (51,)
    np.testing.assert_allclose(s.diffusion.lag_range, (0.01, 0.05), rtol=1e-9, atol=0)
    np.testing.assert_allclose(s.tau_x, 1 / (1000.0 * s.noise.value * 1e6), rtol=1e-14, atol=0)


@pytest.mark.parametrize(
    ("theta", "kwargs", "match"),
    [
        (np.zeros(5000), {}, "constant"),
        (np.r_[np.nan, np.arange(4999.0)], {"gaps": "raise"}, "NaN"),
        (np.arange(10.0), {}, "at least 16"),
        (np.arange(5000.0), {"sample_rate": -1.0}, "sample_rate must be > 0"),
        (np.arange(5000.0), {"band": (1e-6, 1.0)}, "outside the resolved"),
    ],
)
def test_summary_bad_input(theta, kwargs, match):
    kwargs = {"sample_rate": FS, **kwargs}
    with pytest.raises(ValueError, match=match):
        analysis.summarize(theta, **kwargs)


def test_nonuniform_time_coordinate_is_refused():
    t = np.cumsum(np.random.default_rng(3).uniform(0.5, 1.5, 5000))
    da = xr.DataArray(
        np.random.default_rng(4).normal(size=5000).cumsum(), dims="time", coords={"time": t}
    )
    with pytest.raises(ValueError, match="not uniformly sampled"):
        analysis.summarize(da)


@pytest.mark.parametrize("unit", ["nrad", "urad", "deg"])
def test_summary_takes_every_angle_unit_its_docstring_lists(walk, summary, unit):
    # one table of angle units (granex.units.ANGLE_UNITS): what granex analyze --units takes,
    # summarize takes too; the factor to rad written out here, not read from granex
    to_rad = {"nrad": 1e-9, "urad": 1e-6, "deg": np.pi / 180}[unit]
    s = analysis.summarize(walk.values * 1e-3 / to_rad, FS, units=unit, lag_range=(0.01, 0.1))
    assert s.units == unit
    np.testing.assert_allclose(s.diffusion.D, summary.diffusion.D, rtol=1e-9, atol=0)


def test_json_record_and_dataset_hold_the_same_scalars(summary):
    # one field list (AnalysisSummary.scalars) for analysis.nc and analysis.json: every 0-d
    # variable of the Dataset is in the record with its value, and no other result is
    from granex.workflows.records import analysis_record

    ds, rec = summary.to_dataset(), analysis_record(summary)
    scalars = {k: float(v) for k, v in ds.data_vars.items() if v.ndim == 0}
    not_results = {"sample_rate", "n_samples", "n_missing", "resonance_frequency", "ring_down"}
    numbers = {k for k, v in rec.items() if k not in not_results and (
        (isinstance(v, float | int) and not isinstance(v, bool)) or (v is None and k in scalars))}
    assert numbers == set(scalars)
    for name, value in scalars.items():
        assert rec[name] == (None if np.isnan(value) else value), name
