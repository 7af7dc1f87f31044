"""The ``granex`` command: click commands only, each one parse, one workflow call, print.

The work of each command is a function of :mod:`granex.workflows` (imported when the command
runs, so that ``granex --help`` and usage errors start fast).

Subcommands: ``reproduce`` (the paper end to end), ``simulate``, ``analyze``, ``fit``, ``model``,
``teff`` and ``chi`` (the oscillator's susceptibility), ``report`` and ``sweep`` (from
:mod:`granex.sweep`, imported only when used, so the command works without Dask).
``granex COMMAND --help`` shows each one's options with an example.

Errors (a missing or malformed file, a wrong column, an unknown unit, a parameter outside its
domain) print one line, ``granex: error: WHAT (HINT)``, on stderr and exit with status 2; no
traceback unless ``granex --debug COMMAND ...``. Warnings print one line each,
``granex: warning: WHAT``, without Python's source path. Outputs are written to temporary names and
renamed into place, so a failed command leaves no partial file behind.
"""

from __future__ import annotations

import contextlib
import importlib
import re
import signal
import sys
import threading
import traceback
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import click

from granex import __version__
from granex.errors import FitError, GranexWarning, InputFileError

__all__ = ["main", "ERROR_EXIT"]

#: Exit status of every user-facing error.
ERROR_EXIT = 2

_HELP_HINT = "see 'granex {cmd} --help'"

#: the --force option of the commands that write a results folder
_FORCE = click.option(
    "--force", is_flag=True,
    help="Write into an existing non-empty folder granex did not create (granex adds its "
         "files; a file of yours is never replaced).")


# --------------------------------------------------------------------------- error handling


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _format_error(exc: BaseException, command: str | None) -> str:
    help_hint = _HELP_HINT.format(cmd=command or "").replace("  ", " ")
    hint = ""
    if isinstance(exc, InputFileError):
        msg, hint = str(exc), exc.hint
    elif isinstance(exc, FileNotFoundError):
        name = exc.filename
        msg = f"no such file: {name!r}" if name else str(exc)
        hint = "check the path"
    elif isinstance(exc, IsADirectoryError):
        msg, hint = f"{exc.filename!r} is a directory", "give a file"
    elif isinstance(exc, PermissionError):
        msg, hint = f"permission denied: {exc.filename!r}", "choose a writable location"
    elif isinstance(exc, FileExistsError):
        msg, hint = str(exc), "choose another output path"
    elif isinstance(exc, FitError):
        msg, hint = f"fit failed: {exc}", "check the data, or fix a parameter"
    elif isinstance(exc, KeyError):
        msg = f"unknown name {exc.args[0]!r}" if exc.args else "unknown name"
        hint = help_hint
    elif isinstance(exc, click.ClickException):
        msg = exc.format_message()
        hint = help_hint
    else:  # ValueError, OSError and the like from the core
        msg = str(exc) or type(exc).__name__
        hint = help_hint if isinstance(exc, ValueError) else ""
    text = f"granex: error: {_one_line(msg)}"
    if hint:
        text += f" ({_one_line(hint)})"
    return text


