"""Cross-checks of an analysis: each failed one is an :class:`~granex.errors.AnalysisWarning`.

Every message names the problem, the numbers, and what to do. :func:`cross_checks` only
builds the warnings; :func:`granex.analysis.summarize` returns them in ``summary.warnings``
and emits them with :func:`warnings.warn`.

The checks
----------
- D <= 0 from the structure factor (``D_nonpositive``).
- D from the structure factor and D from the spectrum (``pi^2 K``, K the 1/f^2 amplitude)
  differ by more than 3 standard errors of their difference (``D_mismatch``): each carries
  its whole error, and the share both see, the realised jumps' (relative variance
  ``1/N_eff``, correlated between the two), is taken out of the difference's:
  ``sigma^2 = s_D^2 + s_spec^2 - 2 D D_spec / N_eff``; where D lies below, D's one-sided
  systematic (a corner too slow to detect reads D low: ``D_systematic_up``) is added.
- The free slope alpha lies more than 3 standard errors from 2 (``alpha``).
- Fewer than :data:`MIN_BAND_POINTS` ordinates in the band (``band_points``).
- The band reaches above a quarter of the resonance, or its narrowest form still departs
  from 1/f^2 (``band_resonance``, ``band_minimum``).
- Fewer than :data:`MIN_JUMPS` jumps (``few_jumps``).
- S(t) curved over the lag window (``curvature``).
- A record that looks scaled wrongly for its unit (``scale``).
- C taken from the paper by default: it is the paper's instrument's (``paper_C``).
- Runs that look filled by interpolation, analysed as gaps (``filled``,
  :mod:`granex.analysis.fills`).
"""

from __future__ import annotations

import math

from granex.errors import AnalysisWarning

__all__ = ["MIN_BAND_POINTS", "MIN_JUMPS", "cross_checks", "warning"]

#: fewest ordinates in the 1/f^2 band before the fit is flagged
MIN_BAND_POINTS = 10
#: fewest jumps before the level is flagged as dominated by their number
MIN_JUMPS = 20


def warning(code: str, message: str) -> AnalysisWarning:
    """An AnalysisWarning whose ``code`` attribute names the check."""
    w = AnalysisWarning(message)
    w.code = code
    return w


def cross_checks(
    *,
    D: float,
    D_stderr: float,
    D_spectrum: float,
    D_spectrum_stderr: float,
    shared_relative_variance: float = 0.0,
    D_systematic_up: float = 0.0,
    alpha: float,
    alpha_stderr: float,
    band: tuple[float, float],
    band_points: int,
    band_limit: str,
    slope_band: tuple[float, float] | None = None,
    resonance: float | None,
    n_jumps: float,
    curvature_z: float,
    lag_range: tuple[float, float],
) -> list[AnalysisWarning]:
    """The failed checks of one analysis (see the module docstring), in a fixed order."""
    out: list[AnalysisWarning] = []
    lo, hi = band
    slo, shi = band if slope_band is None else slope_band
    if not D > 0:
        out.append(warning(
            "D_nonpositive",
            f"D = {D:.3g} rad^2/s <= 0 from the structure factor over lags "
            f"{lag_range[0]:.3g}..{lag_range[1]:.3g} s: S(t) does not grow there (too few jumps, "
            "or a line or the ring-down dominates); use a longer record or give lag_range",
        ))
    else:
        shared = 2.0 * D * D_spectrum * max(shared_relative_variance, 0.0)
        up = D_systematic_up if D < D_spectrum else 0.0
        sig = math.sqrt(max(D_stderr**2 + up**2 + D_spectrum_stderr**2 - shared, 0.0))
        if sig > 0 and abs(D - D_spectrum) > 3.0 * sig:
            out.append(warning(
                "D_mismatch",
                f"D from the structure factor ({D:.4g} +/- {D_stderr:.2g} rad^2/s) and from the "
                f"spectrum (pi^2 K = {D_spectrum:.4g} +/- {D_spectrum_stderr:.2g}) differ by "
                f"{abs(D - D_spectrum) / sig:.1f} sigma"
                + (f" (D's one-sided systematic +{up:.2g} included)" if up > 0 else "")
                + ": one of the windows is not on the walk "
                "(check the spectrum and S(t) plots; give band= or lag_range=)",
            ))
    if alpha_stderr > 0 and abs(alpha - 2.0) > 3.0 * alpha_stderr:
        out.append(warning(
            "alpha",
            f"the spectral slope alpha = {alpha:.3g} +/- {alpha_stderr:.2g} is "
            f"{abs(alpha - 2.0) / alpha_stderr:.1f} sigma from 2 over {slo:.3g}..{shi:.3g} Hz: the "
            "band is not on a 1/f^2 random walk, so the level and tau_x are not; use a longer "
            "record (lower frequencies) or give band=",
        ))
    if band_points < MIN_BAND_POINTS:
        out.append(warning(
            "band_points",
            f"only {band_points} spectral ordinates in the band {lo:.3g}..{hi:.3g} Hz (fewer "
            f"than {MIN_BAND_POINTS}): the slope is not tested; use a longer record",
        ))
    if resonance is not None and hi > resonance / 4.0 * (1 + 1e-9):
        out.append(warning(
            "band_resonance",
            f"the band {lo:.3g}..{hi:.3g} Hz reaches the oscillator's resonance at "
            f"{resonance:.3g} Hz (above a quarter of it): the level is biased up by the "
            "resonance; use a longer record to reach lower frequencies",
        ))
    elif band_limit == "minimum":
        out.append(warning(
            "band_minimum",
            f"no band above {lo:.3g} Hz is consistent with 1/f^2 (the narrowest one, up to "
            f"{hi:.3g} Hz, is used): the record is too short or the spectrum is not a walk's",
        ))
    if not n_jumps >= MIN_JUMPS:
        shown = "an unknown number of" if math.isnan(n_jumps) else f"about {n_jumps:.3g}"
        out.append(warning(
            "few_jumps",
            f"the record holds {shown} jumps (fewer than {MIN_JUMPS}): the level, tau_x and D "
            "are dominated by how many jumps happened to occur; their errors include it, but "
            "a longer record is needed for a measurement",
        ))
    if math.isfinite(curvature_z) and abs(curvature_z) > 3.0:
        out.append(warning(
            "curvature",
            f"S(t) is curved over the lag window {lag_range[0]:.3g}..{lag_range[1]:.3g} s "
            f"(quadratic term at {curvature_z:.1f} sigma): D is biased; the window is not yet "
            "past the noise's correlation, give lag_range= from a look at S(t)",
        ))
    return out
