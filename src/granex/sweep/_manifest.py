"""The sweep store's manifest (``sweep.json``) as a typed record, checked when it is read.

A store's manifest names directories of the store (its groups) and arrays in them (the axes
and results); a manifest granex did not write, or one that was edited, must not make a run
read, write or delete anything outside the store. :meth:`Manifest.from_json` therefore checks
every field before the record exists: a group name is ``grid-<16 hex>.zarr`` (what granex
names them; no separator, no ``..``), an axis or result name one path component, a spec the
shape :meth:`granex.sweep.Sweep.spec` writes. A field that fails gets one line naming it.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["GROUP_NAME", "OLD_FORMATS", "STORE_FORMAT", "Grid", "Manifest", "ManifestError",
           "group_name"]

STORE_FORMAT = "granex-sweep-3"  # 3: one Zarr group, chunk per batch (2: netCDF per point)
OLD_FORMATS = ("granex-sweep-1", "granex-sweep-2")
#: the name of a grid's group: what :func:`group_name` makes, and all a manifest may name
GROUP_NAME = re.compile(r"grid-[0-9a-f]{16}\.zarr")

Schema = tuple[tuple[str, str, tuple[int, ...]], ...]


class ManifestError(ValueError):
    """A manifest field that is missing or malformed (the message names it)."""


def group_name(digest: str) -> str:
    """The group name of a grid whose identity hashes to ``digest`` (hex)."""
    return f"grid-{digest[:16]}.zarr"


@dataclass(frozen=True)
class Grid:
    """One grid of the store: its group, its sweep spec and its layout.

    ``sweep``: the spec (:meth:`granex.sweep.Sweep.spec`) the group's points were computed
    for; ``schema``: ``(name, dtype, per-point shape)`` of each result; ``chunks``: the batch
    shape (empty for an earlier grid, whose layout the manifest does not keep).
    """

    name: str
    sweep: Mapping[str, Any]
    granex_version: str
    schema: Schema
    batch_size: int
    chunks: tuple[int, ...] = ()

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid's shape: the axes' lengths, then the replicates."""
        return (*(len(v) for v in self.sweep["axes"].values()), self.sweep["replicates"])

    def schema_json(self) -> list:
        return [[n, d, list(e)] for n, d, e in self.schema]


@dataclass(frozen=True)
class Manifest:
    """``sweep.json``: the store's current grid and the earlier grids it still reuses."""

    current: Grid
    previous: tuple[Grid, ...] = ()

    @property
    def grids(self) -> tuple[Grid, ...]:
        """The current grid, then the earlier ones."""
        return (self.current, *self.previous)

    def to_json(self) -> dict[str, Any]:
        """The manifest as written (the format of granex-sweep-3)."""
        c = self.current
        return {"format": STORE_FORMAT, "granex_version": c.granex_version,
                "sweep": dict(c.sweep),
                "group": {"name": c.name, "chunks": list(c.chunks),
                          "schema": c.schema_json(), "batch_size": c.batch_size},
                "previous": [{"name": p.name, "sweep": dict(p.sweep),
                              "granex_version": p.granex_version, "schema": p.schema_json(),
                              "batch_size": p.batch_size} for p in self.previous]}

    @classmethod
    def from_json(cls, raw: Any, where: str) -> Manifest:
        """The record of a parsed ``sweep.json`` (``where``: its path, for the messages).

        Raises
        ------
        ManifestError
            Naming the first key that is missing or malformed.
        """
        top = _table(raw, "", {"format": str, "granex_version": str, "sweep": dict,
                               "group": dict, "previous": list}, where)
        group = _table(top["group"], "group.", {"name": str, "chunks": list, "schema": list,
                                                "batch_size": int}, where)
        sweep = _spec(top["sweep"], "sweep.", where)
        chunks = group["chunks"]
        if len(chunks) != len(sweep["axes"]) + 1 or not all(
                _count(c) for c in chunks):
            raise _bad("group.chunks", where, "one positive integer per axis and replicate")
        current = Grid(name=_name(group["name"], "group.name", where), sweep=sweep,
                       granex_version=top["granex_version"],
                       schema=_schema(group["schema"], "group.schema", where),
                       batch_size=_size(group["batch_size"], "group.batch_size", where),
                       chunks=tuple(chunks))
        previous = []
        for i, entry in enumerate(top["previous"]):
            at = f"previous[{i}]."
            p = _table(entry, at, {"name": str, "sweep": dict, "granex_version": str,
                                   "schema": list, "batch_size": int}, where)
            previous.append(Grid(name=_name(p["name"], at + "name", where),
                                 sweep=_spec(p["sweep"], at + "sweep.", where),
                                 granex_version=p["granex_version"],
                                 schema=_schema(p["schema"], at + "schema", where),
                                 batch_size=_size(p["batch_size"], at + "batch_size", where)))
        names = [g.name for g in (current, *previous)]
        if len(set(names)) != len(names):
            raise _bad("previous", where, "each grid's group once, none the current one")
        return cls(current=current, previous=tuple(previous))


