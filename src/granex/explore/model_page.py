"""The model view's page: material and shaking controls, four plots and the numbers (bokeh).

Every control's callback sets a status line ("computing ...") and schedules the computation
(:func:`granex.explore.model_view.model_view`) on the next tick, so the browser shows that it
is working before a slow update; a bad value shows its one-line error there and leaves the
plots as they were. Without a server session (a benchmark, a test) the computation runs at
once.
"""

from __future__ import annotations

import math
import traceback
from collections.abc import Callable
from typing import Any

import numpy as np
from bokeh.document import Document
from bokeh.layouts import column, gridplot, row
from bokeh.models import (
    ColumnDataSource,
    Div,
    PrintfTickFormatter,
    Range1d,
    Select,
    Slider,
    TextInput,
)
from bokeh.plotting import figure

from granex import evt, units
from granex.explore import model_view as mv
from granex.explore.texts import error_line, rows_html, status_html, warnings_html
from granex.model import COUPLINGS, ExtremeEventModel

__all__ = ["ModelPage", "MATERIAL_FIELDS"]

#: The material text fields: key -> (title with the display unit, factor display -> SI).
MATERIAL_FIELDS: dict[str, tuple[str, float]] = {
    "a0": ("a0 [nm]", 1e-9), "theta_el": ("theta_el [mrad]", 1e-3),
    "theta_f": ("theta_f [mrad]", 1e-3), "n": ("n per cycle", 1.0),
    "rate": ("rate [1/s] (coupling rate)", 1.0), "attempt_time": ("attempt time [ms]", 1e-3),
    "shape": ("parent shape (beta, nu)", 1.0),
}
_SHAPES = {"stretched_exponential": "beta", "student_t": "nu"}
_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#17becf")
_REGIME_COLORS = {"elastic": "#d9d9d9", "rare-event": "#9ecae1", "saturated": "#fdae6b",
                  "fluid": "#fbb4b9"}
_A_SLIDER = (0.5, 5.0)  # log10 of a_s [nm]
_TAU_MAX = 1e6  # s: the top of the tau axes (11 days; the paper's Fig. 1b reaches a few 1e2 s)
_START = {"a_s": 6.4e-7, "f_s": 113.0}  # the shipped example record's shaking


def _number(widget: TextInput, name: str, factor: float = 1.0, *,
            optional: bool = False) -> float | None:
    text = (widget.value or "").strip()
    if not text:
        if optional:
            return None
        raise ValueError(f"{name} is empty: give a number")
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{name} must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {text!r}")
    # nm -> m as v / 1e9, not v * 1e-9: 1000 nm is then exactly 1e-6 m
    return v * factor if factor >= 1 else v / round(1 / factor)


def _fmt(v: float | None) -> str:
    return "" if v is None else f"{v:.6g}"


