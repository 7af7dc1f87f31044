"""What ``granex model`` runs: the model's tau_x(Upsilon) by method, regimes and limits.

:func:`model_curves` computes (record, table, figures) for a material; :func:`write_model`
writes them into a folder (``model_curves.csv``, ``model.json``, the figures) and returns the
record.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from granex import fit, io, laws, plots, units
from granex._repr import result_html
from granex.model import ExtremeEventModel
from granex.workflows import report as rep
from granex.workflows._support import clip_tau_axis, quiet, rare_event_range, replaced_note
from granex.workflows.plan import Plan
from granex.workflows.records import material_record

__all__ = ["DEFAULT_FREQUENCIES", "ModelCurves", "model_curves", "write_model", "model_text"]

#: forcing frequencies of ``granex model`` when none is given [Hz]: those of ``granex
#: reproduce`` (:class:`~granex.workflows.plan.Plan`): the EPL's 113 Hz, and 50 and 200 Hz
#: assumed from PRE 64's range
DEFAULT_FREQUENCIES: tuple[float, ...] = Plan().frequencies


def model_curves(m: ExtremeEventModel, frequencies: Sequence[float],
                 upsilon_range: tuple[float, float] | None = None, points: int = 200):
    """tau_x(Upsilon) by method for ``granex model``: a :class:`ModelCurves`, which unpacks
    as (record, table, figures).

    ``record`` is JSON-ready (material, paper-form parameters per frequency, the effective
    VFT-p exponent of the exact curve, regime limits); ``table`` a tidy mapping of columns (one
    row per Upsilon and frequency); ``figures`` maps a file stem to a matplotlib figure.
    """
    y0 = math.sqrt(m.a0)
    _check_frequencies(m, frequencies)
    default_range = upsilon_range is None
    if upsilon_range is None:
        hi = float(units.upsilon_from_gamma(m.gamma_f, max(frequencies)))
        upsilon_range = (0.5 * y0, 1.2 * hi)
    lo, hi = (float(upsilon_range[0]), float(upsilon_range[1]))
    if not (0 < lo < hi < math.inf):
        raise ValueError("upsilon range must satisfy 0 < low < high < inf [m^1/2], got "
                         f"{upsilon_range!r}")
    u = np.linspace(lo, hi, points)
    cols: dict[str, list[Any]] = {k: [] for k in ("f_s", "upsilon", "a_s", "gamma", "regime",
                                                  "ln_tau_exact", "ln_tau_gumbel",
                                                  "ln_tau_paper")}
    warn: list[str] = []
    per_f = {}
    for f in frequencies:
        regime = np.asarray(m.regime(u * u, f)).astype(str)
        lt = {}
        for method in ("exact", "gumbel", "paper"):
            lt[method], w = _log_tau(m, u * u, f, method, lt.get("exact"))
            warn += w
        per_f[f] = (regime, lt)
        cols["f_s"] += [float(f)] * u.size
        cols["upsilon"] += u.tolist()
        cols["a_s"] += (u * u).tolist()
        cols["gamma"] += np.asarray(units.gamma(u * u, f)).tolist()
        cols["regime"] += regime.tolist()
        for method in ("exact", "gumbel", "paper"):
            cols[f"ln_tau_{method}"] += lt[method].tolist()
    vft = {f"{f:g}": _paper_form(m, f) for f in frequencies}
    f_top = max(frequencies)
    record: dict[str, Any] = {
        "material": material_record(m),
        "frequencies": [float(f) for f in frequencies],
        "upsilon_range": [lo, hi],
        "upsilon0": y0, "a0_nm": m.a0 * 1e9,
        "vft_parameters": {"f_s": f_top, **_paper_form(m, f_top)},
        "vft_parameters_by_frequency": vft,
        "gamma1_upsilon": {f"{f:g}": float(units.upsilon_from_gamma(m.gamma_f, f))
                           for f in frequencies},
        "warnings": sorted(set(warn)),
        "frequency_spread": _spread([per_f[f][1]["exact"] for f in frequencies]),
    }
    try:
        lo_e, hi_e = rare_event_range(m, f_top)
        eff, _ = quiet(fit.effective_vft, m, (max(lo, lo_e), min(hi, hi_e)), f_top, "exact")
        record["effective_vft"] = {"A": eff.A, "B": eff.B, "upsilon0": eff.upsilon0,
                                   "p": eff.p, "rms": eff.rms, "f_s": f_top}
    except (ValueError, RuntimeError) as exc:  # reported, not fatal: the curves stand alone
        record["effective_vft"] = {"error": str(exc)}
    # the paper's Fig. 1b range is shaded; with the default grid (up to Gamma = 1 at every
    # frequency, 1.2 x) the axes show up to just beyond it, so that range fills most of the
    # axis instead of a fifth of it (the CSV keeps the whole grid)
    span = laws.PAPER_FIG1B_UPSILON_RANGE
    x_hi = min(hi, 1.15 * span[1]) if default_range and hi > 1.15 * span[1] else hi
    return ModelCurves(record, cols, u, per_f, (lo, x_hi))


@dataclass(frozen=True, eq=False)
class ModelCurves:
    """What :func:`model_curves` computes; unpacks as ``record, table, figures``.

    Attributes
    ----------
    record : dict
        JSON-ready (``model.json``).
    table : dict
        Tidy columns (``model_curves.csv``).
    upsilon : ndarray, shape (m,)
        The grid [m^1/2].
    curves : mapping
        f_s [Hz] -> (regime (m,), {method: ln tau_x (m,) [ln s]}).
    x_range : (low, high)
        The abscissa the figures show [m^1/2].
    """

    record: dict[str, Any]
    table: dict[str, list[Any]]
    upsilon: np.ndarray
    curves: Mapping[float, tuple[np.ndarray, dict[str, np.ndarray]]]
    x_range: tuple[float, float]

    def __iter__(self):
        return iter((self.record, self.table, self.figures()))

    def figures(self) -> dict[str, Any]:
        """The files' figures, by stem (:data:`granex.workflows.report.MODEL_FIGURES`)."""
        return {"model_methods": self.plot()[0],
                "model_frequencies": self.plot(which="frequencies")[0]}

    def plot(self, ax: Any = None, *, which: Literal["methods", "frequencies"] = "methods"):
        """tau_x(Upsilon) by method at the highest frequency (its regimes shaded), or the
        exact curve at each frequency; the paper's Fig. 1b range shaded. Returns (fig, ax)."""
        u, lo, x_hi = self.upsilon, *self.x_range
        f_top = max(self.curves)
        regime, lt = self.curves[f_top]
        span = laws.PAPER_FIG1B_UPSILON_RANGE
        if which == "methods":
            fig, ax = plots.plot_model_curves(
                u, {"exact 1 − Fⁿ": lt["exact"], "Gumbel limit": lt["gumbel"],
                    "exponential tail (paper)": lt["paper"]}, ax,
                regimes=np.where(u <= x_hi, regime, ""), span=span)
            limit = self.record["gamma1_upsilon"][f"{f_top:g}"]
            ax.set_title(f"{f_top:g} Hz" + (f" (fluid above Υ = {limit * 1e3:.3g}·10⁻³ m^1/2, "
                                            "off the axis)" if limit > x_hi else ""),
                         fontsize="medium")
        else:
            fig, ax = plots.plot_model_curves(
                u, {f"{f:g} Hz": c[1]["exact"] for f, c in self.curves.items()}, ax, span=span)
        ax.set_xlim(lo, x_hi)
        clip_tau_axis(ax, lt["exact"])
        return fig, ax

    def _repr_html_(self) -> str:
        """The paper's form at each frequency and the effective VFT-p of the exact curve."""
        r = self.record
        rows = [(f"{f} Hz", v.get("A"), v.get("B"), v.get("upsilon0"), r["gamma1_upsilon"][f])
                for f, v in r["vft_parameters_by_frequency"].items()]
        eff = r["effective_vft"]
        notes = ([f"effective VFT-p of the exact curve at {eff['f_s']:g} Hz: A = {eff['A']:.4g}"
                  f" s, B = {eff['B']:.4g}, Upsilon0 = {eff['upsilon0']:.4g} m^1/2, p = "
                  f"{eff['p']:.4g} (rms {eff['rms']:.3g} in ln tau)"] if "error" not in eff
                 else [f"no effective VFT-p: {eff['error']}"])
        notes += [f"{f} Hz: {v['note']}" for f, v in r["vft_parameters_by_frequency"].items()
                  if v.get("note")]
        return result_html(
            f"ModelCurves: {r['material']['parent']} parent, coupling "
            f"{r['material']['coupling']}",
            ("f_s", "A [s]", "B [m^1/2]", "Upsilon0 [m^1/2]", "Gamma = 1 at Upsilon [m^1/2]"),
            rows, notes + [f"warning: {w}" for w in r["warnings"]])


