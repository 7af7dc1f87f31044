"""The commands that read measured data: ``granex analyze``, ``fit``, ``teff`` and ``chi``."""

from __future__ import annotations

import warnings

import click

from granex.cli.group import echo_warnings
from granex.cli.options import _FORCE, ANGLE, FREQ, _csv_list
from granex.units import ANGLE_UNITS
from granex.workflows import analyze as analyze_workflow
from granex.workflows import fit_table as fit_workflow
from granex.workflows import susceptibility as susceptibility_workflow

__all__ = ["analyze", "chi_cmd", "fit_cmd", "teff"]


# --------------------------------------------------------------------------- analyze


@click.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--sample-rate", type=FREQ, help="Sample rate when FILE has no time axis.")
@click.option("--units", help=f"Unit of the angles in FILE: {', '.join(ANGLE_UNITS)} "
                               "(default: the unit FILE states, e.g. a header 'theta [mrad]' "
                               "or a netCDF units attribute; else rad, and analysis.json says "
                               "it was assumed).")
@click.option("--column", help="Name of the angle column/variable when not 'theta'.")
@click.option("--time-column", help="Name of the time column when not 'time' or 't'.")
@click.option("--time-units", help="Unit of the time column when its header states none "
                                    "(default s): s, ms, us, ns, min, h, d.")
@click.option("--C", "C", type=float,
              help="Calibration C of 1/|theta(f)|^2 = C tau_x at f = 1 Hz, in mrad^-2 s "
                   "(default: a granex file's jump attribute, else the paper's 2 pi 1500).")
@click.option("--jump", type=ANGLE,
              help="Calibrate C from a known rms fracture jump instead (synthetic series: "
                   "C = 2 pi^2 f^2 / jump^2 at f = 1 Hz), e.g. 0.76mrad.")
@click.option("--out", "out", type=click.Path(file_okay=False),
              help="Output directory (default: FILE's name + '-analysis', next to FILE where "
                   "that is writable and not inside the installed package, else in the "
                   "working directory).")
@_FORCE
def analyze(file: str, sample_rate: float | None, units: str | None, column: str | None,
            time_column: str | None, time_units: str | None, C: float | None,
            jump: float | None, out: str | None, force: bool) -> None:
    """Analyse a measured series: spectrum, noise level, tau_x, structure factor, D.

    FILE is a CSV with a time column (or --sample-rate), a .npy array (with --sample-rate) or a
    netCDF file. CSV: comma, tab, semicolon or blank separated (a spreadsheet's byte-order
    mark is fine), units in the header ('time [ms],theta [mrad]', 'theta (urad)',
    'theta_mrad'), absolute time stamps (epoch seconds) and NaN or empty cells for dropouts;
    a headerless single column of angles with --sample-rate. Writes analysis.json,
    analysis.nc, report.html, series.png/svg, spectrum.png/svg and structure_factor.png/svg.

    \b
    Example:
      granex analyze series.nc
      granex analyze theta.csv --sample-rate 113Hz --units mrad --out results/
      granex analyze example_series.csv --jump 0.76mrad
    """
    with warnings.catch_warnings(record=True) as caught:  # printed with the JSON's list
        warnings.simplefilter("default")
        result = analyze_workflow.analyze_file(file, sample_rate=sample_rate, units=units,
                                               column=column, C=C, jump=jump, out=out,
                                               time_column=time_column, time_units=time_units,
                                               force=force)
    click.echo(result.text())
    echo_warnings(result.record["warnings"], caught)


# --------------------------------------------------------------------------- fit


@click.command(name="fit")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--laws", default=None,
              help="Comma-separated laws to compare (granex.laws.LAWS); default by table: "
                   + ", ".join(f"{','.join(names)} ({kind})"
                               for kind, names in fit_workflow.DEFAULT_LAWS.items()) + ".")
@click.option("--fit-kappa/--no-fit-kappa", default=True, show_default=True,
              help="Collapse: also fit the attempt-time exponent kappa (tau ~ f_s^-kappa; one "
                   "attempt per cycle gives kappa = 1). --no-fit-kappa holds kappa at 0.")
@click.option("--tau-column", help="The relaxation-time column when not 'tau' (or 'tau_x', "
                                    "'tau_noise').")
@click.option("--error-column", help="The error column when not tau_err or sigma_ln_tau "
                                      "('none': fit without error bars).")
@click.option("--out", "out", type=click.Path(file_okay=False),
              help="Output directory (default: FILE's name + '-fit', next to FILE where "
                   "that is writable and not inside the installed package, else in the "
                   "working directory).")
