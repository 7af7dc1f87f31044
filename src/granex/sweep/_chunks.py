"""Writing one batch's chunks into a sweep's Zarr group: cheap enough to do per batch.

A batch is exactly one chunk of every array of its group (the store's layout), so a batch
writes each array's chunk whole. zarr's own write path costs ~0.3-0.5 ms per array (its
asyncio pipeline: tasks, thread hops for every file) -- ~15 ms for a point kind with 30
results, more than the scheduling of the batch itself. :func:`write_block` encodes each chunk
with the array's own codec objects (zarr's synchronous ``_encode_sync`` of each codec, the
same functions zarr's pipeline calls) and writes the file atomically (a temporary file, then
a rename), as zarr's ``LocalStore`` does; like zarr (``write_empty_chunks=False``) a chunk
holding only the fill value is not written (and removed if present). The result is the bytes
zarr writes (tests/sweep/test_chunks.py compares them file by file). Where that path does
not apply (a store other than a local directory, codecs without a synchronous encoder, an
array with array-to-array codecs), the chunk goes through zarr's ``setitem``.

Before its status chunk (the commit), a batch writes its chunk of :data:`DIGEST`: one
64-bit digest per array of the bytes of that array's chunk file (or of its absence) and of
the batch's position (:func:`chunk_digest`), so that a rerun finds a chunk changed, deleted
or swapped with another batch's (``Store.verify``).
"""

from __future__ import annotations

import asyncio
import hashlib
import os
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DIGEST", "block_stored", "chunk_digest", "group_arrays", "read_block",
           "write_block"]

#: The array of the batches' digests: one chunk per batch (its position in the grid of
#: batches), holding one uint64 per array named in its ``arrays`` attribute.
DIGEST = "chunk_digest"


def chunk_digest(coords: tuple[int, ...], name: str, data: bytes | None) -> int:
    """The digest of array ``name``'s chunk file of the batch at ``coords`` (its chunk
    coordinates): ``data``, its bytes, or None for no file (a chunk of fill values only).
    Never 0 (the digest array's fill value: no digest)."""
    h = hashlib.blake2b(repr((tuple(int(c) for c in coords), name)).encode(), digest_size=8)
    h.update(b"-" if data is None else b"+" + data)
    return int.from_bytes(h.digest(), "little") or 1

#: This process's open arrays of the group it last wrote: ``(path, inode and mtime of the
#: group's zarr.json) -> {name: AsyncArray}``. Opening a group parses every array's metadata
#: (a few ms); a worker writes many batches of one group, whose metadata do not change while
#: it exists (a new group is a new zarr.json, hence a new key).
_OPEN_GROUP: dict[tuple, dict[str, Any]] = {}


def group_arrays(path: Path) -> dict[str, Any]:
    """Every array of the group at ``path`` (zarr's async arrays), opened once per process."""
    from zarr.api.asynchronous import open_group
    from zarr.core.sync import sync

    st = (path / "zarr.json").stat()
    key = (str(path), st.st_ino, st.st_mtime_ns)
    arrays = _OPEN_GROUP.get(key)
    if arrays is None:
        async def load() -> dict[str, Any]:
            group = await open_group(path, mode="r+")
            return {name: array async for name, array in group.arrays()}

        arrays = sync(load())
        _OPEN_GROUP.clear()
        _DIRECT.clear()
        _MADE.clear()
        _OPEN_GROUP[key] = arrays
    return arrays


def read_block(path: Path, name: str, block: tuple[slice, ...]) -> np.ndarray:
    """One array's block of the group at ``path``."""
    from zarr.core.sync import sync

    return np.asarray(sync(group_arrays(path)[name].getitem(block)))


def block_stored(path: Path, name: str, block: tuple[slice, ...]) -> bool:
    """Whether array ``name`` of the group holds anything but its fill value in ``block``
    (one whole chunk: whether its chunk file exists, which zarr removes when a chunk holds
    only the fill value; otherwise read through zarr)."""
    array = group_arrays(path)[name]
    plan = _direct(array)
    if plan is not None and _is_whole_chunk(plan, block):
        return _chunk_file(plan, _coords(plan, block)).is_file()
    values, fill = read_block(path, name, block), array.metadata.fill_value
    same = values == fill
    if values.dtype.kind in "fc":
        same |= np.isnan(values) & bool(np.isnan(fill))
    return not bool(same.all())


