"""Dynamic torque set-points (§9.1.2): a torque step and a ramp with the calibrated tables,
the tables interpolated between set-points as the torque moves.

Eq. 5.15's TDM tables are affine in the torque set-point (the TDM current is linear in
the torque it is to make, eq. 5.15 shifts and scales it), so the table at any torque is
``A + B tau`` with ``A`` and ``B`` from the tables at two set-points: the interpolation
between set-points is exact. The rig runs in drive mode (:mod:`sim.rig.servo`), the
drive's torque command moving from ``tau0`` to ``tau1`` (a step, or a ramp of ``ramp_s``
seconds) and commutating by ``A + B tau`` at each of its 8 kHz ticks, the brake set so
that ``tau1`` holds ``f_hz``: the shaft speeds up through the transient (eq. B.1). The
ripple is the RMS of the true torque about the commanded one over windows of
:data:`WINDOW_S`, in % of T_max (eq. 2.45 with the set-point moving).
"""

from __future__ import annotations

import math

import numpy as np

from ..campaign.settings import CampaignSettings
from ..campaign.setup import Configuration
from ..campaign.stages import StageEstimates, stage_tables
from ..evaluate import T_MAX_RIG
from ..rig import Rig
from ..rig.servo import Servo, run_servo

WINDOW_S = 0.05
"""Window of the ripple (s)."""
TDM = Configuration(method="tdm")


def affine_tables(stage: StageEstimates, P: int, tau_a: float = 1.0, tau_b: float = 5.0):
    """``(A, B)``: the stage's TDM table at torque ``tau`` is ``A + B tau`` (eq. 5.15)."""
    Ta, Tb = stage_tables(stage, TDM, [tau_a, tau_b], P=P, L=CampaignSettings().L)
    B = (Tb - Ta) / (tau_b - tau_a)
    return Ta - B * tau_a, B


def dynamic_study(
    motor,
    rig: Rig,
    stages: dict[str, StageEstimates],
    *,
    tau0: float = 1.0,
    tau1: float = 5.0,
    f_hz: float = 1.0,
    ramp_s: float = 0.0,
    before_s: float = 0.5,
    after_s: float = 0.75,
    seed: int = 0,
) -> dict:
    """The ripple of each stage's tables through a torque step (``ramp_s`` 0) or ramp
    from ``tau0`` to ``tau1`` (module notes): ``{"t": window centres (s), "tau_set",
    NAME: {"ripple_pct": per window, "before_pct", "during_pct", "after_pct"}}``."""
    mech = rig.mechanics
    w1 = 2.0 * math.pi * f_hz
    strength = (tau1 - mech.friction(w1)) / (rig.brake.c * w1)  # eq. B.1 at tau1
    if not 0.0 < strength <= 1.0:
        raise ValueError(f"the brake cannot hold {tau1:g} Nm at {f_hz:g} Hz")
    c = strength * rig.brake.c
    w0 = (tau0 - mech.T_c) / (c + mech.b)  # the steady speed at tau0
    duration = before_s + ramp_s + after_s
    log_hz = 10_000.0
    out: dict = {"tau0": tau0, "tau1": tau1, "ramp_s": ramp_s, "f_hz": f_hz}
    for name, st in stages.items():
        A, B = affine_tables(st, motor.P)
        r = run_servo(
            motor,
            Servo(name="torque drive"),
            rig=rig,
            mode="torque",
            duration=duration,
            torque_ff=tau0,
            torque_to=(tau1, before_s, ramp_s),
            tables=(A, B),
            brake=strength,
            omega=w0,
            log_hz=log_hz,
            seed=seed,
        )
        lg = r.log
        t = lg["t"]
        x = np.clip((t - before_s) / ramp_s, 0.0, 1.0) if ramp_s > 0 else (t >= before_s) * 1.0
        tau_set = tau0 + x * (tau1 - tau0)
        err = lg["tau_true"] - tau_set
        nw = int(round(WINDOW_S * log_hz))
        k = err.size // nw
        e = err[: k * nw].reshape(k, nw)
        ripple = 100.0 * np.sqrt(np.mean((e - e.mean(axis=1, keepdims=True)) ** 2, axis=1))
        ripple /= T_MAX_RIG
        tc = t[: k * nw].reshape(k, nw).mean(axis=1)
        out["t"] = tc.tolist()
        out["tau_set"] = tau_set[: k * nw].reshape(k, nw).mean(axis=1).tolist()
        during = (tc > before_s) & (tc < before_s + ramp_s + 4 * WINDOW_S)
        out[name] = {
            "ripple_pct": ripple.tolist(),
            "before_pct": float(np.mean(ripple[tc < before_s - WINDOW_S])),
            "during_pct": float(np.max(ripple[during])) if during.any() else None,
            "after_pct": float(np.mean(ripple[tc > before_s + ramp_s + 0.25])),
        }
    return out
