"""A sweep's description: grid axes, the computation per point, fixed parameters, seeds.

A :class:`Sweep` is a frozen value. Its points are the Cartesian product of the axes (in the
order the axes were given) times ``replicates``. Each point has

- ``params``: the fixed parameters updated with the point's axis values (what the point
  function receives);
- ``key``: the SHA-256 of the canonical JSON of (kind, params, replicate, root seed, granex
  version): the point's identity (the store matches the same identity by its parts: a
  changed grid reuses a point whose kind, parameters, replicate, root seed and version are
  those of a stored one);
- a seed: ``SeedSequence(root_seed, spawn_key=words of SHA-256(kind, params, replicate))``, so
  a point's random stream depends on what the point *is*, never on where, when or in which
  batch it ran.

Grids are limited to :data:`MAX_POINTS` points, checked from the axes' lengths before any
axis is expanded.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import tomllib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import granex
from granex.sweep._cluster import check_cluster_config
from granex.sweep.points import get_point_kind

__all__ = ["MAX_POINTS", "RESERVED_NAMES", "TOML_KEYS", "Point", "Sweep", "canonical_json",
           "expand_axis", "grid_size", "kind_id", "load_sweep", "point_identity",
           "point_spawn_key"]

#: Names the store uses for its own coordinates and variables: not allowed as axis names.
RESERVED_NAMES = ("replicate", "status", "status_code", "error", "traceback", "warnings",
                  "point_key")

#: Top-level keys a sweep TOML file may contain.
TOML_KEYS = ("kind", "axes", "fixed", "replicates", "root_seed", "output", "cluster")

#: The most points (grid points times replicates) a sweep may have: checked before any axis
#: is expanded, so a typo such as ``num = 100000000`` is refused at once instead of filling
#: the memory. (The store keeps one status byte per point and the manifest every axis value.)
MAX_POINTS = 10_000_000

#: Largest sweep TOML file read [bytes] (a spec is a few lines; its lists are axis values).
MAX_SPEC_BYTES = 64 * 2**20


def canonical_json(value: Any) -> str:
    """JSON text of ``value`` with sorted keys and no whitespace: equal values, equal text.

    Floats are written with Python's shortest round-trip repr, so the text identifies the
    value exactly. Non-finite floats are rejected (they have no JSON spelling).
    """
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False)


def _plain(name: str, value: Any) -> Any:
    """``value`` as plain JSON-able Python data (numpy scalars unwrapped, tuples as lists)."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
        return value
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, list | tuple):
        return [_plain(f"{name}[{i}]", v) for i, v in enumerate(value)]
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ValueError(f"{name} must have string keys, got {k!r}")
            out[k] = _plain(f"{name}.{k}", v)
        return out
    raise ValueError(
        f"{name} must be a number, a string, a boolean, or a list/table of those; "
        f"got {value!r} of type {type(value).__name__}")


def expand_axis(name: str, spec: Any) -> tuple:
    """The values of one grid axis.

    Parameters
    ----------
    name : str
        The axis name (used in error messages).
    spec : sequence or mapping
        Either the values themselves (numbers, strings or booleans, all of one type, no
        repeats), or a table ``{start, stop, num, log=False}``: ``num`` values from ``start``
        to ``stop`` inclusive, evenly spaced (``numpy.linspace``) or, with ``log = true``,
        evenly spaced in log (``numpy.geomspace``, start and stop > 0), rounded to 12
        significant digits so that ranges sharing grid points share their exact values
        (points are matched by exact parameter values).

    Returns
    -------
    tuple
        The axis values as Python scalars, shape (num,).
    """
    if isinstance(spec, Mapping):
        unknown = set(spec) - {"start", "stop", "num", "log"}
        if unknown:
            raise ValueError(f"axis {name!r}: unknown key(s) {sorted(unknown)}; a range is "
                             "{start, stop, num, log}")
        missing = {"start", "stop", "num"} - set(spec)
        if missing:
            raise ValueError(f"axis {name!r}: a range needs start, stop and num; missing "
                             f"{sorted(missing)}")
        start, stop, num = spec["start"], spec["stop"], spec["num"]
        log = spec.get("log", False)
        for k, v in (("start", start), ("stop", stop)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"axis {name!r}: {k} must be a finite number, got {v!r}")
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise ValueError(f"axis {name!r}: num must be an integer >= 1, got {num!r}")
        if num > MAX_POINTS:
            raise ValueError(f"axis {name!r}: num = {num} is above the limit of a sweep, "
                             f"{MAX_POINTS} points (MAX_POINTS): split the sweep")
        if not isinstance(log, bool):
            raise ValueError(f"axis {name!r}: log must be true or false, got {log!r}")
        if log:
            if not (start > 0 and stop > 0):
                raise ValueError(f"axis {name!r}: a log range needs start > 0 and stop > 0, "
                                 f"got start={start!r}, stop={stop!r}")
            values = np.geomspace(float(start), float(stop), num)
        else:
            values = np.linspace(float(start), float(stop), num)
        # 12 significant digits: the same grid point of two ranges (say num = 5 and num = 9)
        # gets the same value, hence the same key, despite rounding in linspace/geomspace
        spec = [float(f"{v:.12g}") for v in values]
        spec[0] = float(start)
        if num > 1:
            spec[-1] = float(stop)
    elif isinstance(spec, str | bytes) or not isinstance(spec, Sequence | np.ndarray):
        raise ValueError(f"axis {name!r} must be a list of values or a table "
                         f"{{start, stop, num, log}}, got {spec!r}")
    values = tuple(_plain(f"axis {name!r}", v) for v in spec)
    if len(values) == 0:
        raise ValueError(f"axis {name!r} has no values")
    kinds = {_value_type(name, v) for v in values}
    if len(kinds) > 1:
        raise ValueError(f"axis {name!r} mixes value types {sorted(kinds)}: use one type")
    if len(set(values)) != len(values):
        repeated = sorted({v for v in values if values.count(v) > 1}, key=repr)
        raise ValueError(f"axis {name!r} repeats the value(s) {repeated}")
    return values


