"""The ``granex`` command: click commands only, each one parse, one workflow call, print.

Subcommands: ``reproduce`` (the paper end to end), ``simulate``, ``analyze``, ``fit``, ``model``,
``teff`` and ``chi`` (the oscillator's susceptibility), ``dem``, ``report`` and ``sweep``
(from :mod:`granex.sweep`, so the other commands work without Dask). Each is a lazy subcommand
of the group :data:`main` (:data:`granex.cli.group.COMMANDS`): its module and its workflow
are imported when it runs, so ``granex --help`` starts fast. ``granex COMMAND --help`` shows
each one's options with an example.

Errors (a missing or malformed file, a wrong column, an unknown unit, a parameter outside its
domain) print one line, ``granex: error: WHAT (HINT)``, on stderr and exit with status 2; no
traceback unless ``granex --debug COMMAND ...``. Warnings print one line each,
``granex: warning: WHAT``, on stderr, without Python's source path. Outputs are written to
temporary names and renamed into place, so a failed command leaves no partial file behind.

Layout: :mod:`granex.cli.group` (the group :data:`main`: the command table, errors, warnings,
SIGTERM), :mod:`granex.cli.options` (quantities with units, the shared options), and the
commands by what they work on: :mod:`granex.cli.paper_commands` (``reproduce``, ``report``),
:mod:`granex.cli.model_commands` (``simulate``, ``model``, ``dem``) and
:mod:`granex.cli.data_commands` (``analyze``, ``fit``, ``teff``, ``chi``).
"""
# ruff: noqa: F401  (the option types stay importable from granex.cli)

from granex.cli.group import ERROR_EXIT, main
from granex.cli.options import ANGLE, FREQ, LENGTH, TIME, UPSILON, Quantity, UpsilonQuantity

__all__ = ["main", "ERROR_EXIT"]
