"""The checks a rig run's inputs pass before anything is simulated.

A run needs a motor whose tables fit the rig's encoder and current loops that are
stable (:func:`check_rig_motor`), a whole number of revolutions and a seed
(:func:`check_revs`, :func:`check_seed`), a speed the kernel can follow
(:func:`check_speed`, :data:`F_HZ_MAX`) and, for the DSP's fixed-point PI, gains whose
integers float64 holds exactly (:func:`check_pi_exact`). Each raises ValueError naming
what is wrong.
"""

from __future__ import annotations

import math

import numpy as np

from ..motor import Motor
from .params import Rig, check_loop_stable

F_HZ_MAX = 20.0
"""Highest speed the rig simulates (Hz). The kernel takes at most one encoder state
change per control sample; :func:`check_speed` also holds every speed under that
(4096 states at 100 kHz: 24.4 Hz)."""


def check_rig_motor(motor: Motor, rig: Rig) -> None:
    """Raise ValueError unless ``motor`` fits ``rig``'s encoder and its loops are stable."""
    if not isinstance(motor, Motor):
        raise ValueError("motor must be a sim.motor.Motor")
    if not isinstance(rig, Rig):
        raise ValueError("rig must be a sim.rig.Rig")
    if motor.n_enc != rig.encoder.n_enc:
        raise ValueError(
            f"motor tables have {motor.n_enc} encoder states but the rig's encoder has "
            f"{rig.encoder.n_enc}: give the rig an encoder of the motor's states "
            "(sim.rig.rig_for(motor, rig))"
        )
    check_loop_stable(rig)


def check_revs(revs) -> int:
    """The number of logged revolutions as an int; ValueError unless positive."""
    if isinstance(revs, bool) or int(revs) != revs or revs < 1:
        raise ValueError(f"revs must be a positive integer, got {revs!r}")
    return int(revs)


def check_seed(seed) -> int:
    """A noise seed as an int; ValueError unless in 0 .. 2**53 - 1."""
    if isinstance(seed, bool) or int(seed) != seed or not 0 <= seed < 2**53:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def check_speed(f_hz: float, rig: Rig) -> None:
    """ValueError unless ``0 < f_hz <= F_HZ_MAX`` and the encoder moves by less than
    one state per control sample at ``f_hz``."""
    if not (math.isfinite(f_hz) and f_hz > 0):
        raise ValueError(f"speed must be positive, got {f_hz!r} Hz")
    if f_hz > F_HZ_MAX:
        raise ValueError(f"speed {f_hz} Hz is above the rig's limit of {F_HZ_MAX} Hz")
    per_sample = f_hz * rig.encoder.n_enc * rig.controller.ts
    if per_sample >= 1.0:
        raise ValueError(
            f"speed {f_hz} Hz moves the {rig.encoder.n_enc}-state encoder by "
            f"{per_sample:.2f} states per control sample: the rig logs one state at a time"
        )


EXACT_INT = 2**53
"""Whole numbers below this are exact in float64, in which the kernel holds the DSP's
fixed-point integers (:func:`~sim.rig.kernel.phase._pi_fixed`)."""


def check_pi_exact(prm: np.ndarray, init: np.ndarray) -> None:
    """Raise ValueError unless every integer of the fixed-point PI stays below
    :data:`EXACT_INT` in magnitude, so that float64 holds it exactly (eqs 7.8–7.11).

    With a count error ``|e| <= n_max`` (reference and reading are both ADC counts), an
    unlimited step leaves ``|uq| <= (up_max + 1) 2^pwm_s / pwm_m`` and so the integral
    within that plus ``Kp_dsp n_max 2^q_shift``; a limited step keeps the integral it had.
    The largest product, ``uq pwm_m``, is bounded from there and from the start."""
    for p, ini in zip(np.atleast_1d(prm), np.atleast_1d(init), strict=True):
        if not p["fixed_point"]:
            continue
        a0 = ini["acc_q"]
        e = float(p["n_max"])
        kp_e = float(p["Kp_dsp"]) * e * 2.0 ** float(p["q_shift"])
        ki_e = float(p["Ki_dsp"]) * e
        up_max = math.floor(p["duty_max"] * p["pwm_bias"])
        uq_free = (up_max + 1) * 2.0 ** float(p["pwm_s"]) / float(p["pwm_m"])
        acc = max(float(np.max(np.abs(a0))), uq_free + kp_e)
        worst = (acc + ki_e + kp_e) * float(p["pwm_m"])
        if not worst < EXACT_INT:
            raise ValueError(
                "the fixed-point current controller's gains are too large for the rig's "
                f"kernel: its products reach {worst:.3g}, beyond 2^53 (Kp_dsp "
                f"{int(p['Kp_dsp'])}, Ki_dsp {int(p['Ki_dsp'])}, PWM scale {int(p['pwm_m'])})"
            )
