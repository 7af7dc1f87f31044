"""Figures of granex results (matplotlib; never imported by the core).

Every function takes arrays or results, draws on ``ax`` when one is given (else on a new
figure), and returns ``(fig, ax)``, so figures compose (pyextremes' convention). matplotlib is
imported inside the functions: ``import granex`` never pulls it in.

For files, call :func:`use_file_backend` first (the Agg backend, no display needed) and
:func:`figure_bytes` or :func:`save_figure` to render; :func:`save_figure` closes the figure.

Angles are drawn in mrad, times in s, amplitudes in um; Upsilon axes are labelled in units of
10^-3 m^1/2 (the data stay in m^1/2; only the tick labels are scaled, so no "1e-3" offset label
floats at the axis end). Labels use the Greek letters of the paper (Υ, Γ, θ, τ).

Colours: in :func:`plot_tau_upsilon` each group (e.g. a forcing frequency) has one colour, and a
curve that belongs to a group (``{"group": value}`` in its style) is drawn in that colour, so a
frequency's model line and its data markers match.
"""

from __future__ import annotations

import io as _io
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from granex import io

__all__ = [
    "DPI",
    "use_file_backend",
    "figure_bytes",
    "save_figure",
    "plot_series",
    "plot_spectrum",
    "plot_structure_factor",
    "plot_tau_upsilon",
    "plot_vft_linearised",
    "plot_fracture_probability",
    "plot_collapse",
    "plot_model_curves",
    "plot_compaction",
    "plot_diffusion",
    "plot_sweep",
    "plot_loss_peak",
    "plot_teff",
    "plot_analysis",
    "plot_analysis_spectrum",
    "plot_analysis_structure",
    "plot_fit",
    "plot_comparison",
    "fit_curves",
    "upsilon_axis",
    "UPSILON_LABEL",
]

_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
#: the label of an Upsilon axis (tick labels in 10^-3 m^1/2, see :func:`upsilon_axis`)
UPSILON_LABEL = r"$\Upsilon = \sqrt{a_s}$ [$10^{-3}$ m$^{1/2}$]"


def upsilon_axis(ax: Any, axis: Literal["x", "y"] = "x", label: str | None = UPSILON_LABEL,
                 ) -> None:
    """Label an Upsilon axis [data in m^1/2] with ticks in 10^-3 m^1/2, and no offset text."""
    from matplotlib.ticker import FuncFormatter

    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v * 1e3:.4g}"))
    if label is not None:
        (ax.set_xlabel if axis == "x" else ax.set_ylabel)(label)


def use_file_backend() -> None:
    """Select matplotlib's Agg backend (files only, no display); harmless if already chosen."""
    import matplotlib

    matplotlib.use("Agg", force=True)


def _axes(ax: Any, figsize: tuple[float, float] = (5.0, 3.6)):
    if ax is not None:
        return ax.figure, ax
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=figsize, layout="constrained")
    return fig, ax


#: PNG resolution: a default 5 x 3.6 in figure is 800 x 576 px, read at full size on a laptop
DPI = 160


def figure_bytes(fig: Any, fmt: Literal["png", "svg", "pdf"] = "png", dpi: int = DPI) -> bytes:
    """Render ``fig`` to bytes in ``fmt``."""
    buf = _io.BytesIO()
    import matplotlib

    meta = {"Software": "granex"} if fmt == "png" else {"Creator": "granex"}
    if fmt == "svg":
        meta = {"Creator": "granex", "Date": None}
    # SVG ids (clip paths, glyphs) hash a salt that is random unless set: the same figure
    # gives the same bytes
    with matplotlib.rc_context({"svg.hashsalt": "granex"}):
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=meta)
    return buf.getvalue()


def save_figure(fig: Any, stem: str | Path, formats: Sequence[str] = ("png", "svg"),
                dpi: int = DPI) -> list[Path]:
    """Write ``fig`` as ``stem.png``, ``stem.svg``, ... atomically, then close it.

    Returns the written paths.
    """
    stem = Path(stem)
    paths = []
    try:
        for fmt in formats:
            path = stem.with_name(f"{stem.name}.{fmt}")
            io.write_bytes(path, figure_bytes(fig, fmt, dpi=dpi))
            paths.append(path)
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)
    return paths


