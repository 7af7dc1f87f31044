"""The figures of ``granex reproduce``, each with its title and caption for the report."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from granex import plots
from granex.model import ExtremeEventModel
from granex.workflows._support import ln_tau_of

__all__ = ["FIGURES", "CAPTIONS", "figures"]

#: The figure stems :func:`figures` draws (written as both .png and .svg).
FIGURES: tuple[str, ...] = ("fig1a_series", "spectrum_example", "structure_factor_example",
                            "fig1b_paper", "fig1b_synthetic", "vft_linearised",
                            "fig1b_inset", "fracture_probability", "collapse_upsilon",
                            "collapse_gamma")


def figures(summary: dict[str, Any], curves: dict[str, Any], synth: dict[str, Any],
            m: ExtremeEventModel, fig1a: xr.DataArray) -> dict[str, Any]:
    figs: dict[str, Any] = {}
    fig, ax = plots.plot_series(fig1a, events=fig1a.attrs.get("fracture_time"))
    ax.set_title(f"Synthetic θ(t): a_s = {fig1a.attrs['a_s'] * 1e6:.3g} µm, "
                 f"f_s = {fig1a.attrs['f_s']:g} Hz, τ_x = {fig1a.attrs['tau_x']:.3g} s",
                 fontsize="medium")
    figs["fig1a_series"] = fig

    ex = synth["_example"]
    summ = ex["summary"]
    spec, pfit, dif = summ.spectrum, summ.fit, summ.diffusion
    fig, ax = plots.plot_spectrum(spec.f, spec.psd, fit={"level": pfit.K, "slope": pfit.alpha},
                                  band=pfit.band,
                                  read_at=(summ.noise.frequency, summ.noise.value))
    ax.set_title(f"a_s = {ex['a_s'] * 1e6:.3g} µm, {ex['f_s']:g} Hz (true τ_x = "
                 f"{ex['tau_true']:.3g} s)", fontsize="medium")
    figs["spectrum_example"] = fig
    fig, ax = plots.plot_structure_factor(summ.lags, summ.structure, D=dif.D,
                                          offset=dif.offset, window=dif.lag_range)
    figs["structure_factor_example"] = fig

    paper = curves["paper"]
    u = paper["upsilon"]
    lines = [("paper: VFT-p (A, B, p, Υ₀ of Fig. 1b)", u, np.exp(paper["ln_tau_paper"]),
              {"color": "black", "lw": 2.4, "ls": "-"})]
    lines += [(f"fit: {rec['law']}", u, np.exp(paper[f"ln_tau_{rec['law']}"]))
              for rec in summary["paper"]["law_fits"] if rec["law"] != "vft_p"]
    fig, ax = plots.plot_tau_upsilon([], [], curves=lines,
                                     upsilon0=summary["paper"]["parameters"]["upsilon0"])
    figs["fig1b_paper"] = fig

    pts = synth["points"]
    up = np.array([p["upsilon"] for p in pts])
    tp = np.array([p["tau_noise"] for p in pts])
    sp = np.array([p["sigma_ln_tau"] for p in pts])
    fp = np.array([p["f_s"] for p in pts])
    grid = np.linspace(up.min() * 0.97, up.max() * 1.03, 200)
    # thinner for each higher frequency, so that curves lying on top of each other (an
    # attempt time independent of f_s) all stay visible
    lines = [(f"model, exact ({f:g} Hz)", grid, np.exp(np.asarray(m.log_tau(grid**2, f))),
              {"group": f, "lw": 3.0 - 0.8 * i}) for i, f in enumerate(sorted(set(fp.tolist())))]
    best = synth["law_fits"][0]
    best_params = {k: v["value"] for k, v in best["params"].items()}
    lines.append((f"best law fit ({best['law']}, {synth['law_frequency']:g} Hz)", grid,
                  np.exp(ln_tau_of(best["law"], grid, best_params)), {"highlight": True}))
    fig, ax = plots.plot_tau_upsilon(up, tp, sigma=sp, groups=fp, curves=lines)
    figs["fig1b_synthetic"] = fig

    vft = next(r for r in synth["law_fits"] if r["law"] == "vft")
    y0 = vft["params"]["upsilon0"]["value"]
    sel = fp == synth["law_frequency"]
    vft_params = {k: v["value"] for k, v in vft["params"].items()}
    fig, ax = plots.plot_vft_linearised(
        up[sel], tp[sel], y0, sigma=sp[sel],
        curves=[("VFT fit", grid, np.exp(ln_tau_of("vft", grid, vft_params)))])
    ax.set_title(f"{synth['law_frequency']:g} Hz, Υ₀ = {y0 * 1e3:.3g}·10⁻³ m^1/2 (VFT fit)",
                 fontsize="medium")
    figs["vft_linearised"] = fig

    comp = summary.get("compaction", {})
    dfit = comp.get("diffusion_fit")
    if dfit is not None:
        dp = {k: v["value"] for k, v in dfit["params"].items()}
        dd = np.array([p["D"] for p in pts])
        sd = np.array([p["D_err"] / p["D"] for p in pts])
        test = comp.get("diffusion_test", {})
        order = np.argsort(up)
        fig, ax = plots.plot_diffusion(
            up, dd, sigma=sd,
            curves=[("fit: D0 exp(−B/Υ)", grid, dp["D0"] * np.exp(-dp["B"] / grid)),
                    ("model's exact D (truth)", up[order],
                     np.array([p["D_true"] for p in pts])[order])])
        if test.get("weighted"):
            ax.set_title(f"χ²/dof = {test['redchi']:.3g}, p = {test['p_value']:.2g}"
                         + (": the law is rejected" if test.get("rejected") else ""),
                         fontsize="medium")
        figs["fig1b_inset"] = fig

    fr = curves["fracture"]
    fig, ax = plots.plot_fracture_probability(
        fr["upsilon"], {"exact 1 − F(x_f)ⁿ": fr["ln_S_exact"],
                        "Gumbel limit": fr["ln_S_gumbel"],
                        "exponential tail (paper)": fr["ln_S_paper"]})
    fr_rec = summary.get("fracture", {})
    ax.set_title(f"{fr_rec.get('parent', '')} parent, n = {fr_rec.get('n', float('nan')):g} "
                 "fluctuations per cycle", fontsize="medium")
    figs["fracture_probability"] = fig

    ap = np.array([p["a_s"] for p in pts])
    for var in ("upsilon", "gamma"):
        fig, ax = plots.plot_collapse(ap, fp, tp, variable=var, sigma=sp)
        figs[f"collapse_{var}"] = fig
    return figs


CAPTIONS = {
    "fig1a_series": ("Fig. 1a analogue: a synthetic θ(t)",
                     "The oscillator angle θ of the default material sampled stroboscopically: "
                     "small plastic fluctuations inside a jammed configuration, and a step at "
                     "each fracture (ticks), when the largest fluctuation of a cycle exceeds "
                     "the threshold."),
    "spectrum_example": ("Noise spectrum of one synthetic series",
                         "Welch PSD and the Whittle fit of K f^-α over the shaded band; the "
                         "circle marks the frequency f where the noise level |θ(f)|² that "
                         "gives τ_x = 1/(C |θ(f)|²) is read. The fracture jumps give the "
                         "1/f² law at low frequency, the plastic fluctuations the flat floor "
                         "above it."),
    "structure_factor_example": ("Structure factor of the same series",
                                 "S(τ) = <(θ(t+τ) − θ(t))²>: a plateau (the offset) from the "
                                 "bounded fluctuations plus the linear growth 2Dτ of the "
                                 "jump walk; the dashed line is the fit offset + 2Dτ over "
                                 "its lag window, and D gives τ_x = jump² / 2D."),
    "fig1b_paper": ("Fig. 1b: the paper's law and its competitors",
                    "The paper's fit τ_x = A exp[B/(Υ − Υ₀)^p] (thick black line) and the "
                    "VFT, Arrhenius and sqrt-VFT forms fitted to it: over the figure's range "
                    "they differ by less than typical experimental scatter. The dotted "
                    "vertical line is the paper's Υ₀."),
    "fig1b_synthetic": ("Fig. 1b analogue: τ_x recovered from synthetic experiments",
                        "τ_x from the noise level of each simulated series (markers, error "
                        "bars: one standard error), the model's exact τ_x at each frequency "
                        "(solid line of the same colour), and the best law fitted at the law "
                        "frequency (thick black dashes)."),
    "vft_linearised": ("The VFT linearisation of the synthetic τ_x (not a figure of the paper)",
                       "ln τ_x against 1/(Υ − Υ₀) with Υ₀ of the VFT fit (the VFT law's own "
                       "parameter, not the model's √a0): a VFT law is a straight line."),
    "fig1b_inset": ("Fig. 1b inset analogue: the diffusion coefficient D against 1/Υ",
                      "D of each synthetic series from its structure factor (markers, error "
                      "bars: one standard error), the model's exact D at the same points, and "
                      "the inset's law D = D0 exp(−B/Υ) fitted weighted by the D's own errors "
                      "(a straight line on these axes); the title gives its χ² test."),
    "fracture_probability": ("Exact vs asymptotic fracture probability",
                             "Probability per cycle that the largest of the n fluctuations "
                             "exceeds the threshold: the exact 1 − F^n, its Gumbel limit and "
                             "the paper's exponential tail. For few fluctuations per cycle the "
                             "asymptotic forms are far from the exact one."),
    "collapse_upsilon": ("Collapse against Υ = √a_s",
                         "τ_x of all forcing frequencies against the amplitude variable; "
                         "with one attempt per cycle the curves are offset by tau_0 = 1/f_s "
                         "only."),
    "collapse_gamma": ("The same data against Γ = a_s ω² / g",
                       "Against the peak acceleration the frequencies fan out by a factor "
                       "(f_1/f_2)² in Γ: Γ is not the control parameter."),
}
