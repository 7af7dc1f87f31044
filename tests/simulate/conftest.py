"""The model and helpers shared by the simulation tests."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import optimize

from granex import model


@pytest.fixture(scope="session")
def m30() -> model.ExtremeEventModel:
    return model.ExtremeEventModel(a0=1e-8, theta_el=1e-4, theta_f=1e-3, n=30)


@pytest.fixture(scope="session")
def amplitude_for():
    """``amplitude_for(m, p)``: the amplitude at which the model's fracture probability per
    cycle is p."""
    def amplitude(m: model.ExtremeEventModel, p: float) -> float:
        return optimize.brentq(lambda a: m.log_fracture_probability(a) - math.log(p),
                               m.a0 * 1.0001, 1e3 * m.a0, xtol=1e-20, rtol=1e-13)

    return amplitude


@pytest.fixture(scope="session")
def waits():
    """``waits(fracture_time, tau0)``: the whole cycles between consecutive fractures."""
    return lambda fracture_time, tau0: np.diff(np.concatenate(
        ([0], np.rint(fracture_time / tau0).astype(np.int64))))
