"""granex's own warning and error classes.

Warnings are raised with :func:`warnings.warn` so that users can filter them by class, e.g.
``warnings.simplefilter("ignore", granex.errors.FluidRegimeWarning)``.
"""

from __future__ import annotations

import errno as _errno

__all__ = [
    "AsymptoticValidityWarning",
    "ConvergenceWarning",
    "DEMWarning",
    "DegenerateFitWarning",
    "FitError",
    "FluidRegimeWarning",
    "GranexWarning",
    "InputFileError",
    "NonRegularLikelihoodWarning",
    "UnstableVerdictWarning",
]


class GranexWarning(UserWarning):
    """Base class of every warning granex emits."""


class FluidRegimeWarning(GranexWarning):
    """Points lie where Gamma > gamma_f: the medium is fluid-like and the model does not hold."""


class AsymptoticValidityWarning(GranexWarning):
    """An asymptotic (Gumbel / exponential-tail) formula is used outside its validity."""


class ConvergenceWarning(GranexWarning):
    """An optimiser stopped without meeting its convergence criteria but returned a result
    (e.g. a profile-likelihood interval end of :func:`granex.fit.fit_law`)."""


class FitError(RuntimeError):
    """A fit did not converge: no numbers are returned dressed as results."""


class NonRegularLikelihoodWarning(GranexWarning):
    """The likelihood is higher at a degenerate edge of the parameter space than at the regular
    local maximum returned (e.g. a GEV shape running to -1 or to very large values on few
    maxima)."""


class UnstableVerdictWarning(GranexWarning):
    """A model comparison's answer changes between independent replicas of the same data
    (e.g. serially correlated residuals make each verdict look more decisive than it is)."""


class DegenerateFitWarning(GranexWarning):
    """A model comparison's lead rests on a degenerate fit (an infinite or undefined error, a
    parameter at a bound or far outside the data, an asymptote the data already passed): the
    verdict is not "decisive" (:data:`granex.fit.VERDICT_RULES`)."""


class InputFileError(ValueError):
    """A file could not be read as granex input.

    ``str(err)`` says what is wrong; ``err.hint`` says what to do about it (may be empty).
    """

    def __init__(self, message: str, hint: str = "") -> None:
        super().__init__(message)
        self.hint = hint


# --- instrument (granex.instrument) -----------------------------------------------------------


class InstrumentWarning(GranexWarning):
    """Base class of the warnings of :mod:`granex.instrument`."""


class LossPeakRangeWarning(InstrumentWarning):
    """A fitted loss peak lies outside the scanned range: its position and Delta are
    extrapolations; extend the scan across the peak."""


class LossPeakFitWarning(InstrumentWarning):
    """The Zener form does not describe a loss-peak scan (reduced chi-square far above 1, or
    residuals large against the peak): tau and Delta are not to be trusted; restrict the scan
    to below the resonance, fit a background (offset), or check the errors."""


class CalibrationRegimeWarning(InstrumentWarning):
    """The reference frequency of a noise calibration is not inside 1/tau << omega << omega_0,
    where 1/S1 = C tau holds: the calibrated C is not a constant there; choose a reference
    frequency well above the loss peak and well below the resonance."""


class NonFlatTemperatureWarning(InstrumentWarning):
    """T_eff(f) from noise and susceptibility varies over the band: the band mean is not a
    temperature; report T_eff(f), or narrow the band to where it is flat."""


class SpectralLineWarning(InstrumentWarning):
    """Narrow lines (a drive, the shaking line) or a resonance narrower than the spectral
    resolution stand out of the noise in the band of an FDT analysis: leave them out
    (``exclude=``) or narrow the band."""


__all__ += ["CalibrationRegimeWarning", "InstrumentWarning", "LossPeakFitWarning",
            "LossPeakRangeWarning", "NonFlatTemperatureWarning", "SpectralLineWarning"]


# --- grain-level simulations (granex.dem) ---------------------------------------------------