def _spread(curves: Sequence[np.ndarray]) -> float | None:
    """Largest difference of ln tau between the curves where all are finite (the caption's
    check of the by-frequency figure); None with one curve or no common finite point."""
    c = np.asarray(curves, dtype=float)
    ok = np.isfinite(c).all(axis=0)
    return float(np.ptp(c[:, ok], axis=0).max()) if len(c) > 1 and ok.any() else None


def _check_frequencies(m: ExtremeEventModel, frequencies: Sequence[float]) -> None:
    """Refuse a frequency at which the model has no extreme-event regime to draw.

    The curves run up to Gamma = gamma_f, reached at a_s = gamma_f g / omega^2: that amplitude
    must be finite and above a0, i.e. 0 < f_s < sqrt(gamma_f g / a0) / (2 pi).
    """
    f_max = math.sqrt(m.gamma_f * m.g / m.a0) / (2 * math.pi) if m.a0 > 0 else math.inf
    for f in frequencies:
        f = float(f)
        if not (math.isfinite(f) and f > 0):
            raise ValueError(f"frequency must be a finite number > 0 Hz, got {f!r}")
        if f < 1e-100:
            raise ValueError(f"frequency {f:.4g} Hz is below 1e-100 Hz, where the amplitudes "
                             "of the curves overflow: give a larger frequency")
        a_top = m.gamma_f * m.g / (2 * math.pi * f) ** 2 if f < 1e150 else 0.0
        if not (math.isfinite(a_top) and a_top > m.a0):
            raise ValueError(
                f"frequency {f:.4g} Hz: Gamma = {m.gamma_f:g} is reached at a_s = {a_top:.3g} m, "
                f"not above the elastic threshold a0 = {m.a0:.3g} m, so there is no extreme-event "
                f"regime to draw: give frequencies below {f_max:.4g} Hz (and above 1e-100 Hz)")


