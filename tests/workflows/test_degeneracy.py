"""Issue 22: the degeneracy profiles (a0, n, beta held, the others refitted) and their words.

The library's profile values are checked against an independent least-squares fit of the exact
model (:class:`granex.model.ExtremeEventModel`, parametrised by its material constants, not the
``model`` law's A, B, Upsilon0 that :func:`granex.fit.fit_model` fits); the sentence's bounds
against hand-made profiles; ``granex reproduce``'s summary and page against a direct call.
"""

from __future__ import annotations

import html
import math
import warnings

import numpy as np
import pytest
from scipy.optimize import least_squares

from granex import evt, laws, model
from granex.workflows import facts
from granex.workflows.page import fmt
from granex.workflows.reproduce_page import build_html

THETA_EL = 1e-5  # rad: only theta_f/theta_el enters tau


def _independent_rms(a0_nm: float | None = None, beta: float | None = None) -> float:
    """min over the free constants of the rms of ln tau of the exact model (fixed attempt time,
    stretched-exponential parent, n = 3) against the paper's curve on the criterion's domain."""
    u = facts.criterion_domain()
    y = np.asarray(laws.vft_p(u, **laws.PAPER_FIG1B), dtype=float)

    def ln_tau(q):
        ratio, t0 = np.exp(q[:2])
        a0 = a0_nm * 1e-9 if a0_nm is not None else math.exp(q[2])
        b = beta if beta is not None else q[-1]
        m = model.ExtremeEventModel(n=3.0, a0=a0, theta_el=THETA_EL, theta_f=ratio * THETA_EL,
                                    parent=evt.StretchedExponential(float(b)),
                                    coupling="fixed", attempt=float(t0))
        return np.asarray(m.log_tau(u**2, 113.0), dtype=float) - y

    best = math.inf
    for ratio in (5.0, 20.0, 60.0):
        for t0 in (1e-4, 1e-3, 1e-2):
            q0 = [math.log(ratio), math.log(t0)]
            lb, ub = [0.0, math.log(1e-7)], [math.log(1e4), 0.0]
            if a0_nm is None:
                q0, lb, ub = q0 + [math.log(40e-9)], lb + [math.log(1e-12)], ub + [math.log(2.4e-7)]
            if beta is None:
                q0, lb, ub = q0 + [1.1], lb + [0.3], ub + [6.0]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                r = least_squares(ln_tau, q0, bounds=(lb, ub))
            best = min(best, math.sqrt(np.mean(r.fun**2)))
    return best


def test_the_profiles_equal_an_independent_fit_of_the_exact_model():
    rec = facts.degeneracy_profiles({"a0": (50.0, 200.0), "beta": (1.4,)})
    assert rec["n_fits"] == 4
    a0 = rec["profiles"]["a0"]["rms_ln_tau"]
    for held, got in ((50.0, a0[0]), (200.0, a0[1])):
        assert got == pytest.approx(_independent_rms(a0_nm=held), rel=0.01, abs=1e-5), held
    beta = rec["profiles"]["beta"]["rms_ln_tau"][0]
    assert beta == pytest.approx(_independent_rms(beta=1.4), rel=0.01, abs=1e-5)


def _record(values, rms, threshold=0.1, name="a0", unit="nm"):
    """A hand-made degeneracy record with one profile."""
    within = facts._within(values, rms, threshold)
    return {"upsilon_range": [5e-4, 1e-3], "n_fits": len(values) + 1, "threshold": threshold,
            "free": {"n": 3.0, "free": ["A", "B"], "rms_ln_tau": 0.001,
                     "abs_r_range": [0.9, 0.99]},
            "profiles": {name: {"unit": unit, "values": list(values), "rms_ln_tau": list(rms),
                                **within}}}