@dataclass(frozen=True)
class _Direct:
    """How to write one array's chunks without zarr's pipeline (fixed for the array)."""

    codecs: tuple[Any, tuple[Any, ...]]
    spec: Any
    native: np.dtype
    fill: Any
    shape: tuple[int, ...]
    chunk_shape: tuple[int, ...]
    metadata: Any
    root: Path


#: ``id(array) -> _Direct or None`` for the arrays in :data:`_OPEN_GROUP` (cleared with it).
_DIRECT: dict[int, _Direct | None] = {}
#: Chunk directories this process has made.
_MADE: set[Path] = set()


def _direct(array: Any) -> _Direct | None:
    """The direct-write plan of ``array`` when every codec encodes synchronously, there are
    no array-to-array codecs and the array is in a local directory, else None."""
    key = id(array)
    if key in _DIRECT:
        return _DIRECT[key]
    from zarr.abc.codec import ArrayBytesCodec, BytesBytesCodec
    from zarr.core.array_spec import ArrayConfig
    from zarr.core.buffer import default_buffer_prototype
    from zarr.storage import LocalStore

    plan = None
    codecs = list(getattr(array.metadata, "codecs", ()))
    if (isinstance(array.store_path.store, LocalStore) and codecs
            and isinstance(codecs[0], ArrayBytesCodec)
            and all(isinstance(c, BytesBytesCodec) for c in codecs[1:])
            and all(callable(getattr(c, "_encode_sync", None)) for c in codecs)):
        meta = array.metadata
        chunk_shape = tuple(meta.chunk_grid.chunk_shape)
        # a regular grid: every chunk has the same spec (zarr's get_chunk_spec ignores coords)
        spec = meta.get_chunk_spec((0,) * len(chunk_shape), ArrayConfig.from_dict({}),
                                   default_buffer_prototype())
        prefix = array.store_path.path
        root = Path(array.store_path.store.root) / prefix if prefix else \
            Path(array.store_path.store.root)
        plan = _Direct(codecs=(codecs[0], tuple(codecs[1:])), spec=spec,
                       native=spec.dtype.to_native_dtype(), fill=spec.fill_value,
                       shape=tuple(meta.shape), chunk_shape=chunk_shape, metadata=meta,
                       root=root)
    _DIRECT[key] = plan
    return plan


def _chunk_file(plan: _Direct, coords: tuple[int, ...]) -> Path:
    return plan.root / plan.metadata.encode_chunk_key(coords)


