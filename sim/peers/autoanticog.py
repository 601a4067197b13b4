"""ODrive's on-line anticogging learning, as the unmerged ``auto-anticog`` branch does it
(odriverobotics/ODrive, branch ``auto-anticog`` @ aec527b5, 2019-10-10, "Implement
automatic cogmapping"; ``Firmware/MotorControl/controller.cpp`` l.147–181).

The rule, on each 8 kHz tick in velocity control:

- the map has 1024 bins of q current (A); the bin and the fraction of the way to the next
  come from the encoder's raw count in a turn (``count_in_cpr / cpr * 1024``);
- the map interpolated there is added to the q current command in every mode;
- ``cogmap_integrator_gain * v_err * dt`` (``v_err`` the velocity loop's error) is split
  between the two bins by the fraction (``1 - frac`` and ``frac``), and each of the two
  is clamped to ``±cogmap_max_current`` (5 A);
- no mean removal, no leak, no gate on the torque limit: the map learns beside the
  velocity integrator, from the same error.

The branch's ``cogmap_integrator_gain`` defaults to 0 (learning off). On the rig the gain
is :data:`GAIN` A/(rad/s)/s, run at :data:`SPEED_HZ` for :data:`REVOLUTIONS` turns (the
branch's gain is in (A/s)/(counts/s), the same rule in counts). Each bin is an
integrator on the speed error, which lags the torque it learns from by up to 90° at the
cogging's orders and more through the estimator: at 1 rev/s (48 Hz of cogging) the map
does not converge at any gain tried (30 turns at gains of 0.05 to 10 000); at 0.25 rev/s
a gain of 100 converges, and a higher one (300) learns faster but then drifts (its error
against the true cogging 22 % of its RMS after 20 turns, 36 % after 40). With 100 the
map goes on drifting slowly without a forgetting factor (21 % after 40 turns, 27 %
after 80, on the default rig). The firmware's units are
counts and amps (v0.4 era); the velocity loop here is the ODrive preset of
:mod:`sim.peers.drives` in velocity mode.
"""

from __future__ import annotations

import math
import time

from ..methods import torque_constant
from ..motor import Motor
from ..rig import Rig
from ..rig.servo import Servo, run_servo
from .maps import Cost, LearntMap

N_BINS = 1024
"""``float cogmap[1024]`` (``controller.hpp`` l.37 at aec527b5)."""
MAX_CURRENT = 5.0
"""``cogmap_max_current`` (A), l.39."""
GAIN = 100.0
"""The learning gain on the rig (A of map per rad/s of velocity error per second)."""
SPEED_HZ = 0.25
"""The speed the map is learnt at (rev/s)."""
REVOLUTIONS = 40
"""Turns of learning."""


def learn_online(
    motor: Motor,
    rig: Rig,
    servo: Servo,
    *,
    commutation: Motor | None = None,
    seed: int = 1,
    gain: float = GAIN,
    speed_hz: float = SPEED_HZ,
    revolutions: int = REVOLUTIONS,
) -> LearntMap:
    """Learn the map on-line (module notes): ``revolutions`` turns at ``speed_hz`` in
    velocity control, the map in A."""
    if not (math.isfinite(gain) and gain > 0):
        raise ValueError(f"gain must be a positive number, got {gain!r}")
    duration = revolutions / speed_hz
    t0 = time.perf_counter()
    r = run_servo(
        motor,
        servo,
        rig=rig,
        mode="velocity",
        vel_set=2.0 * math.pi * speed_hz,
        duration=duration,
        n_bins=N_BINS,
        comp="iq_linear",
        procedure={"name": "learn", "gain": gain, "max": MAX_CURRENT},
        log_hz=200.0,
        seed=seed,
        commutation=commutation,
    )
    wall = time.perf_counter() - t0
    est = motor if commutation is None else commutation
    return LearntMap(
        values=r.map,
        apply="iq_count",
        kt=torque_constant(est),
        cost=Cost(revolutions=r.revolutions, sim_s=r.t_run, wall_s=wall),
        detail={"gain": gain, "speed_hz": speed_hz, "max_current_a": MAX_CURRENT},
    )
