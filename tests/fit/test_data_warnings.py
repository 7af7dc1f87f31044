"""Issue 29 item 10: data that cannot carry a fit as given are a granex warning, in the API
(``fit_law``, ``compare_laws``) and through ``granex fit`` (stderr and fit.json): rows
repeated exactly, a single upsilon, a fit that ends at a bound of a parameter."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from click.testing import CliRunner

from granex import cli, fit
from granex.errors import DegenerateFitWarning, DuplicateRowsWarning, GranexWarning

U = np.linspace(0.3, 1.2, 9)


def vft_tau(u, seed=3, noise=0.05):
    """ln tau = 1 + 2 / (u - 0.1) with Gaussian noise (an independent generator)."""
    rng = np.random.default_rng(seed)
    return np.exp(1 + 2 / (u - 0.1) + rng.normal(0, noise, u.size))


def test_a_regular_fit_warns_nothing():
    with warnings.catch_warnings():
        warnings.simplefilter("error", GranexWarning)
        res = fit.fit_law(U, vft_tau(U), "vft", sigma=0.05)
        fit.compare_laws(U, vft_tau(U), sigma=0.05)
    assert not res.at_bounds


def test_compare_laws_on_one_upsilon_warns():
    tau = np.exp(np.random.default_rng(1).normal(3, 0.1, 8))
    with pytest.warns(DegenerateFitWarning, match=r"1 distinct upsilon value\(s\) \(0.5\)"):
        fit.compare_laws(np.full(8, 0.5), tau)


def test_fit_law_ending_at_a_bound_warns():
    # no decrease of tau with upsilon: B goes to 0 and upsilon0 anywhere, here at a bound
    tau = np.exp(5 + np.random.default_rng(2).normal(0, 0.01, 10))
    with pytest.warns(DegenerateFitWarning, match="ended at a bound of upsilon0") as caught:
        res = fit.fit_law(np.linspace(0.1, 1, 10), tau, "vft")
    assert res.at_bounds == ("upsilon0",)
    assert f"{dict(res.params)['upsilon0']:.6g}" in str(caught[0].message)


def test_repeated_rows_warn_and_do_shrink_the_errors_by_sqrt2():
    tau = vft_tau(U)
    with pytest.warns(DuplicateRowsWarning, match="1 of the 10 points repeat another"):
        fit.fit_law(np.r_[U, U[4]], np.r_[tau, tau[4]], "vft", sigma=0.05, profile=False)
    # the claim of the message: every row doubled, each error / sqrt(2) (sigma given)
    one = fit.fit_law(U, tau, "vft", sigma=0.05, profile=False)
    with pytest.warns(DuplicateRowsWarning, match="9 of the 18 points"):
        two = fit.fit_law(np.r_[U, U], np.r_[tau, tau], "vft", sigma=0.05, profile=False)
    for k, err in dict(one.stderr).items():
        assert dict(two.stderr)[k] == pytest.approx(err / np.sqrt(2), rel=1e-3), k


def test_granex_fit_reports_repeated_rows_on_stderr_and_in_the_json(tmp_path):
    tau = vft_tau(U)
    rows = [f"{u:.6g},{t:.6g}" for u, t in zip(U, tau, strict=True)]
    table = tmp_path / "t.csv"
    table.write_text("\n".join(["upsilon [m^1/2],tau [s]", *rows, rows[3]]) + "\n")
    res = CliRunner().invoke(cli.main, ["fit", str(table), "--out", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    lines = [line for line in res.stderr.splitlines() if "repeat another" in line]
    assert len(lines) == 1 and lines[0].startswith("granex: warning: compare_laws: 1 of the 10")
    record = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert [w["code"] for w in record["warnings"]].count("DuplicateRowsWarning") == 1
