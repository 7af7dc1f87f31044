"""The checks of :class:`~granex.model.ExtremeEventModel`'s parameters (its ``__post_init__``).

The couplings between the fluctuations per cycle and the shaking (:data:`COUPLINGS`), and the
checks that ``n``, ``rate`` and ``attempt`` agree with the chosen one.
"""

from __future__ import annotations

from typing import Any, Literal

from granex._validation import check_choice, check_scalar
from granex.evt.parents import check_parent

__all__ = ["Coupling", "COUPLINGS", "check_parameters"]

Coupling = Literal["fixed", "walk", "rate"]

COUPLINGS: tuple[str, ...] = ("fixed", "walk", "rate")


def check_parameters(model: Any) -> None:
    """Check the fields of an :class:`~granex.model.ExtremeEventModel` and store them as floats.

    Raises
    ------
    ValueError
        Naming the field and its value: a non-positive scalar, an unknown coupling, ``n`` or
        ``rate`` given to (or missing from) a coupling, an attempt other than ``"cycle"`` or a
        positive number of seconds.
    """
    set_ = object.__setattr__
    set_(model, "a0", check_scalar("a0", model.a0, positive=True))
    set_(model, "theta_el", check_scalar("theta_el", model.theta_el, positive=True))
    set_(model, "theta_f", check_scalar("theta_f", model.theta_f, positive=True))
    check_choice("coupling", model.coupling, COUPLINGS)
    if model.coupling == "fixed":
        if model.n is None:
            raise ValueError("n (fluctuations per cycle) is required for coupling 'fixed'")
        set_(model, "n", check_scalar("n", model.n, minimum=1.0))
    elif model.n is not None:
        sets = ("the walk sets N = (a_s - a0)/a0" if model.coupling == "walk"
                else "the rate sets n = rate/f_s")
        raise ValueError(
            f"n must be None for coupling {model.coupling!r} ({sets}), got n={model.n!r}"
        )
    if model.coupling == "rate":
        if model.rate is None:
            raise ValueError("rate (fluctuations per second) is required for coupling "
                             "'rate'")
        set_(model, "rate", check_scalar("rate", model.rate, positive=True))
        if model.attempt != "cycle":
            raise ValueError("coupling 'rate' counts fluctuations per cycle and needs "
                             f"attempt 'cycle', got attempt={model.attempt!r}")
    elif model.rate is not None:
        raise ValueError(f"rate is only used by coupling 'rate', got rate={model.rate!r} "
                         f"with coupling {model.coupling!r}")
    check_parent(model.parent)
    if isinstance(model.attempt, str):
        if model.attempt != "cycle":
            raise ValueError(
                f"attempt must be 'cycle' or a positive number of seconds, "
                f"got {model.attempt!r}"
            )
    elif isinstance(model.attempt, bool):
        raise ValueError(f"attempt must be 'cycle' or a positive number of seconds, "
                         f"got {model.attempt!r}")
    else:
        set_(model, "attempt", check_scalar("attempt", model.attempt, positive=True))
    set_(model, "gamma_f", check_scalar("gamma_f", model.gamma_f, positive=True))
    set_(model, "g", check_scalar("g", model.g, positive=True))
