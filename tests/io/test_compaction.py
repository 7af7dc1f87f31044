"""Reading compaction and diffusion tables, and telling the three tables apart."""

from __future__ import annotations

import numpy as np
import pytest

from granex import io
from granex.errors import InputFileError


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_compaction_table(tmp_path):
    p = _write(tmp_path, "c.csv", "# taps\ntap,rho,sigma\n0,0.58,0.001\n10,0.59,0.001\n"
                                  "100,0.60,0.002\n")
    tab = io.read_compaction_table(p)
    assert tab.variable == "tap" and len(tab) == 3
    np.testing.assert_array_equal(tab.t, [0, 10, 100])
    np.testing.assert_array_equal(tab.rho, [0.58, 0.59, 0.60])
    np.testing.assert_array_equal(tab.sigma, [0.001, 0.001, 0.002])
    assert io.table_kind(p) == "compaction"
    p2 = _write(tmp_path, "c2.csv", "t [s],rho\n0.5,0.6\n1.5,0.61\n")
    tab2 = io.read_compaction_table(p2)
    assert tab2.variable == "t" and tab2.sigma is None


def test_diffusion_table(tmp_path):
    p = _write(tmp_path, "d.csv", "a_s,D,D_err\n1e-6,2e-6,2e-7\n4e-6,5e-6,1e-6\n")
    tab = io.read_diffusion_table(p)
    np.testing.assert_allclose(tab.upsilon, [1e-3, 2e-3], rtol=1e-15)
    np.testing.assert_allclose(tab.sigma, [0.1, 0.2], rtol=1e-15)
    assert io.table_kind(p) == "diffusion"
    p2 = _write(tmp_path, "d2.csv", "upsilon,D,sigma_ln_D\n1e-3,2e-6,0.05\n2e-3,3e-6,0.05\n")
    tab2 = io.read_diffusion_table(p2)
    np.testing.assert_allclose(tab2.a_s, [1e-6, 4e-6], rtol=1e-15)
    np.testing.assert_array_equal(tab2.sigma, [0.05, 0.05])


def test_kind_of_a_tau_table(tmp_path):
    p = _write(tmp_path, "tau.csv", "upsilon,tau\n1e-3,10\n2e-3,1\n")
    assert io.table_kind(p) == "tau"


@pytest.mark.parametrize("text,match", [
    ("tap,rho\n0,0.6\n10,0.61\n5,0.62\n", "'tap' must be strictly increasing; data row 3"),
    ("tap,rho\n-1,0.6\n10,0.61\n", "'tap' must be >= 0"),
    ("t,tap,rho\n0,0,0.6\n1,1,0.61\n", "exactly one of the columns 't' and 'tap'"),
    ("tap,density\n0,0.6\n1,0.61\n", "unknown column"),
    ("tap,rho,sigma\n0,0.6,0\n1,0.61,0.1\n", "'sigma' must be > 0"),
    ("tap,rho\n0,0.6\n", "single row"),
    ("tap,rho\n0,nan\n1,0.6\n", "non-finite"),
])
def test_compaction_table_errors(tmp_path, text, match):
    with pytest.raises(InputFileError, match=match):
        io.read_compaction_table(_write(tmp_path, "bad.csv", text))


@pytest.mark.parametrize("text,match", [
    ("a_s,upsilon,D\n1e-6,1e-3,1\n4e-6,2e-3,1\n", "exactly one of the columns 'a_s' and"),
    ("a_s,D\n1e-6,-1\n4e-6,1\n", "'d' must be > 0"),
    ("a_s,Dee\n1e-6,1\n4e-6,1\n", "unknown column"),
    ("a_s,D,D_err,sigma_ln_D\n1e-6,1,1,1\n4e-6,1,1,1\n", "several error columns"),
])
def test_diffusion_table_errors(tmp_path, text, match):
    with pytest.raises(InputFileError, match=match):
        io.read_diffusion_table(_write(tmp_path, "bad.csv", text))


def test_kind_needs_one_known_column(tmp_path):
    with pytest.raises(InputFileError, match="columns of several kinds of table"):
        io.table_kind(_write(tmp_path, "x.csv", "tap,rho,tau\n0,0.6,1\n1,0.61,1\n"))
    # no known column: a tau table, whose reader then names what is missing
    assert io.table_kind(_write(tmp_path, "y.csv", "a,b\n0,1\n")) == "tau"


def test_diffusion_table_units_in_the_header(tmp_path):
    # issue 17 C: units in headers are converted, never dropped
    p = _write(tmp_path, "d.csv", "a_s [um],D [mrad^2/s],D_err [urad^2/ms]\n1,2,200\n4,5,1000\n")
    tab = io.read_diffusion_table(p)
    np.testing.assert_allclose(tab.a_s, [1e-6, 4e-6], rtol=1e-15)
    np.testing.assert_allclose(tab.D, [2e-6, 5e-6], rtol=1e-15)
    # D_err: 200 urad^2/ms = 2e-7 rad^2/s, relative 0.1; 1000 -> 1e-6, relative 0.2
    np.testing.assert_allclose(tab.sigma, [0.1, 0.2], rtol=1e-12)
    p = _write(tmp_path, "u.csv", "upsilon [mm^1/2],D\n1,2e-6\n2,3e-6\n")
    np.testing.assert_allclose(io.read_diffusion_table(p).a_s, [1e-3, 4e-3], rtol=1e-15)
    for header in ("a_s,D [mrad/s]", "a_s [furlong],D", "a_s,D [m^2/s]"):
        with pytest.raises(InputFileError, match="which granex does not know"):
            io.read_diffusion_table(_write(tmp_path, "bad.csv", header + "\n1e-6,1\n4e-6,2\n"))
