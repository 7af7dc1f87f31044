"""Langevin records: FDT spectrum, equipartition, the time-domain FDT, drive, jumps, attrs."""

import math

import numpy as np
import pytest
from scipy import integrate

from granex import instrument, model, simulate
from granex.analysis import power_spectrum
from granex.instrument import statespace

from .conftest import K

T = 2e-9  # k_B T [J]
FS = 200.0


def band_z(sp, ref, lo, hi):
    """z-score of the band mean of psd/ref, with the Welch ordinate covariance."""
    sel = (sp.f >= lo) & (sp.f < hi)
    r = sp.psd[sel] / ref[sel]
    n = r.size
    c = sp.ordinate_covariance
    var = sum((2.0 if d else 1.0) * c[d] * (n - d) for d in range(min(c.size, n))) / n**2
    return (r.mean() - 1.0) / math.sqrt(var), n


@pytest.mark.parametrize("method", ["arma", "state"])
def test_thermal_psd_is_fdt_over_the_band(osc, method):
    rec = osc.simulate(1500.0, FS, temperature=T, seed=11, method=method)
    sp = power_spectrum(rec, full_output=True, nperseg=2**13)
    ref = osc.thermal_psd(sp.f, T)
    # below the loss peak, across it, the 1/f^2 band, the resonance (24.5 Hz), above it
    for lo, hi in [(0.1, 0.3), (0.3, 1.0), (1.0, 8.0), (8.0, 30.0), (30.0, 50.0)]:
        z, n = band_z(sp, ref, lo, hi)
        assert abs(z) < 4.0, (lo, hi, z, n)


def test_equipartition_and_stationary_start(osc):
    recs = [osc.simulate(40.0, FS, temperature=T, seed=s).values for s in range(40)]
    x = np.array(recs)
    # every sample, the first included, has <theta^2> = T/K: an ensemble over seeds
    first = x[:, 0]
    assert np.mean(first**2) == pytest.approx(T / K, rel=4 * math.sqrt(2 / first.size))
    # time averages: block means of theta^2 over 40 records (each >> the 1.5 s relaxation)
    blocks = np.mean(x**2, axis=1)
    se = blocks.std(ddof=1) / math.sqrt(blocks.size)
    assert abs(blocks.mean() - T / K) < 4 * se
    assert se < 0.05 * T / K


def test_time_domain_fdt(osc):
    """R(t) = [C(0) - C(t)] / T: step response against the record's autocovariance."""
    rec = osc.simulate(3000.0, FS, temperature=T, seed=5).values
    lags = np.array([1, 5, 20, 60, 200, 600])
    n = rec.size
    x = rec - rec.mean()
    c = np.array([np.dot(x[: n - k], x[k:]) / (n - k) for k in lags])
    c0 = np.dot(x, x) / n
    # step response to a unit torque from the equations of motion, integrated independently
    I, K_, g0, kg, tau = (osc.inertia, osc.stiffness, osc.damping, osc.medium_stiffness,
                          osc.medium_tau)

    def rhs(t, y):
        th, om, xi = y
        return [om, (1.0 - K_ * th - g0 * om - kg * (th - xi)) / I, (th - xi) / tau]

    t_eval = lags / FS
    sol = integrate.solve_ivp(rhs, (0, t_eval[-1]), [0, 0, 0], t_eval=t_eval, rtol=1e-10,
                              atol=1e-14, method="LSODA")
    R = sol.y[0]
    np.testing.assert_allclose(osc.step_response(t_eval), R, rtol=1e-7, atol=1e-9)
    assert osc.step_response(1e4) == pytest.approx(1 / K, rel=1e-9)
    # error of the empirical autocovariance differences: of order c0 sqrt(2 tau_c / duration)
    tol = 4 * c0 * math.sqrt(2 * 1.5 / 3000.0)
    np.testing.assert_allclose((c0 - c) / T, R, atol=tol / T, rtol=0)


def test_chunking_does_not_change_the_record(osc):
    a = osc.simulate(50.0, FS, temperature=T, seed=3).values
    b = osc.simulate(50.0, FS, temperature=T, seed=3, chunk_size=777).values
    np.testing.assert_array_equal(a, b)
    c = osc.simulate(50.0, FS, temperature=T, seed=4).values
    assert not np.allclose(a, c)


