"""The chunked CSV reader's two parsers (issue 28): pandas' C reader, which reads most chunks,
and numpy's then the line-by-line parser, which read every chunk before and still take the
chunks pandas cannot vouch for. On files with every feature the reader knows (NaN cells of
each spelling, comments holding delimiters, quotes, separators, line ends, BOMs, UTF-16) both
must give the numbers of a plain-Python reference parser written here, and the same refusals
with the same line numbers.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from granex import io
from granex.io.read import delimited

_NAN = {"", "nan", "na", "n/a", "null", "none"}


def _reference(text: str, sep: str | None) -> dict[str, np.ndarray]:
    """The table by hand: comments cut at '#', blank lines skipped, cells split by ``sep``
    (runs of blanks for None), quotes and blanks stripped, NaN spellings in any case."""
    blanks = " \t\r\n".replace(sep or "\0", "")   # "1.5<TAB>": an empty last cell
    lines = [ln.split("#", 1)[0].strip(blanks) for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    split = (lambda ln: ln.split()) if sep is None else (
        lambda ln: next(csv.reader([ln], delimiter=sep, skipinitialspace=True)))
    names = [c.strip().lower() for c in split(lines[0])]
    rows = []
    for ln in lines[1:]:
        cells = [c.strip().strip('"').strip() for c in split(ln)]
        rows.append([math.nan if c.lower() in _NAN else float(c) for c in cells])
    cols = np.array(rows, dtype=np.float64).T
    return dict(zip(names, cols, strict=True))


def _table(rows: int, sep: str | None, seed: int) -> str:
    """A header and ``rows`` rows of two columns with every kind of cell and line the reader
    accepts, blank padding included; ``sep=None`` separates by blanks."""
    rng = np.random.default_rng(seed)
    d = sep or "  "
    nans = ["nan", "NaN", "NA", "N/A", "null", "None", "NAN", "n/a"] + ([""] if sep else [])
    out = [f"a{d}b"]
    for k in range(rows):
        x, y = (repr(float(v)) for v in rng.normal(size=2) * 10.0 ** rng.integers(-8, 8, 2))
        r = rng.random()
        if r < 0.05:
            y = nans[k % len(nans)]
        elif r < 0.08:
            x = nans[(k + 3) % len(nans)]
        elif r < 0.10 and sep:
            x = f'"{x}"'
        elif r < 0.12:
            y = f"{y} # note{d}more"      # a comment holding the separator
        elif r < 0.14:
            out.append("# a comment line" + (f"{d}with the separator" if k % 2 else ""))
        elif r < 0.16:
            out.append("")
        elif r < 0.18 and sep:
            x = f" {x} "
        out.append(f"{x}{d}{y}")
    return "\n".join(out) + "\n"


def _read(path, monkeypatch, parser):
    """read_table through one parser: chunks of ~300 bytes all given to pandas first
    ("pandas") or none ("numpy")."""
    monkeypatch.setattr(delimited, "_CHUNK_CHARS", 300)
    monkeypatch.setattr(delimited, "_PANDAS_MIN_BYTES", 0 if parser == "pandas" else 1 << 40)
    return io.read_table(path)


@pytest.mark.parametrize("parser", ["pandas", "numpy"])
@pytest.mark.parametrize("sep", [",", ";", "\t", None])
@pytest.mark.parametrize("eol", ["\n", "\r\n", "\r"])
def test_both_parsers_read_the_reference_numbers(tmp_path, monkeypatch, parser, sep, eol):
    text = _table(400, sep, seed=len(eol) + ord((sep or " ")[0]))
    ref = _reference(text, sep)
    path = tmp_path / "t.csv"
    path.write_bytes(text.replace("\n", eol).encode("utf-8"))
    got = _read(path, monkeypatch, parser)
    assert list(got) == ["a", "b"]
    for k in ref:
        np.testing.assert_array_equal(got[k], ref[k])


@pytest.mark.parametrize("parser", ["pandas", "numpy"])
@pytest.mark.parametrize("encoding", ["utf-8-sig", "utf-16"])
def test_both_parsers_read_marked_and_wide_text(tmp_path, monkeypatch, parser, encoding):
    text = _table(300, ",", seed=3)
    path = tmp_path / "t.csv"
    path.write_bytes(text.encode(encoding))
    got = _read(path, monkeypatch, parser)
    ref = _reference(text, ",")
    for k in ref:
        np.testing.assert_array_equal(got[k], ref[k])


@pytest.mark.parametrize("parser", ["pandas", "numpy"])
@pytest.mark.parametrize(("sep", "bad", "match"), [
    (",", "1.5", "line 151: 1 values, but the header has 2"),          # short row
    (",", "1.5,nan", None),                                            # (fine: the control)
    (",", "1.5,,", "line 151: 3 values, but the header has 2"),        # trailing separator
    (",", "1.5,2,3", "line 151: 3 values, but the header has 2"),      # long row
    (",", "1.5,abc", r"line 151, column 'b': 'abc' is not a number"),
    (";", "1;2,5", r"line 151, column 'b': '2,5' is not a number"),
    (None, "1.5", "line 151: 1 values, but the header has 2"),         # short, blanks
])
def test_both_parsers_refuse_the_same_rows(tmp_path, monkeypatch, parser, sep, bad, match):
    d = sep or " "
    rows = [f"{k}{d}{0.5 * k}" for k in range(300)]
    rows[149] = bad                       # file line 151 (the header is line 1)
    rows[10] = f"7{d}nan"                 # NaN cells elsewhere in the file
    path = tmp_path / "t.csv"
    path.write_text(f"a{d}b\n" + "\n".join(rows) + "\n")
    if match is None:
        got = _read(path, monkeypatch, parser)
        assert got["a"][149] == 1.5 and math.isnan(got["b"][149])
        return
    with pytest.raises(io.InputFileError, match=match):
        _read(path, monkeypatch, parser)


def test_a_plain_file_is_read_by_pandas_alone(tmp_path, monkeypatch):
    # the fast path is taken: no chunk of an ordinary file (NaN cells included) goes to numpy
    calls = []
    monkeypatch.setattr(delimited, "_parse_block", lambda *a: calls.append(a))
    monkeypatch.setattr(delimited, "_CHUNK_CHARS", 1 << 14)
    n = 20_000
    t = np.arange(n) * 1e-3
    x = np.random.default_rng(1).normal(size=n)
    x[::97] = np.nan
    path = tmp_path / "s.csv"
    cells = [f"{a!r},{'' if b != b else repr(b)}\n" for a, b in zip(t.tolist(), x.tolist(),
                                                                      strict=True)]
    path.write_text("time [s],theta [urad]\n" + "".join(cells))
    da = io.read_series(path)
    assert calls == []
    np.testing.assert_array_equal(da.values, x * 1e-6)
    assert da.attrs["n_missing"] == int(np.isnan(x).sum())
