"""The checks of :class:`~granex.model.ExtremeEventModel`'s parameters (its ``__post_init__``).

The couplings between the fluctuations per cycle and the shaking (:data:`COUPLINGS`), and the
checks that ``n``, ``rate`` and ``attempt`` agree with the chosen one.
"""

from __future__ import annotations

from typing import Literal

from granex._validation import check_choice, check_scalar
from granex.evt.parents import check_parent

__all__ = ["Coupling", "COUPLINGS", "checked_parameters"]

Coupling = Literal["fixed", "walk", "rate"]

COUPLINGS: tuple[str, ...] = ("fixed", "walk", "rate")


def checked_parameters(a0: object, theta_el: object, theta_f: object, n: object,
                       parent: object, coupling: object, attempt: object, gamma_f: object,
                       g: object, rate: object) -> dict[str, object]:
    """The fields of an :class:`~granex.model.ExtremeEventModel`, checked, numbers as floats.

    Raises
    ------
    ValueError
        Naming the field and its value: a non-positive scalar, an unknown coupling, ``n`` or
        ``rate`` given to (or missing from) a coupling, an attempt other than ``"cycle"`` or a
        positive number of seconds.
    """
    out: dict[str, object] = {
        "a0": check_scalar("a0", a0, positive=True),
        "theta_el": check_scalar("theta_el", theta_el, positive=True),
        "theta_f": check_scalar("theta_f", theta_f, positive=True),
    }
    check_choice("coupling", coupling, COUPLINGS)
    if coupling == "fixed":
        if n is None:
            raise ValueError("n (fluctuations per cycle) is required for coupling 'fixed'")
        out["n"] = check_scalar("n", n, minimum=1.0)
    elif n is not None:
        sets = ("the walk sets N = (a_s - a0)/a0" if coupling == "walk"
                else "the rate sets n = rate/f_s")
        raise ValueError(f"n must be None for coupling {coupling!r} ({sets}), got n={n!r}")
    if coupling == "rate":
        if rate is None:
            raise ValueError("rate (fluctuations per second) is required for coupling "
                             "'rate'")
        out["rate"] = check_scalar("rate", rate, positive=True)
        if attempt != "cycle":
            raise ValueError("coupling 'rate' counts fluctuations per cycle and needs "
                             f"attempt 'cycle', got attempt={attempt!r}")
    elif rate is not None:
        raise ValueError(f"rate is only used by coupling 'rate', got rate={rate!r} "
                         f"with coupling {coupling!r}")
    check_parent(parent)
    if isinstance(attempt, str):
        if attempt != "cycle":
            raise ValueError(
                f"attempt must be 'cycle' or a positive number of seconds, got {attempt!r}")
    elif isinstance(attempt, bool):
        raise ValueError(f"attempt must be 'cycle' or a positive number of seconds, "
                         f"got {attempt!r}")
    else:
        out["attempt"] = check_scalar("attempt", attempt, positive=True)
    out["gamma_f"] = check_scalar("gamma_f", gamma_f, positive=True)
    out["g"] = check_scalar("g", g, positive=True)
    return out
