"""Delimited text files as labs write them: the file checks, the layout, the typed chunked parser,
and the columns with their units (see :mod:`granex.io.read`)."""

from __future__ import annotations

import csv
import io as _stdio
import math
import os
import re
import stat
import warnings
from collections import deque
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from granex.errors import InputFileError
from granex.units import UNITS, unit_factor

__all__ = ["check_input_file", "read_table"]

#: cells read as NaN (compared in lower case, blanks stripped)
_NAN_TOKENS = frozenset({"", "nan", "na", "n/a", "null", "none"})
#: the same cells as pandas reads them (exact strings): lower case, upper case, capitalised
_NAN_CELLS = sorted({v for t in _NAN_TOKENS for v in (t, t.upper(), t.capitalize())} | {"NaN"})
#: text parsed per step of the chunked reader [bytes; characters for a UTF-16 file]
_CHUNK_CHARS = 1 << 23
#: most chunks parsed at once (threads: pandas' parser releases the GIL)
_MAX_WORKERS = 4
#: a shorter chunk goes straight to numpy's parser (pandas costs ~1 ms a call)
_PANDAS_MIN_BYTES = 1 << 12


# --------------------------------------------------------------------------- files


def check_input_file(path: str | os.PathLike, *, what: str = "file",
                     name: str = "path") -> Path:
    """``path`` as a Path, once it is known to be an existing regular file (or a link to one).

    The one check of every input granex reads (series, tables, material files, sweep specs):
    a FIFO would block forever and a device such as ``/dev/zero`` would fill the memory, so
    both are refused before anything is read.

    Raises
    ------
    ValueError
        ``path`` is not a str or path-like (``name`` names the argument).
    FileNotFoundError
        No such file.
    granex.errors.InputFileError
        A directory, a FIFO, a device or a socket.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"{name} must be a file path (str or os.PathLike), got "
                         f"{type(path).__name__} {path!r:.40}")
    p = Path(path)
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        raise FileNotFoundError(f"no such file: {str(p)!r}") from None
    except OSError as exc:
        raise InputFileError(f"cannot read {what} {str(p)!r} ({exc.strerror})",
                             "check the path and its permissions") from exc
    if stat.S_ISDIR(mode):
        raise InputFileError(f"{str(p)!r} is a directory, not a file", "give the path of a file")
    if not stat.S_ISREG(mode):
        kind = ("a FIFO (named pipe)" if stat.S_ISFIFO(mode) else
                "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else
                "a socket" if stat.S_ISSOCK(mode) else "of another kind")
        raise InputFileError(f"{what} {str(p)!r} is not a regular file but {kind}",
                             "save the data to a file first and give that")
    return p




def _open_text(p: Path):
    # utf-8-sig: a byte-order mark (as spreadsheets write it) is not part of the first name;
    # a UTF-16 mark (a spreadsheet's "Unicode text") selects UTF-16
    with open(p, "rb") as fh:
        head = fh.read(2)
    utf16 = head in (b"\xff\xfe", b"\xfe\xff")
    return open(p, encoding="utf-16" if utf16 else "utf-8-sig")


def _not_text(p: Path, exc: Exception) -> InputFileError:
    err = InputFileError(f"{str(p)!r} is not a text (CSV) file",
                         "give a CSV file, a .npy array or a netCDF file")
    err.__cause__ = exc
    return err


# --------------------------------------------------------------------------- CSV layout


@dataclass(frozen=True)
class _Layout:
    """What the first lines of a CSV file say: separator, header, units."""

    source: str
    path: Path
    delimiter: str | None       # None: runs of blanks
    raw: tuple[str, ...]        # header cells as written ("" for a headerless file)
    names: tuple[str, ...]      # lower-case names without their bracketed unit
    cased: tuple[str, ...]      # the same, case kept (for unit suffixes)
    units: tuple[str | None, ...]  # bracketed unit text, or a '# units:' comment's, or None
    unit_from: tuple[str, ...]  # "header", "file comment" or ""
    header_line: int            # file line of the header (0 when headerless)
    data_line: int              # file line where the data start
    headerless: bool

    @property
    def ncols(self) -> int:
        return len(self.names)

    def label(self, j: int) -> str:
        return self.raw[j] if not self.headerless else f"column {j + 1}"


def _sniff_delimiter(line: str) -> str | None:
    for d in ("\t", ",", ";"):
        if d in line:
            return d
    return None


def _split(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    return next(csv.reader([line], delimiter=delimiter, skipinitialspace=True))


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def split_name(cell: str) -> tuple[str, str | None]:
    """``"theta [mrad]"`` -> ``("theta", "mrad")``; ``"t (s)"`` -> ``("t", "s")``; the name
    with its blanks joined by ``_``, case kept."""
    text = cell.strip().strip('"').strip()
    unit = None
    if text.endswith("]") and "[" in text:
        i = text.rindex("[")
        text, unit = text[:i], text[i + 1:-1]
    elif text.endswith(")"):
        depth = 0
        for i in range(len(text) - 1, -1, -1):
            depth += {")": 1, "(": -1}.get(text[i], 0)
            if depth == 0:
                break
        if depth == 0 and i > 0:
            text, unit = text[:i], text[i + 1:-1]
    return "_".join(text.split()), (None if unit is None else unit.strip())


def _comment_units(line: str, into: dict[str, str]) -> None:
    body = line.lstrip("#").strip()
    if not body.lower().startswith("units:"):
        return
    for item in body[len("units:"):].split(","):
        if "=" in item:
            key, value = item.split("=", 1)
            into[split_name(key)[0].lower()] = value.strip()


def inspect_layout(p: Path) -> _Layout:
    """Read the comments and the first line of a CSV file."""
    src = str(p)
    comment_units: dict[str, str] = {}
    lineno = 0
    first = None
    try:
        with _open_text(p) as fh:
            for line in fh:
                lineno += 1
                stripped = line.strip()
                if not stripped:
                    continue
                if stripped.startswith("#"):
                    _comment_units(stripped, comment_units)
                    continue
                first = stripped
                break
    except UnicodeDecodeError as exc:
        raise _not_text(p, exc) from exc
    if first is None:
        raise InputFileError(f"{src!r} holds no data", "the file is empty or only comments")
    delimiter = _sniff_delimiter(first)
    cells = _split(first.split("#", 1)[0] if delimiter is None else first, delimiter)
    numeric = [_is_number(c) or c.strip().lower() in _NAN_TOKENS for c in cells]
    if all(numeric) and any(_is_number(c) for c in cells):
        n = len(cells)
        return _Layout(src, p, delimiter, ("",) * n, ("",) * n, ("",) * n, (None,) * n,
                       ("",) * n, 0, lineno, True)
    if delimiter is None:  # "t [s]  theta [mrad]": a bracketed unit belongs to the name before
        merged: list[str] = []
        for c in cells:
            if merged and c[:1] in "[(" and c[-1:] in "])":
                merged[-1] += " " + c
            else:
                merged.append(c)
        cells = merged
    raw = tuple(c.strip().strip('"').strip() for c in cells)
    split = [split_name(c) for c in raw]
    cased = tuple(s[0] for s in split)
    names = tuple(c.lower() for c in cased)
    units = []
    unit_from = []
    for (_, unit), name in zip(split, names, strict=True):
        if unit is not None:
            units.append(unit)
            unit_from.append("header")
        elif name in comment_units:
            units.append(comment_units[name])
            unit_from.append("file comment")
        else:
            units.append(None)
            unit_from.append("")
    return _Layout(src, p, delimiter, raw, names, cased, tuple(units), tuple(unit_from),
                   lineno, lineno + 1, False)


# --------------------------------------------------------------------------- CSV data


def _parse_slow(lines: list[str], lineno: int, lay: _Layout, cols: Sequence[int]
                ) -> NDArray[np.float64]:
    """Line by line: the exact line and column of a bad cell; empty cells and NaN tokens."""
    rows: list[list[float]] = []
    what = "the header has" if not lay.headerless else "the first line has"
    # blanks around a line, not the separator itself: "1.5<TAB>" has an empty (NaN) last cell
    blanks = " \t\r\n\f\v".replace(lay.delimiter or "\0", "")
    for k, line in enumerate(lines):
        text = line.split("#", 1)[0].strip(blanks)
        if not text:
            continue
        cells = _split(text, lay.delimiter)
        if len(cells) != lay.ncols:
            raise InputFileError(
                f"{lay.source!r} line {lineno + k}: {len(cells)} values, but {what} "
                f"{lay.ncols} columns", "every row needs one value per column")
        row = []
        for j in cols:
            cell = cells[j].strip().strip('"').strip()
            try:
                value = float(cell)
            except ValueError:
                if cell.lower() not in _NAN_TOKENS:
                    decimal_comma = "," in cell and _is_number(cell.replace(",", ".", 1))
                    raise InputFileError(
                        f"{lay.source!r} line {lineno + k}, column {lay.label(j)!r}: {cell!r} "
                        "is not a number",
                        "write numbers with a decimal point, not a decimal comma"
                        if decimal_comma else "fix or remove that row") from None
                value = math.nan
            row.append(value)
        rows.append(row)
    return np.array(rows, dtype=np.float64).reshape(-1, len(cols))


def _parse_block(block: str, lineno: int, lay: _Layout, cols: Sequence[int]
                 ) -> NDArray[np.float64]:
    """One chunk of text (whole lines) -> float64 (m, len(cols)): numpy's C parser, else line
    by line for the exact place of a problem (and for empty cells and NaN tokens)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data" on a comment-only chunk
            arr = np.loadtxt(_stdio.StringIO(block), dtype=np.float64, comments="#",
                             delimiter=lay.delimiter, usecols=tuple(cols), ndmin=2,
                             # quote handling costs 1.5x: only for a chunk with quotes
                             **({"quotechar": '"'} if lay.delimiter and '"' in block else {}))
    except ValueError:
        return _parse_slow(block.splitlines(), lineno, lay, cols)
    arr = arr.reshape(-1, len(cols))
    if lay.delimiter is not None and lay.ncols > 1:
        # a row with more (or fewer unused) values than the header passes usecols unseen
        if block.count(lay.delimiter) != arr.shape[0] * (lay.ncols - 1):
            return _parse_slow(block.splitlines(), lineno, lay, cols)
    return arr