def _log_tau(m: ExtremeEventModel, a_s: np.ndarray, f_s: float, method: str,
             exact: np.ndarray | None) -> tuple[np.ndarray, list[str]]:
    """ln tau_x [ln s] by ``method``, and the warnings; asymptotic forms where they exist.

    The Gumbel and exponential-tail forms need more than one fluctuation per cycle: with the
    walk coupling (n = (a_s - a0)/a0) they do not exist up to a_s = 2 a0. There the column
    is +inf where the exact tau is (the elastic regime) and NaN otherwise, and a warning
    names the points.
    """
    if method == "exact":
        val, warn = quiet(m.log_tau, a_s, f_s, method=method)
        return np.asarray(val, dtype=float), warn
    n = np.asarray(m.n_fluctuations(a_s, f_s), dtype=float)
    ok = n > 1.0
    out = np.where(np.isposinf(exact), math.inf, math.nan)
    warn: list[str] = []
    if ok.any():
        val, warn = quiet(m.log_tau, a_s[ok], f_s, method=method)
        out[ok] = np.asarray(val, dtype=float)
    missing = int(np.count_nonzero(~ok & ~np.isposinf(exact)))
    if missing:
        warn.append(f"method {method!r} is undefined at {missing} point(s) with at most one "
                    f"fluctuation per cycle (coupling {m.coupling!r}): left NaN there")
    return out, warn


