"""What ``granex teff`` and ``granex chi`` run: an oscillator's measured susceptibility table.

Two lab tasks on files, with :mod:`granex.instrument` doing the physics:

- :func:`effective_temperature_file`: a theta(t) record and a chi table -> the FDT effective
  temperature ``k_B T_eff(f) = pi f S1 / (2 |Im chi|)`` (``granex teff``).
- :func:`susceptibility_file`: a table of chi (or tan phi) over the drive frequency or the
  shaking amplitude -> the Zener loss-peak fit, tau and Delta with errors, and tau point by
  point when the bare oscillator is given (``granex chi``).

The tables are read by :func:`granex.io.read_chi_table` (the columns and their units there).
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from granex import instrument, io, plots
from granex.errors import GranexWarning, InputFileError
from granex.io import ChiTable, read_chi_table  # noqa: F401  (importable from here too)

__all__ = [
    "ChiTable",
    "ChiTableResult",
    "TeffResult",
    "effective_temperature_file",
    "read_chi_table",
    "susceptibility_file",
]

def _caught(fn, *args, **kwargs) -> tuple[Any, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GranexWarning)
        out = fn(*args, **kwargs)
    msgs = []
    for w in caught:
        if issubclass(w.category, GranexWarning):
            msgs.append(f"{w.category.__name__}: {w.message}")
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return out, msgs


@dataclass(frozen=True)
class TeffResult:
    """What :func:`effective_temperature_file` computed (and wrote when ``out`` was given).

    Attributes
    ----------
    teff : granex.instrument.EffectiveTemperature
    record : dict
        The JSON-ready summary.
    warnings : list of str
    out : Path or None
    """

    teff: Any
    record: dict[str, Any]
    warnings: list[str]
    out: Path | None

    def text(self) -> str:
        """The lines ``granex teff`` prints."""
        t = self.teff
        lines = [f"k_B T_eff = {t.value:.4g} +- {t.stderr:.2g} J ({t.kelvin:.4g} K) over "
                 f"[{t.band[0]:.4g}, {t.band[1]:.4g}] Hz, {t.frequency.size} spectral bins; "
                 f"d ln T_eff / d ln f = {t.slope:.3g} +- {t.slope_stderr:.2g}"]
        if t.excluded:
            lines.append("left out of the band: " + "; ".join(t.excluded)
                         + " (give --band to choose it yourself)")
        if self.out is not None:
            lines.append(f"wrote {self.out}/teff.json, teff.csv, teff.png/svg")
        return "\n".join(lines)


def effective_temperature_file(series: str | os.PathLike, chi: str | os.PathLike, *,
                               sample_rate: float | None = None, units: str | None = None,
                               column: str | None = None,
                               band: tuple[float, float] | None = None,
                               exclude: Any = None,
                               out: str | os.PathLike | None = None,
                               force: bool = False) -> TeffResult:
    """T_eff(f) from a theta(t) file and a chi table over frequency.

    Parameters
    ----------
    series : path-like
        The record (:func:`granex.io.read_series`).
    chi : path-like
        A CSV with ``f`` [Hz], ``chi_real`` and ``chi_imag`` [rad/(N m)] (module docstring).
    sample_rate, units, column :
        As for :func:`granex.io.read_series`.
    band : (f_lo, f_hi), optional
        [Hz]; default :func:`granex.instrument.effective_temperature`'s.
    exclude : sequence of float, optional
        Line frequencies [Hz] left out (a drive, the shaking line).
    out : path-like, optional
        Folder for ``teff.json``, ``teff.csv`` (f, T_eff, T_eff_stderr, S1, chi) and the
        figure ``teff`` (:func:`granex.plots.plot_teff`).
    force : bool
        Allow an existing non-empty folder granex did not create
        (:func:`granex.io.check_output_directory`).
    """
    if out is not None:
        io.check_output_directory(out, force=force)
    theta = io.read_series(series, sample_rate=sample_rate, units=units, column=column)
    tab = read_chi_table(chi)
    if tab.variable != "frequency" or tab.chi is None:
        raise InputFileError(f"{str(chi)!r} must give chi over frequency (columns f, "
                             "chi_real, chi_imag)", "a loss-factor table has no |Im chi|")
    teff, msgs = _caught(instrument.effective_temperature, theta, None, (tab.x, tab.chi),
                         band=band, exclude=list(exclude) if exclude else None)
    record = {"source": str(series), "susceptibility": str(chi), "T_eff": teff.value,
              "T_eff_stderr": teff.stderr, "T_eff_kelvin": teff.kelvin, "units": "J",
              "band": list(teff.band), "n_bins": int(teff.frequency.size),
              "slope": teff.slope, "slope_stderr": teff.slope_stderr,
              "excluded_lines": list(exclude) if exclude else [],
              "left_out": list(teff.excluded), "warnings": msgs}
    out_dir = None
    if out is not None:
        out_dir = Path(out)
        with io.output_directory(out_dir, force=force, command="teff") as tmp:
            io.write_json(tmp / "teff.json", record)
            io.write_csv(tmp / "teff.csv", {
                "f": teff.frequency, "T_eff": teff.T_eff, "T_eff_stderr": teff.T_eff_stderr,
                "psd": teff.psd, "chi_real": teff.chi.real, "chi_imag": teff.chi.imag},
                comments={"units": "f [Hz], T_eff [J], psd [rad^2/Hz], chi [rad/(N m)]"})
            plots.use_file_backend()
            plots.save_figure(plots.plot_teff(teff)[0], tmp / "teff")
    return TeffResult(teff=teff, record=record, warnings=msgs, out=out_dir)


@dataclass(frozen=True)
class ChiTableResult:
    """What :func:`susceptibility_file` computed.

    Attributes
    ----------
    fit : granex.instrument.LossPeakFit
    medium : granex.instrument.MediumResponse or None
        tau and k_g point by point (when the bare oscillator was given).
    record : dict
    warnings : list of str
    out : Path or None
    """

    fit: Any
    medium: Any
    record: dict[str, Any]
    warnings: list[str]
    out: Path | None

    def text(self) -> str:
        """The lines ``granex chi`` prints."""
        f = self.fit
        lines = []
        if f.variable == "frequency":
            lines.append(f"loss peak at f_p = {f.peak_frequency:.4g} +- "
                         f"{f.peak_frequency_stderr:.2g} Hz: tau = {f.tau:.4g} +- "
                         f"{f.tau_stderr:.2g} s")
        else:
            lines.append(f"loss peak at a_s = {f.peak_amplitude:.4g} +- "
                         f"{f.peak_amplitude_stderr:.2g} m (f_p = {f.peak_frequency:.4g} Hz): "
                         f"tau there = {f.tau:.4g} +- {f.tau_stderr:.2g} s")
        naive = 1.0 / f.correction - 1.0
        lines.append(f"Delta = k_g/K = {f.delta:.4g} +- {f.delta_stderr:.2g}; peak height "
                     f"{f.height:.4g}; omega_p tau = (1 + Delta)^-1/2 = {f.correction:.4g} "
                     f"(the rule omega_p tau = 1 would be off by {100 * naive:.3g} %)")
        # a chi-square only where the points carry errors; else the residuals' size
        fit_quality = (f"chi2/dof = {f.redchi:.3g}" if f.weighted else
                       f"rms residual {f.rms:.3g} (no errors given: no chi-square)")
        lines.append(f"Zener fit: {f.n_points} points, {fit_quality}")
        if f.inertia:
            lines.append("the scan reaches the resonance: fitted with the probe's inertia "
                         f"(bare resonance {f.params['resonance_frequency']:.4g} Hz)")
        if self.medium is not None:
            tau = self.medium.tau
            ok = np.isfinite(tau) & (tau > 0)
            known = bool(np.any(self.medium.tau_stderr > 0))
            spread = (f"median {np.median(tau[ok]):.4g} s, from {np.min(tau[ok]):.4g} to "
                      f"{np.max(tau[ok]):.4g} s" if ok.any() else "none positive")
            lines.append(f"tau point by point: {tau.size} points, {spread}"
                         + ("" if known else " (no chi errors given: no error bars)")
                         + " (each in chi.json)")
        if self.out is not None:
            lines.append(f"wrote {self.out}/chi.json, loss_peak.png/svg")
        return "\n".join(lines)


def susceptibility_file(table: str | os.PathLike, *, drive_frequency: float | None = None,
                        stiffness: float | None = None, inertia: float = 0.0,
                        damping: float = 0.0, offset: bool = False,
                        out: str | os.PathLike | None = None,
                        force: bool = False) -> ChiTableResult:
    """The Zener loss-peak fit of a measured chi or tan(phi) table.

    Parameters
    ----------
    table : path-like
        CSV (module docstring).
    drive_frequency : float, optional
        f_p [Hz] of an amplitude scan (required for one).
    stiffness, inertia, damping : float, optional
        The bare oscillator's K [N m/rad], I [kg m^2], gamma0 [N m s/rad]: with a chi table,
        tau and k_g of the medium point by point (:func:`granex.instrument.medium_response`).
    offset : bool
        Fit a constant background loss.
    out : path-like, optional
        Folder for ``chi.json`` and the figure ``loss_peak`` (the scan with its Zener fit).
    force : bool
        Allow an existing non-empty folder granex did not create
        (:func:`granex.io.check_output_directory`).
    """
    if out is not None:
        io.check_output_directory(out, force=force)
    tab = read_chi_table(table)
    if tab.variable == "frequency" and drive_frequency is not None:
        raise ValueError(f"{str(table)!r} is scanned over frequency: drive_frequency is only "
                         "for a table scanned over the shaking amplitude a_s")
    fit, msgs = _caught(instrument.fit_loss_peak, tab.x, tab.tan_phi,
                        sigma=tab.tan_phi_stderr, variable=tab.variable,
                        drive_frequency=drive_frequency, offset=offset)
    medium = None
    if stiffness is not None:
        if tab.chi is None:
            raise InputFileError(f"{str(table)!r} gives tan_phi only",
                                 "tau point by point needs chi_real and chi_imag")
        f_p = tab.x if tab.variable == "frequency" else drive_frequency
        medium = instrument.medium_response(f_p, tab.chi, stiffness=stiffness,
                                            inertia=inertia, damping=damping,
                                            chi_stderr=tab.chi_stderr)
    record: dict[str, Any] = {
        "source": str(table), "variable": tab.variable, "columns": tab.columns,
        "params": fit.params, "stderr": fit.stderr, "tau": fit.tau,
        "tau_stderr": fit.tau_stderr, "delta": fit.delta, "delta_stderr": fit.delta_stderr,
        "peak_frequency": fit.peak_frequency, "peak_amplitude": fit.peak_amplitude,
        "correction": fit.correction, "chisqr": fit.chisqr, "redchi": fit.redchi,
        "weighted": fit.weighted, "rms": fit.rms, "inertia": fit.inertia,
        "n_points": fit.n_points, "warnings": msgs}
    if medium is not None:
        record["medium_tau"] = medium.tau.tolist()
        record["medium_tau_stderr"] = medium.tau_stderr.tolist()
        record["medium_stiffness"] = medium.medium_stiffness.tolist()
    if not math.isfinite(fit.redchi):
        record["redchi"] = None
    out_dir = None
    if out is not None:
        out_dir = Path(out)
        with io.output_directory(out_dir, force=force, command="chi") as tmp:
            io.write_json(tmp / "chi.json", record)
            plots.use_file_backend()
            fig, _ = plots.plot_loss_peak(tab.x, tab.tan_phi, sigma=tab.tan_phi_stderr,
                                          fit=fit, variable=tab.variable)
            plots.save_figure(fig, tmp / "loss_peak")
    return ChiTableResult(fit=fit, medium=medium, record=record, warnings=msgs, out=out_dir)