def _decimate(t: np.ndarray, y: np.ndarray, max_points: int):
    """Min/max decimation: keeps the steps of a long trace visible with few points."""
    n = y.size
    if n <= max_points:
        return t, y
    k = int(math.ceil(n / (max_points // 2)))
    m = n // k
    yb = y[: m * k].reshape(m, k)
    tb = t[: m * k].reshape(m, k)
    lo, hi = yb.argmin(axis=1), yb.argmax(axis=1)
    first = np.minimum(lo, hi)
    second = np.maximum(lo, hi)
    rows = np.arange(m)
    tt = np.column_stack([tb[rows, first], tb[rows, second]]).ravel()
    yy = np.column_stack([yb[rows, first], yb[rows, second]]).ravel()
    return tt, yy


def plot_series(theta: Any, ax: Any = None, *, time: ArrayLike | None = None,
                events: ArrayLike | None = None, max_points: int = 20000,
                label: str | None = None):
    """Fig. 1a analogue: the oscillator angle theta(t) [drawn in mrad], steps at fractures.

    Parameters
    ----------
    theta : xarray.DataArray with a ``time`` coordinate [s], or array of shape (n,) [rad]
    time : array of shape (n,) [s], optional
        Needed when ``theta`` is a plain array.
    events : array of fracture times [s], optional
        Marked as ticks along the bottom of the axes.
    max_points : int
        Long traces are min/max decimated to about this many points.
    """
    fig, ax = _axes(ax, (6.0, 3.2))
    if time is None:
        if not hasattr(theta, "coords") or "time" not in theta.coords:
            raise ValueError("plot_series needs time= when theta is not a DataArray with time")
        time = theta["time"].values
    t = np.asarray(time, dtype=float)
    y = np.asarray(theta, dtype=float) * 1e3
    tt, yy = _decimate(t, y, max_points)
    ax.plot(tt, yy, lw=0.6, color="C0", label=label)
    if events is not None:
        ev = np.asarray(events, dtype=float)
        ev = ev[(ev >= t[0]) & (ev <= t[-1])]
        if ev.size:
            lo = float(np.min(yy))
            ax.plot(ev, np.full(ev.size, lo), "|", color="C3", ms=6, label="fractures")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(r"$\theta$ [mrad]")
    if label is not None or events is not None:
        ax.legend(loc="best", fontsize="small")
    return fig, ax


def plot_spectrum(f: ArrayLike, psd: ArrayLike, ax: Any = None, *,
                  fit: Mapping[str, float] | None = None, band: Sequence[float] | None = None,
                  read_at: tuple[float, float] | None = None):
    """Noise spectrum |theta(f)|^2 [mrad^2/Hz] with an optional fitted power law K f^-alpha.

    ``fit`` holds ``level`` (K, in rad^2/Hz at 1 Hz) and ``slope`` (alpha); ``band`` the fitted
    frequency range [Hz] (shaded); ``read_at`` = (frequency [Hz], level [rad^2/Hz]) marks where
    the noise level |theta(f)|^2 that gives tau_x is read.
    """
    fig, ax = _axes(ax)
    f = np.asarray(f, dtype=float)
    p = np.asarray(psd, dtype=float)
    keep = (f > 0) & (p > 0)
    ax.loglog(f[keep], p[keep] * 1e6, lw=0.7, color="C0", label="PSD")
    if fit is not None:
        lo, hi = (band if band is not None else (f[keep][0], f[keep][-1]))
        ff = np.geomspace(lo, hi, 50)
        ax.loglog(ff, fit["level"] * ff ** (-fit["slope"]) * 1e6, "--", color="C3", lw=1.6,
                  label=rf"fit $\propto f^{{-{fit['slope']:.2f}}}$")
    if band is not None:
        ax.axvspan(band[0], band[1], color="C3", alpha=0.08, lw=0, label="fitted band")
    if read_at is not None:
        fa, level = float(read_at[0]), float(read_at[1])
        ax.axvline(fa, color="C2", ls=":", lw=1)
        ax.loglog([fa], [level * 1e6], "o", color="C2", ms=7, mfc="none", mew=1.6,
                  label=rf"$|\theta(f)|^2$ read at f = {fa:.3g} Hz")
    ax.set_xlabel("frequency f [Hz]")
    ax.set_ylabel(r"$|\theta(f)|^2$ [mrad$^2$/Hz]")
    ax.legend(loc="best", fontsize="small")
    return fig, ax


def plot_structure_factor(lag: ArrayLike, S: ArrayLike, ax: Any = None, *,
                          D: float | None = None, offset: float = 0.0,
                          window: Sequence[float] | None = None):
    """Structure factor S(tau) = <(theta(t+tau) - theta(t))^2> [mrad^2] with offset + 2 D tau.

    ``lag`` in s; ``D`` [rad^2/s] and ``offset`` [rad^2] from the diffusion fit; ``window`` the
    fitted lag range [s].
    """
    fig, ax = _axes(ax)
    lag = np.asarray(lag, dtype=float)
    s = np.asarray(S, dtype=float)
    keep = lag > 0
    ax.loglog(lag[keep], s[keep] * 1e6, ".", ms=2, color="C0", label=r"$S(\tau)$")
    if D is not None:
        lo, hi = window if window is not None else (lag[keep][0], lag[keep][-1])
        tt = np.geomspace(lo, hi, 50)
        ax.loglog(tt, (offset + 2 * D * tt) * 1e6, "--", color="C3", lw=1.6,
                  label=rf"offset + $2D\tau$, D = {D * 1e6:.3g} mrad$^2$/s")
    ax.set_xlabel(r"lag $\tau$ [s]")
    ax.set_ylabel(r"$S(\tau)$ [mrad$^2$]")
    ax.legend(loc="best", fontsize="small")
    return fig, ax


def _groups(groups: ArrayLike | None, n: int):
    if groups is None:
        return [(None, np.ones(n, dtype=bool))]
    g = np.asarray(groups)
    return [(val, g == val) for val in np.unique(g)]


def plot_tau_upsilon(upsilon: ArrayLike, tau: ArrayLike, ax: Any = None, *,
                     sigma: ArrayLike | None = None, groups: ArrayLike | None = None,
                     group_label: str = "{:g} Hz",
                     curves: Iterable[tuple[Any, ...]] = (),
                     upsilon0: float | None = None, upsilon_ticks: bool = True):
    """Fig. 1b analogue: tau_x [s, log scale] against Upsilon [m^1/2].

    Parameters
    ----------
    upsilon, tau : arrays of shape (n,)
        Points (e.g. tau_x recovered from the noise level).
    sigma : array of shape (n,), optional
        Standard error of ln tau: drawn as the error bar tau * exp(+-sigma).
    groups : array of shape (n,), optional
        One marker and one colour per distinct value (e.g. f_s), labelled with ``group_label``.
    curves : iterable of (label, upsilon, tau) or (label, upsilon, tau, style)
        Lines drawn over the points (a fitted law, the model's exact curve, ...). ``style`` is
        a mapping of matplotlib line keywords; its key ``group`` (a value of ``groups``) draws
        the line in that group's colour, and ``highlight=True`` draws it thick, black and on
        top (a best fit).
    upsilon0 : float, optional
        Drawn as a vertical dotted line.
    upsilon_ticks : bool
        Label the abscissa as Upsilon in 10^-3 m^1/2 (:func:`upsilon_axis`).
    """
    fig, ax = _axes(ax)
    u = np.asarray(upsilon, dtype=float)
    t = np.asarray(tau, dtype=float)
    s = None if sigma is None else np.asarray(sigma, dtype=float)
    colours: dict[Any, str] = {}
    for i, (val, sel) in enumerate(_groups(groups, u.size)):
        label = None if val is None else group_label.format(val)
        colour = f"C{i % 10}"
        colours[val] = colour
        if not sel.any():
            continue
        if s is None:
            ax.plot(u[sel], t[sel], _MARKERS[i % len(_MARKERS)], ms=4, color=colour,
                    label=label)
        else:
            err = np.vstack([t[sel] * (1 - np.exp(-s[sel])), t[sel] * (np.exp(s[sel]) - 1)])
            ax.errorbar(u[sel], t[sel], yerr=err, fmt=_MARKERS[i % len(_MARKERS)], ms=4,
                        capsize=2, color=colour, label=label)
    n_groups = len(colours) if u.size else 0
    free_colour = n_groups
    styles = ["-", "--", "-.", ":"]
    for j, item in enumerate(curves):
        label, cu, ct = item[:3]
        style = dict(item[3]) if len(item) > 3 and item[3] else {}
        group = style.pop("group", None)
        highlight = style.pop("highlight", False)
        kw: dict[str, Any] = {"lw": 1.2, "ls": styles[j % 4]}
        if group is not None and group in colours:
            kw.update(color=colours[group], ls="-")
        elif highlight:
            kw.update(color="black", ls="--", lw=2.2, zorder=5)
        else:
            kw["color"] = f"C{free_colour % 10}"
            free_colour += 1
        kw.update(style)
        ct = np.asarray(ct, dtype=float)
        ax.plot(np.asarray(cu, dtype=float), np.where(np.isfinite(ct), ct, np.nan),
                label=label, **kw)
    if upsilon0 is not None:
        ax.axvline(upsilon0, ls=":", color="grey", lw=1)
    ax.set_yscale("log")
    if upsilon_ticks:
        upsilon_axis(ax)
    ax.set_ylabel(r"$\tau_x$ [s]")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize="small")
    return fig, ax


def plot_vft_linearised(upsilon: ArrayLike, tau: ArrayLike, upsilon0: float, ax: Any = None, *,
                        sigma: ArrayLike | None = None, groups: ArrayLike | None = None,
                        group_label: str = "{:g} Hz",
                        curves: Iterable[tuple[str, ArrayLike, ArrayLike]] = ()):
    """Fig. 1b inset analogue: ln tau_x against 1/(Upsilon - Upsilon0); a VFT law is a line.

    Points with Upsilon <= Upsilon0 are left out (the VFT variable is undefined there).
    """
    fig, ax = _axes(ax)
    u = np.asarray(upsilon, dtype=float)
    t = np.asarray(tau, dtype=float)
    s = None if sigma is None else np.asarray(sigma, dtype=float)
    ok = u > upsilon0
    x = np.full(u.shape, np.nan)
    x[ok] = 1.0 / (u[ok] - upsilon0)
    for i, (val, sel) in enumerate(_groups(groups, u.size)):
        sel = sel & ok
        label = None if val is None else group_label.format(val)
        ax.errorbar(x[sel], np.log(t[sel]), yerr=None if s is None else s[sel],
                    fmt=_MARKERS[i % len(_MARKERS)], ms=4, capsize=2, color=f"C{i % 10}",
                    label=label)
    for j, (label, cu, ct) in enumerate(curves):
        cu = np.asarray(cu, dtype=float)
        ct = np.asarray(ct, dtype=float)
        keep = (cu > upsilon0) & np.isfinite(ct) & (ct > 0)
        ax.plot(1.0 / (cu[keep] - upsilon0), np.log(ct[keep]), ["--", "-.", ":", "-"][j % 4],
                lw=1.8, color="black" if j == 0 else f"C{(j + 3) % 10}", label=label)
    ax.set_xlabel(r"$1/(\Upsilon - \Upsilon_0)$ [m$^{-1/2}$]")
    ax.set_ylabel(r"$\ln(\tau_x / 1\,\mathrm{s})$")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize="small")
    return fig, ax


def plot_fracture_probability(x: ArrayLike, log_probabilities: Mapping[str, ArrayLike],
                              ax: Any = None, *, xlabel: str | None = None):
    """Exact vs asymptotic fracture probability per cycle, log10 scale.

    Parameters
    ----------
    x : array of shape (m,)
        Abscissa: Upsilon [m^1/2] (labelled in 10^-3 m^1/2) unless ``xlabel`` is given (e.g.
        the reduced threshold x_f).
    log_probabilities : mapping label -> array of shape (m,)
        Natural logs of the probability (e.g. "exact 1 - F^n", "Gumbel", "exponential tail");
        -inf (elastic) is left out, values above 0 (an asymptotic form exceeding 1) are drawn.
    """
    fig, ax = _axes(ax)
    xx = np.asarray(x, dtype=float)
    styles = ["-", "--", "-.", ":"]
    for j, (label, lp) in enumerate(log_probabilities.items()):
        lp = np.asarray(lp, dtype=float)
        keep = np.isfinite(lp)
        ax.plot(xx[keep], lp[keep] / math.log(10), styles[j % 4], lw=1.4, label=label)
    ax.axhline(0.0, color="grey", lw=0.8, ls=":")
    if xlabel is None:
        upsilon_axis(ax)
    else:
        ax.set_xlabel(xlabel)
    ax.set_ylabel(r"$\log_{10} S_n$ (fracture probability per cycle)")
    ax.legend(loc="best", fontsize="small")
    return fig, ax


def plot_collapse(a_s: ArrayLike, f_s: ArrayLike, tau: ArrayLike, ax: Any = None, *,
                  variable: Literal["upsilon", "gamma"] = "upsilon",
                  sigma: ArrayLike | None = None, g: float = 9.81,
                  curves: Iterable[tuple[Any, ...]] = ()):
    """tau_x against Upsilon = sqrt(a_s) or against Gamma = a_s omega^2 / g, one marker per f_s.

    The paper's claim: the points of all forcing frequencies fall on one curve against Upsilon
    and fan out against Gamma. ``curves`` as for :func:`plot_tau_upsilon` (abscissa in the
    chosen variable).
    """
    fig, ax = _axes(ax)
    a = np.asarray(a_s, dtype=float)
    f = np.asarray(f_s, dtype=float)
    if variable == "upsilon":
        x = np.sqrt(a)
    elif variable == "gamma":
        x = a * (2 * np.pi * f) ** 2 / g
    else:
        raise ValueError(f"variable must be 'upsilon' or 'gamma', got {variable!r}")
    plot_tau_upsilon(x, tau, ax=ax, sigma=sigma, groups=f, curves=curves,
                     upsilon_ticks=variable == "upsilon")
    if variable == "gamma":
        ax.set_xscale("log")
        ax.set_xlabel(r"$\Gamma = a_s \omega_s^2 / g$")
    return fig, ax


def plot_model_curves(upsilon: ArrayLike, log_tau: Mapping[str, ArrayLike], ax: Any = None, *,
                      regimes: ArrayLike | None = None, tau_max: float = 1e12,
                      span: tuple[float, float] | None = None,
                      span_label: str = "paper's Fig. 1b range"):
    """The model's tau_x(Upsilon) by method (ln tau in, drawn as tau on a log scale).

    ``regimes`` (array of str, shape (m,)) shades the elastic and fluid parts of the axis;
    points with tau above ``tau_max`` [s] (and the infinite ones) are not drawn; ``span`` =
    (low, high) [m^1/2] shades a range of Upsilon (e.g. the paper's) labelled ``span_label``.
    """
    fig, ax = _axes(ax)
    u = np.asarray(upsilon, dtype=float)
    styles = ["-", "--", "-.", ":"]
    ln_max = math.log(tau_max)
    for j, (label, lt) in enumerate(log_tau.items()):
        lt = np.asarray(lt, dtype=float)
        keep = np.isfinite(lt) & (lt <= ln_max)
        ax.plot(u[keep], np.exp(lt[keep]), styles[j % 4], lw=1.4, label=label)
    if regimes is not None:
        r = np.asarray(regimes)
        for name, colour in (("elastic", "0.85"), ("fluid", "#f5d5c8")):
            sel = r == name
            if sel.any():
                ax.axvspan(u[sel].min(), u[sel].max(), color=colour, alpha=0.6, lw=0,
                           label=f"{name} regime")
    if span is not None:
        ax.axvspan(span[0], span[1], color="#cfe3f7", alpha=0.5, lw=0, label=span_label,
                   zorder=0)
    ax.set_yscale("log")
    upsilon_axis(ax)
    ax.set_ylabel(r"$\tau_x$ [s]")
    ax.legend(loc="best", fontsize="small")
    return fig, ax


def plot_compaction(t: ArrayLike, rho: ArrayLike, ax: Any = None, *,
                    sigma: ArrayLike | None = None,
                    curves: Iterable[tuple[str, ArrayLike, ArrayLike]] = (),
                    xlabel: str = "tap number"):
    """A compaction curve rho(t) with fitted laws, against t on a log scale (t = 0 left out).

    Parameters
    ----------
    t, rho : arrays of shape (n,)
        Times or tap numbers, and the packing fraction (or density).
    sigma : array of shape (n,), optional
        Absolute error of rho, drawn as error bars.
    curves : iterable of (label, t, rho)
        Lines drawn over the points (the fitted laws).
    xlabel : str
    """
    fig, ax = _axes(ax)
    tt = np.asarray(t, dtype=float)
    r = np.asarray(rho, dtype=float)
    pos = tt > 0
    if sigma is None:
        ax.plot(tt[pos], r[pos], "o", ms=3, label="data")
    else:
        s = np.asarray(sigma, dtype=float)
        ax.errorbar(tt[pos], r[pos], yerr=s[pos], fmt="o", ms=3, capsize=2, label="data")
    for j, (label, ct, cr) in enumerate(curves):
        ct = np.asarray(ct, dtype=float)
        keep = ct > 0
        ax.plot(ct[keep], np.asarray(cr, dtype=float)[keep], ["-", "--", "-.", ":"][j % 4],
                lw=1.2, label=label)
    ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"$\rho$")
    ax.legend(loc="best", fontsize="small")
    return fig, ax


