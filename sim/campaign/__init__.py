"""The experimental campaign of chapter 7 on the simulated rig (§7.4–7.7, §8.3.1, §9.1.1).

Wiring: :func:`run_campaign` (uncalibrated and PTD-calibrated series of six PRCW
configurations over the operating range, Table 7.1's induced errors) returns a
:class:`CampaignResult`; :func:`rig_sensitivity` varies the calibrated estimates on the rig
(figs 7.28–7.31); :func:`ripple_floor` repeats the calibration with a better current path
(§9.1.1); :func:`tolerance_study` runs it on rigs whose current chains are drawn within their
datasheet limits; :func:`production_study` calibrates a production line of motors, each
with its manufacturing spread, by PTD from a brief test run (§8.2.2). Every result has
``to_dict()`` (JSON-ready) and ``arrays()`` (named arrays).
"""

from .campaign import run_campaign
from .induced import InducedCheck, estimate_error_ripple, induced_error_check
from .motor_test import MotorResult, run_motor
from .production import (
    DEFAULT_SEARCH,
    LIMITS_PCT,
    TARGET_SHARE,
    ProductionStudy,
    production_study,
)
from .production_settings import ProductionSettings
from .production_spread import ProductionSpread
from .progress import Progress
from .result import CampaignResult
from .sensitivity import (
    FLOOR_STEPS,
    FloorResult,
    RigCurve,
    RigSensitivity,
    dead_time_compensated,
    exact_sensor,
    floating_point_pi,
    rig_sensitivity,
    ripple_floor,
)
from .settings import CampaignSettings
from .setup import (
    CONFIGURATIONS,
    FDM_L,
    SPEEDS_HZ,
    THESIS,
    TORQUES_NM,
    Configuration,
    fdm_harmonic_limit,
)
from .stages import STAGES, StageEstimates, stage_tables
from .tolerance import ToleranceStudy, study_settings, tolerance_study

__all__ = [
    "CONFIGURATIONS",
    "DEFAULT_SEARCH",
    "FDM_L",
    "FLOOR_STEPS",
    "LIMITS_PCT",
    "SPEEDS_HZ",
    "STAGES",
    "TARGET_SHARE",
    "THESIS",
    "TORQUES_NM",
    "CampaignResult",
    "CampaignSettings",
    "Configuration",
    "FloorResult",
    "InducedCheck",
    "MotorResult",
    "ProductionSettings",
    "ProductionSpread",
    "ProductionStudy",
    "Progress",
    "RigCurve",
    "RigSensitivity",
    "StageEstimates",
    "ToleranceStudy",
    "dead_time_compensated",
    "estimate_error_ripple",
    "exact_sensor",
    "fdm_harmonic_limit",
    "floating_point_pi",
    "induced_error_check",
    "production_study",
    "rig_sensitivity",
    "ripple_floor",
    "run_motor",
    "run_campaign",
    "stage_tables",
    "study_settings",
    "tolerance_study",
]
