"""``report.html``: one self-contained page per results folder, one template for every command.

The template is :func:`granex.workflows.page.page`: a title, a table of contents, numbered
sections, tables in horizontally scrolling containers (nothing overflows a narrow window),
bulky tables folded into ``<details>``, figures inlined as base64 PNG. Nothing is fetched from
the network; the file can be mailed or archived on its own. Three pages use it:

- :func:`build_html`: ``granex reproduce`` (from ``summary.json`` and the figures);
- :func:`analysis_html`: ``granex analyze`` (from ``analysis.json``);
- :func:`fit_html`: ``granex fit`` (from ``fit.json``).

Every number in a table is the JSON value printed by :func:`fmt` (4 significant digits), so the
page and the JSON cannot disagree. Names follow the paper (Υ, Γ, θ, τ) with their units; a
fixed parameter reads "fixed", a parameter at a bound of its fit is flagged, and a series
longer than a day is flagged as beyond a laboratory run.

Layout: :mod:`granex.workflows.reproduce_page` (:func:`build_html`) and
:mod:`granex.workflows.analyze_fit_pages` (:func:`analysis_html`, :func:`fit_html`) build the
pages; this module reads a results folder and writes its page (:func:`write_report`), and
re-exports the three builders.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from granex.errors import InputFileError, ReportFigureWarning
from granex.workflows.analyze_fit_pages import (
    ANALYSIS_FIGURES,
    FIT_FIGURES,
    MODEL_FIGURES,
    analysis_html,
    fit_html,
    model_html,
)
from granex.workflows.page import REPORT_NAME, SUMMARY_NAME
from granex.workflows.reproduce_page import build_html

__all__ = ["build_html", "analysis_html", "fit_html", "write_report", "write_page",
           "read_images", "model_html", "ANALYSIS_FIGURES", "FIT_FIGURES", "MODEL_FIGURES",
           "MAX_FIGURE_BYTES"]

#: The largest PNG a page inlines [bytes]: granex's own figures are 0.05-0.5 MB; a page
#: holds its figures base64-encoded (4/3 of their size), and building it costs a few times
#: that in memory.
MAX_FIGURE_BYTES = 8 * 2**20
_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------- files


def read_images(directory: str | os.PathLike, stems: Iterable[str]) -> dict[str, bytes]:
    """The PNG bytes of ``DIRECTORY/STEM.png`` for each stem that exists.

    A file larger than :data:`MAX_FIGURE_BYTES`, or that is not a PNG, is left out (a
    :class:`~granex.errors.ReportFigureWarning` naming it): a page stays a page.

    Raises
    ------
    granex.errors.InputFileError
        A stem whose file resolves outside ``directory`` (``"../secret"``, or a link out).
    """
    d = Path(directory)
    root = d.resolve()
    images = {}
    for stem in stems:
        png = (d / f"{stem}.png").resolve()
        if not png.is_relative_to(root):
            raise InputFileError(f"{str(d)!r}: the results name a figure outside the results "
                                 f"folder: {stem!r}",
                                 "a figure stem is a file name in the folder, e.g. 'spectrum'")
        if not png.is_file():
            continue
        size = png.stat().st_size
        with png.open("rb") as fh:
            head = fh.read(len(_PNG_MAGIC))
        if size > MAX_FIGURE_BYTES or head != _PNG_MAGIC:
            why = (f"is {size / 2**20:.3g} MiB, more than the {MAX_FIGURE_BYTES / 2**20:.3g} "
                   "MiB a page inlines" if size > MAX_FIGURE_BYTES else "is not a PNG file")
            warnings.warn(ReportFigureWarning(
                f"the figure {str(d / f'{stem}.png')!r} {why}: it is left out of the page; "
                "open the file itself, or rerun the command that wrote the folder"),
                stacklevel=2)
            continue
        images[stem] = png.read_bytes()
    return images


def write_page(directory: str | os.PathLike, text: str) -> Path:
    """Write ``DIRECTORY/report.html`` atomically."""
    from granex import io  # lazy: xarray (a second of start-up); `granex report` errors fast

    return io.write_text(Path(directory) / REPORT_NAME, text)


def write_report(directory: str | os.PathLike) -> Path:
    """Build ``DIRECTORY/report.html`` from ``DIRECTORY/summary.json`` and its PNG figures.

    A folder of ``granex analyze`` (``analysis.json``), ``granex fit`` (``fit.json``) or
    ``granex model`` (``model.json``) is rebuilt with its own page (a sweep store's is
    :func:`granex.workflows.sweep_page.write_sweep_report`'s). The page is written by the
    output-folder rules (:func:`granex.io.output_directory`): a ``report.html`` granex did
    not write (one the folder's marker does not list) is never replaced, an interrupted
    commit into the folder is finished before the results are read, and the marker lists
    the page.

    Raises
    ------
    FileNotFoundError
        The directory does not exist.
    granex.errors.InputFileError
        The directory has no summary.json (nor analysis.json, fit.json, model.json), it is not valid
        JSON, it does not have the layout its command writes, it names a figure outside
        ``directory`` (a stem like ``"../secret"``), or it holds a ``report.html`` granex did
        not write.
    """
    d = Path(directory)
    if not d.is_dir():
        raise FileNotFoundError(2, "No such results directory", str(d))
    from granex import io  # lazy: xarray (a second of start-up); `granex report` errors fast

    io.check_output_directory(d, force=True, names=[REPORT_NAME])
    with io.output_directory(d, force=True, command="granex report") as stage:
        write_page(stage.tmp, _page(d))
    return d / REPORT_NAME


def _page(d: Path) -> str:
    """The HTML of the results folder ``d`` (see :func:`write_report`)."""
    for name, build, stems in ((SUMMARY_NAME, None, None),
                               ("analysis.json", analysis_html, ANALYSIS_FIGURES),
                               ("fit.json", fit_html, FIT_FIGURES),
                               ("model.json", model_html, MODEL_FIGURES)):
        path = d / name
        if not path.exists():
            continue
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputFileError(f"{str(path)!r} is not valid JSON ({exc})",
                                 "rerun the granex command that wrote it") from exc
        if build is None:
            _check_summary(record, path)
        elif not isinstance(record, dict):
            raise InputFileError(f"{str(path)!r} does not have the layout its command writes: "
                                 f"a JSON object is needed, got {type(record).__name__}",
                                 "rerun the granex command that wrote it")
        try:
            if build is None:
                images = read_images(d, (f["stem"] for f in record.get("figures", [])))
                return build_html(record, images)
            if build is fit_html:
                from granex import laws  # lazy: scipy (seconds); only a fit folder needs it

                return fit_html(record, read_images(d, stems), laws.PAPER_FIG1B["upsilon0"])
            return build(record, read_images(d, stems))
        except (KeyError, TypeError, AttributeError, IndexError) as exc:
            raise InputFileError(f"{str(path)!r} does not have the layout its command writes "
                                 f"({type(exc).__name__}: {exc})",
                                 "rerun the granex command that wrote it") from exc
    raise InputFileError(f"{str(d)!r} has no {SUMMARY_NAME}",
                         "give a folder written by 'granex reproduce', 'analyze', 'fit' or "
                         "'model'")


#: the sections of summary.json that are tables (JSON objects) when present
_SUMMARY_TABLES = ("paper", "synthetic", "material", "meta", "fracture")


def _check_summary(summary: Any, path: Path) -> None:
    """Refuse a summary.json whose shape is not the one :func:`build_html` reads."""
    def bad(what: str) -> InputFileError:
        return InputFileError(f"{str(path)!r} does not have the layout 'granex reproduce' "
                              f"writes: {what}", "rerun 'granex reproduce'")

    if not isinstance(summary, dict):
        raise bad(f"a JSON object is needed, got {type(summary).__name__}")
    for key in _SUMMARY_TABLES:
        if key in summary and not isinstance(summary[key], dict):
            raise bad(f"{key!r} must be an object, got {type(summary[key]).__name__}")
    figures = summary.get("figures", [])
    if not isinstance(figures, list):
        raise bad(f"'figures' must be a list, got {type(figures).__name__}")
    for i, f in enumerate(figures):
        if not isinstance(f, dict) or not isinstance(f.get("stem"), str) or not f["stem"]:
            raise bad(f"figures[{i}] must be an object with a 'stem' string, got {f!r:.60}")
        if any(not isinstance(f.get(k, ""), str) for k in ("title", "caption")):
            raise bad(f"figures[{i}]: 'title' and 'caption' must be strings")
    files = summary.get("files", [])
    if not isinstance(files, list):
        raise bad(f"'files' must be a list, got {type(files).__name__}")
