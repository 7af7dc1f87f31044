"""The one material builder: a TOML file and/or parameters -> an ExtremeEventModel.

``granex model``, ``granex simulate`` and the sweep kinds (:mod:`granex.sweep.kinds`) all build
their model here, so a material file, a command-line flag and a sweep parameter of the same
name mean the same thing:

- Every material parameter overrides :func:`granex.model.default_material`: ``a0`` [m],
  ``theta_el``, ``theta_f`` [rad], ``n`` (fluctuations per cycle), ``coupling`` (``"fixed"``,
  ``"walk"`` or ``"rate"``), ``rate`` [1/s] (fluctuations per second, coupling ``"rate"``),
  ``attempt`` (``"cycle"`` or a time [s]), ``gamma_f``, ``g`` [m/s^2].
- The parent law by name, ``parent`` (``"gaussian"``, ``"stretched_exponential"`` with its
  shape ``beta``, ``"laplace"``, ``"student_t"`` with ``nu``); a shape given alone keeps the
  default material's parent.
- ``coupling = "walk"`` without ``n``: the walk sets the number of fluctuations itself
  (N = (a_s - a0)/a0), so the default material's ``n`` is dropped; an ``n`` given together
  with the walk is an error of the model. ``coupling = "rate"`` likewise drops ``n``
  (n = rate/f_s) and, unless ``attempt`` is given, sets the per-cycle attempt it needs.

In a file, lengths, angles and times may carry units (``"18.8nm"``, ``"0.1mrad"``); an
optional ``[shaking]`` table gives the shaking condition of ``granex simulate``
(:data:`SHAKING_KEYS`: ``a_s``, ``f_s``, the names of the core and of a sweep file; the
spellings of ``granex simulate``'s flags, ``amplitude`` and ``frequency``, are accepted as
aliases, :data:`SHAKING_ALIASES`).
"""

from __future__ import annotations

import dataclasses
import difflib
import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from granex import evt, io, model
from granex.errors import InputFileError
from granex.units import parse_quantity

__all__ = ["MATERIAL_KEYS", "MATERIAL_PARAMETERS", "PARENT_PARAMETERS", "SHAKING_ALIASES",
           "SHAKING_KEYS", "read_material_file", "build_model"]

#: parameters of :class:`granex.model.ExtremeEventModel` a material may override -> SI unit of
#: a quantity (None: as is)
_MODEL_KEYS: dict[str, str | None] = {
    "a0": "m", "theta_el": "rad", "theta_f": "rad", "n": None, "coupling": None,
    "attempt": "s", "gamma_f": None, "g": None, "rate": "Hz",
}
MATERIAL_PARAMETERS: tuple[str, ...] = tuple(_MODEL_KEYS)
#: the parent law by name and its shapes (the fields of the parents of :data:`granex.evt.PARENTS`)
PARENT_PARAMETERS: tuple[str, ...] = ("parent", *dict.fromkeys(
    f.name for parent in evt.PARENTS.values() for f in dataclasses.fields(parent) if f.init))

#: keys of a material file's ``[material]`` table (the material parameters of ``granex model``,
#: ``granex simulate`` and a sweep) -> SI unit of a quantity (None: as is)
MATERIAL_KEYS: dict[str, str | None] = {**_MODEL_KEYS, **dict.fromkeys(PARENT_PARAMETERS)}
#: keys of a material file's ``[shaking]`` table, the same as a sweep's parameters and the
#: core's arguments -> SI unit (``seed`` is an integer)
SHAKING_KEYS: dict[str, str] = {"a_s": "m", "f_s": "Hz", "duration": "s",
                                "sample_rate": "Hz", "jump": "rad", "sensor_noise": "rad"}
#: other spellings a ``[shaking]`` table accepts (those of ``granex simulate``'s flags)
SHAKING_ALIASES: dict[str, str] = {"amplitude": "a_s", "frequency": "f_s"}


