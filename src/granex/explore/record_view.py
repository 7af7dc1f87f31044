"""The record view's numbers and curves: ``granex analyze``'s own analysis (no bokeh here).

:func:`record_view` runs :func:`granex.workflows.analyze.analyze_series`, the computation of
``granex analyze``, with the page's band and calibration, and arranges its summary for the
plots; :func:`export` writes the same folder (``analysis.json`` and the rest) with
:func:`granex.workflows.analyze.analyze_file`; :func:`save_upload` puts a file sent by the
browser (base64) where the reader can open it, under its own name (its suffix says its format).
"""

from __future__ import annotations

import base64
import binascii
import math
import os
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from granex.errors import InputFileError
from granex.units import PAPER_C
from granex.workflows.analyze import AnalyzeResult, analyze_file, analyze_series

__all__ = ["CALIBRATIONS", "C_UNIT", "EXAMPLE", "RecordView", "calibration_arguments",
           "example_path", "export", "record_view", "save_upload"]

#: The C box's choices -> what each one means (the first is ``granex analyze``'s default).
CALIBRATIONS: dict[str, str] = {
    "analyze": "as granex analyze (file's jump, else paper)",
    "paper": f"the paper's, 2 pi 1500 = {PAPER_C:.5g} mrad^-2 s",
    "jump": "from a jump: 2 pi^2 f_ref^2 / jump^2",
    "value": "your value [mrad^-2 s]",
}
#: The unit of C in the page (and of ``granex analyze --C``).
C_UNIT = "mrad^-2 s"
#: The shipped example record (``granex analyze``'s example).
EXAMPLE = "example_series.csv"


def example_path() -> Path:
    """The shipped example record's path (src/granex/data/example_series.csv)."""
    return Path(str(resources.files("granex") / "data" / EXAMPLE))


@dataclass(frozen=True)
class RecordView:
    """What the record view shows: the analysis and its curves (SI units: rad, s, Hz).

    ``record`` is the content of ``analysis.json``; ``spectrum``: f [Hz], PSD [rad^2/Hz];
    ``fit_line``: the free fit K f^-alpha over its band; ``structure``: lags [s], S [rad^2];
    ``diffusion_line``: offset + 2 D t over the lag window; ``warnings``: one line each.
    """

    summary: Any
    record: dict[str, Any]
    spectrum: dict[str, np.ndarray]
    fit_line: dict[str, np.ndarray]
    structure: dict[str, np.ndarray]
    diffusion_line: dict[str, np.ndarray]
    warnings: tuple[str, ...]

    @property
    def tau_x(self) -> float:
        """tau_x [s], as ``granex analyze`` reports it."""
        return float(self.summary.tau_x)


def calibration_arguments(choice: str, jump: float | None = None, C: float | None = None
                          ) -> dict[str, float]:
    """``analyze_series``'s ``C``/``jump`` for the C box's ``choice`` (:data:`CALIBRATIONS`).

    ``jump`` [rad] for "jump", ``C`` [mrad^-2 s] for "value"; a missing or non-positive value
    is a ValueError naming it.
    """
    if choice not in CALIBRATIONS:
        raise ValueError(f"calibration must be one of {', '.join(CALIBRATIONS)}, got {choice!r}")
    if choice == "analyze":
        return {}
    if choice == "paper":
        return {"C": PAPER_C}
    if choice == "jump":
        if jump is None or not (math.isfinite(jump) and jump > 0):
            raise ValueError(f"jump must be a finite angle > 0 mrad, got {jump!r}")
        return {"jump": jump}
    if C is None or not (math.isfinite(C) and C > 0):
        raise ValueError(f"C must be a finite number > 0 mrad^-2 s, got {C!r}")
    return {"C": C}


def _analysis_kwargs(sample_rate: float | None, units: str | None,
                     band: tuple[float, float] | None, calibration: dict[str, float]
                     ) -> dict[str, Any]:
    if band is not None:
        lo, hi = (float(band[0]), float(band[1]))
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise ValueError(f"band must satisfy 0 < fmin < fmax [Hz], got ({lo:g}, {hi:g})")
        band = (lo, hi)
    return {"sample_rate": sample_rate, "units": units or None, "band": band, **calibration}


def record_view(path: str | os.PathLike, *, sample_rate: float | None = None,
                units: str | None = None, band: tuple[float, float] | None = None,
                calibration: dict[str, float] | None = None) -> RecordView:
    """Analyse the record at ``path`` as ``granex analyze`` does, with an optional ``band``
    [Hz] and calibration (:func:`calibration_arguments`), and arrange it for the page."""
    kwargs = _analysis_kwargs(sample_rate, units, band, calibration or {})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the reader's warnings are in the record's list
        summary, record, _, _ = analyze_series(path, **kwargs)
    spec = summary.spectrum
    lo, hi = summary.fit.band
    f_fit = np.geomspace(lo, hi, 50)
    d = summary.diffusion
    t0, t1 = d.lag_range
    t = np.linspace(t0, t1, 50)
    return RecordView(
        summary=summary, record=record,
        spectrum={"f": np.asarray(spec.f[1:]), "psd": np.asarray(spec.psd[1:])},
        fit_line={"f": f_fit, "psd": summary.fit.K * f_fit ** -summary.fit.alpha},
        structure={"lag": np.asarray(summary.lags[1:]),
                   "S": np.asarray(summary.structure[1:])},
        diffusion_line={"lag": t, "S": d.offset + 2.0 * d.D * t},
        warnings=tuple(" ".join(str(w["message"]).split()) for w in record["warnings"]),
    )


def export(path: str | os.PathLike, out: str | os.PathLike, *,
           sample_rate: float | None = None, units: str | None = None,
           band: tuple[float, float] | None = None,
           calibration: dict[str, float] | None = None) -> AnalyzeResult:
    """Write ``granex analyze``'s folder (``analysis.json``, ``analysis.nc``, figures,
    ``report.html``) for the analysis :func:`record_view` shows, into ``out`` (the folder
    rules of :func:`granex.io.check_output_directory`: never over a folder granex did not
    write)."""
    kwargs = _analysis_kwargs(sample_rate, units, band, calibration or {})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return analyze_file(path, out=out, **kwargs)


def save_upload(filename: str, content: str, directory: str | os.PathLike) -> Path:
    """Decode the browser's base64 ``content`` into ``directory``/``filename`` (its base name:
    the suffix tells the reader the format); an empty or undecodable upload is an
    InputFileError."""
    name = Path(filename.replace("\\", "/")).name
    if not name or name in (".", ".."):
        raise InputFileError(f"the uploaded file has no usable name ({filename!r})",
                             "rename it, e.g. theta.csv")
    try:
        data = base64.b64decode(content, validate=True)
    except (binascii.Error, ValueError) as exc:
        raise InputFileError(f"the upload of {name!r} could not be decoded ({exc})",
                             "load the file again") from exc
    if not data:
        raise InputFileError(f"{name!r} is empty", "give a CSV, .npy or netCDF series")
    target = Path(directory) / name
    target.write_bytes(data)
    return target

