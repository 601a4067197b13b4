"""The operating conditions of §9.1.2 the calibrated tables face: speeds at which a
pulsating order reaches the torque sensor's mode.

The housing on its piezos has its first mode at 756 Hz (appendix B.2, §6.3.2): mechanical
order ``h`` of the torque reaches it at ``756 / h`` Hz (the cdu motor's cogging, order
48, at 15.75 Hz; its second harmonic at 7.9 Hz). :func:`speed_study` runs tables
calibrated at a low speed (batch PTD's and the on-line run's final ones) at one torque
over a range of speeds, and gives the true ripple (what the motor does) and the measured
one (what the sensor says it does): where they part, a calibration from the sensor would
learn the sensor's resonance, not the motor (the reason the on-line estimator keeps to
the sensor's identified band, :meth:`.observers.SensorObserver.max_order`).
"""

from __future__ import annotations

import numpy as np

from ..rig import OperatingPoint, Rig, run_many

SPEEDS_HZ = (1.0, 2.0, 4.0, 6.0, 7.9, 10.0, 12.0, 14.0, 15.75, 17.0, 19.0)
"""Speeds of the study (Hz): the cdu motor's cogging orders 96 and 48 at the sensor's mode
at 7.9 and 15.75 Hz."""


def speed_study(
    motor,
    rig: Rig,
    tables: dict[str, np.ndarray],
    *,
    tau_ref: float = 3.0,
    speeds_hz=SPEEDS_HZ,
    revs: int = 2,
    seed: int = 0,
    parallel: bool = False,
) -> dict:
    """True and measured ripple (% of T_max, eq. 2.45) of each named table at ``tau_ref``
    over ``speeds_hz``: ``{"speeds_hz", "tau_ref", NAME: {"true_pct", "measured_pct"}}``."""
    names = list(tables)
    ops, I = [], []
    for name in names:
        for f in speeds_hz:
            ops.append(OperatingPoint(tau_ref=float(tau_ref), f_hz=float(f)))
            I.append(tables[name])
    runs = run_many(motor, I, ops, rig, revs=revs, seeds=seed, parallel=parallel)
    out: dict = {"speeds_hz": [float(f) for f in speeds_hz], "tau_ref": float(tau_ref)}
    k = len(speeds_hz)
    for j, name in enumerate(names):
        rs = runs[j * k : (j + 1) * k]
        out[name] = {
            "true_pct": [float(r.pulsating_pct_true) for r in rs],
            "measured_pct": [float(r.pulsating_pct) for r in rs],
        }
    return out
