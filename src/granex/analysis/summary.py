"""The blind analysis of a measured theta(t): the input of ``granex analyze``.

:func:`summarize` runs it; what it returns, :class:`AnalysisSummary`, is in
:mod:`granex.analysis.summary_record`. Its band is the blind rule's
(:func:`granex.analysis.bands.choose_band`) or one given.
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any, Literal

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from granex._validation import check_choice, check_scalar
from granex.analysis._input import (
    angle_series_rad,
    is_dataarray,
    resolve_sample_rate,
    resolve_units,
)
from granex.analysis.bands import (
    choose_band,
    choose_lag_window,
    detect_lines,
    detect_resonance,
)
from granex.analysis.checks import cross_checks, warning
from granex.analysis.corner import Corner, detect_corner, detection_limit
from granex.analysis.fills import find_filled
from granex.analysis.jumps import jump_statistics, position_variance
from granex.analysis.powerlaw import (
    NoiseLevel,
    fit_power_law,
    fit_walk_floor,
)
from granex.analysis.relaxation import (
    C_UNITS,
    PAPER_C,
    REFERENCE_FREQUENCY,
    CUnits,
    calibration_from_jump,
    relaxation_time,
)
from granex.analysis.spectrum import Method, power_spectrum
from granex.analysis.structure import (
    DiffusionResult,
    check_max_lag,
    diffusion_coefficient,
    saturation_factor,
    structure_factor,
)
from granex.analysis.summary_record import AnalysisSummary
from granex.errors import AnalysisWarning

__all__ = ["AnalysisSummary", "summarize"]


def _blind_nperseg(x: NDArray[np.float64]) -> int:
    """The largest power of two <= N/16 (>= 256, <= N), halved while the segments without NaN
    would cover less than half of the valid samples."""
    n = x.size
    seg = int(min(n, max(256, 2 ** int(np.floor(np.log2(max(n / 16, 1)))))))
    nan = np.isnan(x)
    if not nan.any():
        return seg
    bad = np.concatenate(([0], np.cumsum(nan)))
    n_valid = n - int(nan.sum())
    while seg > 256:
        starts = np.arange(0, n - seg + 1, seg // 2)
        ok = (bad[starts + seg] - bad[starts]) == 0
        # samples covered by the kept segments (half-overlapping: about seg/2 each)
        if ok.sum() * seg / 2 >= 0.5 * n_valid:
            break
        seg //= 2
    return seg


def _filled_as_gaps(x: NDArray[np.float64]) -> tuple[NDArray[np.bool_], AnalysisWarning] | None:
    """The samples that look filled by interpolation, and the warning that says so."""
    runs = find_filled(x)
    if not runs.runs:
        return None
    return runs.mask, warning(
        "filled",
        f"{runs.n_samples} samples look filled by interpolation, not measured: "
        f"{runs.describe()} of zero differences (or values off the ADC grid) where a "
        "measurement has noise; they are analysed as gaps (NaN). Give the record with NaN in "
        "its gaps (granex skips them), or fills='keep' if those runs were measured",
    )


def _find_corner(x: NDArray[np.float64], fs: float, spectrum: Any
                 ) -> tuple[Corner | None, float]:
    """The Lorentzian corner of a bound probe (:mod:`granex.analysis.corner`), from the
    spectrum and from those of segments N/4 and N/2 long (finer at the lowest bins); the
    most significant. A corner must lie below 10 bins of the spectrum that finds it (the
    bins above it show the 1/f^2 law), else it is no corner (a flat, white spectrum).
    Also the detection limit [Hz], the lowest of the spectra's
    (:func:`~granex.analysis.corner.detection_limit`; NaN where none is defined)."""
    found = []
    spectra = [spectrum]
    for part in (4, 2):
        long_seg = 2 ** int(np.floor(np.log2(max(x.size // part, 16))))
        if long_seg > spectrum.nperseg:
            try:
                spectra.append(power_spectrum(x, fs, nperseg=long_seg, gaps="skip",
                                              full_output=True))
            except ValueError:  # no segment that long without a gap
                pass
    for sp in spectra:
        c = detect_corner(sp)
        if c is not None and c.frequency < 10.0 * sp.df:
            found.append(c)
    limit = float(np.nanmin([detection_limit(sp) for sp in spectra] + [np.inf]))
    best = max(found, key=lambda c: c.likelihood_ratio) if found else None
    return best, limit if np.isfinite(limit) else float("nan")


def _segments_used(x: NDArray[np.float64], spectrum: Any) -> NDArray[np.bool_]:
    """Which of the record's segments (starts 0, step, 2 step, ...) the spectrum averaged:
    those without NaN (:func:`~granex.analysis.spectrum.power_spectrum`, ``gaps="skip"``)."""
    seg = spectrum.nperseg
    starts = np.arange(0, x.size - seg + 1, seg - spectrum.noverlap)
    bad = np.concatenate(([0], np.cumsum(np.isnan(x))))
    return (bad[starts + seg] - bad[starts]) == 0


def _calibration(theta: Any, C: float | None, C_units: str, calibration: str, at: float):
    """(C, C_units, source) of :func:`summarize`."""
    check_choice("calibration", calibration, ("auto", "jump", "paper"))
    check_choice("C_units", C_units, C_UNITS)
    if C is not None:
        return check_scalar("C", C, positive=True), C_units, "argument"
    attrs = theta.attrs if is_dataarray(theta) else {}
    jump = attrs.get("jump")
    if calibration in ("auto", "jump"):
        if isinstance(jump, int | float | np.floating) and float(jump) > 0:
            c = calibration_from_jump(float(jump), at, C_units=C_units)
            return c, C_units, (
                f"jump attribute of the series (rms jump {float(jump):.4g} rad: "
                f"C = 2 pi^2 f_ref^2 / jump^2)"
            )
        if calibration == "jump":
            raise ValueError(
                "calibration='jump' needs a series with a positive 'jump' attribute (rms jump "
                f"[rad], as granex.simulate writes), got {jump!r}"
            )
    c = PAPER_C * C_UNITS["mrad^-2 s"] / C_UNITS[C_units]
    return c, C_units, "paper (2 pi 1500 mrad^-2 s at 1 Hz)"


def _scale_checks(x: NDArray[np.float64], fs: float, units: str) -> list[AnalysisWarning]:
    if not 1e-30 <= fs <= 1e30:
        raise ValueError(
            f"sample_rate {fs:.3g} Hz (a time step of {1 / fs:.3g} s) puts the spectrum's "
            "frequencies and levels beyond the float range (1e-30..1e30 Hz is accepted); "
            "check the time axis (its unit) or sample_rate"
        )
    span = float(np.nanmax(x) - np.nanmin(x))
    if not np.isfinite(span) or span > 1e100:
        raise ValueError(
            f"theta spans {span:.3g} rad: its spectrum and structure factor leave the float "
            f"range; check the units (given or read as {units!r})"
        )
    out = []
    if span > 100.0:
        out.append(warning(
            "scale",
            f"theta spans {span:.3g} rad (input in {units}): a torsion oscillator turns by "
            "mrad; check the units (units='mrad', 'urad', 'deg')",
        ))
    if span < 1e-13:
        out.append(warning(
            "scale",
            f"theta spans only {span:.3g} rad (input in {units}): below any angle sensor's "
            "resolution; check the units",
        ))
    if not 1e-9 <= fs <= 1e12:
        out.append(warning(
            "scale",
            f"the sample rate {fs:.3g} Hz is implausible for a measured record; check the "
            "time axis (units of the time column, or sample_rate)",
        ))
    return out


def summarize(
    theta: ArrayLike,
    sample_rate: float | None = None,
    *,
    units: str | None = None,
    method: Method = "welch",
    nperseg: int | None = None,
    band: tuple[float, float] | Literal["blind"] | None = "blind",
    at: float | None = None,
    C: float | None = None,
    C_units: CUnits = "mrad^-2 s",
    calibration: Literal["auto", "jump", "paper"] = "auto",
    max_lag: int | None = None,
    lag_range: tuple[float, float] | None = None,
    shaking_frequency: float | None = None,
    gaps: Literal["skip", "raise"] = "skip",
    fills: Literal["gaps", "keep"] = "gaps",
    warn: bool = True,
) -> AnalysisSummary:
    """The blind analysis of one record: spectrum, 1/f^2 level, tau_x, structure factor, D.

    Every window is chosen from the data (and metadata a measurement has), never from a
    model: see :mod:`granex.analysis.bands`. In order:

    0. Runs filled by interpolation (held, linear or spline: zero differences where a
       measurement has none, :mod:`granex.analysis.fills`) become NaN gaps, with a warning.
    1. Welch spectrum (Hann, linear detrend), segments the largest power of two <= N/16
       (shorter where NaN gaps would leave less than half the data in whole segments);
       segments that contain NaN are skipped (never interpolated).
    2. Lines: narrow peaks, and the harmonics of ``shaking_frequency``, are masked.
    3. The resonance: the most prominent broad peak, its width and ring-down time.
    4. The band: from the lowest reliable bin up to where a free fit departs from alpha = 2
       (at most a quarter of the resonance, sample_rate/20). While it spans less than a
       factor 3, the segments are doubled (up to N/4) to reach lower frequencies.
    5. The 1/f^2 amplitude ``K2 = f^2 |theta(f)|^2`` (Whittle, slope held at 2) and the free
       fit (the slope check); the level is ``K2 / at^2`` at the reference frequency ``at``
       (default :data:`~granex.analysis.relaxation.REFERENCE_FREQUENCY`, 1 Hz), so tau_x
       depends neither on the band nor on the record's length.
    6. D from S(t) = offset + 2 D t (+ one ``1 - cos`` term per line) over the lag window
       past the ring-down and the lines (valid pairs only across gaps), batch-means error.
    7. Jump statistics from increments past the ring-down (:mod:`granex.analysis.jumps`):
       the finite-jump term ``(1 + v)/N_eff`` is added to the level's relative variance (v
       from the jumps' random places in the tapered segments,
       :func:`~granex.analysis.jumps.position_variance`, over the record: its end
       segments and skipped ones count), and D's error is at least ``D / sqrt(N_eff)``.
       D from the spectrum, ``pi^2 K2``, carries K2's whole error.
    8. A bound probe (its spectrum a Lorentzian ``K2 / (f^2 + f_c^2)``, its S(t)
       saturating: :mod:`granex.analysis.corner`): the corner is found in the lowest bins
       (and in a spectrum of N/4-long segments), the spectrum compensated by
       ``1 + f_c^2/f^2`` before the band, slope and level (whose error takes f_c's), S(t)
       fitted as ``offset + 2 D tau_r (1 - e^{-t/tau_r})`` over a window that ends by
       tau_r (D's error takes tau_r's), and the jumps' increments taken before tau_r/2.
       ``summary.corner`` reports it. Where none is found, a corner too slow for the test
       may still be there (:func:`~granex.analysis.corner.detection_limit`): the lag window
       ends by an eighth of its relaxation time (the jump statistics keep the free walk's
       window), and the bias it would still leave on D is D's one-sided (upward)
       systematic, ``diffusion.systematic_up`` (in the D cross-check where D lies below).
    9. Cross-checks (:mod:`granex.analysis.checks`): each failed one is an AnalysisWarning,
       emitted (``warn=True``) and returned in ``summary.warnings``.

    Parameters
    ----------
    theta : array_like or xarray.DataArray, shape (N,)
        Angle in ``units`` (default: a DataArray's ``units`` attr, which must be an angle unit
        granex knows, else rad); a DataArray's uniform time coordinate gives ``sample_rate``
        when it is None, its ``f_s`` attr the shaking frequency and its ``jump`` attr the
        calibration. Real only; NaN marks missing samples.
    sample_rate : float, optional
        [Hz].
    units : {"rad", "mrad", "urad", "nrad", "deg"}, optional
    method, nperseg
        Passed to :func:`power_spectrum`; ``nperseg`` fixes the segment (no doubling).
    band : (fmin, fmax) or "blind"
        Band of the fits [Hz]: "blind" (default; None is the same) as above, or a given one.
    at : float, optional
        Reference frequency of the level [Hz], 0 < at <= Nyquist; default 1 Hz (any record).
    C, C_units
        Calibration of :func:`relaxation_time`. Default (None): from the series' ``jump``
        attr when ``calibration`` allows it, else the paper's 2 pi 1500 mrad^-2 s.
    calibration : {"auto", "jump", "paper"}
        Where C comes from when ``C`` is None: the ``jump`` attr if present ("auto"), the
        attr or an error ("jump"), the paper's ("paper"). ``summary.calibration`` says which;
        the paper's C taken by default ("auto") is an AnalysisWarning ``paper_C`` (it is
        the paper's instrument's, not the record's).
    max_lag : int, optional
        Structure factor returned for lags 0 .. max_lag [samples]; default
        min(N - 1, max(1000, 1.5 x the window's largest lag)).
    lag_range : (t_min, t_max), optional
        Window of :func:`diffusion_coefficient` [s] instead of the blind one.
    shaking_frequency : float, optional
        f_s [Hz]: its harmonics are masked (and fitted in S) even where not detected.
    gaps : {"skip", "raise"}
        NaN samples are gaps (default) or an error.
    fills : {"gaps", "keep"}
        Runs that look filled by interpolation (held values, straight lines, cubic splines:
        :mod:`granex.analysis.fills`) are made gaps again (default, with ``gaps="skip"``:
        an AnalysisWarning ``filled`` says how many; ``n_missing`` counts them) or kept.
    warn : bool
        Emit the AnalysisWarnings with :func:`warnings.warn` (they are returned either way).

    Returns
    -------
    AnalysisSummary

    Raises
    ------
    ValueError
        Bad input: complex, unknown units, too short, constant, ``at`` above Nyquist, an
        angle scale or sample rate whose results leave the float range.
    """
    fs = resolve_sample_rate(theta, sample_rate)
    u = resolve_units(theta, units)
    check_choice("gaps", gaps, ("skip", "raise"))
    x = angle_series_rad(theta, u, min_length=16, allow_nan=gaps == "skip")
    check_choice("fills", fills, ("gaps", "keep"))
    x, n_missing, found = _record(x, fs, u, fills == "gaps" and gaps == "skip")
    f_ref = _reference_frequency(at, fs)
    shaking_frequency = _shaking_frequency(theta, shaking_frequency)
    c_val, c_units, c_source = _calibration(theta, C, C_units, calibration, f_ref)
    if calibration == "auto" and c_source.startswith("paper"):
        found.append(_paper_c_warning())
    rule = _band_rule(band)
    sp = _spectral(x, fs, method, nperseg, rule, shaking_frequency, n_missing)
    st = _structure(x, fs, sp, lag_range, max_lag)
    jumps = _jumps(x, fs, st.walk_fit, sp.relaxation)
    rel_jump = jumps.relative_variance if np.isfinite(jumps.relative_variance) else 0.0
    var_ln = sp.var_spec + rel_jump * (1.0 + _position_term(x, sp))
    k2, noise = _level(sp.walk.log_amplitude, var_ln, f_ref, fs)
    tau = float(relaxation_time(noise, c_val, C_units=c_units))
    if not (np.isfinite(tau) and tau > 0):
        raise ValueError(
            f"tau_x = {tau!r} s (level {noise.value:.3g} rad^2/Hz, C = {c_val:.3g} {c_units}): "
            "beyond the float range; check the time axis and the units"
        )
    diffusion = _jump_floor(st.diffusion, rel_jump)
    # D from the spectrum is pi^2 K2: K2's whole error (spectral and finite-jump) is its own
    d_spec = float(np.pi**2 * k2)
    d_spec_err = d_spec * float(np.sqrt(var_ln))
    found += cross_checks(
        D=diffusion.D, D_stderr=diffusion.stderr, D_spectrum=d_spec,
        D_spectrum_stderr=d_spec_err, shared_relative_variance=rel_jump,
        D_systematic_up=diffusion.systematic_up,
        alpha=sp.fit.alpha, alpha_stderr=sp.fit.alpha_stderr,
        band=sp.band, band_points=sp.walk.n_points, band_limit=sp.limit,
        slope_band=sp.fit.band,
        resonance=None if sp.resonance is None else sp.resonance.frequency,
        n_jumps=jumps.n_jumps, n_jumps_is_bound=jumps.count_is_bound,
        curvature_z=diffusion.curvature_z,
        lag_range=diffusion.lag_range,
    )
    if warn:
        for w in found:
            warnings.warn(w, stacklevel=2)
    # a series granex's reader converted to rad says the file's own unit (an mrad column)
    read_in = theta.attrs.get("input_units") if is_dataarray(theta) and u == "rad" else None
    return AnalysisSummary(
        sample_rate=fs, n_samples=int(x.size), units=read_in if isinstance(read_in, str) and
        read_in else u, spectrum=sp.spectrum, fit=sp.fit,
        noise=noise, tau_x=tau, tau_x_stderr=tau * float(np.sqrt(var_ln)), C=float(c_val),
        C_units=c_units, lags=np.arange(st.structure.size) / fs, structure=st.structure,
        diffusion=diffusion, amplitude=k2, amplitude_stderr=k2 * float(np.sqrt(var_ln)),
        calibration=c_source, D_spectrum=d_spec, D_spectrum_stderr=d_spec_err, jumps=jumps,
        lines=sp.lines, resonance=sp.resonance, band=(float(sp.band[0]), float(sp.band[1])),
        walk_fit=sp.walk, band_limit=sp.limit, lag_window_reason=st.reason,
        n_missing=n_missing, corner=sp.corner, warnings=tuple(found),
    )


# --------------------------------------------------------------------------- the steps


def _shaking_frequency(theta: ArrayLike, given: float | None) -> float | None:
    """f_s [Hz]: the one given (checked), else a DataArray's ``f_s`` attr, else None."""
    if given is not None:
        return check_scalar("shaking_frequency", given, positive=True)
    fsh = theta.attrs.get("f_s") if is_dataarray(theta) else None
    return float(fsh) if isinstance(fsh, int | float) and fsh > 0 else None


def _jump_floor(diffusion: DiffusionResult, rel_jump: float) -> DiffusionResult:
    """D's error raised to the finite-jump floor ``D sqrt(rel_jump)`` where it is below."""
    if diffusion.D > 0 and rel_jump > 0:
        floor = diffusion.D * float(np.sqrt(rel_jump))
        if floor > diffusion.stderr:
            return dataclasses.replace(diffusion, stderr=floor)
    return diffusion


def _record(x: NDArray[np.float64], fs: float, units: str, fills: bool
            ) -> tuple[NDArray[np.float64], int, list[AnalysisWarning]]:
    """Step 0: filled runs made gaps (``fills``), the NaN count, the scale checks."""
    filled = _filled_as_gaps(x) if fills else None
    if filled is not None:
        x = np.where(filled[0], np.nan, x)
    n_missing = int(np.count_nonzero(np.isnan(x)))
    if n_missing > x.size // 2:
        raise ValueError(f"theta has {n_missing} NaN samples out of {x.size}: too few to analyse")
    found = _scale_checks(x, fs, units)
    if filled is not None:
        found.append(filled[1])
    return x, n_missing, found


def _reference_frequency(at: float | None, fs: float) -> float:
    """The level's frequency: ``at`` (checked against Nyquist) or REFERENCE_FREQUENCY."""
    if at is None:
        return REFERENCE_FREQUENCY
    at = check_scalar("at", at, positive=True)
    if at > fs / 2.0:
        raise ValueError(
            f"at = {at:.6g} Hz lies above the Nyquist frequency {fs / 2.0:.6g} Hz of the record"
        )
    return at


def _paper_c_warning() -> AnalysisWarning:
    return warning(
        "paper_C",
        "tau_x uses the paper's calibration C = 2 pi 1500 mrad^-2 s at 1 Hz (D'Anna et "
        "al.'s instrument, EPL 61, 60 (2003)): C belongs to an instrument (its spring, "
        "probe and medium), so on another one tau_x is off by the ratio of the two C's. "
        "Calibrate your own: fit a loss-peak scan with granex chi (or "
        "instrument.calibrate_C; examples/worked_C.py), which gives C, and pass it (--C, C=); "
        "or pass the rms jump if it is known (--jump)",
    )


def _band_rule(band: Any) -> Any:
    """"blind" or a checked (fmin, fmax)."""
    rule: Any = "blind" if band is None else band
    if isinstance(rule, str):
        check_choice("band", rule, ("blind",))
        return rule
    try:
        rule = tuple(check_scalar("band", b) for b in band)  # (refuses bool, complex)
    except TypeError as exc:
        raise ValueError(f"band must be a pair (fmin, fmax) or a rule name, got {band!r}"
                         ) from exc
    if len(rule) != 2:
        raise ValueError(f"band must be a pair (fmin, fmax) or a rule name, got {band!r}")
    return rule


@dataclasses.dataclass(frozen=True)
class _Spectral:
    """Steps 1-5: the spectrum, its lines and resonance, a bound probe's corner, the bands,
    the free slope fit and the level's fit (``var_spec``: its spectral variance of ln K2,
    with the corner's share)."""

    spectrum: Any
    lines: Any
    resonance: Any
    corner: Corner | None
    band: tuple[float, float]
    limit: str
    fit: Any
    walk: Any
    var_spec: float
    #: the corner test's detection limit [Hz] (NaN: not looked for)
    corner_limit: float = float("nan")

    @property
    def relaxation(self) -> float | None:
        return None if self.corner is None else self.corner.relaxation_time

    @property
    def hidden_relaxation(self) -> float | None:
        """No corner found: the relaxation time [s] of the fastest corner the test misses."""
        if self.corner is not None or not np.isfinite(self.corner_limit):
            return None
        return float(1.0 / (2.0 * np.pi * self.corner_limit))


def _spectral(x: NDArray[np.float64], fs: float, method: Any, nperseg: int | None, rule: Any,
              shaking_frequency: float | None, n_missing: int) -> _Spectral:
    """Steps 1-5 (:func:`summarize`)."""
    seg = nperseg
    if seg is None and rule == "blind" and method == "welch":
        seg = _blind_nperseg(x)
    elif seg is None and method == "welch" and n_missing:
        seg = _blind_nperseg(x)  # a given band's default segment, shortened for gaps
    cap = 2 ** int(np.floor(np.log2(max(x.size // 4, 16))))
    while True:
        spectrum = power_spectrum(x, fs, method, nperseg=seg, gaps="skip", full_output=True)
        lines = detect_lines(spectrum, shaking_frequency)
        resonance = detect_resonance(spectrum, lines.mask)
        limit = "given"
        slope_band = None
        if rule == "blind":
            choice = choose_band(spectrum, lines.mask, resonance)
            fband, limit, slope_band = choice.band, choice.limit, choice.slope_band
        else:
            fband = rule
        if (rule == "blind" and nperseg is None and method == "welch"
                and fband[1] < 3 * fband[0] and 2 * spectrum.nperseg <= cap):
            seg = 2 * spectrum.nperseg
            continue
        break
    corner, limit_fc = None, float("nan")
    if rule == "blind" and method == "welch":
        corner, limit_fc = _find_corner(x, fs, spectrum)
    fitted = spectrum
    if corner is not None:
        # a bound probe: its Lorentzian K2 / (f^2 + f_c^2) compensated to the walk's 1/f^2
        fitted = dataclasses.replace(
            spectrum, psd=spectrum.psd * (1.0 + (corner.frequency / spectrum.f) ** 2))
        choice = choose_band(fitted, lines.mask, resonance)
        fband, limit, slope_band = choice.band, choice.limit, choice.slope_band
    fit = fit_power_law(fitted, band=slope_band or fband, mask=lines.mask)
    # the blind band carries a floor (fitted with the walk); a given band a pure 1/f^2
    walk = fit_walk_floor(fitted, fband, mask=lines.mask, floor=rule == "blind")
    var_spec = walk.log_amplitude_var
    if corner is not None:
        # ln K2 moves with ln f_c by the weighted mean of 2 f_c^2 / (f^2 + f_c^2)
        fb = spectrum.f[walk.bins]
        share = 2.0 * corner.frequency**2 / (fb**2 + corner.frequency**2)
        var_spec += (float(np.sum(walk.weights * share)) * corner.log_stderr) ** 2
    return _Spectral(spectrum=spectrum, lines=lines, resonance=resonance, corner=corner,
                     band=fband, limit=limit, fit=fit, walk=walk, var_spec=var_spec,
                     corner_limit=limit_fc)


@dataclasses.dataclass(frozen=True)
class _Structure:
    """Step 6: S(t) (lags 0 .. max_lag), D over the lag window, what started it."""

    structure: NDArray[np.float64]
    diffusion: Any
    reason: str
    #: the fit over the window of the walk seen (not shortened for a corner the test could
    #: miss): the jump statistics' lags, D and offset
    walk_fit: Any


def _structure(x: NDArray[np.float64], fs: float, sp: _Spectral,
               lag_range: tuple[float, float] | None, max_lag: int | None) -> _Structure:
    """Step 6 (:func:`summarize`)."""
    tau_r = sp.relaxation
    hidden = sp.hidden_relaxation
    if lag_range is None:
        window = choose_lag_window(x.size, fs, sp.resonance, sp.lines.frequencies,
                                   relaxation=tau_r, unseen=hidden)
        lag_window, n_blocks, reason = window.lag_range, window.n_blocks, window.reason
        walk = choose_lag_window(x.size, fs, sp.resonance, sp.lines.frequencies,
                                 relaxation=tau_r)
    else:
        lag_window, n_blocks, reason = lag_range, None, "given"
        walk = None
    if walk is not None and walk.lag_range == lag_window:
        walk = None
    k_win = int(np.floor(max(lag_window[1], 0 if walk is None else walk.lag_range[1]) * fs
                         + 1e-9))
    if max_lag is None:
        k_max = min(x.size - 1, max(1000, int(1.5 * k_win)))
    else:
        k_max = check_max_lag(max_lag, x.size)
    # one structure factor of the whole series: returned, and reused by the D fit
    s = structure_factor(x, max(k_max, min(k_win, x.size - 1)), gaps="pairs")

    def fit_d(relaxation: float | None, lags: tuple[float, float] = lag_window,
              blocks: int | None = n_blocks):
        return diffusion_coefficient(
            x, fs, lags, n_blocks=blocks, line_frequencies=sp.lines.frequencies,
            gaps="pairs", block_lags=4.0, structure=s if s.size > k_win else None,
            relaxation=relaxation,
        )

    diffusion = fit_d(tau_r)
    if tau_r is not None:
        # the relaxation time's error, carried into D
        spread = np.exp(sp.corner.log_stderr)
        d_hi, d_lo = fit_d(tau_r * spread).D, fit_d(tau_r / spread).D
        diffusion = dataclasses.replace(
            diffusion, stderr=float(np.hypot(diffusion.stderr, 0.5 * (d_hi - d_lo))))
    elif hidden is not None and diffusion.D > 0:
        # no corner seen: one too slow for the test would read D low (a one-sided bound)
        low = saturation_factor(diffusion, hidden)
        diffusion = dataclasses.replace(diffusion, systematic_up=diffusion.D * (1.0 / low - 1.0),
                                        systematic_relaxation=hidden)
    walk_fit = diffusion if walk is None else fit_d(None, walk.lag_range, walk.n_blocks)
    return _Structure(structure=s[: k_max + 1], diffusion=diffusion, reason=reason,
                      walk_fit=walk_fit)


def _jumps(x: NDArray[np.float64], fs: float, diffusion: Any, tau_r: float | None):
    """Step 7 (:func:`summarize`): the jump statistics from increments past the ring-down
    (before tau_r / 2 for a bound probe)."""
    t_lo, t_hi = diffusion.lag_range
    if tau_r is not None:
        t_hi = max(t_lo, min(t_hi, 0.5 * tau_r))  # increments of a bound probe: before tau_r
    # the lag that resolves the jumps' fourth cumulant best, offset / (6 D), within the window
    jump_lag = t_lo
    if diffusion.D > 0 and diffusion.offset > 0:
        jump_lag = float(np.clip(diffusion.offset / (6.0 * diffusion.D), t_lo, t_hi))
    d_increments = diffusion.D
    if tau_r is not None:
        # a bound probe's increments over L have the variance 2 D tau_r (1 - e^{-L/tau_r})
        lag_k = max(1, int(round(jump_lag * fs))) / fs
        d_increments = diffusion.D * tau_r * float(-np.expm1(-lag_k / tau_r)) / lag_k
    return jump_statistics(
        x, fs, jump_lag, d_increments, noise_variance=max(diffusion.offset, 0),
        line_frequencies=diffusion.line_frequencies, line_powers=diffusion.line_powers,
        mixture=tau_r is None,
    )


def _position_term(x: NDArray[np.float64], sp: _Spectral) -> float:
    """v of the finite-jump term: each jump's weight in the Welch average depends on where it
    falls in its segments (over the record: its end segments and skipped ones count)."""
    spectrum = sp.spectrum
    taper = scipy.signal.get_window(spectrum.window, spectrum.nperseg) if isinstance(
        spectrum.window, str | tuple) else np.ones(spectrum.nperseg)
    return position_variance(taper, spectrum.nperseg - spectrum.noverlap, sp.walk.bins,
                             sp.walk.weights, detrend=spectrum.detrend,
                             segment_valid=_segments_used(x, spectrum), n_samples=x.size)


def _level(log_k2: float, var_ln: float, f_ref: float, fs: float) -> tuple[float, NoiseLevel]:
    """Step 5's numbers: K2 and the level K2 / f_ref^2 with its error (var_ln of ln K2)."""
    log_level = log_k2 - 2.0 * np.log(f_ref)
    with np.errstate(over="ignore", under="ignore"):
        k2 = float(np.exp(log_k2))
        level_value = float(np.exp(log_level))
    if not (np.isfinite(k2) and k2 > 0 and np.isfinite(level_value) and level_value > 0):
        raise ValueError(
            f"the 1/f^2 amplitude is exp({log_k2:.4g}) rad^2/s at sample_rate {fs:.3g} Hz: "
            "beyond the float range; check the time axis and the units"
        )
    return k2, NoiseLevel(value=level_value, stderr=level_value * float(np.sqrt(var_ln)),
                          frequency=float(f_ref))
