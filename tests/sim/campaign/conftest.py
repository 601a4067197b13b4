"""Shared fixtures of the campaign tests: one reduced campaign on the default rig."""

import pytest

from sim.campaign import CampaignSettings, run_campaign
from sim.motor import cdu_motor
from sim.rig import cdu_rig

REDUCED = CampaignSettings(speeds_hz=(0.5, 1.0), torques=(1.0, 3.0, 5.0), revs=2)
"""2 speeds x 3 torques, 2 revolutions: the acceptance's reduced grid."""


@pytest.fixture(scope="session")
def motor():
    return cdu_motor()


@pytest.fixture(scope="session")
def rig():
    return cdu_rig()


@pytest.fixture(scope="session")
def campaign(motor, rig):
    return run_campaign(motor, rig, REDUCED)
