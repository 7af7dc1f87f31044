"""Cross-checks that speak (AnalysisWarning) and absurd inputs refused through the API."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import xarray as xr

from granex import analysis
from granex.errors import AnalysisWarning, GranexWarning

GOOD = {
    "D": 1e-7, "D_stderr": 1e-8, "D_spectrum": 1.05e-7, "D_spectrum_stderr": 5e-9,
    "alpha": 2.01, "alpha_stderr": 0.02, "band": (0.2, 10.0), "band_points": 300,
    "band_limit": "resonance", "resonance": 40.0, "n_jumps": 300.0, "curvature_z": 0.5,
    "lag_range": (1.0, 10.0),
}


def codes(ws):
    return [w.code for w in ws]


def test_a_good_analysis_passes_every_check():
    assert analysis.cross_checks(**GOOD) == []
    assert issubclass(AnalysisWarning, GranexWarning)


@pytest.mark.parametrize(
    ("change", "code", "match"),
    [
        ({"D": -1e-9}, "D_nonpositive", "D = -1e-09 rad\\^2/s <= 0"),
        ({"D": 2e-7}, "D_mismatch", "differ by"),
        ({"alpha": 1.5}, "alpha", "sigma from 2"),
        ({"band_points": 6}, "band_points", "only 6 spectral ordinates"),
        ({"band": (5.0, 20.0)}, "band_resonance", "reaches the oscillator's resonance"),
        ({"band_limit": "minimum", "resonance": None}, "band_minimum", "no band above"),
        ({"n_jumps": 8.0}, "few_jumps", "about 8 jumps"),
        ({"n_jumps": float("nan")}, "few_jumps", "an unknown number of jumps"),
        ({"curvature_z": -5.0}, "curvature", "S\\(t\\) is curved"),
    ],
)
def test_each_check_names_the_problem_and_what_to_do(change, code, match):
    ws = analysis.cross_checks(**{**GOOD, **change})
    assert codes(ws) == [code]
    assert isinstance(ws[0], AnalysisWarning)
    with pytest.raises(AnalysisWarning, match=match):
        raise ws[0]


def test_summarize_returns_and_emits_its_warnings(lab_record):
    # white noise is no walk: the slope check and D speak
    x = np.random.default_rng(1).normal(0.0, 1e-4, 2**16)
    with pytest.warns(AnalysisWarning) as rec:
        s = analysis.summarize(x, 1000.0)
    assert "alpha" in codes(s.warnings)
    assert [str(w.message) for w in rec] == [str(w) for w in s.warnings]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = analysis.summarize(x, 1000.0, warn=False)
    assert codes(quiet.warnings) == codes(s.warnings)
    assert "WARNING: the spectral slope" in quiet.report()


def test_a_window_on_the_ring_down_is_flagged(lab_record):
    x, truth = lab_record(600.0, tau=5.0, seed=21)
    with pytest.warns(AnalysisWarning):
        s = analysis.summarize(x, 1000.0, lag_range=(0.002, 0.05))
    assert {"D_mismatch", "curvature"} & set(codes(s.warnings))


def test_few_jumps_and_a_short_record_are_flagged(lab_record):
    x, _ = lab_record(600.0, tau=100.0, seed=22)
    with pytest.warns(AnalysisWarning):
        s = analysis.summarize(x, 1000.0)
    assert "few_jumps" in codes(s.warnings)
    # 3 s at 1 kHz: the band cannot get below a quarter of the 40 Hz resonance
    y, _ = lab_record(3.0, tau=0.5, seed=23, shaking=None)
    with pytest.warns(AnalysisWarning):
        s = analysis.summarize(y, 1000.0)
    assert {"band_resonance", "band_minimum", "band_points"} & set(codes(s.warnings))


@pytest.mark.parametrize("attr", ["milliradian", "degrees", "", "radians", 3])
def test_unknown_units_attribute_is_an_error(attr):
    da = xr.DataArray(np.cumsum(np.ones(4096)) % 7, dims="time",
                      coords={"time": np.arange(4096) / 100.0}, attrs={"units": attr})
    with pytest.raises(ValueError, match="not an angle unit granex knows"):
        analysis.summarize(da)


def test_known_units_attribute_is_converted():
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.normal(0, 1e-5, 2**15))
    t = np.arange(x.size) / 100.0
    rad = analysis.summarize(x, 100.0, warn=False)
    for attr, factor in (("mrad ", 1e3), ("urad", 1e6), ("deg", 180 / np.pi)):
        da = xr.DataArray(x * factor, dims="time", coords={"time": t}, attrs={"units": attr})
        s = analysis.summarize(da, warn=False)
        assert s.units == attr.strip()
        np.testing.assert_allclose(s.noise.value, rad.noise.value, rtol=1e-9, atol=0)


def test_absurd_scales_are_refused_or_flagged():
    x = np.cumsum(np.random.default_rng(4).normal(0, 1e-4, 2**14))
    with pytest.raises(ValueError, match="leave the float range"):
        analysis.summarize(x * 1e155, 100.0)
    with pytest.warns(AnalysisWarning, match="theta spans"):
        analysis.summarize(x * 1e6, 100.0)
    # a time step of 1e-300 s is refused; 1e-13 s (10 THz) is flagged, with finite numbers
    with pytest.raises(ValueError, match="a time step of 1e-300 s"):
        analysis.summarize(x, 1e300)
    with pytest.warns(AnalysisWarning, match="sample rate 1e\\+13 Hz is implausible"):
        s = analysis.summarize(x, 1e13)
    assert 0 < s.tau_x < np.inf and np.isfinite(s.amplitude) and s.amplitude > 0
    with pytest.raises(ValueError, match="above the Nyquist frequency"):
        analysis.summarize(x, 100.0, at=1e9)
    with pytest.raises(ValueError, match="complex"):
        analysis.summarize(x + 1j * x, 100.0)


def test_repr_is_short_and_report_is_detailed(lab_record):
    x, _ = lab_record(120.0, tau=1.0, seed=24)
    s = analysis.summarize(x, 1000.0, warn=False)
    for obj in (s, s.spectrum, s.diffusion, s.fit, s.jumps, s.lines):
        text = repr(obj)
        assert len(text) < 600 and "array(" not in text, text
    rep = s.report()
    assert "resonance at" in rep and "lines masked at" in rep and "jumps: about" in rep


def test_the_D_check_takes_the_one_sided_systematic_below_only():
    # D 5 sigma below the spectrum's: a corner too slow to detect (systematic 6e-8) explains
    # it; 5 sigma above, it cannot (a hidden corner reads D low, never high)
    sig = np.hypot(1e-8, 5e-9)
    low = {**GOOD, "D": 1.05e-7 - 5 * sig, "D_systematic_up": 6e-8}
    assert "D_mismatch" in codes(analysis.cross_checks(**{**low, "D_systematic_up": 0.0}))
    assert "D_mismatch" not in codes(analysis.cross_checks(**low))
    high = {**low, "D": 1.05e-7 + 5 * sig}
    assert "D_mismatch" in codes(analysis.cross_checks(**high))
    # a systematic too small to explain it is named in the warning
    (w,) = [w for w in analysis.cross_checks(**{**low, "D_systematic_up": 1e-9})
            if w.code == "D_mismatch"]
    assert "one-sided systematic +1e-09 included" in str(w)
