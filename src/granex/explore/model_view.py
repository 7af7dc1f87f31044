"""The model view's numbers and curves, computed by the library (no bokeh here).

:func:`material` builds the model from the controls' values through the one material builder
(:func:`granex.workflows.materials.build_model`); :func:`material_controls` gives a model's
values back for the controls (the presets of :func:`granex.model.named_materials`);
:func:`model_view` computes what the page shows at one shaking point: the numbers
(:class:`Row`, each with its unit), tau_x(Upsilon) at several frequencies with the paper's
curve, S_n by method, the regime map and the effective VFT exponent. Every value comes from
:class:`~granex.model.ExtremeEventModel`, :func:`granex.fit.effective_vft`,
:data:`granex.laws.PAPER_FIG1B` and :mod:`granex.units`; this module only arranges them.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from granex import evt, fit, laws, model
from granex.errors import GranexWarning
from granex.model import ExtremeEventModel
from granex.workflows.materials import PARENT_PARAMETERS, build_model
from granex.workflows.model_curves import DEFAULT_FREQUENCIES

__all__ = ["REGIMES", "S_C", "Row", "ModelView", "material", "material_controls",
           "model_view", "presets", "regime_map", "tau_curves", "paper_curve", "s_curves",
           "effective_vft_rows"]

#: The four regimes of the map: ``ExtremeEventModel.regime``'s three, its "extreme" split at
#: the crossover ``S_n = S_C`` (:meth:`ExtremeEventModel.crossover`) into rare events and
#: saturation (a fracture nearly every cycle).
REGIMES: tuple[str, ...] = ("elastic", "rare-event", "saturated", "fluid")
#: The fracture probability per cycle that ends the rare-event regime (the crossover's default).
S_C = 0.5
#: The rare-event window of the effective VFT fit ends where S_n reaches this (the fit's own
#: bound, :func:`granex.fit.effective_vft`'s ``max_probability``).
_VFT_MAX_PROBABILITY = 0.1
_METHODS = ("exact", "gumbel", "paper")


@dataclass(frozen=True)
class Row:
    """One number of the page: ``label = value unit`` (``value`` in the unit shown)."""

    key: str
    label: str
    value: float | str | None
    unit: str
    note: str = ""


@dataclass(frozen=True)
class ModelView:
    """Everything the model view shows at one shaking point (SI inside the arrays).

    ``rows``: the numbers; ``tau_curves``: Upsilon [m^1/2] and, per frequency label, tau_x [s]
    (NaN where elastic or beyond Gamma = gamma_f); ``paper_curve``: the paper's Fig. 1b fit;
    ``s_curves``: x_f and S_n by method; ``regimes``: the map's cells; ``point``: the current
    point's (a_s [m], f_s [Hz], Upsilon [m^1/2], tau_x [s], x_f, S_n); ``warnings``: the
    model's warnings at that point, one line each.
    """

    rows: tuple[Row, ...]
    tau_curves: dict[str, np.ndarray]
    paper_curve: dict[str, np.ndarray]
    s_curves: dict[str, np.ndarray]
    regimes: dict[str, np.ndarray]
    point: dict[str, float]
    warnings: tuple[str, ...] = field(default=())

    def value(self, key: str) -> float | str | None:
        """The value of the row ``key`` (KeyError if none)."""
        for row in self.rows:
            if row.key == key:
                return row.value
        raise KeyError(key)


def material(controls: Mapping[str, Any]) -> ExtremeEventModel:
    """The model of the controls' values (SI units; None or "" for "not given").

    Keys: :data:`granex.workflows.materials.MATERIAL_PARAMETERS` and
    :data:`~granex.workflows.materials.PARENT_PARAMETERS`, built by
    :func:`~granex.workflows.materials.build_model` (the default material, overridden), so a
    value means here what it means in a material file. A shape the chosen parent does not take
    is dropped; ``n`` and ``rate`` only reach the couplings that use them.
    """
    given = {k: v for k, v in controls.items() if v is not None and v != ""}
    parent = given.get("parent")
    if parent is not None:
        takes = {f.name for f in dataclasses.fields(evt.PARENTS[parent])}
        for shape in PARENT_PARAMETERS[1:]:
            if shape not in takes:
                given.pop(shape, None)
    coupling = given.get("coupling", "fixed")
    if coupling != "fixed":
        given.pop("n", None)
    if coupling != "rate":
        given.pop("rate", None)
    return build_model(given)


def material_controls(m: ExtremeEventModel) -> dict[str, Any]:
    """The controls' values (SI) of a model: the inverse of :func:`material`."""
    out: dict[str, Any] = {"a0": m.a0, "theta_el": m.theta_el, "theta_f": m.theta_f,
                           "n": m.n, "coupling": m.coupling, "rate": m.rate,
                           "attempt": m.attempt, "parent": m.parent.name}
    for f in dataclasses.fields(m.parent):
        if f.init:
            out[f.name] = getattr(m.parent, f.name)
    return out


