"""A sweep never reads, writes or deletes what granex did not make, nor deletes results unasked.

Through the ``granex sweep`` command on the session's cluster: a doctored manifest, a
narrower grid, a spec of another kind, and a second run that loses the store's lock.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from granex.sweep import Store, Sweep, open_results


def tree(path):
    """Every file under ``path`` but the lock: relative path -> bytes."""
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*"))
            if p.is_file() and p.name != ".lock"}


@pytest.fixture
def made(sweep_spec, invoke_sweep, client, tmp_path):
    """A complete store of 11 amplitudes x 2 parents, and its spec file (written for 6)."""
    spec = tmp_path / "s.toml"
    spec.write_text(sweep_spec(11))
    result = invoke_sweep(spec, "--scheduler", client.scheduler.address, "--no-progress")
    assert result.exit_code == 0, result.output
    spec.write_text(sweep_spec(6))  # 6 of the 11 amplitudes
    return spec, tmp_path / "store", client.scheduler.address


def test_group_names_in_a_doctored_manifest_are_refused_before_anything(sweep_spec, invoke_sweep,
                                                                        made, tmp_path):
    spec, store, address = made
    manifest = json.loads((store / "sweep.json").read_text())
    group = store / manifest["group"]["name"]
    victim = tmp_path / "victim"  # a user's copy of a results group, outside the store
    shutil.copytree(group, victim)
    (victim / "mine.txt").write_text("mine")
    before = tree(victim)
    spec.write_text(sweep_spec(21))  # a grown grid: a new group
    old = dict(manifest["group"], name=manifest["group"]["name"])
    entry = {"name": "", "sweep": manifest["sweep"], "granex_version":
             manifest["granex_version"], "schema": old["schema"], "batch_size": 1}
    doctored = [
        ({**manifest, "group": {**old, "name": "../victim"}}, "'group.name'"),
        ({**manifest, "group": {**old, "name": str(victim)}}, "'group.name'"),
        ({**manifest, "previous": [{**entry, "name": str(victim)}]}, "'previous[0].name'"),
        ({**manifest, "previous": [{**entry, "name": "grid-0123456789abcdef.zarr/../.."}]},
         "'previous[0].name'"),
        ({**manifest, "previous": [5]}, "'previous[0]'"),
        ({**manifest, "previous": [{"name": "grid-0123456789abcdef.zarr"}]},
         "'previous[0].sweep'"),
        ({**manifest, "previous": [{**entry, "name": manifest["group"]["name"]}]},
         "'previous'"),
        ({**manifest, "group": {**old, "schema": [["../../x", "<f8", []]]}}, "'group.schema'"),
        ({**manifest, "sweep": {**manifest["sweep"], "axes": {"../a_s": [1.0]}}},
         "'sweep.axes'"),
    ]
    for text, key in doctored:
        (store / "sweep.json").write_text(json.dumps(text))
        stored = tree(store)
        result = invoke_sweep(spec, "--scheduler", address, "--no-progress")
        assert result.exit_code == 2, (key, result.output)
        assert result.stderr.count("\n") == 1 and key in result.stderr, result.stderr
        assert "Traceback" not in result.output
        assert tree(victim) == before and tree(store) == stored, key
        with pytest.raises(ValueError, match=key.replace("[", r"\[").replace("]", r"\]")):
            open_results(store)


def test_a_narrower_grid_is_refused_unless_replace_and_says_how_many_go(invoke_sweep, made):
    spec, store, address = made
    stored = tree(store)
    result = invoke_sweep(spec, "--scheduler", address, "--no-progress")
    assert result.exit_code == 2, result.output
    assert result.stderr.count("\n") == 1
    assert "holds 22 computed points, 10 of which this sweep would delete" in result.stderr
    assert "--replace" in result.stderr
    assert tree(store) == stored
    result = invoke_sweep(spec, "--scheduler", address, "--no-progress", "--replace")
    assert result.exit_code == 0, result.output
    assert result.stdout.strip().startswith("12 points: 0 done, 0 failed, 12 skipped")
    ds = open_results(store)
    assert ds.sizes["a_s"] == 6 and ds.attrs["n_done"] == 12


def test_a_spec_of_another_kind_is_refused_unless_replace(sweep_spec, invoke_sweep, made):
    spec, store, address = made
    stored = tree(store)
    spec.write_text(sweep_spec(11, "simulate").replace(
        "[fixed]\n", "[fixed]\nduration = 1.0\n"))
    result = invoke_sweep(spec, "--scheduler", address, "--no-progress")
    assert result.exit_code == 2, result.output
    assert ("holds 22 computed points, 22 of which this sweep would delete (they are of kind "
            "'model', this sweep of 'simulate')") in result.stderr
    assert tree(store) == stored


def _other_kind(params, seed):
    return {"x": 1.0}


def _keys(sweep, version, codes=None):
    return {p.key for p in sweep.points(version) if codes is None or codes[p.index]}


@pytest.mark.parametrize("seed", range(6))
def test_lost_points_equal_a_brute_force_count_over_point_keys(seed):
    from granex.sweep._reuse import lost_points

    rng = np.random.default_rng(seed)
    values = [0.0, 1.0, 2.0, 3.0, 4.0]

    def pick():
        return sorted(rng.choice(values, size=rng.integers(1, 4), replace=False).tolist())

    grids = []
    for _ in range(rng.integers(1, 4)):
        axes = {"mu": pick()}
        fixed = {"nu": float(rng.integers(0, 2))}
        if rng.random() < 0.5:  # nu an axis
            axes["nu"] = [0.0, 1.0][: rng.integers(1, 3)]
            del fixed["nu"]
        sweep = Sweep(kind=_other_kind, axes=axes, fixed=fixed,
                      replicates=int(rng.integers(1, 3)), root_seed=int(rng.integers(0, 2)))
        codes = rng.integers(0, 3, size=sweep.shape).astype(np.int8)
        grids.append((sweep, str(rng.integers(0, 2)), codes))
    new = Sweep(kind=_other_kind, axes={"mu": pick()}, fixed={"nu": 0.0},
                replicates=int(rng.integers(1, 3)), root_seed=int(rng.integers(0, 2)))
    stored = set().union(*(_keys(s, v, c) for s, v, c in grids))
    expected = len(stored - _keys(new, "1"))
    assert lost_points(new.spec(), "1", [(s.spec(), v, c) for s, v, c in grids]) == (
        expected, len(stored))


HOLDER = textwrap.dedent("""
    import sys, time
    from granex.sweep import Store
    store = Store(sys.argv[1])
    with store.lock():
        print("holding", flush=True)
        sys.stdin.readline()
