"""Shared fixtures of the campaign tests: one reduced campaign on the default rig."""

import pytest

from ripplelab.sim.campaign import CampaignSettings, run_campaign
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.rig import cdu_rig

REDUCED = CampaignSettings(speeds_hz=(0.5, 1.0), torques=(1.0, 3.0, 5.0), revs=2)
"""2 speeds x 3 torques, 2 revolutions: the acceptance's reduced grid."""


@pytest.fixture(scope="session")
def motor():
    return cdu_motor()


@pytest.fixture(scope="session")
def rig():
    return cdu_rig()


@pytest.fixture(scope="session")
def _campaign_run(motor, rig):
    seen: list[tuple[float, str]] = []
    res = run_campaign(motor, rig, REDUCED, progress=lambda f, m: seen.append((f, m)))
    return res, seen


@pytest.fixture(scope="session")
def campaign(_campaign_run):
    return _campaign_run[0]


@pytest.fixture(scope="session")
def campaign_progress(_campaign_run):
    """The ``(fraction, message)`` reports of the reduced campaign, in order."""
    return _campaign_run[1]