def _parse_fast(block: bytes, lay: _Layout, cols: Sequence[int]
                ) -> list[NDArray[np.float64]] | None:
    """One chunk of whole lines -> its columns ``cols`` (float64) by pandas' C reader
    (thread-safe, the GIL released while it parses); None where that reader cannot vouch for
    the chunk: a cell it does not read as a number or NaN, a row of another length, comments
    or quotes that hide delimiters in a chunk with NaN cells, comments that are not ASCII
    (those go to :func:`_parse_block`), a chunk too short to pay for pandas."""
    comments = b"#" in block
    # only a comment can hide bytes that are not UTF-8 from pandas: the old refusal holds
    if len(block) < _PANDAS_MIN_BYTES or comments and not block.isascii():
        return None
    try:
        frame = pd.read_csv(_stdio.BytesIO(block), sep=lay.delimiter or r"\s+", header=None,
                            index_col=False, dtype=np.float64, keep_default_na=False,
                            na_values=_NAN_CELLS, engine="c",
                            # comment handling costs 1.35x: only for a chunk with a '#'
                            comment="#" if comments else None)
    except ValueError:  # a cell that is not a number, a long row, no data
        return None
    if frame.shape[1] != lay.ncols:
        return None
    # a short row reads as NaN in the last column: where that column has NaN cells, the
    # delimiters must number (ncols - 1) per row (runs of blanks cannot be counted)
    if np.isnan(frame.iloc[:, -1].to_numpy(dtype=np.float64)).any() and (
            lay.delimiter is None or
            block.count(lay.delimiter.encode()) != frame.shape[0] * (lay.ncols - 1)):
        return None
    # each column as the frame holds it (contiguous float64: no transposed copy of the chunk)
    return [frame.iloc[:, j].to_numpy(dtype=np.float64) for j in cols]


