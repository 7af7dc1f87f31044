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

Layout: :mod:`granex.cli.group` (the group :data:`main`: errors, warnings, SIGTERM),
:mod:`granex.cli.options` (quantities with units, the shared options), and the commands by
what they work on: :mod:`granex.cli.paper_commands` (``reproduce``, ``report``),
:mod:`granex.cli.model_commands` (``simulate``, ``model``, ``dem``) and
:mod:`granex.cli.data_commands` (``analyze``, ``fit``, ``teff``, ``chi``). This module adds the
commands to :data:`main`, the entry point of the ``granex`` script.
"""
# ruff: noqa: F401  (the option types stay importable from granex.cli)

from granex.cli.data_commands import analyze, chi_cmd, fit_cmd, teff
from granex.cli.group import ERROR_EXIT, main
from granex.cli.model_commands import dem_cmd, model_cmd, simulate
from granex.cli.options import ANGLE, FREQ, LENGTH, TIME, UPSILON, Quantity, UpsilonQuantity
from granex.cli.paper_commands import report, reproduce

__all__ = ["main", "ERROR_EXIT"]

for _command in (reproduce, simulate, analyze, fit_cmd, model_cmd, teff, chi_cmd, report,
                 dem_cmd):
    main.add_command(_command)
del _command
