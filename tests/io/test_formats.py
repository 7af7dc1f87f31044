"""Series files as labs write them (issue 12 "inputs", issue 17 C/D): granex.io.read_series and
``granex analyze`` on separators, BOMs, headerless columns, units in headers, epoch stamps,
dropouts, and the typed chunked reader.

Every expected value is computed here from the arrays the test itself wrote, with the unit
factors written out by hand (1e-3, 1e-6, pi/180), not from granex's tables.
"""

from __future__ import annotations

import json
import math
import tracemalloc
import warnings

import numpy as np
import pytest
from click.testing import CliRunner

from granex import analysis, cli, io
from granex.errors import InputFileError, UnitPlausibilityWarning


def _walk(n=4000, seed=5, scale=1e-3):
    """A seeded Gaussian random walk [in the unit the caller writes it in]."""
    return np.cumsum(np.random.default_rng(seed).normal(scale=scale, size=n))


def _write_rows(path, header, columns, sep=",", fmt="{:.17g}", bom=False, comments=()):
    lines = [*(f"# {c}" for c in comments)]
    if header is not None:
        lines.append(header)
    lines += [sep.join(fmt.format(v) for v in row) for row in zip(*columns, strict=True)]
    text = "\n".join(lines) + "\n"
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode("utf-8"))
    return path


