"""A batch's chunks written without zarr's pipeline are the bytes zarr itself writes."""

from __future__ import annotations

import numpy as np
import pytest

from granex.sweep import Store
from granex.sweep._chunks import _direct, block_stored, group_arrays, write_block
from granex.sweep._store import STRING_VARIABLES, batch_block, n_batches

SPEC = {"kind": "model", "axes": {"a_s": [1e-7, 2e-7, 3e-7, 4e-7, 5e-7],
                                  "f_s": [40.0, 113.0, 200.0]},
        "fixed": {}, "replicates": 2, "root_seed": 0}
SCHEMA = [["x", "<f8", []], ["n", "<i8", []], ["flag", "|b1", []], ["label", "<U0", []],
          ["curve", "<f8", [3]], ["small", "<f4", []]]
SHAPE = (5, 3, 2)


def _files(root):
    """Every file under a group (relative path -> bytes), metadata and the batches' digests
    (granex's, which zarr's own writes do not make: test_store_safety checks them) excepted."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and p.name not in ("zarr.json",)
            and p.relative_to(root).parts[0] != "chunk_digest"}


def _batch_data(rng, block, kind):
    sizes = tuple(s.stop - s.start for s in block)
    if kind == "fill":  # nothing but fill values: zarr stores no chunk (and removes one)
        return ({"x": np.full(sizes, np.nan), "n": np.zeros(sizes, dtype=np.int64),
                 "flag": np.zeros(sizes, dtype=bool),
                 "label": np.full(sizes, "", dtype=object),
                 "curve": np.full((*sizes, 3), np.nan),
                 "small": np.full(sizes, np.nan, dtype=np.float32)},
                {name: np.full(sizes, "", dtype=object) for name in STRING_VARIABLES},
                np.zeros(sizes, dtype=np.int8))
    x = rng.standard_normal(sizes)
    x.ravel()[0] = np.nan  # a failed point's result
    labels = np.array([rng.choice(["fluid", "glassy", "élastique", "", "x" * 40])
                       for _ in range(int(np.prod(sizes)))], dtype=object).reshape(sizes)
    results = {"x": x, "n": rng.integers(-5, 10**12, sizes), "flag": rng.random(sizes) < 0.5,
               "label": labels, "curve": rng.standard_normal((*sizes, 3)),
               "small": rng.standard_normal(sizes).astype(np.float32)}
    strings = {name: np.array([rng.choice(["", "ValueError: a_s=1e-07 is below a0",
                                           "Traceback (most recent call last):\n  ..."])
                               for _ in range(int(np.prod(sizes)))],
                              dtype=object).reshape(sizes) for name in STRING_VARIABLES}
    status = rng.integers(1, 3, sizes).astype(np.int8)
    return results, strings, status


@pytest.mark.parametrize("chunks", [(2, 2, 1), (1, 1, 1), (5, 3, 2), (4, 3, 2)])
def test_direct_chunk_writes_are_zarrs_bytes(tmp_path, chunks):
    import zarr

    store = Store(tmp_path / "st")
    store.create()
    for name in ("a.zarr", "b.zarr"):
        store.create_group(name, SPEC, chunks, SCHEMA, "0")
    a, b = store.group_path("a.zarr"), store.group_path("b.zarr")
    arrays = group_arrays(a)
    # the direct path applies to every array granex writes (else this test would compare
    # zarr with itself)
    assert all(_direct(arrays[n]) is not None
               for n in [s[0] for s in SCHEMA] + list(STRING_VARIABLES) + ["status_code"])
    zb = zarr.open_group(b, mode="r+")
    rng = np.random.default_rng(5)
    total = n_batches(SHAPE, chunks)
    # every batch written, then some rewritten with other values, then some with fill only
    order = [(i, "data") for i in range(total)] + [(i, "data") for i in range(0, total, 2)] \
        + [(i, "fill") for i in range(0, total, 3)]
    for index, kind in order:
        block = batch_block(index, SHAPE, chunks)
        results, strings, status = _batch_data(rng, block, kind)
        write_block(a, block, {**results, **strings}, status)
        for name, value in {**results, **strings}.items():
            zb[name][block] = value
        zb["status_code"][block] = status
        assert _files(a) == _files(b), (index, kind)
        for name in ("status_code", "x", "label"):  # stored or not, against zarr's reading
            values, fill = zb[name][block], zb[name].fill_value
            same = values == fill
            if values.dtype.kind == "f":
                same |= np.isnan(values) & np.isnan(fill)
            assert block_stored(a, name, block) == (not same.all()), (index, kind, name)
    # and zarr reads back what was written
    za = zarr.open_group(a, mode="r")
    for name in [s[0] for s in SCHEMA] + list(STRING_VARIABLES) + ["status_code"]:
        np.testing.assert_array_equal(za[name][...], zb[name][...])


def test_a_block_that_is_not_one_chunk_goes_through_zarr(tmp_path):
    import zarr

    store = Store(tmp_path / "st")
    store.create()
    store.create_group("a.zarr", SPEC, (2, 2, 1), SCHEMA, "0")
    a = store.group_path("a.zarr")
    block = (slice(0, 4), slice(0, 2), slice(0, 1))  # two chunks along the first axis
    results, strings, status = _batch_data(np.random.default_rng(1), block, "data")
    write_block(a, block, {**results, **strings}, status)
    za = zarr.open_group(a, mode="r")
    np.testing.assert_array_equal(za["x"][block], results["x"])
    np.testing.assert_array_equal(za["status_code"][block], status)
    np.testing.assert_array_equal(za["label"][block], results["label"])
    assert block_stored(a, "status_code", block)
    assert not block_stored(a, "status_code", (slice(0, 4), slice(2, 3), slice(1, 2)))


def test_a_chunk_directory_removed_under_a_writer_is_made_again(tmp_path):
    import shutil

    import zarr

    store = Store(tmp_path / "st")
    store.create()
    store.create_group("a.zarr", SPEC, (1, 1, 1), SCHEMA, "0")
    a = store.group_path("a.zarr")
    rng = np.random.default_rng(2)
    block = batch_block(0, SHAPE, (1, 1, 1))
    results, strings, status = _batch_data(rng, block, "data")
    write_block(a, block, {**results, **strings}, status)
    shutil.rmtree(a / "curve" / "c")  # e.g. a store cleared by hand while a cluster stays up
    results, strings, status = _batch_data(rng, block, "data")
    write_block(a, block, {**results, **strings}, status)
    np.testing.assert_array_equal(zarr.open_group(a, mode="r")["curve"][block],
                                  results["curve"])
    assert not list(a.rglob("*.partial"))  # no temporaries left behind