def _blocks(lay: _Layout) -> Iterator[tuple[bytes, int | None]]:
    """The data lines of a CSV file as (UTF-8 bytes of about :data:`_CHUNK_CHARS` in whole
    lines, their byte offset in the file, or None). Read as bytes; a UTF-16 file, or one whose
    lines end in a bare carriage return, through the text layer (universal newlines)."""
    with open(lay.path, "rb") as fh:
        head = fh.read(2)
        fh.seek(0)
        for _ in range(lay.data_line - 1):
            fh.readline()
        offset = fh.tell()
        first = fh.read(_CHUNK_CHARS)
        fh.seek(0)
        text = head in (b"\xff\xfe", b"\xfe\xff") or b"\r" in (
            fh.read(offset) + first).replace(b"\r\n", b"")
        if not text:
            if offset == 0 and first.startswith(b"\xef\xbb\xbf"):
                first, offset = first[3:], 3
            fh.seek(offset + len(first))
            block = first
            while block:
                if not block.endswith(b"\n"):
                    block += fh.readline()
                yield block, offset
                offset += len(block)
                block = fh.read(_CHUNK_CHARS)
            return
    with _open_text(lay.path) as tf:
        for _ in range(lay.data_line - 1):
            tf.readline()
        while chars := tf.read(_CHUNK_CHARS):
            if not chars.endswith("\n"):
                chars += tf.readline()
            yield chars.encode("utf-8"), None


