"""What ``granex analyze`` runs: a measured series -> its analysis, written to a folder."""

from __future__ import annotations

import dataclasses
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from granex import analysis, io, plots
from granex._validation import check_memory
from granex.errors import AnalysisWarning, GranexWarning
from granex.units import C_UNITS
from granex.workflows import report as rep
from granex.workflows._support import default_output_dir, replaced_note
from granex.workflows.records import analysis_record

__all__ = ["ANALYZE_BYTES_PER_SAMPLE", "AnalyzeResult", "analyze_file", "analyze_series",
           "check_analyze_footprint", "stated_jump"]

#: peak memory of ``granex analyze`` per sample [bytes], measured with /usr/bin/time
#: (maximum resident set, 2e6 samples at 113 Hz, less that of the 3e4-sample example): 78
#: from .nc and 91 from .csv; rounded up
ANALYZE_BYTES_PER_SAMPLE = 100


def check_analyze_footprint(file: str | os.PathLike) -> None:
    """Refuse a series whose analysis would not fit in memory, before reading it.

    Its samples are estimated from the file: a ``.npy``'s header (exact); a netCDF file's
    size over 8 bytes (a float64 theta, at most); a CSV's size over the mean length of its
    first 64 kB of lines. :data:`ANALYZE_BYTES_PER_SAMPLE` each, against 80 % of the
    available memory (:func:`granex._validation.check_memory`)."""
    path = Path(file)
    try:
        size = path.stat().st_size
        if path.suffix.lower() == ".npy":
            import numpy as np

            n = float(math.prod(np.load(path, mmap_mode="r").shape))
        elif path.suffix.lower() in (".nc", ".nc4", ".h5", ".cdf"):
            n = size / 8
        else:
            with path.open("rb") as fh:
                head = fh.read(65536)
            n = size / max(1.0, len(head) / max(1, head.count(b"\n")))
    except (OSError, ValueError):
        return  # the reader says what is wrong with the file
    check_memory(n * ANALYZE_BYTES_PER_SAMPLE,
                 f"{str(file)!r} holds about {n:.3g} samples; analysing them "
                 f"({ANALYZE_BYTES_PER_SAMPLE} bytes per sample)",
                 "analyse a part of the series (split the file), or use a machine with more "
                 "memory")


@dataclass(frozen=True)
class AnalyzeResult:
    """What :func:`analyze_file` wrote.

    Attributes
    ----------
    summary : granex.analysis.AnalysisSummary
        The analysis.
    record : dict
        The content of ``analysis.json``.
    out : Path
        The output folder.
    read_warnings : tuple of str
        The reader's warnings (e.g. a :class:`~granex.errors.UnitPlausibilityWarning`), also
        in ``record["warnings"]``.
    """

    summary: Any
    record: dict[str, Any]
    out: Path
    read_warnings: tuple[str, ...] = ()
    replaced: tuple[str, ...] = ()

    def text(self) -> str:
        """The lines ``granex analyze`` prints on stdout: the report, how the file was read,
        and what was written (the warnings, ``record["warnings"]``, go to stderr)."""
        lines = [self.summary.report(warnings=False), _input_line(self.record)]
        lines.append(f"wrote {self.out}/analysis.json, analysis.nc, series.png/svg, "
                     f"spectrum.png/svg, structure_factor.png/svg (open {self.out}/report.html)")
        note = replaced_note(self.out, self.replaced)
        if note:
            lines.append(note)
        return "\n".join(lines)


def _input_line(rec: dict[str, Any]) -> str:
    """How the file was read: units and where they came from, missing samples."""
    def how(source: str) -> str:
        return {"assumed": "assumed, the file states none", "argument": "as given"}.get(
            source, f"from the {source}")

    text = f"read: theta in {rec['input_units']} ({how(rec['input_units_source'])})"
    if rec.get("input_time_units") is not None:
        text += f", time in {rec['input_time_units']} ({how(rec['input_time_units_source'])})"
    if rec.get("n_missing"):
        text += (f"; {rec['n_missing']} missing (NaN) samples, {rec['n_gap_samples']} of them "
                 "for missing rows")
    return text


def _calibration_from_jump(jump: float) -> float:
    """:func:`granex.analysis.calibration_from_jump`, refusing a jump whose C is not a finite
    positive number (1e300 rad gives C = 0, 1e-300 rad a division by zero) by name."""
    try:
        C = analysis.calibration_from_jump(jump)
    except (ZeroDivisionError, OverflowError):
        C = math.inf
    if not (math.isfinite(C) and C > 0 and math.isfinite(1.0 / C)):
        raise ValueError(f"jump = {jump!r} rad gives the calibration C = 2 pi^2 f^2 / jump^2 = "
                         f"{C!r} rad^-2 s, which is not a finite positive number: give the rms "
                         "fracture jump, e.g. 0.76mrad")
    return C


