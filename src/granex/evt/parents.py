"""Parent distributions of the fluctuations, standardised to zero mean and unit variance.

Every parent is symmetric about 0, so each class supplies only the log of its upper tail,
``ln P[X > t]`` for ``t >= 0`` (which is ``<= ln 1/2``), and the inverse of that tail; the base
class :class:`Parent` builds ``logsf``, ``logcdf``, ``ppf``, ``isf`` and ``log_isf`` from them
with one tail evaluation per point and no cancellation (the far side comes from
``log1p(-exp(tail))``). The tails stay accurate where the plain sf underflows (x = 1e3 and far
beyond): the Gaussian through :func:`scipy.special.log_ndtr`, the stretched exponential through
the regularised upper incomplete gamma in log space, the Student-t through the regularised
incomplete beta in log space.

The registry :data:`PARENTS` maps names to classes; :func:`get_parent` builds one by name.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Literal

from granex.evt._parent_base import Parent
from granex.evt._parent_families import Gaussian, Laplace, StretchedExponential, StudentT

__all__ = [
    "PARENTS",
    "Gaussian",
    "Laplace",
    "Parent",
    "ParentName",
    "StretchedExponential",
    "StudentT",
    "check_parent",
    "get_parent",
]

ParentName = Literal["gaussian", "stretched_exponential", "laplace", "student_t"]


#: registry of parent laws: name -> class (constructor keyword arguments in ``params``)
PARENTS: dict[str, type[Parent]] = {
    Gaussian.name: Gaussian,
    StretchedExponential.name: StretchedExponential,
    Laplace.name: Laplace,
    StudentT.name: StudentT,
}


def get_parent(name: ParentName | str, **params: float) -> Parent:
    """Build a parent law by registry name.

    Parameters
    ----------
    name : {"gaussian", "stretched_exponential", "laplace", "student_t"}
        Registry key.
    **params : float
        Shape parameters: ``beta`` for "stretched_exponential", ``nu`` for "student_t".

    Examples
    --------
    >>> get_parent("stretched_exponential", beta=0.5)
    StretchedExponential(beta=0.5)
    """
    if not isinstance(name, str) or name not in PARENTS:
        raise ValueError(f"name must be one of {', '.join(map(repr, PARENTS))}; got {name!r}")
    try:
        return PARENTS[name](**params)
    except TypeError as exc:
        takes = ", ".join(f.name for f in fields(PARENTS[name]) if f.init) or "no parameters"
        raise ValueError(f"bad parameters {params!r} for parent {name!r}: it takes {takes}"
                         ) from exc


def check_parent(parent: object) -> Parent:
    """``parent`` itself when it is a :class:`Parent`, else a ValueError naming the argument."""
    if not isinstance(parent, Parent):
        raise ValueError(
            f"parent must be a granex.evt.Parent (e.g. evt.Gaussian()), got {parent!r}")
    return parent
