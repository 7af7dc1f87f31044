"""The report of a sweep store: ``STORE/report/report.html`` and a figure per float result.

:func:`write_sweep_report` reads the store (:func:`granex.sweep.open_results`) and writes the
folder ``report`` inside it by the output-folder rules (:func:`granex.io.output_directory`: a
folder granex did not write is refused, a user's file never replaced). The page is the shared
template (:mod:`granex.workflows.page`): the sweep (kind, axes, fixed parameters, counts), then
each float result against the first numeric axis (:func:`granex.plots.plot_sweep`), with a
caption counted from the values drawn.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from granex import io, plots
from granex.workflows import report as rep
from granex.workflows.page import (
    Cell,
    Section,
    esc,
    figure_html,
    figures_html,
    fmt,
    html_table,
    page,
    warnings_html,
)

__all__ = ["MAX_FIGURES", "REPORT_FOLDER", "sweep_content", "sweep_html", "write_sweep_report"]

#: the folder of the report inside the store
REPORT_FOLDER = "report"
#: numeric results drawn at most (the others, and the text results, are listed)
MAX_FIGURES = 12
_TEXT = ("status", "error", "traceback", "warnings")


def sweep_content(ds: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """(record, figures) of a sweep's Dataset: the record JSON-ready (kind, axes, fixed,
    counts, each figure's caption), figures a mapping stem -> matplotlib figure."""
    status = np.asarray(ds["status"].values).tolist()
    status = np.array(status, dtype=object)
    axes = [d for d in ds["status"].dims if d != "replicate"]
    warned = sum(1 for w in np.asarray(ds["warnings"].values).ravel().tolist() if w)
    record: dict[str, Any] = {
        "kind": ds.attrs.get("kind"), "replicates": int(ds.attrs.get("replicates", 1)),
        "fixed": json.loads(ds.attrs.get("fixed", "{}")),
        "axes": [_axis(ds[d]) for d in axes],
        "counts": {s: int(np.count_nonzero(status == s)) for s in ("done", "failed", "missing")},
        "points_with_warnings": warned, "figures": [], "not_drawn": []}
    numeric = [d for d in axes if np.issubdtype(ds[d].dtype, np.number)]
    results = [str(k) for k in ds.data_vars if k not in _TEXT]
    floats = [k for k in results if np.issubdtype(ds[k].dtype, np.number)
              and not np.issubdtype(ds[k].dtype, np.bool_)]
    figures = {}
    if numeric:
        x = numeric[0]
        for name in floats[:MAX_FIGURES]:
            values = ds[name].transpose(x, *[d for d in ds[name].dims if d != x]).load()
            fig, _ = plots.plot_sweep(values, x)
            figures[f"sweep_{name}"] = fig
            record["figures"].append({"stem": f"sweep_{name}", "title": f"{name} against {x}",
                                      "caption": _caption(values, x)})
    drawn = set(floats[:MAX_FIGURES]) if numeric else set()
    record["not_drawn"] = [k for k in results if k not in drawn]
    return record, figures


def _axis(coord: Any) -> dict[str, Any]:
    v = np.asarray(coord.values)
    out: dict[str, Any] = {"name": str(coord.name), "n": int(v.size),
                           "units": coord.attrs.get("units", "")}
    if np.issubdtype(v.dtype, np.number):
        out.update(low=float(v.min()), high=float(v.max()))
    else:
        out["values"] = [str(s) for s in v.tolist()[:8]] + (["..."] if v.size > 8 else [])
    return out