def _quiet(fn, *args, **kwargs):
    """Call with granex's unit-plausibility warning turned into an error (none expected)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnitPlausibilityWarning)
        return fn(*args, **kwargs)


# --------------------------------------------------------------------------- separators, BOM


@pytest.mark.parametrize("sep", [",", "\t", ";", " ", "   "])
def test_separators_read_the_same_numbers(tmp_path, sep):
    t = np.arange(300) / 50.0
    x = _walk(300)
    path = _write_rows(tmp_path / "s.csv", sep.join(["time", "theta"]), [t, x], sep=sep)
    da = _quiet(io.read_series, path)
    np.testing.assert_array_equal(da.values, x)
    assert da.attrs["sample_rate"] == pytest.approx(50.0, rel=1e-12)


def test_blank_separated_header_with_units_in_brackets(tmp_path):
    t = np.arange(100) * 2e-3  # in ms below
    x = _walk(100)
    path = _write_rows(tmp_path / "s.txt", "t [ms]   theta [mrad]", [t * 1e3, x], sep="  ")
    da = _quiet(io.read_series, path)
    np.testing.assert_allclose(da.values, x * 1e-3, rtol=1e-15, atol=0)
    assert da.attrs["sample_rate"] == pytest.approx(500.0, rel=1e-9)


def test_utf8_bom_csv_has_its_time_axis(tmp_path):
    # issue 17 D: as spreadsheets write it, the BOM is not part of the first column's name
    t, x = np.arange(200) / 10.0, _walk(200)
    path = _write_rows(tmp_path / "bom.csv", "time,theta [mrad]", [t, x], bom=True)
    da = _quiet(io.read_series, path)
    assert da.attrs["sample_rate"] == pytest.approx(10.0, rel=1e-12)
    np.testing.assert_allclose(da.values, x * 1e-3, rtol=1e-15, atol=0)
    assert da.attrs["columns"] == "theta=theta [mrad], time=time"


def test_utf16_unicode_text_export(tmp_path):
    t, x = np.arange(50) / 4.0, _walk(50)
    text = "time\ttheta [mrad]\r\n" + "".join(f"{a!r}\t{b!r}\r\n"
                                               for a, b in zip(t.tolist(), x.tolist(), strict=True))
    (tmp_path / "u16.txt").write_bytes(text.encode("utf-16"))   # with its byte-order mark
    da = _quiet(io.read_series, tmp_path / "u16.txt")
    np.testing.assert_allclose(da.values, x * 1e-3, rtol=1e-15, atol=0)
    assert da.attrs["sample_rate"] == pytest.approx(4.0, rel=1e-12)


def test_quoted_cells_and_comment_lines_inside_the_data(tmp_path):
    path = tmp_path / "q.csv"
    path.write_text('"time","theta [urad]"\n"0","1.5"\n# a note\n"0.5","2.5"\n\n1.0,3.5\n')
    da = _quiet(io.read_series, path)
    np.testing.assert_allclose(da.values, [1.5e-6, 2.5e-6, 3.5e-6], rtol=1e-15, atol=0)


def test_decimal_commas_are_refused_with_a_hint(tmp_path):
    path = tmp_path / "eu.csv"
    path.write_text("time;theta [mrad]\n0;1,5\n1;2,5\n")
    with pytest.raises(io.InputFileError, match="line 2, column 'theta \\[mrad\\]': '1,5'") as e:
        io.read_series(path)
    assert "decimal point" in e.value.hint


def test_headerless_single_column_with_a_sample_rate(tmp_path):
    x = _walk(500)
    path = _write_rows(tmp_path / "one.csv", None, [x])
    with pytest.raises(io.InputFileError, match="has no time axis") as exc:
        io.read_series(path)
    assert "--sample-rate" in exc.value.hint
    da = _quiet(io.read_series, path, sample_rate=113.0, units="mrad")
    np.testing.assert_allclose(da.values, x * 1e-3, rtol=1e-15, atol=0)
    np.testing.assert_allclose(da["time"].values, np.arange(500) / 113.0, rtol=1e-13, atol=0)
    assert da.attrs["input_units"] == "mrad" and da.attrs["input_units_source"] == "argument"
    with pytest.raises(io.InputFileError, match="no header row and 2 columns"):
        io.read_series(_write_rows(tmp_path / "two.csv", None, [x, x]), sample_rate=1.0)
    with pytest.raises(io.InputFileError, match="no column names"):
        io.read_series(path, sample_rate=1.0, column="theta")


# --------------------------------------------------------------------------- units


@pytest.mark.parametrize(
    ("header", "factor", "unit", "source"),
    [
        ("theta [mrad]", 1e-3, "mrad", "header"),
        ("theta (urad)", 1e-6, "urad", "header"),
        ("theta [\u00b5rad]", 1e-6, "\u00b5rad", "header"),
        ("theta_mrad", 1e-3, "mrad", "column name"),
        ("theta_urad", 1e-6, "urad", "column name"),
        ("theta [deg]", math.pi / 180, "deg", "header"),
        ("theta_deg", math.pi / 180, "deg", "column name"),
        ("Theta [MRAD]", 1e-3, "MRAD", "header"),
        ("theta [rad]", 1.0, "rad", "header"),
        ("angle/mrad", 1e-3, "mrad", "column name"),
    ],
)
def test_angle_units_from_the_header(tmp_path, header, factor, unit, source):
    x = _walk(50, scale=1e-4) / factor   # a plausible angle in rad, written in the unit
    path = _write_rows(tmp_path / "u.csv", f"time,{header}", [np.arange(50.0), x])
    da = _quiet(io.read_series, path)
    np.testing.assert_allclose(da.values, x * factor, rtol=1e-15, atol=0)
    assert (da.attrs["input_units"], da.attrs["input_units_source"]) == (unit, source)
    assert da.attrs["units"] == "rad"


@pytest.mark.parametrize(
    ("header", "factor"),
    [("time [ms]", 1e-3), ("t [s]", 1.0), ("time_ms", 1e-3), ("t (min)", 60.0),
     ("time [us]", 1e-6), ("timestamp [h]", 3600.0)],
)
def test_time_units_from_the_header(tmp_path, header, factor):
    t = np.arange(64) * 4.0   # steps of 4 in the column's unit
    path = _write_rows(tmp_path / "t.csv", f"{header},theta [mrad]", [t, _walk(64)])
    da = _quiet(io.read_series, path)
    assert da.attrs["sample_rate"] == pytest.approx(1.0 / (4.0 * factor), rel=1e-12)
    assert da.attrs["input_time_units_source"] in ("header", "column name")


def test_units_from_a_units_comment_and_the_time_units_argument(tmp_path):
    # granex.io.write_csv writes '# units: name=unit, ...'
    x = _walk(40)
    io.write_csv(tmp_path / "w.csv", {"time": np.arange(40) * 10.0, "theta": x},
                 comments={"units": "time=ms, theta=mrad"})
    da = _quiet(io.read_series, tmp_path / "w.csv")
    np.testing.assert_allclose(da.values, x * 1e-3, rtol=1e-15, atol=0)
    assert da.attrs["sample_rate"] == pytest.approx(100.0, rel=1e-12)
    assert da.attrs["input_units_source"] == "file comment"
    path = _write_rows(tmp_path / "n.csv", "time,theta [mrad]", [np.arange(40) * 10.0, x])
    da = _quiet(io.read_series, path, time_units="ms")
    assert da.attrs["sample_rate"] == pytest.approx(100.0, rel=1e-12)
    assert da.attrs["input_time_units_source"] == "argument"


def test_no_unit_stated_is_reported_as_assumed(tmp_path):
    path = _write_rows(tmp_path / "p.csv", "time,theta", [np.arange(30.0), _walk(30, scale=1e-5)])
    da = _quiet(io.read_series, path)
    assert (da.attrs["input_units"], da.attrs["input_units_source"]) == ("rad", "assumed")
    assert (da.attrs["input_time_units"], da.attrs["input_time_units_source"]) == ("s",
                                                                                 "assumed")


@pytest.mark.parametrize(
    ("header", "kwargs", "match"),
    [
        ("time,theta [furlong]", {}, "unit 'furlong', which granex does not know for an angle"),
        ("time,theta [degrees]", {}, "unit 'degrees'"),
        ("time,theta [ms]", {}, "unit 'ms', which granex does not know for an angle"),
        ("time [fortnight],theta", {}, "unit 'fortnight', which granex does not know for a time"),
        ("time [mrad],theta", {}, "for a time"),
        ("time,theta_mrad [urad]", {}, "names two units"),
        ("time,theta [urad]", {"units": "mrad"}, "states its angles in 'urad' .* units='mrad'"),
        ("time [s],theta", {"time_units": "ms"}, "states its unit but time_units='ms'"),
        ("time,theta,theta_mrad", {}, "several angle columns"),
        ("time,t,theta", {}, "several time columns"),
    ],
)
def test_unknown_or_conflicting_units_are_refused(tmp_path, header, kwargs, match):
    n = header.count(",") + 1
    path = _write_rows(tmp_path / "bad.csv", header, [np.arange(5.0)] * n)
    with pytest.raises(io.InputFileError, match=match):
        io.read_series(path, **kwargs)


@pytest.mark.parametrize("bad", ["furlong", "milliradian", "", "degrees"])
def test_unknown_units_argument_is_a_value_error(tmp_path, bad):
    path = _write_rows(tmp_path / "ok.csv", "theta", [np.arange(5.0)])
    with pytest.raises(ValueError, match="units must be one of"):
        io.read_series(path, sample_rate=1.0, units=bad)
    with pytest.raises(ValueError, match="time_units must be one of"):
        io.read_series(path, sample_rate=1.0, time_units=bad or "parsec")


@pytest.mark.parametrize(
    ("header", "scale", "units", "match"),
    [
        ("theta", 0.05, None, r"'rad' \(assumed.*rms of [0-9.]+ rad.*--units mrad"),
        ("theta [rad]", 0.05, None, "from the header"),
        ("theta [mrad]", 1e-9, None, r"rms of \d\.\d+e-1[12] rad.*--units rad"),
        ("theta", 1e-13, "rad", "as given"),
    ],
)
def test_implausible_angle_scale_warns(tmp_path, header, scale, units, match):
    x = _walk(2000, scale=scale)
    path = _write_rows(tmp_path / "w.csv", f"time,{header}", [np.arange(2000.0), x])
    with pytest.warns(UnitPlausibilityWarning, match=match):
        io.read_series(path, units=units)


# --------------------------------------------------------------------------- columns


def test_column_by_name_with_its_unit(tmp_path):
    t, a, b = np.arange(20.0), _walk(20, seed=1, scale=10.0), _walk(20, seed=2, scale=0.01)
    path = _write_rows(tmp_path / "c.csv", "t,ch1 [urad],ch2_mrad", [t, a, b])
    with pytest.raises(io.InputFileError, match="cannot tell which column"):
        io.read_series(path)
    da = _quiet(io.read_series, path, column="ch2_mrad")
    np.testing.assert_allclose(da.values, b * 1e-3, rtol=1e-15, atol=0)
    da = _quiet(io.read_series, path, column="CH1 [urad]")
    np.testing.assert_allclose(da.values, a * 1e-6, rtol=1e-15, atol=0)
    da = _quiet(io.read_series, path, column="ch1")
    assert da.attrs["input_units"] == "urad"
    with pytest.raises(io.InputFileError, match="no column 'ch3'"):
        io.read_series(path, column="ch3")
    # a text column that is not used is never parsed
    path = _write_rows(tmp_path / "txt.csv", "time,theta [mrad],flag", [t, a, ["ok"] * 20],
                       fmt="{}")
    np.testing.assert_allclose(_quiet(io.read_series, path).values, a * 1e-3, rtol=1e-15)


# --------------------------------------------------------------------------- time stamps


@pytest.mark.parametrize(("t0", "rate", "unit", "fmt"),
                         [(1.7e9, 1000.0, "s", "{:.3f}"), (1.7e12, 100.0, "ms", "{:.0f}"),
                          (1.7e9, 113.0, "s", "{:.9f}")])
def test_epoch_time_stamps(tmp_path, t0, rate, unit, fmt):
    n = 5000
    factor = {"s": 1.0, "ms": 1e-3}[unit]
    t = t0 + np.arange(n) / rate / factor   # what a logger prints, in the column's unit
    x = _walk(n)
    path = tmp_path / "epoch.csv"
    path.write_text(f"time [{unit}],theta [mrad]\n" + "".join(
        f"{fmt.format(a)},{b!r}\n" for a, b in zip(t, x.tolist(), strict=True)))
    da = _quiet(io.read_series, path)
    assert da.attrs["sample_rate"] == pytest.approx(rate, rel=1e-9)
    assert da.attrs["time_origin"] == pytest.approx(t0 * factor, rel=1e-15)
    assert da.attrs["time_reference"].startswith("time since the first sample")
    np.testing.assert_allclose(da["time"].values, np.arange(n) / rate, rtol=1e-9, atol=1e-12)
    # the analysis takes it as it is (its own uniformity check is 1e-6 of a step)
    s = analysis.summarize(da)
    assert s.sample_rate == pytest.approx(rate, rel=1e-9)
    assert s.n_samples == n


def test_exactly_uniform_epoch_stamps_give_the_round_rate(tmp_path):
    # float64 holds 1.7e9 to 2.4e-7 s: over 4 ms the computed rate is 1000.013 Hz, but the
    # stamps cannot tell it from 1000 Hz
    path = tmp_path / "e.tsv"
    path.write_text("t\ttheta_urad\n" + "".join(f"{1.7e9 + k / 1000:.3f}\t{k}\n"
                                                 for k in range(5)))
    da = io.read_series(path)
    assert da.attrs["sample_rate"] == 1000.0
    # ordinary stamps keep their own values
    path = _write_rows(tmp_path / "o.csv", "time,theta_urad", [10.0 + np.arange(50) / 113.0,
                                                              np.arange(50.0)])
    da = io.read_series(path)
    np.testing.assert_allclose(da["time"].values, 10.0 + np.arange(50) / 113.0, rtol=1e-12)
    assert da.attrs["time_reference"] == "file time stamps"


@pytest.mark.parametrize(
    ("times", "match"),
    [([0, 1, 2, 2, 3], "does not increase at data row 4"),
     ([0, 1, 2, 1.5, 3], "does not increase at data row 4"),
     ([0, 1, 2.5, 3.5, 4.5], "not uniformly sampled"),
     ([0, 1, 2, 3.02, 4], "not uniformly sampled")],
)
def test_bad_time_columns(tmp_path, times, match):
    path = _write_rows(tmp_path / "b.csv", "time,theta [mrad]", [times, np.arange(5.0)])
    with pytest.raises(io.InputFileError, match=match):
        io.read_series(path)


# --------------------------------------------------------------------------- dropouts


def test_nan_dropouts_pass_through(tmp_path):
    x = _walk(12)
    cells = [repr(v) for v in x.tolist()]
    for i, token in ((2, ""), (5, "nan"), (6, "NaN"), (8, "NA"), (9, "N/A")):
        cells[i] = token
    path = tmp_path / "d.csv"
    path.write_text("time,theta [mrad]\n" + "".join(f"{k * 0.5},{c}\n"
                                                     for k, c in enumerate(cells)))
    da = _quiet(io.read_series, path)
    expected = x * 1e-3
    expected[[2, 5, 6, 8, 9]] = np.nan
    np.testing.assert_array_equal(np.isnan(da.values), np.isnan(expected))
    np.testing.assert_allclose(da.values, expected, rtol=1e-15, atol=0, equal_nan=True)
    assert da.attrs["n_missing"] == 5 and da.attrs["n_gap_samples"] == 0
    # never interpolated, also from .npy
    np.save(tmp_path / "d.npy", expected)
    back = _quiet(io.read_series, tmp_path / "d.npy", sample_rate=2.0)
    assert int(np.isnan(back.values).sum()) == 5


def test_missing_rows_become_nan_samples_at_their_place(tmp_path):
    rate = 20.0
    keep = np.r_[0:10, 13:30, 31:40]   # rows 10-12 and 30 were not written
    x = _walk(40)
    path = _write_rows(tmp_path / "g.csv", "time,theta [mrad]", [keep / rate, x[keep]])
    da = _quiet(io.read_series, path)
    assert da.size == 40 and da.attrs["n_gap_samples"] == 4 and da.attrs["n_missing"] == 4
    assert da.attrs["sample_rate"] == pytest.approx(rate, rel=1e-12)
    expected = np.full(40, np.nan)
    expected[keep] = x[keep] * 1e-3
    np.testing.assert_allclose(da.values, expected, rtol=1e-15, atol=0, equal_nan=True)


def test_infinite_or_all_missing_angles_are_refused(tmp_path):
    path = tmp_path / "i.csv"
    path.write_text("time,theta\n0,1\n1,-inf\n2,3\n")
    with pytest.raises(io.InputFileError, match="1 infinite angle value.*sample 1"):
        io.read_series(path)
    path.write_text("time,theta\n0,nan\n1,\n2,3\n")
    with pytest.raises(io.InputFileError, match="1 valid"):
        io.read_series(path)


# --------------------------------------------------------------------------- the chunked reader


def test_chunk_boundaries_give_numpy_s_numbers_and_exact_line_numbers(tmp_path, monkeypatch):
    monkeypatch.setattr("granex.io.read.delimited._CHUNK_CHARS", 97)   # many chunks, odd boundaries
    n = 3001
    t, x = np.arange(n) / 7.0, _walk(n)
    path = _write_rows(tmp_path / "c.csv", "time,theta [mrad]", [t, x])
    ref = np.loadtxt(path, delimiter=",", skiprows=1)
    da = _quiet(io.read_series, path)
    np.testing.assert_array_equal(da.values, ref[:, 1] * 1e-3)
    lines = path.read_text().splitlines()
    lines[2500] = lines[2500].replace(",", ",abc", 1)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(io.InputFileError, match=r"line 2501, column 'theta \[mrad\]': "
                                                r"'abc[-0-9.e]*' is not a number"):
        io.read_series(path)
    lines[2500] = "1,2,3"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(io.InputFileError, match="line 2501: 3 values, but the header has 2"):
        io.read_series(path)


def test_capacity_estimate_grows_when_rows_get_shorter(tmp_path, monkeypatch):
    monkeypatch.setattr("granex.io.read.delimited._CHUNK_CHARS", 1000)
    long_rows = [f"{k},{1e-3 * k:.17e}" for k in range(100)]
    short_rows = [f"{k},{k % 7}" for k in range(100, 3000)]
    path = tmp_path / "g.csv"
    path.write_text("time,theta [urad]\n" + "\n".join(long_rows + short_rows) + "\n")
    da = _quiet(io.read_series, path)
    ref = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(da.values, ref[:, 1] * 1e-6)


@pytest.mark.slow
def test_reading_holds_a_few_float64_per_row(tmp_path, monkeypatch):
    # issue 17 A: the old reader held ~500 bytes per row; the typed reader's peak (numpy's
    # allocations, traced) is the two columns (16 B/row), the time grid and the output
    # coordinate, plus one chunk of text
    monkeypatch.setattr("granex.io.read.delimited._CHUNK_CHARS", 1 << 16)
    n = 400_000
    path = tmp_path / "m.csv"
    with open(path, "w") as fh:
        fh.write("time,theta [mrad]\n")
        np.savetxt(fh, np.column_stack([np.arange(n) * 1e-3, _walk(n)]), fmt="%.6e",
                   delimiter=",")
    io.read_series(path)  # imports and caches out of the measurement
    tracemalloc.start()
    da = io.read_series(path)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert da.size == n
    assert peak < 40 * n, peak / n   # 33 B/row measured


# --------------------------------------------------------------------------- through the CLI


def _analyze(args):
    res = CliRunner().invoke(cli.main, ["analyze", *args], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return res


@pytest.mark.slow
def test_cli_units_in_the_header_give_the_si_file_s_analysis(tmp_path):
    # issue 17 C: 'time [ms],theta [mrad]' was read as s and rad (tau_x 1.4e-9 s)
    n = 6000
    t, x = np.arange(n) * 0.01, _walk(n, scale=1e-3)   # s, rad
    si = _write_rows(tmp_path / "si.csv", "time,theta", [t, x])
    lab = _write_rows(tmp_path / "lab.csv", "time [ms],theta [mrad]", [t * 1e3, x * 1e3],
                      bom=True)
    _analyze([str(si), "--out", str(tmp_path / "a")])
    res = _analyze([str(lab), "--out", str(tmp_path / "b")])
    a = json.loads((tmp_path / "a" / "analysis.json").read_text())
    b = json.loads((tmp_path / "b" / "analysis.json").read_text())
    for key in ("sample_rate", "tau_x", "D", "alpha", "noise_level"):
        assert b[key] == pytest.approx(a[key], rel=1e-9), key
    assert (a["input_units"], a["input_units_source"]) == ("rad", "assumed")
    assert (b["input_units"], b["input_units_source"]) == ("mrad", "header")
    assert (b["input_time_units"], b["input_time_units_source"]) == ("ms", "header")
    assert "read: theta in mrad (from the header), time in ms (from the header)" in res.output
    ref = analysis.summarize(x, 100.0)
    assert b["tau_x"] == pytest.approx(ref.tau_x, rel=1e-9)


@pytest.mark.slow
def test_cli_tab_separated_epoch_file(tmp_path):
    n = 4000
    x = _walk(n)
    path = tmp_path / "e.tsv"
    path.write_text("timestamp\ttheta_mrad\n" + "".join(
        f"{1.7e9 + k / 200:.3f}\t{v!r}\n" for k, v in enumerate(x.tolist())))
    _analyze([str(path), "--out", str(tmp_path / "o")])
    rec = json.loads((tmp_path / "o" / "analysis.json").read_text())
    assert rec["sample_rate"] == 200.0 and rec["time_origin"] == 1.7e9
    assert rec["tau_x"] == pytest.approx(analysis.summarize(x * 1e-3, 200.0).tau_x, rel=1e-9)


def test_cli_headerless_column_with_sample_rate_and_units(cli_error, tmp_path):
    x = _walk(3000)
    path = _write_rows(tmp_path / "h.csv", None, [x])
    line = cli_error("analyze", str(path))
    assert "has no time axis" in line and "--sample-rate" in line
    _analyze([str(path), "--sample-rate", "113Hz", "--units", "mrad", "--out",
              str(tmp_path / "o")])
    rec = json.loads((tmp_path / "o" / "analysis.json").read_text())
    assert (rec["input_units"], rec["input_units_source"]) == ("mrad", "argument")
    assert rec["tau_x"] == pytest.approx(analysis.summarize(x * 1e-3, 113.0).tau_x, rel=1e-9)


def test_cli_column_time_column_and_time_units(tmp_path):
    n = 3000
    x, y = _walk(n, seed=1), _walk(n, seed=2)
    path = _write_rows(tmp_path / "c.csv", "clock,ch1,ch2", [np.arange(n) * 5.0, x, y])
    _analyze([str(path), "--column", "ch2", "--units", "urad", "--time-column", "clock",
              "--time-units", "ms", "--out", str(tmp_path / "o")])
    rec = json.loads((tmp_path / "o" / "analysis.json").read_text())
    assert rec["sample_rate"] == pytest.approx(200.0, rel=1e-12)
    assert rec["tau_x"] == pytest.approx(analysis.summarize(y * 1e-6, 200.0).tau_x, rel=1e-9)


@pytest.mark.parametrize(
    ("header", "extra", "expected"),
    [("time,theta [furlong]", [], "unit 'furlong', which granex does not know for an angle"),
     ("time [fortnight],theta", [], "unit 'fortnight'"),
     ("time,theta [urad]", ["--units", "mrad"], "states its angles in 'urad'"),
     ("time,theta", ["--units", "milliradian"], "units must be one of"),
     ("time,theta", ["--column", "phi"], "no column 'phi'")],
)
def test_cli_unit_errors_are_one_line(cli_error, tmp_path, header, extra, expected):
    path = _write_rows(tmp_path / "u.csv", header, [np.arange(50.0), _walk(50)])
    line = cli_error("analyze", str(path), *extra, "--out", str(tmp_path / "o"))
    assert expected in line
    assert not (tmp_path / "o").exists()


def test_cli_implausible_scale_is_one_warning_line_and_recorded(tmp_path):
    x = _walk(4000, scale=0.05)   # mrad values in a file that states no unit
    path = _write_rows(tmp_path / "w.csv", "time,theta", [np.arange(4000) / 100.0, x])
    res = _analyze([str(path), "--out", str(tmp_path / "o")])
    warn = [ln for ln in res.stderr.splitlines() if "outside the 1e-09..0.1 rad" in ln]
    assert len(warn) == 1 and warn[0].startswith("granex: warning: ")
    assert "UnitPlausibilityWarning" not in res.output + res.stderr   # no Python format
    rec = json.loads((tmp_path / "o" / "analysis.json").read_text())
    assert {"code": "UnitPlausibilityWarning",
            "message": warn[0][len("granex: warning: "):]} in rec["warnings"]


def test_cli_nan_dropouts_follow_the_analysis(cli_error, tmp_path):
    n = 4096
    x = _walk(n)
    cells = [repr(v) for v in x.tolist()]
    for i in range(1000, 1010):
        cells[i] = ""
    path = tmp_path / "d.csv"
    path.write_text("time,theta [mrad]\n" + "".join(f"{k / 100:.2f},{c}\n"
                                                     for k, c in enumerate(cells)))
    theta = io.read_series(path)
    assert theta.attrs["n_missing"] == 10
    try:   # the analysis core decides what to do with NaN; the reader lets them through
        ref = analysis.summarize(theta)
    except ValueError as exc:
        assert "NaN" in str(exc)
        line = cli_error("analyze", str(path), "--out", str(tmp_path / "o"))
        assert "10 missing (NaN) samples" in line
    else:
        _analyze([str(path), "--out", str(tmp_path / "o")])
        rec = json.loads((tmp_path / "o" / "analysis.json").read_text())
        assert rec["n_missing"] == 10
        assert rec["tau_x"] == pytest.approx(ref.tau_x, rel=1e-12)


def test_chi_table_units_in_the_header_are_applied_like_every_table(tmp_path):
    # one table reader: a chi table's 'f [kHz]' is 1000 x Hz (it was once read as Hz), an
    # 'a_s [um]' 1e-6 m, and chi in another unit than rad/(N m) is refused
    rows = "\n".join(f"{f},{1.0},{-0.1 * f}" for f in (0.5, 1.0, 2.0))
    (tmp_path / "k.csv").write_text("f [kHz],chi_real [rad/(N m)],chi_imag [rad/(N m)]\n"
                                    + rows + "\n")
    tab = io.read_chi_table(tmp_path / "k.csv")
    assert tab.variable == "frequency"
    np.testing.assert_array_equal(tab.x, [500.0, 1000.0, 2000.0])
    np.testing.assert_allclose(tab.tan_phi, [0.05, 0.1, 0.2], rtol=1e-15)
    (tmp_path / "a.csv").write_text("a_s [um],tan_phi\n0.5,0.1\n1,0.2\n")
    np.testing.assert_allclose(io.read_chi_table(tmp_path / "a.csv").x, [5e-7, 1e-6],
                               rtol=1e-15)
    (tmp_path / "m.csv").write_text("f,chi_real [mrad/(N m)],chi_imag\n1,1,-0.1\n2,1,-0.2\n")
    with pytest.raises(InputFileError, match="chi is read in rad/"):
        io.read_chi_table(tmp_path / "m.csv")
