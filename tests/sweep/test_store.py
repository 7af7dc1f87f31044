"""The store's layout, manifest checks and refusals (no cluster needed)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from granex.sweep import Store, open_results
from granex.sweep._store import batch_block, batch_chunks, n_batches


@pytest.mark.parametrize(("shape", "size"), [((7, 5, 3), 1), ((7, 5, 3), 4), ((7, 5, 3), 16),
                                             ((7, 5, 3), 105), ((7, 5, 3), 10**6),
                                             ((1000, 5, 1), 4096), ((3,), 2)])
def test_batches_tile_the_grid_exactly_once(shape, size):
    chunks = batch_chunks(shape, size)
    assert np.prod(chunks) <= max(size, 1)
    seen = np.zeros(shape, dtype=int)
    for index in range(n_batches(shape, chunks)):
        block = batch_block(index, shape, chunks)
        seen[block] += 1
        flat = np.ravel_multi_index(np.meshgrid(*(np.arange(s.start, s.stop) for s in block),
                                                indexing="ij"), shape).ravel()
        assert len(flat) <= size
    assert (seen == 1).all()  # brute force: every point in exactly one batch
    if size >= np.prod(shape):
        assert chunks == shape and n_batches(shape, chunks) == 1


GROUP = "grid-0123456789abcdef.zarr"


def _store(tmp_path):
    """A minimal valid store, built with the store's own writers."""
    store = Store(tmp_path / "st")
    store.create()
    spec = {"kind": "model", "axes": {"a_s": [1e-7, 2e-7]}, "fixed": {"f_s": 113.0},
            "replicates": 1, "root_seed": 0}
    schema = [["log_tau", "<f8", []], ["regime", "<U0", []]]
    store.create_group(GROUP, spec, (1, 1), schema, "0.1.0")
    manifest = {"format": "granex-sweep-3", "granex_version": "0.1.0", "sweep": spec,
                "group": {"name": GROUP, "chunks": [1, 1], "schema": schema,
                          "batch_size": 1}, "previous": []}
    store.manifest_path.write_text(json.dumps(manifest))
    return store, manifest


def test_an_empty_store_opens_with_every_point_missing(tmp_path):
    store, _ = _store(tmp_path)
    ds = open_results(store.path).load()
    assert ds.sizes == {"a_s": 2, "replicate": 1}
    assert (ds.status == "missing").all() and np.isnan(ds.log_tau).all()
    assert (ds.regime == "").all() and ds.attrs["n_done"] == 0
    assert ds.a_s.attrs["units"] == "m" and ds.log_tau.attrs["units"] == "ln(s)"
    assert json.loads(ds.attrs["fixed"]) == {"f_s": 113.0}


@pytest.mark.parametrize(("drop", "name"), [
    (("group",), "'group'"), (("sweep",), "'sweep'"), (("previous",), "'previous'"),
    (("sweep", "axes"), "'sweep.axes'"), (("group", "schema"), "'group.schema'"),
    (("group", "name"), "'group.name'"), (("granex_version",), "'granex_version'"),
])
def test_a_manifest_missing_a_key_gives_a_clear_error(tmp_path, drop, name):
    store, manifest = _store(tmp_path)
    table = manifest
    for key in drop[:-1]:
        table = table[key]
    del table[drop[-1]]
    store.manifest_path.write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match=f"lacks key {name}: the store is damaged"):
        open_results(store.path)


@pytest.mark.parametrize(("text", "match"), [
    ("[]", "is not a granex manifest"), ("5", "is not a granex manifest"),
    ("{", "cannot read"), ('{"format": "granex-sweep-2", "points": []}',
                           "written by granex 0.1 .* rerun the sweep into a new directory"),
    ('{"format": "other"}', "has format 'other'"),
])
def test_foreign_and_old_manifests_are_refused(tmp_path, text, match):
    (tmp_path / "sweep.json").write_text(text)
    with pytest.raises(ValueError, match=match):
        open_results(tmp_path)
    with pytest.raises(ValueError, match=match):
        Store(tmp_path).check_target()


def test_check_target_writes_nothing_and_names_the_problem(tmp_path):
    Store(tmp_path / "new").check_target()  # a new directory in an existing parent: fine
    with pytest.raises(ValueError, match="its parent directory .* does not exist"):
        Store(tmp_path / "a" / "b").check_target()
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="exists and is not a directory"):
        Store(tmp_path / "file").check_target()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]
    store, _ = _store(tmp_path)
    store.check_target()  # its own store: fine
