"""Reading measured series and tau tables, writing results: the file edge of granex.

Nothing in the numerical core reads or writes files; this module does, for the ``granex``
command and for users who want the same conventions in Python.

Reading
-------
- :func:`read_series`: a torsion-oscillator series theta(t) from a CSV file (a ``time`` column,
  or ``sample_rate`` given), a ``.npy`` array (``sample_rate`` given), or a netCDF file written
  by :func:`write_netcdf` / ``granex simulate`` (a ``time`` coordinate in seconds). Returns an
  :class:`xarray.DataArray` ``theta(time)`` in rad with ``attrs["sample_rate"]`` in Hz.
- :func:`read_tau_table`: a table of relaxation times with columns ``a_s`` [m] or ``upsilon``
  [m^1/2], ``f_s`` [Hz] (optional), ``tau`` [s] and an optional error column (``tau_err`` [s],
  the standard error of tau, or ``sigma_ln_tau``, the standard error of ln tau).

- :func:`read_compaction_table` (columns ``t`` or ``tap``, ``rho``, optional ``sigma``) and
  :func:`read_diffusion_table` (``a_s`` or ``upsilon``, ``D``, optional ``D_err`` or
  ``sigma_ln_D``); :func:`table_kind` tells the three tables apart by their columns.

All raise :class:`InputFileError` (a :class:`ValueError`, defined in :mod:`granex.errors`)
naming the file, the problem and what to do about it.

Writing
-------
Every writer is atomic: it writes to a temporary name in the destination directory and then
``os.replace`` s it into place, so an interrupted or failed run never leaves a half-written file.
:func:`staged_outputs` extends that to a group of files (all appear, or none), and
:func:`output_directory` to a whole results folder.

Layout: :mod:`granex.io.read` (reading) and :mod:`granex.io.write` (atomic writing); this
package re-exports the public names of both.
"""

from granex.errors import InputFileError
from granex.io.read import (
    ChiTable,
    CompactionTable,
    DiffusionTable,
    TauTable,
    check_input_file,
    read_chi_table,
    read_compaction_table,
    read_diffusion_table,
    read_series,
    read_table,
    read_tau_table,
    table_kind,
)
from granex.io.write import (
    OUTPUT_MARKER,
    OutputDirectory,
    atomic_path,
    check_output_directory,
    check_output_name,
    clean_stale_temporaries,
    netcdf_engine,
    output_directory,
    staged_outputs,
    to_jsonable,
    write_bytes,
    write_csv,
    write_json,
    write_netcdf,
    write_text,
)
from granex.units import ANGLE_UNITS

__all__ = [
    "InputFileError",
    "TauTable",
    "CompactionTable",
    "ChiTable",
    "DiffusionTable",
    "ANGLE_UNITS",
    "read_series",
    "check_input_file",
    "read_tau_table",
    "read_compaction_table",
    "read_chi_table",
    "read_diffusion_table",
    "table_kind",
    "read_table",
    "atomic_path",
    "staged_outputs",
    "output_directory",
    "check_output_directory",
    "check_output_name",
    "OutputDirectory",
    "OUTPUT_MARKER",
    "clean_stale_temporaries",
    "write_bytes",
    "write_text",
    "write_json",
    "write_csv",
    "write_netcdf",
    "netcdf_engine",
    "to_jsonable",
]