@pytest.mark.parametrize("rms, run, outside, words, bound", [
    ([0.3, 0.05, 0.01, 0.08, 0.2], [2.0, 8.0], [1.0, 16.0],
     "a0 anywhere on the grid from 2 nm (at 1 nm: 0.3) to 8 nm (at 16 nm: 0.2)",
     "bounds a0 between 1 nm and 16 nm"),
    ([0.05, 0.01, 0.02, 0.09, 0.5], [1.0, 8.0], [None, 16.0],
     "from 1 nm (its lowest value) to 8 nm (at 16 nm: 0.5)",
     "bounds a0 only from above (below 16 nm)"),
    ([0.5, 0.01, 0.02, 0.09, 0.1], [2.0, 16.0], [1.0, None],
     "from 2 nm (at 1 nm: 0.5) to 16 nm (its highest value)",
     "bounds a0 only from below (above 1 nm)"),
    ([0.05, 0.01, 0.02, 0.09, 0.1], [1.0, 16.0], [None, None],
     "from 1 nm (its lowest value) to 16 nm (its highest value)", "bounds a0 not at all"),
    # a second run within the threshold beyond a miss is not part of the minimum's run
    ([0.05, 0.2, 0.01, 0.3, 0.02], [4.0, 4.0], [2.0, 8.0],
     "from 4 nm (at 2 nm: 0.2) to 4 nm (at 8 nm: 0.3)", "bounds a0 between 2 nm and 8 nm"),
])
def test_the_sentence_bounds_are_the_profile_grid_values(rms, run, outside, words, bound):
    rec = _record([1.0, 2.0, 4.0, 8.0, 16.0], rms)
    p = rec["profiles"]["a0"]
    assert p["range"] == run and p["outside"] == outside
    s = facts.degeneracy_sentence(rec)
    assert words in s and bound in s
    # every value inside the run is within the threshold, the ones just outside are not
    i, j = p["values"].index(run[0]), p["values"].index(run[1])
    assert all(r <= 0.1 for r in rms[i:j + 1])
    assert all(rms[p["values"].index(v)] > 0.1 for v in outside if v is not None)


def test_a_profile_that_never_fits_says_so():
    rec = _record([1.0, 2.0], [0.3, 0.2])
    assert rec["profiles"]["a0"]["range"] is None
    assert "a0: no grid value (best rms 0.2)" in facts.degeneracy_sentence(rec)


@pytest.mark.parametrize("kw, words", [
    ({"grids": {"phi": (1.0,)}}, "unknown parameter"),
    ({"grids": {"a0": (2.0, 1.0)}}, "increasing"),
    ({"grids": {"a0": ()}}, "non-empty"),
    ({"threshold": 0.0}, "threshold must be > 0"),
])
def test_bad_grids_are_refused(kw, words):
    with pytest.raises(ValueError, match=words):
        facts.degeneracy_profiles(**kw)


def test_the_page_shows_the_records_profile_and_sentence():
    rec = _record([1.0, 2.0, 4.0], [0.3, 0.01, 0.2])
    rec.update(grid="quick", sentence=facts.degeneracy_sentence(rec))
    rec["free"]["correlations"] = {"A-B": -0.99}
    page = html.unescape(build_html({"facts": {"degeneracy": rec}}, {}))
    assert rec["sentence"] in page
    assert "quick run's coarser grids" in page and "A-B -0.990" in page
    body = page[page.index('id="facts-degeneracy"'):]
    for v, r, ok in (("1 nm", "0.3", "no"), ("2 nm", "0.01", "yes"), ("4 nm", "0.2", "no")):
        assert f"<td>{v}</td><td>{r}</td><td>{ok}</td>" in body.replace(
            '<td class="name">a0</td>', ""), v


@pytest.mark.slow
def test_reproduce_reports_the_profiles_of_a_direct_computation(quick_results):
    out, summary, output = quick_results
    deg = summary["facts"]["degeneracy"]
    assert deg["grid"] == "quick"
    direct = facts.degeneracy_profiles(facts.DEGENERACY_GRIDS_QUICK)
    for name, p in direct["profiles"].items():
        assert deg["profiles"][name]["values"] == p["values"]
        assert deg["profiles"][name]["rms_ln_tau"] == pytest.approx(p["rms_ln_tau"], rel=1e-6)
        assert deg["profiles"][name]["range"] == p["range"]
    assert deg["sentence"] == facts.degeneracy_sentence(direct)
    assert deg["sentence"] in output
    page = html.unescape((out / "report.html").read_text())
    assert deg["sentence"] in page
    # the page's folded table: one row per held value, each rms as summary.json has it
    body = page[page.index('id="facts-degeneracy"'):]
    body = body[:body.index("</table>")]
    rows = body.split("<tr>")[2:]
    values = [(n, v, r) for n, p in deg["profiles"].items()
              for v, r in zip(p["values"], p["rms_ln_tau"], strict=True)]
    assert len(rows) == len(values)
    for row, (n, v, r) in zip(rows, values, strict=True):
        assert f">{n}</td>" in row and f"<td>{fmt(r)}</td>" in row, (row, n, v)