class _GranexGroup(click.Group):
    """A click group that turns errors into one stderr line and exit status 2.

    ``sweep`` is resolved lazily from :mod:`granex.sweep` so that Dask is imported only when a
    sweep is run.
    """

    _LAZY = {"sweep": ("granex.sweep", "sweep_command")}
    #: the one-line help of the lazy commands, so that ``granex --help`` imports none of them
    _LAZY_HELP = {"sweep": "Run the parameter sweep described by the TOML file SPEC on Dask."}

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*super().list_commands(ctx), *self._LAZY})

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        names = self.list_commands(ctx)
        limit = formatter.width - 6 - max(len(n) for n in names)
        rows = []
        for name in names:
            if name in self._LAZY and super().get_command(ctx, name) is None:
                short = click.Command(name, help=self._LAZY_HELP[name]).get_short_help_str(limit)
                rows.append((name, short))
                continue
            cmd = self.get_command(ctx, name)
            if cmd is not None and not cmd.hidden:
                rows.append((name, cmd.get_short_help_str(limit)))
        with formatter.section("Commands"):
            formatter.write_dl(rows)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        cmd = super().get_command(ctx, name)
        if cmd is not None or name not in self._LAZY:
            return cmd
        module, attr = self._LAZY[name]
        try:
            return getattr(importlib.import_module(module), attr)
        except ImportError as exc:
            missing = getattr(exc, "name", None) or str(exc)
            if missing == module:
                return _unavailable(name, f"granex {name} is not available in this version", "")
            return _unavailable(name, f"granex {name} needs {missing!r}, which is not installed",
                                "pip install 'granex[sweep]'")
        except AttributeError:
            return _unavailable(name, f"granex {name} is not available in this version", "")

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             **extra: Any) -> Any:
        argv = list(sys.argv[1:] if args is None else args)
        first = _first_command_index(argv, self)
        debug = "--debug" in argv[:first]
        command = argv[first] if first < len(argv) else None
        try:
            with warnings.catch_warnings(), _exit_cleanly_on_sigterm():
                warnings.showwarning = _show_warning
                rv = super().main(args=argv, prog_name=prog_name or "granex",
                                  complete_var=complete_var, standalone_mode=False, **extra)
        except _Terminated:
            click.echo("granex: terminated (SIGTERM); the output being written was removed",
                       err=True)
            raise
        except click.exceptions.Exit as exc:
            if standalone_mode:
                sys.exit(exc.exit_code)
            return exc.exit_code
        except click.exceptions.Abort:
            click.echo("granex: aborted", err=True)
            if standalone_mode:
                sys.exit(1)
            raise
        except (click.ClickException, ValueError, OSError, KeyError, ArithmeticError,
                RuntimeError, ImportError) as exc:  # ImportError: a missing optional extra
            if debug:
                traceback.print_exc()
            click.echo(_format_error(exc, command), err=True)
            if standalone_mode:
                sys.exit(ERROR_EXIT)
            return ERROR_EXIT
        if standalone_mode:
            sys.exit(rv if isinstance(rv, int) else 0)
        return rv