def _axis_length(spec: Any) -> int | None:
    """The number of values of an axis spec without expanding it (None when not evident)."""
    if isinstance(spec, Mapping):
        num = spec.get("num")
        return num if isinstance(num, int) and not isinstance(num, bool) else None
    if isinstance(spec, Sequence | np.ndarray) and not isinstance(spec, str | bytes):
        return len(spec)
    return None


def grid_size(axes: Mapping[str, Any], replicates: int) -> int:
    """Points of a grid (axes' lengths times replicates), refused above :data:`MAX_POINTS`.

    Reads only the axes' lengths (a range's ``num``), so nothing is allocated for a grid
    that is too large. Axes whose length is not evident count as 1 (their own check comes
    with their expansion).

    Raises
    ------
    ValueError
        Naming the grid's size, its factors and the limit.
    """
    lengths = {name: _axis_length(spec) or 1 for name, spec in axes.items()}
    total = math.prod(lengths.values()) * replicates
    if total > MAX_POINTS:
        factors = " x ".join(f"{n} {name}" for name, n in lengths.items())
        raise ValueError(f"the sweep has {total} points ({factors} x {replicates} replicates), "
                         f"above the limit of {MAX_POINTS} (MAX_POINTS): split it into "
                         "several sweeps")
    return total


def _value_type(name: str, value: Any) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    raise ValueError(f"axis {name!r}: values must be numbers, strings or booleans, "
                     f"got {value!r}")


@dataclass(frozen=True)
class Point:
    """One point of a sweep: where it sits in the grid and what it computes.

    Attributes
    ----------
    index : tuple of int
        Position in the grid, one entry per axis then the replicate.
    coords : dict
        Axis name -> value at this point.
    replicate : int
        Replicate number, 0 .. replicates - 1.
    params : dict
        The full parameters passed to the point function (fixed updated with coords).
    key : str
        64 hex digits identifying the point in the store.
    entropy : int
        The sweep's root seed.
    spawn_key : tuple of int
        Eight 32-bit words derived from the point's identity.
    """

    index: tuple[int, ...]
    coords: dict[str, Any]
    replicate: int
    params: dict[str, Any]
    key: str
    entropy: int
    spawn_key: tuple[int, ...]

    def seed_sequence(self) -> np.random.SeedSequence:
        """The point's ``numpy.random.SeedSequence``."""
        return np.random.SeedSequence(self.entropy, spawn_key=self.spawn_key)


def kind_id(kind: str | Callable) -> str:
    """The name a kind is hashed under: a registered name, or ``python:module.qualname``."""
    if isinstance(kind, str):
        return kind
    return f"python:{kind.__module__}.{kind.__qualname__}"


def point_identity(kind: str, params: Mapping[str, Any], replicate: int, root_seed: int,
                   version: str) -> tuple[str, tuple[int, ...]]:
    """(store key, seed spawn key) of one point; see the module docstring."""
    what = {"kind": kind, "params": params, "replicate": replicate}
    key_text = canonical_json({**what, "root_seed": root_seed, "granex": version})
    key = hashlib.sha256(key_text.encode()).hexdigest()
    digest = hashlib.sha256(canonical_json(what).encode()).digest()
    spawn_key = tuple(int(w) for w in np.frombuffer(digest, dtype="<u4"))
    return key, spawn_key


