"""Issue 17 C/D through the command line: strict material files, ``granex report`` on a
summary.json of the wrong shape, inputs that are not regular files, and internal messages that
used to leak (each now one line naming the option and the problem, exit 2, nothing written).
"""

from __future__ import annotations

import os
import signal
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from granex import cli, io
from granex.workflows import simulate_file

DATA = files("granex") / "data"
SERIES = str(DATA / "example_series.csv")
TAU = str(DATA / "example_tau.csv")


@pytest.fixture(autouse=True)
def _state_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("GRANEX_STATE_DIR", str(tmp_path.parent / f"{tmp_path.name}-state"))


def _error(args, match) -> str:
    res = CliRunner().invoke(cli.main, [str(a) for a in args])
    assert res.exit_code == 2, (res.output, res.exception)
    assert "Traceback" not in res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("granex: error: "), res.stderr
    assert match in lines[0], lines[0]
    return lines[0]


# --------------------------------------------------------------------------- material files

MATERIALS = [
    ('[materail]\na0 = "18.8nm"\n', "unknown table [materail] (did you mean [material]?)"),
    ('[shakng]\namplitude = "1um"\n', "unknown table [shakng] (did you mean [shaking]?)"),
    ('[material]\nthetaf = "1mrad"\n', "unknown material key 'thetaf' (did you mean 'theta_f'?)"),
    ('[shaking]\nduraton = "1s"\n', "unknown shaking key 'duraton' (did you mean 'duration'?)"),
    ('n = 5\n[material]\na0 = "18.8nm"\n', "key(s) 'n' outside the [material] table"),
    ("material = 5\n", "material must be a table [material], got int 5"),
    ('[[material]]\na0 = "18.8nm"\n', "got an array of tables [[material]]"),
    ("shaking = 3\n", "shaking must be a table [shaking], got int 3"),
    ('a0 = "18.8nm"\n[extra]\nx = 1\n', "unknown table [extra]"),
]


@pytest.mark.parametrize(("text", "match"), MATERIALS, ids=range(len(MATERIALS)))
def test_a_misspelt_or_misplaced_material_entry_is_an_error(tmp_path, text, match):
    (tmp_path / "m.toml").write_text(text)
    _error(["model", "--material", tmp_path / "m.toml", "--out", tmp_path / "o"], match)
    assert not (tmp_path / "o").exists()


def test_top_level_material_keys_alone_still_work(tmp_path):
    (tmp_path / "m.toml").write_text('a0 = "18.8nm"\n[shaking]\nseed = 3\n')
    from granex.workflows.materials import read_material_file

    assert read_material_file(tmp_path / "m.toml") == pytest.approx({"a0": 18.8e-9, "seed": 3})


# --------------------------------------------------------------------------- report shapes

SUMMARIES = [
    ("[]", "a JSON object is needed, got list"),
    ("5", "a JSON object is needed, got int"),
    ('{"figures": 5}', "'figures' must be a list, got int"),
    ('{"figures": [5]}', "figures[0] must be an object with a 'stem' string"),
    ('{"synthetic": 5}', "'synthetic' must be an object, got int"),
    ('{"paper": {"gamma1": [5]}}', "does not have the layout its command writes"),
    ('{"figures": [{"stem": "a", "title": 3}]}', "'title' and 'caption' must be strings"),
]


@pytest.mark.parametrize(("text", "match"), SUMMARIES, ids=range(len(SUMMARIES)))
def test_report_on_a_summary_of_the_wrong_shape_is_one_line(tmp_path, text, match):
    (tmp_path / "summary.json").write_text(text)
    _error(["report", tmp_path], match)
    assert not (tmp_path / "report.html").exists()


# --------------------------------------------------------------------------- not regular files

@pytest.fixture
def alarm():
    """Fail instead of hanging forever if a FIFO is opened after all."""
    def ring(signum, frame):
        raise TimeoutError("granex blocked on a FIFO")

    old = signal.signal(signal.SIGALRM, ring)
    signal.alarm(30)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def _fifo(tmp_path: Path, name: str) -> Path:
    p = tmp_path / name
    os.mkfifo(p)
    return p


FIFO = "is not a regular file but a FIFO (named pipe)"
DEVICE = "is not a regular file but a device"
NOT_REGULAR = [
    (lambda d: ["analyze", _fifo(d, "s.csv"), "--out", d / "o"], FIFO),
    (lambda d: ["analyze", "/dev/zero", "--sample-rate", "1Hz", "--out", d / "o"],
     DEVICE),
    (lambda d: ["fit", _fifo(d, "t.csv"), "--out", d / "o"], FIFO),
    (lambda d: ["model", "--material", _fifo(d, "m.toml"), "--out", d / "o"],
     "material file"),
    (lambda d: ["model", "--material", "/dev/zero", "--out", d / "o"], DEVICE),
    (lambda d: ["simulate", "--material", "/dev/zero", "-o", d / "o.nc"], DEVICE),
    (lambda d: ["sweep", _fifo(d, "s.toml"), "--out", d / "o"], "sweep file"),
    (lambda d: ["sweep", "/dev/zero", "--out", d / "o"], DEVICE),
]


