"""The figures of ``granex reproduce``, each with its title and caption for the report."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import xarray as xr

from granex import plots
from granex.model import ExtremeEventModel
from granex.workflows._support import ln_tau_of
from granex.workflows.facts import CRITERION_STATED

__all__ = ["FIGURES", "figure_checks", "figure_captions", "figures"]

#: |d ln PSD / d ln f| over the top decade below which the spectrum has a flat floor.
FLOOR_SLOPE = 0.3
#: d ln S / d ln lag over the first decade of lags below which S(lag) has a plateau.
PLATEAU_SLOPE = 0.2
#: The scatter of ln tau a competitor must stay within to be "within experimental scatter":
#: the 10 % errors on tau of the discrimination test (an assumption, stated in the caption).
SCATTER_LN_TAU = 0.1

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
    summary["figure_checks"] = figure_checks(summary, spec.f, spec.psd, pfit.band,
                                             summ.lags, summ.structure, dif)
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
    assumed = sorted({float(f) for f in fp} - set(CRITERION_STATED))
    for fig in figs.values():
        flag_assumed(fig, assumed)
    return figs


def flag_assumed(fig: Any, frequencies: Any) -> None:
    """Write "(assumed)" after each of ``frequencies`` [Hz] (shaking frequencies the paper does
    not state) in ``fig``'s legends: "50 Hz" -> "50 Hz (assumed)"."""
    if not len(frequencies):
        return
    pattern = re.compile(r"(?<![\d.])(" + "|".join(re.escape(f"{f:g}") for f in frequencies)
                         + r") Hz(?! \(assumed\))")
    for ax in fig.axes:
        leg = ax.get_legend()
        for text in (leg.get_texts() if leg is not None else []):
            text.set_text(pattern.sub(r"\1 Hz (assumed)", text.get_text()))