def test_drive_steady_state_and_switch_on(osc):
    drive = instrument.Drive(1e-4, 0.3, phase=0.4)
    rec = osc.simulate(60.0, FS, drive=drive, seed=1)
    t = rec["time"].values
    chi = osc.susceptibility(0.3)
    expect = 1e-4 * abs(chi) * np.cos(2 * np.pi * 0.3 * t + 0.4 + np.angle(chi))
    np.testing.assert_allclose(rec.values, expect, rtol=0, atol=1e-12 * np.abs(expect).max())
    on = osc.simulate(60.0, FS, drive=instrument.Drive(1e-4, 0.3, 0.4, start="switch-on"))
    assert abs(on.values[0]) < 1e-15
    # the transient decays with the slow relaxation time tau (1 + Delta) = 0.75 s
    late = t > 30
    np.testing.assert_allclose(on.values[late], expect[late], atol=1e-9 * np.abs(expect).max())


def test_ring_down_matches_integrated_equations(osc):
    rec = osc.simulate(2.0, 1000.0, release_angle=1e-3)
    I, K_, g0, kg, tau = (osc.inertia, osc.stiffness, osc.damping, osc.medium_stiffness,
                          osc.medium_tau)

    def rhs(t, y):
        th, om, xi = y
        return [om, (-K_ * th - g0 * om - kg * (th - xi)) / I, (th - xi) / tau]

    t = rec["time"].values
    sol = integrate.solve_ivp(rhs, (0, t[-1]), [1e-3, 0, 1e-3], t_eval=t, rtol=1e-11,
                              atol=1e-16, method="DOP853")
    np.testing.assert_allclose(rec.values, sol.y[0], atol=1e-9, rtol=0)


def test_jumps_give_the_fdt_spectrum_of_their_temperature():
    # gamma0 = 0: all the loss is the medium's, so T_eff = T_J at every frequency
    osc = instrument.TorsionOscillator(inertia=3e-6, stiffness=K, medium_stiffness=0.025,
                                       medium_tau=0.5, jump=7.6e-4, jump_time=0.5,
                                       jump_attempt=1 / 113.0)
    rec = osc.simulate(2000.0, FS, seed=21)
    n_jumps = rec.attrs["n_fractures"]
    assert n_jumps == pytest.approx(2000 / 0.5, rel=5 * math.sqrt(1 / 4000))
    sp = power_spectrum(rec, full_output=True, nperseg=2**13)
    ref = osc.thermal_psd(sp.f, osc.jump_temperature)
    # a record of N jumps has a relative level error of about sqrt(3/N) on top of the
    # spectral one (the same for every band)
    jump_rel = math.sqrt(3.0 / n_jumps)
    for lo, hi in [(0.1, 0.3), (0.5, 3.0), (3.0, 15.0)]:
        sel = (sp.f >= lo) & (sp.f < hi)
        r = np.mean(sp.psd[sel] / ref[sel])
        assert abs(r - 1) < 4 * math.hypot(jump_rel, 1 / math.sqrt(sel.sum() / 2)), (lo, hi, r)
    assert rec.attrs["jump_temperature"] == pytest.approx(0.025 * 7.6e-4**2 / 2)
    # the steps the record sees are the medium's jump times
    assert np.all(np.diff(rec.attrs["fracture_time"]) > 0)
    assert rec.attrs["fracture_jump"].size == n_jumps


def test_record_looks_like_simulate_vibration(osc):
    rec = osc.simulate(10.0, FS, temperature=T, seed=2, drive=(1e-5, 0.5),
                       lines=[(1e-5, 60.0)], sensor_noise=1e-7, adc_step=1e-7)
    vib = simulate.vibration(model.default_material(), 1e-6, 113.0, 10.0, seed=1)
    assert rec.dims == vib.dims and rec.name == vib.name
    assert rec.attrs["units"] == vib.attrs["units"] == "rad"
    assert rec["time"].attrs["units"] == "s"
    assert rec.sizes["time"] == 2000
    for key in ("inertia", "stiffness", "damping", "medium_stiffness", "medium_tau",
                "temperature", "drive_amplitude", "drive_frequency", "seed", "sample_rate",
                "sensor_noise", "adc_step", "tau_x", "chi_drive_real", "chi_drive_imag",
                "loss_peak_frequency", "theta_variance"):
        assert key in rec.attrs, key
    assert rec.attrs["chi_drive_real"] == pytest.approx(osc.susceptibility(0.5).real)
    # ADC: every sample on the grid
    q = rec.values / 1e-7
    np.testing.assert_allclose(q, np.round(q), atol=1e-6)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"drive": (1e-4, 150.0)}, "Nyquist"),
    ({"lines": [(1e-5, 120.0)]}, "Nyquist"),
    ({"duration": 0.01}, "at least 8 samples"),
    ({"duration": -1.0}, "duration must be > 0"),
    ({"temperature": -1.0}, "temperature must be >= 0"),
    ({"drive": "loud"}, "drive must be a Drive"),
    ({"method": "euler"}, "method must be one of"),
])
def test_bad_simulate_input(osc, kwargs, match):
    args = {"duration": 10.0, "sample_rate": FS, "temperature": T}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        osc.simulate(args.pop("duration"), args.pop("sample_rate"), **args)