class _Lines:
    """The file line of a chunk's first line, counted only when a chunk needs it (the exact
    place of a problem): the newlines before its byte offset, read once and remembered."""

    def __init__(self, lay: _Layout) -> None:
        self.path, self.offset, self.line = lay.path, None, lay.data_line

    def at(self, block: bytes, offset: int | None) -> int:
        if offset is None:  # the text layer's chunks come in order: count as they pass
            line = self.line
            self.line += block.count(b"\n")
            return line
        with open(self.path, "rb") as fh:
            if self.offset is None:  # the data start after the header's lines
                for _ in range(self.line - 1):
                    fh.readline()
                self.offset = fh.tell()
            fh.seek(self.offset)
            while self.offset < offset:
                piece = fh.read(min(_CHUNK_CHARS, offset - self.offset))
                self.line += piece.count(b"\n")
                self.offset += len(piece)
        return self.line


def read_columns(lay: _Layout, cols: Sequence[int]) -> list[NDArray[np.float64]]:
    """The columns ``cols`` of a CSV file as float64 arrays, read chunk by chunk.

    Chunks of about :data:`_CHUNK_CHARS` bytes of whole lines are parsed by pandas' C reader,
    up to :data:`_MAX_WORKERS` at a time in threads (a chunk it cannot vouch for goes to
    numpy's parser, then line by line for the exact place of a problem). The output arrays are
    sized from the first chunk's bytes per row and the file size (2 % spare), grown by 25 % when
    short and trimmed in place at the end; at most ``workers + 1`` chunks are held at once.
    """
    cols = list(cols)
    size = max(lay.path.stat().st_size, 1)
    outs: list[NDArray[np.float64]] = []
    n = 0
    workers = max(1, min(_MAX_WORKERS, len(os.sched_getaffinity(0))
                         if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1))
    lines = _Lines(lay)
    pending: deque = deque()
    blocks = _blocks(lay)
    try:
        with ThreadPoolExecutor(workers) as pool:
            while True:
                item = next(blocks, None)
                if item is not None:
                    pending.append((*item, pool.submit(_parse_fast, item[0], lay, cols)))
                if not pending:
                    break
                if item is not None and len(pending) <= workers:
                    continue
                block, offset, job = pending.popleft()
                got = job.result()
                if got is None:
                    arr = _parse_block(block.decode("utf-8"), lines.at(block, offset), lay, cols)
                    got = [arr[:, j] for j in range(len(cols))]
                elif offset is None:
                    lines.at(block, offset)
                m = got[0].shape[0]
                if not outs:  # capacity from the first chunk's bytes per row
                    est = int(size / max(len(block) / max(m, 1), 1.0) * 1.02) + 16
                    outs = [np.empty(max(est, m), dtype=np.float64) for _ in cols]
                if n + m > outs[0].size:
                    grow = max(n + m, int(outs[0].size * 1.25))
                    for o in outs:
                        o.resize(grow, refcheck=False)
                for o, g in zip(outs, got, strict=True):
                    o[n:n + m] = g
                n += m
                del block, got
    except UnicodeDecodeError as exc:
        raise _not_text(lay.path, exc) from exc
    finally:
        blocks.close()
    if not outs:
        return [np.empty(0, dtype=np.float64) for _ in cols]
    for o in outs:
        o.resize(n, refcheck=False)
    return outs