def stated_jump(file: str | os.PathLike) -> float | None:
    """The rms jump [rad] a granex CSV states in its header (``# jump: X rad``), else None.

    Only a file whose first line is granex's own (``# granex: ...``, as ``granex simulate``
    and ``scripts/make_examples.py`` write) is read this way; the value is its own
    calibration (``C = 2 pi^2 f_ref^2 / jump^2``). netCDF files carry it as an attribute.
    """
    if Path(file).suffix.lower() not in (".csv", ".txt", ".tsv"):
        return None
    try:
        with open(file, encoding="utf-8-sig") as fh:
            first = fh.readline()
            if not first.startswith("# granex:"):
                return None
            for line in fh:
                if not line.startswith("#"):
                    return None
                key, _, value = line[1:].partition(":")
                if key.strip() == "jump":
                    number, _, unit = value.strip().partition(" ")
                    jump = float(number)
                    if unit.strip() not in ("", "rad") or not (math.isfinite(jump)
                                                               and jump > 0):
                        raise ValueError(f"{file}: the stated jump {value.strip()!r} is not a "
                                         "positive angle in rad")
                    return jump
    except (OSError, UnicodeDecodeError):
        return None
    return None


def _sampling_check(summary: Any, theta: Any) -> Any:
    """A tau_x shorter than the sampling interval cannot be measured: an AnalysisWarning."""
    fs = theta.attrs.get("sample_rate")
    tau = summary.tau_x
    if not (isinstance(fs, (int, float)) and fs > 0 and math.isfinite(tau)) or tau >= 1 / fs:
        return summary
    w = AnalysisWarning(
        f"tau_x = {tau:.3g} s is shorter than the sampling interval 1/f = {1 / fs:.3g} s: a "
        "series sampled this sparsely cannot resolve such a relaxation, so the level gives no "
        "tau_x; check the calibration (--C or --jump, " + summary.calibration + ") and the "
        "sample rate")
    w.code = "sampling"
    return dataclasses.replace(summary, warnings=(*summary.warnings, w))


def analyze_series(file: str | os.PathLike, *, sample_rate: float | None = None,
                   units: str | None = None, column: str | None = None,
                   C: float | None = None, jump: float | None = None,
                   time_column: str | None = None, time_units: str | None = None,
                   band: tuple[float, float] | None = None
                   ) -> tuple[Any, dict[str, Any], Any, list[warnings.WarningMessage]]:
    """What :func:`analyze_file` computes, without writing: (summary, record, theta, notes).

    The arguments are :func:`analyze_file`'s; ``record`` is the content of its
    ``analysis.json``, ``theta`` the series read, ``notes`` the reader's granex warnings
    (re-emitted, and listed in ``record["warnings"]``).
    """
    if C is not None and jump is not None:
        raise ValueError("give C or jump (granex analyze --C or --jump), not both")
    if jump is not None and not jump > 0:
        raise ValueError(f"jump must be > 0, got {jump!r} rad")
    check_analyze_footprint(file)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        theta = io.read_series(file, sample_rate=sample_rate, units=units, column=column,
                               time_column=time_column, time_units=time_units)
    # the reader's granex warnings go into analysis.json (printed on stderr), and re-emitted
    notes = [w for w in caught if issubclass(w.category, GranexWarning)]
    for w in caught:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    kwargs: dict[str, Any] = {} if C is None else {"C": C}
    # a granex CSV states its own calibration in its header: used unless one is given
    stated = stated_jump(file) if C is None and jump is None else None
    given = jump if jump is not None else stated
    if given is not None:  # C in one unit for every run of granex analyze: the paper's (and --C's)
        kwargs = {"C": _calibration_from_jump(given) / C_UNITS["mrad^-2 s"]}
    # the blind pipeline; its warnings are returned (and printed one per line), not raised
    summary = analysis.summarize(theta, warn=False, band=band, **kwargs)
    if jump is not None:
        summary = dataclasses.replace(
            summary, calibration=f"--jump {jump:.4g} rad: C = 2 pi^2 f_ref^2 / jump^2")
    elif stated is not None:
        summary = dataclasses.replace(
            summary, calibration=f"the file's stated jump ('# jump: {stated:.4g} rad' in its "
                                 "header): C = 2 pi^2 f_ref^2 / jump^2")
    summary = _sampling_check(summary, theta)
    # the reader converts to rad: the file's own unit, where the reader records it
    input_units = units or theta.attrs.get("input_units") or theta.attrs.get("file_units")
    record = analysis_record(summary, input_units=input_units or "rad")
    record["source"] = str(file)
    # the units the file was read in (the analysis itself sees rad)
    for key in ("input_units", "input_units_source", "input_time_units",
                "input_time_units_source", "time_origin", "n_missing", "n_gap_samples"):
        record[key] = theta.attrs.get(key)
    record.setdefault("warnings", []).extend(
        {"code": w.category.__name__, "message": str(w.message)} for w in notes)
    return summary, record, theta, notes


