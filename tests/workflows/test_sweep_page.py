"""The report of a sweep store (granex.workflows.sweep_page): figures that draw the store's
numbers, captions counted on the values drawn, a folder granex did not write refused."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from granex import plots
from granex.errors import InputFileError
from granex.workflows import sweep_page

plots.use_file_backend()


@pytest.fixture
def store_like():
    """A Dataset of open_results' layout: axes a_s [m], f_s [Hz], parent; 3 replicates."""
    rng = np.random.default_rng(2)
    a = np.geomspace(1e-8, 1e-6, 7)
    shape = (7, 2, 2, 3)
    tau = rng.normal(5.0, 0.3, shape)
    tau[0] = np.inf  # elastic at the smallest amplitude
    tau[3, 1, 0, 2] = np.nan  # one failed replicate
    status = np.full(shape, "done", dtype=object)
    status[3, 1, 0, 2] = "failed"
    dims = ("a_s", "f_s", "parent", "replicate")
    return xr.Dataset(
        {"log_tau": (dims, tau, {"units": "ln(s)"}),
         "count": (dims, np.ones(shape, dtype=np.int64)),
         "regime": (dims, np.full(shape, "extreme", dtype=object)),
         "status": (dims, status), "error": (dims, np.full(shape, "", dtype=object)),
         "traceback": (dims, np.full(shape, "", dtype=object)),
         "warnings": (dims, np.where(status == "failed", "w", "").astype(object))},
        coords={"a_s": ("a_s", a, {"units": "m"}), "f_s": ("f_s", [60.0, 113.0], {"units": "Hz"}),
                "parent": ["gaussian", "laplace"], "replicate": np.arange(3)},
        attrs={"kind": "model", "replicates": 3, "fixed": json.dumps({"method": "exact"})})


def test_the_record_and_the_figure_are_the_stores_numbers(store_like):
    record, figures = sweep_page.sweep_content(store_like)
    assert record["counts"] == {"done": 83, "failed": 1, "missing": 0}
    assert record["points_with_warnings"] == 1 and record["fixed"] == {"method": "exact"}
    assert [a["name"] for a in record["axes"]] == ["a_s", "f_s", "parent"]
    assert record["axes"][0]["low"] == pytest.approx(1e-8)
    assert list(figures) == ["sweep_log_tau", "sweep_count"]  # the text result is listed
    ax = figures["sweep_log_tau"].axes[0]
    tau = store_like.log_tau.values
    for j, f in enumerate((60.0, 113.0)):  # one line per f_s, parent at its first value
        line = ax.containers[j].lines[0]
        with np.errstate(invalid="ignore"):
            mean = tau[:, j, 0, :].mean(axis=1)
        np.testing.assert_allclose(line.get_ydata(), np.where(np.isfinite(mean), mean, np.nan))
        bars = ax.containers[j].lines[2][0].get_segments()
        with np.errstate(invalid="ignore"):
            se = tau[:, j, 0, :].std(axis=1, ddof=1) / np.sqrt(3)
        drawn = [b[1, 1] - b[0, 1] for b in bars if np.size(b) and np.isfinite(b).all()]
        np.testing.assert_allclose(drawn, 2 * se[np.isfinite(mean)], rtol=1e-9)
        assert ax.containers[j].get_label() == f"f_s = {f:.4g} Hz"
    assert ax.get_xlabel() == "a_s [m]" and ax.get_ylabel() == "log_tau [ln(s)]"
    assert ax.get_xscale() == "log" and ax.get_title() == "parent = gaussian"
    caption = record["figures"][0]["caption"]
    # drawn: 7 x 2 x 3 values at parent = gaussian; 6 of them +inf, 1 NaN
    assert "Mean over 3 replicates" in caption and "one line per f_s" in caption
    assert "6 of the 42 values shown +inf" in caption and "1 of the 42 values shown NaN" in caption
    text = sweep_page.sweep_html(record, {})
    assert "83 points done, 1 failed, 0 missing" in text and "Not drawn (1): regime" in text


def test_a_report_folder_granex_did_not_write_is_refused(tmp_path):
    (tmp_path / "report").mkdir()
    (tmp_path / "report" / "notes.txt").write_text("mine")
    with pytest.raises(InputFileError):
        sweep_page.write_sweep_report(tmp_path)
    assert (tmp_path / "report" / "notes.txt").read_text() == "mine"
