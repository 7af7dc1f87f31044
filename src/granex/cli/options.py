"""What the commands share: quantities with units and the ``--force`` option (light: the
group imports it, so ``granex --help`` imports no numpy)."""

from __future__ import annotations

import re
from typing import Any

import click

__all__ = ["ANGLE", "FREQ", "LENGTH", "TIME", "UPSILON", "Quantity", "UpsilonQuantity"]


#: the --force option of the commands that write a results folder
_FORCE = click.option(
    "--force", is_flag=True,
    help="Write into an existing non-empty folder granex did not create (granex adds its "
         "files; a file of yours is never replaced).")


class Quantity(click.ParamType):
    """A number with a unit, converted to SI with :func:`granex.units.parse_quantity`.

    ``require_unit``: refuse a bare number. Lengths and angles need their unit on the command
    line: their values span the prefixes (``-a 0.6`` would be 0.6 m, not 0.6 um; ``--jump 1``
    1 rad, not 1 mrad); a frequency or a duration without one is in Hz or s.
    """

    name = "quantity"

    def __init__(self, unit: str, require_unit: bool = False) -> None:
        self.unit = unit
        self.require_unit = require_unit

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return {"m": "LENGTH", "Hz": "FREQ", "s": "TIME", "rad": "ANGLE"}[self.unit]

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None):
        if isinstance(value, float):
            return value
        from granex.units import parse_quantity  # lazy: numpy, not needed by --help

        name = param.opts[0] if param else None
        try:
            bare = float(value)  # a number alone, no unit
        except (TypeError, ValueError):
            bare = None
        if self.require_unit and bare is not None and bare != 0:
            example = {"m": "um", "rad": "mrad"}[self.unit]
            self.fail(f"{value!r} has no unit: give one, e.g. {value}{example} or {value}"
                      f"{self.unit} (a bare number is ambiguous across the prefixes)",
                      param, ctx)
        try:
            return parse_quantity(value, self.unit, name=name)
        except ValueError as exc:
            self.fail(str(exc), param, ctx)


LENGTH, ANGLE = Quantity("m", require_unit=True), Quantity("rad", require_unit=True)
FREQ, TIME = Quantity("Hz"), Quantity("s")

_UPSILON_RE = re.compile(
    r"^\s*(?P<num>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*"
    r"(?:(?P<prefix>[a-zA-Z\u00b5\u03bc]?)m\s*\^\s*(?:\(?1/2\)?|0?\.5))?\s*$")


class UpsilonQuantity(click.ParamType):
    """Upsilon = sqrt(a_s) [m^1/2]: a number, optionally with ``m^1/2`` or a prefixed root unit.

    ``"0.5e-3"``, ``"0.5e-3 m^1/2"``, ``"5e-4m^0.5"`` and ``"0.5 mm^1/2"`` (= 0.5 sqrt(1e-3 m))
    are the same kind of value; the prefix is any length prefix of
    :func:`granex.units.parse_quantity` (``um``, ``mm``, ...).
    """

    name = "upsilon"

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return "UPSILON"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None):
        if isinstance(value, float):
            return value
        match = _UPSILON_RE.match(str(value))
        if match is None:
            self.fail(f"{value!r} is not an Upsilon: give a number in m^1/2, e.g. 0.5e-3, "
                      "0.5e-3m^1/2 or 0.5mm^1/2", param, ctx)
        number = float(match["num"])  # the range itself is checked by the workflow
        prefix = match["prefix"] or ""
        if not prefix:
            return number
        from granex.units import parse_quantity  # lazy: numpy, not needed by --help

        try:
            scale = parse_quantity(f"1{prefix}m", "m")
        except ValueError:
            self.fail(f"{value!r}: unknown length prefix {prefix!r} in {prefix}m^1/2", param, ctx)
        return number * scale**0.5


UPSILON = UpsilonQuantity()


def _csv_list(kind: Quantity):
    """Parse a comma-separated list of quantities."""

    def callback(ctx: click.Context, param: click.Parameter, value: Any):
        if value is None:
            return None
        items = []
        for chunk in value if isinstance(value, (tuple, list)) else [value]:
            for part in str(chunk).split(","):
                if part.strip():
                    items.append(kind.convert(part.strip(), param, ctx))
        return tuple(items)

    return callback
