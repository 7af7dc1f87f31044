"""The page's words: numbers with their units, warnings and one-line errors (HTML, no bokeh).

Each shown number is a table cell with ``data-key`` (the row's key) and ``data-value`` (the
value in SI, ``repr``), so that a reader (the browser test) compares what is shown with the
library's value without parsing the rounded text.
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable, Sequence

from granex.errors import InputFileError
from granex.explore.model_view import Row

__all__ = ["DISPLAY_UNITS", "error_line", "format_value", "rows_html", "status_html",
           "warnings_html"]

#: SI unit -> (the unit shown, the factor from SI to it): lengths in nm, angles in mrad.
DISPLAY_UNITS: dict[str, tuple[str, float]] = {"m": ("nm", 1e9), "rad": ("mrad", 1e3)}


def format_value(value: float | str | None, unit: str) -> str:
    """``value`` in its display unit (:data:`DISPLAY_UNITS`), 4 significant digits; "—" for
    None; ``inf`` as ∞ (the elastic regime's honest value)."""
    if value is None:
        return "—"
    if isinstance(value, str):
        return value
    shown, factor = DISPLAY_UNITS.get(unit, (unit, 1.0))
    v = float(value) * factor
    if math.isinf(v):
        text = "∞" if v > 0 else "−∞"
    elif v != 0 and (abs(v) >= 1e4 or abs(v) < 1e-3):
        mant, exp = f"{v:.4e}".split("e")
        text = f"{float(mant):.4g}·10<sup>{int(exp)}</sup>"
    else:
        text = f"{v:.4g}"
    return f"{text} {html.escape(shown)}".strip() if shown else text


def rows_html(rows: Sequence[Row], title: str = "") -> str:
    """The rows as a small table: label, value with its unit, note."""
    cells = []
    for r in rows:
        raw = r.value if isinstance(r.value, str) or r.value is None else repr(float(r.value))
        note = f'<div class="note">{html.escape(r.note)}</div>' if r.note else ""
        cells.append(
            f'<tr><th>{html.escape(r.label)}</th>'
            f'<td data-key="{html.escape(r.key)}" data-value="{html.escape(str(raw))}">'
            f'{format_value(r.value, r.unit)}{note}</td></tr>')
    head = f"<h3>{html.escape(title)}</h3>" if title else ""
    return (f'{head}<table class="granex-numbers" style="border-collapse:collapse;'
            f'font-size:13px">{"".join(cells)}</table>'
            "<style>.granex-numbers th{text-align:left;font-weight:normal;padding:1px 8px 1px 0;"
            "color:#444}.granex-numbers td{padding:1px 0;font-variant-numeric:tabular-nums}"
            ".granex-numbers .note{font-size:11px;color:#777}</style>")


def warnings_html(lines: Iterable[str]) -> str:
    """The warnings, one per line (nothing when there are none)."""
    items = "".join(f"<li>{html.escape(w)}</li>" for w in lines)
    if not items:
        return '<div class="granex-warnings" style="color:#2a6f2a">no warnings</div>'
    return (f'<div class="granex-warnings" style="color:#8a4b00"><b>warnings</b>'
            f'<ul style="margin:2px 0 0 16px;padding:0">{items}</ul></div>')


def error_line(exc: BaseException) -> str:
    """One line for a bad input: granex's error text and its hint, never a traceback."""
    if isinstance(exc, InputFileError):
        text = f"{exc} ({exc.hint})" if exc.hint else str(exc)
    elif isinstance(exc, FileNotFoundError) and exc.filename:
        text = f"no such file: {exc.filename!r}"
    elif isinstance(exc, KeyError):
        text = f"unknown name {exc.args[0]!r}" if exc.args else "unknown name"
    else:
        text = str(exc) or type(exc).__name__
    return "error: " + " ".join(text.split())


def status_html(text: str, kind: str = "info") -> str:
    """The status line: ``kind`` "busy", "error" or "info"."""
    color = {"busy": "#1f5fa8", "error": "#b00020"}.get(kind, "#444")
    return (f'<div class="granex-status" data-kind="{kind}" style="color:{color};'
            f'font-weight:{"bold" if kind == "error" else "normal"}">{html.escape(text)}</div>')
