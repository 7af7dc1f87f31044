"""The record view's page: a file (or the shipped example), its spectrum and S(tau), tau_x
with the C box, the warnings, and the export of ``granex analyze``'s folder (bokeh).

As in the model view, each change shows "analysing ..." first and runs the analysis on the
next tick; a bad file or value shows its one-line error (granex's text), never a traceback.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import traceback
from pathlib import Path
from typing import Any

import numpy as np
from bokeh.core.property.descriptors import UnsetValueError
from bokeh.document import Document
from bokeh.events import SelectionGeometry
from bokeh.layouts import column, row
from bokeh.models import (
    BoxAnnotation,
    BoxSelectTool,
    Button,
    ColumnDataSource,
    Div,
    FileInput,
    PrintfTickFormatter,
    RadioGroup,
    Range1d,
    Select,
    TextInput,
)
from bokeh.plotting import figure

from granex.explore import record_view as rv
from granex.explore.model_view import Row
from granex.explore.texts import error_line, rows_html, status_html, warnings_html
from granex.units import ANGLE_UNITS, REFERENCE_FREQUENCY

__all__ = ["RecordPage"]

_ACCEPT = ".csv,.txt,.tsv,.npy,.nc"


def _optional(widget: TextInput, name: str, factor: float = 1.0) -> float | None:
    text = (widget.value or "").strip()
    if not text:
        return None
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{name} must be a number, got {text!r}") from None
    return v * factor


def summary_rows(view: rv.RecordView) -> list[Row]:
    """The numbers of the record view (the summary's, each with its unit)."""
    s, rec = view.summary, view.record
    res = s.resonance
    lines = list(rec["line_frequencies"])
    return [
        Row("tau_x", "tau_x = 1/(C |theta(f_ref)|^2)", s.tau_x, "s"),
        Row("tau_x_stderr", "tau_x standard error", s.tau_x_stderr, "s"),
        Row("C", "calibration C", s.C, s.C_units, s.calibration),
        Row("noise", f"level |theta(f)|^2 at f_ref = {s.noise.frequency:g} Hz",
            s.noise.value, "rad^2/Hz"),
        Row("alpha", "slope alpha of K f^-alpha", s.fit.alpha, "",
            f"+/- {s.fit.alpha_stderr:.2g}"),
        Row("band", "band of the level's fit", f"{s.band[0]:.4g} .. {s.band[1]:.4g} Hz", "",
            f"limited by: {s.band_limit}"),
        Row("D", "D from S(t) = offset + 2 D t", s.diffusion.D, "rad^2/s",
            f"+/- {s.diffusion.stderr:.2g} rad^2/s"),
        Row("lag_window", "lag window of D",
            f"{s.diffusion.lag_range[0]:.4g} .. {s.diffusion.lag_range[1]:.4g} s", ""),
        Row("D_spectrum", "D from the spectrum, pi^2 K2", s.D_spectrum, "rad^2/s"),
        Row("resonance", "resonance", None if res is None else res.frequency, "Hz",
            "none found" if res is None else ""),
        Row("lines", "lines masked", ", ".join(f"{f:.4g}" for f in lines) + " Hz"
            if lines else "none", ""),
        Row("samples", "samples", f"{s.n_samples} at {s.sample_rate:.5g} Hz", ""),
    ]


class RecordPage:
    """The record view on ``doc``; :attr:`layout`, :attr:`controls`, :attr:`view`."""

    def __init__(self, doc: Document | None = None, record: str | os.PathLike | None = None
                 ) -> None:
        self.doc = doc
        self.view: rv.RecordView | None = None
        self.path: Path | None = None
        self.band: tuple[float, float] | None = None
        self._pending = False
        self._syncing = False
        self.tmp = Path(tempfile.mkdtemp(prefix="granex-explore-"))
        c: dict[str, Any] = {}
        c["file"] = FileInput(accept=_ACCEPT, width=280, css_classes=["granex-file"])
        c["example"] = Button(label="use the shipped example record", width=280,
                              css_classes=["granex-example"])
        c["sample_rate"] = TextInput(title="sample rate [Hz] (files without a time axis)",
                                     width=280, css_classes=["granex-sample_rate"])
        c["units"] = Select(title="angle unit of the file", value="as the file states",
                            options=["as the file states", *ANGLE_UNITS], width=280)
        c["fmin"] = TextInput(title="band fmin [Hz]", width=135, css_classes=["granex-fmin"])
        c["fmax"] = TextInput(title="band fmax [Hz]", width=135, css_classes=["granex-fmax"])
        c["blind"] = Button(label="blind band (chosen from the data)", width=280)
        c["calibration"] = RadioGroup(labels=list(rv.CALIBRATIONS.values()), active=0,
                                      width=280)
        c["jump"] = TextInput(title="rms jump [mrad]", width=135, css_classes=["granex-jump"])
        c["C"] = TextInput(title=f"C [{rv.C_UNIT}]", width=135, css_classes=["granex-C"])
        c["out"] = TextInput(title="export: output folder", width=280,
                             css_classes=["granex-out"])
        c["export"] = Button(label="write analysis.json (granex analyze's folder)", width=280,
                             button_type="primary", css_classes=["granex-export"])
        for key, widget in c.items():  # a class per control: what a page test finds it by
            widget.css_classes = [f"granex-{key}"]
        self.controls = c
        self.source = Div(text="<i>no record loaded</i>", width=280)
        self.status = Div(text=status_html("load a record"), width=280,
                          css_classes=["granex-record-status"])
        self.numbers = Div(text="", width=360, css_classes=["granex-record-numbers"])
        self.notes = Div(text="", width=360, css_classes=["granex-record-warnings"])
        self._make_plots()
        self._connect()
        self.layout = self._layout()
        if record is not None:
            self.path = Path(record)
            self.source.text = f"record: <code>{self.path.name}</code>"
            self.compute()

    def close(self) -> None:
        """Remove the uploads' folder."""
        shutil.rmtree(self.tmp, ignore_errors=True)

    def _layout(self) -> Any:
        c = self.controls
        left = column(Div(text="<b>record</b>"), c["file"], c["example"], self.source,
                      c["sample_rate"], c["units"], Div(text="<b>band of the fits</b>"),
                      row(c["fmin"], c["fmax"]), c["blind"],
                      Div(text=f"<b>calibration C</b> (1/|theta(f_ref)|^2 = C tau_x, f_ref = "
                               f"{REFERENCE_FREQUENCY:g} Hz)"),
                      c["calibration"], row(c["jump"], c["C"]), c["out"], c["export"],
                      self.status, width=290)
        return row(left, column(self.fig_spec, self.fig_s), column(self.numbers, self.notes))

    def _make_plots(self) -> None:
        opts = {"width": 620, "height": 330, "tools": "pan,wheel_zoom,box_zoom,reset,save"}
        self.spec_src = ColumnDataSource({"f": [], "psd": []})
        self.fit_src = ColumnDataSource({"f": [], "psd": []})
        self.lines_src = ColumnDataSource({"x0": [], "x1": [], "y0": [], "y1": []})
        self.res_src = ColumnDataSource({"x0": [], "x1": [], "y0": [], "y1": []})
        # fixed ranges, set from each record (an empty log axis has no range to guess)
        self.spec_x, self.spec_y = Range1d(1e-3, 1.0), Range1d(1e-12, 1.0)
        f = figure(title="spectrum |theta(f)|^2 (Welch)", x_axis_type="log", y_axis_type="log",
                   x_range=self.spec_x, y_range=self.spec_y,
                   x_axis_label="f [Hz]", y_axis_label="PSD [rad^2/Hz]", **opts)
        f.line("f", "psd", source=self.spec_src, color="#555", legend_label="spectrum")
        f.line("f", "psd", source=self.fit_src, color="#d62728", line_width=3,
               legend_label="fit K f^-alpha over its band")
        f.segment("x0", "y0", "x1", "y1", source=self.lines_src, color="#9467bd",
                  line_dash="dotted", line_width=2, legend_label="lines (masked)")
        f.segment("x0", "y0", "x1", "y1", source=self.res_src, color="#2ca02c",
                  line_dash="dashed", line_width=2, legend_label="resonance")
        self.band_box = BoxAnnotation(left=None, right=None, fill_color="#fdae6b",
                                      fill_alpha=0.25, visible=False)
        f.add_layout(self.band_box)
        f.legend.location = "bottom_left"
        f.legend.label_text_font_size = "10px"
        # the band can be drawn: the x-range select tool sets fmin and fmax
        f.add_tools(BoxSelectTool(dimensions="width", description="draw the band of the fits"))
        f.on_event(SelectionGeometry, self._on_band_drawn)
        self.fig_spec = f
        self.sf_src = ColumnDataSource({"lag": [], "S": []})
        self.dfit_src = ColumnDataSource({"lag": [], "S": []})
        s = figure(title="structure factor S(tau) = <(theta(t+tau) - theta(t))^2>",
                   x_axis_label="lag tau [s]", y_axis_label="S [rad^2]", **opts)
        s.line("lag", "S", source=self.sf_src, color="#555", legend_label="S(tau)")
        s.line("lag", "S", source=self.dfit_src, color="#d62728", line_width=3,
               legend_label="offset + 2 D tau over the lag window")
        self.lag_box = BoxAnnotation(left=None, right=None, fill_color="#9ecae1",
                                     fill_alpha=0.3, visible=False)
        s.add_layout(self.lag_box)
        s.yaxis.formatter = PrintfTickFormatter(format="%.1e")
        s.legend.location = "top_left"
        s.legend.label_text_font_size = "10px"
        self.fig_s = s
        for fig in (f, s):  # shown once a record is analysed
            fig.visible = False

    # ------------------------------------------------------------------ callbacks

    def _connect(self) -> None:
        c = self.controls
        c["file"].on_change("value", self._on_upload)
        c["file"].on_change("filename", self._on_upload)
        c["example"].on_click(self._on_example)
        c["blind"].on_click(self._on_blind)
        c["export"].on_click(self._on_export)
        for key in ("sample_rate", "units", "jump", "C"):
            c[key].on_change("value", self._on_setting)
        c["calibration"].on_change("active", self._on_setting)
        for key in ("fmin", "fmax"):
            c[key].on_change("value", self._on_band)

    def _on_upload(self, attr: str, old: Any, new: Any) -> None:
        # the browser sets the content and the name one after the other, in no stated order:
        # the second of the two saves the file
        upload = self.controls["file"]
        try:
            name, content = upload.filename, upload.value
        except UnsetValueError:  # the other half is still to come
            return
        if not name:
            return
        try:
            self.path = rv.save_upload(str(name), str(content), self.tmp)
        except ValueError as exc:
            self.status.text = status_html(error_line(exc), "error")
            return
        self._loaded()

    def _on_example(self) -> None:
        self.path = rv.example_path()
        self._loaded()

    def _loaded(self) -> None:
        self.band = None
        self.view = None  # nothing of the previous record stays on show
        self.numbers.text = self.notes.text = ""
        self.fig_spec.visible = self.fig_s.visible = False
        self._syncing = True
        try:  # the band of the new record is its own blind one
            self.controls["fmin"].value = self.controls["fmax"].value = ""
        finally:
            self._syncing = False
        self.source.text = f"record: <code>{self.path.name}</code>"
        self.controls["out"].value = str(Path.cwd() / f"{self.path.stem}-analysis")
        self.schedule("analysing ...")

    def _on_blind(self) -> None:
        self.band = None
        self.schedule("analysing ...")

    def _on_setting(self, attr: str, old: Any, new: Any) -> None:
        if not self._syncing:
            self.schedule("analysing ...")

    def _on_band(self, attr: str, old: Any, new: Any) -> None:
        if self._syncing:
            return
        try:
            lo = _optional(self.controls["fmin"], "band fmin [Hz]")
            hi = _optional(self.controls["fmax"], "band fmax [Hz]")
        except ValueError as exc:
            self.status.text = status_html(error_line(exc), "error")
            return
        if lo is None or hi is None:
            return
        self.band = (lo, hi)
        self.schedule("analysing ...")

    def _on_band_drawn(self, event: SelectionGeometry) -> None:
        geometry = event.geometry or {}
        if not event.final or "x0" not in geometry or "x1" not in geometry:
            return
        lo, hi = sorted((float(geometry["x0"]), float(geometry["x1"])))
        self._syncing = True
        try:
            self.controls["fmin"].value, self.controls["fmax"].value = f"{lo:.6g}", f"{hi:.6g}"
        finally:
            self._syncing = False
        self.band = (float(f"{lo:.6g}"), float(f"{hi:.6g}"))  # the band shown is the band used
        self.schedule("analysing ...")

    def _on_export(self) -> None:
        self.schedule("writing the analysis folder ...", self.export)

    def schedule(self, text: str, job: Any = None) -> None:
        """Show ``text`` and run ``job`` (default :meth:`compute`) on the next tick."""
        job = job or self.compute
        if self.doc is None or self.doc.session_context is None:
            job()
            return
        self.status.text = status_html(text, "busy")
        if not self._pending:
            self._pending = True

            def tick() -> None:
                self._pending = False
                job()

            self.doc.add_next_tick_callback(tick)

    # ------------------------------------------------------------------ work

    def settings(self) -> dict[str, Any]:
        """The analysis' arguments from the controls (ValueError naming a bad one)."""
        c = self.controls
        rate = _optional(c["sample_rate"], "sample rate [Hz]")
        choice = list(rv.CALIBRATIONS)[c["calibration"].active]
        calibration = rv.calibration_arguments(
            choice, jump=_optional(c["jump"], "rms jump [mrad]", 1e-3),
            C=_optional(c["C"], f"C [{rv.C_UNIT}]"))
        units = None if c["units"].value == "as the file states" else c["units"].value
        return {"sample_rate": rate, "units": units, "band": self.band,
                "calibration": calibration}

    def _guarded(self, work: Any) -> Any:
        if self.path is None:
            self.status.text = status_html("load a record first", "error")
            return None
        try:
            return work()
        except (ValueError, OSError, KeyError, ArithmeticError, RuntimeError) as exc:
            # an upload is named as the user named it, not by the folder it was saved in
            text = error_line(exc).replace(str(self.tmp) + os.sep, "")
            self.status.text = status_html(text, "error")
        except Exception as exc:  # a bug: one line in the page, the traceback on the console
            traceback.print_exc()
            self.status.text = status_html(f"internal error: {error_line(exc)}", "error")
        return None

    def compute(self) -> None:
        """Analyse the record with the controls' settings and show it."""
        view = self._guarded(lambda: rv.record_view(self.path, **self.settings()))
        if view is None:
            return
        self.view = view
        self._show(view)
        self.status.text = status_html(f"analysed {self.path.name}: tau_x = {view.tau_x:.4g} s")

    def export(self) -> None:
        """Write ``granex analyze``'s folder for the analysis shown."""
        out = (self.controls["out"].value or "").strip()
        if not out:
            self.status.text = status_html("error: give the output folder", "error")
            return
        result = self._guarded(lambda: rv.export(self.path, out, **self.settings()))
        if result is not None:
            self.status.text = status_html(f"wrote {result.out}/analysis.json (and its "
                                           "figures, report.html)")

    def _show(self, view: rv.RecordView) -> None:
        s = view.summary
        self.spec_src.data = view.spectrum
        self.fit_src.data = view.fit_line
        psd = view.spectrum["psd"]
        good = psd[np.isfinite(psd) & (psd > 0)]
        y0, y1 = (float(good.min()), float(good.max())) if good.size else (1e-12, 1.0)
        f = view.spectrum["f"]
        self.spec_x.update(start=float(f.min()), end=float(f.max()),
                           reset_start=float(f.min()), reset_end=float(f.max()))
        self.spec_y.update(start=y0 / 3, end=y1 * 3, reset_start=y0 / 3, reset_end=y1 * 3)
        lines = list(view.record["line_frequencies"])
        self.lines_src.data = {"x0": lines, "x1": lines, "y0": [y0] * len(lines),
                               "y1": [y1] * len(lines)}
        res = [] if s.resonance is None else [s.resonance.frequency]
        self.res_src.data = {"x0": res, "x1": res, "y0": [y0] * len(res),
                             "y1": [y1] * len(res)}
        self.band_box.update(left=s.band[0], right=s.band[1], visible=True)
        self.sf_src.data = view.structure
        self.dfit_src.data = view.diffusion_line
        lo, hi = s.diffusion.lag_range
        self.lag_box.update(left=lo, right=hi, visible=True)
        self._syncing = True
        try:
            self.controls["fmin"].value = f"{s.band[0]:.6g}"
            self.controls["fmax"].value = f"{s.band[1]:.6g}"
        finally:
            self._syncing = False
        self.numbers.text = rows_html(summary_rows(view), f"{self.path.name}"
                                      + ("" if self.band is None else " (your band)"))
        self.notes.text = warnings_html(view.warnings)
        self.fig_spec.visible = self.fig_s.visible = True

