"""The drives' own anticogging calibrations beside PTD, on the same simulated rig.

Each procedure is re-implemented from its firmware's source (cited in each module and in
``docs/peers.md``) and run on the rig in drive mode (:mod:`sim.rig.servo`): ODrive
v0.5.x's position-stepping calibration (:mod:`.odrive`), moteus's constant-velocity
histogram (:mod:`.moteus`), ODrive's on-line learning of the unmerged auto-anticog branch
(:mod:`.autoanticog`), the drives' loops as presets (:mod:`.drives`). Each gives a
:class:`~.maps.LearntMap`; :mod:`.compare` applies each at the campaign's set-points
beside the thesis's methods and PTD (:func:`run_peers`).
"""

from .autoanticog import learn_online
from .compare import PROCEDURES, TABLES, PeersResult, run_peers
from .drives import moteus_servo, odrive_servo
from .maps import Cost, LearntMap, against_cogging
from .moteus import calibrate_moteus
from .odrive import calibrate_odrive

__all__ = [
    "PROCEDURES",
    "TABLES",
    "Cost",
    "PeersResult",
    "LearntMap",
    "against_cogging",
    "calibrate_moteus",
    "calibrate_odrive",
    "learn_online",
    "moteus_servo",
    "odrive_servo",
    "run_peers",
]