def _paper_form(m: ExtremeEventModel, f_s: float) -> dict[str, Any]:
    """The closed-form (A [s], B, Upsilon0 [m^1/2]) at f_s; None unless coupling "fixed".

    The model's closed form needs a fixed ``n`` (the walk's varies with the amplitude, the
    rate's is rate/f_s): for another coupling the record says so instead of failing.
    """
    if m.coupling != "fixed":
        return {"A": None, "B": None, "upsilon0": None,
                "note": f"no closed form for coupling {m.coupling!r} (it needs a fixed n)"}
    A, B, ups0 = m.vft_parameters(f_s)
    return {"A": float(A), "B": float(B), "upsilon0": float(ups0)}


def write_model(m: ExtremeEventModel, out: str | os.PathLike,
                frequencies: Sequence[float] | None = None,
                upsilon_range: tuple[float, float] | None = None,
                points: int = 200, *, force: bool = False) -> dict[str, Any]:
    """Compute :func:`model_curves` and write them into the folder ``out``.

    Writes ``model_curves.csv`` (one row per Upsilon and frequency), ``model.json`` (the
    record), the figures (``model_methods``, ``model_frequencies``, .png and .svg) and
    ``report.html`` (:func:`granex.workflows.report.model_html`), all
    staged and moved into place together (:func:`granex.io.output_directory`).

    Parameters
    ----------
    m : ExtremeEventModel
        The material (e.g. from :func:`granex.workflows.materials.build_model`).
    out : path-like
        Output folder.
    frequencies : sequence of float, optional
        Forcing frequencies [Hz] (default :data:`DEFAULT_FREQUENCIES`).
    upsilon_range, points
        As for :func:`model_curves`.
    force : bool
        Allow an existing non-empty folder that granex did not create (the folder rules are
        :func:`granex.io.check_output_directory`'s).

    Returns
    -------
    dict
        The record written to ``model.json``; its key ``"replaced"`` (not written) lists the
        files of a previous granex output that were replaced.
    """
    io.check_output_directory(out, force=force)
    freqs = tuple(frequencies) if frequencies else DEFAULT_FREQUENCIES
    rec, table, figures = model_curves(m, freqs, upsilon_range, points)  # figures drawn
    plots.use_file_backend()
    with io.output_directory(out, force=force, command="model") as tmp:
        io.write_csv(tmp / "model_curves.csv", table)
        io.write_json(tmp / "model.json", rec)
        for stem, fig in figures.items():
            plots.save_figure(fig, tmp / stem)
        rep.write_page(tmp, rep.model_html(rec, rep.read_images(tmp, rep.MODEL_FIGURES)))
    return {**rec, "replaced": list(tmp.replaced)}


def model_text(rec: Mapping[str, Any], out: str | os.PathLike) -> str:
    """The lines ``granex model`` prints for the record of :func:`write_model`."""
    vft = rec["vft_parameters"]
    A, B, u0 = vft["A"], vft["B"], vft["upsilon0"]
    if A is None:
        u0 = rec["upsilon0"]
        lines = [f"paper form: {vft['note']}; Upsilon0 = {u0:.4g} m^1/2 "
                 f"({u0**2 * 1e9:.3g} nm)"]
    else:
        lines = [f"paper form at {rec['frequencies'][-1]:g} Hz: A = {A:.4g} s, B = {B:.4g} m^1/2, "
                 f"Upsilon0 = {u0:.4g} m^1/2 ({u0**2 * 1e9:.3g} nm)"]
    for f, lim in rec["gamma1_upsilon"].items():
        lines.append(f"  {f} Hz: extreme regime for {u0:.4g} < Upsilon <= {lim:.4g} m^1/2")
    lines.append(f"wrote {out}/model_curves.csv, model.json, figures and report.html")
    note = replaced_note(out, rec.get("replaced", ()))
    if note:
        lines.append(note)
    return "\n".join(lines)
