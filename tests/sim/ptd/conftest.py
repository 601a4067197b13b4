"""Shared synthetic plants for the PTD tests: the thesis-like motor with known errors."""

import numpy as np
import pytest

from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.ptd import CurrentScaling

SETPOINTS = (1.0, 2.0, 3.0, 4.0, 5.0)
"""The operating range of §7.5.2 (Nm)."""


@pytest.fixture(scope="session")
def motor():
    return cdu_motor()


@pytest.fixture(scope="session")
def table71():
    """Table 7.1's induced errors: alpha 0.8 / 1.118 / 1.118, beta 1 / -0.5 / -0.5 A."""
    return CurrentScaling(alpha=[0.8, 1.118, 1.118], beta=[1.0, -0.5, -0.5])


@pytest.fixture(scope="session")
def uncompensated(motor):
    """TDM tables over 1–5 Nm from datasheet values, no cogging compensation (§7.5.2)."""
    est = motor.with_cogging(None)
    return np.stack([reference_current(est, "tdm", t) for t in SETPOINTS])
