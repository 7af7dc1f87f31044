"""granex.workflows.materials: one builder, so a file, a flag and a sweep parameter agree."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from granex import cli, evt, model
from granex.errors import InputFileError
from granex.sweep import Sweep, get_point_kind
from granex.workflows.materials import build_model, read_material_file

DEFAULT_ATTEMPT = 1.035718644524838e-03  # s, model.default_material()'s attempt time

MATERIAL = """\
[material]
a0 = "20nm"
theta_el = "0.06mrad"
theta_f = "0.8mrad"
parent = "stretched_exponential"
beta = 0.9
coupling = "walk"

[shaking]
amplitude = "0.64um"
frequency = "113Hz"
duration = "1min"
seed = 3
"""


def _reference(theta_f: float = 9e-4) -> model.ExtremeEventModel:
    # the material of MATERIAL with --theta-f 0.9mrad, built by hand; the fields the file does
    # not set are the default material's documented ones (its fixed attempt time of
    # 1.036 ms, gamma_f = 1)
    return model.ExtremeEventModel(a0=20e-9, theta_el=6e-5, theta_f=theta_f, n=None,
                                   parent=evt.get_parent("stretched_exponential", beta=0.9),
                                   coupling="walk", attempt=DEFAULT_ATTEMPT, gamma_f=1.0)


def _rows(path):
    with open(path, newline="") as fh:
        return [row for row in csv.reader(fh) if row and not row[0].startswith("#")]


@pytest.mark.filterwarnings("ignore::granex.errors.FluidRegimeWarning")
def test_model_with_the_walk_coupling_through_the_cli(run_cli, tmp_path):
    # the walk sets N(a_s) itself: the default material's n is dropped, not an error
    res = run_cli("model", "--coupling", "walk", "--out", str(tmp_path / "m"))
    assert res.exit_code == 0, res.output
    assert "no closed form for coupling 'walk'" in res.output
    rec = json.loads((tmp_path / "m" / "model.json").read_text())
    assert rec["material"]["coupling"] == "walk" and rec["material"]["n"] is None
    assert rec["vft_parameters"]["A"] is None
    base = model.default_material()
    ref = model.ExtremeEventModel(a0=base.a0, theta_el=base.theta_el, theta_f=base.theta_f,
                                  n=None, coupling="walk", attempt=base.attempt,
                                  parent=base.parent)
    header, *rows = _rows(tmp_path / "m" / "model_curves.csv")
    col = {k: np.array([r[header.index(k)] for r in rows]) for k in header}
    f_s, a_s = col["f_s"].astype(float), col["a_s"].astype(float)
    assert sorted(set(f_s.tolist())) == [50.0, 113.0, 200.0]  # reproduce's Plan
    for f in (50.0, 113.0, 200.0):
        sel = f_s == f
        want = np.asarray(ref.log_tau(a_s[sel], f), dtype=float)
        assert np.isinf(want).any() and np.isfinite(want).any()  # elastic and extreme regimes
        np.testing.assert_allclose(col["ln_tau_exact"][sel].astype(float), want, rtol=1e-12,
                                   atol=0)
    # the asymptotic forms need n > 1, i.e. a_s > 2 a0: elsewhere +inf (elastic) or NaN, said
    gumbel = col["ln_tau_gumbel"].astype(float)
    undefined = (a_s > base.a0) & (a_s <= 2 * base.a0)
    assert undefined.any()
    assert np.isnan(gumbel[undefined]).all() and not np.isnan(gumbel[~undefined]).any()
    assert any("'gumbel' is undefined at" in w for w in rec["warnings"])
    # an n given together with the walk is the model's error, one line
    res = CliRunner().invoke(cli.main, ["model", "--coupling", "walk", "--n-fluctuations", "3",
                                        "--out", str(tmp_path / "x")])
    assert res.exit_code == 2
    assert "n must be None for coupling 'walk'" in res.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.filterwarnings("ignore::granex.errors.FluidRegimeWarning")
def test_file_and_flags_mean_the_same_in_model_simulate_and_sweep(run_cli, tmp_path):
    path = tmp_path / "material.toml"
    path.write_text(MATERIAL)
    ref = _reference()
    a_s, f_s = 0.64e-6, 113.0

    # granex model
    res = run_cli("model", "--material", str(path), "--theta-f", "0.9mrad", "-f", "113Hz",
                  "--points", "20", "--out", str(tmp_path / "m"))
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "m" / "model.json").read_text())
    want = {"a0": 20e-9, "theta_el": 6e-5, "theta_f": 9e-4, "n": None,
            "parent": "stretched_exponential", "parent_beta": 0.9, "coupling": "walk",
            "attempt": DEFAULT_ATTEMPT, "gamma_f": 1.0}
    assert rec["material"].keys() == want.keys()
    for key, value in want.items():
        if isinstance(value, float):
            assert rec["material"][key] == pytest.approx(value, rel=1e-15), key
        else:
            assert rec["material"][key] == value, key
    header, *rows = _rows(tmp_path / "m" / "model_curves.csv")
    a_grid = np.array([float(r[header.index("a_s")]) for r in rows])
    np.testing.assert_allclose([float(r[header.index("ln_tau_exact")]) for r in rows],
                               ref.log_tau(a_grid, f_s), rtol=1e-12)

    # granex simulate: the series' metadata is the same material, its tau_x the model's
    nc = tmp_path / "s.nc"
    res = run_cli("simulate", "--material", str(path), "--theta-f", "0.9mrad", "-o", str(nc))
    assert res.exit_code == 0, res.output
    with xr.open_dataset(nc) as ds:
        attrs = dict(ds.attrs)
    assert attrs["model_coupling"] == "walk" and "model_n" not in attrs
    assert attrs["model_parent"] == "stretched_exponential"
    assert attrs["model_parent_beta"] == pytest.approx(0.9, rel=1e-15)
    for key in ("a0", "theta_el", "theta_f"):
        assert attrs[f"model_{key}"] == pytest.approx(getattr(ref, key), rel=1e-15), key
    assert attrs["tau_x"] == pytest.approx(float(ref.tau(a_s, f_s)), rel=1e-12)

    # a sweep point with the same parameters (the file's values, the flag's override)
    params = {k: v for k, v in read_material_file(path).items()
              if k not in ("a_s", "f_s", "duration", "seed")}
    params["theta_f"] = 9e-4
    sweep = Sweep(kind="model", axes={"a_s": [a_s]}, fixed={**params, "f_s": f_s},
                  root_seed=1)
    point = next(sweep.points())
    out = get_point_kind("model").function(point.params, point.seed_sequence())
    assert out["log_tau"] == pytest.approx(float(ref.log_tau(a_s, f_s)), rel=1e-13)
    assert out["n_fluctuations"] == pytest.approx((a_s - 20e-9) / 20e-9, rel=1e-12)


def test_build_model_defaults_overrides_and_errors(tmp_path):
    base = model.default_material()
    assert build_model() == base
    assert build_model({"a0": None, "n": None}) == base      # None: not given
    assert base.attempt == DEFAULT_ATTEMPT
    assert build_model({"parent": "laplace"}) == model.ExtremeEventModel(
        a0=base.a0, theta_el=base.theta_el, theta_f=base.theta_f, n=base.n,
        parent=evt.get_parent("laplace"), attempt=base.attempt)
    # a shape given alone keeps the default parent's name (a stretched exponential)
    assert build_model({"beta": 0.8}).parent == evt.StretchedExponential(0.8)
    with pytest.raises(ValueError, match="parent 'stretched_exponential': it takes beta"):
        build_model({"nu": 5.0})
    with pytest.raises(ValueError, match="parent 'gaussian': it takes no parameters"):
        build_model({"parent": "gaussian", "beta": 0.8})
    path = tmp_path / "m.toml"
    path.write_text(MATERIAL)
    assert build_model({"theta_f": 9e-4}, file=path) == _reference()
    assert build_model({"theta_f": 9e-4, "amplitude": 1.0}, file=path) == _reference()
    with pytest.raises(ValueError, match="beta must be a number, got 'x'"):
        build_model({"parent": "stretched_exponential", "beta": "x"})
    (tmp_path / "bad.toml").write_text("[material]\nzeta = 1\n")
    with pytest.raises(InputFileError, match="unknown material key 'zeta'"):
        build_model(file=tmp_path / "bad.toml")
    (tmp_path / "seed.toml").write_text("[shaking]\nseed = 1.5\n")
    with pytest.raises(InputFileError, match="seed must be an integer, got 1.5"):
        read_material_file(tmp_path / "seed.toml")
    # [shaking] amplitude and frequency are the aliases of a_s and f_s (a sweep's names)
    assert math.isclose(read_material_file(path)["a_s"], 0.64e-6, rel_tol=1e-15)
    assert read_material_file(path)["f_s"] == 113.0
    (tmp_path / "twice.toml").write_text('[shaking]\na_s = "1um"\namplitude = "2um"\n')
    with pytest.raises(InputFileError, match="gives a_s twice"):
        read_material_file(tmp_path / "twice.toml")
