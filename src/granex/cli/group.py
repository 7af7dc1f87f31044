"""The ``granex`` group :data:`main`: errors, warnings and SIGTERM for every command.

An error prints one line, ``granex: error: WHAT (HINT)``, on stderr and exits with status
:data:`ERROR_EXIT` (no traceback unless ``granex --debug``); a warning prints one line,
``granex: warning: WHAT``; SIGTERM unwinds through the writers, which remove their temporaries.
The commands are click's documented lazy subcommands (:data:`COMMANDS`): each one's module is
imported when the command runs, with its workflow, so that ``granex --help`` imports none.
"""

from __future__ import annotations

import contextlib
import importlib
import signal
import sys
import threading
import traceback
import warnings
from collections.abc import Iterator, Sequence
from typing import Any

import click

from granex import __version__
from granex.errors import (
    WRITE_STOPPERS,
    FitError,
    GranexWarning,
    InputFileError,
    os_error_text,
)

__all__ = ["COMMANDS", "ERROR_EXIT", "main"]


#: Exit status of every user-facing error.
ERROR_EXIT = 2

_HELP_HINT = "see 'granex {cmd} --help'"


# --------------------------------------------------------------------------- error handling


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def echo_warnings(messages: Sequence[str | dict[str, Any]],
                  caught: Sequence[warnings.WarningMessage] = ()) -> None:
    """Print the warnings of a command's result (its JSON's ``warnings``: messages, or records
    with a ``message``) as ``granex: warning: WHAT`` on stderr: the one warning channel. Of
    the warnings ``caught`` while the workflow ran, those the list lacks are printed too."""
    texts = [_one_line(w["message"] if isinstance(w, dict) else w) for w in messages]
    for text in texts:
        click.echo(f"granex: warning: {text}", err=True)
    for w in caught:
        if not any(_one_line(str(w.message)) in text for text in texts):
            _show_warning(w.message, w.category, w.filename, w.lineno)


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
    elif isinstance(exc, OSError) and exc.errno is not None:  # a full disk, say: in words
        msg = os_error_text(exc, "writing" if exc.errno in WRITE_STOPPERS else "reading")
    else:  # ValueError and the like from the core
        msg = str(exc) or type(exc).__name__
        hint = help_hint if isinstance(exc, ValueError) else ""
    text = f"granex: error: {_one_line(msg)}"
    if hint:
        text += f" ({_one_line(hint)})"
    return text


#: Every command: ``module:attribute`` of its click command (imported when the command runs),
#: and its one-line help for ``granex --help`` (tests/test_cli.py checks that it is the
#: command's own).
COMMANDS: dict[str, tuple[str, str]] = {
    "analyze": ("granex.cli.data_commands:analyze",
                "Analyse a measured series: spectrum, noise level, tau_x, structure factor, D."),
    "chi": ("granex.cli.data_commands:chi_cmd",
            "Loss-peak (Zener) fit of a measured susceptibility or tan(phi) table."),
    "dem": ("granex.cli.model_commands:dem_cmd",
            "Shake a grain-level bed (LAMMPS, the 'dem' extra) and record the probe's angle."),
    "explore": ("granex.explore.command:explore_command",
                "Explore the model and a record interactively in a browser (the 'explore' extra)."),
    "fit": ("granex.cli.data_commands:fit_cmd",
            "Fit and compare laws on a table: tau (with the Upsilon-vs-Gamma collapse), rho, "
            "or D."),
    "model": ("granex.cli.model_commands:model_cmd",
              "The model's tau_x(Upsilon) for a material: regimes, exact vs asymptotic methods."),
    "report": ("granex.cli.paper_commands:report",
               "Rebuild DIRECTORY/report.html from a results folder (summary.json and figures), or "
               "STORE/report/report.html of a sweep store."),
    "reproduce": ("granex.cli.paper_commands:reproduce",
                  "Reproduce the paper end to end: figures, data, summary.json and report.html "
                  "in OUT."),
    "simulate": ("granex.cli.model_commands:simulate",
                 "Simulate a torsion-oscillator series theta(t) for one shaking condition."),
    "sweep": ("granex.sweep:sweep_command",
              "Run the parameter sweep described by the TOML file SPEC on Dask."),
    "teff": ("granex.cli.data_commands:teff",
             "FDT effective temperature k_B T_eff(f) = pi f S1 / (2 |Im chi|) of a record."),
}


class _GranexGroup(click.Group):
    """Click's lazy-loading group (its documentation's ``LazyGroup``) over :data:`COMMANDS`,
    turning errors into one stderr line and exit status 2.

    A command's module, with its workflow (numpy, scipy, xarray: seconds) or Dask, is imported
    when the command is invoked; ``granex --help`` shows the one-line helps of the table.
    """

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*super().list_commands(ctx), *COMMANDS})

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        names = self.list_commands(ctx)
        limit = formatter.width - 6 - max(len(n) for n in names)
        rows = [(name, click.Command(name, help=COMMANDS[name][1]).get_short_help_str(limit))
                for name in names]
        with formatter.section("Commands"):
            formatter.write_dl(rows)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name not in COMMANDS:
            return super().get_command(ctx, name)
        module, attr = COMMANDS[name][0].split(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except ImportError as exc:
            missing = getattr(exc, "name", None) or str(exc)
            if missing == module:
                return _unavailable(name, f"granex {name} is not available in this version", "")
            return _unavailable(name, f"granex {name} needs {missing!r}, which is not installed",
                                "pip install 'granex[sweep]'" if name == "sweep" else "")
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