def read_table(path: str | os.PathLike, *, columns: Sequence[str] | None = None
               ) -> dict[str, NDArray[np.float64]]:
    """Read a numeric CSV table with a header row into ``{column: float64 array}``.

    The file rules are those of the module (separators, BOM, comments, NaN cells). Column
    names are stripped, lower-cased, their blanks joined by ``_``, and a trailing unit in
    brackets (``tau [s]``) is dropped from the name (and not applied: :func:`read_series` and
    :func:`read_tau_table` convert units).

    Parameters
    ----------
    path : path-like
    columns : sequence of str, optional
        Read only these columns (names as returned); the others may hold anything.

    Raises
    ------
    InputFileError
        No header, duplicate or empty column names, a row of the wrong length, or a cell that
        is not a number (the message gives the line and column), a missing column.
    """
    p = check_input_file(path)
    lay = inspect_layout(p)
    src = str(p)
    names = list(lay.names)
    if lay.headerless:
        raise InputFileError(f"{src!r} has no header row (line {lay.data_line} is numbers)",
                             "add a first line naming the columns, e.g. "
                             f"{_example_header(lay.ncols)}")
    if any(not n for n in names):
        raise InputFileError(f"{src!r} line {lay.header_line}: empty column name in the header",
                             "the first non-comment line must name every column")
    if len(set(names)) != len(names):
        raise InputFileError(f"{src!r} line {lay.header_line}: duplicate column names {names}",
                             "give each column a distinct name")
    if columns is None:
        idx = list(range(len(names)))
    else:
        idx = []
        for c in columns:
            key = split_name(c)[0].lower()
            if key not in names:
                raise InputFileError(f"{src!r} has no column {c!r} (columns: "
                                     f"{', '.join(names)})", "choose among those")
            idx.append(names.index(key))
    data = read_columns(lay, idx)
    if data[0].size == 0:
        raise InputFileError(f"{src!r} has a header but no data rows", "add data rows")
    return {names[j]: arr for j, arr in zip(idx, data, strict=True)}


def _example_header(n: int) -> str:
    return "'time,theta'" if n == 2 else "'theta'" if n == 1 else "'a_s,f_s,tau'"


# --------------------------------------------------------------------------- columns and units

_SQRT = re.compile(r"^(?:sqrt\((?P<a>[^()]+)\)|(?P<b>[^^*()]+?)\s*(?:\^|\*\*)\s*\(?\s*"
                   r"(?:1/2|0?\.5)\s*\)?)$")
_PER_TIME = re.compile(r"^(?P<a>[^/^\s]+)\s*\^\s*2\s*/\s*(?P<t>\S+)$")
_DIMENSIONLESS = ("", "1", "-", "dimensionless")
DIMENSION_WORDS = {"rad": "an angle", "s": "a time", "m": "a length", "Hz": "a frequency",
         "m^1/2": "Upsilon (a square root of a length)", "1": "a dimensionless number",
         "rad^2/s": "a diffusion coefficient (an angle squared per time)"}


def unit_symbols(dim: str) -> tuple[str, ...]:
    if dim == "rad^2/s":
        return tuple(f"{u}^2/s" for u in UNITS["rad"] if u.isascii())
    if dim == "m^1/2":
        return tuple(f"{u}^1/2" for u in UNITS["m"] if u.isascii())
    if dim == "1":
        return ("1",)
    return UNITS[dim]