def _caption(values: Any, x: str) -> str:
    """What the figure of :func:`granex.plots.plot_sweep` shows, counted on its values."""
    others = [d for d in values.dims if d not in (x, "replicate")]
    # the values the figure draws: the first 8 of the lines' axis, the others' first value
    shown = values.isel({d: 0 for d in others[1:]})
    if others:
        shown = shown.isel({others[0]: slice(0, 8)})
    v = np.asarray(shown.values, dtype=float)
    n_rep = values.sizes.get("replicate", 1)
    parts = [f"Mean over {n_rep} replicates (error bars: their standard error)" if n_rep > 1
             else "One replicate per point"]
    if others:
        n_lines = min(values.sizes[others[0]], 8)
        parts.append(f"one line per {others[0]} (its first {n_lines} values)"
                     if values.sizes[others[0]] > 8 else f"one line per {others[0]}")
        parts += [f"{d} at its first value ({values[d].values[0]})" for d in others[1:]]
    bad = {"+inf": np.isposinf(v), "-inf": np.isneginf(v), "NaN (failed, missing or "
           "undefined)": np.isnan(v)}
    notes = [f"{int(np.count_nonzero(m))} of the {v.size} values shown {k}"
             for k, m in bad.items()
             if m.any()]
    text = "; ".join(parts) + "."
    return text + (" Not drawn: " + "; ".join(notes) + "." if notes else "")


def sweep_html(record: Mapping[str, Any], images: Mapping[str, bytes]) -> str:
    """The page of a sweep (from :func:`sweep_content`'s record and the figures' PNGs)."""
    r = record
    axes = [[a["name"], a["n"], Cell(", ".join(a["values"])) if "values" in a else
             Cell(f"{fmt(a['low'])} .. {fmt(a['high'])}"), a.get("units", "")]
            for a in r["axes"]]
    counts = r["counts"]
    fixed = [[k, Cell(str(v))] for k, v in r["fixed"].items()]
    body = (html_table(["axis", "values", "range", "unit"], axes, "sweep-axes")
            + (html_table(["fixed parameter", "value"], fixed, "sweep-fixed") if fixed else "")
            + f"<p>{counts['done']} points done, {counts['failed']} failed, "
              f"{counts['missing']} missing; {r['replicates']} replicate(s) per point; "
              f"{r['points_with_warnings']} point(s) with warnings (their text: "
              "<code>open_results(STORE).warnings</code>).</p>")
    figs = figures_html(*(figure_html(f["stem"], f["title"], f["caption"], images)
                          for f in r["figures"]))
    if r["not_drawn"]:
        figs += (f"<p class=\"note\">Not drawn ({len(r['not_drawn'])}): "
                 f"{esc(', '.join(r['not_drawn']))}.</p>")
    if not r["figures"]:
        figs += "<p class=\"note\">No numeric axis to draw the results against.</p>"
    warn = ([f"{counts['failed']} point(s) failed: their errors are in "
             "open_results(STORE).error"] if counts["failed"] else [])
    sections = [Section("sweep", "The sweep", body + warnings_html(warn)),
                Section("results", "Each result against the first axis", figs)]
    intro = (f"<p class=\"note\">granex sweep of kind <code>{esc(r['kind'])}</code>. The "
             "numbers are the store's (<code>granex.sweep.open_results</code>).</p>")
    return page(f"granex sweep: {r['kind']}", intro, sections)


def write_sweep_report(store: str | os.PathLike) -> Path:
    """Write ``STORE/report/`` (``report.html``, the figures as .png and .svg) from the store.

    Raises
    ------
    ValueError
        ``store`` is not a sweep store (:func:`granex.sweep.open_results`).
    granex.errors.InputFileError
        ``STORE/report`` is a folder granex did not write.
    """
    from granex.sweep._store import open_results  # lazy: zarr and dask

    out = Path(store) / REPORT_FOLDER
    io.check_output_directory(out)
    record, figures = sweep_content(open_results(store))
    plots.use_file_backend()
    try:
        with io.output_directory(out, command="sweep") as tmp:
            for stem, fig in figures.items():
                plots.save_figure(fig, tmp / stem)
            rep.write_page(tmp, sweep_html(record, rep.read_images(tmp, figures)))
    finally:
        import matplotlib.pyplot as plt

        for fig in figures.values():
            plt.close(fig)
    return out / "report.html"
