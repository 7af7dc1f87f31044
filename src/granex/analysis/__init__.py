"""Analysis of measured theta(t): noise spectra, structure factor, diffusion, relaxation time.

Angles are in rad inside (``units="mrad"`` converts at the entry), times in s, frequencies in Hz.
Every function takes a 1-D array or an ``xarray.DataArray`` (whose ``units`` attr and uniform
time coordinate are used when ``units`` / ``sample_rate`` are not given).

- :func:`power_spectrum` -> (f, one-sided PSD in rad^2/Hz), or a :class:`Spectrum`
- :func:`fit_power_law` -> :class:`PowerLawFit` (Whittle likelihood, honest errors)
- :func:`noise_level` -> :class:`NoiseLevel` |theta(f)|^2 at one frequency
- :func:`structure_factor` -> S(k), FFT-based and exact to rounding
- :func:`diffusion_coefficient` -> :class:`DiffusionResult` (S = offset + 2 D t)
- :func:`relaxation_time` -> tau_x = 1/(C |theta(f)|^2)
- :func:`summarize` -> :class:`AnalysisSummary` (``.to_dataset()``, ``.report()``): the blind
  pipeline, every window from the data (:mod:`~granex.analysis.bands`), the finite-jump error
  (:mod:`~granex.analysis.jumps`), cross-checks as AnalysisWarnings
  (:mod:`~granex.analysis.checks`)
- :data:`REFERENCE_FREQUENCY` (1 Hz): where the 1/f^2 law gives the level of tau_x;
  :func:`calibration_from_jump`: C = 2 pi^2 f_ref^2 / E[J^2]
"""

from granex.analysis.bands import (
    BandChoice,
    LagWindow,
    LineSet,
    Resonance,
    choose_band,
    choose_lag_window,
    detect_lines,
    detect_resonance,
)
from granex.analysis.checks import cross_checks
from granex.analysis.jumps import JumpStatistics, jump_statistics
from granex.analysis.powerlaw import (
    NoiseLevel,
    PowerLawFit,
    WalkFloorFit,
    fit_power_law,
    fit_walk_floor,
    fixed_slope_amplitude,
    noise_level,
)
from granex.analysis.relaxation import (
    PAPER_C,
    PAPER_JUMP,
    REFERENCE_FREQUENCY,
    calibration_from_jump,
    loss_factor,
    relaxation_time,
)
from granex.analysis.spectrum import Spectrum, ordinate_covariance, power_spectrum
from granex.analysis.structure import DiffusionResult, diffusion_coefficient, structure_factor
from granex.analysis.summary import AnalysisSummary, summarize

__all__ = [
    "PAPER_C",
    "PAPER_JUMP",
    "REFERENCE_FREQUENCY",
    "BandChoice",
    "JumpStatistics",
    "LagWindow",
    "LineSet",
    "Resonance",
    "calibration_from_jump",
    "choose_band",
    "choose_lag_window",
    "cross_checks",
    "detect_lines",
    "detect_resonance",
    "fixed_slope_amplitude",
    "fit_walk_floor",
    "WalkFloorFit",
    "jump_statistics",
    "AnalysisSummary",
    "DiffusionResult",
    "NoiseLevel",
    "PowerLawFit",
    "Spectrum",
    "diffusion_coefficient",
    "fit_power_law",
    "loss_factor",
    "noise_level",
    "ordinate_covariance",
    "power_spectrum",
    "relaxation_time",
    "structure_factor",
    "summarize",
]
