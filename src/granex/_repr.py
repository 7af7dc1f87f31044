"""Short ``repr`` for result dataclasses: the headline numbers, never a whole array.

A result's ``repr`` shows what identifies it (law, verdict, the fitted values, sizes); arrays
appear as their shape. ``.report()`` (where a class has one) gives the detail. In Jupyter a
result shows :func:`result_html` (its ``_repr_html_``), and its ``.plot()`` draws with
:mod:`granex.plots` through :func:`draw`.
"""

from __future__ import annotations

import html
import importlib
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["short_repr", "brief", "result_html", "value_rows", "draw", "VALUE_HEADER"]


def brief(value: Any) -> str:
    """One value in a short repr: floats to 4 digits, arrays as ``array(shape=...)``."""
    if isinstance(value, np.ndarray):
        if value.ndim == 0:
            return brief(value.item())
        return f"array(shape={value.shape})"
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.4g}"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k!r}: {brief(v)}" for k, v in value.items()) + "}"
    if isinstance(value, tuple) and len(value) <= 8:
        return "(" + ", ".join(brief(v) for v in value) + ("," if len(value) == 1 else "") + ")"
    return repr(value)


def short_repr(obj: Any, **fields: Any) -> str:
    """``ClassName(key=value, ...)`` with each value through :func:`brief`."""
    return f"{type(obj).__name__}(" + ", ".join(f"{k}={brief(v)}" for k, v in fields.items()) + ")"


#: a row of :func:`result_html`: cells, each a number (4 digits), a string (escaped) or None
Row = Sequence[Any]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.4g}"
    return html.escape(str(value))


def result_html(title: str, header: Sequence[str], rows: Iterable[Row],
               notes: Iterable[str] = ()) -> str:
    """The one ``_repr_html_`` of granex results: a compact table (numbers to 4 significant
    digits, the same as :func:`brief`), its title as caption, and notes (warnings, the law's
    formula) below it; every text is HTML-escaped."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_cell(c)}</td>" for c in row) + "</tr>"
                   for row in rows)
    foot = "".join(f"<li>{html.escape(str(n))}</li>" for n in notes)
    return (f'<div class="granex-result"><table><caption>{html.escape(title)}</caption>'
            f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
            + (f'<ul style="margin-top:0.3em">{foot}</ul>' if foot else "") + "</div>")


#: the header of a table of values with errors (:func:`value_rows`)
VALUE_HEADER = ("quantity", "value", "± error", "unit")


def value_rows(scalars: Mapping[str, tuple[float, str, str]]) -> list[Row]:
    """Rows (name, value, error, unit) of a scalar mapping name -> (value, unit, meaning)
    whose errors are the entries ``NAME_stderr`` (as :meth:`AnalysisSummary.scalars`)."""
    return [(name, value, scalars.get(f"{name}_stderr", (None,))[0], unit)
            for name, (value, unit, _) in scalars.items() if not name.endswith("_stderr")]


def draw(function: str, *args: Any, **kwargs: Any) -> Any:
    """Call ``granex.plots.FUNCTION``: the one way a result's ``.plot()`` reaches the figures.

    plots sits above the core (DESIGN.md: the core never imports it), so it is imported by
    name when a figure is asked for; ``import granex`` pulls in neither it nor matplotlib.
    """
    return getattr(importlib.import_module("granex.plots"), function)(*args, **kwargs)
