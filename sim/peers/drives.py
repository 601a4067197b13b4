"""The two drives' motion controllers on the rig, as presets of :class:`~sim.rig.servo.Servo`.

What is the firmware's and what was tuned for the rig:

- **ODrive v3.6, firmware fw-v0.5.6** (odriverobotics/ODrive @ a308314e): the control
  loop runs at 8 kHz (``CURRENT_MEAS_HZ``: 168 MHz / (2 × 3500 × 3),
  ``Firmware/Board/v3/Inc/board.h`` l.113–118); the encoder estimator is a PLL of
  bandwidth 1000 rad/s, ``pll_kp = 2 bw``, ``pll_ki = kp² / 4``, with its speed set to 0
  below ``0.5 dt pll_ki`` (``Firmware/MotorControl/encoder.cpp`` l.121–122, l.774–801);
  position P, velocity PI, the integrator leaking ×0.99 a tick while the torque is
  limited (``controller.cpp`` l.296–420). The firmware's default gains (``pos_gain`` 20,
  ``vel_gain`` 1/6 Nm/(turn/s), ``vel_integrator_gain`` 1/3, ``controller.hpp`` l.27–33)
  are for motors a hundredth of the rig's inertia (a velocity bandwidth of 1.5 rad/s
  here); its anticogging guide asks for a "very stiff" loop, "high pos_gain and
  relatively high vel_integrator_gain" (``docs/anticogging.md`` in fw-v0.5.4, l.21). On
  the rig: a velocity bandwidth of 100 rad/s (``vel_gain = 100 J``, 10.8 Nm/(turn/s)),
  the integrator's zero at 50 rad/s, ``pos_gain`` 25 (turn/s)/turn.
- **moteus** (mjbots/moteus @ db1a7623): one position PID straight to torque
  (``fw/pid.h`` l.132–159), ``kp`` 4 Nm/rev, ``kd`` 0.05 Nm/(rev/s), its integrator
  off (``ilimit = 0``, ``fw/bldc_servo_structs.h`` l.674–680); the control interrupt at
  30 kHz (``bldc_servo_control.h`` l.142–164); the position source's PLL filter of 400 Hz,
  ``w_n = 2 pi 400 / 2.48``, ``kp = 2 w_n``, ``ki = w_n²`` (``fw/motor_position.h``
  l.76, l.835–838), without a snap to zero (run here in ODrive's form of the PLL: moteus
  adds ``kp`` times the error to its speed output). A PD is the cascade's P -> P with
  ``vel_gain = kd`` and ``pos_gain = kp / kd``; on the rig ``kd = 100 J`` and
  ``kp = 25 kd`` (the firmware's defaults give a damping bandwidth of 0.5 rad/s here).

Both limit the torque to 6 Nm (the rig's 5 Nm operating range with room to accelerate).
"""

from __future__ import annotations

import math

from ..rig import Rig
from ..rig.servo import Servo

TORQUE_LIMIT = 6.0
"""Torque command limit of both drives on the rig (Nm)."""


def odrive_servo(rig: Rig) -> Servo:
    """ODrive v3.6 (fw-v0.5.6) on the rig: 8 kHz, its 1000 rad/s PLL with the snap to zero,
    stiff loops tuned for the rig's inertia (module notes)."""
    J = rig.mechanics.J
    bw = 1000.0
    kv = 100.0 * J
    return Servo(
        name="ODrive v3.6 (fw-v0.5.6)",
        f_ctrl=8000.0,
        pll_kp=2.0 * bw,
        pll_ki=0.25 * (2.0 * bw) ** 2,
        pll_snap=True,
        pos_gain=25.0,
        vel_gain=kv,
        vel_int_gain=50.0 * kv,
        vel_limit=4.0 * math.pi,
        torque_limit=TORQUE_LIMIT,
    )


def moteus_servo(rig: Rig) -> Servo:
    """moteus on the rig: 30 kHz, its 400 Hz position PLL, a PD (integrator off) tuned for
    the rig's inertia (module notes)."""
    J = rig.mechanics.J
    w_n = 2.0 * math.pi * 400.0 / 2.48
    kd = 100.0 * J
    return Servo(
        name="moteus",
        f_ctrl=30000.0,
        pll_kp=2.0 * w_n,
        pll_ki=w_n * w_n,
        pll_snap=False,
        pos_gain=25.0,
        vel_gain=kd,
        vel_int_gain=0.0,
        vel_limit=4.0 * math.pi,
        torque_limit=TORQUE_LIMIT,
    )