class ModelPage:
    """The model view on ``doc``: :attr:`layout` is its bokeh layout, :attr:`controls` its
    widgets by name; :attr:`view` the last :class:`~granex.explore.model_view.ModelView`."""

    def __init__(self, doc: Document | None = None) -> None:
        self.doc = doc
        self.view: mv.ModelView | None = None
        self._syncing = False
        self._pending = False
        self.a_s, self.f_s = _START["a_s"], _START["f_s"]
        presets = mv.presets()
        self.presets = presets
        c: dict[str, Any] = {}
        c["preset"] = Select(title="preset (granex.model.named_materials)",
                             options=[*presets, "custom"], value="paper_material", width=280)
        c["parent"] = Select(title="parent law", options=list(evt.PARENTS), width=135)
        c["coupling"] = Select(title="coupling", options=list(COUPLINGS), width=135)
        c["attempt"] = Select(title="attempt", options=["cycle", "fixed time"], width=135)
        for key, (title, _) in MATERIAL_FIELDS.items():
            c[key] = TextInput(title=title, width=135, css_classes=[f"granex-{key}"])
        c["a_s"] = TextInput(title="amplitude a_s [nm]", width=135, css_classes=["granex-a_s"])
        c["a_slider"] = Slider(title="log10(a_s / nm)", start=_A_SLIDER[0], end=_A_SLIDER[1],
                               step=0.01, value=math.log10(self.a_s * 1e9), width=280,
                               css_classes=["granex-a_slider"])
        c["f_s"] = TextInput(title="frequency f_s [Hz]", width=135, css_classes=["granex-f_s"])
        c["gamma"] = TextInput(title="Gamma = a_s (2 pi f_s)^2 / g", width=135,
                               css_classes=["granex-gamma"])
        for key, widget in c.items():  # a class per control: what a page test finds it by
            widget.css_classes = [f"granex-{key}"]
        self.controls = c
        self.status = Div(text=status_html("ready"), width=280, css_classes=["granex-status"])
        self.numbers = Div(text="", width=320, css_classes=["granex-model-numbers"],
                           name="model-numbers")
        self.notes = Div(text="", width=320, css_classes=["granex-model-warnings"])
        self._make_plots()
        self._fill_material(presets["paper_material"])
        self._fill_shaking()
        self._connect()
        self.layout = self._layout()
        self.compute()

    # ------------------------------------------------------------------ layout

    def _layout(self) -> Any:
        c = self.controls
        shaking = column(Div(text="<b>shaking</b>"), row(c["a_s"], c["f_s"]), c["a_slider"],
                         c["gamma"])
        matter = column(Div(text="<b>material</b>"), c["preset"], row(c["parent"], c["shape"]),
                        row(c["a0"], c["n"]), row(c["theta_el"], c["theta_f"]),
                        row(c["coupling"], c["rate"]), row(c["attempt"], c["attempt_time"]))
        plots = gridplot([[self.fig_tau, self.fig_s], [self.fig_map, self.fig_gamma]],
                         toolbar_location="right")
        return row(column(shaking, matter, self.status, width=290), plots,
                   column(self.numbers, self.notes, width=330))

    def _make_plots(self) -> None:
        opts = {"width": 360, "height": 320, "tools": "pan,wheel_zoom,box_zoom,reset,save"}
        self.tau_src = ColumnDataSource({"upsilon": [], "gamma": []})
        self.paper_src = ColumnDataSource({"upsilon": [], "tau": []})
        self.point_src = ColumnDataSource({"upsilon": [], "tau": [], "gamma": [], "x_f": [],
                                           "S": [], "a_s": [], "f_s": []})
        self.tau_range = Range1d(1e-3, _TAU_MAX)
        f = figure(title="tau_x(Upsilon), exact, to Gamma = gamma_f", y_axis_type="log",
                   y_range=self.tau_range,
                   x_axis_label="Upsilon = sqrt(a_s) [m^1/2]", y_axis_label="tau_x [s]", **opts)
        f.line("upsilon", "tau", source=self.paper_src, color="black", line_dash="dashed",
               line_width=2, legend_label="paper's fit (Fig. 1b)")
        f.scatter("upsilon", "tau", source=self.point_src, size=10, color="red",
                  legend_label="this point")
        f.xaxis.formatter = PrintfTickFormatter(format="%.1e")
        self.fig_tau = f
        g = figure(title="tau_x(Gamma): the same curves", x_axis_type="log",
                   y_range=self.tau_range,
                   y_axis_type="log", x_axis_label="Gamma", y_axis_label="tau_x [s]", **opts)
        g.scatter("gamma", "tau", source=self.point_src, size=10, color="red")
        self.fig_gamma = g
        self._freq_lines: dict[str, Any] = {}
        self.s_src = ColumnDataSource({"x_f": [], "exact": [], "gumbel": [], "paper": []})
        # the paper's form exceeds 1 where it is invalid: the axis stops at 3
        self.s_range = Range1d(1e-30, 3.0)
        s = figure(title="S_n per cycle: exact vs asymptotic", y_axis_type="log",
                   x_axis_type="log", y_range=self.s_range, x_axis_label="x_f = theta_f / sigma",
                   y_axis_label="S_n", **opts)
        for k, label, color, dash in (("exact", "exact 1 - F^n", "#1f77b4", "solid"),
                                      ("gumbel", "Gumbel limit", "#2ca02c", "dashed"),
                                      ("paper", "paper's exponential tail", "#d62728",
                                       "dotted")):
            s.line("x_f", k, source=self.s_src, color=color, line_dash=dash, line_width=2,
                   legend_label=label)
        s.scatter("x_f", "S", source=self.point_src, size=10, color="red")
        self.fig_s = s
        self.map_srcs = {k: ColumnDataSource({"left": [], "right": [], "bottom": [], "top": []})
                         for k in mv.REGIMES}
        r = figure(title="regimes in the (a_s, f_s) plane", x_axis_type="log",
                   y_axis_type="log", x_axis_label="a_s [m]", y_axis_label="f_s [Hz]", **opts)
        for k, src in self.map_srcs.items():
            r.quad(left="left", right="right", bottom="bottom", top="top",
                   color=_REGIME_COLORS[k], source=src, legend_label=k, line_color=None)
        r.scatter("a_s", "f_s", source=self.point_src, size=12, color="red", marker="x",
                  line_width=3)
        self.fig_map = r
        for fig in (f, s, r):
            fig.legend.label_text_font_size = "10px"
            fig.legend.background_fill_alpha = 0.7
        f.legend.location = "top_right"
        # the map's legend where the point seldom is (saturated/fluid, high a_s, low f_s)
        s.legend.location, r.legend.location = "bottom_left", "bottom_right"

    # ------------------------------------------------------------------ values <-> controls

    def _fill_material(self, m: ExtremeEventModel) -> None:
        self._syncing = True
        try:
            c, v = self.controls, mv.material_controls(m)
            c["parent"].value = v["parent"]
            shape = _SHAPES.get(v["parent"])
            c["shape"].value = _fmt(v.get(shape)) if shape else ""
            c["shape"].disabled = shape is None
            for key in ("a0", "theta_el", "theta_f", "n", "rate"):
                factor = MATERIAL_FIELDS[key][1]
                c[key].value = "" if v[key] is None else _fmt(v[key] / factor)
            c["coupling"].value = v["coupling"]
            fixed = v["attempt"] != "cycle"
            c["attempt"].value = "fixed time" if fixed else "cycle"
            c["attempt_time"].value = _fmt(v["attempt"] / 1e-3) if fixed else ""
            self._enable()
        finally:
            self._syncing = False

    def _enable(self) -> None:
        c = self.controls
        c["n"].disabled = c["coupling"].value != "fixed"
        c["rate"].disabled = c["coupling"].value != "rate"
        c["attempt_time"].disabled = c["attempt"].value == "cycle"
        c["shape"].disabled = c["parent"].value not in _SHAPES

    def _fill_shaking(self, skip: str = "") -> None:
        self._syncing = True
        try:
            c = self.controls
            if skip != "a_s":
                c["a_s"].value = _fmt(self.a_s * 1e9)
            if skip != "a_slider":
                c["a_slider"].value = min(max(math.log10(self.a_s * 1e9), _A_SLIDER[0]),
                                          _A_SLIDER[1])
            if skip != "f_s":
                c["f_s"].value = _fmt(self.f_s)
            if skip != "gamma":
                c["gamma"].value = _fmt(float(units.gamma(self.a_s, self.f_s)))
        finally:
            self._syncing = False

    def material(self) -> ExtremeEventModel:
        """The model of the material controls (ValueError naming a bad field): a preset's own
        model while no control was edited (the fields show its values rounded), else the one
        built from the fields as shown."""
        c = self.controls
        if c["preset"].value in self.presets:
            return self.presets[c["preset"].value]
        parent = c["parent"].value
        shape = _SHAPES.get(parent)
        params: dict[str, Any] = {"parent": parent, "coupling": c["coupling"].value}
        for key in ("a0", "theta_el", "theta_f"):
            params[key] = _number(c[key], MATERIAL_FIELDS[key][0], MATERIAL_FIELDS[key][1])
        if shape:
            params[shape] = _number(c["shape"], f"{shape} (parent shape)")
        if params["coupling"] == "fixed":
            params["n"] = _number(c["n"], "n per cycle")
        if params["coupling"] == "rate":
            params["rate"] = _number(c["rate"], "rate [1/s]")
        params["attempt"] = ("cycle" if c["attempt"].value == "cycle" else
                             _number(c["attempt_time"], "attempt time [ms]", 1e-3))
        return mv.material(params)

    # ------------------------------------------------------------------ callbacks

    def _connect(self) -> None:
        c = self.controls
        c["preset"].on_change("value", self._on_preset)
        for key in ("parent", "coupling", "attempt", *MATERIAL_FIELDS):
            c[key].on_change("value", self._on_material)
        c["a_s"].on_change("value", self._shaking_handler("a_s"))
        c["a_slider"].on_change("value_throttled", self._shaking_handler("a_slider"))
        c["f_s"].on_change("value", self._shaking_handler("f_s"))
        c["gamma"].on_change("value", self._shaking_handler("gamma"))

    def _on_preset(self, attr: str, old: Any, new: Any) -> None:
        if new in self.presets:
            self._fill_material(self.presets[new])
            self.schedule()

    def _on_material(self, attr: str, old: Any, new: Any) -> None:
        if self._syncing:
            return
        self._syncing = True
        try:
            self.controls["preset"].value = "custom"
        finally:
            self._syncing = False
        self._enable()
        self.schedule()

    def _shaking_handler(self, name: str) -> Callable[[str, Any, Any], None]:
        def handler(attr: str, old: Any, new: Any) -> None:
            if self._syncing:
                return
            try:
                self._set_shaking(name)
            except ValueError as exc:
                self.status.text = status_html(error_line(exc), "error")
                return
            self._fill_shaking(skip=name)
            self.schedule()

        return handler

    def _set_shaking(self, name: str) -> None:
        c = self.controls
        if name == "a_s":
            a = _number(c["a_s"], "amplitude a_s [nm]", 1e-9)
        elif name == "a_slider":
            a = 10.0 ** float(c["a_slider"].value) / 1e9
        elif name == "gamma":
            gam = _number(c["gamma"], "Gamma")
            if not gam > 0:
                raise ValueError(f"Gamma must be > 0, got {gam!r}")
            a = float(units.amplitude(gam, self.f_s))
        else:
            f = _number(c["f_s"], "frequency f_s [Hz]")
            if not f > 0:
                raise ValueError(f"frequency f_s must be > 0 Hz, got {f!r}")
            self.f_s = f
            return
        if not a > 0:
            raise ValueError(f"amplitude a_s must be > 0 nm, got {c['a_s'].value!r}")
        self.a_s = a

    def schedule(self) -> None:
        """Show "computing" and compute on the next tick (at once without a session)."""
        if self.doc is None or self.doc.session_context is None:
            self.compute()
            return
        self.status.text = status_html("computing ...", "busy")
        if not self._pending:
            self._pending = True
            self.doc.add_next_tick_callback(self._tick)

    def _tick(self) -> None:
        self._pending = False
        self.compute()

    def compute(self) -> None:
        """Recompute the view from the controls and update the plots and numbers."""
        try:
            m = self.material()
            view = mv.model_view(m, self.a_s, self.f_s)
        except (ValueError, KeyError, ArithmeticError, RuntimeError) as exc:
            self.status.text = status_html(error_line(exc), "error")
            return
        except Exception as exc:  # a bug: one line in the page, the traceback on the console
            traceback.print_exc()
            self.status.text = status_html(f"internal error: {error_line(exc)}", "error")
            return
        self.view = view
        self._show(view)
        self.status.text = status_html(
            f"ready: {self.a_s * 1e9:.4g} nm at {self.f_s:.4g} Hz", "info")

    def _show(self, view: mv.ModelView) -> None:
        tc = view.tau_curves
        u = tc["upsilon"]
        data = {"upsilon": u}
        labels = [k for k in tc if k != "upsilon"]
        for k in labels:
            data[k] = tc[k]
            data[f"gamma {k}"] = np.asarray(units.gamma(u * u, float(k.split()[0])))
        for k in self._freq_lines:  # a line of an earlier frequency keeps its columns, empty
            if k not in data:
                data[k] = data[f"gamma {k}"] = np.full(u.shape, np.nan)
        self.tau_src.data = data
        self._sync_frequency_lines(labels)
        self.paper_src.data = view.paper_curve
        self.s_src.data = view.s_curves
        exact = view.s_curves["exact"][np.isfinite(view.s_curves["exact"])]
        if exact.size:
            self.s_range.start = max(float(exact.min()) / 3.0, 1e-300)
        p = view.point
        tau = p["tau"] if p["tau"] is not None and math.isfinite(p["tau"]) else math.nan
        self.point_src.data = {"upsilon": [p["upsilon"]], "tau": [tau],
                               "gamma": [float(units.gamma(p["a_s"], p["f_s"]))],
                               "x_f": [p["x_f"]], "S": [p["S"] or math.nan],
                               "a_s": [p["a_s"]], "f_s": [p["f_s"]]}
        reg = view.regimes
        for k, src in self.map_srcs.items():
            keep = reg["regime"] == k
            src.data = {e: reg[e][keep] for e in ("left", "right", "bottom", "top")}
        self._clip_tau_range(data, labels)
        name = self.controls["preset"].value
        self.numbers.text = rows_html(view.rows, "custom material" if name == "custom"
                                      else f"{name} (granex.model.{name})")
        self.notes.text = warnings_html(view.warnings)

    def _clip_tau_range(self, data: dict[str, np.ndarray], labels: list[str]) -> None:
        """The tau axes from the curves' smallest tau / 3 up to :data:`_TAU_MAX` (the curves
        diverge at Upsilon0: an axis to 1e200 s would show nothing)."""
        values = np.concatenate([np.asarray(data[k], dtype=float) for k in labels])
        values = values[np.isfinite(values) & (values > 0)]
        if values.size:
            self.tau_range.start = float(values.min()) / 3.0
            self.tau_range.end = _TAU_MAX

    def _sync_frequency_lines(self, labels: list[str]) -> None:
        """One line per frequency in both tau plots (made once per label, hidden when unused)."""
        for k in labels:
            if k not in self._freq_lines:
                color = _COLORS[len(self._freq_lines) % len(_COLORS)]
                a = self.fig_tau.line("upsilon", k, source=self.tau_src, color=color,
                                      line_width=2, legend_label=k)
                b = self.fig_gamma.line(f"gamma {k}", k, source=self.tau_src, color=color,
                                        line_width=2, legend_label=k)
                self._freq_lines[k] = (a, b)
        for k, glyphs in self._freq_lines.items():
            for g in glyphs:
                g.visible = k in labels
        for fig in (self.fig_tau, self.fig_gamma):
            for item in fig.legend.items:
                item.visible = all(r.visible for r in item.renderers)

