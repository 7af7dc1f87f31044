"""What :func:`granex.analysis.summarize` returns: :class:`AnalysisSummary`.

The record of one blind analysis, with its text report (:meth:`AnalysisSummary.report`) and its
xarray form (:meth:`AnalysisSummary.to_dataset`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from granex._repr import VALUE_HEADER, draw, result_html, value_rows
from granex.analysis.bands import LineSet, Resonance
from granex.analysis.corner import Corner
from granex.analysis.jumps import JumpStatistics
from granex.analysis.powerlaw import NoiseLevel, PowerLawFit, WalkFloorFit
from granex.analysis.spectrum import Spectrum
from granex.analysis.structure import DiffusionResult
from granex.errors import AnalysisWarning

__all__ = ["AnalysisSummary"]


@dataclass(frozen=True, eq=False)
class AnalysisSummary:
    """Everything :func:`summarize` measured. All angles in rad, times in s, frequencies in Hz.

    Attributes
    ----------
    sample_rate : float
        [Hz].
    n_samples : int
    units : str
        Unit of the input series (the results are in rad whatever it was).
    spectrum : Spectrum
        One-sided PSD [rad^2/Hz] with its ordinate statistics.
    fit : PowerLawFit
        The free fit K f^-alpha over ``fit.band`` (lines masked): the slope check, over the
        part of the band where the floor is negligible.
    band : (fmin, fmax)
        Band of the level's fit [Hz].
    walk_fit : WalkFloorFit
        The level's fit ``K2/f^2 + W`` over ``band`` (W held at 0 for the older band rules).
    amplitude, amplitude_stderr : float
        The 1/f^2 law's amplitude ``K2 = f^2 |theta(f)|^2`` [rad^2 Hz^-1 Hz^2 = rad^2/s],
        fitted with the slope held at 2, and its error (spectral and finite-jump terms).
    noise : NoiseLevel
        ``K2 / f_ref^2`` at the reference frequency ``noise.frequency`` [rad^2/Hz]: the level
        used for tau_x; its stderr includes the finite-jump term.
    tau_x, tau_x_stderr : float
        1 / (C |theta(f_ref)|^2) [s] and its error from the level's (C taken as exact).
    C : float
    C_units : str
    calibration : str
        Where C came from: "argument", "jump attribute (rms jump ... rad)" or "paper".
    lags : ndarray, shape (max_lag + 1,)
        [s].
    structure : ndarray, shape (max_lag + 1,)
        S at those lags [rad^2].
    diffusion : DiffusionResult
        D [rad^2/s] over the blind lag window; its stderr is the larger of the batch-means
        error and ``D / sqrt(n_eff)`` (the finite-jump floor no estimator escapes). Where no
        corner is found, ``systematic_up`` is the one-sided (upward) systematic of a corner
        too slow to detect (:attr:`~granex.analysis.DiffusionResult.systematic_up`), and
        D's interval is ``D - stderr .. D + stderr_up``.
    D_spectrum, D_spectrum_stderr : float
        ``pi^2 K2`` [rad^2/s] and its spectral error (the cross-check of D).
    jumps : JumpStatistics
        Estimated number of jumps, N_eff, kurtosis.
    lines : LineSet
        Lines found (or declared by ``shaking_frequency``) and masked.
    resonance : Resonance or None
        The oscillator's resonance, when the spectrum shows one.
    band_limit : str
        What ended the band (:class:`granex.analysis.bands.BandChoice`).
    lag_window_reason : str
        What started the lag window.
    n_missing : int
        NaN samples (gaps) in the input, and samples filled by interpolation made gaps.
    corner : Corner or None
        The Lorentzian corner of a bound probe (:mod:`granex.analysis.corner`), when found.
    warnings : tuple of AnalysisWarning
        The failed cross-checks (:mod:`granex.analysis.checks`), also emitted as warnings.
    """

    sample_rate: float
    n_samples: int
    units: str
    spectrum: Spectrum
    fit: PowerLawFit
    noise: NoiseLevel
    tau_x: float
    tau_x_stderr: float
    C: float
    C_units: str
    lags: NDArray[np.float64]
    structure: NDArray[np.float64]
    diffusion: DiffusionResult
    amplitude: float = float("nan")
    amplitude_stderr: float = float("nan")
    calibration: str = "argument"
    D_spectrum: float = float("nan")
    D_spectrum_stderr: float = float("nan")
    jumps: JumpStatistics | None = None
    lines: LineSet | None = None
    resonance: Resonance | None = None
    band: tuple[float, float] = (float("nan"), float("nan"))
    walk_fit: WalkFloorFit | None = None
    band_limit: str = "given"
    lag_window_reason: str = "given"
    n_missing: int = 0
    corner: Corner | None = None
    warnings: tuple[AnalysisWarning, ...] = ()

    def __repr__(self) -> str:
        return (
            f"AnalysisSummary(n_samples={self.n_samples}, sample_rate={self.sample_rate:g} Hz, "
            f"tau_x={self.tau_x:.4g} +/- {self.tau_x_stderr:.2g} s, "
            f"D={self.diffusion.D:.4g} +/- {self.diffusion.stderr:.2g} rad^2/s, "
            f"alpha={self.fit.alpha:.3g}, n_jumps~{self._n_jumps():.3g}, "
            f"{len(self.warnings)} warning(s))"
        )

    def _repr_html_(self) -> str:
        """The scalars (:meth:`scalars`) with their errors and units, and the warnings."""
        return result_html(
            f"AnalysisSummary: {self.n_samples} samples at {self.sample_rate:g} Hz",
            VALUE_HEADER, value_rows(self.scalars()),
            [f"C: {self.calibration}"] + [f"warning: {w}" for w in self.warnings])

    def plot(self, ax=None):
        """The spectrum with its fitted law and S(tau) with its D
        (:func:`granex.plots.plot_analysis`; ``ax``: two axes); returns (fig, axes)."""
        return draw("plot_analysis", self, ax)

    def _n_jumps(self) -> float:
        return float("nan") if self.jumps is None else self.jumps.n_jumps

    def report(self, warnings: bool = True) -> str:
        """A text summary: what was chosen, what was measured, what failed (``warnings``: one
        ``WARNING: ...`` line per failed cross-check; the CLI prints them on stderr instead)."""
        lines = [
            f"theta: {self.n_samples} samples at {self.sample_rate:g} Hz "
            f"({self.n_samples / self.sample_rate:g} s), input in {self.units}"
            + (f", {self.n_missing} missing (NaN) samples" if self.n_missing else ""),
        ]
        if self.resonance is not None:
            r = self.resonance
            lines.append(f"resonance at {r.frequency:.4g} Hz (width {r.width:.3g} Hz, "
                         f"ring-down {r.ring_down:.3g} s)")
        if self.lines is not None and self.lines.frequencies:
            shown = ", ".join(f"{v:.4g}" for v in self.lines.frequencies[:8])
            more = len(self.lines.frequencies) - 8
            lines.append(f"lines masked at {shown}" + (f" (+{more})" if more > 0 else "")
                         + " Hz")
        lines += [
            self.fit.report() + f"\n  band limited by: {self.band_limit}",
            f"1/f^2 amplitude K2 = f^2 |theta(f)|^2 = {self.amplitude:.5g} +/- "
            f"{self.amplitude_stderr:.2g} rad^2/s",
            f"noise level |theta(f)|^2 at the reference {self.noise.frequency:.4g} Hz = "
            f"{self.noise.value:.5g} +/- {self.noise.stderr:.2g} rad^2/Hz",
            f"tau_x = 1/(C |theta(f)|^2) = {self.tau_x:.5g} +/- {self.tau_x_stderr:.2g} s "
            f"(C = {self.C:.5g} {self.C_units}, {self.calibration})",
            self.diffusion.report() + f"\n  window start: {self.lag_window_reason}",
            f"D from the spectrum, pi^2 K2 = {self.D_spectrum:.5g} +/- "
            f"{self.D_spectrum_stderr:.2g} rad^2/s",
        ]
        if self.corner is not None:
            c = self.corner
            lines.append(f"bound probe: Lorentzian corner at {c.frequency:.4g} Hz (relaxation "
                         f"time {c.relaxation_time:.3g} s): S(t) saturates; the 1/f^2 law is "
                         "read above the corner, D from S(t) = offset + 2 D tau_r "
                         "(1 - exp(-t/tau_r))")
        if self.jumps is not None:
            j = self.jumps
            count = (f"not resolved (3 N_eff = {j.n_jumps:.3g} at the detection limit, not a "
                     "count" if j.count_is_bound else f"about {j.n_jumps:.3g} (N_eff = "
                     f"{j.n_eff:.3g}, kurtosis {j.kurtosis:.3g}, {j.kurtosis_source}")
            lines.append(f"jumps: {count}; increments at {j.lag:.3g} s)")
        lines += [f"WARNING: {w}" for w in self.warnings] if warnings else []
        return "\n".join(lines)

    def scalars(self) -> dict[str, tuple[float, str, str]]:
        """The scalar results, name -> (value, unit, meaning): the one field list of
        :meth:`to_dataset` and of ``analysis.json``
        (:func:`granex.workflows.records.analysis_record`); NaN where a result does not exist
        (no jump statistics)."""
        d = self.diffusion
        j = self.jumps
        nan = float("nan")
        return {
            "alpha": (self.fit.alpha, "1", "spectral exponent of P(f) = K f^-alpha"),
            "alpha_stderr": (self.fit.alpha_stderr, "1", "standard error of alpha"),
            "K": (self.fit.K, "rad^2/Hz Hz^alpha", "level of the power law at 1 Hz"),
            "K_stderr": (self.fit.K_stderr, "rad^2/Hz Hz^alpha", "standard error of K"),
            "amplitude": (self.amplitude, "rad^2/s", "1/f^2 amplitude f^2 |theta(f)|^2"),
            "amplitude_stderr": (self.amplitude_stderr, "rad^2/s", "standard error"),
            "noise_level": (self.noise.value, "rad^2/Hz", "|theta(f)|^2 at noise_frequency"),
            "noise_level_stderr": (self.noise.stderr, "rad^2/Hz", "standard error"),
            "noise_frequency": (self.noise.frequency, "Hz", "reference frequency of the level"),
            "tau_x": (self.tau_x, "s", "relaxation time 1/(C |theta(f)|^2)"),
            "tau_x_stderr": (self.tau_x_stderr, "s", "standard error of tau_x"),
            "C": (self.C, self.C_units, "calibration constant"),
            "D": (d.D, "rad^2/s", "diffusion coefficient, S(t) = offset + 2 D t"),
            "D_stderr": (d.stderr, "rad^2/s", "standard error of D"),
            "D_systematic_up": (d.systematic_up, "rad^2/s",
                                "one-sided (upward only) systematic error of D: a bound probe's "
                                "corner too slow to detect would read D low by up to this"),
            "D_stderr_up": (d.stderr_up, "rad^2/s",
                            "upward error of D: D_stderr and D_systematic_up in quadrature"),
            "D_systematic_relaxation": (
                d.systematic_relaxation if d.systematic_up > 0 else float("nan"), "s",
                "relaxation time of the corner behind D_systematic_up: the fastest bound-probe "
                "corner the corner test misses (NaN where no systematic is stated)"),
            "D_spectrum": (self.D_spectrum, "rad^2/s", "pi^2 times the 1/f^2 amplitude"),
            "D_spectrum_stderr": (self.D_spectrum_stderr, "rad^2/s", "standard error"),
            "offset": (d.offset, "rad^2", "noise floor of the structure factor"),
            "offset_stderr": (d.offset_stderr, "rad^2", "standard error of the offset"),
            "n_jumps": (nan if j is None else j.n_jumps, "1", "estimated number of jumps"),
            "n_eff": (nan if j is None else j.n_eff, "1", "N E[J^2]^2 / E[J^4]"),
        }

    def to_dataset(self) -> Any:
        """The summary as an xarray.Dataset: spectrum and structure factor on their coordinates,
        scalars (:meth:`scalars`) as 0-d variables, every variable with a ``units`` attr."""
        import xarray as xr

        f = self.spectrum.f
        d = self.diffusion
        data_vars = {
            name: ((), float(v), {"units": u, "long_name": ln})
            for name, (v, u, ln) in self.scalars().items()
        }
        data_vars["psd"] = (
            ("frequency",),
            self.spectrum.psd,
            {"units": "rad^2/Hz", "long_name": "one-sided power spectral density"},
        )
        data_vars["psd_fit"] = (
            ("frequency",),
            np.asarray(self.fit(f)),
            {"units": "rad^2/Hz", "long_name": "fitted power law K f^-alpha"},
        )
        data_vars["structure_factor"] = (
            ("lag",),
            self.structure,
            {"units": "rad^2", "long_name": "<(theta(t+lag) - theta(t))^2>"},
        )
        return xr.Dataset(
            data_vars,
            coords={
                "frequency": ("frequency", f, {"units": "Hz"}),
                "lag": ("lag", self.lags, {"units": "s"}),
            },
            attrs={
                "sample_rate": self.sample_rate,
                "sample_rate_units": "Hz",
                "n_samples": self.n_samples,
                "input_units": self.units,
                "psd_method": self.spectrum.method,
                "psd_window": str(self.spectrum.window),
                "psd_nperseg": self.spectrum.nperseg,
                "psd_dof": self.spectrum.dof,
                "fit_band": list(self.fit.band),
                "fit_band_units": "Hz",
                "C_units": self.C_units,
                "calibration": self.calibration,
                "diffusion_lag_range": list(d.lag_range),
                "diffusion_lag_range_units": "s",
                "warnings": "\n".join(str(w) for w in self.warnings),
                # a bound probe's Lorentzian corner, only where one was found
                **({} if self.corner is None else {
                    "corner_frequency": self.corner.frequency,
                    "corner_frequency_units": "Hz",
                    "relaxation_time": self.corner.relaxation_time,
                    "relaxation_time_units": "s"}),
            },
        )