class _Terminated(SystemExit):
    """SIGTERM as an exception, so that the writers remove their temporaries on the way out."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise _Terminated(128 + signum)


@contextlib.contextmanager
def _exit_cleanly_on_sigterm() -> Iterator[None]:
    """Turn SIGTERM into :class:`_Terminated` (exit status 143) in the main thread.

    Python's default SIGTERM ends the process at once, leaving the hidden temporary of an
    output being written (possibly gigabytes) behind; as an exception it unwinds through
    :func:`granex.io.atomic_path` and :func:`granex.io.output_directory`, which remove it.
    """
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        yield  # not ours to change (a thread, or a host program with its own handler)
        return
    signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _show_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                  file: Any = None, line: str | None = None) -> None:
    """One line per warning on stderr, ``granex: warning: WHAT``: no source path or code.

    granex's own warnings (:class:`granex.errors.GranexWarning`) name the problem and what to
    do; any other (numpy, xarray, ...) keeps its category's name.
    """
    from granex.errors import GranexWarning

    text = _one_line(str(message))
    if not issubclass(category, GranexWarning):
        text = f"{category.__name__}: {text}"
    click.echo(f"granex: warning: {text}", err=True)


def _first_command_index(argv: list[str], group: click.Group) -> int:
    names = set(group.list_commands(None))  # type: ignore[arg-type]
    for i, a in enumerate(argv):
        if a in names:
            return i
    return len(argv)


def _unavailable(name: str, message: str, hint: str) -> click.Command:
    def run(**_: Any) -> None:
        raise InputFileError(message, hint)

    return click.Command(name, callback=run, help=message,
                         context_settings={"ignore_unknown_options": True,
                                           "allow_extra_args": True})


class Quantity(click.ParamType):
    """A number with an optional unit, converted to SI with :func:`granex.units.parse_quantity`."""

    name = "quantity"

    def __init__(self, unit: str) -> None:
        self.unit = unit

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return {"m": "LENGTH", "Hz": "FREQ", "s": "TIME", "rad": "ANGLE"}[self.unit]

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None):
        if isinstance(value, float):
            return value
        from granex.units import parse_quantity  # lazy: numpy, not needed by --help

        try:
            return parse_quantity(value, self.unit, name=param.opts[0] if param else None)
        except ValueError as exc:
            self.fail(str(exc), param, ctx)


LENGTH, FREQ, TIME, ANGLE = Quantity("m"), Quantity("Hz"), Quantity("s"), Quantity("rad")

_UPSILON_RE = re.compile(
    r"^\s*(?P<num>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*"
    r"(?:(?P<prefix>[a-zA-Z\u00b5\u03bc]?)m\s*\^\s*(?:\(?1/2\)?|0?\.5))?\s*$")


class UpsilonQuantity(click.ParamType):
    """Upsilon = sqrt(a_s) [m^1/2]: a number, optionally with ``m^1/2`` or a prefixed root unit.

    ``"0.5e-3"``, ``"0.5e-3 m^1/2"``, ``"5e-4m^0.5"`` and ``"0.5 mm^1/2"`` (= 0.5 sqrt(1e-3 m))
    are the same kind of value; the prefix is any length prefix of
    :func:`granex.units.parse_quantity` (``um``, ``mm``, ...).
    """

    name = "upsilon"

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return "UPSILON"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None):
        if isinstance(value, float):
            return value
        match = _UPSILON_RE.match(str(value))
        if match is None:
            self.fail(f"{value!r} is not an Upsilon: give a number in m^1/2, e.g. 0.5e-3, "
                      "0.5e-3m^1/2 or 0.5mm^1/2", param, ctx)
        number = float(match["num"])  # the range itself is checked by the workflow
        prefix = match["prefix"] or ""
        if not prefix:
            return number
        from granex.units import parse_quantity  # lazy: numpy, not needed by --help

        try:
            scale = parse_quantity(f"1{prefix}m", "m")
        except ValueError:
            self.fail(f"{value!r}: unknown length prefix {prefix!r} in {prefix}m^1/2", param, ctx)
        return number * scale**0.5


UPSILON = UpsilonQuantity()


def _csv_list(kind: Quantity):
    """Parse a comma-separated list of quantities."""

    def callback(ctx: click.Context, param: click.Parameter, value: Any):
        if value is None:
            return None
        items = []
        for chunk in value if isinstance(value, (tuple, list)) else [value]:
            for part in str(chunk).split(","):
                if part.strip():
                    items.append(kind.convert(part.strip(), param, ctx))
        return tuple(items)

    return callback


# --------------------------------------------------------------------------- material


def _material_options(f):
    opts = [
        click.option("--material", "material_file", type=click.Path(dir_okay=False),
                     help="TOML material file ([material] table); flags override it."),
        click.option("--a0", type=LENGTH, help="Elastic threshold a0, e.g. 18.8nm."),
        click.option("--theta-el", type=ANGLE, help="Elementary rotation, e.g. 0.05mrad."),
        click.option("--theta-f", type=ANGLE, help="Fracture threshold, e.g. 1mrad."),
        click.option("--n-fluctuations", "n", type=float,
                     help="Fluctuations per cycle n (default: the material's)."),
        click.option("--parent", type=click.Choice(["gaussian", "stretched_exponential",
                                                    "laplace", "student_t"]),
                     help="Parent distribution of the fluctuations."),
        click.option("--beta", type=float, help="Shape of the stretched-exponential parent."),
        click.option("--nu", type=float, help="Degrees of freedom of the Student-t parent."),
        click.option("--coupling", type=click.Choice(["fixed", "walk", "rate"]),
                     help="n fixed (the paper's formula), n = N(a_s) walk steps, or "
                          "n = rate/f_s (fluctuations at a fixed rate in time)."),
        click.option("--rate", type=FREQ,
                     help="Fluctuations per second for --coupling rate, e.g. 2kHz."),
    ]
    for opt in reversed(opts):
        f = opt(f)
    return f


_MATERIAL_FLAGS = ("a0", "theta_el", "theta_f", "n", "parent", "beta", "nu", "coupling",
                   "rate")


def _material_flags(kw: dict[str, Any]) -> tuple[dict[str, Any], str | None]:
    """Pop the material flags from ``kw``: (the flags given, the material file or None)."""
    flags = {k: kw.pop(k) for k in _MATERIAL_FLAGS if kw.get(k) is not None}
    for k in _MATERIAL_FLAGS:
        kw.pop(k, None)
    return flags, kw.pop("material_file", None)


def _input_file(path: str) -> str:
    """``path`` if it is an existing file: checked before a workflow is imported (numpy, scipy,
    xarray: seconds), so that a mistyped name is refused at once."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(2, "No such file or directory", path)
    if p.is_dir():
        raise IsADirectoryError(21, "Is a directory", path)
    return path


