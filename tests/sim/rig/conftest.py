"""Shared fixtures of the simulated-rig tests: the thesis's motor and rig."""

import pytest

from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.rig import cdu_rig


@pytest.fixture(scope="session")
def motor():
    return cdu_motor()


@pytest.fixture(scope="session")
def rig():
    return cdu_rig()


@pytest.fixture(scope="session")
def quiet_rig(rig):
    """The default rig without its noise sources."""
    return rig.replace(
        current_sensor=rig.current_sensor.replace(noise=0.0),
        torque_sensor=rig.torque_sensor.replace(noise=0.0),
        daq=rig.daq.replace(v_noise=0.0),
    )