def plot_diffusion(upsilon: ArrayLike, D: ArrayLike, ax: Any = None, *,
                   sigma: ArrayLike | None = None,
                   curves: Iterable[tuple[str, ArrayLike, ArrayLike]] = ()):
    """The inset of Fig. 1b: D [log scale] against 1/Upsilon, where D0 exp(-B/Upsilon) is straight.

    Parameters
    ----------
    upsilon, D : arrays of shape (n,)
        Upsilon [m^1/2] and the diffusion coefficient [rad^2/s].
    sigma : array of shape (n,), optional
        Standard error of ln D: drawn as the error bar D * exp(+-sigma).
    curves : iterable of (label, upsilon, D)
    """
    fig, ax = _axes(ax)
    u = np.asarray(upsilon, dtype=float)
    d = np.asarray(D, dtype=float)
    if sigma is None:
        ax.plot(1.0 / u, d, "o", ms=4, label="data")
    else:
        s = np.asarray(sigma, dtype=float)
        err = np.vstack([d * (1 - np.exp(-s)), d * (np.exp(s) - 1)])
        ax.errorbar(1.0 / u, d, yerr=err, fmt="o", ms=4, capsize=2, label="data")
    for j, (label, cu, cd) in enumerate(curves):
        ax.plot(1.0 / np.asarray(cu, dtype=float), np.asarray(cd, dtype=float),
                ["-", "--", "-.", ":"][j % 4], lw=1.2, label=label)
    ax.set_yscale("log")
    ax.set_xlabel(r"$1/\Upsilon$ [m$^{-1/2}$]")
    ax.set_ylabel(r"$D$ [rad$^2$/s]")
    ax.legend(loc="best", fontsize="small")
    return fig, ax