@_FORCE
def fit_cmd(file: str, laws: str | None, fit_kappa: bool, tau_column: str | None,
            error_column: str | None, out: str | None, force: bool) -> None:
    """Fit and compare laws on a table: tau (with the Upsilon-vs-Gamma collapse), rho, or D.

    FILE is a CSV with columns a_s [m] or upsilon [m^1/2], tau [s], optional f_s [Hz] (needed
    for the collapse test, with at least two frequencies) and an optional error column tau_err
    [s] or sigma_ln_tau. Units in the header are converted ('a_s [um]', 'a_s_um', 'tau [ms]',
    'upsilon [m^1/2]'); other columns are ignored, so granex's own synthetic_points.csv
    loads (tau_noise, sigma_ln_tau). Writes fit.json, report.html and figures (tau vs Upsilon
    with the fitted laws; each frequency's best law; the collapse vs Upsilon with its law, and
    vs Gamma). A best law that does not fit
    within the error bars, and parameters at a bound, are printed as warnings.

    A compaction table (columns t or tap, rho, optional sigma: the absolute error of rho) gets
    the compaction laws kww and knight_log compared; a diffusion table (a_s or upsilon, D
    [rad^2/s], optional D_err or sigma_ln_D) the inset's law D = D0 exp(-B/Upsilon).

    With several frequencies the laws are also compared at each frequency on its own
    (frequencies with at least 5 points): with an attempt time of one cycle, tau ~ 1/f_s at
    fixed amplitude, so one law through all frequencies at once mixes curves.

    \b
    Example:
      granex fit tau.csv
      granex fit tau.csv --laws vft,arrhenius --out fits/
      granex fit compaction.csv
    """
    names = None if laws is None else [s.strip() for s in laws.split(",") if s.strip()]
    with warnings.catch_warnings(record=True) as caught:  # printed with the JSON's list
        warnings.simplefilter("default")
        result = fit_workflow.fit_table(file, names, fit_kappa=fit_kappa, out=out,
                                        tau_column=tau_column, error_column=error_column,
                                        force=force)
    click.echo(result.text())
    echo_warnings(result.record.get("warnings", []), caught)


# --------------------------------------------------------------------------- instrument


@click.command()
@click.argument("series", type=click.Path(dir_okay=False))
@click.option("--chi", "chi", required=True, type=click.Path(dir_okay=False),
              help="CSV table of the susceptibility: f [Hz], chi_real, chi_imag [rad/(N m)].")
@click.option("--sample-rate", type=FREQ, help="Sample rate when SERIES has no time axis.")
@click.option("--units", type=click.Choice(list(ANGLE_UNITS)),
              help="Unit of the angles in SERIES (default rad, or the file's units attribute).")
@click.option("--column", help="Name of the angle column/variable when not 'theta'.")
@click.option("--band", nargs=2, type=FREQ, help="Frequency band, e.g. --band 0.5Hz 20Hz.")
@click.option("--exclude", "exclude", multiple=True, callback=_csv_list(FREQ),
              help="Line frequencies left out (a drive, the shaking line), e.g. 0.2Hz,113Hz.")
@click.option("--out", "out", type=click.Path(file_okay=False),
              help="Output directory for teff.json, teff.csv and the figure teff "
                   "(default: print only).")
@_FORCE
def teff(series: str, chi: str, sample_rate: float | None, units: str | None,
         column: str | None, band: tuple[float, float] | None,
         exclude: tuple[float, ...] | None, out: str | None, force: bool) -> None:
    """FDT effective temperature k_B T_eff(f) = pi f S1 / (2 |Im chi|) of a record.

    SERIES is the oscillator's theta(t) (CSV, .npy or netCDF); CHI.csv its measured
    susceptibility over frequency.

    \b
    Example:
      granex teff record.nc --chi chi.csv
      granex teff theta.csv --sample-rate 200Hz --chi chi.csv --band 0.5Hz 20Hz --out teff/
      granex teff driven.nc --chi chi.csv --exclude 0.2Hz
    """
    result = susceptibility_workflow.effective_temperature_file(
        series, chi, sample_rate=sample_rate, units=units, column=column,
        band=band or None, exclude=exclude or None, out=out, force=force)
    echo_warnings(result.warnings)
    click.echo(result.text())


@click.command(name="chi")
@click.argument("table", type=click.Path(dir_okay=False))
@click.option("--drive-frequency", type=FREQ,
              help="Drive frequency f_p of a table scanned over the shaking amplitude a_s.")
@click.option("--stiffness", type=float,
              help="Bare oscillator's spring K [N m/rad]: tau and k_g point by point.")
@click.option("--inertia", type=float, default=0.0, show_default=True,
              help="Bare oscillator's moment of inertia [kg m^2] (with --stiffness).")
@click.option("--damping", type=float, default=0.0, show_default=True,
              help="Bare oscillator's damping [N m s/rad] (with --stiffness).")
@click.option("--offset", is_flag=True, help="Fit a constant background loss too.")
@click.option("--out", "out", type=click.Path(file_okay=False),
              help="Output directory for chi.json and the figure loss_peak (default: print "
                   "only).")
@_FORCE
def chi_cmd(table: str, drive_frequency: float | None, stiffness: float | None,
            inertia: float, damping: float, offset: bool, out: str | None,
            force: bool) -> None:
    """Loss-peak (Zener) fit of a measured susceptibility or tan(phi) table.

    TABLE is a CSV with a scan column (f [Hz] or a_s [m]) and chi_real, chi_imag
    [rad/(N m)] (optionally chi_err) or tan_phi (optionally tan_phi_err). Gives tau and
    Delta = k_g/K with errors, and the (1 + Delta)^-1/2 correction of omega_p tau = 1.

    \b
    Example:
      granex chi chi.csv
      granex chi loss_vs_amplitude.csv --drive-frequency 0.2Hz
      granex chi chi.csv --stiffness 0.05 --inertia 3.2e-6
    """
    result = susceptibility_workflow.susceptibility_file(
        table, drive_frequency=drive_frequency, stiffness=stiffness, inertia=inertia,
        damping=damping, offset=offset, out=out, force=force)
    echo_warnings(result.warnings)
    click.echo(result.text())
