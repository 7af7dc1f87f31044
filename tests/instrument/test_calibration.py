"""C of 1/S1 = C tau: predicted from the oscillator, read from records, and from a scan."""

import math
import warnings

import numpy as np
import pytest
from scipy import optimize

from granex import instrument, model
from granex.analysis import relaxation_time
from granex.errors import CalibrationRegimeWarning

K, KG, J = 0.05, 0.025, 7.6e-4
INERTIA = K / (2 * math.pi * 30.0) ** 2
F_S = 113.0


def test_predicted_C_closed_form_and_units():
    osc = instrument.TorsionOscillator(inertia=INERTIA, stiffness=K, medium_stiffness=KG,
                                       medium_tau=2.0, jump=J, jump_time=2.0)
    pred = instrument.predicted_C(osc, reference_frequency=3.0)
    delta = KG / K
    c_rad = (2 * math.pi * 3.0) ** 2 * (1 + delta) ** 2 / (2 * delta**2 * J**2)
    assert pred.C == pytest.approx(c_rad / 1e6, rel=1e-12)  # mrad^-2 s
    rad = instrument.predicted_C(osc, reference_frequency=3.0, C_units="rad^-2 s")
    assert rad.C == pytest.approx(c_rad, rel=1e-12)
    assert pred.C_per_f2 == pytest.approx(pred.C / 9.0)
    # inside 1/tau << omega << omega_0 the exact FDT level agrees
    assert abs(pred.relative_error) < 0.02
    # and granex.analysis.relaxation_time reads tau back from the level with this C
    level = osc.thermal_psd(3.0, osc.jump_temperature)
    assert relaxation_time(level, pred.C, C_units="mrad^-2 s") == pytest.approx(2.0, rel=0.02)
    # outside the regime (omega tau ~ 1) the relation fails and says so in relative_error
    near = instrument.predicted_C(osc.replace(medium_tau=0.05, jump_time=0.05),
                                  reference_frequency=3.0)
    assert abs(near.relative_error) > 0.3


def test_noise_level_of_a_record_gives_C_tau():
    osc = instrument.TorsionOscillator(inertia=INERTIA, stiffness=K, medium_stiffness=KG,
                                       medium_tau=1.5, jump=J, jump_time=1.5)
    rec = osc.simulate(3000.0, 200.0, seed=4)
    nl = instrument.noise_level_at(rec, None, 3.0)
    pred = instrument.predicted_C(osc, reference_frequency=3.0, C_units="rad^-2 s")
    tau = 1.0 / (pred.C * nl.value)
    n = rec.attrs["n_fractures"]
    assert tau == pytest.approx(1.5, rel=4 * math.hypot(nl.stderr / nl.value, math.sqrt(3 / n)))


def _a_for(m, tau):
    return optimize.brentq(lambda a: m.log_tau(a, F_S) - math.log(tau), m.a0 * 1.0001,
                           1e3 * m.a0, xtol=1e-22, rtol=1e-14)


@pytest.mark.slow
def test_simulated_scan_recovers_tau_x_and_calibrates_C():
    m = model.default_material()
    f_p, f_ref = 0.2, 3.0
    a = np.geomspace(_a_for(m, 8.0), _a_for(m, 0.06), 9)
    res = instrument.simulated_calibration(
        m, F_S, a, inertia=INERTIA, stiffness=K, medium_stiffness=KG, damping=1e-6,
        drive_frequency=f_p, torque_amplitude=2e-4, duration=1500.0, sample_rate=200.0,
        reference_frequency=f_ref, seed=7)
    tau_model = np.array([float(m.tau(x, F_S)) for x in a])
    np.testing.assert_allclose(res.tau_true, tau_model, rtol=1e-12)
    # 1. tau_x(a_s) point by point from chi (the bare oscillator known), within errors
    mr = instrument.medium_response(f_p, res.chi, stiffness=K, inertia=INERTIA, damping=1e-6,
                                    chi_stderr=res.chi_stderr)
    z = (mr.tau - tau_model) / mr.tau_stderr
    assert np.all(np.abs(z) < 4), z
    assert np.mean(np.abs(z) < 2) >= 0.75
    # 2. the loss peak versus a_s: the fitted peak sits where the model's tau is x_p/omega_p
    cal = res.calibration
    assert cal.delta == pytest.approx(KG / K, rel=0.1)
    assert float(m.tau(cal.amplitude_peak, F_S)) == pytest.approx(cal.tau_peak, rel=0.1)
    # 3. the measured C agrees with the C the oscillator model predicts
    assert cal.C == pytest.approx(res.predicted.C, rel=0.1)
    # 4. with it, the noise-derived tau_x agree with the model's where 1/S1 = C tau holds
    #    (omega_ref tau >> 1) and the record holds enough jumps for a level
    tau_noise = cal.tau_from_level(res.level)
    ok = (2 * np.pi * f_ref * tau_model > 5) & (res.n_jumps > 300)
    assert ok.sum() >= 4
    rel = np.hypot(np.sqrt(3.0 / res.n_jumps), cal.C_stderr / cal.C)
    ratio = tau_noise[ok] / tau_model[ok]
    assert np.all(np.abs(ratio - 1) < 0.1 + 3 * rel[ok]), ratio