def plot_loss_peak(x: ArrayLike, tan_phi: ArrayLike, ax: Any = None, *,
                   sigma: ArrayLike | None = None, fit: Any = None,
                   variable: Literal["frequency", "amplitude"] = "frequency"):
    """A loss-peak scan: tan(phi) against the drive frequency [Hz] or the shaking amplitude
    (data in m, drawn in um), log abscissa, with the fitted Zener curve ``fit`` (a
    :class:`granex.instrument.LossPeakFit`, called on the scan's range) and its peak."""
    fig, ax = _axes(ax)
    xx = np.asarray(x, dtype=float)
    y = np.asarray(tan_phi, dtype=float)
    scale, label = ((1.0, "drive frequency f [Hz]") if variable == "frequency" else
                    (1e6, r"shaking amplitude $a_s$ [$\mu$m]"))
    ax.errorbar(xx * scale, y, yerr=None if sigma is None else np.asarray(sigma, dtype=float),
                fmt="o", ms=4, capsize=2, label="data")
    if fit is not None:
        grid = np.geomspace(xx.min(), xx.max(), 300)
        ax.plot(grid * scale, fit(grid), "-", color="C3", lw=1.4, label="Zener fit")
        peak = fit.peak_frequency if variable == "frequency" else fit.peak_amplitude
        ax.axvline(peak * scale, ls=":", color="C3", lw=1,
                   label=f"peak at {peak * scale:.4g} {'Hz' if scale == 1.0 else 'um'}")
    ax.set_xscale("log")
    ax.set_xlabel(label)
    ax.set_ylabel(r"loss factor $\tan\varphi$")
    ax.legend(loc="best", fontsize="small")
    return fig, ax


