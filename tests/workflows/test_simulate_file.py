"""``granex simulate`` (granex.workflows.simulate_file), run as a user runs it."""

from __future__ import annotations

import numpy as np
import pytest

from granex import io


def test_simulate_flags_to_netcdf_and_csv(run_cli, listing, tmp_path):
    from granex import model, simulate

    out = tmp_path / "s.nc"
    res = run_cli("simulate", "-a", "0.64um", "-f", "113Hz", "-d", "30s", "--seed", "7",
                  "-o", str(out))
    assert res.exit_code == 0, res.output
    theta = io.read_series(out)
    ref = simulate.vibration(model.default_material(), 0.64e-6, 113.0, 30.0, seed=7)
    np.testing.assert_allclose(theta.values, ref.values, rtol=0, atol=0)
    assert theta.attrs["sample_rate"] == pytest.approx(113.0, rel=1e-12)
    assert theta.attrs["tau_x"] == pytest.approx(ref.attrs["tau_x"], rel=1e-12)
    assert f"{ref.attrs['n_fractures']} fractures" in res.output

    csv_out = tmp_path / "s.csv"
    res = run_cli("simulate", "-a", "0.64um", "-f", "113Hz", "-d", "30s", "--seed", "7",
                  "-o", str(csv_out))
    assert res.exit_code == 0, res.output
    back = io.read_series(csv_out)
    np.testing.assert_allclose(back.values, ref.values, rtol=1e-12, atol=1e-18)
    assert listing(tmp_path) == ["s.csv", "s.nc"]


def test_simulate_from_the_shipped_toml_material(run_cli, copy_data, tmp_path):
    from granex import model, simulate

    toml = copy_data("example_material.toml", tmp_path)
    out = tmp_path / "m.nc"
    res = run_cli("simulate", "--material", str(toml), "-o", str(out))
    assert res.exit_code == 0, res.output
    theta = io.read_series(out)
    m = model.paper_material()
    # the file gives the paper material to 6 digits and the shaking of its [shaking] table
    assert theta.attrs["model_a0"] == pytest.approx(m.a0, rel=1e-5)
    assert theta.attrs["model_theta_f"] == pytest.approx(m.theta_f, rel=1e-12)
    assert theta.attrs["a_s"] == pytest.approx(0.64e-6, rel=1e-15)
    assert theta.sizes["time"] == 120 * 113
    # flags override the file
    out2 = tmp_path / "m2.nc"
    res = run_cli("simulate", "--material", str(toml), "--duration", "10s", "--theta-f",
                  "1mrad", "-o", str(out2))
    assert res.exit_code == 0, res.output
    theta2 = io.read_series(out2)
    assert theta2.sizes["time"] == 1130
    assert theta2.attrs["model_theta_f"] == pytest.approx(1e-3, rel=1e-15)
    ref = simulate.vibration(model.ExtremeEventModel(a0=18.769e-9, theta_el=5e-5, theta_f=1e-3,
                                                     n=3), 0.64e-6, 113.0, 10.0, seed=1)
    np.testing.assert_allclose(theta2.values, ref.values, rtol=0, atol=0)


def test_simulate_refuses_gamma_above_one_unless_allow_fluid(run_cli, listing, tmp_path):
    """A bare -a 0.6 needs its unit; 0.6m gives Gamma = a (2 pi f)^2 / g ~ 3e4 at 113 Hz,
    where the bed takes off (the weakly vibrated regime of the paper is Gamma < 1); refused
    like granex dem."""
    out = tmp_path / "s.nc"
    res = run_cli("simulate", "-a", "0.6", "-f", "113Hz", "-d", "2s", "-o", str(out))
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == 2 and len(lines) == 1, res.output
    assert "'0.6' has no unit: give one, e.g. 0.6um or 0.6m" in lines[0]
    res = run_cli("simulate", "-a", "0.6m", "-f", "113Hz", "-d", "2s", "-o", str(out))
    gamma = 0.6 * (2 * np.pi * 113.0) ** 2 / 9.81
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == 2 and len(lines) == 1, res.output
    assert f"Gamma = {gamma:.3g} >= 1" in lines[0] and "--allow-fluid" in lines[0]
    assert listing(tmp_path) == []
    a_s = 1.2 * 9.81 / (2 * np.pi * 113.0) ** 2  # Gamma = 1.2
    args = ("simulate", "-a", f"{a_s}m", "-f", "113Hz", "-d", "2s", "--seed", "1", "-o",
            str(out))
    assert run_cli(*args).exit_code == 2
    res = run_cli(*args, "--allow-fluid")
    assert res.exit_code == 0, res.output
    assert listing(tmp_path) == ["s.nc"]


@pytest.mark.parametrize("command", ["simulate", "analyze"])
def test_a_bare_jump_needs_its_unit(cli_error, tmp_path, command):
    """--jump 1 would be 1 rad (a thousand times the paper's mrad scale): a bare angle is
    refused on every command that takes one, naming the option and the units to give."""
    rec = tmp_path / "rec.csv"
    rec.write_text("t [s],theta [rad]\n" + "".join(f"{k / 100},{1e-6 * k}\n"
                                                   for k in range(200)))
    args = {"simulate": ("simulate", "-a", "0.64um", "-f", "113Hz", "-d", "2s", "-o",
                         tmp_path / "s.nc"),
            "analyze": ("analyze", rec, "--out", tmp_path / "out")}[command]
    line = cli_error(*args, "--jump", "1")
    assert "--jump" in line and "'1' has no unit: give one, e.g. 1mrad or 1rad" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec.csv"]