def analyze_file(file: str | os.PathLike, *, sample_rate: float | None = None,
                 units: str | None = None, column: str | None = None, C: float | None = None,
                 jump: float | None = None,
                 out: str | os.PathLike | None = None, time_column: str | None = None,
                 time_units: str | None = None,
                 force: bool = False,
                 band: tuple[float, float] | None = None) -> AnalyzeResult:
    """Analyse the series in ``file``: spectrum, noise level, tau_x, structure factor, D.

    Parameters
    ----------
    file : path-like
        A CSV, .npy or netCDF series (:func:`granex.io.read_series`).
    sample_rate : float, optional
        Sample rate [Hz] when the file has no time axis.
    units : str, optional
        Unit of the angles in the file.
    column : str, optional
        The angle column/variable when not ``theta``.
    time_column, time_units : str, optional
        The time column when not ``time``/``t``, and its unit when the header states none.
    C : float, optional
        Calibration of ``1/|theta(f_ref)|^2 = C tau_x`` [mrad^-2 s] at the reference frequency
        f_ref = 1 Hz (default: the file's ``jump`` where a granex file states one, as a netCDF
        attribute or a ``# jump: X rad`` header line of a granex CSV (:func:`stated_jump`),
        else the paper's 2 pi 1500; ``analysis.json`` and the text say which). A tau_x
        shorter than the sampling interval is an AnalysisWarning.
    jump : float, optional
        A known rms fracture jump [rad] instead of ``C``: ``C = 2 pi^2 f_ref^2 / jump^2`` (a
        synthetic series' calibration). Not together with ``C``.
    out : path-like, optional
        Output folder (default: the file's name + ``-analysis``, next to it where that is
        writable and not inside the installed package, else in the working directory;
        :func:`granex.workflows._support.default_output_dir`). Gets ``analysis.json``,
        ``analysis.nc``, ``spectrum.png/svg``, ``structure_factor.png/svg`` and
        ``report.html``.
    force : bool
        Allow an existing non-empty folder that granex did not create (the folder rules are
        :func:`granex.io.check_output_directory`'s).
    band : (fmin, fmax), optional
        The band of the spectral fits [Hz] instead of the blind one (``granex explore``'s
        edited band; :func:`granex.analysis.summarize`'s ``band``).

    Returns
    -------
    AnalyzeResult
        ``record["warnings"]``: the reader's warnings (e.g. a
        :class:`~granex.errors.UnitPlausibilityWarning`) and the analysis' failed
        cross-checks, which ``granex analyze`` prints on stderr.
    """
    out_dir = Path(out) if out else default_output_dir(file, "-analysis")
    io.check_output_directory(out_dir, force=force)
    summary, record, theta, notes = analyze_series(
        file, sample_rate=sample_rate, units=units, column=column, C=C, jump=jump,
        time_column=time_column, time_units=time_units, band=band)
    plots.use_file_backend()
    with io.output_directory(out_dir, force=force, command="analyze") as tmp:
        io.write_json(tmp / "analysis.json", record)
        io.write_netcdf(tmp / "analysis.nc", summary.to_dataset())
        plots.save_figure(plots.plot_analysis_spectrum(summary)[0], tmp / "spectrum")
        plots.save_figure(plots.plot_series(theta)[0], tmp / "series")
        plots.save_figure(plots.plot_analysis_structure(summary)[0], tmp / "structure_factor")
        rep.write_page(tmp, rep.analysis_html(record, rep.read_images(
            tmp, rep.ANALYSIS_FIGURES)))
    return AnalyzeResult(summary=summary, record=record, out=out_dir,
                         read_warnings=tuple(str(w.message) for w in notes),
                         replaced=tuple(tmp.replaced))