def _quiet(fn: Any, *args: Any, **kwargs: Any) -> tuple[Any, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GranexWarning)
        out = fn(*args, **kwargs)
    return out, [" ".join(str(w.message).split()) for w in caught
                 if issubclass(w.category, GranexWarning)]


def _finite_or_nan(x: Any) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    return np.where(np.isfinite(a), a, np.nan)


def tau_curves(m: ExtremeEventModel, frequencies: Sequence[float], points: int = 160
               ) -> dict[str, np.ndarray]:
    """tau_x [s] (exact) on an Upsilon grid at each frequency, NaN beyond Gamma = gamma_f.

    The grid runs from just above Upsilon0 = sqrt(a0) to 1.2 x the paper's Fig. 1b range.
    """
    hi = 1.2 * laws.PAPER_FIG1B_UPSILON_RANGE[1]
    u = np.linspace(m.upsilon0 * 1.0001, max(hi, 2 * m.upsilon0), points)
    out = {"upsilon": u}
    for f in frequencies:
        a = u * u
        lt = np.asarray(_quiet(m.log_tau, a, f)[0], dtype=float)  # the fluid part is cut
        lt = np.where(np.asarray(m.gamma(a, f)) > m.gamma_f, np.nan, lt)
        with np.errstate(over="ignore"):
            out[f"{f:g} Hz"] = _finite_or_nan(np.exp(lt))
    return out


def paper_curve(points: int = 120) -> dict[str, np.ndarray]:
    """The paper's fit tau = A exp[B/(Upsilon - Upsilon0)^p] (:data:`granex.laws.PAPER_FIG1B`)
    over its Fig. 1b range :data:`granex.laws.PAPER_FIG1B_UPSILON_RANGE`."""
    u = np.linspace(*laws.PAPER_FIG1B_UPSILON_RANGE, points)
    return {"upsilon": u, "tau": np.exp(laws.vft_p(u, **laws.PAPER_FIG1B))}


def s_curves(m: ExtremeEventModel, f_s: float, x_now: float, points: int = 160
             ) -> tuple[dict[str, np.ndarray], list[str]]:
    """S_n per cycle by method against x_f = theta_f/sigma (the model's methods on the
    amplitudes of that x_f grid: a_s = a0 [1 + (theta_f/(theta_el x_f))^2]).

    A method the coupling does not allow (the asymptotic forms with at most one fluctuation
    per cycle) is NaN, with its error among the returned lines.
    """
    top = max(12.0, 2.0 * x_now) if math.isfinite(x_now) else 12.0
    x = np.geomspace(0.3, min(top, 200.0), points)
    a = m.a0 * (1.0 + (m.theta_f / (m.theta_el * x)) ** 2)
    out = {"x_f": x}
    notes: list[str] = []
    for method in _METHODS:
        try:
            ls, w = _quiet(m.log_fracture_probability, a, method, f_s=f_s)
        except ValueError as exc:
            ls, w = np.full(x.shape, np.nan), [f"S_n by {method!r}: {exc}"]
        out[method] = _finite_or_nan(np.exp(np.asarray(ls, dtype=float)))
        out[method][out[method] < 1e-300] = np.nan
        notes += w if method == "exact" else []
    return out, notes