def _write_file(path: Path, data: bytes) -> None:
    """``data`` to ``path`` atomically: a temporary file beside it, named as zarr's
    ``LocalStore`` names its own (``<chunk>.<uuid4 hex>.partial``, which the store's cleaning
    of dead writers' temporaries knows), then a rename."""
    if path.parent not in _MADE:
        path.parent.mkdir(parents=True, exist_ok=True)
        _MADE.add(path.parent)
    tmp = path.with_suffix(f".{uuid.uuid4().hex}.partial")
    try:
        try:
            f = open(tmp, "wb")  # noqa: SIM115 - closed below
        except FileNotFoundError:  # the directory went since this process made it
            path.parent.mkdir(parents=True, exist_ok=True)
            f = open(tmp, "wb")  # noqa: SIM115
        with f:
            f.write(data)
        os.replace(tmp, path)
    except OSError as exc:  # a full disk, say: name the chunk (write() names no file)
        tmp.unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror, str(path)) from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _coords(plan: _Direct, block: tuple[slice, ...]) -> tuple[int, ...]:
    return tuple(s.start // c for s, c in zip(block, plan.chunk_shape, strict=False)) + \
        (0,) * (len(plan.chunk_shape) - len(block))


def _encode_chunk(plan: _Direct, block: tuple[slice, ...], value: np.ndarray
                  ) -> tuple[Path, bytes | None]:
    """The chunk file of ``block`` (one whole chunk, clipped at the array's edge) and its
    encoded bytes (None: only the fill value, not stored)."""
    from zarr.core.buffer import default_buffer_prototype

    ndim = len(plan.shape)
    full = tuple(block) + tuple(slice(0, plan.shape[d]) for d in range(len(block), ndim))
    data = np.asarray(value, dtype=plan.native)
    sizes = tuple(s.stop - s.start for s in full)
    if data.shape != sizes:
        raise ValueError(f"block of shape {data.shape} does not match {sizes}")
    if sizes != plan.chunk_shape:  # an edge chunk is stored whole, padded with the fill value
        padded = np.full(plan.chunk_shape, plan.fill, dtype=plan.native)
        padded[tuple(slice(0, n) for n in sizes)] = data
        data = padded
    path = _chunk_file(plan, _coords(plan, block))
    nd = default_buffer_prototype().nd_buffer.from_numpy_array(np.ascontiguousarray(data))
    if not plan.spec.config.write_empty_chunks and nd.all_equal(plan.fill):
        return path, None
    array_bytes, bytes_bytes = plan.codecs
    buf = array_bytes._encode_sync(nd, plan.spec)
    for codec in bytes_bytes:
        buf = codec._encode_sync(buf, plan.spec)
    return path, buf.to_bytes()


def _is_whole_chunk(plan: _Direct, block: tuple[slice, ...]) -> bool:
    for d, s in enumerate(block):
        c = plan.chunk_shape[d]
        if s.start % c or s.stop != min(s.start + c, plan.shape[d]):
            return False
    return all(plan.chunk_shape[d] >= plan.shape[d] for d in range(len(block), len(plan.shape)))


def _put(file: Path, encoded: bytes | None) -> None:
    if encoded is None:
        file.unlink(missing_ok=True)
    else:
        _write_file(file, encoded)


def _file_bytes(array: Any, block: tuple[slice, ...]) -> bytes | None | bool:
    """The bytes of ``array``'s chunk file of ``block`` (None: no file); False where the
    array is not in a local directory."""
    plan = _direct(array)
    if plan is None:
        return False
    file = _chunk_file(plan, _coords(plan, block))
    return file.read_bytes() if file.is_file() else None


def write_block(path: Path, block: tuple[slice, ...], data: Mapping[str, np.ndarray],
                status: np.ndarray) -> None:
    """Write one batch's block of every array in ``data``, then its digest (when the group
    has :data:`DIGEST`), then its ``status_code`` (the commit: once it is there, the rest
    is)."""
    from zarr.core.sync import sync

    arrays = group_arrays(path)
    written: dict[str, bytes | None | bool] = {}
    slow = {}
    for name, value in data.items():
        plan = _direct(arrays[name])
        if plan is None or not _is_whole_chunk(plan, block):
            slow[name] = value
            continue
        file, written[name] = _encode_chunk(plan, block, value)
        _put(file, written[name])
    if slow:
        async def write() -> None:
            await asyncio.gather(*(arrays[name].setitem(block, value)
                                   for name, value in slow.items()))

        sync(write())
        written.update({name: _file_bytes(arrays[name], block) for name in slow})
    status_array = arrays["status_code"]
    plan = _direct(status_array)
    commit = _encode_chunk(plan, block, status) if plan is not None and \
        _is_whole_chunk(plan, block) else None
    digests = arrays.get(DIGEST)
    if digests is not None and commit is not None:
        written["status_code"] = commit[1]
        names = digests.metadata.attributes["arrays"]
        if all(written.get(n, False) is not False for n in names):
            coords = _coords(plan, block)
            values = np.array([[chunk_digest(coords, n, written[n]) for n in names]],
                              dtype=np.uint64).reshape((1,) * len(coords) + (len(names),))
            where = tuple(slice(c, c + 1) for c in coords)
            dplan = _direct(digests)
            if dplan is not None and _is_whole_chunk(dplan, where):
                _put(*_encode_chunk(dplan, where, values))
            else:
                sync(digests.setitem(where, values))
    if commit is not None:
        _put(*commit)
    else:
        sync(status_array.setitem(block, status))