@pytest.mark.skipif(not hasattr(os, "mkfifo") or not os.path.exists("/dev/zero"),
                    reason="needs FIFOs and /dev/zero")
@pytest.mark.parametrize(("argv", "match"), NOT_REGULAR, ids=range(len(NOT_REGULAR)))
def test_an_input_that_is_not_a_regular_file_is_refused_at_once(tmp_path, alarm, argv, match):
    d = tmp_path / "d"
    d.mkdir()
    args = argv(d)
    if args[0] == "sweep":
        pytest.importorskip("dask")
    line = _error(args, match)
    assert "not a regular file" in line
    assert not (d / "o").exists() and not (d / "o.nc").exists()


def test_read_series_names_its_argument():
    with pytest.raises(ValueError, match=r"path must be a file path \(str or os.PathLike\), "
                                         "got NoneType None"):
        io.read_series(None)


# --------------------------------------------------------------------------- leaked messages

def test_random_bytes_npy_is_not_numpys_pickle_hint(tmp_path):
    rng = np.random.default_rng(17)
    (tmp_path / "z.npy").write_bytes(rng.bytes(300))          # the reported case
    np.save(tmp_path / "o.npy", np.array([1.0, "a", None], dtype=object))
    line = _error(["analyze", tmp_path / "z.npy", "--sample-rate", "1Hz", "--out",
                   tmp_path / "o"], "is not a readable .npy array of numbers (no NumPy header")
    assert "allow_pickle" not in line and "pickle" not in line
    line = _error(["analyze", tmp_path / "o.npy", "--sample-rate", "1Hz", "--out",
                   tmp_path / "o"], "it holds Python objects (pickled)")
    assert "allow_pickle" not in line


@pytest.mark.parametrize(("argv", "match", "leak"), [
    (["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "1e300s", "-o", "{d}/o.nc"],
     "duration = 1e+300 s at sample_rate = 113 Hz is 1.13e+302 samples",
     "Maximum allowed dimension exceeded"),
    (["analyze", SERIES, "--jump", "1e300rad", "--out", "{d}/o"],
     "jump = 1e+300 rad gives the calibration C", "Numerical result out of range"),
    (["analyze", SERIES, "--jump", "1e-300rad", "--out", "{d}/o"],
     "jump = 1e-300 rad gives the calibration C", "float division by zero"),
    (["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "1s", "--seed", "-1", "-o", "{d}/o.nc"],
     "seed must be >= 0, got -1", "expected non-negative integer"),
    (["reproduce", "--seed", "-1", "--out", "{d}/o"], "'--seed': -1 is not in the range x>=0",
     "expected non-negative integer"),
], ids=["duration-1e300", "jump-1e300", "jump-1e-300", "simulate-seed", "reproduce-seed"])
def test_internal_messages_do_not_leak(tmp_path, argv, match, leak):
    line = _error([a.format(d=tmp_path) if isinstance(a, str) else a for a in argv], match)
    assert leak not in line
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_simulate_memory_guard_says_what_it_would_need(tmp_path, monkeypatch):
    # the reported case: 1.3e9 samples passed the old guard and filled the machine; the guard
    # now counts the measured footprint (18 bytes per sample for .nc) against 80 % of what
    # the machine has (here made 16 GB, so that the test does not depend on the machine)
    monkeypatch.setattr(simulate_file, "available_memory", lambda: 16 * 10**9)
    line = _error(["simulate", "-a", "0.64um", "-f", "113Hz", "-d", "133d", "-o",
                   tmp_path / "big.nc"], "is 1.3e+09 samples")
    assert "needs about 23.4 GB of memory (18 bytes per sample)" in line
    assert "12.8 GB it may take (80% of the 16 GB available)" in line
    assert "shorten --duration or lower --sample-rate" in line
    assert list(tmp_path.iterdir()) == []


def test_simulate_memory_guard_lets_a_series_that_fits_through(tmp_path, monkeypatch):
    monkeypatch.setattr(simulate_file, "available_memory", lambda: 16 * 10**9)
    res = CliRunner().invoke(cli.main, ["simulate", "-a", "0.64um", "-f", "113Hz", "-d", "10s",
                                        "--seed", "1", "-o", str(tmp_path / "s.nc")])
    assert res.exit_code == 0, res.output


def test_the_footprint_estimate_counts_theta_and_time(monkeypatch):
    # 18 bytes per sample for .nc: theta and its time axis are 8 bytes each (float64); the
    # rest is the measured overhead (see BYTES_PER_SAMPLE). 1e8 samples: 1.8 GB
    assert simulate_file.BYTES_PER_SAMPLE[".nc"] >= 2 * np.dtype(np.float64).itemsize
    monkeypatch.setattr(simulate_file, "available_memory", lambda: 10**9)
    with pytest.raises(ValueError, match=r"is 1e\+08 samples: writing 'x.nc' needs about 1.8 GB "
                                         "of memory"):
        simulate_file.check_footprint("x.nc", 1e6, 100.0)
    monkeypatch.setattr(simulate_file, "available_memory", lambda: 10**10)
    simulate_file.check_footprint("x.nc", 1e6, 100.0)  # 1.8 GB of 8 GB: accepted
