"""The sweep kind "dem" and the `granex dem` command (the workflow granex.workflows.dem)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from granex.cli import main
from granex.sweep import get_point_kind
from granex.workflows import dem as wf

from .conftest import needs_lammps

SMALL = {"n_grains": 60, "width": 8.0, "probe_radius": 2.0, "min_depth": 2.0, "bed_seed": 5}


def test_dem_kind_is_registered_with_its_parameters():
    kind = get_point_kind("dem")
    assert {"a_s", "f_s", "n_cycles", "n_grains"} <= kind.required
    kind.check_parameters({"a_s", "f_s"}, {"n_grains", "n_cycles", "frame", "jump_angle",
                                           "jump_scale", "wait_cycles"})
    with pytest.raises(ValueError, match="unknown axis 'duration' for kind 'dem'"):
        kind.check_parameters({"duration"}, {"a_s", "f_s", "n_grains", "n_cycles"})
    with pytest.raises(ValueError, match="needs parameter"):
        kind.check_parameters({"a_s"}, {"n_grains"})


def test_workflow_bad_input_before_any_simulation():
    with pytest.raises(ValueError, match="needs n_cycles"):
        wf.dem_summary({"a_s": 1e-7, "f_s": 400.0, "n_grains": 150})
    with pytest.raises(ValueError, match=r"Gamma = .* >= 1"):
        wf.dem_summary({"a_s": 1e-4, "f_s": 400.0, "n_grains": 150, "n_cycles": 4})
    with pytest.raises(ValueError, match=r"n_cycles=3: .* at least 4 recorded cycles"):
        wf.dem_summary({"a_s": 1e-8, "f_s": 400.0, "n_grains": 150, "n_cycles": 3})
    with pytest.raises(ValueError, match="must end in .nc"):
        wf.dem_file("x.csv", {"a_s": 1e-8, "f_s": 400.0, "n_grains": 150, "n_cycles": 4})


def test_cli_dem_help_and_errors(tmp_path):
    runner = CliRunner()
    res = runner.invoke(main, ["dem", "--help"])
    assert res.exit_code == 0 and "LAMMPS" in res.output
    res = runner.invoke(main, ["dem", "-a", "100um", "-f", "400Hz", "-o",
                               str(tmp_path / "x.nc")])
    assert res.exit_code == 2
    assert "Gamma" in res.output and "allow_fluid" in res.output
    # refused before the run (it failed after the whole LAMMPS run, on the record's summary)
    res = runner.invoke(main, ["dem", "-a", "300nm", "-f", "800Hz", "--cycles", "3", "-o",
                               str(tmp_path / "x.nc")])
    assert res.exit_code == 2 and "--cycles" in res.output and "x>=4" in res.output


@needs_lammps
@pytest.mark.slow
def test_dem_point_in_its_own_process_and_cli_file(tmp_path):
    params = {**SMALL, "a_s": 1e-7, "f_s": 700.0, "n_cycles": 4, "samples_per_cycle": 8,
              "n_precondition": 1, "n_ramp": 1, "n_relax": 0}
    out = get_point_kind("dem").function(params, np.random.SeedSequence(3))
    assert 0.7 < out["packing_fraction"] < 0.9
    assert out["n_cycles_recorded"] == 3 and out["floor_force_min"] > 0
    np.testing.assert_allclose(out["gamma"], 1e-7 * (2 * np.pi * 700) ** 2 / 9.81, rtol=1e-3)
    path = tmp_path / "dem.nc"
    msg = wf.dem_file(path, params, seed=3)
    assert "wrote" in msg
    ds = xr.load_dataset(path)
    assert ds["theta"].sizes["time"] == 32 and "floor_force" in ds
    assert ds.attrs["a_s"] == 1e-7 and "lammps_version" in ds.attrs
    # an energy budget not recorded is absent from the file, not NaN
    numbers = [v for v in ds.attrs.values() if isinstance(v, (float, np.floating))]
    assert numbers and np.all(np.isfinite(numbers)) and "energy_work" not in ds.attrs


SMALL3D = {"n_grains": 250, "dimensions": 3, "width": 7.0, "min_depth": 2.0, "bed_seed": 2,
           "normal_stiffness": 200.0}


def test_workflow_refuses_a_wait_longer_than_the_record():
    with pytest.raises(ValueError, match="wait_cycles=9 must leave at least 4"):
        wf.dem_summary({**SMALL3D, "a_s": 1e-5, "f_s": 50.0, "n_cycles": 10, "wait_cycles": 9})


@needs_lammps
@pytest.mark.slow
def test_3d_point_through_the_sweep_kind():
    params = {**SMALL3D, "a_s": 1e-5, "f_s": 60.0, "n_cycles": 8, "samples_per_cycle": 8,
              "n_precondition": 1, "n_ramp": 1, "n_relax": 0, "wait_cycles": 2}
    out = get_point_kind("dem").function(params, np.random.SeedSequence(3))
    assert out["dimensions"] == 3 and out["probe_delta"] == pytest.approx(1.0)
    assert 0.536 < out["packing_fraction"] < 0.64
    assert out["n_cycles_recorded"] == 5 and out["wait_cycles"] == 2
    assert out["jumps_first_half"] + out["jumps_second_half"] <= out["n_jumps"]
    assert np.isfinite(out["stationarity_z"]) and out["stationary"] in (0, 1)
    assert out["floor_force_min"] > 0


def _point_in_daemon(queue):
    try:
        wf.dem_point({"a_s": 1e-4, "f_s": 400.0, "n_grains": 150, "n_cycles": 4},
                     np.random.SeedSequence(1))
    except Exception as exc:  # noqa: BLE001 - the type is the result
        queue.put(f"{type(exc).__name__}: {exc}")


def test_dem_point_runs_inside_a_daemonic_worker():
    # Dask's workers are daemonic processes: a point must still get its own process (a
    # multiprocessing child was refused there: "daemonic processes are not allowed to have
    # children"); the child's error comes back as itself
    import multiprocessing

    ctx = multiprocessing.get_context("fork")   # the target needs no import
    queue = ctx.Queue()
    proc = ctx.Process(target=_point_in_daemon, args=(queue,), daemon=True)
    proc.start()
    got = queue.get(timeout=120)
    proc.join(30)
    assert got.startswith("ValueError") and "Gamma = 64.4 >= 1" in got


def _aging_theta(n_cyc=2000, spc=16, sigma=1e-5, jump=2e-4, seed=4):
    """Written here: a jump rate relaxing from 0.45 to 0.05 per cycle over ~150 cycles after
    the ramp (an aging transient), then stationary; Gaussian fluctuations on every sample."""
    rng = np.random.default_rng(seed)
    rate = 0.05 + 0.4 * np.exp(-np.arange(n_cyc) / 150.0)
    steps = np.where(rng.random(n_cyc) < rate, jump * rng.choice([-1.0, 1.0], n_cyc), 0.0)
    strobe = np.concatenate([[0.0], np.cumsum(steps)])
    frac = np.arange(spc) / spc
    theta = (strobe[:-1, None] + steps[:, None] * frac[None, :]).ravel()
    theta = np.append(theta, strobe[-1]) + sigma * rng.standard_normal(theta.size + 1)
    return xr.DataArray(theta, dims=("time",), attrs={"samples_per_cycle": spc, "f_s": 100.0})


@pytest.mark.parametrize("seed", [5, 6, 7])
def test_record_summary_waits_as_long_as_its_aging_curve_says(seed):
    th = _aging_theta(seed=seed)
    with pytest.warns(Warning, match="not stationary"):
        fixed = wf.record_summary(th, 4, jump_scale="spread")
    assert fixed["stationary"] == 0 and fixed["wait_auto"] == 0
    auto = wf.record_summary(th, "auto", jump_scale="spread")
    assert auto["wait_auto"] == 1 and auto["stationary"] == 1
    # the transient's excess decays as exp(-t / 150 cycles): a cut of tens to hundreds of
    # cycles (the halves test's power decides how much of the tail is left)
    assert 30 <= auto["wait_cycles"] <= 1000
    assert auto["n_cycles_recorded"] == 2000 - auto["wait_cycles"]
    rate = auto["aging_rate"]
    assert rate.shape == (wf.AGING_WINDOWS,) and rate[0] > 3 * rate[-1]
    # after the wait the rate is nearer the stationary 0.05 per cycle than after 4 cycles
    after = auto["n_jumps"] / auto["n_cycles_recorded"]
    before = fixed["n_jumps"] / fixed["n_cycles_recorded"]
    assert abs(after - 0.05) < abs(before - 0.05)
    assert np.isfinite(auto["step_aic_gain"]) and 0 <= auto["step_p_below"] <= 1


def test_wait_cycles_must_be_a_count_or_auto():
    with pytest.raises(ValueError, match="wait_cycles must be a whole number of cycles or"):
        wf.dem_summary({**SMALL3D, "a_s": 1e-5, "f_s": 50.0, "n_cycles": 10,
                        "wait_cycles": "later"})
