"""The `granex sweep` command (click), run through click's CliRunner."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from granex import evt, model
from granex.sweep import open_results


def test_help_shows_the_options_and_an_example(invoke_sweep):
    result = invoke_sweep("--help")
    assert result.exit_code == 0
    for text in ("SPEC", "--scheduler ADDRESS", "--workers", "--out", "--no-progress",
                 "--retry-failed", 'kind = "model"', "a_s = { start = 2e-8",
                 "granex sweep fig1b.toml --workers 2", "open_results"):
        assert text in result.output, text


@pytest.mark.parametrize(("text", "message"), [
    (None, "cannot read sweep file"),
    ('kind = "model"\n[axes\n', "malformed TOML"),
    ('kind = "warp"\n[axes]\na_s = [1e-7]\n', "unknown kind 'warp'"),
    ('kind = "model"\n[fixed]\nf_s = 1.0\n[axes]\nspin = [1]\n', "unknown axis 'spin'"),
    ('kind = "model"\n[fixed]\nf_s = 1.0\n[axes]\na_s = [1e-7]\n', "no output directory"),
])
def test_spec_errors_are_one_line_and_exit_2(invoke_sweep, tmp_path, text, message):
    spec = tmp_path / "s.toml"
    if text is not None:
        spec.write_text(text)
    result = invoke_sweep(spec)
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("Error: ") and message in lines[0]
    assert result.stdout == ""


def test_runs_a_model_sweep_and_resumes(sweep_spec, invoke_sweep, client, tmp_path):
    spec = tmp_path / "fig.toml"
    spec.write_text(sweep_spec(6))
    address = client.scheduler.address
    result = invoke_sweep(spec, "--scheduler", address, "--no-progress")
    assert result.exit_code == 0, result.output
    assert result.stdout.strip().splitlines() == [
        f"12 points: 12 done, 0 failed, 0 skipped -> {tmp_path}/store",
        f"report: {tmp_path}/store/report/report.html"]
    assert "dask dashboard" in result.stderr
    page = (tmp_path / "store" / "report" / "report.html").read_text(encoding="utf-8")
    assert "granex sweep: model" in page and "12 points done, 0 failed, 0 missing" in page
    assert (tmp_path / "store" / "report" / "sweep_log_tau.png").is_file()

    ds = open_results(tmp_path / "store")
    # the spec's gaussian points: the default material with its parent swapped
    m = dataclasses.replace(model.default_material(), parent=evt.Gaussian())
    a_s = ds.a_s.values
    np.testing.assert_allclose(a_s, np.geomspace(1e-8, 2e-6, 6), rtol=5e-12, atol=0)
    np.testing.assert_array_equal(ds.log_tau.sel(parent="gaussian", replicate=0),
                                  m.log_tau(a_s, 113.0))
    np.testing.assert_array_equal(ds.regime.sel(parent="gaussian", replicate=0),
                                  m.regime(a_s, 113.0))
    assert np.isposinf(ds.log_tau.sel(a_s=1e-8)).all()  # below a0: elastic, tau infinite

    spec.write_text(sweep_spec(11))  # 6 old amplitudes are among the 11 new ones
    other = tmp_path / "elsewhere"
    result = invoke_sweep(spec, "--scheduler", address, "--out", other)
    assert result.exit_code == 0
    assert result.stdout.strip().startswith("22 points: 22 done")
    # the progress bar is for a terminal: click's runner (not one) sees none of it
    assert "sweep" not in result.stderr and "point/s" not in result.stderr
    result = invoke_sweep(spec, "--scheduler", address, "--no-progress")
    assert result.stdout.strip().startswith("22 points: 10 done, 0 failed, 12 skipped")
    np.testing.assert_array_equal(open_results(tmp_path / "store").log_tau,
                                  open_results(other).log_tau)


def test_failed_points_give_exit_1_and_one_line_each(invoke_sweep, client, tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text('kind = "model"\noutput = "s"\n[fixed]\nf_s = 113.0\nmethod = "magic"\n'
                    '[axes]\na_s = [1e-7, 2e-7]\n')
    result = invoke_sweep(spec, "--scheduler", client.scheduler.address, "--no-progress")
    assert result.exit_code == 1
    assert "2 failed" in result.stdout
    lines = [line for line in result.stderr.splitlines() if not line.startswith("dask dash")]
    assert len(lines) == 2, result.stderr
    for line, a_s in zip(sorted(lines), ("1e-07", "2e-07"), strict=True):
        assert line.startswith(f"failed point a_s={a_s}, replicate=0: ValueError: ")
        assert "magic" in line
    assert "Traceback" not in result.stderr
    ds = open_results(tmp_path / "s").load()
    assert (ds.status == "failed").all()
    assert all("method" in e for e in ds.error.values.ravel())
    assert all(t.startswith("Traceback (most recent call last)") and "magic" in t
               for t in ds.traceback.values.ravel())  # the whole traceback is in the store


def test_many_failed_points_print_a_bounded_report(invoke_sweep, client, tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text('kind = "model"\noutput = "s"\n[fixed]\nf_s = 113.0\nmethod = "magic"\n'
                    '[axes]\na_s = { start = 1e-7, stop = 1e-6, num = 60 }\n')
    result = invoke_sweep(spec, "--scheduler", client.scheduler.address, "--no-progress")
    assert result.exit_code == 1
    lines = result.stderr.splitlines()
    assert sum(line.startswith("failed point a_s=") for line in lines) == 50
    assert lines[-1].startswith("... and 10 more failed points")


def only(path):
    return sorted(p.name for p in path.iterdir())


MODEL = 'kind = "model"\n[fixed]\nf_s = 113.0\n[axes]\na_s = [1e-7, 3e-7]\n'


@pytest.mark.parametrize("text", [
    'kind = "model"\n[fixed]\nf_s = 113.0\n'
    '[axes]\na_s = {start = 1e-7, stop = 1e-6, num = 100000000}\n',
    'kind = "model"\nreplicates = 100000000\n[fixed]\nf_s = 113.0\n[axes]\na_s = [1e-7]\n',
])
def test_a_huge_grid_is_refused_at_once(invoke_sweep, tmp_path, text):
    import time

    spec = tmp_path / "huge.toml"
    spec.write_text(text)
    t0 = time.perf_counter()
    result = invoke_sweep(spec, "--out", tmp_path / "st")
    assert time.perf_counter() - t0 < 5
    assert result.exit_code == 2
    assert result.stderr.count("\n") == 1
    assert "above the limit of 10000000 (MAX_POINTS)" in result.stderr
    assert only(tmp_path) == ["huge.toml"]


def test_a_directory_that_is_not_a_store_is_refused(invoke_sweep, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(MODEL)
    (tmp_path / "st").mkdir()
    mine = tmp_path / "st" / "sweep.json"
    mine.write_text('{"my": "notes"}')
    result = invoke_sweep(spec, "--out", tmp_path / "st", "--workers", "1")
    assert result.exit_code == 2
    assert "is not a granex sweep store" in result.stderr
    assert result.stderr.count("\n") == 1
    assert mine.read_text() == '{"my": "notes"}' and only(tmp_path / "st") == ["sweep.json"]
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "data.csv").write_text("1,2\n")
    result = invoke_sweep(spec, "--out", tmp_path / "other", "--workers", "1")
    assert result.exit_code == 2 and "not a granex sweep store" in result.stderr
    assert only(tmp_path / "other") == ["data.csv"]


def test_a_granex_01_store_is_refused_with_what_to_do(invoke_sweep, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(MODEL)
    old = tmp_path / "old"
    (old / "points").mkdir(parents=True)
    (old / "sweep.json").write_text('{"format":"granex-sweep-2","points":[]}')
    result = invoke_sweep(spec, "--out", old, "--workers", "1")
    assert result.exit_code == 2
    assert "written by granex 0.1" in result.stderr
    assert "rerun the sweep into a new directory" in result.stderr


def test_a_missing_parent_is_refused_like_every_command(invoke_sweep, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(MODEL)
    result = invoke_sweep(spec, "--out", tmp_path / "a" / "b" / "c")
    assert result.exit_code == 2
    assert "its parent directory" in result.stderr and "does not exist" in result.stderr
    assert only(tmp_path) == ["s.toml"]


@pytest.mark.parametrize(("args", "message"), [
    (("--memory-limit", "banana"), "memory_limit must be 'auto', a size such as '2GiB'"),
    (("--scheduler", "tcp://127.0.0.1:9"), "cannot connect to the Dask scheduler at "
                                             "'tcp://127.0.0.1:9'"),
])
def test_a_failed_start_touches_nothing(invoke_sweep, tmp_path, monkeypatch, args, message):
    from granex.sweep import _run

    monkeypatch.setattr(_run, "CONNECT_TIMEOUT", 2.0)
    spec = tmp_path / "s.toml"
    spec.write_text(MODEL)
    result = invoke_sweep(spec, "--out", tmp_path / "st", *args)
    assert result.exit_code == 2
    assert result.stderr.count("\n") == 1 and message in result.stderr, result.stderr
    assert only(tmp_path) == ["s.toml"]  # no store, no .lock
    (tmp_path / "st").mkdir()
    result = invoke_sweep(spec, "--out", tmp_path / "st", *args)
    assert result.exit_code == 2 and only(tmp_path / "st") == []


def test_cleanup_removes_only_what_granex_wrote(invoke_sweep, client, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(MODEL)
    address = client.scheduler.address
    assert invoke_sweep(spec, "--out", tmp_path / "st", "--scheduler", address,
                        "--no-progress").exit_code == 0
    store = tmp_path / "st"
    group = next(p for p in store.iterdir() if p.suffix == ".zarr")
    users = [store / ".notes.txt.99998.x.tmp", store / "points" / ".notes.txt.99998.x.tmp",
             store / ".sweep.json.99998.0123456789abcdef.tmp",  # granex's name, not its content
             group / "log_tau" / "c" / "notes.partial", group / "notes.0123.partial"]
    (store / "points").mkdir()
    for path in users:
        path.write_text("my notes")
    dead = store / ".sweep.json.99998.fedcba9876543210.tmp"
    dead.write_bytes(b'{"format":"granex-sweep-3","granex_version":"0.1')
    partial = group / "log_tau" / "c" / f"0.{'ab' * 16}.partial"
    partial.write_bytes(b"\x28\xb5")
    result = invoke_sweep(spec, "--out", store, "--scheduler", address, "--no-progress")
    assert result.exit_code == 0, result.output
    for path in users:
        assert path.read_text() == "my notes", path
    assert not dead.exists() and not partial.exists()