def plot_teff(teff: Any, ax: Any = None):
    """An :class:`granex.instrument.EffectiveTemperature`: k_B T_eff(f) [J, log] per spectral
    bin (with its error bar up to 100 bins), and the band's value +- its error (line, band)."""
    fig, ax = _axes(ax)
    f = np.asarray(teff.frequency, dtype=float)
    t = np.asarray(teff.T_eff, dtype=float)
    many = f.size > 100
    ax.plot(f, t, ".", ms=2 if many else 5, alpha=0.5 if many else 1.0, color="C0",
            label=rf"$k_B T_{{eff}}(f)$, {f.size} bins")
    if not many:
        ax.errorbar(f, t, yerr=np.asarray(teff.T_eff_stderr, dtype=float), fmt="none",
                    capsize=2, color="C0")
    lo, hi = teff.band
    ax.hlines(teff.value, lo, hi, color="C3", lw=1.6,
              label=f"band value {teff.value:.3g} ± {teff.stderr:.2g} J")
    ax.fill_between([lo, hi], teff.value - teff.stderr, teff.value + teff.stderr, color="C3",
                    alpha=0.15, lw=0)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("frequency f [Hz]")
    ax.set_ylabel(r"$k_B T_{eff}$ [J]")
    ax.legend(loc="best", fontsize="small")
    return fig, ax