""")


def test_a_run_refused_by_the_lock_never_removes_the_winners_store(sweep_spec, invoke_sweep,
                                                                   client, tmp_path,
                                                                   monkeypatch):
    """The other run takes the new store's lock (a real process) while this one starts its
    cluster: this one is refused and leaves the other's directory and lock alone."""
    from granex.sweep import _run

    store = tmp_path / "store"
    holder = {}
    checked = _run._check_workers

    def other_run_starts(client, version):
        holder["p"] = subprocess.Popen([sys.executable, "-c", HOLDER, str(store)],
                                       stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                       text=True)
        assert holder["p"].stdout.readline().strip() == "holding"
        checked(client, version)

    monkeypatch.setattr(_run, "_check_workers", other_run_starts)
    spec = tmp_path / "s.toml"
    spec.write_text(sweep_spec(3))
    try:
        result = invoke_sweep(spec, "--scheduler", client.scheduler.address, "--no-progress")
        assert result.exit_code == 2
        assert "in use by another sweep run" in result.stderr
        assert store.is_dir() and (store / ".lock").is_file()
        with pytest.raises(ValueError, match="in use"), Store(store).lock():
            pass  # the other run still holds the lock at the store's path
    finally:
        holder["p"].communicate("\n", timeout=30)
    monkeypatch.undo()
    result = invoke_sweep(spec, "--scheduler", client.scheduler.address, "--no-progress")
    assert result.exit_code == 0 and "6 done" in result.stdout


@pytest.mark.slow  # starts two granex processes a few times
def test_two_sweeps_started_together_on_a_new_store(sweep_spec, client, tmp_path):
    """Real processes, started at once: one computes the store, the other is refused, and
    the store is complete (the refused one used to remove the winner's half-built store)."""
    spec = tmp_path / "s.toml"
    spec.write_text(sweep_spec(3))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    for attempt in range(2):
        out = tmp_path / f"store{attempt}"
        runs = [subprocess.Popen([sys.executable, "-m", "granex.cli", "sweep", str(spec),
                                  "--out", str(out), "--scheduler", client.scheduler.address,
                                  "--no-progress"], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True, env=env)
                for _ in range(2)]
        results = [(r.wait(timeout=120), r.stdout.read(), r.stderr.read()) for r in runs]
        codes = sorted(code for code, _, _ in results)
        assert codes in ([0, 0], [0, 2]), results
        for code, _, err in results:
            if code == 2:
                assert "in use by another sweep run" in err, err
        ds = open_results(out)
        assert ds.attrs["n_done"] == 6, results


