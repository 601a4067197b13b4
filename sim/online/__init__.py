"""On-line PTD with an observer, and the operating conditions of §9.1.2 (beyond the
thesis, §9.1.3): the pulsating torque observed while the motor runs (:mod:`.observers`:
from the torque sensor through its identified dynamics, or from the encoder alone), the
decoupling of §5.2–5.3 as a recursive estimator with forgetting (:mod:`.estimator`), the
tables rebuilt as the motor runs (:mod:`.run`), and the motor warming over a run
(:mod:`.drift`)."""

from .drift import warm_motor, warm_rig
from .estimator import Estimate, OnlinePTD
from .observers import EncoderObserver, SensorObserver, observer_error_pct
from .run import OBSERVERS, PROFILES, OnlineResult, OnlineSettings, run_online

__all__ = [
    "OBSERVERS",
    "PROFILES",
    "EncoderObserver",
    "Estimate",
    "OnlinePTD",
    "OnlineResult",
    "OnlineSettings",
    "SensorObserver",
    "observer_error_pct",
    "run_online",
    "warm_motor",
    "warm_rig",
]