class DEMWarning(GranexWarning):
    """A cross-check of a grain-level (LAMMPS) simulation failed: a bed that did not settle, a
    re-settled bed that differs from the first, a drive too close to the bed's own frequency."""


# --- input files and fits (granex.io, granex fit) ---------------------------------------------


class UnitPlausibilityWarning(GranexWarning):
    """The values read look wrong for the unit they were read in (e.g. a torsion oscillator's
    angle with an rms of 0.5 "rad", or of 1e-12 rad after a "mrad" header): the file's unit is
    probably not the one stated or assumed. Say the unit with ``--units`` or in the header."""


class PoorFitWarning(GranexWarning):
    """The best of the fitted laws does not fit the data within their error bars (its
    chi-square p-value is tiny): "best" is only the least bad; the error bars may be too small,
    or none of the laws describes the data."""


class DuplicateRowsWarning(GranexWarning):
    """Points of a fit repeat one another exactly (a row copied in a table, say): each copy
    counts as an independent measurement and shrinks the errors by up to sqrt(2); remove the
    copies, or keep them only if they are repeated measurements that happen to agree."""


class ReportFigureWarning(GranexWarning):
    """A figure of a results folder is not inlined in its ``report.html`` (larger than
    :data:`granex.workflows.report.MAX_FIGURE_BYTES`, or not a PNG): the page leaves it out;
    open the file itself, or rerun the command that wrote the folder."""


__all__ += ["DuplicateRowsWarning", "PoorFitWarning", "ReportFigureWarning",
            "UnitPlausibilityWarning"]


# --- analysis (granex.analysis) ---------------------------------------------------------------


class AnalysisWarning(GranexWarning):
    """A cross-check of a measured series' analysis failed: the number it concerns (a noise
    level, tau_x, D) cannot be trusted as printed. The message names the problem and what to
    do; :func:`granex.analysis.summarize` also returns these in ``summary.warnings``."""


__all__ += ["AnalysisWarning"]


# --- the operating system's refusals, in words -------------------------------------------------

#: errno -> (what happened, what to do): the refusals of a write granex names for the user
#: (instead of the raw ``[Errno N] ...`` text)
_OS_REFUSALS: dict[int, tuple[str, str]] = {
    _errno.ENOSPC: ("no space is left on the device", "free space there, or write elsewhere"),
    _errno.EDQUOT: ("the disk quota is exceeded", "free space in the quota, or write elsewhere"),
    _errno.EFBIG: ("the file would exceed the file-size limit of this process (ulimit -f) or "
                   "of the filesystem", "raise the limit, or write elsewhere"),
    _errno.EROFS: ("the filesystem is read-only", "write elsewhere"),
    _errno.EACCES: ("permission is denied", "choose a writable location"),
    _errno.EPERM: ("the operation is not permitted", "choose a writable location"),
    _errno.ENAMETOOLONG: ("the name is too long for the filesystem", "give a shorter name"),
    _errno.EILSEQ: ("the filesystem does not accept the characters of the name",
                    "give a name in plain characters"),
}

#: the errnos after which another write to the same place fails too (a run stops at once)
WRITE_STOPPERS = frozenset({_errno.ENOSPC, _errno.EDQUOT, _errno.EFBIG, _errno.EROFS,
                            _errno.EACCES, _errno.EPERM})


def os_error_text(exc: OSError, doing: str = "writing") -> str:
    """``doing 'PATH' failed: WHY; WHAT TO DO`` for an operating system's refusal (the raw
    errno text only for an errno without words here)."""
    why, fix = _OS_REFUSALS.get(exc.errno or -1, (exc.strerror or str(exc) or
                                                  type(exc).__name__, "check the path"))
    where = f" {str(exc.filename)!r}" if exc.filename else ""
    return f"{doing}{where} failed: {why}; {fix}"


__all__ += ["WRITE_STOPPERS", "os_error_text"]
