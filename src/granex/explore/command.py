"""The ``granex explore`` command (click; the page is :mod:`granex.explore.app`)."""

from __future__ import annotations

import click

from granex.errors import InputFileError
from granex.explore import DEFAULT_PORT

__all__ = ["explore_command"]


@click.command(name="explore")
@click.argument("record", required=False, type=click.Path(dir_okay=False))
@click.option("--port", type=click.IntRange(1, 65535), default=DEFAULT_PORT,
              help="Port of the local server (on 127.0.0.1).")
@click.option("--no-browser", is_flag=True, help="Do not open a browser; print the address.")
def explore_command(record: str | None, port: int, no_browser: bool) -> None:
    """Explore the model and a record interactively in a browser (the 'explore' extra).

    Opens a local page (bokeh server on 127.0.0.1) with two views. The model: material and
    shaking controls (a_s, f_s or Gamma; the named materials as presets), tau_x(Upsilon) at
    several frequencies against the paper's curve, S_n exact vs Gumbel vs the paper's form,
    the regime map and the effective VFT exponent. The record (RECORD, an uploaded file or
    the shipped example): the spectrum with its band, lines and resonance, S(tau) with its lag
    window, the warnings and tau_x with the calibration C; exports granex analyze's folder.

    \b
    Example:
      granex explore
      granex explore theta.csv --port 5007 --no-browser
    """
    try:
        from granex.explore.app import serve
    except ImportError as exc:
        missing = getattr(exc, "name", None) or str(exc)
        raise InputFileError(f"granex explore needs {missing!r}, which is not installed",
                             "pip install 'granex[explore]'") from exc
    serve(record, port=port, open_browser=not no_browser)
