"""``granex teff`` and ``granex chi`` (granex.workflows.susceptibility), run as a user runs them."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from granex import cli, instrument, io

T = 2e-9


@pytest.fixture(scope="module")
def osc():
    return instrument.TorsionOscillator(inertia=3.2e-6, stiffness=0.05, damping=2e-5,
                                        medium_stiffness=0.025, medium_tau=0.5)


@pytest.fixture(scope="module")
def files(tmp_path_factory, osc):
    d = tmp_path_factory.mktemp("chi")
    rec = osc.simulate(400.0, 200.0, temperature=T, seed=3)
    io.write_netcdf(d / "driven.nc",
                    osc.simulate(400.0, 200.0, temperature=T, drive=(2e-4, 0.37),
                                 seed=4).to_dataset())
    io.write_netcdf(d / "rec.nc", rec.to_dataset())
    f = np.geomspace(0.05, 60, 300)
    c = osc.susceptibility(f)
    io.write_csv(d / "chi.csv", {"f": f, "chi_real": c.real, "chi_imag": c.imag})
    fs = np.geomspace(0.03, 3.0, 12)
    c = osc.susceptibility(fs)
    rng = np.random.default_rng(0)
    err = 0.02 * np.abs(c)
    noisy = c + err * (rng.standard_normal(12) + 1j * rng.standard_normal(12))
    io.write_csv(d / "scan.csv", {"f [Hz]": fs, "chi_real": noisy.real,
                                  "chi_imag": noisy.imag, "chi_err": err})
    io.write_csv(d / "flat.csv", {"f": f, "tan_phi": np.zeros(f.size)})
    io.write_csv(d / "elastic.csv", {"f": f, "chi_real": np.full(f.size, 20.0),
                                     "chi_imag": np.zeros(f.size)})
    io.write_csv(d / "nocol.csv", {"f": f, "phase": np.ones(f.size)})
    return d


def _run(*args):
    res = CliRunner().invoke(cli.main, [str(a) for a in args], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return res


def test_teff_command_gives_the_temperature(files, tmp_path):
    out = tmp_path / "teff"
    res = _run("teff", files / "rec.nc", "--chi", files / "chi.csv", "--out", out)
    assert "k_B T_eff = " in res.stdout and "granex: warning" not in res.stderr
    rec = json.loads((out / "teff.json").read_text())
    assert rec["T_eff"] == pytest.approx(T, rel=0.05)
    assert rec["units"] == "J" and rec["warnings"] == []
    table = io.read_table(out / "teff.csv")
    assert np.mean(table["t_eff"]) == pytest.approx(rec["T_eff"], rel=1e-6)
    banded = _run("teff", files / "rec.nc", "--chi", files / "chi.csv", "--band", "1Hz",
                  "10Hz")
    assert "[1, 10] Hz" in banded.stdout


def test_chi_command_fits_the_loss_peak(files, tmp_path, osc):
    res = _run("chi", files / "scan.csv", "--out", tmp_path / "c")
    rec = json.loads((tmp_path / "c" / "chi.json").read_text())
    # the Zener form is inertia- and damping-free: tau within its error and 2 %
    assert abs(rec["tau"] - 0.5) < max(3 * rec["tau_stderr"], 0.02)
    assert rec["delta"] == pytest.approx(0.5, abs=3 * rec["delta_stderr"] + 0.01)
    assert "(1 + Delta)^-1/2" in res.stdout
    per_point = _run("chi", files / "scan.csv", "--stiffness", "0.05", "--inertia", "3.2e-6",
                     "--damping", "2e-5")
    assert "tau point by point" in per_point.stdout


def test_chi_command_on_an_amplitude_scan(tmp_path):
    from granex import model

    m = model.default_material()
    a = np.geomspace(4.6e-7, 1.5e-6, 11)
    ds = instrument.susceptibility_scan(m, a, 113.0, 0.2, inertia=3.2e-6, stiffness=0.05,
                                        medium_stiffness=0.025)
    io.write_csv(tmp_path / "amp.csv", {"a_s [m]": a, "tan_phi": ds["tan_phi"].values})
    res = _run("chi", tmp_path / "amp.csv", "--drive-frequency", "0.2Hz")
    assert "loss peak at a_s = " in res.stdout
    a_p = float(res.stdout.split("loss peak at a_s = ")[1].split()[0])
    assert a_p == pytest.approx(ds.attrs["peak_amplitude"], rel=0.01)


def test_an_exact_scan_through_the_resonance_fits_without_a_warning(files, tmp_path, osc):
    # the instrument's own chi, through the resonance: the inertia (and damping) term
    # describes it exactly; no "does not describe" warning, tau and Delta are the truth
    res = _run("chi", files / "chi.csv", "--out", tmp_path / "c")
    assert "granex: warning" not in res.stderr, res.stderr
    rec = json.loads((tmp_path / "c" / "chi.json").read_text())
    assert rec["tau"] == pytest.approx(0.5, rel=1e-6)
    assert rec["delta"] == pytest.approx(0.5, rel=1e-6)
    assert rec["params"]["resonance_frequency"] == pytest.approx(
        np.sqrt(0.05 / 3.2e-6) / (2 * np.pi), rel=1e-6)
    # no errors in the table: no chi-square is printed, the residuals' size is
    assert "chi2/dof" not in res.stdout and "rms residual" in res.stdout
    assert "fitted with the probe's inertia" in res.stdout


def test_a_fit_that_does_not_describe_the_data_warns(tmp_path):
    # a Cole-Cole peak, twice as broad in ln f as any Zener one
    f = np.geomspace(0.01, 10.0, 60)
    x = np.log(f / 0.3)
    io.write_csv(tmp_path / "broad.csv", {"f": f, "tan_phi": 0.2 / np.cosh(0.5 * x)})
    res = _run("chi", tmp_path / "broad.csv")
    warn = [ln for ln in res.stderr.splitlines() if ln.startswith("granex: warning: ")]
    assert len(warn) == 1 and "Zener form does not describe" in warn[0]


def test_chi_per_point_is_summarised_not_listed(tmp_path, osc):
    f = np.geomspace(0.05, 5.0, 200)
    c = osc.susceptibility(f)
    io.write_csv(tmp_path / "exact.csv", {"f": f, "chi_real": c.real, "chi_imag": c.imag})
    res = _run("chi", tmp_path / "exact.csv", "--stiffness", "0.05", "--inertia", "3.2e-6",
               "--damping", "2e-5", "--out", tmp_path / "o")
    assert "+-0" not in res.stdout and len(res.stdout.splitlines()) < 10
    assert "200 points, median 0.5 s" in res.stdout and "no error bars" in res.stdout
    rec = json.loads((tmp_path / "o" / "chi.json").read_text())
    np.testing.assert_allclose(rec["medium_tau"], 0.5, rtol=1e-9)


def test_teff_default_band_leaves_out_the_resonance(files, osc):
    res = _run("teff", files / "rec.nc", "--chi", files / "chi.csv")
    assert "left out of the band: the resonance at" in res.stdout
    f0 = np.sqrt((0.05 + 0.025) / 3.2e-6) / (2 * np.pi)  # with the medium's spring
    with_res = instrument.effective_temperature(io.read_series(files / "rec.nc"), None,
                                                osc.susceptibility)
    assert with_res.excluded and not np.any(np.abs(with_res.frequency - f0) < 1.0)
    assert with_res.value == pytest.approx(T, abs=3 * with_res.stderr)


def test_susceptibility_commands_fail_in_one_line(cli_error, files):
    assert "no loss" in cli_error("teff", files / "rec.nc", "--chi", files / "elastic.csv")
    assert "no loss" in cli_error("chi", files / "flat.csv")
    assert "neither chi" in cli_error("chi", files / "nocol.csv")
    assert "drive_frequency" in cli_error("chi", files / "flat.csv", "--drive-frequency", "1Hz")
    assert "outside the susceptibility" in cli_error(
        "teff", files / "rec.nc", "--chi", files / "scan.csv", "--band", "50Hz", "60Hz")
    assert "no such file" in cli_error("teff", files / "missing.nc", "--chi", files / "chi.csv")
    assert "--chi" in cli_error("teff", files / "rec.nc")
    assert "a loss-factor table" in cli_error("teff", files / "rec.nc", "--chi", files / "flat.csv")


def test_teff_command_leaves_out_a_drive_line(files):
    res = _run("teff", files / "driven.nc", "--chi", files / "chi.csv", "--exclude", "0.37Hz")
    value = float(res.stdout.split("k_B T_eff = ")[1].split()[0])
    assert value == pytest.approx(T, rel=0.05)
    assert "granex: warning" not in res.stderr


def test_chi_and_teff_draw_their_results(files, tmp_path):
    """The figures of ``--out``: the scan's own points and the fitted curve (loss_peak), the
    record's T_eff(f) and the band's value (teff)."""
    from granex import plots

    _run("chi", files / "scan.csv", "--out", tmp_path / "c")
    _run("teff", files / "rec.nc", "--chi", files / "chi.csv", "--out", tmp_path / "t")
    assert {p.name for p in (tmp_path / "c").glob("loss_peak.*")} == {"loss_peak.png",
                                                                      "loss_peak.svg"}
    assert (tmp_path / "t" / "teff.png").is_file() and (tmp_path / "t" / "teff.svg").is_file()
    tab = io.read_chi_table(files / "scan.csv")
    fit = instrument.fit_loss_peak(tab.x, tab.tan_phi, sigma=tab.tan_phi_stderr)
    fig, ax = plots.plot_loss_peak(tab.x, tab.tan_phi, sigma=tab.tan_phi_stderr, fit=fit)
    np.testing.assert_array_equal(ax.containers[0].lines[0].get_ydata(), tab.tan_phi)
    curve = ax.lines[-2]
    np.testing.assert_allclose(curve.get_ydata(), fit(curve.get_xdata()), rtol=1e-12)
    assert ax.lines[-1].get_xdata()[0] == pytest.approx(fit.peak_frequency)
    assert ax.get_xlabel() == "drive frequency f [Hz]"
    rec = io.read_series(files / "rec.nc")
    teff = instrument.effective_temperature(rec, None, (io.read_chi_table(files / "chi.csv").x,
                                                        io.read_chi_table(files / "chi.csv").chi))
    fig2, ax2 = plots.plot_teff(teff)
    np.testing.assert_array_equal(ax2.lines[0].get_ydata(), teff.T_eff)
    hline = ax2.collections[0].get_segments()[0]  # the band's value over the band
    np.testing.assert_allclose(hline, [[teff.band[0], teff.value], [teff.band[1], teff.value]])
    assert "[J]" in ax2.get_ylabel()
    import matplotlib.pyplot as plt

    plt.close(fig)
    plt.close(fig2)
