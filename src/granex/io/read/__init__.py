"""Reading measured series and tau tables (see :mod:`granex.io`).

CSV files as labs write them
----------------------------
- Encoding UTF-8, with or without the byte-order mark spreadsheets write (or UTF-16 with its
  mark, a spreadsheet's "Unicode text"); lines starting with
  ``#`` are comments (a ``# units: name=unit, ...`` comment, as :func:`granex.io.write_csv`
  writes it, states the units of the columns it names); blank lines are skipped.
- Separator: tab, comma, semicolon or runs of blanks, told from the first non-comment line
  (in this order: a tab in it means tab-separated, else a comma, else a semicolon, else
  blanks). Cells may be quoted (``"1.5"``).
- Header: the first non-comment line names the columns, unless it is all numbers: a
  headerless file may hold a single column of angles (``read_series`` with ``sample_rate``).
- Units in the header: ``name [unit]``, ``name (unit)`` or a suffix ``name_unit``
  (``theta [mrad]``, ``theta (urad)``, ``theta_mrad``, ``time [ms]``, ``t [s]``, ``a_s_um``,
  ``tau [ms]``, ``upsilon [m^1/2]``), converted with the tables of :mod:`granex.units`
  (:data:`~granex.units.ANGLE_UNITS`, :data:`~granex.units.TIME_UNITS`,
  :data:`~granex.units.LENGTH_UNITS`, :data:`~granex.units.FREQUENCY_UNITS`). A bracketed
  unit granex does not know is an error, never a silent SI; a suffix that is not a unit is
  part of the name (``tau_true``).
- Missing values: an empty cell, ``nan``, ``NA``, ``N/A``, ``null`` or ``none`` is NaN (a
  dropout); what each reader does with NaN is in its docstring.
- Reading is typed and chunked: the file is parsed a few MiB at a time into float64 arrays
  of the columns used (about 8 bytes per value and row, ~1.05x when the row count is
  estimated from the file size), not into Python objects.
"""

from __future__ import annotations

from granex.io.read.delimited import check_input_file, read_table
from granex.io.read.series import PLAUSIBLE_ANGLE_RMS, read_series
from granex.io.read.tables import (
    ChiTable,
    CompactionTable,
    DiffusionTable,
    TauTable,
    read_chi_table,
    read_compaction_table,
    read_diffusion_table,
    read_tau_table,
    table_kind,
)

__all__ = [
    "PLAUSIBLE_ANGLE_RMS",
    "CompactionTable",
    "ChiTable",
    "DiffusionTable",
    "TauTable",
    "check_input_file",
    "read_compaction_table",
    "read_chi_table",
    "read_diffusion_table",
    "read_series",
    "read_table",
    "read_tau_table",
    "table_kind",
]
