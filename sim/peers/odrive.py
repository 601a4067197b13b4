"""ODrive v0.5.x anticogging calibration, as fw-v0.5.6 does it (odriverobotics/ODrive @
a308314e, ``Firmware/MotorControl/controller.cpp``).

The procedure, read from ``Controller::anticogging_calibration`` (l.79–103) and
``Controller::update`` (l.164–171, l.358–420):

- in position control, the target is bin ``index`` at ``index / 3600`` turn from the
  encoder's zero; the bins are visited once, forwards (0 .. 3599);
- on each 8 kHz tick, when ``|input_pos - pos_estimate| <= calib_pos_threshold / cpr``
  and ``|vel_estimate| < calib_vel_threshold / cpr`` (defaults 1.0 and 1.0: one count
  and one count/s, the thresholds divided by the encoder's counts per turn while every
  other quantity is in turns), the bin's value is the velocity integrator's torque
  (Nm) and nothing else, and the next bin becomes the target;
- the estimator sets its speed to 0 below ``0.5 dt pll_ki`` (62.5 counts/s at the
  default 1000 rad/s), so the speed condition is "the estimate has snapped to 0";
- when the last bin is sampled the map is valid; nothing removes its mean
  (``remove_anticogging_bias()``, l.57–69, is left to the user: this module leaves the
  mean in, as the firmware does, and reports it);
- applied in every control mode: ``cogging_map[mod((int)(pos_estimate * 3600), 3600)]``
  added to the torque command before the velocity loop, no interpolation (l.358–371).

Effects of the code as written on the result, which this re-implementation keeps: the
sample is taken on the first tick inside one count of the target, while the rotor still
approaches it from below, so each bin holds the torque a little short of its position;
the bin measured at ``k / 3600`` turn is applied over ``[k, k + 1) / 3600`` turn (half a
bin later on average). The rig's encoder has 4096 states a turn (the thesis's, §6.4.2),
coarser than ODrive's default 8192 counts: the one-count thresholds are twice as wide.
"""

from __future__ import annotations

import math
import time

from ..methods import torque_constant
from ..motor import Motor
from ..rig import Rig
from ..rig.servo import Servo, run_servo
from .maps import Cost, LearntMap

N_BINS = 3600
"""Bins of the map: 0.1° each (``float cogging_map[3600]``, ``controller.hpp`` l.8)."""
CALIB_POS_THRESHOLD = 1.0
"""``calib_pos_threshold`` default, in encoder counts (``controller.hpp`` l.11)."""
CALIB_VEL_THRESHOLD = 1.0
"""``calib_vel_threshold`` default, in counts/s (``controller.hpp`` l.12)."""
T_LIMIT_S = 600.0
"""Simulated seconds after which an unfinished calibration is given up."""


def calibrate_odrive(
    motor: Motor, rig: Rig, servo: Servo, *, commutation: Motor | None = None, seed: int = 1
) -> LearntMap:
    """Run ODrive's anticogging calibration on the rig (module notes): the map in Nm,
    3600 bins; ValueError if it does not finish within :data:`T_LIMIT_S`."""
    n = rig.encoder.n_enc
    t0 = time.perf_counter()
    r = run_servo(
        motor,
        servo,
        rig=rig,
        mode="position",
        duration=T_LIMIT_S,
        n_bins=N_BINS,
        procedure={
            "name": "odrive",
            "pos_thr": CALIB_POS_THRESHOLD * 2.0 * math.pi / n,
            "vel_thr": CALIB_VEL_THRESHOLD * 2.0 * math.pi / n,
        },
        log_hz=200.0,
        seed=seed,
        commutation=commutation,
    )
    wall = time.perf_counter() - t0
    done = int(r.stats["bins_done"])
    if done < N_BINS:
        raise ValueError(
            f"the ODrive calibration sampled {done} of {N_BINS} bins in {T_LIMIT_S:g} s: the "
            "loop never settled within one count at zero estimated speed"
        )
    t_done = float(r.stats["t_done"])
    est = motor if commutation is None else commutation
    return LearntMap(
        values=r.map,
        apply="torque_bins",
        kt=torque_constant(est),
        cost=Cost(revolutions=r.revolutions, sim_s=t_done, wall_s=wall),
        detail={"bins": N_BINS, "map_mean_nm": float(r.map.mean())},
    )
