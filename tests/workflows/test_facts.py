"""The attempt-mechanism facts: the materials against the paper's curve, and the delta-AIC
formula for rejecting a per-cycle attempt checked against a real collapse fit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granex import evt, fit, model
from granex.workflows import facts


def test_frequency_facts_default_collapses_paper_material_fans_out():
    summary, curves = facts.frequency_facts((30.0, 60.0, 113.0), n_points=120)
    d = summary["materials"]["default_material"]["per_frequency"]
    p = summary["materials"]["paper_material"]["per_frequency"]
    assert all(r["rms_ln_tau"] < 0.005 for r in d)
    assert [round(r["rms_ln_tau"], 1) for r in p] == [1.4, 0.8, 0.4]
    # the per-cycle material's tau f_s is the same at every frequency
    u = curves["upsilon"]
    tf = [f * np.exp(curves[f"ln_tau_paper_material_{f:g}"]) for f in (30.0, 60.0, 113.0)]
    np.testing.assert_allclose(tf[0], tf[2], rtol=1e-12)
    assert u.size == 120
    # 30 and 60 Hz are not in the paper: the rows say so
    assert [r["stated"] for r in d] == [False, False, True]
    # the criterion and PRE 64's exponents ride along for the report
    assert summary["criterion"]["default_material"]["follows"]
    assert not summary["criterion"]["paper_material"]["follows"]
    assert summary["pre64"]["published"] == [0.5, 0.6]
    assert set(summary["pre64"]["materials"]) == set(summary["criterion"])
    assert summary["criterion_sentences"] == facts.criterion_sentences(summary["criterion"],
                                                                       summary["pre64"])


def test_attempt_discrimination_formula_matches_a_collapse_fit():
    # Data of the fixed-attempt default material at 30 and 113 Hz, same Upsilon values; the
    # per-cycle alternative is the collapse with kappa held at 1 (Upsilon collapse held).
    m = model.default_material()
    u = np.linspace(6e-4, 1.6e-3, 10)
    f = np.repeat([30.0, 113.0], u.size)
    a = np.tile(u**2, 2)
    tau = np.exp(m.log_tau(a, f))
    alt = fit.collapse(a, f, tau, sigma=1.0, law="vft_p",
                       fixed={"kappa": 1.0, "lambda": 0.5, "mu": 0.0}, profile=False)
    true = fit.collapse(a, f, tau, sigma=1.0, law="vft_p",
                        fixed={"kappa": 0.0, "lambda": 0.5, "mu": 0.0}, profile=False)
    expected = facts.attempt_discrimination(113.0 / 30.0, noise=1.0, n_per_frequency=u.size)
    assert true.chisqr < 1e-4
    assert alt.chisqr == pytest.approx(expected["delta_aic"], rel=0.02)


def test_attempt_discrimination_thresholds():
    d = facts.attempt_discrimination(113.0 / 30.0)
    assert d["delta_aic"] == pytest.approx(2 * 10 * (math.log(113 / 30) / 2) ** 2 / 0.01)
    # the thresholds are where delta-AIC equals 10
    at = facts.attempt_discrimination(d["ratio_decisive"])
    assert at["delta_aic"] == pytest.approx(fit.DECISIVE, rel=1e-12)
    at = facts.attempt_discrimination(113.0 / 30.0, noise=d["noise_decisive"])
    assert at["delta_aic"] == pytest.approx(fit.DECISIVE, rel=1e-12)


@pytest.mark.parametrize(("kw", "match"), [(dict(ratio=1.0), "ratio must be > 1"),
                                          (dict(ratio=2.0, noise=0.0), "noise must be > 0")])
def test_attempt_discrimination_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        facts.attempt_discrimination(**kw)


# --- the default-material criterion (issue 22) ---------------------------------------------

def _paper_tau(u):
    # the paper's Fig. 1b law written out (A = 6.5e-4 s, B = 0.0072, p = 0.95, U0 = 1.37e-4)
    return 6.5e-4 * np.exp(0.0072 / (u - 1.37e-4) ** 0.95)


def test_criterion_domain_is_ten_cycles_at_the_lowest_frequency():
    u = facts.criterion_domain()
    assert facts.CRITERION_FREQUENCIES == (50.0, 113.0, 200.0)
    assert facts.CRITERION_STATED == (113.0,)
    assert u[0] == 5e-4
    assert _paper_tau(u[-1]) == pytest.approx(10.0 / 50.0, rel=1e-9)
    assert u[-1] == pytest.approx(1.02e-3, abs=5e-6)
    assert _paper_tau(u[0]) == pytest.approx(410.0, rel=0.01)
    # Gamma at the top and 200 Hz is far below 1
    assert u[-1] ** 2 * (2 * math.pi * 200.0) ** 2 / 9.81 < 0.2
    with pytest.raises(ValueError, match="frequencies must be positive"):
        facts.criterion_domain((0.0, 50.0))
    with pytest.raises(ValueError, match="no Upsilon"):
        facts.criterion_domain((0.01, 50.0))


def test_named_materials_against_the_criterion():
    c = {k: facts.material_criterion(m) for k, m in model.named_materials().items()}
    assert c["default_material"]["follows"] and c["rate_material"]["follows"]
    assert max(c["default_material"]["rms_ln_tau"]) < 0.004
    assert max(c["rate_material"]["rms_ln_tau"]) < 0.009
    assert not c["paper_material"]["follows"]
    assert [round(r, 2) for r in c["paper_material"]["rms_ln_tau"]] == [0.40, 0.45, 1.01]
    assert c["default_material"]["stated"] == [113.0]


def test_a_per_cycle_attempt_with_fixed_n_cannot_follow_at_50_to_200_hz():
    # tau = (1/f_s)/S_n(Upsilon): ln tau + ln f_s is one curve, so against ONE curve the
    # residuals at each Upsilon are at least ln f_s - mean(ln f_s): rms over all frequencies
    # >= sd(ln f_s) = 0.569 for 50, 113, 200 Hz, whatever the parent and parameters
    ln_f = np.log(facts.CRITERION_FREQUENCIES)
    bound = float(np.sqrt(np.mean((ln_f - ln_f.mean()) ** 2)))
    assert bound == pytest.approx(0.569, abs=1e-3)
    rng = np.random.default_rng(7)
    for _ in range(6):
        m = model.ExtremeEventModel(a0=rng.uniform(1e-9, 1e-7), theta_el=1e-5,
                                    theta_f=rng.uniform(5, 40) * 1e-5, n=rng.uniform(2, 20),
                                    parent=evt.StretchedExponential(rng.uniform(0.6, 2.5)))
        assert facts.material_criterion(m)["rms_all"] >= bound - 1e-9


@pytest.mark.parametrize(("mat", "rms_max"), [
    # the script's best Gaussian fits (a0 -> 0, only c = ratio sqrt(a0) fitted): they follow
    (dict(n=3.0, attempt=11.94e-3, c=2.159e-3), 0.086),
    (dict(coupling="rate", rate=250.21, c=2.158e-3), 0.089),
])
def test_gaussian_fits_that_follow_the_criterion(mat, rms_max):
    c = mat.pop("c")
    u0 = 1e-8
    m = model.ExtremeEventModel(a0=u0**2, theta_el=1e-5, theta_f=c / u0 * 1e-5,
                                parent=evt.Gaussian(), **mat)
    r = facts.material_criterion(m)
    assert r["follows"] and max(r["rms_ln_tau"]) < rms_max
    assert min(r["rms_ln_tau"]) > 0.08  # not better than 8 %: the Gaussian's curvature


def test_pre64_exponents_of_the_named_materials():
    pre = facts.pre64_exponents()
    assert pre["published"] == [0.5, 0.6]
    rows = pre["materials"]
    assert set(rows) == {"default_material", "rate_material", "paper_material"}
    assert rows["default_material"]["n"] == pytest.approx(0.5, abs=1e-4)  # a fixed attempt
    assert rows["default_material"]["rms_ln_tau"] < 1e-6
    # fluctuations at a rate: far tail, tau ~ 1/(rate sf): no f_s dependence left
    assert rows["rate_material"]["n"] == pytest.approx(0.5, abs=0.005)
    # one attempt per cycle: n = 1/(2 - 1/|G'|) between the ends of the domain (0.530 .. 0.59)
    assert rows["paper_material"]["n"] == pytest.approx(0.548, abs=0.004)
    assert rows["paper_material"]["rms_ln_tau"] == pytest.approx(0.34, abs=0.01)
    assert all(r["inside_published"] for r in rows.values())
    # the per-cycle material's best collapse misses by more than the criterion: no collapse
    assert [r["collapses"] for r in rows.values()] == [
        r["rms_ln_tau"] <= facts.CRITERION_RMS for r in rows.values()]
    assert not rows["paper_material"]["collapses"] and rows["rate_material"]["collapses"]


def test_what_would_tell_the_mechanisms_apart_at_pre64s_range():
    # the README's power calculation over 50-200 Hz (10 points per frequency, 10 % errors)
    d = facts.attempt_discrimination(200.0 / 50.0)
    assert d["ratio_decisive"] == pytest.approx(math.exp(math.sqrt(20 * 0.01 / 10)))
    assert round(d["ratio_decisive"], 2) == 1.15
    assert d["noise_decisive"] == pytest.approx(math.log(4.0) * math.sqrt(10 / 20))
    assert round(d["noise_decisive"], 2) == 0.98


def test_a_fixed_rate_and_a_fixed_attempt_differ_only_near_a_few_cycles():
    r, dflt = model.rate_material(), model.default_material()

    def spread(m, u):
        return float(m.log_tau(u**2, 50.0) - m.log_tau(u**2, 200.0))

    assert spread(r, 1e-3) == pytest.approx(0.03, abs=0.005)
    assert spread(r, 1.5e-3) == pytest.approx(0.26, abs=0.005)
    assert float(np.exp(r.log_tau(1.5e-3**2, 113.0))) * 113.0 == pytest.approx(3.6, abs=0.05)
    assert spread(dflt, 1e-3) == 0.0 and spread(dflt, 1.5e-3) == 0.0


def test_criterion_sentences_follow_their_records():
    crit = {k: facts.material_criterion(m) for k, m in model.named_materials().items()}
    pre = facts.pre64_exponents()
    lines = facts.criterion_sentences(crit, pre)
    assert len(lines) == 2
    assert "default_material follows" in lines[0] and "paper_material does not follow" in lines[0]
    assert "stated by the paper: 113 Hz; assumed: 50, 200 Hz" in lines[0]
    assert ("those that collapse (default_material, rate_material) all inside the published "
            "range") in lines[1]
    assert "paper_material 0.548" in lines[1]
    assert ("paper_material's best collapse leaves 0.34 in ln tau, above the criterion's 0.1: "
            "no n collapses it, and its n is no measurement") in lines[1]
    # flip a record: the words flip with it
    crit["default_material"] = {**crit["default_material"], "follows": False}
    pre["materials"]["rate_material"] = {**pre["materials"]["rate_material"],
                                         "inside_published": False}
    lines = facts.criterion_sentences(crit, pre)
    assert "default_material does not follow" in lines[0]
    assert "inside the published range: default_material;" in lines[1]
    pre["materials"]["default_material"] = {**pre["materials"]["default_material"],
                                            "inside_published": False}
    assert "none that collapses inside the published range" in facts.criterion_sentences(
        crit, pre)[1]
    assert facts.criterion_sentences({}, {}) == []
