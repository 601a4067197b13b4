"""The experiments of chapter 7 (§7.1–7.3) on the simulated rig.

Each function runs the rig the way the thesis ran the real one and returns a plain
result object (arrays for the figures, scalars for the comparison with the thesis);
``summary()`` gives the scalars as a JSON-ready dict. Figures are drawn elsewhere.
One module per experiment:

- :func:`back_emf_test` — figs 7.2–7.4, 7.10, 7.11 (external drive, §7.1.1, §7.4.2)
- :func:`cogging_test` — figs 7.12–7.16 (same runs, reaction torque, §7.4.3); both in
  :mod:`.open_circuit`
- :func:`plant_identification` — figs 7.6, 7.7 and the tuning of eqs 7.1–7.11 (§7.2,
  :mod:`.plant_id`)
- :func:`current_tracking` — figs 7.8, 7.9 and the duty check of §7.1.3
  (:mod:`.tracking`)
- :func:`torque_proportionality` — fig. 7.5 (§7.1.2, :mod:`.proportionality`)
- :func:`brake_capability` — §7.3 (:mod:`.brake`)

:data:`EXPERIMENTS` names them for the command line.
"""

from ...thesis import RIG as THESIS  # the numbers the experiments are compared with
from ...thesis import SPEEDS_HZ  # the back-EMF and cogging test speeds (§7.1.1, §7.4.3)
from .brake import BrakeResult, brake_capability
from .open_circuit import (
    BackEmfResult,
    CoggingResult,
    back_emf_test,
    cogging_test,
    open_circuit_tests,
)
from .plant_id import PlantIdResult, plant_identification
from .proportionality import INJECTED_ORDERS, ProportionalityResult, torque_proportionality
from .tracking import TrackingResult, current_tracking

EXPERIMENTS = {
    "back-emf": back_emf_test,
    "cogging": cogging_test,
    "plant": plant_identification,
    "tracking": current_tracking,
    "proportionality": torque_proportionality,
    "brake": brake_capability,
}
"""The experiments by their command-line names."""

__all__ = [
    "EXPERIMENTS",
    "INJECTED_ORDERS",
    "SPEEDS_HZ",
    "THESIS",
    "BackEmfResult",
    "BrakeResult",
    "CoggingResult",
    "PlantIdResult",
    "ProportionalityResult",
    "TrackingResult",
    "back_emf_test",
    "brake_capability",
    "cogging_test",
    "current_tracking",
    "open_circuit_tests",
    "plant_identification",
    "torque_proportionality",
]
