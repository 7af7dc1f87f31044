"""What the commands share: quantities with units, the material and ``--force`` options, the
check of an input file and the workflow imported when a command runs."""

from __future__ import annotations

import importlib
import re
from pathlib import Path
from typing import Any

import click

__all__ = ["ANGLE", "FREQ", "LENGTH", "TIME", "UPSILON", "Quantity", "UpsilonQuantity"]


#: the --force option of the commands that write a results folder
_FORCE = click.option(
    "--force", is_flag=True,
    help="Write into an existing non-empty folder granex did not create (granex adds its "
         "files; a file of yours is never replaced).")


class Quantity(click.ParamType):
    """A number with an optional unit, converted to SI with :func:`granex.units.parse_quantity`."""

    name = "quantity"

    def __init__(self, unit: str) -> None:
        self.unit = unit

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return {"m": "LENGTH", "Hz": "FREQ", "s": "TIME", "rad": "ANGLE"}[self.unit]

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None):
        if isinstance(value, float):
            return value
        from granex.units import parse_quantity  # lazy: numpy, not needed by --help

        try:
            return parse_quantity(value, self.unit, name=param.opts[0] if param else None)
        except ValueError as exc:
            self.fail(str(exc), param, ctx)


LENGTH, FREQ, TIME, ANGLE = Quantity("m"), Quantity("Hz"), Quantity("s"), Quantity("rad")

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


# --------------------------------------------------------------------------- material


def _material_options(f):
    opts = [
        click.option("--material", "material_file", type=click.Path(dir_okay=False),
                     help="TOML material file ([material] table); flags override it."),
        click.option("--a0", type=LENGTH, help="Elastic threshold a0, e.g. 18.8nm."),
        click.option("--theta-el", type=ANGLE, help="Elementary rotation, e.g. 0.05mrad."),
        click.option("--theta-f", type=ANGLE, help="Fracture threshold, e.g. 1mrad."),
        click.option("--n-fluctuations", "n", type=float,
                     help="Fluctuations per cycle n (default: the material's)."),
        click.option("--parent", type=click.Choice(["gaussian", "stretched_exponential",
                                                    "laplace", "student_t"]),
                     help="Parent distribution of the fluctuations."),
        click.option("--beta", type=float, help="Shape of the stretched-exponential parent."),
        click.option("--nu", type=float, help="Degrees of freedom of the Student-t parent."),
        click.option("--coupling", type=click.Choice(["fixed", "walk", "rate"]),
                     help="n fixed (the paper's formula), n = N(a_s) walk steps, or "
                          "n = rate/f_s (fluctuations at a fixed rate in time)."),
        click.option("--rate", type=FREQ,
                     help="Fluctuations per second for --coupling rate, e.g. 2kHz."),
    ]
    for opt in reversed(opts):
        f = opt(f)
    return f


_MATERIAL_FLAGS = ("a0", "theta_el", "theta_f", "n", "parent", "beta", "nu", "coupling",
                   "rate")


def _material_flags(kw: dict[str, Any]) -> tuple[dict[str, Any], str | None]:
    """Pop the material flags from ``kw``: (the flags given, the material file or None)."""
    flags = {k: kw.pop(k) for k in _MATERIAL_FLAGS if kw.get(k) is not None}
    for k in _MATERIAL_FLAGS:
        kw.pop(k, None)
    return flags, kw.pop("material_file", None)


def _input_file(path: str) -> str:
    """``path`` if it is an existing file: checked before a workflow is imported (numpy, scipy,
    xarray: seconds), so that a mistyped name is refused at once."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(2, "No such file or directory", path)
    if p.is_dir():
        raise IsADirectoryError(21, "Is a directory", path)
    return path


def _workflow(name: str) -> Any:
    """The module ``granex.workflows.NAME``.

    Imported when a command runs, not when the CLI starts: the workflows load numpy, scipy,
    xarray and the core (seconds), which ``granex --help`` and usage errors do not need.
    """
    return importlib.import_module(f"granex.workflows.{name}")
