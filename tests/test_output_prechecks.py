"""Issue 29 item 15: what can be checked about an output is checked before any computation,
and the message names the path and the remedy (no raw errno text): a symbolic link (dangling
or not) given as --out, a name that is not UTF-8, a name too long for granex's temporary
beside it, a read-only sweep store."""

from __future__ import annotations

import subprocess
from importlib.resources import files

import pytest
from click.testing import CliRunner

from granex import cli, io

SERIES = str(files("granex") / "data" / "example_series.csv")


@pytest.fixture
def no_work(monkeypatch):
    """Reading the input is work: record it (the checks must come first)."""
    read = []
    monkeypatch.setattr(io, "read_series", lambda *a, **k: read.append(a))
    return read


def _error(args):
    res = CliRunner().invoke(cli.main, [str(a) for a in args])
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("granex: error: "), res.stderr
    assert "[Errno" not in lines[0] and ".tmp" not in lines[0]
    return lines[0]


def test_a_dangling_link_as_out_is_refused_before_reading(tmp_path, no_work):
    link = tmp_path / "out"
    link.symlink_to(tmp_path / "nowhere")
    line = _error(["analyze", SERIES, "--out", link])
    assert f"{str(link)!r} is a symbolic link to {str(tmp_path / 'nowhere')!r}" in line
    assert "which does not exist" in line and "remove the link" in line
    assert no_work == [] and sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_link_to_a_folder_as_out_is_refused_naming_the_folder(tmp_path, no_work):
    (tmp_path / "real").mkdir()
    (tmp_path / "out").symlink_to(tmp_path / "real")
    line = _error(["analyze", SERIES, "--out", tmp_path / "out"])
    assert f"give what it points to ({str(tmp_path / 'real')!r})" in line
    assert no_work == [] and list((tmp_path / "real").iterdir()) == []


def test_a_name_too_long_for_the_temporary_is_refused_before_reading(tmp_path, no_work):
    name = "x" * 243  # fits the 255 bytes of a name, but not with ".x....<pid>.<8>.tmp"
    line = _error(["analyze", SERIES, "--out", tmp_path / name])
    assert "is 243 bytes; with the 22 bytes of granex's temporary it exceeds the 255" in line
    assert "give a name of at most 233 bytes" in line
    assert no_work == [] and list(tmp_path.iterdir()) == []


def test_a_name_that_is_not_utf8_is_refused_before_reading(tmp_path, no_work):
    out = str(tmp_path) + "/bad\udcff"  # the byte 0xff, as Python passes it from argv
    line = _error(["analyze", SERIES, "--out", out])
    assert "path b'" in line and "bad\\xff' is not UTF-8 text" in line
    assert no_work == [] and list(tmp_path.iterdir()) == []


def test_simulate_refuses_a_dangling_link_as_output(tmp_path):
    link = tmp_path / "s.nc"
    link.symlink_to(tmp_path / "gone.nc")
    line = _error(["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "2s", "-o", link])
    assert "is a symbolic link to" in line and "which does not exist" in line
    assert not (tmp_path / "gone.nc").exists()


@pytest.mark.slow  # mounts a file system
def test_a_read_only_store_is_refused_before_the_cluster_starts(tmp_path):
    pytest.importorskip("distributed")
    from granex.sweep import sweep_command

    disk = tmp_path / "ro"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m,ro", "tmpfs", str(disk)],
                      capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        spec = tmp_path / "s.toml"
        spec.write_text('kind = "model"\nroot_seed = 1\n[fixed]\nf_s = 113.0\n[axes]\n'
                        'a_s = [1e-7, 2e-7]\n')
        res = CliRunner().invoke(sweep_command, [str(spec), "--out", str(disk / "store"),
                                                 "--no-progress"])
        assert res.exit_code == 2, res.output
        line = res.stderr.strip().splitlines()[-1]
        assert f"the store {str(disk / 'store')!r} cannot be written (its file system is " \
               "read-only" in line and "give another output (--out)" in line
        assert "dask dashboard" not in res.stderr  # refused before a cluster started
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)


def test_a_folder_where_granex_s_file_was_is_refused_before_reading(tmp_path, monkeypatch):
    out = tmp_path / "out"
    assert CliRunner().invoke(cli.main, ["analyze", SERIES, "--out", str(out)]).exit_code == 0
    (out / "analysis.json").unlink()
    (out / "analysis.json").mkdir()  # the user's folder, under granex's file's name
    (out / "analysis.json" / "mine.txt").write_text("mine")
    before = sorted(p.name for p in tmp_path.iterdir())
    read = []
    monkeypatch.setattr(io, "read_series", lambda *a, **k: read.append(a))
    line = _error(["analyze", SERIES, "--out", out])
    assert f"{str(out / 'analysis.json')!r} is a folder where granex's file" in line
    assert "move it away" in line and read == []
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no staged folder left
    assert not (out / ".granex-commit").exists()
    assert (out / "analysis.json" / "mine.txt").read_text() == "mine"


def _limited(args, limit_bytes: int):
    """``granex ARGS`` as a process whose file-size limit (``ulimit -f``) is ``limit_bytes``."""
    import resource
    import sys

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return subprocess.run([sys.executable, "-m", "granex.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=300, preexec_fn=limit)


@pytest.mark.parametrize("command", ["simulate", "analyze"])
def test_a_netcdf_write_over_the_file_size_limit_names_the_limit_and_the_output(command,
                                                                                 tmp_path):
    """The HDF5 library reported it as "NetCDF: HDF error", naming neither the cause nor
    the file; now the operating system's refusal in words, on the output's own path."""
    if command == "simulate":
        out = tmp_path / "s.nc"
        args = ["simulate", "-a", "0.6um", "-f", "113Hz", "-d", "10min", "--seed", "1",
                "-o", out]
        named = out
    else:
        out = tmp_path / "an"
        args = ["analyze", SERIES, "--out", out]
        named = out / "analysis.nc"
    run = _limited(args, 20_000)
    assert run.returncode == 2, run.stderr
    line = run.stderr.strip().splitlines()[-1]
    assert line.startswith(f"granex: error: writing {str(named)!r} failed: the file would "
                           "exceed the file-size limit of this process (ulimit -f)"), line
    assert "HDF" not in run.stderr and ".tmp" not in line
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing left behind