def _loglog_slope(x: Any, y: Any) -> float:
    """Least-squares slope of ln y against ln x (positive, finite points only)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3:
        return float("nan")
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


def figure_checks(summary: dict[str, Any], f: Any, psd: Any, band: Any, lags: Any,
                  structure: Any, dif: Any) -> dict[str, Any]:
    """What the figures show, measured on their own data (each caption says only this).

    * ``psd_top_slope``: d ln PSD / d ln f over the top decade below the Nyquist frequency of
      the example spectrum; a flat floor when its magnitude is below :data:`FLOOR_SLOPE`;
    * ``s_first_slope``: d ln S / d ln lag over the first decade of lags of its structure
      factor; a plateau when below :data:`PLATEAU_SLOPE`; with the fitted offset and its error;
    * the rms deviation of each competitor from the paper's curve against
      :data:`SCATTER_LN_TAU`, with the discrimination's verdict on the paper's range;
    * the largest gap, in decades, between the exact fracture probability and its Gumbel and
      exponential-tail forms;
    * the collapse's residual spreads against Upsilon and Gamma and its kappa.
    """
    f = np.asarray(f, dtype=float)
    top = f >= f.max() / 10.0
    lg = np.asarray(lags, dtype=float)
    first = (lg > 0) & (lg <= lg[lg > 0].min() * 10.0)
    paper = summary.get("paper", {})
    disc = {r["law"]: r for r in paper.get("discrimination", {}).get("laws", [])}
    competitors = []
    for r in paper.get("law_fits", []):
        if r["law"] == "vft_p":
            continue
        d = disc.get(r["law"], {})
        competitors.append({"law": r["law"], "rms": r.get("rms"),
                            "within_scatter": bool(r.get("rms", np.inf) < SCATTER_LN_TAU),
                            "delta_aic_paper_range": d.get("delta_aic_paper_range")})
    samples = summary.get("fracture", {}).get("samples", [])
    gap = {k: max((abs(x["log10_exact"] - x[f"log10_{k}"]) for x in samples), default=None)
           for k in ("gumbel", "paper")}
    col = summary.get("synthetic", {}).get("collapse", {})
    q = col.get("quality", {})
    kappa = col.get("params", {}).get("kappa", {})
    return {
        "psd_top_slope": _loglog_slope(f[top], np.asarray(psd, dtype=float)[top]),
        "psd_band": [float(band[0]), float(band[1])], "psd_top_band": [float(f.max() / 10),
                                                                      float(f.max())],
        "s_first_slope": _loglog_slope(lg[first], np.asarray(structure, dtype=float)[first]),
        "s_offset": float(dif.offset), "s_offset_stderr": float(dif.offset_stderr),
        "competitors": competitors, "scatter_ln_tau": SCATTER_LN_TAU,
        "fracture_gap_decades": gap,
        "collapse_spread_upsilon": q.get("Upsilon (mu/lambda = 0)"),
        "collapse_spread_gamma": q.get("Gamma (mu/lambda = 2)"),
        "collapse_delta_aicc_gamma": col.get("delta_aicc_gamma_minus_upsilon"),
        "kappa": kappa.get("value"), "kappa_stderr": kappa.get("stderr"),
    }


def _fmt(x: Any, digits: int = 2) -> str:
    return "?" if x is None or not np.isfinite(x) else f"{x:.{digits}g}"


def figure_captions(checks: dict[str, Any]) -> dict[str, tuple[str, str]]:
    """(title, caption) of each figure; every claim about a figure is one of ``checks``."""
    ps = checks.get("psd_top_slope", float("nan"))
    if np.isfinite(ps) and abs(ps) < FLOOR_SLOPE:
        floor = (f"above it the plastic fluctuations give a flat floor (slope {ps:.2f} over "
                 "the top decade)")
    elif np.isfinite(ps) and ps > -1.7:
        floor = (f"above the band the spectrum falls more slowly than 1/f² (slope {ps:.2f} "
                 "over the top decade below the Nyquist frequency): the plastic fluctuations "
                 "add to the jumps there, without reaching a flat floor")
    else:
        floor = (f"the 1/f² law continues up to the Nyquist frequency (slope {_fmt(ps)} over "
                 "the top decade)")
    ss = checks.get("s_first_slope", float("nan"))
    off, off_err = checks.get("s_offset"), checks.get("s_offset_stderr")
    if np.isfinite(ss) and ss < PLATEAU_SLOPE:
        plateau = (f"at short lags S(τ) levels off on a plateau (slope {ss:.2f} over the "
                   "first decade of lags), the bounded plastic fluctuations")
    else:
        plateau = (f"S(τ) reaches no plateau at short lags (slope {_fmt(ss)} over the first "
                   f"decade of lags); the fitted offset is {_fmt(off, 3)} ± {_fmt(off_err)} "
                   "rad²")
    comp = checks.get("competitors", [])
    sc = checks.get("scatter_ln_tau", SCATTER_LN_TAU)
    inside = [c for c in comp if c["within_scatter"]]
    outside = [c for c in comp if not c["within_scatter"]]
    parts = []
    if inside:
        parts.append(", ".join(f"{c['law']} (rms {_fmt(c['rms'])})" for c in inside)
                     + f" stay{'s' if len(inside) == 1 else ''} within an rms of {sc:g} in "
                     "ln τ of it (10 % scatter on τ, the discrimination test's errors)")
    for c in outside:
        d = c.get("delta_aic_paper_range")
        parts.append(f"{c['law']} departs from it by an rms of {_fmt(c['rms'])}"
                     + (f", ruled out on the paper's range at 10 % errors (ΔAIC = {_fmt(d, 3)})"
                        if d is not None and d > 10 else ""))
    fig1b = "; ".join(parts) if parts else "no competitor could be fitted"
    gap = checks.get("fracture_gap_decades", {})
    gg, gp = gap.get("gumbel"), gap.get("paper")
    if gg is not None and gp is not None:
        fr = (f"Over the figure's range the Gumbel limit departs from the exact form by up to "
              f"{_fmt(gg)} decades and the exponential tail by up to {_fmt(gp)} decades.")
    else:
        fr = ""
    su, sg = checks.get("collapse_spread_upsilon"), checks.get("collapse_spread_gamma")
    dg = checks.get("collapse_delta_aicc_gamma")
    if su is not None and sg is not None and sg > 2 * su and (dg is None or dg > 10):
        gamma = (f"Against the peak acceleration the frequencies fan out: residual spread "
                 f"{_fmt(sg)} in ln τ against {_fmt(su)} against Υ"
                 + (f" (ΔAICc = {_fmt(dg, 3)})" if dg is not None else "")
                 + ": Γ is not the control parameter.")
    elif su is not None and sg is not None:
        gamma = (f"Residual spread {_fmt(sg)} in ln τ against Γ, {_fmt(su)} against Υ: these "
                 "data do not single out the amplitude over the acceleration.")
    else:
        gamma = "The collapse could not be measured."
    k, ke = checks.get("kappa"), checks.get("kappa_stderr")
    kap = (f" The fitted κ = {_fmt(k)} ± {_fmt(ke)} (τ ∝ f_s^−κ at fixed Υ: κ = 0 for a fixed "
           "attempt time, 1 for one attempt per cycle)." if k is not None else "")
    return {
        "fig1a_series": ("Fig. 1a analogue: a synthetic θ(t)",
                         "The oscillator angle θ of the simulated material "
                         "(granex.model.default_material) sampled stroboscopically: small "
                         "plastic fluctuations inside a jammed configuration, and a step at "
                         "each fracture (ticks), when the largest fluctuation of a cycle "
                         "exceeds the threshold."),
        "spectrum_example": ("Noise spectrum of one synthetic series",
                             "Welch PSD and the Whittle fit of K f^-α over the shaded band; "
                             "the circle marks the frequency f where the noise level |θ(f)|² "
                             "that gives τ_x = 1/(C |θ(f)|²) is read. The fracture jumps give "
                             f"the 1/f² law over the band; {floor}."),
        "structure_factor_example": ("Structure factor of the same series",
                                     "S(τ) = <(θ(t+τ) − θ(t))²> and the fit offset + 2Dτ "
                                     "over its lag window (dashed), the linear growth of the "
                                     "jump walk; D gives τ_x = jump² / 2D. " + plateau[0]
                                     .upper() + plateau[1:] + "."),
        "fig1b_paper": ("Fig. 1b: the paper's law and its competitors",
                        "The paper's fit τ_x = A exp[B/(Υ − Υ₀)^p] (thick black line) and the "
                        f"VFT, Arrhenius and sqrt-VFT forms fitted to it: {fig1b}. The dotted "
                        "vertical line is the paper's Υ₀."),
        "fig1b_synthetic": ("Fig. 1b analogue: τ_x recovered from synthetic experiments",
                            "τ_x from the noise level of each simulated series (markers, error "
                            "bars: one standard error, the calibration's common error not "
                            "included), the model's exact τ_x at each frequency (solid line of "
                            "the same colour), and the best law fitted at the law frequency "
                            "(thick black dashes)."),
        "vft_linearised": ("The VFT linearisation of the synthetic τ_x (not a figure of the "
                           "paper)",
                           "ln τ_x against 1/(Υ − Υ₀) with Υ₀ of the VFT fit (the VFT law's "
                           "own parameter, not the model's √a0): a VFT law is a straight "
                           "line."),
        "fig1b_inset": ("Fig. 1b inset analogue: the diffusion coefficient D against 1/Υ",
                        "D of each synthetic series from its structure factor (markers, error "
                        "bars: one standard error), the model's exact D at the same points, "
                        "and the inset's law D = D0 exp(−B/Υ) fitted weighted by the D's own "
                        "errors (a straight line on these axes); the title gives its χ² "
                        "test."),
        "fracture_probability": ("Exact vs asymptotic fracture probability",
                                 "Probability per cycle that the largest of the n fluctuations "
                                 "exceeds the threshold: the exact 1 − F^n, its Gumbel limit "
                                 f"and the paper's exponential tail. {fr}".rstrip()),
        "collapse_upsilon": ("Collapse against Υ = √a_s",
                             "τ_x of all forcing frequencies against the amplitude variable."
                             + kap),
        "collapse_gamma": ("The same data against Γ = a_s ω² / g", gamma),
    }