def test_a_damaged_chunk_is_found_by_the_rerun_and_named_with_the_remedy(sweep_spec, invoke_sweep,
                                                                         made):
    spec, store, address = made
    spec.write_text(sweep_spec(11))
    reference = open_results(store).log_tau.values
    group = next(p for p in store.iterdir() if p.suffix == ".zarr")
    chunk = sorted((group / "log_tau" / "c").rglob("*"))[-1]
    assert chunk.is_file()
    good = chunk.read_bytes()
    for damaged in (good[:8] + bytes([good[8] ^ 0x01]) + good[9:],  # a flipped bit
                    good[: len(good) // 2]):                          # a truncated chunk
        chunk.write_bytes(damaged)
        result = invoke_sweep(spec, "--scheduler", address, "--no-progress")
        assert result.exit_code == 2, result.output
        line = result.stderr.strip()
        assert line.count("\n") == 0 and "damaged chunk" in line and str(chunk) in line
        assert "status_code" in line and "rerun to compute its batch again" in line
    status = line.split("remove '")[1].split("'")[0]
    Path(status).unlink()  # the remedy the message gives
    result = invoke_sweep(spec, "--scheduler", address, "--no-progress")
    assert result.exit_code == 0, result.output
    np.testing.assert_array_equal(open_results(store).log_tau.values, reference)
    assert chunk.read_bytes() == good


@pytest.mark.parametrize("change", ["swap", "delete", "swap whole batches"])
def test_a_swapped_or_deleted_chunk_is_found_by_the_rerun(sweep_spec, invoke_sweep, made, change):
    """Issue 29 item 9: chunk files exchanged between two batches, or one removed, decode
    fine (their checksums hold): the rerun finds them by the digests each batch wrote, names
    the chunk and the status chunks to remove; after the remedy the values are the first
    run's again."""
    spec, store, address = made
    spec.write_text(sweep_spec(11))
    reference = open_results(store).log_tau.values
    group = next(p for p in store.iterdir() if p.suffix == ".zarr")
    chunks = sorted(p for p in (group / "log_tau" / "c").rglob("*") if p.is_file())
    first, last = chunks[0], chunks[-1]
    a, b = first.read_bytes(), last.read_bytes()
    assert a != b
    if change == "swap":
        first.write_bytes(b)
        last.write_bytes(a)
    elif change == "delete":
        last.unlink()
    else:  # every array's chunk of the two batches, status and digests included
        for array in group.iterdir():
            x, y = (array / first.relative_to(group / "log_tau"),
                    array / last.relative_to(group / "log_tau"))
            if array.is_dir() and x.is_file() and y.is_file():
                bx, by = x.read_bytes(), y.read_bytes()
                x.write_bytes(by)
                y.write_bytes(bx)
    result = invoke_sweep(spec, "--scheduler", address, "--no-progress")
    assert result.exit_code == 2, result.output
    line = result.stderr.strip().splitlines()[-1]  # after the dashboard's address, say
    assert line.startswith("Error: ") and "not the one its batch wrote" in line, line
    named = first if change != "delete" else last
    assert f"chunk {str(named)!r}" in line or (change != "delete" and str(last) in line), line
    assert "rerun to compute" in line
    statuses = line.split("remove ")[1].split(" and rerun")[0]
    for status in statuses.split(", "):
        Path(status.strip("'")).unlink()  # the remedy the message gives
    result = invoke_sweep(spec, "--scheduler", address, "--no-progress")
    assert result.exit_code == 0, result.output
    np.testing.assert_array_equal(open_results(store).log_tau.values, reference)


@pytest.fixture
def small_disk(tmp_path):
    """A 256 kB tmpfs (root only; skipped where it cannot be mounted), unmounted after."""
    where = tmp_path / "disk"
    where.mkdir()
    mount = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(where)],
                           capture_output=True, text=True)
    if mount.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {mount.stderr.strip()}")
    yield where
    subprocess.run(["umount", "-l", str(where)], check=False)