# ------------------------------------------------------------------- results (their .plot())


def plot_analysis_spectrum(summary: Any, ax: Any = None):
    """An :class:`~granex.analysis.AnalysisSummary`'s spectrum: the free fit K f^-alpha over
    the band alpha was fitted on, and (circle) the level that gives tau_x."""
    return plot_spectrum(summary.spectrum.f, summary.spectrum.psd, ax,
                         fit={"level": summary.fit.K, "slope": summary.fit.alpha},
                         band=summary.fit.band,
                         read_at=(summary.noise.frequency, summary.noise.value))


def plot_analysis_structure(summary: Any, ax: Any = None):
    """An :class:`~granex.analysis.AnalysisSummary`'s S(tau) with offset + 2 D tau."""
    d = summary.diffusion
    return plot_structure_factor(summary.lags, summary.structure, ax, D=d.D, offset=d.offset,
                                 window=d.lag_range)


def plot_analysis(summary: Any, ax: Any = None):
    """``AnalysisSummary.plot()``: the spectrum and S(tau) side by side (``ax``: two axes)."""
    if ax is None:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(10.0, 3.6), layout="constrained")
    plot_analysis_spectrum(summary, ax[0])
    plot_analysis_structure(summary, ax[1])
    return ax[0].figure, ax


def fit_curves(res: Any, label: str | None = None, *,
               variable: Literal["upsilon", "gamma"] = "upsilon", g: float = 9.81,
               **style: Any) -> list[tuple[Any, ...]]:
    """A fit's law over its data's range, as ``curves`` of the figure of its data: (label,
    x, tau [s] or D or rho[, style]); a collapse fit gives one curve per frequency, in that
    frequency's colour, against Upsilon = sqrt(a_s) or Gamma = a_s omega^2 / g (``variable``,
    as :func:`plot_collapse`)."""
    x = np.asarray(res.x, dtype=float)
    if res.observable == "rho":
        pos = x[x > 0]
        grid = np.concatenate([[0.0], np.geomspace(pos.min() if pos.size else 1.0,
                                                   max(float(x.max()), 1.0), 300)])
        return [(label, grid, np.asarray(res.predict(grid), dtype=float))]
    if x.ndim == 2:  # a collapse: (a_s, f_s)
        out = []
        for i, f in enumerate(np.unique(x[:, 1])):
            a = x[x[:, 1] == f, 0]
            grid = np.geomspace(a.min(), a.max(), 100)
            ln = res.predict(np.column_stack([grid, np.full(grid.size, f)]))
            xs = np.sqrt(grid) if variable == "upsilon" else grid * (2 * np.pi * f) ** 2 / g
            out.append((label if i == 0 else None, xs, np.exp(ln), {**style, "group": f}))
        return out
    grid = np.linspace(x.min(), x.max(), 200)
    curve = (label, grid, np.exp(np.asarray(res.predict(grid), dtype=float)))
    return [curve + (style,)] if style and res.observable == "ln tau" else [curve]