def unit_factor_of(text: str, dim: str) -> float | None:
    """The factor of ``text`` to SI of dimension ``dim``; None when it is not such a unit.

    Exact symbols first, then a case-insensitive match when it is unique (``MRAD``, ``hz``).
    """
    t = text.strip()
    if dim == "1":
        return 1.0 if t.lower() in _DIMENSIONLESS else None
    if dim == "rad^2/s":
        m = _PER_TIME.match(t)
        if m is None:
            return None
        fa, ft = unit_factor_of(m.group("a"), "rad"), unit_factor_of(m.group("t"), "s")
        return None if fa is None or ft is None else fa * fa / ft
    if dim == "m^1/2":
        m = _SQRT.match(t)
        if m is None:
            return None
        f = unit_factor_of(m.group("a") or m.group("b"), "m")
        return None if f is None else math.sqrt(f)
    table = UNITS[dim]
    if t not in table:
        folded = [u for u in table if u.lower() == t.lower()]
        if len(folded) != 1:
            return None
        t = folded[0]
    return unit_factor(t, dim)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Column:
    index: int
    unit: str | None     # the unit as stated, None when the file states none
    stated: str          # "header", "column name", "file comment" or ""
    factor: float | None  # to SI; None when no unit is stated


def resolve_column(lay: _Layout, j: int, dim: str, alias: str | None) -> Column | None:
    """Column ``j`` as the quantity ``alias`` of dimension ``dim`` (None: it is not);
    ``alias=None`` takes the column whatever its name (an explicit choice)."""
    name, cased = lay.names[j], lay.cased[j]
    suffix = None
    if alias is not None and name != alias:
        if not (name.startswith(alias) and name[len(alias):len(alias) + 1] in ("_", "/")):
            return None
        suffix = cased[len(alias) + 1:]
        # a suffix names a unit only as written, case kept ("tau_D" is not tau in days)
        if dim in ("1",) or suffix not in unit_symbols(dim):
            return None
    elif alias is None:
        for sep in ("_", "/"):
            head, _, tail = cased.rpartition(sep)
            if head and dim not in ("1",) and tail in unit_symbols(dim):
                suffix = tail
                break
    stated_unit, stated = lay.units[j], lay.unit_from[j]
    if suffix is not None:
        if stated_unit is not None and unit_factor_of(stated_unit, dim) != unit_factor_of(suffix,
                                                                                      dim):
            raise InputFileError(
                f"{lay.source!r}: column {lay.raw[j]!r} names two units ({suffix!r} and "
                f"{stated_unit!r})", "keep one of them")
        if stated_unit is None:
            stated_unit, stated = suffix, "column name"
    if stated_unit is None:
        return Column(j, None, "", None)
    factor = unit_factor_of(stated_unit, dim)
    if factor is None:
        raise InputFileError(
            f"{lay.source!r}: column {lay.raw[j]!r} has the unit {stated_unit!r}, which granex "
            f"does not know for {DIMENSION_WORDS[dim]}",
            f"write one of {', '.join(unit_symbols(dim))}, e.g. '{name} [{unit_symbols(dim)[0]}]'")
    return Column(j, stated_unit.strip(), stated, factor)


def find_column(lay: _Layout, aliases: Sequence[str], dim: str,
          exclude: Sequence[int] = ()) -> list[Column]:
    """Every column that is one of ``aliases`` (in their order of preference)."""
    found = []
    for alias in aliases:
        for j in range(lay.ncols):
            if j in exclude or any(c.index == j for c in found):
                continue
            col = resolve_column(lay, j, dim, alias)
            if col is not None:
                found.append(col)
    return found


def named_column(lay: _Layout, wanted: str, dim: str, what: str) -> Column:
    """The column the user named (``theta``, ``theta [mrad]`` or ``theta_mrad``)."""
    key = split_name(wanted)[0].lower()
    raw = wanted.strip().lower()
    for j in range(lay.ncols):
        if lay.names[j] == key or lay.raw[j].lower() == raw:
            col = resolve_column(lay, j, dim, None)
            assert col is not None
            return col
    raise InputFileError(f"{lay.source!r} has no column {wanted!r} (columns: "
                         f"{', '.join(lay.raw)})", f"choose the {what} column among those")