def test_calibrate_C_on_exact_curves_and_warnings():
    m = model.default_material()
    f_p, f_ref = 0.2, 3.0
    osc0 = dict(inertia=INERTIA, stiffness=K, medium_stiffness=KG)
    a = np.geomspace(_a_for(m, 6.0), _a_for(m, 0.07), 11)
    oscs = [instrument.TorsionOscillator.in_shaken_medium(m, x, F_S, **osc0) for x in a]
    tan = np.array([o.loss_factor(f_p) for o in oscs])
    level = np.array([o.thermal_psd(f_ref, o.jump_temperature) for o in oscs])
    cal = instrument.calibrate_C(a, tan, level, drive_frequency=f_p, reference_frequency=f_ref)
    pred = instrument.predicted_C(oscs[0], reference_frequency=f_ref)
    assert cal.C == pytest.approx(pred.C, rel=0.05)
    with pytest.warns(CalibrationRegimeWarning, match="not well above the loss peak"):
        instrument.calibrate_C(a, tan, level, drive_frequency=f_p, reference_frequency=0.5)
    with pytest.warns(CalibrationRegimeWarning, match="not well below the resonance"):
        instrument.calibrate_C(a, tan, level, drive_frequency=f_p, reference_frequency=f_ref,
                               resonance_frequency=5.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        instrument.calibrate_C(a, tan, level, drive_frequency=f_p, reference_frequency=f_ref,
                               resonance_frequency=30.0)
    with pytest.raises(ValueError, match="level must be > 0"):
        instrument.calibrate_C(a, tan, -level, drive_frequency=f_p, reference_frequency=f_ref)
    with pytest.raises(ValueError, match="temperature is needed"):
        instrument.predicted_C(instrument.TorsionOscillator(
            inertia=INERTIA, stiffness=K, medium_stiffness=KG, medium_tau=1.0))
    with pytest.raises(ValueError, match="Maxwell medium"):
        instrument.predicted_C(instrument.TorsionOscillator(inertia=INERTIA, stiffness=K),
                               temperature=1e-9)


def _reproduce_scan(m):
    """The exact (noise-free) tan(phi) and level of reproduce's calibration scan on m."""
    from granex.analysis import REFERENCE_FREQUENCY
    from granex.workflows.calibration import OSCILLATOR, SCAN

    k, kg = OSCILLATOR["stiffness"], OSCILLATOR["medium_stiffness"]
    delta = kg / k
    osc0 = dict(inertia=k / (2 * math.pi * OSCILLATOR["natural_frequency"]) ** 2, stiffness=k,
                medium_stiffness=kg, jump=float(m.theta_f) * (1 + delta) / delta)
    a = np.geomspace(*SCAN["a_s"], SCAN["n_amplitudes"])
    oscs = [instrument.TorsionOscillator.in_shaken_medium(m, x, F_S, **osc0) for x in a]
    tan = np.array([o.loss_factor(SCAN["drive_frequency"]) for o in oscs])
    level = np.array([o.thermal_psd(REFERENCE_FREQUENCY, o.jump_temperature) for o in oscs])
    cal = instrument.calibrate_C(a, tan, level, drive_frequency=SCAN["drive_frequency"],
                                 reference_frequency=REFERENCE_FREQUENCY)
    return a, cal, instrument.predicted_C(oscs[0], reference_frequency=REFERENCE_FREQUENCY)


@pytest.mark.parametrize("material", ["default_material", "paper_material"])
def test_calibrate_C_reads_the_level_at_the_peak_without_the_chord_bias(material):
    # issue 22: ln tau_x is concave in ln a_s across the loss peak; a straight line through the
    # 4 nearest levels read S1(a_p) 4-6 % low (C 4-6 % high) on reproduce's own scan with no
    # noise at all. The reference is the oscillator's exact FDT level at the fitted a_p
    # (TorsionOscillator.thermal_psd, independent of the interpolation) and the closed-form C.
    m = getattr(model, material)()
    a, cal, pred = _reproduce_scan(m)
    assert cal.peak_in_range
    k, kg = 0.05, 0.025
    osc = instrument.TorsionOscillator.in_shaken_medium(
        m, cal.amplitude_peak, F_S, inertia=k / (2 * math.pi * 30.0) ** 2, stiffness=k,
        medium_stiffness=kg, jump=float(m.theta_f) * 3.0)
    assert cal.level_peak == pytest.approx(osc.thermal_psd(1.0, osc.jump_temperature), rel=3e-3)
    assert cal.C == pytest.approx(pred.C, rel=0.012)


def test_a_peak_outside_the_scan_is_flagged_and_not_used():
    from granex.errors import LossPeakRangeWarning
    from granex.workflows import calibration as wcal

    m = model.default_material()
    a, cal, _ = _reproduce_scan(m)
    # a scan entirely above the peak: it is fitted below the smallest amplitude
    k, kg = 0.05, 0.025
    osc0 = dict(inertia=k / (2 * math.pi * 30.0) ** 2, stiffness=k, medium_stiffness=kg,
                jump=float(m.theta_f) * 3.0)
    aa = np.geomspace(cal.amplitude_peak * 1.3, cal.amplitude_peak * 3.0, 6)
    oscs = [instrument.TorsionOscillator.in_shaken_medium(m, x, F_S, **osc0) for x in aa]
    tan = np.array([o.loss_factor(0.05) for o in oscs])
    level = np.array([o.thermal_psd(1.0, o.jump_temperature) for o in oscs])
    with pytest.warns(LossPeakRangeWarning):
        out = instrument.calibrate_C(aa, tan, level, drive_frequency=0.05, reference_frequency=1.0)
    assert not out.peak_in_range
    # reproduce's record of such a scan says it is not used, and why
    scan = dict(wcal.SCAN, a_s=(float(aa[0]), float(aa[-1])), n_amplitudes=6)
    orig = wcal.SCAN
    try:
        wcal.SCAN = scan
        rec = wcal.instrument_calibration(m, F_S, np.random.SeedSequence(3), quick=True)
    finally:
        wcal.SCAN = orig
    assert rec["used"] is False and rec["peak_in_range"] is False
    assert any("is not used" in w for w in rec["warnings"])


def test_the_calibration_drive_scales_with_the_material_jump():
    # issue 22: with one torque for every material, the paper material's 16x larger jumps
    # drowned the lock-in (C +- 200 %, LossPeakFitWarning on most seeds); the drive is set in
    # units of the jump, so both materials calibrate with the same relative precision
    from granex.workflows.calibration import instrument_calibration

    rel = {}
    for name in ("default_material", "paper_material"):
        m = getattr(model, name)()
        rec = instrument_calibration(m, F_S, np.random.SeedSequence([0, 1]), quick=True)
        assert rec["used"] and not rec["warnings"], rec["warnings"]
        assert rec["torque_amplitude"] == pytest.approx(8.75 * 0.05 * float(m.theta_f))
        rel[name] = rec["C_stderr"] / rec["C"]
        assert abs(math.log(rec["C"] / rec["C_predicted"])) < 3 * rel[name]
    assert rel["paper_material"] < 0.15 and rel["default_material"] < 0.15, rel


def _quick_calibration_bias(material, seeds):
    from granex.workflows.calibration import instrument_calibration

    m = getattr(model, material)()
    recs = [instrument_calibration(m, F_S, np.random.SeedSequence([s, 1]), quick=True)
            for s in seeds]
    # a scan whose peak was fitted outside it is not used (reproduce falls back on the jump
    # calibration): it is not part of the calibration's distribution
    ln = [math.log(r["C"] / r["C_predicted"]) for r in recs if r["used"]]
    assert len(ln) >= 0.9 * len(recs)
    return float(np.mean(ln)), float(np.std(ln, ddof=1) / math.sqrt(len(ln)))


@pytest.mark.slow
@pytest.mark.parametrize("material", ["default_material", "paper_material"])
def test_quick_calibration_is_unbiased_over_40_seeds(material):
    # issue 22's criterion: over >= 40 seeds of reproduce's quick calibration, the mean of
    # ln(C / C_predicted) lies within +-0.02 (C_predicted: the oscillator's closed form). The
    # straight line through the 4 nearest levels gave +0.042 +- 0.006; the fast version of
    # this test is the noise-free one above
    mean, se = _quick_calibration_bias(material, range(40))
    assert abs(mean) < 0.02, (mean, se)