def regime_map(m: ExtremeEventModel, a_range: tuple[float, float] | None = None,
               f_range: tuple[float, float] = (10.0, 1000.0), shape: tuple[int, int] = (48, 32)
               ) -> dict[str, np.ndarray]:
    """The regimes (:data:`REGIMES`) on a log grid of cells in the (a_s [m], f_s [Hz]) plane.

    Returns the cells' edges (``left``, ``right`` in a_s, ``bottom``, ``top`` in f_s) and
    ``regime`` per cell, judged at its centre (geometric): :meth:`ExtremeEventModel.regime`,
    its "extreme" cells "saturated" at and above the crossover amplitude where the exact
    S_n reaches :data:`S_C` (:meth:`ExtremeEventModel.crossover`, per frequency where S_n
    depends on it, coupling "rate").
    """
    lo, hi = a_range or (m.a0 / 3.0, 3e-3)
    ea = np.geomspace(lo, hi, shape[0] + 1)
    ef = np.geomspace(*f_range, shape[1] + 1)
    ca, cf = np.sqrt(ea[1:] * ea[:-1]), np.sqrt(ef[1:] * ef[:-1])
    A, F = np.meshgrid(ca, cf)
    base = np.asarray(m.regime(A, F)).astype(object)
    if m.coupling == "rate":
        a_rare = np.array([m.crossover(float(f), S_C).a_rare for f in cf])[:, None]
    else:
        a_rare = np.full((cf.size, 1), m.crossover(float(cf[0]), S_C).a_rare)
    name = np.where(base == "elastic", "elastic", np.where(
        base == "fluid", "fluid", np.where(A >= a_rare, "saturated", "rare-event")))
    L, _ = np.meshgrid(ea[:-1], cf)
    R, _ = np.meshgrid(ea[1:], cf)
    _, B = np.meshgrid(ca, ef[:-1])
    _, T = np.meshgrid(ca, ef[1:])
    return {"left": L.ravel(), "right": R.ravel(), "bottom": B.ravel(), "top": T.ravel(),
            "regime": name.ravel().astype(str)}


def _point_regime(m: ExtremeEventModel, a_s: float, f_s: float, a_rare: float) -> str:
    base = m.regime(a_s, f_s)
    if base == "extreme":
        return "saturated" if a_s >= a_rare else "rare-event"
    return str(base)


def effective_vft_rows(m: ExtremeEventModel, f_s: float) -> tuple[Row, ...]:
    """The effective VFT exponent of the exact curve at ``f_s`` (:func:`granex.fit.effective_vft`)
    over the rare-event window: Upsilon from 1.5 Upsilon0 to where S_n = 0.1 (or Gamma =
    gamma_f if lower). A window the model does not have is said, not fitted."""
    c = m.crossover(f_s, _VFT_MAX_PROBABILITY)
    lo, hi = 1.5 * m.upsilon0, min(c.upsilon_rare, c.upsilon_f) * (1 - 1e-9)
    if not hi > lo * 1.05:
        why = (f"no rare-event window at {f_s:g} Hz: S_n reaches {_VFT_MAX_PROBABILITY:g} or "
               f"Gamma = {m.gamma_f:g} below 1.5 Upsilon0")
        return (Row("vft_p", "effective VFT exponent p", None, "", why),)
    try:
        eff, _ = _quiet(fit.effective_vft, m, (lo, hi), f_s, "exact")
    except (ValueError, RuntimeError) as exc:
        return (Row("vft_p", "effective VFT exponent p", None, "", str(exc)),)
    window = f"fitted on Upsilon = {lo:.4g} .. {hi:.4g} m^1/2 at {f_s:g} Hz, rms {eff.rms:.2g}"
    return (Row("vft_p", "effective VFT exponent p", eff.p, "", window),
            Row("vft_A", "effective VFT A", eff.A, "s"),
            Row("vft_B", "effective VFT B", eff.B, f"m^{eff.p / 2:.3g}"),
            Row("vft_upsilon0", "effective VFT Upsilon0", eff.upsilon0, "m^1/2"))