def test_lossless_oscillator_has_no_thermal_record():
    osc = instrument.TorsionOscillator(inertia=1e-6, stiffness=0.05)
    with pytest.raises(ValueError, match="dissipative oscillator"):
        osc.simulate(10.0, FS, temperature=T)
    # without noise it is a clean ring-down
    rec = osc.simulate(1.0, 1000.0, release_angle=1e-3)
    w0 = math.sqrt(0.05 / 1e-6)
    np.testing.assert_allclose(rec.values, 1e-3 * np.cos(w0 * rec["time"].values), atol=1e-12)


@pytest.mark.parametrize(("tau", "fs"), [(0.5, 200.0), (1e6, 1000.0), (0.5, 20000.0),
                                         (0.5, 5.0)])
def test_arma_is_the_exact_sampled_process(tau, fs):
    """b/a against the state space: spectrum, and the stationary start's lag covariances."""
    osc = instrument.TorsionOscillator(inertia=3.2e-6, stiffness=K, damping=2e-5,
                                       medium_stiffness=0.025, medium_tau=tau)
    ss = statespace.state_space(osc)
    dt = 1 / fs
    b, a = statespace.arma_coefficients(ss, dt, T)
    Phi, Sigma = statespace.discretize(ss, dt, T)
    for nu in (1e-7, 1e-4, 1e-2, 0.1, 0.3, 0.49):  # cycles per sample
        z = np.exp(2j * np.pi * nu)
        G = np.linalg.inv(np.eye(3) - Phi / z)
        s_true = np.real((G @ Sigma @ G.conj().T)[0, 0])
        s_arma = abs(np.polyval(b[::-1], 1 / z)) ** 2 / abs(np.polyval(a[::-1], 1 / z)) ** 2
        assert s_arma == pytest.approx(s_true, rel=1e-6)
    # the filter state drawn at t = 0: propagate its covariance (private helper, exact)
    P = ss.stationary_covariance(T)
    acov = np.array([(np.linalg.matrix_power(Phi, m) @ P)[0, 0] for m in range(3)])

    class Unit:
        v = None

        def standard_normal(self, n):
            return self.v

    unit = Unit()
    cols = []
    for j in range(3):
        unit.v = np.eye(3)[j]
        cols.append(statespace.stationary_zi(b, a, acov, unit))
    S = np.array(cols).T
    Pz = S @ S.T
    F = np.zeros((3, 3))
    F[:, 0] = -a[1:]
    F[:2, 1:] = np.eye(2)
    bb = np.append(b, 0.0)
    Gv = bb[1:] - a[1:] * bb[0]
    assert bb[0] ** 2 + Pz[0, 0] == pytest.approx(T / K, rel=1e-9)
    czy = F @ Pz[:, 0] + Gv * bb[0]  # Cov(z_0, y_0)
    for m in (1, 10, 100):
        r_arma = (np.linalg.matrix_power(F, m - 1) @ czy)[0]
        assert r_arma == pytest.approx((np.linalg.matrix_power(Phi, m) @ P)[0, 0], rel=1e-6)


@pytest.mark.parametrize("kind", ["viscous", "frozen", "bare"])
def test_two_state_media_are_fdt_too(kind):
    base = {"inertia": 3.2e-6, "stiffness": K, "damping": 2e-5}
    extra = {"viscous": {"medium": "viscous", "medium_viscosity": 5e-4},
             "frozen": {"medium_stiffness": 0.025},
             "bare": {}}[kind]
    osc = instrument.TorsionOscillator(**base, **extra)
    rec = osc.simulate(600.0, FS, temperature=T, seed=31)
    sp = power_spectrum(rec, full_output=True, nperseg=2**13)
    ref = osc.thermal_psd(sp.f, T)
    for lo, hi in [(0.1, 3.0), (3.0, 15.0), (30.0, 50.0)]:
        z, _ = band_z(sp, ref, lo, hi)
        assert abs(z) < 4.0, (kind, lo, hi, z)
    assert np.var(rec.values) == pytest.approx(osc.stationary_variance(T), rel=0.15)