def read_material_file(path: str | os.PathLike) -> dict[str, Any]:
    """Read a TOML material file: a ``[material]`` table (or top-level keys), SI values.

    Keys: ``a0`` (length, e.g. ``"18.8nm"``), ``theta_el``, ``theta_f`` (angles, e.g.
    ``"0.1mrad"``), ``n`` (fluctuations per cycle), ``parent`` (``"gaussian"``,
    ``"stretched_exponential"`` with ``beta``, ``"laplace"``, ``"student_t"`` with ``nu``),
    ``coupling`` (``"fixed"``/``"walk"``/``"rate"``), ``rate`` (fluctuations per second, e.g.
    ``"2kHz"``, for coupling ``"rate"``), ``attempt`` (``"cycle"`` or a time), ``gamma_f``,
    ``g``. An optional ``[shaking]`` table may give ``a_s`` (alias ``amplitude``), ``f_s``
    (alias ``frequency``), ``duration``, ``sample_rate``, ``jump``, ``sensor_noise``, ``seed``
    for ``granex simulate``.

    Returns
    -------
    dict
        The material keys and the shaking keys, values in SI units, for :func:`build_model`
        (which ignores the shaking keys).

    Raises
    ------
    FileNotFoundError
        No such file.
    granex.errors.InputFileError
        Not a regular file, not valid TOML, an unknown table or key (a misspelt ``[materail]``
        is an error, not ignored), material keys both at the top level and in ``[material]``,
        a ``material`` or ``shaking`` that is not a table, or a seed that is not an integer.
    """
    p = io.check_input_file(path, what="material file")
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{str(p)!r} is not valid TOML ({exc})",
                             "see 'granex simulate --help' for the format") from exc
    table, shaking = _split_tables(doc, p)
    out: dict[str, Any] = {}
    for key, value in table.items():
        if key not in MATERIAL_KEYS:
            close = difflib.get_close_matches(key, list(MATERIAL_KEYS), n=1)
            raise InputFileError(f"{str(p)!r}: unknown material key {key!r}"
                                 + (f" (did you mean {close[0]!r}?)" if close else ""),
                                 f"known keys: {', '.join(MATERIAL_KEYS)}")
        unit = MATERIAL_KEYS[key]
        if key == "attempt" and value == "cycle":
            out[key] = "cycle"
        elif unit is not None:
            out[key] = parse_quantity(value, unit, name=key)
        else:
            out[key] = value
    for key, value in shaking.items():
        key = SHAKING_ALIASES.get(key, key)
        if key in out:
            raise InputFileError(f"{str(p)!r}: [shaking] gives {key} twice (an alias: "
                                 f"{', '.join(f'{a} = {k}' for a, k in SHAKING_ALIASES.items())})",
                                 f"keep one {key}")
        if key == "seed":
            if isinstance(value, bool) or not isinstance(value, int):
                raise InputFileError(f"{str(p)!r}: seed must be an integer, got {value!r}",
                                     "e.g. seed = 1")
            out["seed"] = value
        elif key in SHAKING_KEYS:
            out[key] = parse_quantity(value, SHAKING_KEYS[key], name=key)
        else:
            known = [*SHAKING_KEYS, "seed", *SHAKING_ALIASES]
            close = difflib.get_close_matches(key, known, n=1)
            raise InputFileError(f"{str(p)!r}: unknown shaking key {key!r}"
                                 + (f" (did you mean {close[0]!r}?)" if close else ""),
                                 f"known keys: {', '.join(known)}")
    return out


def _split_tables(doc: dict[str, Any], p: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """The ``[material]`` and ``[shaking]`` tables of a material file, strictly.

    The material keys are either top-level or in a ``[material]`` table, not both; the only
    tables are ``[material]`` and ``[shaking]`` (a misspelt one is an error, not ignored).
    """
    hint = "a material file has a [material] table and an optional [shaking] table"
    for name in ("material", "shaking"):
        if name in doc and not isinstance(doc[name], dict):
            value = doc[name]
            if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
                got = f"an array of tables [[{name}]]"
            else:
                got = f"{type(value).__name__} {value!r:.40}"
            raise InputFileError(f"{str(p)!r}: {name} must be a table [{name}], got {got}",
                                 hint)
    unknown = [k for k, v in doc.items() if isinstance(v, (dict, list)) and k not in
               ("material", "shaking") and k not in MATERIAL_KEYS]
    if unknown:
        close = difflib.get_close_matches(unknown[0], ["material", "shaking"], n=1)
        raise InputFileError(f"{str(p)!r}: unknown table [{unknown[0]}]"
                             + (f" (did you mean [{close[0]}]?)" if close else ""), hint)
    top = {k: v for k, v in doc.items() if k not in ("material", "shaking")}
    if "material" in doc and top:
        raise InputFileError(f"{str(p)!r}: key(s) {', '.join(map(repr, top))} outside the "
                             "[material] table", "put every material key inside [material]")
    return (doc["material"] if "material" in doc else top), doc.get("shaking", {})


def build_model(params: Mapping[str, Any] | None = None, *,
                file: str | os.PathLike | None = None) -> model.ExtremeEventModel:
    """The ExtremeEventModel of ``file`` and ``params``: the default material, overridden.

    Parameters
    ----------
    params : mapping, optional
        Material parameters (:data:`MATERIAL_PARAMETERS`, :data:`PARENT_PARAMETERS`) in SI
        units; a value of None means "not given". Other keys (the shaking condition, a sweep's
        analysis settings) are ignored.
    file : path-like, optional
        A TOML material file (:func:`read_material_file`); ``params`` override it.

    Returns
    -------
    ExtremeEventModel

    Raises
    ------
    ValueError
        A shape (``beta``, ``nu``) that is not a number, an unknown parent, or parameters the
        model rejects.
    """
    given: dict[str, Any] = {}
    if file is not None:
        given.update(read_material_file(file))
    given.update({k: v for k, v in (params or {}).items() if v is not None})
    base = model.default_material()
    changes: dict[str, Any] = {k: given[k] for k in MATERIAL_PARAMETERS if k in given}
    if changes.get("coupling") in ("walk", "rate") and "n" not in changes:
        changes["n"] = None  # the walk sets N(a_s) itself, the rate n = rate/f_s
    if changes.get("coupling") == "rate" and "attempt" not in changes:
        changes["attempt"] = "cycle"  # the rate counts fluctuations per cycle
    if any(k in given for k in PARENT_PARAMETERS):
        shape = {}
        for key in PARENT_PARAMETERS[1:]:
            if key in given:
                value = given[key]
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ValueError(f"{key} must be a number, got {value!r}")
                shape[key] = float(value)
        changes["parent"] = evt.get_parent(given.get("parent", base.parent.name), **shape)
    return dataclasses.replace(base, **changes)
