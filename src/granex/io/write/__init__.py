"""Atomic writing of results: files, groups of files and whole folders (see :mod:`granex.io`).

Layout, one concept per module (this package re-exports the public names of all):

- :mod:`granex.io.write.temporaries`: :func:`atomic_path`, :func:`staged_outputs` and
  :func:`clean_stale_temporaries` (a temporary next to the destination, renamed into place;
  the temporaries of killed writers removed);
- :mod:`granex.io.write.folders`: :func:`output_directory`, :func:`check_output_directory`,
  :class:`OutputDirectory` and :data:`OUTPUT_MARKER` (results folders, all or nothing);
- :mod:`granex.io.write.files`: :func:`write_bytes`, :func:`write_text`, :func:`write_json`,
  :func:`write_csv`, :func:`write_netcdf`, :func:`netcdf_engine` and :func:`to_jsonable`;
- :mod:`granex.io.write.timing`: :data:`TIMING_FIELDS`, the wall-clock fields of the outputs
  (the only ones two runs of the same seed write differently);
- private helpers: ``_registry`` (the record of each process's temporaries) and ``_commit``
  (the commit journal of a results folder, and finishing an interrupted commit).
"""

from granex.io.write.files import (
    netcdf_engine,
    to_jsonable,
    write_bytes,
    write_csv,
    write_json,
    write_netcdf,
    write_text,
)
from granex.io.write.folders import (
    OUTPUT_MARKER,
    OutputDirectory,
    check_output_directory,
    check_output_name,
    output_directory,
)
from granex.io.write.temporaries import atomic_path, clean_stale_temporaries, staged_outputs
from granex.io.write.timing import TIMING_FIELDS

__all__ = [
    "OUTPUT_MARKER",
    "TIMING_FIELDS",
    "OutputDirectory",
    "atomic_path",
    "check_output_directory",
    "check_output_name",
    "clean_stale_temporaries",
    "netcdf_engine",
    "output_directory",
    "staged_outputs",
    "to_jsonable",
    "write_bytes",
    "write_csv",
    "write_json",
    "write_netcdf",
    "write_text",
]
