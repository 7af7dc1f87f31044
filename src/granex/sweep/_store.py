"""The sweep store: a manifest and a chunked Zarr group, one chunk (region) per batch.

Layout of a store directory::

    sweep.json               manifest: format, granex version, the sweep's spec (kind,
                             axes, fixed, replicates, root_seed), the current group (its
                             name, chunk shape = batch shape, result schema) and the
                             groups of earlier grids whose points it still reuses
    grid-<hash>.zarr/        the Zarr (v3) group of the current grid (xarray conventions:
                             ``dimension_names``; coordinates = the axes and ``replicate``)
    .lock                    held (``flock``) by the run writing to the store

The group holds one array per result of the point function (dimensions: the sweep's axes,
then ``replicate``, then ``<name>_dim_0``, ... for a non-scalar result), ``status_code``
(int8: 0 missing, 1 done, 2 failed), and the strings ``error`` (``Type: message``),
``traceback`` and ``warnings`` (one per line). Every array is chunked by the batch shape:
a batch is one chunk of each array, written by the worker that computed it, ``status_code``
last. Zarr writes each chunk file atomically (temp + rename), so a batch whose status chunk
exists is complete; one without is absent and is computed (again) by the next run. Equal
results give identical chunk bytes (no timestamps), whatever the workers or the order. Each
chunk ends in a crc32c checksum, and each batch writes, before its status chunk, its chunk of
``chunk_digest`` (one digest per array of its chunk files' bytes and its position); a rerun
reads every stored batch's chunks back first (:meth:`Store.verify`), so a damaged, deleted or
swapped one is an error naming it, never silently wrong values.

A changed grid gets a new group; points of earlier groups (same kind, root seed and granex
version, same parameters) are copied into it instead of computed, and the earlier groups are
deleted once the new one is complete (a grid that would so delete stored points it does not
share is refused unless the run says ``replace``). The manifest is read into a checked record
(:mod:`granex.sweep._manifest`): it never names a path outside the store.

Stores written by granex 0.1 (format ``granex-sweep-2``: one netCDF file per point under
``points/``) are not read or extended: rerun the sweep into a new directory (each old point
file still opens with ``xarray.open_dataset``).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import shutil
import warnings
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from granex.sweep._chunks import DIGEST, chunk_digest
from granex.sweep._manifest import OLD_FORMATS, STORE_FORMAT, Manifest
from granex.sweep._spec import canonical_json

__all__ = ["LOCK_FILE", "MANIFEST", "PARAM_UNITS", "RESULT_UNITS", "STATUS_NAMES",
           "STORE_FORMAT", "Store", "batch_block", "batch_chunks", "n_batches",
           "open_results"]

MANIFEST = "sweep.json"
LOCK_FILE = ".lock"
STATUS_NAMES = ("missing", "done", "failed")  # status_code 0, 1, 2
STRING_VARIABLES = ("error", "traceback", "warnings")

#: Units of the results of the built-in kinds, written as the arrays' ``units``.
RESULT_UNITS = {
    "log_tau": "ln(s)", "log_fracture_probability": "1", "sigma": "rad", "threshold": "1",
    "gamma": "1", "tau_x_true": "s", "n_fractures": "1", "n_fluctuations": "1",
    "upsilon": "m^1/2",
}
#: Units of the point parameters, written as the coordinates' ``units``.
PARAM_UNITS = {
    "a_s": "m", "f_s": "Hz", "a0": "m", "theta_el": "rad", "theta_f": "rad", "g": "m/s^2",
    "duration": "s", "sample_rate": "Hz", "jump": "rad", "sensor_noise": "rad", "at": "Hz",
    "band": "Hz", "lag_range": "s",
}

# temporaries: the manifest's (this module) and Zarr's chunk files (``<key>.<uuid4>.partial``)
_MANIFEST_TMP = re.compile(r"^\.sweep\.json\.(\d+)\.[0-9a-f]{16}\.tmp$")
_ZARR_TMP = re.compile(r"^[^/]+\.[0-9a-f]{32}\.partial$")
_MANIFEST_HEAD = b'{"format":"granex-sweep-'


# -- layout: batches are the chunks of the grid -----------------------------------------
def batch_chunks(shape: Sequence[int], batch_size: int) -> tuple[int, ...]:
    """Chunk shape of a grid for batches of at most ``batch_size`` points.

    Filled from the last dimension (replicates, then the last axis, ...), so that a batch is
    a block of neighbouring points in grid (C) order.
    """
    chunks = []
    remaining = max(1, int(batch_size))
    for n in reversed(shape):
        c = max(1, min(n, remaining))
        chunks.append(c)
        remaining = max(1, remaining // c)
    return tuple(reversed(chunks))


def n_batches(shape: Sequence[int], chunks: Sequence[int]) -> int:
    """Number of batches (chunks) of the grid."""
    return int(np.prod([-(-n // c) for n, c in zip(shape, chunks, strict=True)]))


def batch_block(index: int, shape: Sequence[int], chunks: Sequence[int]) -> tuple[slice, ...]:
    """The grid block (one slice per dimension) of batch ``index`` (C order of the chunks)."""
    grid = [-(-n // c) for n, c in zip(shape, chunks, strict=True)]
    position = np.unravel_index(index, grid)
    return tuple(slice(int(p) * c, min(n, (int(p) + 1) * c))
                 for p, c, n in zip(position, chunks, shape, strict=True))


def _fill_value(dtype: np.dtype) -> Any:
    if dtype.kind in "fc":
        return np.nan
    if dtype.kind == "b":
        return False
    if dtype.kind in "iu":
        return 0
    return ""


def _axis_dtype(values: Sequence[Any]) -> Any:
    if all(isinstance(v, bool) for v in values):
        return bool
    if all(isinstance(v, str) for v in values):
        return str
    if all(isinstance(v, int) for v in values):
        return "int64"
    return "float64"


class Store:
    """A sweep store directory (see the module docstring)."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)

    @property
    def manifest_path(self) -> Path:
        return self.path / MANIFEST

    def group_path(self, name: str) -> Path:
        """The directory of group ``name`` (one path component: never outside the store)."""
        if not name or name in (".", "..") or any(c in name for c in "/\\\0"):
            raise ValueError(f"{name!r} is not a group name of the store {str(self.path)!r}")
        return self.path / name

    # -- before anything is written -------------------------------------------------
    def check_target(self) -> None:
        """Refuse, without writing anything, a place that is not for a store.

        The directory must either not exist (its parent must: the rule of every granex
        output), be empty, or be a granex store of this format.

        Raises
        ------
        ValueError
            For a missing parent, a file, a directory that is not a granex store (a user's
            own ``sweep.json`` is never replaced), or a store written by granex 0.1.
        """
        if not self.path.exists():
            parent = self.path.parent if str(self.path.parent) else Path(".")
            if not parent.is_dir():
                raise ValueError(f"cannot create the store {str(self.path)!r}: its parent "
                                 f"directory {str(parent)!r} does not exist")
            return
        if not self.path.is_dir():
            raise ValueError(f"store {str(self.path)!r} exists and is not a directory")
        if not [p for p in self.path.iterdir() if p.name != LOCK_FILE]:
            return  # empty, or another run's lock before its manifest
        if not self.manifest_path.is_file():
            raise ValueError(f"{str(self.path)!r} is a non-empty directory but not a granex "
                             f"sweep store (no {MANIFEST} written by granex): give another "
                             "output directory")
        self.read_manifest()  # refuses foreign, damaged and 0.1 manifests

    def check_writable(self) -> None:
        """Refuse (ValueError) a store that cannot be written (a read-only file system, no
        permission), before any work: the message names it and what to do."""
        where = self.path if self.path.exists() else (
            self.path.parent if str(self.path.parent) else Path("."))
        if os.access(where, os.W_OK):
            return
        try:
            read_only = bool(os.statvfs(where).f_flag & os.ST_RDONLY)
        except OSError:
            read_only = False
        why = "its file system is read-only" if read_only else "permission is denied"
        raise ValueError(f"the store {str(self.path)!r} cannot be written ({why} in "
                         f"{str(where)!r}): give another output (--out), or make it writable")

    def create(self) -> bool:
        """Create the store directory (its parent must exist); whether this call made it."""
        try:
            self.path.mkdir()
        except FileExistsError:
            return False
        return True

    @contextlib.contextmanager
    def lock(self) -> Iterator[bool]:
        """Hold the store's lock (``LOCK_FILE``, an advisory ``flock``) for one run.

        A second run on the same store while the first is going would write the same
        batches again: it gets a ValueError at once. The lock is the operating system's, so
        a run that dies frees it. Yields whether this run created the store directory (so
        that only it may remove it, and only while it holds the lock: :meth:`discard`).
        """
        created = self.create()
        path = self.path / LOCK_FILE
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                held = os.fstat(fd)
                now = os.stat(path)
            except (BlockingIOError, FileNotFoundError):
                held = now = None
            if held is None or (held.st_dev, held.st_ino) != (now.st_dev, now.st_ino):
                # held by another run, or the lock file of a store its creator removed
                raise ValueError(f"store {str(self.path)!r} is in use by another sweep run "
                                 "(wait for it to finish, or give another output)") from None
            yield created
        finally:
            os.close(fd)

    def discard(self) -> None:
        """Remove the store directory (called under the lock, by the run that created it)."""
        shutil.rmtree(self.path, ignore_errors=True)

    def clean_temporaries(self, groups: Sequence[str] = ()) -> int:
        """Remove the temporaries of writers that died; return how many.

        Only files granex can prove it wrote: a manifest temporary (``.sweep.json.<pid>.
        <16 hex>.tmp``) whose writer's pid no longer runs and whose content starts as a
        granex manifest does; and Zarr's chunk temporaries (``<chunk>.<uuid4 hex>.partial``)
        inside the chunk directories of the store's own groups (called under the store's
        lock, so no run of this store is writing them). Anything else stays.
        """
        removed = 0
        for path in self.path.iterdir():
            match = _MANIFEST_TMP.match(path.name)
            if not match or not path.is_file():
                continue
            try:
                os.kill(int(match.group(1)), 0)
                continue  # its writer still runs
            except ProcessLookupError:
                pass
            except PermissionError:
                continue
            with contextlib.suppress(OSError), path.open("rb") as f:
                if f.read(len(_MANIFEST_HEAD)) == _MANIFEST_HEAD:
                    path.unlink()
                    removed += 1
        for name in groups:
            group = self.group_path(name)
            if not group.is_dir():
                continue
            for array in group.iterdir():
                chunks = array / "c"
                if not chunks.is_dir():
                    continue
                for root, _, files in os.walk(chunks):
                    for file in files:
                        if _ZARR_TMP.match(file):
                            Path(root, file).unlink(missing_ok=True)
                            removed += 1
        return removed

    # -- the manifest ---------------------------------------------------------------
    def write_manifest(self, manifest: Manifest) -> None:
        """Write ``sweep.json`` atomically (temp + fsync + rename), canonical JSON."""
        data = (canonical_json(manifest.to_json()) + "\n").encode()
        assert data.startswith(_MANIFEST_HEAD)
        tmp = self.path / f".{MANIFEST}.{os.getpid()}.{os.urandom(8).hex()}.tmp"
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.manifest_path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise

    def read_manifest(self) -> Manifest:
        """The manifest, checked (:meth:`granex.sweep._manifest.Manifest.from_json`).

        Raises
        ------
        ValueError
            If there is no manifest, it cannot be read, is of another format (0.1 stores
            included: they must be recomputed), or a key is missing or malformed (a group
            name that is not ``grid-<16 hex>.zarr`` included: nothing outside the store is
            ever read, written or deleted).
        """
        path = self.manifest_path
        try:
            raw = json.loads(path.read_bytes())
        except FileNotFoundError as exc:
            raise ValueError(f"{str(self.path)!r} is not a sweep store: no {MANIFEST}") from exc
        except (OSError, ValueError) as exc:
            raise ValueError(f"{str(self.path)!r} is not a granex sweep store: cannot read "
                             f"{str(path)!r} ({exc})") from exc
        if not isinstance(raw, dict) or "format" not in raw:
            raise ValueError(f"{str(self.path)!r} is not a granex sweep store: {str(path)!r} "
                             "is not a granex manifest")
        if raw["format"] in OLD_FORMATS:
            raise ValueError(
                f"{str(self.path)!r} was written by granex 0.1 (format "
                f"{raw['format']!r}, one netCDF file per point); this granex neither "
                "reads nor extends such stores: rerun the sweep into a new directory (each "
                "old point file still opens with xarray.open_dataset)")
        if raw["format"] != STORE_FORMAT:
            raise ValueError(f"{str(path)!r} has format {raw['format']!r}; expected "
                             f"{STORE_FORMAT!r}")
        return Manifest.from_json(raw, str(path))

    # -- groups -----------------------------------------------------------------------
    def create_group(self, name: str, spec: Mapping[str, Any], chunks: Sequence[int],
                     schema: Sequence[Sequence[Any]], version: str) -> None:
        """Create the (empty) Zarr group of a grid: coordinates, result and status arrays.

        ``schema``: ``[name, dtype string, per-point shape]`` of each result.
        """
        import zarr

        path = self.group_path(name)
        if path.exists():
            shutil.rmtree(path)  # an earlier creation interrupted before the manifest named it
        axes = spec["axes"]
        dims = (*axes, "replicate")
        shape = (*(len(v) for v in axes.values()), spec["replicates"])
        attrs = {"kind": spec["kind"], "root_seed": spec["root_seed"],
                 "replicates": spec["replicates"], "fixed": canonical_json(spec["fixed"]),
                 "granex_version": version}
        group = zarr.open_group(path, mode="w-", zarr_format=3, attributes=attrs)

        from zarr.codecs import Crc32cCodec, ZstdCodec

        # zarr's default compressor, then a crc32c checksum of each chunk: a damaged chunk
        # is an error when read (:meth:`verify`), never silently wrong values
        compressors = (ZstdCodec(level=0, checksum=False), Crc32cCodec())

        def array(var, var_dims, var_shape, var_chunks, dtype, attributes=None):
            return group.create_array(var, shape=var_shape, chunks=var_chunks, dtype=dtype,
                                      fill_value=_fill_value(np.dtype(dtype)),
                                      dimension_names=var_dims, compressors=compressors,
                                      attributes=dict(attributes or {}))

        for axis, values in axes.items():
            units = {"units": PARAM_UNITS[axis]} if axis in PARAM_UNITS else {}
            dtype = _axis_dtype(values)
            coord = array(axis, (axis,), (len(values),), (len(values),), dtype, units)
            coord[:] = np.asarray(values, dtype=dtype if dtype is not str else object)
        replicate = array("replicate", ("replicate",), (shape[-1],), (shape[-1],), "int64")
        replicate[:] = np.arange(shape[-1])
        for var, dtype, extra in schema:
            extra = tuple(extra)
            units = {"units": RESULT_UNITS[var]} if var in RESULT_UNITS else {}
            dt = np.dtype(dtype)
            stored = str if dt.kind in "US" else dt
            array(var, (*dims, *(f"{var}_dim_{d}" for d in range(len(extra)))),
                  (*shape, *extra), (*chunks, *extra), stored, units)
        array("status_code", dims, shape, tuple(chunks), "int8",
              {"flag_values": [0, 1, 2], "flag_meanings": " ".join(STATUS_NAMES)})
        for var in STRING_VARIABLES:
            array(var, dims, shape, tuple(chunks), str)
        # each batch's digests of its chunk files (granex.sweep._chunks.write_block)
        names = [var for var, _, _ in schema] + [*STRING_VARIABLES, "status_code"]
        grid = [-(-n // c) for n, c in zip(shape, chunks, strict=True)]
        array(DIGEST, (*(f"batch_{d}" for d in dims), f"{DIGEST}_array"),
              (*grid, len(names)), (*(1 for _ in grid), len(names)), "uint64",
              {"arrays": names})
        with warnings.catch_warnings():  # "not part of the Zarr v3 spec": xarray reads it
            warnings.simplefilter("ignore")
            zarr.consolidate_metadata(path)

    def read_status(self, name: str) -> np.ndarray:
        """``status_code`` of every point of group ``name`` (int8, grid shape)."""
        import zarr

        return np.asarray(zarr.open_array(self.group_path(name) / "status_code", mode="r")[...])

    def verify(self, name: str) -> None:
        """Check that every chunk stored in group ``name`` reads back (its checksum
        included), and that each committed batch's chunk files are the ones it wrote (their
        digests, :data:`granex.sweep._chunks.DIGEST`: a chunk deleted, or swapped with
        another batch's, is found; groups written before the digests are not checked so).

        Raises
        ------
        ValueError
            Naming the first chunk that does not decode or is not its batch's, and the
            status chunks to remove so that the next run computes those batches again.
        """
        import zarr

        root = self.group_path(name)
        group = zarr.open_group(root, mode="r")
        status = group["status_code"]
        arrays = dict(group.arrays())

        def commit_of(coords: tuple[int, ...]) -> Path:
            return root / "status_code" / status.metadata.encode_chunk_key(
                coords[:status.ndim])

        for var, array in sorted(arrays.items()):
            # one chunk per batch (the digests: one chunk per batch, at the batch's position)
            batched = var == DIGEST or array.chunks[:status.ndim] == status.chunks
            grid = [-(-n // c) for n, c in zip(array.shape, array.chunks, strict=True)]
            for coords in np.ndindex(*grid):
                chunk = root / var / array.metadata.encode_chunk_key(coords)
                commit = commit_of(coords) if batched else None
                if not chunk.is_file() or (commit is not None and not commit.is_file()):
                    continue  # not stored, or of a batch the next run computes again
                try:
                    array.blocks[coords]
                except Exception as exc:  # zarr's and the codecs' errors: any means damage
                    remedy = (f"remove {str(commit)!r} and rerun to compute its batch again"
                              if commit is not None else
                              "rerun the sweep into a new directory")
                    raise ValueError(f"the store {str(self.path)!r} holds a damaged chunk "
                                     f"{str(chunk)!r} ({type(exc).__name__}: {exc}): "
                                     f"{remedy}") from None
        digests = arrays.get(DIGEST)
        if digests is not None:
            self._check_digests(root, arrays, digests, commit_of)

    def _check_digests(self, root: Path, arrays: Mapping[str, Any], digests: Any,
                       commit_of) -> None:
        """Every committed batch's chunk files against the digests it wrote (verify)."""
        status = arrays["status_code"]
        names = list(digests.attrs["arrays"])
        wrong: list[tuple[Path, Path]] = []  # (the chunk, its batch's status chunk)
        for coords in np.ndindex(*status.cdata_shape):
            commit = commit_of(coords)
            if not commit.is_file():
                continue
            at = (*coords, 0)
            if not (root / DIGEST / digests.metadata.encode_chunk_key(at)).is_file():
                wrong.append((root / DIGEST / digests.metadata.encode_chunk_key(at), commit))
                continue
            for var, want in zip(names, np.asarray(digests.blocks[at]).ravel(), strict=True):
                array = arrays.get(var)
                key = (*coords, *(0,) * (array.ndim - len(coords))) if array is not None \
                    else coords
                chunk = root / var / (array.metadata.encode_chunk_key(key)
                                      if array is not None else "")
                data = chunk.read_bytes() if array is not None and chunk.is_file() else None
                if chunk_digest(coords, var, data) != int(want):
                    wrong.append((chunk, commit))
                    break
        if wrong:
            chunk, _ = wrong[0]
            commits = [str(c) for _, c in wrong]
            listed = ", ".join(repr(c) for c in commits[:4])
            more = f" and {len(commits) - 4} more" if len(commits) > 4 else ""
            raise ValueError(
                f"the store {str(self.path)!r} holds chunk {str(chunk)!r}, which is not the "
                f"one its batch wrote (changed, deleted, or swapped with another batch's; "
                f"{len(wrong)} batch(es) in all): remove {listed}{more} and rerun to compute "
                f"{'its batch' if len(wrong) == 1 else 'those batches'} again")

    def delete_group(self, name: str) -> None:
        shutil.rmtree(self.group_path(name), ignore_errors=True)


def open_results(path: str | os.PathLike):
    """The results of a sweep store as one lazy (Dask-backed) ``xarray.Dataset``.

    Parameters
    ----------
    path : str or path
        The store directory (the sweep's ``output``).

    Returns
    -------
    xarray.Dataset
        ``xarray.open_zarr`` of the store's group. Dimensions: the sweep's axes
        (coordinates: their values) then ``replicate``; a non-scalar result named ``x``
        adds dimensions ``x_dim_0``, ... Variables: each result of the point function;
        ``status`` ("done", "failed", or "missing" for a point not yet computed);
        ``error`` (the failure's ``Type: message``, else ""); ``traceback``; ``warnings``
        (the warnings a point emitted, one per line). Float results are NaN, strings "",
        where a point is missing or failed; integer and boolean results become float64
        with NaN there (they keep their dtype when every point is done). Data are read
        when used (``.load()``, ``.values``, a reduction), chunk by chunk: a sweep larger
        than the memory opens at once. Attributes: ``kind``, ``root_seed``,
        ``replicates``, ``fixed`` (canonical JSON), ``granex_version``, ``n_done``.

    Raises
    ------
    ValueError
        If ``path`` is not a store of this format (0.1 stores included), or its manifest is
        damaged (a missing key is named).

    Notes
    -----
    One file of the results: ``open_results(path).to_netcdf(...)`` writes the Dataset.
    """
    import xarray as xr

    store = Store(path)
    group = store.group_path(store.read_manifest().current.name)
    if not (group / "zarr.json").is_file():
        raise ValueError(f"the store {str(path)!r} lacks its group {group.name!r}: the store "
                         "is damaged; rerun the sweep into a new directory")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=UserWarning)  # zarr's consolidated-v3 note
        ds = xr.open_zarr(group, consolidated=True, chunks={}, drop_variables=[DIGEST])
    codes = ds["status_code"]
    names = np.array(STATUS_NAMES)
    status = xr.apply_ufunc(lambda c: names[c], codes, dask="parallelized",
                            output_dtypes=[names.dtype])
    n_done = int(np.count_nonzero(store.read_status(group.name) == 1))  # 1 byte per point
    if n_done < codes.size:
        done = codes == 1
        for name, var in ds.data_vars.items():
            if name != "status_code" and var.dtype.kind in "biu":
                ds[name] = var.where(done)
    ds = ds.drop_vars("status_code").assign(status=status)
    ds.attrs["n_done"] = n_done
    return ds