# -- the checks ----------------------------------------------------------------------------
def _bad(key: str, where: str, what: str, missing: bool = False) -> ManifestError:
    verb = "lacks" if missing else "has a malformed"
    return ManifestError(f"the manifest {where!r} {verb} key {key!r}: the store is damaged or "
                         f"was not written by granex ({what}); rerun the sweep into a new "
                         "directory")


def _table(table: Any, at: str, keys: Mapping[str, type], where: str) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise _bad(at.rstrip(".") or "format", where, "a JSON object")
    for key, kind in keys.items():
        value = table.get(key)
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise _bad(at + key, where, f"a JSON {_JSON_NAMES[kind]}", key not in table)
    return table


_JSON_NAMES = {str: "string", dict: "object", list: "array", int: "integer"}


def _count(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 1


def _size(value: int, key: str, where: str) -> int:
    if not _count(value):
        raise _bad(key, where, "an integer >= 1")
    return value


def _name(name: str, key: str, where: str) -> str:
    if not GROUP_NAME.fullmatch(name):
        raise _bad(key, where, f"{name[:80]!r} is not a group name granex writes "
                               "(grid-<16 hex digits>.zarr)")
    return name


def _component(name: Any) -> bool:
    """Whether ``name`` is one plain path component (an array of a group)."""
    return (isinstance(name, str) and bool(name) and name not in (".", "..")
            and not any(c in name for c in "/\\\0"))


def _spec(spec: dict, at: str, where: str) -> dict[str, Any]:
    _table(spec, at, {"kind": str, "axes": dict, "fixed": dict, "replicates": int,
                      "root_seed": int}, where)
    for name, values in spec["axes"].items():
        if not _component(name):
            raise _bad(at + "axes", where, f"axis name {name[:80]!r} is not a plain name")
        if not isinstance(values, list) or not values:
            raise _bad(f"{at}axes.{name}", where, "a non-empty array of values")
    if set(spec["axes"]) & set(spec["fixed"]):
        raise _bad(at + "fixed", where, "no parameter both fixed and an axis")
    _size(spec["replicates"], at + "replicates", where)
    if spec["root_seed"] < 0:
        raise _bad(at + "root_seed", where, "an integer >= 0")
    return spec


def _schema(schema: list, key: str, where: str) -> Schema:
    out = []
    for entry in schema:
        ok = (isinstance(entry, list) and len(entry) == 3 and _component(entry[0])
              and isinstance(entry[1], str) and isinstance(entry[2], list)
              and all(isinstance(n, int) and not isinstance(n, bool) and n >= 0
                      for n in entry[2]))
        if ok:
            try:
                np.dtype(entry[1])
            except (TypeError, ValueError):
                ok = False
        if not ok:
            raise _bad(key, where, "[name, dtype, per-point shape] per result, got "
                                   f"{str(entry)[:80]}")
        out.append((entry[0], entry[1], tuple(entry[2])))
    return tuple(out)
