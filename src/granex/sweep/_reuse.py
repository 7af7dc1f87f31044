"""Reusing the points an earlier grid of the same sweep computed: which, and copying them.

When a sweep's grid changes (axes extended, a fixed parameter made an axis, ...), the store
keeps the earlier grid's group; :func:`source_map` says how the new grid's indices map onto
it, and :func:`copy_from` copies a batch's stored points from it instead of computing them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from granex.sweep._spec import canonical_json
from granex.sweep._store import STRING_VARIABLES

__all__ = ["copy_from", "lost_points", "source_map"]


def source_map(new_spec: Mapping[str, Any], old_spec: Mapping[str, Any]) -> tuple | None:
    """``(dims, constraints)``: how a new grid's points map onto an old grid's (:class:`Source`).

    ``None`` when no point can be shared: a point is the same when its kind, root seed and
    parameters (fixed and axis values, compared as canonical JSON: ``1`` is not ``1.0``)
    are; the granex version is compared by the caller.
    """
    if old_spec["kind"] != new_spec["kind"] or old_spec["root_seed"] != new_spec["root_seed"]:
        return None
    new_axes, old_axes = new_spec["axes"], old_spec["axes"]
    new_fixed, old_fixed = new_spec["fixed"], old_spec["fixed"]
    if set(new_axes) | set(new_fixed) != set(old_axes) | set(old_fixed):
        return None
    new_dims = list(new_axes)
    dims: list[tuple[int | None, Any]] = []
    constraints: list[tuple[int, Any]] = []
    for name, values in old_axes.items():
        lookup = {canonical_json(v): i for i, v in enumerate(values)}
        if name in new_axes:
            table = np.array([lookup.get(canonical_json(v), -1) for v in new_axes[name]],
                             dtype=np.int64)
            if (table < 0).all():
                return None
            dims.append((new_dims.index(name), table))
        else:
            i = lookup.get(canonical_json(new_fixed[name]), -1)
            if i < 0:
                return None
            dims.append((None, i))
    for name, value in old_fixed.items():
        if name in new_fixed:
            if canonical_json(new_fixed[name]) != canonical_json(value):
                return None
        else:  # an axis now: only its value equal to the old fixed one is shared
            ok = np.array([canonical_json(v) == canonical_json(value) for v in new_axes[name]])
            if not ok.any():
                return None
            constraints.append((new_dims.index(name), np.where(ok, 0, -1)))
    replicates = min(new_spec["replicates"], old_spec["replicates"])
    dims.append((len(new_dims), np.where(np.arange(new_spec["replicates"]) < replicates,
                                         np.arange(new_spec["replicates"]), -1)))
    return tuple(dims), tuple(constraints)


def lost_points(new_spec: Mapping[str, Any], version: str,
                grids: Sequence[tuple[Mapping[str, Any], str, np.ndarray]]) -> tuple[int, int]:
    """``(lost, stored)``: the stored points of ``grids`` that a new grid does not share.

    ``grids``: ``(spec, granex version, status codes)`` of each group of a store. A point is
    stored when its code is not 0 (done or failed) and counted once however many groups hold
    it; it is shared when the new grid has a point of the same kind, root seed, granex
    version, parameters (canonical JSON, as :func:`source_map` compares them) and replicate.
    Those not shared are deleted once the new grid is complete.
    """
    vocabulary: dict[str, int] = {}

    def code(value: Any) -> int:
        return vocabulary.setdefault(canonical_json(value), len(vocabulary))

    def world(spec: Mapping[str, Any], ver: str) -> tuple[str, list[str]]:
        names = sorted(set(spec["axes"]) | set(spec["fixed"]))
        return canonical_json([spec["kind"], spec["root_seed"], ver, names]), names

    rows: dict[str, list[np.ndarray]] = {}
    for spec, ver, codes in grids:
        at = np.nonzero(codes)
        if not at[0].size:
            continue
        key, names = world(spec, ver)
        axes = list(spec["axes"])
        columns = [np.array([code(v) for v in spec["axes"][n]])[at[axes.index(n)]]
                   if n in spec["axes"] else np.full(at[0].size, code(spec["fixed"][n]))
                   for n in names]
        rows.setdefault(key, []).append(np.column_stack([*columns, at[-1]]))
    new_key, new_names = world(new_spec, version)
    lost = stored = 0
    for key, parts in rows.items():
        points = np.unique(np.concatenate(parts), axis=0)
        stored += len(points)
        if key != new_key:
            lost += len(points)
            continue
        shared = points[:, -1] < new_spec["replicates"]
        for j, name in enumerate(new_names):
            if name in new_spec["axes"]:
                shared &= np.isin(points[:, j], [code(v) for v in new_spec["axes"][name]])
            else:
                shared &= points[:, j] == code(new_spec["fixed"][name])
        lost += int(np.count_nonzero(~shared))
    return lost, stored


def copy_from(group, schema, sel_dims, positions, out, statuses, strings,
               keep: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Copy stored points into the batch's arrays; the positions copied.

    ``sel_dims``: per stored dimension, the stored index of each candidate position (a
    Cartesian product of per-dimension sets, so one orthogonal read gets them all).
    """
    uniques = [np.unique(c) for c in sel_dims]
    where = tuple(np.searchsorted(u, c) for u, c in zip(uniques, sel_dims, strict=True))
    box = tuple(u for u in uniques)
    codes = np.asarray(group["status_code"].get_orthogonal_selection(box))[where]
    use = keep(codes)
    if not use.any():
        return positions[:0]
    at = tuple(w[use] for w in where)
    chosen = positions[use]
    statuses[chosen] = codes[use]
    for name in STRING_VARIABLES:
        strings[name][chosen] = np.asarray(
            group[name].get_orthogonal_selection(box), dtype=object)[at]
    for name, _, extra in schema:
        sel = box + tuple(slice(None) for _ in extra)
        out[name][chosen] = np.asarray(group[name].get_orthogonal_selection(sel))[at]
    return chosen


# -- one batch ------------------------------------------------------------------------------