def _plot_fits(fits: Mapping[str, Any], ax: Any, groups: ArrayLike | None, best: str | None):
    curves = [c for name, res in fits.items()
              for c in fit_curves(res, f"{name} fit", **({"highlight": True}
                                                         if name == best else {}))]
    first = next(iter(fits.values()))
    x, y, s = np.asarray(first.x, dtype=float), np.asarray(first.y), first.sigma
    if first.observable == "rho":
        return plot_compaction(x, y, ax, sigma=s, curves=curves)
    if first.observable == "ln D":
        return plot_diffusion(x, np.exp(y), ax, sigma=s, curves=curves)
    if x.ndim == 2:
        return plot_collapse(x[:, 0], x[:, 1], np.exp(y), ax, sigma=s, curves=curves)
    return plot_tau_upsilon(x, np.exp(y), ax, sigma=s, groups=groups, curves=curves)


def plot_fit(res: Any, ax: Any = None, *, groups: ArrayLike | None = None):
    """``FitResult.plot()``: the data with the fitted law (tau_x against Upsilon, a collapse
    by frequency, rho(t) or D against 1/Upsilon, after what was fitted)."""
    return _plot_fits({res.law: res}, ax, groups, None)


def plot_comparison(comparison: Any, ax: Any = None, *, groups: ArrayLike | None = None):
    """``Comparison.plot()``: the data with every fitted law (of tau: the best one thick)."""
    return _plot_fits(dict(comparison.fits), ax, groups, comparison.best)