@pytest.mark.slow  # mounts a filesystem; a sweep of 100 batches
def test_a_full_disk_stops_the_sweep_at_the_first_failed_write(sweep_spec, invoke_sweep, client,
                                                               small_disk, tmp_path):
    """Issue 29 item 14: the first batch refused by a full disk ends the run (it used to
    compute every remaining batch and lose each), naming the file and the remedy without
    errno text; after space is made, a rerun completes the store with the values of a store
    written on a roomy disk."""
    spec = tmp_path / "s.toml"
    spec.write_text(sweep_spec(200))
    args = ["--scheduler", client.scheduler.address, "--no-progress", "--batch-size", "4"]
    result = invoke_sweep(spec, "--out", small_disk / "store", *args)
    assert result.exit_code == 1, result.output
    err = result.stderr.strip().splitlines()
    assert err[-1].startswith("Error: the sweep stopped: writing "), err[-1]
    assert f"{small_disk / 'store'}" in err[-1] and "[Errno" not in err[-1]
    assert "no space is left on the device; free space there, or write elsewhere" in err[-1]
    assert "are kept, and a rerun computes the rest" in err[-1]
    lost = [line for line in err if line.startswith("lost batch")]
    assert 1 <= len(lost) <= 20, len(lost)  # the batches in flight, not the 100 of the grid
    remount = subprocess.run(["mount", "-o", "remount,size=8m", str(small_disk)])
    assert remount.returncode == 0
    result = invoke_sweep(spec, "--out", small_disk / "store", *args)
    assert result.exit_code == 0, result.output
    assert invoke_sweep(spec, "--out", tmp_path / "roomy", *args).exit_code == 0
    ours, roomy = open_results(small_disk / "store"), open_results(tmp_path / "roomy")
    assert ours.attrs["n_done"] == roomy.attrs["n_done"] == 400
    np.testing.assert_array_equal(ours.log_tau.values, roomy.log_tau.values)


def _with_earlier_group(store: Path, saved: Path, sweep: dict) -> None:
    """Put the group ``saved`` back into ``store`` as the manifest's earlier grid, recorded
    with the spec ``sweep`` (what a store a run was killed in, or an older granex, holds)."""
    manifest = json.loads((store / "sweep.json").read_text())
    shutil.copytree(saved, store / saved.name)
    manifest["previous"] = [{"name": saved.name, "sweep": sweep,
                             "granex_version": manifest["granex_version"],
                             "schema": manifest["group"]["schema"], "batch_size": 1}]
    (store / "sweep.json").write_text(json.dumps(manifest))


@pytest.mark.parametrize("damage", ["fewer values", "no status", "one axis less"])
def test_an_earlier_group_unlike_its_manifest_entry_is_one_line_naming_it(
        damage, sweep_spec, invoke_sweep, made, tmp_path):
    """An earlier grid whose group does not match what the manifest says of it (its status
    array of another shape, or none: a store written by another granex, or a group half
    deleted) is refused naming the group and the remedy; it was an IndexError (or a raw
    zarr error) in ``lost_points`` under ``--retry-failed``."""
    spec, store, address = made
    manifest = json.loads((store / "sweep.json").read_text())
    saved = tmp_path / manifest["group"]["name"]
    shutil.copytree(store / manifest["group"]["name"], saved)
    spec.write_text(sweep_spec(21))  # a grown grid, complete: the 11-point group is dropped
    result = invoke_sweep(spec, "--scheduler", address, "--no-progress")
    assert result.exit_code == 0, result.output
    old = json.loads(json.dumps(manifest["sweep"]))
    if damage == "fewer values":
        old["axes"]["a_s"] = old["axes"]["a_s"][:4]
    elif damage == "one axis less":
        old["fixed"]["parent"] = old["axes"].pop("parent")[0]
    else:
        shutil.rmtree(saved / "status_code")
    _with_earlier_group(store, saved, old)
    stored = tree(store)
    spec.write_text(sweep_spec(6))
    for args in (("--retry-failed",), ("--retry-failed", "--replace")):
        result = invoke_sweep(spec, "--scheduler", address, "--no-progress", *args)
        assert result.exit_code == 2, (args, result.output)
        assert "Traceback" not in result.output
        assert result.stderr.count("\n") == 1, result.stderr
        assert saved.name in result.stderr and "new directory" in result.stderr, result.stderr
        assert tree(store) == stored
