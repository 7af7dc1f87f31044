"""The model view's numbers: the library's values, and independent references for the physics.

The references: the Gaussian parent's S_n = 1 - Phi(x_f)^n from scipy.stats (not granex.evt),
Gamma = a_s (2 pi f_s)^2 / g and the paper's fit A exp[B/(Upsilon - Upsilon0)^p] with the
published constants (D'Anna et al., EPL 61, 60, 2003, Fig. 1b) written out here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from granex import fit, model, units
from granex.explore import model_view as mv

PAPER = model.paper_material()


@pytest.mark.parametrize("name", sorted(model.named_materials()))
def test_the_controls_of_a_preset_build_the_same_material(name):
    m = model.named_materials()[name]
    assert mv.material(mv.material_controls(m)) == m


def test_a_shape_the_parent_does_not_take_is_dropped_and_n_only_reaches_fixed():
    c = {**mv.material_controls(PAPER), "beta": 0.9, "coupling": "walk", "n": 3.0}
    m = mv.material(c)
    assert m.parent == PAPER.parent and m.coupling == "walk" and m.n is None


@pytest.mark.filterwarnings("ignore::granex.errors.AsymptoticValidityWarning")
@pytest.mark.parametrize("a_s", [2.5e-7, 6.4e-7, 2e-6])
def test_the_point_numbers_are_the_models(a_s):
    f_s = 113.0
    v = mv.model_view(PAPER, a_s, f_s)
    assert v.value("tau_x_exact") == PAPER.tau(a_s, f_s)
    assert v.value("S_gumbel") == PAPER.fracture_probability(a_s, "gumbel")
    assert v.value("tau_x_paper") == PAPER.tau(a_s, f_s, "paper")
    assert v.value("sigma") == PAPER.sigma(a_s)
    # independent references: Gamma, and the Gaussian parent's exact S_n from scipy
    assert v.value("gamma") == pytest.approx(a_s * (2 * math.pi * f_s) ** 2 / 9.81, rel=1e-3)
    x_f = PAPER.theta_f / (PAPER.theta_el * math.sqrt((a_s - PAPER.a0) / PAPER.a0))
    s_ref = -math.expm1(3 * stats.norm.logcdf(x_f))
    assert v.value("S_exact") == pytest.approx(s_ref, rel=1e-10)
    assert v.value("tau_x_exact") == pytest.approx(1 / (f_s * s_ref), rel=1e-10)


def test_the_effective_vft_row_is_fit_effective_vft_on_its_stated_window():
    v = mv.model_view(PAPER, 6.4e-7, 113.0)
    c = PAPER.crossover(113.0, 0.1)
    lo, hi = 1.5 * PAPER.upsilon0, min(c.upsilon_rare, c.upsilon_f) * (1 - 1e-9)
    assert v.value("vft_p") == fit.effective_vft(PAPER, (lo, hi), 113.0).p
    # the paper's Gaussian reading is not a VFT law: p well above the paper's 0.95 (the model
    # docstring's 1.60 on 4e-4..1e-3 m^1/2; this window starts lower)
    assert v.value("vft_p") > 1.2


def test_the_closed_form_is_the_models_and_absent_without_a_fixed_n():
    v = mv.model_view(PAPER, 6.4e-7, 113.0)
    A, B, u0 = PAPER.vft_parameters(113.0)
    assert (v.value("paper_A"), v.value("paper_B")) == (A, B)
    assert mv.model_view(model.rate_material(), 6.4e-7, 113.0).value("paper_A") is None


def test_the_tau_curves_are_the_models_and_stop_at_gamma_f():
    curves = mv.tau_curves(PAPER, (30.0, 113.0))
    u = curves["upsilon"]
    for f in (30.0, 113.0):
        tau = curves[f"{f:g} Hz"]
        fluid = u * u * (2 * math.pi * f) ** 2 / PAPER.g > 1.0
        assert np.all(np.isnan(tau[fluid]))
        ok = ~fluid & np.isfinite(tau)
        assert ok.sum() > 50
        np.testing.assert_allclose(tau[ok], PAPER.tau(u[ok] ** 2, f), rtol=1e-12)


def test_the_paper_curve_is_the_published_fit():
    c = mv.paper_curve()
    u = c["upsilon"]
    ref = 6.5e-4 * np.exp(0.0072 / (u - 1.37e-4) ** 0.95)
    np.testing.assert_allclose(c["tau"], ref, rtol=1e-12)
    assert (u.min(), u.max()) == (5e-4, 2e-3)


def test_the_s_curves_exact_is_one_minus_phi_to_the_n():
    s, _ = mv.s_curves(PAPER, 113.0, 2.6)
    x = s["x_f"]
    ref = -np.expm1(3 * stats.norm.logcdf(x))
    ok = np.isfinite(s["exact"])
    np.testing.assert_allclose(s["exact"][ok], ref[ok], rtol=1e-8)
    # the paper's exponential tail: n^2/sqrt(4 pi ln n) exp(-x sqrt(2 ln n)) (DESIGN.md)
    n = 3.0
    paper = n**2 / math.sqrt(4 * math.pi * math.log(n)) * np.exp(-x * math.sqrt(2 * math.log(n)))
    ok = np.isfinite(s["paper"])
    np.testing.assert_allclose(s["paper"][ok], paper[ok], rtol=1e-8)


def test_the_regime_map_by_brute_force():
    reg = mv.regime_map(PAPER, shape=(24, 12))
    a = np.sqrt(reg["left"] * reg["right"])
    f = np.sqrt(reg["bottom"] * reg["top"])
    gam = a * (2 * math.pi * f) ** 2 / PAPER.g
    with np.errstate(divide="ignore"):
        x = PAPER.theta_f / (PAPER.theta_el * np.sqrt(np.maximum(a - PAPER.a0, 0) / PAPER.a0))
    s = -np.expm1(3 * stats.norm.logcdf(x))
    expected = np.where(gam > 1.0, "fluid", np.where(
        a <= PAPER.a0, "elastic", np.where(s >= mv.S_C, "saturated", "rare-event")))
    assert (reg["regime"] == expected).all()
    assert set(reg["regime"]) == set(mv.REGIMES)


def test_the_rate_coupling_maps_a_crossover_per_frequency():
    m = model.rate_material()
    reg = mv.regime_map(m, shape=(30, 6))
    for f in np.unique(reg["bottom"]):
        row = reg["regime"][reg["bottom"] == f]
        a = reg["left"][reg["bottom"] == f]
        centre = math.sqrt(f * reg["top"][reg["bottom"] == f][0])
        a_rare = m.crossover(centre, mv.S_C).a_rare
        sat = row == "saturated"
        assert np.all(a[sat] >= a_rare / 2)  # a cell's left edge is below its centre


def test_walk_coupling_leaves_the_asymptotic_forms_undefined_with_a_reason():
    m = mv.material({**mv.material_controls(PAPER), "coupling": "walk"})
    v = mv.model_view(m, 3e-8, 113.0)  # N = 0.6 < 1: one fluctuation per cycle
    assert v.value("n") == 1.0
    assert v.value("tau_x_exact") == m.tau(3e-8, 113.0)
    # exact with one fluctuation: S = 1 - Phi(x_f) (scipy)
    x_f = m.theta_f / (m.theta_el * math.sqrt((3e-8 - m.a0) / m.a0))
    assert v.value("S_exact") == pytest.approx(stats.norm.sf(x_f), rel=1e-8)
    assert v.value("tau_x_gumbel") is None and v.value("tau_x_paper") is None
    assert any("'gumbel' needs more than one fluctuation" in w for w in v.warnings)


def test_the_elastic_regime_shows_infinite_tau_never_nan():
    v = mv.model_view(PAPER, 1e-8, 113.0)
    assert v.value("regime") == "elastic"
    assert v.value("tau_x_exact") == math.inf


@pytest.mark.parametrize("a_s, f_s, match", [(0.0, 113.0, "a_s must be"),
                                             (1e-7, -1.0, "f_s must be"),
                                             (math.nan, 113.0, "a_s must be")])
def test_a_bad_point_is_a_value_error_naming_it(a_s, f_s, match):
    with pytest.raises(ValueError, match=match):
        mv.model_view(PAPER, a_s, f_s)


def test_gamma_and_amplitude_agree_with_units():
    # the page converts Gamma to a_s with units.amplitude: its inverse is units.gamma
    a = float(units.amplitude(0.3, 60.0))
    assert a == pytest.approx(0.3 * 9.81 / (2 * math.pi * 60.0) ** 2, rel=1e-3)
    assert mv.model_view(PAPER, a, 60.0).value("gamma") == pytest.approx(0.3, rel=1e-12)