def plot_sweep(values: Any, x: str, ax: Any = None, *, max_lines: int = 8):
    """One result of a sweep (an xarray.DataArray over the sweep's axes and ``replicate``, as
    :func:`granex.sweep.open_results` gives it) against the axis ``x``.

    The mean over replicates is drawn (error bars: their standard error, with more than one),
    one line per value of the next axis (its first ``max_lines`` values), every further axis
    at its first value (named in the title). Non-finite means (an infinite or failed
    replicate) are not drawn; an axis is logarithmic when its values are > 0 and span two
    decades or more. Labels carry the ``units`` attributes.
    """
    fig, ax = _axes(ax)
    v = values
    n_rep = v.sizes.get("replicate", 1)
    with np.errstate(invalid="ignore"):  # a point with an infinite or failed replicate: NaN
        mean = v.mean("replicate", skipna=False) if "replicate" in v.dims else v
        se = (v.std("replicate", ddof=1, skipna=False) / math.sqrt(n_rep) if n_rep > 1
              else None)
    others = [d for d in mean.dims if d != x]
    at = {d: mean[d].values[0] for d in others[1:]}
    mean = mean.isel({d: 0 for d in others[1:]})
    se = None if se is None else se.isel({d: 0 for d in others[1:]})
    unit = f" {mean[others[0]].attrs['units']}" if others and mean[others[0]].attrs.get(
        "units") else ""
    lines = [(None, {})] if not others else [
        (f"{others[0]} = {val:.4g}{unit}" if isinstance(val, (float, np.floating)) else
         f"{others[0]} = {val}", {others[0]: i})
        for i, val in enumerate(mean[others[0]].values[:max_lines])]
    xs = np.asarray(mean[x].values, dtype=float)
    shown = []
    for j, (label, sel) in enumerate(lines):
        y = np.asarray(mean.isel(sel).values, dtype=float)
        y = np.where(np.isfinite(y), y, np.nan)
        shown.append(y)
        err = None if se is None else np.asarray(se.isel(sel).values, dtype=float)
        ax.errorbar(xs, y, yerr=err, fmt=_MARKERS[j % len(_MARKERS)] + "-", ms=3, lw=1,
                    capsize=2, label=label)
    finite = np.concatenate(shown)[np.isfinite(np.concatenate(shown))]
    for vals, setter in ((xs, ax.set_xscale), (finite, ax.set_yscale)):
        if vals.size and vals.min() > 0 and vals.max() >= 100 * vals.min():
            setter("log")

    def label(name: str, attrs: Mapping[str, Any]) -> str:
        unit = attrs.get("units")
        return f"{name} [{unit}]" if unit else f"{name} (no unit recorded)"

    ax.set_xlabel(label(x, mean[x].attrs))
    ax.set_ylabel(label(str(v.name), v.attrs))
    if at:
        ax.set_title(", ".join(f"{d} = {val}" for d, val in at.items()), fontsize="medium")
    if others:
        ax.legend(loc="best", fontsize="small")
    return fig, ax