def point_spawn_key(kind: str, params: Mapping[str, Any], replicate: int) -> tuple[int, ...]:
    """The seed spawn key of one point (the second half of :func:`point_identity`)."""
    what = {"kind": kind, "params": params, "replicate": replicate}
    digest = hashlib.sha256(canonical_json(what).encode()).digest()
    return tuple(int(w) for w in np.frombuffer(digest, dtype="<u4"))


@dataclass(frozen=True)
class Sweep:
    """A parameter sweep: a grid of points, the computation at each, and seeds.

    Parameters
    ----------
    kind : str or callable
        What each point computes: the name of a registered point kind (see
        :data:`granex.sweep.POINT_KINDS`: ``"model"``, ``"simulate"``, ``"fit"``, ...), or a
        function ``f(params: dict, seed: numpy.random.SeedSequence) -> dict`` of scalars and
        small arrays. A function must be importable on the workers (defined in an installed
        module), or its module registered with ``cloudpickle.register_pickle_by_value``.
    axes : mapping
        Axis name -> values (a list) or a range table ``{start, stop, num, log}`` (see
        :func:`expand_axis`). The grid is their Cartesian product, axes in the given order.
    fixed : mapping, optional
        Parameters shared by every point. An axis may not also be fixed.
    replicates : int, optional
        Independent repetitions of every grid point (each with its own seed). Default 1.
    root_seed : int, optional
        Non-negative entropy of every point's SeedSequence. Default 0.
    output : str or path, optional
        The store directory ``run_sweep`` writes to unless told otherwise.
    cluster : mapping, optional
        How to start a cluster when no scheduler is given (the TOML ``[cluster]`` table,
        e.g. ``{kind = "slurm", jobs = 4, cores = 8, memory = "16GiB"}``; see
        :mod:`granex.sweep._cluster`). Not part of the points' identity.

    Notes
    -----
    The constructor validates and normalises: ``axes`` becomes a dict of tuples of Python
    scalars, ``fixed`` a dict of plain JSON-able values.
    """

    kind: str | Callable
    axes: Mapping[str, Any]
    fixed: Mapping[str, Any] = field(default_factory=dict)
    replicates: int = 1
    root_seed: int = 0
    output: str | os.PathLike | None = None
    cluster: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        if isinstance(self.kind, str):
            point_kind = get_point_kind(self.kind)
        elif callable(self.kind):
            point_kind = None
        else:
            raise ValueError(f"kind must be a registered kind name or a function, "
                             f"got {self.kind!r}")
        if not isinstance(self.axes, Mapping):
            raise ValueError(f"axes must be a mapping of axis name -> values, got {self.axes!r}")
        if isinstance(self.replicates, bool) or not isinstance(self.replicates, int | np.integer) \
                or self.replicates < 1:
            raise ValueError(f"replicates must be an integer >= 1, got {self.replicates!r}")
        grid_size(self.axes, int(self.replicates))  # before any axis is expanded
        axes = {}
        for name, spec in self.axes.items():
            if not isinstance(name, str) or not name:
                raise ValueError(f"axis names must be non-empty strings, got {name!r}")
            if name in RESERVED_NAMES:
                raise ValueError(f"axis name {name!r} is reserved by the store "
                                 f"({', '.join(RESERVED_NAMES)})")
            axes[name] = expand_axis(name, spec)
        if not isinstance(self.fixed, Mapping):
            raise ValueError(f"fixed must be a mapping of parameter name -> value, "
                             f"got {self.fixed!r}")
        fixed = _plain("fixed", self.fixed)
        both = sorted(set(axes) & set(fixed))
        if both:
            raise ValueError(f"parameter(s) {both} are both an axis and fixed: choose one")
        if isinstance(self.root_seed, bool) or not isinstance(self.root_seed, int | np.integer) \
                or self.root_seed < 0:
            raise ValueError(f"root_seed must be an integer >= 0, got {self.root_seed!r}")
        if point_kind is not None:
            point_kind.check_parameters(set(axes), set(fixed))
        object.__setattr__(self, "axes", axes)
        object.__setattr__(self, "fixed", fixed)
        object.__setattr__(self, "replicates", int(self.replicates))
        object.__setattr__(self, "root_seed", int(self.root_seed))
        if self.cluster is not None:
            object.__setattr__(self, "cluster", check_cluster_config(self.cluster))

    # -- construction from files -------------------------------------------------------
    @classmethod
    def from_dict(cls, spec: Mapping[str, Any], base_dir: str | os.PathLike | None = None,
                  ) -> Sweep:
        """A sweep from a mapping with the TOML file's keys (see :meth:`from_toml`).

        A relative ``output`` is taken relative to ``base_dir`` when given.
        """
        if not isinstance(spec, Mapping):
            raise ValueError(f"a sweep spec must be a table, got {spec!r}")
        unknown = sorted(set(spec) - set(TOML_KEYS))
        if unknown:
            raise ValueError(f"unknown key(s) {unknown} in the sweep spec; allowed: "
                             f"{', '.join(TOML_KEYS)}")
        for required in ("kind", "axes"):
            if required not in spec:
                raise ValueError(f"the sweep spec needs {required!r}")
        if not isinstance(spec["kind"], str):
            raise ValueError(f"kind must be a string, got {spec['kind']!r}")
        output = spec.get("output")
        if output is not None:
            if not isinstance(output, str):
                raise ValueError(f"output must be a path string, got {output!r}")
            if base_dir is not None and not os.path.isabs(output):
                output = str(Path(base_dir) / output)
        return cls(kind=spec["kind"], axes=spec["axes"], fixed=spec.get("fixed", {}),
                   replicates=spec.get("replicates", 1), root_seed=spec.get("root_seed", 0),
                   output=output, cluster=spec.get("cluster"))

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> Sweep:
        """Read a sweep from a TOML file.

        The file has ``kind`` (string), ``[axes]`` (name = list, or name = {start, stop,
        num, log}), optional ``[fixed]``, ``replicates``, ``root_seed`` and ``output`` (a
        directory, relative to the TOML file). Example::

            kind = "model"
            root_seed = 2003
            output = "fig1b"

            [fixed]
            f_s = 113.0

            [axes]
            a_s = { start = 2e-8, stop = 1e-6, num = 40, log = true }
            parent = ["gaussian", "laplace"]

            [cluster]                  # optional: used when no --scheduler is given
            kind = "slurm"             # a dask-jobqueue SLURMCluster (pip install granex[hpc])
            jobs = 4                   # batch jobs to start
            cores = 8
            memory = "16GiB"
            walltime = "02:00:00"

        Raises
        ------
        ValueError
            If the file is missing, is not valid TOML, or describes an invalid sweep.
        """
        from granex.io import check_input_file  # here: granex.io imports xarray

        path = Path(path)
        try:
            check_input_file(path, what="sweep file")  # a FIFO would hang, /dev/zero never end
        except FileNotFoundError as exc:
            raise ValueError(f"cannot read sweep file {str(path)!r}: No such file") from exc
        try:
            info = path.stat()
            if info.st_size > MAX_SPEC_BYTES:
                raise ValueError(f"sweep file {str(path)!r} has {info.st_size} bytes, more "
                                 f"than a sweep spec's limit of {MAX_SPEC_BYTES}")
            text = path.read_bytes()
        except OSError as exc:
            raise ValueError(f"cannot read sweep file {str(path)!r}: {exc.strerror}") from exc
        try:
            spec = tomllib.loads(text.decode("utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"{path}: malformed TOML: {exc}") from exc
        try:
            return cls.from_dict(spec, base_dir=path.parent)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from exc

    # -- the grid ----------------------------------------------------------------------
    @property
    def kind_id(self) -> str:
        """The kind's name in keys and in the store."""
        return kind_id(self.kind)

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape: one entry per axis, then the replicates."""
        return (*(len(v) for v in self.axes.values()), self.replicates)

    @property
    def dims(self) -> tuple[str, ...]:
        """Dimension names of the results: the axes, then ``"replicate"``."""
        return (*self.axes, "replicate")

    def __len__(self) -> int:
        return math.prod(self.shape)

    def points(self, version: str | None = None) -> Iterator[Point]:
        """The points in grid (C) order.

        Parameters
        ----------
        version : str, optional
            The granex version hashed into the keys; default ``granex.__version__``.
        """
        if version is None:
            version = granex.__version__
        names = list(self.axes)
        ranges = [range(len(v)) for v in self.axes.values()] + [range(self.replicates)]
        kid = self.kind_id
        for index in itertools.product(*ranges):
            coords = {n: self.axes[n][i] for n, i in zip(names, index[:-1], strict=True)}
            replicate = index[-1]
            params = {**self.fixed, **coords}
            key, spawn_key = point_identity(kid, params, replicate, self.root_seed, version)
            yield Point(index=tuple(index), coords=coords, replicate=replicate, params=params,
                        key=key, entropy=self.root_seed, spawn_key=spawn_key)

    def spec(self) -> dict[str, Any]:
        """The sweep as plain data (what the store's manifest records; no output path)."""
        return {"kind": self.kind_id, "axes": {k: list(v) for k, v in self.axes.items()},
                "fixed": dict(self.fixed), "replicates": self.replicates,
                "root_seed": self.root_seed}


def load_sweep(path: str | os.PathLike) -> Sweep:
    """Read a sweep TOML file: the same as :meth:`Sweep.from_toml`."""
    return Sweep.from_toml(path)