def _point_rows(m: ExtremeEventModel, a_s: float, f_s: float
                ) -> tuple[list[Row], dict[str, float], list[str]]:
    cross = m.crossover(f_s, S_C)
    notes: list[str] = []
    taus, ss = {}, {}
    for method in _METHODS:
        try:
            taus[method], w = _quiet(m.tau, a_s, f_s, method)
            ss[method], w2 = _quiet(m.fracture_probability, a_s, method, f_s=f_s)
        except ValueError as exc:
            taus[method] = ss[method] = None
            w, w2 = [f"tau_x by {method!r}: {exc}"], []
        notes += w + w2
    x_f = float(m.threshold(a_s))
    regime = _point_regime(m, a_s, f_s, cross.a_rare)
    rows = [
        Row("a_s", "amplitude a_s", a_s, "m"),
        Row("f_s", "frequency f_s", f_s, "Hz"),
        Row("gamma", "Gamma = a_s (2 pi f_s)^2 / g", float(m.gamma(a_s, f_s)), ""),
        Row("upsilon", "Upsilon = sqrt(a_s)", math.sqrt(a_s), "m^1/2"),
        Row("regime", "regime", regime, ""),
        Row("n", "fluctuations per cycle n", float(m.n_fluctuations(a_s, f_s)), ""),
        Row("sigma", "sigma = theta_el sqrt((a_s - a0)/a0)", float(m.sigma(a_s)), "rad"),
        Row("x_f", "x_f = theta_f / sigma", x_f, ""),
        *(Row(f"S_{k}", f"S_n per cycle ({k})", ss[k], "") for k in _METHODS),
        Row("tau0", "attempt time tau_0", float(m.tau0(f_s)), "s"),
        *(Row(f"tau_x_{k}", f"tau_x ({k})", taus[k], "s") for k in _METHODS),
        Row("a_rare", f"crossover amplitude (S_n = {S_C:g})", cross.a_rare, "m"),
        Row("a_f", f"amplitude at Gamma = {m.gamma_f:g}", cross.a_f, "m"),
    ]
    point = {"a_s": a_s, "f_s": f_s, "upsilon": math.sqrt(a_s), "x_f": x_f,
             "tau": taus["exact"], "S": ss["exact"]}
    return rows, point, notes


def _closed_form_rows(m: ExtremeEventModel, f_s: float) -> list[Row]:
    if m.coupling != "fixed" or m.n <= 1.0:
        return [Row("paper_A", "paper form A", None, "s",
                    f"no closed form for coupling {m.coupling!r}" if m.coupling != "fixed"
                    else "no closed form for n <= 1")]
    A, B, u0 = m.vft_parameters(f_s)
    return [Row("paper_A", "paper form A", float(A), "s"),
            Row("paper_B", "paper form B", float(B), "m^1/2"),
            Row("paper_upsilon0", "paper form Upsilon0 = sqrt(a0)", float(u0), "m^1/2")]


def model_view(m: ExtremeEventModel, a_s: float, f_s: float,
               frequencies: Sequence[float] = DEFAULT_FREQUENCIES) -> ModelView:
    """What the model view shows for material ``m`` shaken at ``a_s`` [m], ``f_s`` [Hz].

    ``frequencies``: the tau_x(Upsilon) curves' (``f_s`` is added). Raises ValueError for a
    point the model refuses (a_s < 0, f_s <= 0), with the model's message.
    """
    a_s, f_s = float(a_s), float(f_s)
    if not (math.isfinite(a_s) and a_s > 0):
        raise ValueError(f"a_s must be a finite amplitude > 0 m, got {a_s!r}")
    if not (math.isfinite(f_s) and f_s > 0):
        raise ValueError(f"f_s must be a finite frequency > 0 Hz, got {f_s!r}")
    rows, point, notes = _point_rows(m, a_s, f_s)
    rows += _closed_form_rows(m, f_s)
    rows += effective_vft_rows(m, f_s)
    freqs = sorted({float(f) for f in frequencies} | {f_s})
    s, s_notes = s_curves(m, f_s, point["x_f"])
    return ModelView(rows=tuple(rows), tau_curves=tau_curves(m, freqs),
                     paper_curve=paper_curve(), s_curves=s, regimes=regime_map(m),
                     point=point, warnings=tuple(dict.fromkeys(notes + s_notes)))


def presets() -> dict[str, ExtremeEventModel]:
    """The named materials (:func:`granex.model.named_materials`), by name."""
    return model.named_materials()
