"""effective_temperature: T_eff of thermal and jump-driven records; tables; bad input."""

import numpy as np
import pytest

from granex import instrument

from .conftest import K

T = 2e-9
FS = 200.0


@pytest.fixture(scope="module")
def thermal_record():
    osc = instrument.TorsionOscillator(inertia=3.2e-6, stiffness=K, damping=2e-5,
                                       medium_stiffness=0.025, medium_tau=0.5)
    return osc, osc.simulate(1000.0, FS, temperature=T, seed=8)


def test_teff_of_a_thermal_record_is_its_temperature(thermal_record):
    osc, rec = thermal_record
    res = instrument.effective_temperature(rec, None, osc.susceptibility)
    assert res.value == pytest.approx(T, rel=0.05)
    assert abs(res.value - T) < 4 * res.stderr
    assert res.band[0] > 0 and res.band[1] == pytest.approx(FS / 4)
    assert res.frequency.shape == res.T_eff.shape == res.T_eff_stderr.shape
    # flat across the band: each decade agrees
    for lo, hi in [(0.1, 1.0), (1.0, 10.0), (10.0, 50.0)]:
        sel = (res.frequency >= lo) & (res.frequency < hi)
        assert res.T_eff[sel].mean() == pytest.approx(T, rel=0.05)


def test_teff_from_a_measured_table(thermal_record):
    osc, rec = thermal_record
    f_tab = np.geomspace(0.05, 60.0, 400)
    res = instrument.effective_temperature(rec, None, (f_tab, osc.susceptibility(f_tab)))
    assert res.value == pytest.approx(T, rel=0.05)
    assert res.band[0] >= 0.05


def test_teff_of_jumps_is_k_g_j2_over_2():
    osc = instrument.TorsionOscillator(inertia=3.2e-6, stiffness=K, medium_stiffness=0.025,
                                       medium_tau=0.5, jump=7.6e-4, jump_time=0.5)
    rec = osc.simulate(2000.0, FS, seed=9)
    res = instrument.effective_temperature(rec, None, osc.susceptibility, band=(0.5, 10.0))
    n = rec.attrs["n_fractures"]
    # the level of N jumps fluctuates by ~sqrt(3/N) (3 %) on top of the spectral error
    assert res.value == pytest.approx(0.025 * 7.6e-4**2 / 2, rel=4 * np.sqrt(3 / n))


def test_bad_susceptibility_tables(thermal_record):
    _, rec = thermal_record
    f = np.geomspace(0.1, 10, 20)
    with pytest.raises(ValueError, match="no loss"):
        instrument.effective_temperature(rec, None, (f, 1.0 / (K + 0j) * np.ones(20)))
    with pytest.raises(ValueError, match="changes sign"):
        chi = np.where(f > 1, 1 - 1j, 1 + 1j)
        instrument.effective_temperature(rec, None, (f, chi))
    with pytest.raises(ValueError, match="same length"):
        instrument.effective_temperature(rec, None, (f, np.ones(5) - 1j))
    with pytest.raises(ValueError, match="callable chi"):
        instrument.effective_temperature(rec, None, 3.0)
    with pytest.raises(ValueError, match="no spectral bin"):
        instrument.effective_temperature(rec, None, (f, np.ones(20) - 1j), band=(50.0, 60.0))
    with pytest.raises(ValueError, match="Im chi = 0"):
        instrument.effective_temperature(rec, None, lambda x: np.ones_like(x) + 0j)


def test_non_fdt_noise_is_flagged():
    from granex.errors import NonFlatTemperatureWarning

    # jumps heat the medium only; the intrinsic damping stays at T = 0: near the resonance
    # the loss is the damping's and T_eff falls
    osc = instrument.TorsionOscillator(inertia=3.2e-6, stiffness=K, damping=2e-4,
                                       medium_stiffness=0.025, medium_tau=0.5, jump=7.6e-4,
                                       jump_time=0.5)
    rec = osc.simulate(1000.0, FS, seed=3)
    with pytest.warns(NonFlatTemperatureWarning, match="not flat"):
        res = instrument.effective_temperature(rec, None, osc.susceptibility)
    assert res.slope < 0
    expect = osc.noise_temperature(res.frequency, 0.0)
    n = rec.attrs["n_fractures"]
    assert np.mean(res.T_eff / expect) == pytest.approx(1.0, rel=4 * np.sqrt(3 / n))


def test_flat_teff_does_not_warn(thermal_record):
    import warnings

    osc, rec = thermal_record
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = instrument.effective_temperature(rec, None, osc.susceptibility)
    assert abs(res.slope) < 4 * res.slope_stderr
    assert res.kelvin == pytest.approx(res.value / 1.380649e-23)


def test_drive_line_is_left_out_with_exclude(thermal_record):
    osc, _ = thermal_record
    rec = osc.simulate(1000.0, FS, temperature=T, drive=(2e-4, 0.37), seed=8)
    from granex.errors import SpectralLineWarning

    # the default band leaves out the lines (and the resonance) the spectrum shows
    found = instrument.effective_temperature(rec, None, osc.susceptibility)
    assert any("lines at 0.37" in e for e in found.excluded), found.excluded
    assert found.value == pytest.approx(T, rel=0.05)
    # a band given is used as given: the drive line is then the user's to leave out
    band = (found.band[0], found.band[1])
    with pytest.warns(SpectralLineWarning, match=r"stand out of the noise \(at 0.3"):
        polluted = instrument.effective_temperature(rec, None, osc.susceptibility, band=band)
    assert polluted.value > 1.5 * T
    clean = instrument.effective_temperature(rec, None, osc.susceptibility, band=band,
                                             exclude=[0.37])
    assert clean.value == pytest.approx(T, rel=0.05)
    assert clean.frequency.size < polluted.frequency.size