def _workflow(name: str) -> Any:
    """The module ``granex.workflows.NAME``.

    Imported when a command runs, not when the CLI starts: the workflows load numpy, scipy,
    xarray and the core (seconds), which ``granex --help`` and usage errors do not need.
    """
    return importlib.import_module(f"granex.workflows.{name}")


# --------------------------------------------------------------------------- the group


@click.group(cls=_GranexGroup, context_settings={"help_option_names": ["-h", "--help"],
                                                 "max_content_width": 100,
                                                 "show_default": True})
@click.version_option(__version__, prog_name="granex")
@click.option("--debug", is_flag=True, help="Show the full traceback on errors.")
def main(debug: bool) -> None:
    """granex: the extreme-event model of glassy relaxation in vibrated granular media.

    \b
    Start with the paper reproduced end to end:
      granex reproduce --out granex-results
    """


# --------------------------------------------------------------------------- reproduce


@main.command()
@click.option("--out", "out", default="granex-results", show_default=True,
              type=click.Path(file_okay=False), help="Results directory.")
@click.option("--quick", is_flag=True, help="Fewer, shorter series (about half the CPU time).")
@click.option("--seed", default=20030101, show_default=True, type=click.IntRange(min=0),
              help="Root seed of the synthetic experiment.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@_FORCE
def reproduce(out: str, quick: bool, seed: int, no_progress: bool, force: bool) -> None:
    """Reproduce the paper end to end: figures, data, summary.json and report.html in OUT.

    \b
    Example:
      granex reproduce --out granex-results
      granex reproduce --quick --out /tmp/quick --seed 1
    """
    wf = _workflow("reproduce")
    result = wf.reproduce(out, quick=quick, seed=seed,
                          progress=not no_progress and sys.stderr.isatty(), force=force)
    click.echo(wf.summary_text(result.summary))
    click.echo(f"wrote {len(result.files)} files to {out}/ (open {out}/report.html)")
    if result.replaced:
        click.echo(f"replaced {len(result.replaced)} file(s) of the previous granex output in "
                   f"{out}/: " + ", ".join(result.replaced))


# --------------------------------------------------------------------------- simulate


@main.command()
@click.option("--amplitude", "-a", type=LENGTH, help="Shaking amplitude a_s, e.g. 1um.")
@click.option("--frequency", "-f", type=FREQ, help="Shaking frequency f_s, e.g. 113Hz.")
@click.option("--duration", "-d", type=TIME, help="Duration, e.g. 10min.")
@click.option("--sample-rate", type=FREQ,
              help="Samples per second (default: once per cycle, stroboscopic).")
@click.option("--jump", type=ANGLE, help="rms angle jump at a fracture, e.g. 1mrad.")
@click.option("--sensor-noise", type=ANGLE, help="rms white sensor noise, e.g. 0.01mrad.")
@click.option("--seed", type=int, help="Random seed (same seed, same series).")
@click.option("--method", type=click.Choice(["event", "cycle"]), default="event",
              show_default=True, help="Event-driven fast path or per-cycle reference.")
@_material_options
@click.option("--output", "-o", required=True, type=click.Path(dir_okay=False),
              help="Output file: .nc (netCDF, all metadata) or .csv.")
def simulate(output: str, **kw: Any) -> None:
    """Simulate a torsion-oscillator series theta(t) for one shaking condition.

    Unit strings are accepted (20um, 113Hz, 10min, 1mrad). The material is the default one
    unless --material FILE.toml or flags change it.

    \b
    Example:
      granex simulate -a 0.6um -f 113Hz -d 10min --seed 1 -o series.nc
      granex simulate --material my_material.toml -o series.csv
    """
    material, file = _material_flags(kw)
    method = kw.pop("method")
    # refused before the simulator is imported (seconds); the workflow checks the same with
    # a material file, whose [shaking] table may give them
    if file is None:
        for key in ("amplitude", "frequency", "duration"):
            if kw.get(key) is None:
                raise click.UsageError(f"missing --{key} (or a [shaking] {key} in the "
                                       "material file)")
    else:
        _input_file(file)
    if Path(output).suffix.lower() not in (".nc", ".csv"):
        raise click.BadParameter(f"{output!r} must end in .nc or .csv", param_hint="--output")
    click.echo(_workflow("simulate_file").simulate_file(output, material, file=file,
                                                        shaking=kw, method=method))


# --------------------------------------------------------------------------- analyze


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--sample-rate", type=FREQ, help="Sample rate when FILE has no time axis.")
@click.option("--units", help="Unit of the angles in FILE: rad, mrad, urad, nrad or deg "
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
    analysis.nc, report.html, spectrum.png/svg and structure_factor.png/svg.

    \b
    Example:
      granex analyze series.nc
      granex analyze theta.csv --sample-rate 113Hz --units mrad --out results/
      granex analyze example_series.csv --jump 0.76mrad
    """
    if C is not None and jump is not None:
        raise click.UsageError("give --C or --jump, not both")
    if jump is not None and not jump > 0:
        raise click.BadParameter(f"must be > 0, got {jump!r} rad", param_hint="--jump")
    _input_file(file)
    with warnings.catch_warnings():  # the result's text prints granex's warnings, one line each
        warnings.simplefilter("ignore", GranexWarning)
        result = _workflow("analyze").analyze_file(file, sample_rate=sample_rate, units=units,
                                                   column=column, C=C, jump=jump, out=out,
                                                   time_column=time_column,
                                                   time_units=time_units, force=force)
    click.echo(result.text())


# --------------------------------------------------------------------------- fit


@main.command(name="fit")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--laws", default=None,
              help="Comma-separated laws to compare (granex.laws.LAWS); default by table: "
                   "vft,vft_p,arrhenius,sqrt_vft (tau), kww,knight_log (compaction), "
                   "diffusion (D).")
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
    with the fitted laws; collapse vs Upsilon and vs Gamma). A best law that does not fit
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
    _input_file(file)
    wf = _workflow("fit_table")
    names = None
    if laws is not None:
        try:
            names = wf.check_law_names(s.strip() for s in laws.split(",") if s.strip())
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--laws") from exc
    with warnings.catch_warnings():  # the result's text prints granex's warnings, one line each
        warnings.simplefilter("ignore", GranexWarning)
        result = wf.fit_table(file, names, fit_kappa=fit_kappa, out=out, tau_column=tau_column,
                              error_column=error_column, force=force)
    click.echo(result.text())


# --------------------------------------------------------------------------- model


@main.command(name="model")
@_material_options
@click.option("--frequency", "-f", "frequencies", multiple=True, callback=_csv_list(FREQ),
              help="Forcing frequencies (repeat or comma-separate), default 30,60,113Hz.")
@click.option("--upsilon-range", nargs=2, type=UPSILON,
              help="Upsilon range LOW HIGH [m^1/2], e.g. 0.3e-3 2.5e-3 or 0.3e-3m^1/2 "
                   "2.5e-3m^1/2 (default: from half Upsilon0 to 1.2 x the Gamma = 1 limit).")
@click.option("--points", default=200, show_default=True, type=click.IntRange(3, 100000),
              help="Grid points.")
@click.option("--out", "out", default="granex-model", show_default=True,
              type=click.Path(file_okay=False), help="Output directory.")
@_FORCE
def model_cmd(frequencies: tuple[float, ...] | None, upsilon_range: tuple[float, float] | None,
              points: int, out: str, force: bool, **kw: Any) -> None:
    """The model's tau_x(Upsilon) for a material: regimes, exact vs asymptotic methods.

    Writes model_curves.csv (one row per Upsilon and frequency), model.json (material, the
    paper-form (A, B, Upsilon0) and the regime boundaries) and figures.

    \b
    Example:
      granex model
      granex model --parent stretched_exponential --beta 0.95 -f 113Hz --out model-se/
    """
    material, file = _material_flags(kw)
    m = _workflow("materials").build_model(material, file=file)
    wf = _workflow("model_curves")
    rec = wf.write_model(m, out, frequencies, upsilon_range, points, force=force)
    click.echo(wf.model_text(rec, out))


# --------------------------------------------------------------------------- instrument


def _echo_warnings(messages: Sequence[str]) -> None:
    for msg in messages:
        click.echo(f"granex: warning: {_one_line(msg)}", err=True)


@main.command()
@click.argument("series", type=click.Path(dir_okay=False))
@click.option("--chi", "chi", required=True, type=click.Path(dir_okay=False),
              help="CSV table of the susceptibility: f [Hz], chi_real, chi_imag [rad/(N m)].")
@click.option("--sample-rate", type=FREQ, help="Sample rate when SERIES has no time axis.")
@click.option("--units", type=click.Choice(["rad", "mrad", "urad", "deg"]),
              help="Unit of the angles in SERIES (default rad, or the file's units attribute).")
@click.option("--column", help="Name of the angle column/variable when not 'theta'.")
@click.option("--band", nargs=2, type=FREQ, help="Frequency band, e.g. --band 0.5Hz 20Hz.")
@click.option("--exclude", "exclude", multiple=True, callback=_csv_list(FREQ),
              help="Line frequencies left out (a drive, the shaking line), e.g. 0.2Hz,113Hz.")
@click.option("--out", "out", type=click.Path(file_okay=False),
              help="Output directory for teff.json and teff.csv (default: print only).")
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
    result = _workflow("susceptibility").effective_temperature_file(
        series, chi, sample_rate=sample_rate, units=units, column=column,
        band=band or None, exclude=exclude or None, out=out, force=force)
    _echo_warnings(result.warnings)
    click.echo(result.text())


@main.command(name="chi")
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
              help="Output directory for chi.json (default: print only).")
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
    result = _workflow("susceptibility").susceptibility_file(
        table, drive_frequency=drive_frequency, stiffness=stiffness, inertia=inertia,
        damping=damping, offset=offset, out=out, force=force)
    _echo_warnings(result.warnings)
    click.echo(result.text())


# --------------------------------------------------------------------------- report


@main.command()
@click.argument("directory", type=click.Path(file_okay=False))
def report(directory: str) -> None:
    """Rebuild DIRECTORY/report.html from a results folder (summary.json and figures).

    \b
    Example:
      granex report granex-results
    """
    click.echo(f"wrote {_workflow('report').write_report(directory)}")


# --------------------------------------------------------------------------- dem


@main.command(name="dem")
@click.option("--amplitude", "-a", "a_s", type=LENGTH, required=True,
              help="Shaking amplitude a_s, e.g. 300nm.")
@click.option("--frequency", "-f", "f_s", type=FREQ, required=True,
              help="Shaking frequency, e.g. 800Hz.")
@click.option("--cycles", "n_cycles", type=click.IntRange(1), default=100, show_default=True,
              help="Measured shaking cycles.")
@click.option("--grains", "n_grains", type=click.IntRange(20), default=150, show_default=True,
              help="Number of grains.")
@click.option("--width", type=float, default=12.0, show_default=True,
              help="Box width in grain diameters.")
@click.option("--diameter", "grain_diameter", type=LENGTH, help="Grain diameter (1mm).")
@click.option("--frame", type=click.Choice(["lab", "container"]), default="lab",
              show_default=True, help="Probe pivot fixed in the lab or moving with the cell.")
@click.option("--samples-per-cycle", type=click.IntRange(4), default=32, show_default=True)
@click.option("--bed-seed", type=int, default=1, show_default=True, help="Seed of the bed.")
@click.option("--seed", type=int, help="Seed of the run.")
@click.option("--allow-fluid", is_flag=True, help="Allow Gamma >= 1.")
@click.option("--output", "-o", required=True, type=click.Path(dir_okay=False),
              help="Output file (.nc): theta(t), the floor force, every parameter.")
def dem_cmd(output: str, seed: int | None, **kw: Any) -> None:
    """Shake a grain-level bed (LAMMPS, the 'dem' extra) and record the probe's angle.

    Under MPI (mpiexec -n K granex dem ...) the bed is split over K ranks; rank 0 writes.

    
    Example:
      granex dem -a 300nm -f 800Hz --cycles 200 --seed 1 -o dem.nc
    """
    params = {k: v for k, v in kw.items() if v is not None}
    line = _workflow("dem").dem_file(output, params, seed=seed)
    if line is not None:  # None on MPI ranks other than 0
        click.echo(line)


if __name__ == "__main__":  # pragma: no cover
    main()
