"""granex.io: reading series and tau tables, atomic writers."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
import xarray as xr

from granex import io


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def test_read_series_csv_time_column_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    theta = np.cumsum(rng.normal(size=500)) * 1e-4
    t = 10.0 + np.arange(500) / 113.0
    io.write_csv(tmp_path / "s.csv", {"time": t, "theta": theta}, comments={"units": "rad"})
    da = io.read_series(tmp_path / "s.csv")
    np.testing.assert_allclose(da.values, theta, rtol=0, atol=0)
    assert da.attrs["sample_rate"] == pytest.approx(113.0, rel=1e-12)
    np.testing.assert_allclose(da["time"].values, t, rtol=1e-12, atol=1e-12)
    assert da.attrs["units"] == "rad"


def test_read_series_csv_mrad_and_sample_rate(tmp_path):
    _write(tmp_path / "m.csv", "# a comment\ntheta\n1.5\n-2.0\n3.0\n")
    da = io.read_series(tmp_path / "m.csv", sample_rate=50.0, units="mrad")
    np.testing.assert_allclose(da.values, [1.5e-3, -2e-3, 3e-3], rtol=1e-15, atol=0)
    np.testing.assert_allclose(da["time"].values, [0.0, 0.02, 0.04], rtol=0, atol=1e-15)
    # a column named theta_mrad says its unit
    _write(tmp_path / "m2.csv", "t,theta_mrad\n0,1\n0.5,2\n1.0,4\n")
    da = io.read_series(tmp_path / "m2.csv")
    np.testing.assert_allclose(da.values, [1e-3, 2e-3, 4e-3], rtol=1e-15, atol=0)
    assert da.attrs["sample_rate"] == pytest.approx(2.0, rel=1e-12)


@pytest.mark.filterwarnings("ignore::granex.errors.UnitPlausibilityWarning")  # 0..1 rad
def test_read_series_npy_and_netcdf(tmp_path):
    x = np.linspace(0, 1, 11)
    np.save(tmp_path / "x.npy", x)
    da = io.read_series(tmp_path / "x.npy", sample_rate=10.0)
    np.testing.assert_array_equal(da.values, x)
    arr = xr.DataArray(x * 1e3, dims="time", coords={"time": np.arange(11) * 0.25},
                       name="theta", attrs={"units": "mrad", "tau_x": 3.0, "flag": True,
                                            "nested": {"a": 1}, "nothing": None})
    io.write_netcdf(tmp_path / "x.nc", arr)
    back = io.read_series(tmp_path / "x.nc")
    np.testing.assert_allclose(back.values, x, rtol=1e-15, atol=0)
    assert back.attrs["sample_rate"] == pytest.approx(4.0, rel=1e-12)
    assert back.attrs["tau_x"] == 3.0
    assert back.attrs["flag"] == 1
    assert json.loads(back.attrs["nested"]) == {"a": 1}


@pytest.mark.parametrize(
    ("text", "kwargs", "match"),
    [
        ("theta\n1\n2\n", {}, "no time axis"),
        ("1,2\n3,4\n", {"sample_rate": 1.0}, "no header row and 2 columns"),
        ("time,theta\n0,1\n1\n", {}, "line 3: 1 values"),
        ("time,theta\n0,1\n1,abc\n", {}, "'abc' is not a number"),
        ("time,theta\n0,1\n1,2\n3,3\n", {}, "not uniformly sampled"),
        ("time,theta\n0,1\n1,inf\n2,3\n", {}, "1 infinite angle value"),
        ("time,theta\n0,1\n,2\n2,3\n", {}, "non-finite value at data row 2"),
        ("time,a,b\n0,1,2\n1,2,3\n", {}, "cannot tell which column"),
        ("time,theta\n0,1\n1,2\n", {"column": "phi"}, "no column 'phi'"),
        ("time,theta\n0,1\n1,2\n", {"sample_rate": 5.0}, "sample_rate=5 Hz was given"),
        ("theta\n1\n", {"sample_rate": 1.0}, "at least 2"),
    ],
)
def test_read_series_errors(tmp_path, text, kwargs, match):
    path = _write(tmp_path / "bad.csv", text)
    with pytest.raises(io.InputFileError, match=match):
        io.read_series(path, **kwargs)


def test_read_series_bad_arguments(tmp_path):
    path = _write(tmp_path / "ok.csv", "theta\n1\n2\n")
    with pytest.raises(ValueError, match="sample_rate must be"):
        io.read_series(path, sample_rate=-1.0)
    with pytest.raises(ValueError, match="units must be one of"):
        io.read_series(path, sample_rate=1.0, units="furlong")
    with pytest.raises(FileNotFoundError, match="no such file"):
        io.read_series(tmp_path / "missing.csv")
    (tmp_path / "junk.nc").write_bytes(b"not a netcdf file")
    with pytest.raises(io.InputFileError, match="not a readable netCDF"):
        io.read_series(tmp_path / "junk.nc")
    (tmp_path / "x.xyz").write_text("1")
    with pytest.raises(io.InputFileError, match="unknown file type"):
        io.read_series(tmp_path / "x.xyz")
    np.save(tmp_path / "two.npy", np.zeros((3, 4)))
    with pytest.raises(io.InputFileError, match="not a 1-D series"):
        io.read_series(tmp_path / "two.npy", sample_rate=1.0)


def test_read_tau_table_variants(tmp_path):
    p = _write(tmp_path / "t.csv", "a_s [m],f_s,tau,tau_err\n1e-6,113,2.0,0.2\n4e-6,60,1.0,0.05\n")
    t = io.read_tau_table(p)
    np.testing.assert_allclose(t.upsilon, [1e-3, 2e-3], rtol=1e-15, atol=0)
    np.testing.assert_allclose(t.sigma, [0.1, 0.05], rtol=1e-15, atol=0)
    np.testing.assert_array_equal(t.f_s, [113.0, 60.0])
    assert len(t) == 2
    p = _write(tmp_path / "u.csv", "upsilon,tau,sigma_ln_tau\n1e-3,2.0,0.3\n2e-3,1.0,0.2\n")
    t = io.read_tau_table(p)
    np.testing.assert_allclose(t.a_s, [1e-6, 4e-6], rtol=1e-15, atol=0)
    np.testing.assert_allclose(t.sigma, [0.3, 0.2], rtol=0, atol=0)
    assert t.f_s is None


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("a_s,f_s,taux\n1e-6,113,2\n2e-6,113,1\n", r"no 'tau' column \(columns: a_s, f_s, taux\)"),
        ("a_s,f_s\n1e-6,113\n2e-6,113\n", "no 'tau' column"),
        ("f_s,tau\n113,2\n113,1\n", "neither an 'a_s' nor an 'upsilon'"),
        ("a_s,upsilon,tau\n1e-6,1e-3,2\n2e-6,1e-3,1\n",
         "columns 'a_s' and 'upsilon' disagree at data row 2"),
        ("a_s,tau\n1e-6,2\n2e-6,-1\n", "'tau' must be > 0, got -1.0 at data row 2"),
        ("a_s,tau\n1e-6,2\n", "single row"),
        ("a_s,tau,tau_err,sigma_ln_tau\n1e-6,2,1,1\n2e-6,1,1,1\n", "several error columns"),
    ],
)
def test_read_tau_table_errors(tmp_path, text, match):
    path = _write(tmp_path / "bad.csv", text)
    with pytest.raises(io.InputFileError, match=match):
        io.read_tau_table(path)


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    dest = tmp_path / "out.json"
    with pytest.raises(RuntimeError), io.atomic_path(dest) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    io.write_json(dest, {"x": np.float64(1.5), "inf": math.inf, "arr": np.arange(3)})
    assert json.loads(dest.read_text()) == {"x": 1.5, "inf": "inf", "arr": [0, 1, 2]}
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_staged_outputs_failed_rename_leaves_no_temporary(tmp_path):
    with pytest.raises(OSError), io.staged_outputs() as stage:
        io.write_text(stage.path(tmp_path / "a.txt"), "a")
        io.write_text(stage.path(tmp_path / "b"), "b")
        (tmp_path / "b").mkdir()  # the second rename fails: a directory is in the way
        (tmp_path / "b" / "x").write_text("keep")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b"]
    assert [p.name for p in (tmp_path / "b").iterdir()] == ["x"]


def test_temporary_names_carry_the_writer_pid(tmp_path):
    # granex.sweep.Store.clean_temporaries reads the pid at this place of the name
    with io.atomic_path(tmp_path / "point.nc") as tmp:
        name = tmp.name
        assert name.startswith(".point.nc.") and name.endswith(".tmp")
        assert name.rsplit(".", 3)[-3] == str(os.getpid())
    assert [p.name for p in tmp_path.iterdir()] == ["point.nc"]


def test_staged_outputs_all_or_nothing(tmp_path):
    with pytest.raises(ValueError), io.staged_outputs() as stage:
        io.write_text(stage.path(tmp_path / "a.txt"), "a")
        io.write_text(stage.path(tmp_path / "b.txt"), "b")
        raise ValueError("fails after two files")
    assert list(tmp_path.iterdir()) == []
    with io.staged_outputs() as stage:
        io.write_text(stage.path(tmp_path / "a.txt"), "a")
        io.write_text(stage.path(tmp_path / "b.txt"), "b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]


def test_output_directory(tmp_path):
    out = tmp_path / "res"
    with pytest.raises(KeyError), io.output_directory(out) as tmp:
        (tmp / "x.txt").write_text("x")
        raise KeyError("fails")
    assert list(tmp_path.iterdir()) == []
    with io.output_directory(out) as tmp:
        (tmp / "x.txt").write_text("x1")
        (tmp / "sub").mkdir()
        (tmp / "sub" / "y.txt").write_text("y")
    assert (out / "x.txt").read_text() == "x1"
    # an existing folder keeps its other files; same names are replaced
    (out / "mine.txt").write_text("keep")
    with io.output_directory(out) as tmp:
        (tmp / "x.txt").write_text("x2")
    assert (out / "x.txt").read_text() == "x2"
    assert (out / "mine.txt").read_text() == "keep"
    assert (out / "sub" / "y.txt").read_text() == "y"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


def test_write_csv_dataset_and_errors(tmp_path):
    ds = xr.Dataset({"tau": ("point", np.array([1.0, 2.0]), {"units": "s"})},
                    coords={"a_s": ("point", np.array([1e-6, 2e-6]), {"units": "m"})})
    io.write_csv(tmp_path / "d.csv", ds)
    text = (tmp_path / "d.csv").read_text()
    assert text.splitlines()[0] == "# units: a_s=m, tau=s"
    table = io.read_table(tmp_path / "d.csv")
    np.testing.assert_array_equal(table["tau"], [1.0, 2.0])
    np.testing.assert_array_equal(table["a_s"], [1e-6, 2e-6])
    with pytest.raises(ValueError, match="different lengths"):
        io.write_csv(tmp_path / "e.csv", {"a": [1, 2], "b": [1]})
    assert not (tmp_path / "e.csv").exists()


@pytest.mark.filterwarnings("ignore::granex.errors.UnitPlausibilityWarning")  # 0..1 rad
@pytest.mark.parametrize("engine", [None, "scipy"])
def test_write_netcdf_engines_round_trip(tmp_path, engine):
    # scipy (netCDF-3) is what a plain `pip install granex` writes with; it must read back,
    # also with an empty variable (a series without fracture)
    ds = xr.Dataset({"theta": ("time", np.linspace(0, 1, 7), {"units": "rad"}),
                     "fracture_time": ("fracture", np.zeros(0), {"units": "s"})},
                    coords={"time": ("time", np.arange(7) / 2.0, {"units": "s"})},
                    attrs={"n_fractures": 0, "ok": True, "params": {"beta": 0.95}})
    path = tmp_path / "e.nc"
    io.write_netcdf(path, ds, engine=engine)
    back = io.read_series(path)
    np.testing.assert_array_equal(back.values, ds["theta"].values)
    assert back.attrs["sample_rate"] == 2.0 and back.attrs["n_fractures"] == 0
    assert json.loads(back.attrs["params"]) == {"beta": 0.95}
    if engine == "scipy":
        assert back.attrs["empty_variables"] == "fracture_time"
    assert [p.name for p in tmp_path.iterdir()] == ["e.nc"]
